//! The interface (power amplifier) between the controller's command U and
//! the motor voltage: a modulated effort source after a static gain,
//! bond-graph paper section 2.2 and Figures 3-5 (a 4th-order polynomial per motor; docs/model.md
//! section 2 gives the coefficients that meet the bond-graph paper's surviving ranges).

/// The command range of the rig's amplifiers, V (docs/model.md section 2).
pub const COMMAND_LIMIT: f64 = 2.5;

/// Clamps a command to [-2.5, 2.5] V, as the rig's amplifier saturates.
/// Returns the clamped value and whether clamping happened.
pub fn clamp_command(u: f64) -> (f64, bool) {
    let clamped = u.clamp(-COMMAND_LIMIT, COMMAND_LIMIT);
    (clamped, clamped != u)
}

/// V = c1 U + c2 U^2 + c3 U^3 + c4 U^4 (bond-graph paper section 2.2), or its linear
/// term alone when the `interface_nonlinearity` effect is off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InterfaceGain {
    /// c1..c4.
    pub coefficients: [f64; 4],
    /// Whether the terms of order 2..4 take part.
    pub nonlinear: bool,
}

impl InterfaceGain {
    /// The motor voltage for command `u` (already clamped), V.
    pub fn voltage(&self, u: f64) -> f64 {
        let [c1, c2, c3, c4] = self.coefficients;
        if self.nonlinear {
            u * (c1 + u * (c2 + u * (c3 + u * c4)))
        } else {
            c1 * u
        }
    }

    /// dV/dU at command `u` (already clamped): c1 + 2 c2 U + 3 c3 U^2 +
    /// 4 c4 U^3, or c1 when linear.
    pub fn slope(&self, u: f64) -> f64 {
        let [c1, c2, c3, c4] = self.coefficients;
        if self.nonlinear {
            c1 + u * (2.0 * c2 + u * (3.0 * c3 + u * 4.0 * c4))
        } else {
            c1
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_polynomials_meet_the_papers_ranges() {
        // Bond-graph paper section 2.2: U in [-2.5, 2.5] maps to about [-12.67, 17.58] V
        // (main) and [-12.28, 12.71] V (tail).
        let main = InterfaceGain {
            coefficients: [6.5, 0.3928, -0.072, 0.0],
            nonlinear: true,
        };
        let tail = InterfaceGain {
            coefficients: [5.3, 0.0344, -0.0483, 0.0],
            nonlinear: true,
        };
        for (gain, lo, hi) in [(main, -12.67, 17.58), (tail, -12.28, 12.71)] {
            assert!(
                (gain.voltage(-2.5) - lo).abs() < 0.1,
                "{}",
                gain.voltage(-2.5)
            );
            assert!(
                (gain.voltage(2.5) - hi).abs() < 0.1,
                "{}",
                gain.voltage(2.5)
            );
        }
        let linear = InterfaceGain {
            nonlinear: false,
            ..main
        };
        assert_eq!(linear.voltage(2.0), 13.0);
        assert_eq!(clamp_command(3.0), (2.5, true));
        assert_eq!(clamp_command(-1.0), (-1.0, false));
    }
}
