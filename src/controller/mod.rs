//! The bond-graph paper's PID controller (section 4, Fig. 29; Table 2 gains),
//! discretized at the communication step: the law of `TRMS_PID.fmu` (see
//! [`crate::fmi2::pid`]) and of the closed-loop benchmark, written once.
//!
//! Per axis, Fig. 29's `Kp + Ki/s + Kd s/(Tf s + 1)` on the error
//! `e = reference - measured`, plus a feed-forward `u0` (the command that
//! holds the operating point), clamped to `+-u_max` (the amplifiers'
//! 2.5 V):
//! - the derivative of the error through the first-order filter of time
//!   constant `Tf` (the bond-graph paper's `C`), by backward Euler over the time `h`
//!   since the previous sample: `D = (Tf D_prev + Kd (e - e_prev)) / (Tf + h)`
//!   (stable for every `h`), zero at the first sample;
//! - `v = u0 + Kp e + I + D`, `u = clamp(v, -u_max, u_max)`;
//! - the integral over the coming step `h` by forward Euler, with
//!   back-calculation anti-windup (Astrom and Hagglund, *Advanced PID
//!   control*, 2006, section 3.5): `I += h (Ki e + (u - v)/Tt)`, tracking
//!   time `Tt` (their rule of thumb `sqrt(Ti Td) = sqrt(Kd/Ki)`, the
//!   default). A continuous map of the measurements, unlike conditional
//!   integration: two runs that differ by 1e-9 rad cannot flip a branch and
//!   part by a whole integration step, so a closed loop's sensitivity
//!   measures the plant's integration, not the controller's switches.
//!
//! The output at a sample is a function of that sample's error (direct
//! feedthrough through Kp and the derivative) and of the state left by the
//! previous samples; [`Axis::advance`] then moves the state over the step.

/// The amplifiers' command range, V (docs/model.md: +-2.5 V).
pub const LIMIT: f64 = 2.5;
/// The derivative filter time constant, s: the bond-graph paper's `C`, which the
/// paper does not give. 1 ms, from the closed loop's poles (docs/model.md's
/// plant linearized at pitch -0.2 rad, `trms linearize`, with Fig. 29's
/// continuous PID and Table 2's gains): the largest real part is -0.28 /s
/// at Tf = 1 ms, -0.19 /s at 10 ms, and +0.20 /s at 50 ms (unstable: a
/// pitch oscillation at 0.66 Hz grows); sampled at 10 ms with a step's
/// delay the margin shrinks further (see the README's closed-loop section).
pub const FILTER: f64 = 0.001;
/// The default feed-forward on Um, V: puts the pitch loop near its
/// operating point (the rest state needs 0 V, pitch -0.2 rad about 1.4 V).
pub const FEED_FORWARD: f64 = 0.9;

/// One axis' tuning: gains, filter, anti-windup, feed-forward.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// Proportional gain, V/rad.
    pub kp: f64,
    /// Integral gain, V/(rad s).
    pub ki: f64,
    /// Derivative gain, V s/rad.
    pub kd: f64,
    /// Derivative filter time constant, s (> 0).
    pub tf: f64,
    /// Anti-windup tracking time, s (> 0).
    pub tt: f64,
    /// Feed-forward added before the clamp, V.
    pub u0: f64,
}

/// Astrom and Hagglund's tracking time `sqrt(Ti Td)`, `Ti = Kp/Ki`,
/// `Td = Kd/Kp`.
pub fn tracking_time(kp: f64, ki: f64, kd: f64) -> f64 {
    ((kp / ki) * (kd / kp)).sqrt()
}

impl Gains {
    /// Gains with the default filter and tracking time and no feed-forward.
    pub fn new(kp: f64, ki: f64, kd: f64) -> Gains {
        Gains {
            kp,
            ki,
            kd,
            tf: FILTER,
            tt: tracking_time(kp, ki, kd),
            u0: 0.0,
        }
    }

    /// The pitch loop of Table 2 (Kp 5, Ki 8, Kd 10) with the feed-forward
    /// [`FEED_FORWARD`].
    pub fn pitch() -> Gains {
        Gains {
            u0: FEED_FORWARD,
            ..Gains::new(5.0, 8.0, 10.0)
        }
    }

    /// The yaw loop of Table 2 (Kp 4, Ki 3, Kd 5).
    pub fn yaw() -> Gains {
        Gains::new(4.0, 3.0, 5.0)
    }

    /// Checks every value: gains finite and >= 0, Tf and Tt finite and
    /// > 0, u0 finite. The error names the field.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v, positive) in [
            ("Kp", self.kp, false),
            ("Ki", self.ki, false),
            ("Kd", self.kd, false),
            ("Tf", self.tf, true),
            ("Tt", self.tt, true),
        ] {
            let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
            if !ok {
                return Err(format!(
                    "{name} = {v} is refused: it must be finite and {}",
                    if positive { "> 0" } else { ">= 0" }
                ));
            }
        }
        if !self.u0.is_finite() {
            return Err(format!("u0 = {} is not finite", self.u0));
        }
        Ok(())
    }
}

/// One axis' memory: plain data (saved as it is in FMU states).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Axis {
    /// The integral term I, V.
    pub integral: f64,
    /// The filtered derivative term D at the previous sample, V.
    pub derivative: f64,
    /// The previous sample's error and the time since it, s (None before
    /// the first sample).
    pub previous: Option<(f64, f64)>,
}

/// The command at one sample and its parts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// The clamped command u, V.
    pub u: f64,
    /// The unclamped command v, V.
    pub unclamped: f64,
    /// The derivative term at this sample, V.
    pub derivative: f64,
}

impl Axis {
    /// The command for error `e` now (the state is not changed).
    pub fn command(&self, g: &Gains, limit: f64, e: f64) -> Command {
        let derivative = match self.previous {
            Some((p, h)) => (g.tf * self.derivative + g.kd * (e - p)) / (g.tf + h),
            None => 0.0,
        };
        let unclamped = g.u0 + g.kp * e + self.integral + derivative;
        Command {
            u: unclamped.clamp(-limit, limit),
            unclamped,
            derivative,
        }
    }

    /// Moves the state over a step of `h` from a sample with error `e`;
    /// returns that sample's command.
    pub fn advance(&mut self, g: &Gains, limit: f64, e: f64, h: f64) -> Command {
        let c = self.command(g, limit, e);
        self.integral += h * (g.ki * e + (c.u - c.unclamped) / g.tt);
        self.derivative = c.derivative;
        self.previous = Some((e, h));
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Below saturation, a constant error e from the first sample on gives
    /// u0 + Kp e + k h Ki e at sample k: the integral grows linearly and the
    /// derivative stays 0 (the error never changes).
    #[test]
    fn constant_error_integrates_linearly() {
        let g = Gains::pitch();
        let (e, h) = (0.01, 0.01);
        let mut a = Axis::default();
        for k in 0..100 {
            let c = a.advance(&g, LIMIT, e, h);
            let expected = g.u0 + g.kp * e + k as f64 * h * g.ki * e;
            assert!(
                (c.u - expected).abs() < 1e-12,
                "k {k}: {} vs {expected}",
                c.u
            );
            assert_eq!(c.derivative, 0.0);
        }
    }

    /// An error step from 0 to e at sample 1: D jumps to Kd e/(Tf + h) and
    /// decays by Tf/(Tf + h) per sample (backward Euler of Tf D' + D =
    /// Kd e').
    #[test]
    fn derivative_filter_decays_geometrically() {
        let g = Gains::yaw();
        let (e, h) = (0.001, 0.01);
        let mut a = Axis::default();
        a.advance(&g, LIMIT, 0.0, h);
        let mut expected = g.kd * e / (g.tf + h);
        for k in 1..50 {
            let c = a.advance(&g, LIMIT, e, h);
            assert!(
                (c.derivative - expected).abs() < 1e-12 * expected.abs().max(1.0),
                "k {k}"
            );
            expected *= g.tf / (g.tf + h);
        }
    }

    /// Saturated, the integral tracks: with a constant large error the
    /// unclamped command settles where Ki e = (v - u)/Tt, i.e. v = u_max +
    /// Ki e Tt, instead of growing without bound.
    #[test]
    fn anti_windup_bounds_the_integral() {
        let g = Gains::pitch();
        let (e, h) = (1.0, 0.01);
        let mut a = Axis::default();
        let mut c = a.advance(&g, LIMIT, e, h);
        for _ in 0..100_000 {
            c = a.advance(&g, LIMIT, e, h);
        }
        assert_eq!(c.u, LIMIT);
        let settled = LIMIT + g.ki * e * g.tt;
        assert!((c.unclamped - settled).abs() < 1e-9, "{c:?} vs {settled}");
    }

    #[test]
    fn refuses_bad_gains() {
        assert!(Gains::pitch().validate().is_ok());
        let bad = [
            Gains {
                kp: -1.0,
                ..Gains::pitch()
            },
            Gains {
                ki: f64::NAN,
                ..Gains::pitch()
            },
            Gains {
                tf: 0.0,
                ..Gains::pitch()
            },
            Gains {
                tt: f64::INFINITY,
                ..Gains::pitch()
            },
            Gains {
                u0: f64::NAN,
                ..Gains::pitch()
            },
        ];
        for g in bad {
            assert!(g.validate().is_err(), "{g:?}");
        }
    }
}
