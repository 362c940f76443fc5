//! The step-size controller shared by the Rosenbrock integrators (Rodas4
//! in `rosenbrock.rs`, the W-method ROS34PW2 in `wmethod.rs`): the
//! standard controller `h_new = h * SAFETY * err^(-1/(q+1))` combined with
//! Gustafsson's predictive one (Hairer-Wanner II, Sect. IV.8, as in
//! `rodas.f`), with `rodas.f`'s constants. Each integrator passes its own
//! root `x^(1/(q+1))` (`q` the order of its embedded solution), so the
//! arithmetic is the one each had on its own.

use super::IntegratorMemory;

/// Safety factor of the step-size controller (`rodas.f`: `SAFE = 0.9`).
pub(super) const SAFETY: f64 = 0.9;
/// Largest growth of the step from one step to the next (`rodas.f`: 6).
pub(super) const MAX_GROWTH: f64 = 6.0;
/// Largest shrink factor after a rejection (`rodas.f`: 1/5).
pub(super) const MAX_SHRINK: f64 = 0.2;
/// Floor of the previous error in Gustafsson's controller (`rodas.f`).
const MIN_PREVIOUS_ERROR: f64 = 1e-2;

/// Divisor `h / h_new` of the standard controller for the error norm
/// `err`, `root(err) / SAFETY` limited to `[1/MAX_GROWTH, 1/MAX_SHRINK]`.
#[inline(always)]
pub(super) fn step_divisor(err: f64, root: impl Fn(f64) -> f64) -> f64 {
    (root(err) / SAFETY).clamp(1.0 / MAX_GROWTH, 1.0 / MAX_SHRINK)
}

/// Next step after an accepted step of size `h` with error `err`: the
/// standard and the predictive controller's proposals, the smaller wins,
/// and no growth after a rejection of this step. Updates the controller
/// history in `memory`.
#[inline(always)]
pub(super) fn accepted_step(
    memory: &mut IntegratorMemory,
    h: f64,
    err: f64,
    after_rejection: bool,
    root: impl Fn(f64) -> f64,
) -> f64 {
    let mut divisor = step_divisor(err, &root);
    let (h_prev, err_prev) = (memory.previous_step, memory.previous_error);
    if h_prev.is_finite() && h_prev > 0.0 && err_prev.is_finite() && err_prev > 0.0 {
        let gustafsson = (h_prev / h) * root(err * err / err_prev) / SAFETY;
        divisor = divisor.max(gustafsson.clamp(1.0 / MAX_GROWTH, 1.0 / MAX_SHRINK));
    }
    memory.previous_step = h;
    memory.previous_error = err.max(MIN_PREVIOUS_ERROR);
    let h_new = h / divisor;
    if after_rejection {
        h_new.min(h)
    } else {
        h_new
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The root of an embedded order 3 (Rodas4's `q + 1 = 4`).
    fn fourth_root(x: f64) -> f64 {
        x.powf(0.25)
    }

    #[test]
    fn controller_limits_and_no_growth_after_rejection() {
        let mut m = IntegratorMemory::default();
        // Zero error: growth limited to MAX_GROWTH.
        assert_eq!(
            accepted_step(&mut m, 1.0, 0.0, false, fourth_root),
            MAX_GROWTH
        );
        let mut m = IntegratorMemory::default();
        // Same, but after a rejection: no growth.
        assert_eq!(accepted_step(&mut m, 1.0, 0.0, true, fourth_root), 1.0);
        // Rejection with a huge error: shrink limited to MAX_SHRINK.
        assert_eq!(1.0 / step_divisor(1e30, fourth_root), MAX_SHRINK);
        // err = 1: h_new = SAFETY * h (standard controller, no history).
        let mut m = IntegratorMemory::default();
        let h = accepted_step(&mut m, 2.0, 1.0, false, fourth_root);
        assert!((h - 2.0 * SAFETY).abs() < 1e-15);
        assert_eq!((m.previous_step, m.previous_error), (2.0, 1.0));
        // Gustafsson: error growing from 0.01 to 0.5 at equal h predicts a
        // smaller step than the standard controller would.
        let mut m = IntegratorMemory {
            next_step: 1.0,
            previous_step: 1.0,
            previous_error: 0.01,
        };
        let standard = 1.0 / step_divisor(0.5, fourth_root);
        let predictive = accepted_step(&mut m, 1.0, 0.5, false, fourth_root);
        assert!(predictive < standard, "{predictive} vs {standard}");
    }

    #[test]
    fn the_root_sets_the_standard_controllers_exponent() {
        // err = 2^(q+1) with root x^(1/(q+1)): h_new = SAFETY h / 2.
        let cube_root = |x: f64| x.cbrt();
        assert!((1.0 / step_divisor(8.0, cube_root) - SAFETY / 2.0).abs() < 1e-15);
        assert!((1.0 / step_divisor(16.0, fourth_root) - SAFETY / 2.0).abs() < 1e-15);
    }
}
