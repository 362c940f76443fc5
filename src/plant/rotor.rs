//! A rotor: its spin inertia (an I element whose momentum h is a state),
//! the thrust it produces (bond-graph paper eqs. 6-9, F = C w|w| with a coefficient per
//! direction of rotation), the aerodynamic drag on it (an R element,
//! D = Cd w|w|, bond-graph paper section 2.3 and eqs. 4-5) and the bearing's viscous friction
//! (an R element on the relative speed); bond-graph paper Figures 17 (main) and 18
//! (tail) are the rotor bond graphs these reduce. The rotor-beam 0-junction that
//! joins it to the beam lives in [`super::beam`], where the relative speed
//! is formed.

/// One rotor's parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rotor {
    /// Spin inertia J (Jmrz or Jtry), kg m^2.
    pub spin_inertia: f64,
    /// Thrust coefficient for w >= 0, N s^2/rad^2.
    pub thrust_forward: f64,
    /// Thrust coefficient for w < 0 (equal to the forward one when
    /// `thrust_asymmetry` is off).
    pub thrust_reverse: f64,
    /// Drag coefficient Cd, N m s^2/rad^2; `None` when `rotor_drag` is off.
    pub drag: Option<f64>,
    /// Bearing viscous friction Cv, N m s/rad.
    pub bearing_friction: f64,
}

impl Rotor {
    /// Absolute spin speed w = h / J (the I element's constitutive law).
    pub fn spin(&self, momentum: f64) -> f64 {
        momentum / self.spin_inertia
    }

    /// Thrust F = C(w) w|w|, N.
    pub fn thrust(&self, spin: f64) -> f64 {
        let c = if spin >= 0.0 {
            self.thrust_forward
        } else {
            self.thrust_reverse
        };
        c * spin * spin.abs()
    }

    /// Aerodynamic drag torque D = Cd w|w|, N m (zero when off).
    pub fn drag_torque(&self, spin: f64) -> f64 {
        self.drag.map_or(0.0, |cd| cd * spin * spin.abs())
    }

    /// Bearing friction torque Cv W on the relative speed W, N m.
    pub fn bearing_torque(&self, relative_speed: f64) -> f64 {
        self.bearing_friction * relative_speed
    }

    /// Kinetic energy of the spin, h^2 / (2 J).
    pub fn kinetic_energy(&self, momentum: f64) -> f64 {
        0.5 * momentum * momentum / self.spin_inertia
    }
}
