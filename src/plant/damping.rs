//! Bearing losses of the beam: viscous R elements (r_theta, r_psi; bond-graph paper
//! section 2.5, eqs. 11-12, whose garbled text shows a sign(); docs/model.md
//! reads them as linear viscous torques, which this follows) and the
//! optional dry (Coulomb) friction, smoothed as Fc tanh(rate / w_c) so the
//! right-hand side stays differentiable for the stiff solver.

/// A linear R element: torque r * rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViscousDamping {
    /// r, N m s/rad.
    pub coefficient: f64,
}

impl ViscousDamping {
    /// Resisting torque r * rate, N m.
    pub fn torque(&self, rate: f64) -> f64 {
        self.coefficient * rate
    }
}

/// A smoothed Coulomb friction R element: torque Fc tanh(rate / w_c).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoulombFriction {
    /// Friction torque Fc, N m.
    pub torque_level: f64,
    /// Rate scale w_c, rad/s.
    pub rate_scale: f64,
}

impl CoulombFriction {
    /// Resisting torque Fc tanh(rate / w_c), N m.
    pub fn torque(&self, rate: f64) -> f64 {
        self.torque_level * (rate / self.rate_scale).tanh()
    }
}
