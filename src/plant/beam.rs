//! The beam: the inertia field of the two-degree-of-freedom rigid body
//! (pitch theta about y_b, yaw psi about Z), its gravity, and the
//! rotor-beam 0-junctions that couple the rotors' spin momenta into it.
//!
//! The bond-graph paper builds the beam from 6-DOF Euler junction structures
//! (Mukherjee, Karmakar and Samantaray's bond-graph book (ch. 5) section 5.5; the bond-graph paper Figure 12, the support beam, with the
//! coordinate transforms of Figures 10-11, eqs. 13-14, and the support
//! column of Figure 13) joined by stiff pads; with roll locked and the
//! pads made rigid (docs/model.md section 7) the junction structure reduces to
//! the I-field below, whose kinetic energy (docs/model.md section 4) is
//!
//! ```text
//! T = (p_theta + h_t)^2 / (2 I_y) + (p_psi - h_m cos theta)^2 / (2 J_psi(theta))
//!   + h_m^2 / (2 J_m) + h_t^2 / (2 J_t)
//! ```
//!
//! Its gyroscopic (GY of the Euler junction structure) and centrifugal
//! terms are the derivative of T in theta.

use super::parameters::Parameters;
use super::trig::sin_cos;

/// Inertias and gravity moments of the beam assembly, derived from the
/// parameters by docs/model.md section 3 (never stored as parameters).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Beam {
    /// Inertia about x_b at the pivot, kg m^2.
    pub ix: f64,
    /// Inertia about y_b (pitch) at the pivot, kg m^2.
    pub iy: f64,
    /// Inertia about z_b at the pivot, kg m^2.
    pub iz: f64,
    /// Gravity moment coefficient of sin(theta), N m.
    pub g1: f64,
    /// Gravity moment coefficient of cos(theta), N m.
    pub g2: f64,
    /// Lever of the main thrust about the pitch axis, m.
    pub lm: f64,
    /// Lever of the tail thrust about the yaw axis, m.
    pub lt: f64,
    /// Whether the rotor-beam 0-junctions (`reaction_torque`) are in the graph.
    pub rotor_coupling: bool,
}

/// The beam's flows, from its momenta and the rotors' (the I-field law).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamFlows {
    /// theta', rad/s.
    pub pitch_rate: f64,
    /// psi', rad/s.
    pub yaw_rate: f64,
    /// J_psi(theta), kg m^2.
    pub yaw_inertia: f64,
}

impl Beam {
    /// The composite inertias and gravity moments of docs/model.md section 3.
    /// The support beam's mass follows from Jby for a uniform rod of length
    /// lm + lt: m_beam = 12 Jby / (lm + lt)^2.
    pub fn new(p: &Parameters, rotor_coupling: bool) -> Self {
        let m_beam = support_beam_mass(p);
        let jmr_perp = 0.5 * (p.Jmrx + p.Jmry);
        let jtr_perp = 0.5 * (p.Jtrx + p.Jtrz);
        let counterweight_rod = p.mb * p.lcb * p.lcb / 3.0;
        let counterweight = p.mcb * p.lcb * p.lcb;
        let main_arm = (p.mm + p.mmr) * p.lm * p.lm;
        let tail_arm = (p.mt + p.mtr) * p.lt * p.lt;
        let beam_offset = m_beam * p.lb * p.lb;
        Beam {
            ix: p.Jmx
                + jmr_perp
                + p.Jtx
                + jtr_perp
                + p.Jbx
                + counterweight_rod
                + counterweight
                + p.Jcx,
            iy: main_arm
                + p.Jmy
                + jmr_perp
                + tail_arm
                + p.Jty
                + beam_offset
                + p.Jby
                + counterweight_rod
                + counterweight
                + p.Jcy,
            iz: main_arm + p.Jmz + tail_arm + p.Jtz + jtr_perp + beam_offset + p.Jbz + p.Jcz,
            g1: p.g * ((p.mm + p.mmr) * p.lm - (p.mt + p.mtr) * p.lt - m_beam * p.lb),
            g2: p.g * (p.mcb * p.lcb + p.mb * p.lcb / 2.0),
            lm: p.lm,
            lt: p.lt,
            rotor_coupling,
        }
    }

    /// J_psi(theta) = I_x sin^2 theta + I_z cos^2 theta.
    pub fn yaw_inertia(&self, theta: f64) -> f64 {
        self.yaw_inertia_at(sin_cos(theta))
    }

    /// [`Beam::yaw_inertia`] from `(sin theta, cos theta)`.
    pub fn yaw_inertia_at(&self, (s, c): (f64, f64)) -> f64 {
        self.ix * s * s + self.iz * c * c
    }

    /// theta' = (p_theta + h_t)/I_y and psi' = (p_psi - h_m cos theta)/J_psi
    /// (the rotor-beam 0-junctions, bond-graph paper Fig. 17/18); without the coupling
    /// the rotor momenta do not enter.
    pub fn flows(&self, theta: f64, p_theta: f64, p_psi: f64, h_m: f64, h_t: f64) -> BeamFlows {
        self.flows_at(sin_cos(theta), p_theta, p_psi, h_m, h_t)
    }

    /// [`Beam::flows`] from `(sin theta, cos theta)`.
    pub fn flows_at(
        &self,
        trig: (f64, f64),
        p_theta: f64,
        p_psi: f64,
        h_m: f64,
        h_t: f64,
    ) -> BeamFlows {
        let yaw_inertia = self.yaw_inertia_at(trig);
        let (pitch_momentum, yaw_momentum) = if self.rotor_coupling {
            (p_theta + h_t, p_psi - h_m * trig.1)
        } else {
            (p_theta, p_psi)
        };
        BeamFlows {
            pitch_rate: pitch_momentum / self.iy,
            yaw_rate: yaw_momentum / yaw_inertia,
            yaw_inertia,
        }
    }

    /// -dT/dtheta at fixed momenta: the centrifugal moment
    /// (I_x - I_z) psi'^2 sin cos and the main rotor's gyroscopic moment
    /// -h_m psi' sin theta (the Euler junction structure's GY, Mukherjee, Karmakar and Samantaray's bond-graph book (ch. 5)
    /// section 5.5).
    pub fn inertial_pitch_moment(&self, theta: f64, yaw_rate: f64, h_m: f64) -> f64 {
        self.inertial_pitch_moment_at(sin_cos(theta), yaw_rate, h_m)
    }

    /// [`Beam::inertial_pitch_moment`] from `(sin theta, cos theta)`.
    pub fn inertial_pitch_moment_at(&self, (s, c): (f64, f64), yaw_rate: f64, h_m: f64) -> f64 {
        let centrifugal = (self.ix - self.iz) * yaw_rate * yaw_rate * s * c;
        let gyroscopic = if self.rotor_coupling {
            -h_m * yaw_rate * s
        } else {
            0.0
        };
        centrifugal + gyroscopic
    }

    /// The gravity moment on pitch, -dV/dtheta = -G1 cos theta - G2 sin theta.
    pub fn gravity_moment(&self, theta: f64) -> f64 {
        self.gravity_moment_at(sin_cos(theta))
    }

    /// [`Beam::gravity_moment`] from `(sin theta, cos theta)`.
    pub fn gravity_moment_at(&self, (s, c): (f64, f64)) -> f64 {
        -self.g1 * c - self.g2 * s
    }

    /// Gravitational potential V(theta) = G1 sin theta - G2 cos theta.
    pub fn potential_energy(&self, theta: f64) -> f64 {
        let (s, c) = sin_cos(theta);
        self.g1 * s - self.g2 * c
    }

    /// Kinetic energy of the beam's own motion, (I_y theta'^2 + J_psi psi'^2)/2.
    pub fn kinetic_energy(&self, flows: &BeamFlows) -> f64 {
        0.5 * (self.iy * flows.pitch_rate.powi(2) + flows.yaw_inertia * flows.yaw_rate.powi(2))
    }

    /// The rest pitch angle at zero input: the minimum of V,
    /// theta0 = atan2(-G1, G2) (docs/model.md section 3).
    pub fn rest_pitch(&self) -> f64 {
        (-self.g1).atan2(self.g2)
    }
}

/// The support beam's mass, 12 Jby / (lm + lt)^2 (docs/model.md section 2).
pub fn support_beam_mass(p: &Parameters) -> f64 {
    12.0 * p.Jby / (p.lm + p.lt).powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn composite_values_match_model_md_section_3() {
        let p = Parameters::default();
        let b = Beam::new(&p, true);
        let close = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * b.abs();
        assert!(close(support_beam_mass(&p), 0.030415, 1e-4));
        assert!(close(b.ix, 0.0073411, 1e-4), "{}", b.ix);
        assert!(close(b.iy, 0.063093, 1e-4), "{}", b.iy);
        assert!(close(b.iz, 0.062187, 1e-4), "{}", b.iz);
        assert!(close(b.g1, 0.132455, 1e-5), "{}", b.g1);
        assert!(close(b.g2, 0.165913, 1e-5), "{}", b.g2);
        assert!((b.rest_pitch() + 0.6737).abs() < 1e-4);
    }
}
