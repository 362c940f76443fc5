//! The switchable effects of docs/model.md section 6: each is one element or
//! junction of the bond graph, switched as a part.

use super::PlantError;

/// One switchable effect, by its docs/model.md section 6 id.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Effect {
    /// DC-motor reaction torque and rotor gyroscopics: the rotor-beam
    /// 0-junctions of the bond-graph paper's Fig. 17/18.
    ReactionTorque,
    /// The flat cable's nonlinear C element on the yaw 1-junction (bond-graph paper eq. 10).
    CableStiffness,
    /// The beam's R element in pitch.
    PitchDamping,
    /// The beam's R element in yaw.
    YawDamping,
    /// The rotors' aerodynamic drag (R elements on the rotor 1-junctions).
    RotorDrag,
    /// Weaker thrust in reverse rotation (Cmtn, Cttn).
    ThrustAsymmetry,
    /// The amplifiers' nonlinear gain (bond-graph paper section 2.2).
    InterfaceNonlinearity,
    /// The motors' armature inductance (I elements); off: quasi-static current.
    ArmatureInductance,
    /// Dry friction at the yaw bearing.
    YawCoulombFriction,
    /// Dry friction at the pitch bearing.
    PitchCoulombFriction,
}

impl Effect {
    /// Every effect, in docs/model.md order.
    pub const ALL: [Effect; 10] = [
        Effect::ReactionTorque,
        Effect::CableStiffness,
        Effect::PitchDamping,
        Effect::YawDamping,
        Effect::RotorDrag,
        Effect::ThrustAsymmetry,
        Effect::InterfaceNonlinearity,
        Effect::ArmatureInductance,
        Effect::YawCoulombFriction,
        Effect::PitchCoulombFriction,
    ];

    /// The id of docs/model.md section 6 (the FMI switch is `<id>.enabled`).
    pub fn id(self) -> &'static str {
        match self {
            Effect::ReactionTorque => "reaction_torque",
            Effect::CableStiffness => "cable_stiffness",
            Effect::PitchDamping => "pitch_damping",
            Effect::YawDamping => "yaw_damping",
            Effect::RotorDrag => "rotor_drag",
            Effect::ThrustAsymmetry => "thrust_asymmetry",
            Effect::InterfaceNonlinearity => "interface_nonlinearity",
            Effect::ArmatureInductance => "armature_inductance",
            Effect::YawCoulombFriction => "yaw_coulomb_friction",
            Effect::PitchCoulombFriction => "pitch_coulomb_friction",
        }
    }

    /// The physical name of docs/model.md section 6.
    pub fn name(self) -> &'static str {
        match self {
            Effect::ReactionTorque => {
                "DC-motor reaction torque and rotor gyroscopics (rotor-beam 0-junctions)"
            }
            Effect::CableStiffness => "flat-cable restoring torque on yaw",
            Effect::PitchDamping => "viscous damping of the beam in pitch",
            Effect::YawDamping => "viscous damping of the beam in yaw",
            Effect::RotorDrag => "aerodynamic drag torque of the rotors",
            Effect::ThrustAsymmetry => "weaker thrust in reverse rotation",
            Effect::InterfaceNonlinearity => "nonlinear amplifier gain",
            Effect::ArmatureInductance => "motor armature inductance",
            Effect::YawCoulombFriction => "dry friction at the yaw bearing",
            Effect::PitchCoulombFriction => "dry friction at the pitch bearing",
        }
    }

    /// The parameters that belong to this effect's element (what a fit of
    /// the effect estimates).
    pub fn parameters(self) -> &'static [&'static str] {
        match self {
            Effect::ReactionTorque => &[],
            Effect::CableStiffness => &["K3", "K2", "K1", "K0"],
            Effect::PitchDamping => &["r_theta"],
            Effect::YawDamping => &["r_psi"],
            Effect::RotorDrag => &["Cdm", "Cdt"],
            Effect::ThrustAsymmetry => &["Cmtn", "Cttn"],
            Effect::InterfaceNonlinearity => &["a2", "a3", "a4", "b2", "b3", "b4"],
            Effect::ArmatureInductance => &["Lam", "Lat"],
            Effect::YawCoulombFriction => &["Fc_yaw"],
            Effect::PitchCoulombFriction => &["Fc_pitch"],
        }
    }

    /// Whether the effect is on by default (all but the Coulomb frictions).
    pub fn default_enabled(self) -> bool {
        !matches!(
            self,
            Effect::YawCoulombFriction | Effect::PitchCoulombFriction
        )
    }

    /// The effect with this id.
    pub fn from_id(id: &str) -> Result<Effect, PlantError> {
        Effect::ALL
            .into_iter()
            .find(|e| e.id() == id)
            .ok_or_else(|| PlantError::UnknownEffect(id.to_string()))
    }

    fn bit(self) -> u16 {
        1 << (self as u16)
    }
}

/// The set of effects switched on. Plain data (a bit set), so it goes
/// into FMU states as it is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Effects {
    bits: u16,
}

impl Default for Effects {
    fn default() -> Self {
        let mut e = Effects { bits: 0 };
        for effect in Effect::ALL {
            e.set(effect, effect.default_enabled());
        }
        e
    }
}

impl Effects {
    /// No effect at all: the bare rigid beam with motors and thrust.
    pub fn none() -> Self {
        Effects { bits: 0 }
    }

    /// Whether `effect` is on.
    pub fn is_on(&self, effect: Effect) -> bool {
        self.bits & effect.bit() != 0
    }

    /// Switches `effect` on or off.
    pub fn set(&mut self, effect: Effect, on: bool) {
        if on {
            self.bits |= effect.bit();
        } else {
            self.bits &= !effect.bit();
        }
    }

    /// A copy with `effect` switched to `on`.
    pub fn with(mut self, effect: Effect, on: bool) -> Self {
        self.set(effect, on);
        self
    }

    /// The bit set, for serialization.
    pub fn bits(&self) -> u16 {
        self.bits
    }

    /// The set from serialized bits; refuses bits that name no effect.
    pub fn from_bits(bits: u16) -> Result<Self, PlantError> {
        if bits >> Effect::ALL.len() != 0 {
            return Err(PlantError::Unphysical(format!(
                "effect bit set {bits:#x} names unknown effects"
            )));
        }
        Ok(Effects { bits })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip_and_defaults_follow_model_md() {
        let d = Effects::default();
        for e in Effect::ALL {
            assert_eq!(Effect::from_id(e.id()).unwrap(), e);
        }
        assert!(d.is_on(Effect::ReactionTorque) && d.is_on(Effect::ArmatureInductance));
        assert!(!d.is_on(Effect::YawCoulombFriction) && !d.is_on(Effect::PitchCoulombFriction));
        assert!(Effect::from_id("gremlins").is_err());
        assert!(Effects::from_bits(1 << 10).is_err());
        assert_eq!(Effects::from_bits(d.bits()).unwrap(), d);
    }
}
