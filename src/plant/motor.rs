//! The DC motor: an electrical 1-junction (effort source V, resistance Ra,
//! inductance La) joined to the rotor's mechanical port by a gyrator of
//! modulus Ka (bond-graph paper Figures 15/16, the motor-and-shield sub-models, and
//! the motor part of the rotor sub-models of Figures 17/18).
//!
//! Ports: electrical (V, i), mechanical (Ka i, W) with W the shaft speed
//! relative to the beam. The gyrator is power-conserving: Ka i W flows
//! from one port to the other.

/// One DC motor's parameters (docs/model.md section 2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DcMotor {
    /// Armature resistance Ra, ohm.
    pub resistance: f64,
    /// Armature inductance La, H; `None` when `armature_inductance` is off
    /// (the current is then quasi-static).
    pub inductance: Option<f64>,
    /// Torque and back-EMF constant Ka, N m/A = V s/rad.
    pub torque_constant: f64,
}

impl DcMotor {
    /// di/dt of the inductance's constitutive law, La di/dt = V - Ra i - Ka W
    /// (docs/model.md section 4); zero when the current is quasi-static (the
    /// state then carries no information).
    pub fn current_rate(&self, voltage: f64, current: f64, relative_speed: f64) -> f64 {
        match self.inductance {
            Some(la) => {
                (voltage - self.resistance * current - self.torque_constant * relative_speed) / la
            }
            None => 0.0,
        }
    }

    /// The armature current: the state when inductive, else the
    /// quasi-static i = (V - Ka W)/Ra.
    pub fn current(&self, state_current: f64, voltage: f64, relative_speed: f64) -> f64 {
        match self.inductance {
            Some(_) => state_current,
            None => (voltage - self.torque_constant * relative_speed) / self.resistance,
        }
    }

    /// The gyrator's torque on the rotor, Ka i.
    pub fn torque(&self, current: f64) -> f64 {
        self.torque_constant * current
    }

    /// Power dissipated in the armature resistance, Ra i^2.
    pub fn resistive_loss(&self, current: f64) -> f64 {
        self.resistance * current * current
    }

    /// Magnetic energy La i^2 / 2 (zero when quasi-static).
    pub fn magnetic_energy(&self, current: f64) -> f64 {
        self.inductance
            .map_or(0.0, |la| 0.5 * la * current * current)
    }
}
