//! Stiff ODE integration for the plant: the L-stable, stiffly accurate
//! Rosenbrock method Rodas4 with an embedded order-3 error estimate
//! (Hairer & Wanner, *Solving ODEs II*, Sect. IV.7 and VI.4; coefficients
//! of `rodas.f`), on fixed-size stack vectors.
//!
//! Why hand-written: the plant is an 8-state stiff ODE (stiffness ratio
//! about 1e4) that must be advanced in about a microsecond per 10 ms
//! communication step with no heap allocation. Everything here works on
//! `SVector<f64, N>` / `SMatrix<f64, N, N>` (const generic `N`), so
//! [`Rosenbrock::integrate`] allocates nothing.

use nalgebra::{SMatrix, SVector};

mod controller;
mod lu;
mod rosenbrock;
mod sparse_lu;
mod split;
mod tableau;
mod wmethod;

pub use rosenbrock::{DenseStep, Rosenbrock};
pub use split::{ExponentialSplit, FastMode, FastSlot, QuasiStatic, SplitSystem};
pub use wmethod::{KeptJacobian, WMethod, KEEP_STEP_GROWTH, MAX_JACOBIAN_AGE, SAME_STEP};

/// Lower floor (in units of the variable) inside the finite-difference
/// increment `sqrt(eps * max(FD_FLOOR, |v|))`, as in Hairer's `radau5.f`
/// and `rodas.f`.
const FD_FLOOR: f64 = 1e-5;

/// Finite-difference increment for a variable of value `v`:
/// `sqrt(eps * max(1e-5, |v|))` (Hairer's choice in `radau5.f`/`rodas.f`).
/// For `|v| = 1` it is `1.5e-8` (optimal for forward differences); it
/// shrinks like `sqrt(|v|)` for small values so that zero-valued states
/// still get a usable increment (`4.7e-11`).
fn fd_increment(v: f64) -> f64 {
    (f64::EPSILON * v.abs().max(FD_FLOOR)).sqrt()
}

/// An ODE `x' = f(t, x)` of fixed size `N`.
///
/// Only [`OdeSystem::rhs`] is required. Rosenbrock methods need the exact
/// Jacobian at each step start (Hairer-Wanner II, Sect. IV.7: the order
/// conditions assume `J = f_x(t0, x0)`), so systems that can should
/// override [`OdeSystem::jacobian`] with the analytic one; the default is a
/// forward-difference approximation (N extra `rhs` calls, about 8 correct
/// digits).
pub trait OdeSystem<const N: usize> {
    /// The right-hand side `f(t, x)`. May return non-finite values; the
    /// integrator rejects such steps (see [`Rosenbrock::integrate`]).
    fn rhs(&self, t: f64, x: &SVector<f64, N>) -> SVector<f64, N>;

    /// `df/dx` at `(t, x)`; `fx = f(t, x)` is already computed.
    ///
    /// Default: forward differences, column `j` from
    /// `(f(t, x + delta_j e_j) - fx) / delta_j` with
    /// `delta_j = sqrt(eps * max(1e-5, |x_j|))` (the increment of Hairer's
    /// `radau5.f`; the increment is rounded so that `x_j + delta_j` is
    /// exact). Costs `N` calls of [`OdeSystem::rhs`]. Override for badly
    /// scaled states or when an analytic Jacobian is available.
    fn jacobian(&self, t: f64, x: &SVector<f64, N>, fx: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        let mut jac = SMatrix::<f64, N, N>::zeros();
        let mut xp = *x;
        for j in 0..N {
            let xj = x[j];
            xp[j] = xj + fd_increment(xj);
            let delta = xp[j] - xj;
            let fp = self.rhs(t, &xp);
            jac.set_column(j, &((fp - fx) / delta));
            xp[j] = xj;
        }
        jac
    }

    /// [`OdeSystem::jacobian`] written into `jac`, which holds what this
    /// method wrote at the integrator's previous step start (zeros before
    /// the first). Default: `*jac = self.jacobian(t, x, fx)`. A system
    /// whose Jacobian has a fixed sparsity pattern (the same structural
    /// nonzeros at every state) may write only those entries: the others
    /// stay zero. That saves zeroing and copying the whole matrix at every
    /// step (for the 61-state bond-graph TRMS, 30 KB each: about 60,000
    /// instructions per step).
    fn jacobian_into(
        &self,
        t: f64,
        x: &SVector<f64, N>,
        fx: &SVector<f64, N>,
        jac: &mut SMatrix<f64, N, N>,
    ) {
        *jac = self.jacobian(t, x, fx);
    }

    /// `df/dt` at `(t, x)` for non-autonomous systems (e.g. inputs ramped
    /// within a step); `fx = f(t, x)` is already computed. It enters the
    /// stages as `h gamma_i f_t` (Hairer-Wanner II, Sect. IV.7, the
    /// non-autonomous form of eq. (7.4)).
    ///
    /// Default: forward difference `(f(t + delta, x) - fx) / delta` with
    /// `delta = sqrt(eps * max(1e-5, |t|))` (as in `rodas.f`), one call of
    /// [`OdeSystem::rhs`]. Autonomous systems should override it to return
    /// zeros.
    fn time_derivative(
        &self,
        t: f64,
        x: &SVector<f64, N>,
        fx: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        let tp = t + fd_increment(t);
        let delta = tp - t;
        (self.rhs(tp, x) - fx) / delta
    }
}

/// Accuracy and effort settings of [`Rosenbrock`].
///
/// A step is accepted when the weighted RMS norm of the local error
/// estimate, with weights `atol_i + rtol * max(|x_i|, |x_new_i|)`
/// (Hairer-Nørsett-Wanner I, Sect. II.4), is at most 1; the estimate is
/// first passed through Shampine's stiff filter `(I - h gamma J)^-1`
/// (Hairer-Wanner II, Sect. IV.8, eq. (8.20)), which leaves non-stiff
/// components' estimates unchanged to leading order and discounts those
/// of stiff, strongly damped ones.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverSettings<const N: usize> {
    /// Relative tolerance; valid range `[1e-12, 1e-2]`. Default `1e-6`.
    pub rtol: f64,
    /// Per-component absolute tolerance, each finite and `> 0`. Default
    /// `1e-6` for every component.
    pub atol: SVector<f64, N>,
    /// Upper bound of the internal step (`> 0`, may be `+inf`, the
    /// default). Never exceeded, not even by the last step of a call.
    pub max_step: f64,
    /// Guard against stalls: at most this many step attempts (accepted
    /// plus rejected) per call of [`Rosenbrock::integrate`], `>= 1`.
    /// Default `100_000`.
    pub max_steps_per_call: usize,
}

impl<const N: usize> Default for SolverSettings<N> {
    /// `rtol = 1e-6`, `atol_i = 1e-6`, `max_step = +inf`,
    /// `max_steps_per_call = 100_000`.
    fn default() -> Self {
        Self {
            rtol: 1e-6,
            atol: SVector::repeat(1e-6),
            max_step: f64::INFINITY,
            max_steps_per_call: 100_000,
        }
    }
}

/// Starting step size, Hairer-Nørsett-Wanner I, Sect. II.4 ("Starting
/// step size"), shared by Rodas4 and the exponential split: with
/// `d0 = |x0|`, `d1 = |f0|` (weighted RMS norms over the components that
/// `counted` selects, divided by `N`; weights `atol_i + rtol |x0_i|`),
/// `h0 = 0.01 d0/d1` (or `1e-6` if either is below `1e-5`); one explicit
/// Euler step gives `f1 = rhs_at(h0, x0 + h0 f0)` and
/// `d2 = |f1 - f0| / h0`; `h1 = root(0.01 / max(d1, d2))`, `root` being
/// the method's `(.)^(1/(q+1))` for its error estimate of order `q + 1`
/// (or `max(1e-6, 1e-3 h0)` if `max(d1, d2) <= 1e-15`); the result is
/// `min(100 h0, h1)`, capped by `max_step` and `span`. A non-finite `f1`
/// (`d2` NaN or infinite) gives no information: the result is then `h0`,
/// which the error control corrects.
pub(crate) fn starting_step<const N: usize>(
    settings: &SolverSettings<N>,
    x: &SVector<f64, N>,
    f0: &SVector<f64, N>,
    span: f64,
    counted: impl Fn(usize) -> bool,
    root: impl Fn(f64) -> f64,
    rhs_at: impl FnOnce(f64, &SVector<f64, N>) -> SVector<f64, N>,
) -> f64 {
    let s = settings;
    let norm = |v: &SVector<f64, N>| -> f64 {
        let mut sum = 0.0;
        for i in (0..N).filter(|&i| counted(i)) {
            let r = v[i] / (s.atol[i] + s.rtol * x[i].abs());
            sum += r * r;
        }
        (sum / N as f64).sqrt()
    };
    let cap = s.max_step.min(span);
    let (d0, d1) = (norm(x), norm(f0));
    let h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    }
    .min(cap);
    let f1 = rhs_at(h0, &(x + f0 * h0));
    let d2 = norm(&(f1 - f0)) / h0;
    let d12 = d1.max(d2);
    let h1 = if d12 <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        root(0.01 / d12)
    };
    let h = (100.0 * h0).min(h1).min(cap);
    if h.is_finite() && h > 0.0 {
        h
    } else {
        h0
    }
}

/// Smallest accepted relative tolerance (below it the error estimate is
/// dominated by rounding).
pub const MIN_RTOL: f64 = 1e-12;
/// Largest accepted relative tolerance (above it the step-size controller's
/// asymptotic error model is meaningless).
pub const MAX_RTOL: f64 = 1e-2;

impl<const N: usize> SolverSettings<N> {
    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), SolverError> {
        check_rtol(self.rtol)?;
        if let Some((index, &value)) = self
            .atol
            .iter()
            .enumerate()
            .find(|(_, a)| !(a.is_finite() && **a > 0.0))
        {
            return Err(SolverError::InvalidAbsoluteTolerance { index, value });
        }
        if self.max_step.is_nan() || self.max_step <= 0.0 {
            return Err(SolverError::InvalidMaxStep {
                max_step: self.max_step,
            });
        }
        if self.max_steps_per_call == 0 {
            return Err(SolverError::InvalidStepLimit);
        }
        Ok(())
    }
}

/// Whether the interval `[t0, t_end]` has a positive length: `Ok(true)`,
/// or `Ok(false)` when it is empty (`t_end == t0`); a bound that is not
/// finite or `t_end < t0` is [`SolverError::InvalidInterval`]. The one
/// check of the Rosenbrock integrators' entry points (one that cannot take
/// an empty interval refuses `Ok(false)` too).
fn check_interval(t0: f64, t_end: f64) -> Result<bool, SolverError> {
    if t0.is_finite() && t_end.is_finite() && t_end >= t0 {
        Ok(t_end > t0)
    } else {
        Err(SolverError::InvalidInterval { t0, t_end })
    }
}

/// `Ok` when `rtol` lies in `[MIN_RTOL, MAX_RTOL]` (NaN fails).
fn check_rtol(rtol: f64) -> Result<(), SolverError> {
    if (MIN_RTOL..=MAX_RTOL).contains(&rtol) {
        Ok(())
    } else {
        Err(SolverError::InvalidTolerance { rtol })
    }
}

/// Why a setting was refused or an integration failed. On every error from
/// [`Rosenbrock::integrate`] the caller's state is left unchanged.
#[derive(thiserror::Error, Debug, Clone, PartialEq)]
pub enum SolverError {
    /// The relative tolerance is NaN or outside `[1e-12, 1e-2]`.
    #[error("relative tolerance {rtol} is outside [1e-12, 1e-2]")]
    InvalidTolerance {
        /// The refused value.
        rtol: f64,
    },
    /// An absolute tolerance is not finite and positive.
    #[error("absolute tolerance atol[{index}] = {value} is not finite and positive")]
    InvalidAbsoluteTolerance {
        /// Component index.
        index: usize,
        /// The refused value.
        value: f64,
    },
    /// `max_step` is not positive (or NaN).
    #[error("maximum step {max_step} is not positive")]
    InvalidMaxStep {
        /// The refused value.
        max_step: f64,
    },
    /// `max_steps_per_call` is zero.
    #[error("max_steps_per_call must be at least 1")]
    InvalidStepLimit,
    /// `t_end < t0`, or a bound is not finite.
    #[error("invalid interval: from t0 = {t0} to t_end = {t_end}")]
    InvalidInterval {
        /// Start of the refused interval.
        t0: f64,
        /// End of the refused interval.
        t_end: f64,
    },
    /// The step size needed for the tolerance fell below
    /// `10 eps max(|t|, |t_end|)` (e.g. a solution blowing up).
    #[error("step size {h} too small at t = {t}")]
    StepSizeTooSmall {
        /// Time of the last accepted state.
        t: f64,
        /// The step that was too small.
        h: f64,
    },
    /// `max_steps_per_call` step attempts did not reach `t_end`.
    #[error("{steps} step attempts did not reach the end, stopped at t = {t}")]
    TooManySteps {
        /// Time of the last accepted state.
        t: f64,
        /// Attempts made (accepted plus rejected).
        steps: usize,
    },
    /// The state, `f`, its Jacobian or `f_t` at an accepted point is not
    /// finite (a step cannot fix that, so this is an error, not a rejection).
    #[error("non-finite state, right-hand side or Jacobian at t = {t}")]
    NonFiniteState {
        /// Time of the offending point.
        t: f64,
    },
    /// `I/(h gamma) - J` was exactly singular for 5 consecutive halvings of h.
    #[error("iteration matrix repeatedly singular at t = {t}")]
    SingularMatrix {
        /// Time of the last accepted state.
        t: f64,
    },
}

/// Work counters, returned per call by [`Rosenbrock::integrate`] and kept
/// cumulatively by [`Rosenbrock::statistics`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Statistics {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected step attempts (error too large, non-finite stage values, or
    /// singular iteration matrix).
    pub rejected: u64,
    /// Calls of [`OdeSystem::rhs`] made by the integrator itself (stages,
    /// step starts, starting-step heuristic). Calls made inside the default
    /// [`OdeSystem::jacobian`] / [`OdeSystem::time_derivative`] are not
    /// visible to the integrator and are not included.
    pub rhs_evaluations: u64,
    /// Calls of [`OdeSystem::jacobian`] (one per accepted step start; the
    /// Jacobian is reused for the retries of a rejected step).
    pub jacobian_evaluations: u64,
    /// LU decompositions of `I/(h gamma) - J` (one per step attempt).
    pub lu_decompositions: u64,
}

impl core::ops::AddAssign for Statistics {
    /// Field-wise sum (accumulates per-call counts into a total).
    fn add_assign(&mut self, o: Self) {
        self.steps += o.steps;
        self.rejected += o.rejected;
        self.rhs_evaluations += o.rhs_evaluations;
        self.jacobian_evaluations += o.jacobian_evaluations;
        self.lu_decompositions += o.lu_decompositions;
    }
}

/// The integrator's own memory between calls: step-size proposal and the
/// history of the predictive step-size controller. Plain `Copy` data so the
/// FMU can snapshot and serialize it; restoring it (with the state) makes
/// the continuation bit-exact. The default value (all zeros) means "no
/// history": the next call chooses a fresh starting step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IntegratorMemory {
    /// Proposed size of the next step; `0`, negative, infinite or NaN means
    /// "choose a fresh starting step" (Hairer-Nørsett-Wanner I, Sect. II.4).
    pub next_step: f64,
    /// Size of the last accepted step (`0` = none), for Gustafsson's
    /// predictive controller.
    pub previous_step: f64,
    /// Error norm of the last accepted step, floored at `1e-2` (`0` = none).
    pub previous_error: f64,
}
