//! The flat cable: a nonlinear C element on the yaw 1-junction, with
//! stiffness K(psi) = K3|psi|^3 + K2|psi|^2 + K1|psi| + K0 (bond-graph paper section
//! 2.4, eq. 10, signs restored in docs/model.md section 2: the paper says the
//! stiffness falls up to about 1.4 rad and rises after, which these signs
//! give, with the minimum at 1.36 rad).

/// The cable's stiffness coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlatCable {
    /// [K3, K2, K1, K0].
    pub coefficients: [f64; 4],
}

impl FlatCable {
    /// Local stiffness K(psi), N m/rad.
    pub fn stiffness(&self, psi: f64) -> f64 {
        let [k3, k2, k1, k0] = self.coefficients;
        let a = psi.abs();
        ((k3 * a + k2) * a + k1) * a + k0
    }

    /// Restoring torque M(psi) = sign(psi) integral_0^|psi| K(s) ds, N m;
    /// it acts as -M on the yaw axis.
    pub fn torque(&self, psi: f64) -> f64 {
        let [k3, k2, k1, k0] = self.coefficients;
        let a = psi.abs();
        psi * (((k3 / 4.0 * a + k2 / 3.0) * a + k1 / 2.0) * a + k0)
    }

    /// Stored energy integral_0^psi M(s) ds, J.
    pub fn energy(&self, psi: f64) -> f64 {
        let [k3, k2, k1, k0] = self.coefficients;
        let a = psi.abs();
        a * a * (((k3 / 20.0 * a + k2 / 12.0) * a + k1 / 6.0) * a + k0 / 2.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torque_is_the_integral_of_stiffness_and_energy_of_torque() {
        let cable = FlatCable {
            coefficients: [0.0046, -0.0016, -0.021, 0.032],
        };
        // Simpson's rule, independent of the closed forms.
        let simpson = |f: &dyn Fn(f64) -> f64, b: f64| {
            let n = 2000;
            let h = b / n as f64;
            (0..=n)
                .map(|k| {
                    let w = if k == 0 || k == n {
                        1.0
                    } else if k % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    w * f(k as f64 * h)
                })
                .sum::<f64>()
                * h
                / 3.0
        };
        for psi in [0.3, 1.36, 2.5] {
            let m = simpson(&|s| cable.stiffness(s), psi);
            assert!((cable.torque(psi) - m).abs() < 1e-12);
            assert!((cable.torque(-psi) + m).abs() < 1e-12);
            let e = simpson(&|s| cable.torque(s), psi);
            assert!((cable.energy(psi) - e).abs() < 1e-12);
            assert!((cable.energy(-psi) - e).abs() < 1e-12);
        }
        // docs/model.md: K falls until |psi| = 1.36 rad and rises after.
        assert!(cable.stiffness(1.2) > cable.stiffness(1.36));
        assert!(cable.stiffness(1.5) > cable.stiffness(1.36));
    }
}
