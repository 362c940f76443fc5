//! The Rodas4 integrator: stages, error control, step-size selection.

use nalgebra::{SMatrix, SVector};

use std::cell::RefCell;

use super::controller::{accepted_step, step_divisor, MAX_SHRINK};
use super::lu::Lu;
use super::sparse_lu::SparseLu;
use super::tableau::{RODAS4, STAGES};
use super::{
    check_interval, check_rtol, IntegratorMemory, OdeSystem, SolverError, SolverSettings,
    Statistics,
};

/// The last step of a call may be up to this factor longer than proposed,
/// so that no tiny sliver remains before `t_end`.
const STRETCH: f64 = 1.1;
/// Consecutive exactly singular iteration matrices tolerated (`rodas.f`: 5).
const MAX_SINGULAR: u32 = 5;
/// Steps below this many ulps of `max(|t|, |t_end|)` are "too small".
const MIN_STEP_ULPS: f64 = 10.0;

/// Controller exponent `1/(q+1)`, `q` = order of the embedded solution.
const ERROR_EXPONENT: f64 = 1.0 / (RODAS4.embedded_order + 1) as f64;

/// The Rodas4 integrator (see the module [`crate::solver`]): settings,
/// memory between calls, and cumulative statistics. Construct once; every
/// [`Rosenbrock::integrate`] call then runs on the stack only.
#[derive(Clone, Debug)]
pub struct Rosenbrock<const N: usize> {
    settings: SolverSettings<N>,
    memory: IntegratorMemory,
    statistics: Statistics,
    /// The sparse factorization over the Jacobian's pattern, when one was
    /// given ([`Rosenbrock::set_sparsity`]); its numeric factors are
    /// rewritten by every step attempt.
    sparse: Option<RefCell<SparseLu<N>>>,
    /// With a sparsity pattern: the Jacobian at the current step start,
    /// written in place by [`OdeSystem::jacobian_into`] (zeros at first).
    jacobian: RefCell<SMatrix<f64, N, N>>,
}

/// A factorization of `I/(h gamma) - J` a step attempt solves with: the
/// dense one with partial pivoting ([`Lu`]) or the sparse one with static
/// pivots ([`SparseLu`]); Rodas4's and the W-method's. A trait, so that
/// each gets its own monomorphized stages (an enum dispatch cost the
/// 8-state plant's inlined solves: +500 instructions per step).
pub(super) trait Factors<const N: usize> {
    /// Solves `A x = b` in place.
    fn solve_array(&self, b: &mut [f64; N]);
}

impl<const N: usize> Factors<N> for Lu<N> {
    #[inline(always)]
    fn solve_array(&self, b: &mut [f64; N]) {
        Lu::solve_array(self, b)
    }
}

impl<const N: usize> Factors<N> for SparseLu<N> {
    #[inline(always)]
    fn solve_array(&self, b: &mut [f64; N]) {
        SparseLu::solve_array(self, b)
    }
}

/// `x^(1/(q+1))`, the controller's root. For Rodas4 (`q + 1 = 4`) it is
/// `sqrt(sqrt(x))`: two correctly rounded square roots (within an ulp or
/// two of `powf(0.25)`), about 10 instructions instead of libm's `pow`
/// (about 110, called twice per step).
fn error_root(x: f64) -> f64 {
    if ERROR_EXPONENT == 0.25 {
        x.sqrt().sqrt()
    } else {
        x.powf(ERROR_EXPONENT)
    }
}

/// Outcome of one step attempt.
enum Attempt<const N: usize> {
    /// All stages finite: the new state and the weighted norm of its
    /// filtered error estimate (see `filtered_error`); the stage values,
    /// for the continuous extension, are in the caller's array.
    Done { x_new: SVector<f64, N>, err: f64 },
    /// Some stage value, the new state or the error estimate is non-finite.
    NonFinite,
    /// `I/(h gamma) - J` is exactly singular.
    Singular,
}

/// Data at the start of a step, shared by all its attempts.
struct StepStart<'a, const N: usize> {
    t: f64,
    x: SVector<f64, N>,
    fx: SVector<f64, N>,
    jacobian: &'a SMatrix<f64, N, N>,
    dfdt: SVector<f64, N>,
    /// `dfdt` is zero (held inputs): the stages skip its terms.
    autonomous: bool,
}

/// Where a call of the step loop stops.
#[derive(Clone, Copy)]
enum Landing {
    /// Exactly on `t_end` (the last step is shortened or stretched).
    Exact,
    /// After the first accepted step that reaches or passes `t_end`; no
    /// step longer than `cap`.
    Past { cap: f64 },
}

/// One accepted Rodas4 step from `t0` to `t1` with its continuous
/// extension of order 3 (Hairer-Wanner II, Sect. IV.7 "Dense output";
/// `rodas.f`, function `CONTRO`):
///
/// ```text
/// x(t0 + s h) = (1 - s) x0 + s (x1 + (1 - s) (d2 + s d3)),  s = (t - t0)/h,
/// ```
///
/// which is `x0` at `s = 0` and `x1` at `s = 1` exactly. Plain `Copy`
/// data, so it can be part of a saved FMU state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DenseStep<const N: usize> {
    /// Start of the step, s.
    pub t0: f64,
    /// End of the step (the time the integrator reached), s.
    pub t1: f64,
    /// The state at `t0`.
    pub x0: SVector<f64, N>,
    /// The state at `t1` (the step's order-4 solution).
    pub x1: SVector<f64, N>,
    /// First correction of the extension, `sum_j D2j u_j`.
    pub d2: SVector<f64, N>,
    /// Second correction of the extension, `sum_j D3j u_j`.
    pub d3: SVector<f64, N>,
}

impl<const N: usize> DenseStep<N> {
    /// The extension's value at `t` (meant for `t0 <= t <= t1`; `t1`
    /// gives `x1` bit for bit).
    pub fn at(&self, t: f64) -> SVector<f64, N> {
        if t == self.t1 {
            return self.x1;
        }
        let s = (t - self.t0) / (self.t1 - self.t0);
        let r = 1.0 - s;
        SVector::from_fn(|i, _| {
            r * self.x0[i] + s * (self.x1[i] + r * (self.d2[i] + s * self.d3[i]))
        })
    }

    /// Whether every value is finite and `t0 < t1`: what a restored copy
    /// must satisfy to be used.
    pub fn is_valid(&self) -> bool {
        self.t0.is_finite()
            && self.t1.is_finite()
            && self.t0 < self.t1
            && [&self.x0, &self.x1, &self.d2, &self.d3]
                .iter()
                .all(|v| finite_slice(v.as_slice()))
    }

    /// The step from `(t0, x0)` to `(t1, x1)` whose stage values are
    /// `stages`.
    fn new(
        t0: f64,
        t1: f64,
        x0: SVector<f64, N>,
        x1: SVector<f64, N>,
        stages: &[[f64; N]; STAGES],
    ) -> Self {
        let row = |w: &[f64; STAGES]| {
            SVector::from_fn(|k, _| {
                stages
                    .iter()
                    .zip(w)
                    .fold(0.0, |acc, (u, wj)| acc + wj * u[k])
            })
        };
        Self {
            t0,
            t1,
            x0,
            x1,
            d2: row(&RODAS4.dense[0]),
            d3: row(&RODAS4.dense[1]),
        }
    }
}

/// Whether every entry is finite. Over the plain slice and without early
/// exit: a branch-free `&`-reduction the compiler vectorises (nalgebra's
/// matrix iterator with `all` cost about 24 instructions per entry, 800
/// for the Jacobian alone).
pub(super) fn finite_slice(v: &[f64]) -> bool {
    v.iter().fold(true, |ok, c| ok & c.is_finite())
}

fn all_finite<const N: usize>(v: &SVector<f64, N>) -> bool {
    finite_slice(v.as_slice())
}

/// Weighted RMS norm `sqrt(1/N sum (scale e_i / sc_i)^2)` with
/// `sc_i = atol_i + rtol max(|x_i|, |x_new_i|)` (Hairer-Nørsett-Wanner I,
/// Sect. II.4); [`filtered_error`] applies it to the filtered estimate
/// (`scale` = `1/(h gamma)`, in the same pass).
fn error_norm<const N: usize>(
    settings: &SolverSettings<N>,
    x: &[f64; N],
    x_new: &[f64; N],
    e: &[f64; N],
    scale: f64,
) -> f64 {
    let mut sum = 0.0;
    for i in 0..N {
        let sc = settings.atol[i] + settings.rtol * x[i].abs().max(x_new[i].abs());
        let r = e[i] * scale / sc;
        sum += r * r;
    }
    (sum / N as f64).sqrt()
}

/// Weighted RMS norm (as [`error_norm`]) of Shampine's filtered error
/// estimate `(I - h gamma J)^-1 estimate`, computed as
/// `LU-solve(estimate) / (h gamma)` with the factorization of
/// `I/(h gamma) - J` the step already made (one more triangular solve).
///
/// Source: L. F. Shampine, "Implementation of Rosenbrock methods", ACM
/// TOMS 8 (1982) 93-113, and Hairer-Wanner II, Sect. IV.8, eqs.
/// (8.19)-(8.20), where RADAU5 uses the same premultiplication. For a
/// non-stiff component (`|h gamma lambda| << 1`) the factor is
/// `I + O(h)`, so the estimate stays an `O(h^(q+1))` estimate of the
/// same leading term and the controller's asymptotics are unchanged. For
/// a stiff, strongly damped component (`h gamma lambda -> -inf`, here the
/// armature currents, La/Ra = 0.11 ms) it divides the estimate by about
/// `h gamma |lambda|`: such an error is damped by the next steps (and
/// physically within La/Ra) before it can reach the slow states, which is
/// what the filter accounts for. Rodas4's raw estimate is already bounded
/// for `z -> -inf` (both of its solutions are stiffly accurate, so
/// `R(z) - R^(z) = O(1/z)`), so the filter is not needed for stability
/// of the controller as in RADAU5; it removes the over-estimate of
/// `z >= 4` steps on a stiff component that has not yet settled (the
/// first step after an input jump, and the steps of a stiff component
/// driven by a smooth input). `gamma` is the method's diagonal
/// coefficient (Rodas4's, or ROS34PW2's with its `W` for `J`).
pub(super) fn filtered_error<const N: usize>(
    settings: &SolverSettings<N>,
    lu: &(impl Factors<N> + ?Sized),
    gamma: f64,
    h: f64,
    x: &[f64; N],
    x_new: &[f64; N],
    mut estimate: [f64; N],
) -> f64 {
    lu.solve_array(&mut estimate);
    error_norm(settings, x, x_new, &estimate, 1.0 / (h * gamma))
}

/// Step actually attempted from the proposal `h` (already capped by
/// `max_step`) when `remaining = t_end - t` is left: `(h_try, last)`.
/// If the rest fits in `STRETCH * h` (and in `max_step`) it is taken in
/// one step that lands exactly on `t_end`; if it is below `2 h` it is split
/// in two equal halves; otherwise `h` is taken unchanged.
pub(super) fn choose_step(h: f64, remaining: f64, max_step: f64) -> (f64, bool) {
    if remaining <= STRETCH * h && remaining <= max_step {
        (remaining, true)
    } else if remaining < 2.0 * h {
        (0.5 * remaining, false)
    } else {
        (h, false)
    }
}

impl<const N: usize> Rosenbrock<N> {
    /// An integrator with validated `settings`, no step-size history and
    /// zero statistics.
    pub fn new(settings: SolverSettings<N>) -> Result<Self, SolverError> {
        settings.validate()?;
        Ok(Self {
            settings,
            memory: IntegratorMemory::default(),
            statistics: Statistics::default(),
            sparse: None,
            jacobian: RefCell::new(SMatrix::zeros()),
        })
    }

    /// Factors the iteration matrix over the Jacobian's structural
    /// nonzeros `pattern` (row, column) from now on: a fill-reducing order
    /// and static pivots ([`super::sparse_lu`]), with the dense partial
    /// pivoting LU for any step whose static pivots are too small. Every
    /// Jacobian the system returns must be zero outside `pattern`. Worth it
    /// for large sparse systems (the full bond-graph TRMS: 61 states);
    /// for the 8-state plant the dense LU is cheaper.
    pub fn set_sparsity(&mut self, pattern: impl IntoIterator<Item = (usize, usize)>) {
        self.sparse = Some(RefCell::new(SparseLu::new(pattern)));
    }

    /// Advances `x` from `t0` to exactly `t_end` with error control.
    ///
    /// Steps are Rodas4 steps (Hairer-Wanner II, eq. (7.4) in the
    /// transformed form of Sect. IV.7, one Jacobian and one LU per step
    /// attempt). The last step is chosen to land on `t_end` exactly: its
    /// final stages are evaluated at `t_end` itself, not at `t + h`, and no
    /// sliver step remains (see `choose_step`). The step-size proposal is
    /// carried over in [`IntegratorMemory`], so consecutive short calls on a
    /// smooth problem take one internal step each.
    ///
    /// A step attempt whose stages are non-finite is rejected and retried
    /// with a step 5 times smaller; it becomes an error only when the step
    /// gets too small.
    ///
    /// `t_end == t0` is a no-op returning zero statistics. Returns the
    /// statistics of this call (they are also added to the cumulative
    /// [`Rosenbrock::statistics`], even on error).
    ///
    /// # Errors
    /// [`SolverError::InvalidInterval`] for `t_end < t0` or a non-finite
    /// bound; [`SolverError::NonFiniteState`], [`SolverError::StepSizeTooSmall`],
    /// [`SolverError::TooManySteps`], [`SolverError::SingularMatrix`]. On any
    /// error the call is a transaction that did not happen: `x` and the
    /// integrator memory are left exactly as they were on entry, so the
    /// caller keeps its last valid state.
    pub fn integrate<S: OdeSystem<N>>(
        &mut self,
        system: &S,
        t0: f64,
        x: &mut SVector<f64, N>,
        t_end: f64,
    ) -> Result<Statistics, SolverError> {
        if !check_interval(t0, t_end)? {
            return Ok(Statistics::default());
        }
        let (step, stats) = self.transaction(system, t0, *x, t_end, Landing::Exact)?;
        *x = step.x1;
        Ok(stats)
    }

    /// Advances from `(t0, x0)` by whole error-controlled steps, none
    /// longer than `cap`, until the first accepted step that reaches or
    /// passes `t_min`, and returns that step with its continuous extension
    /// (see [`DenseStep`]): the state at any `t` in `[t_min, step.t1]` is
    /// `step.at(t)`, and integration may continue from `(step.t1,
    /// step.x1)`. This is how a co-simulation slave with inputs held over
    /// many communication steps avoids cutting its steps at every
    /// communication point (as CVODE's `CV_NORMAL` mode steps past `tout`
    /// and interpolates).
    ///
    /// Returns the step and the statistics of this call (also added to the
    /// cumulative [`Rosenbrock::statistics`]). Errors as for
    /// [`Rosenbrock::integrate`] (`t_min <= t0` or a non-finite bound is
    /// [`SolverError::InvalidInterval`], a `cap` that is not positive is
    /// [`SolverError::InvalidMaxStep`]); on error the integrator memory is
    /// unchanged.
    pub fn integrate_past<S: OdeSystem<N>>(
        &mut self,
        system: &S,
        t0: f64,
        x0: &SVector<f64, N>,
        t_min: f64,
        cap: f64,
    ) -> Result<(DenseStep<N>, Statistics), SolverError> {
        if !check_interval(t0, t_min)? {
            return Err(SolverError::InvalidInterval { t0, t_end: t_min });
        }
        if cap.is_nan() || cap <= 0.0 {
            return Err(SolverError::InvalidMaxStep { max_step: cap });
        }
        self.transaction(system, t0, *x0, t_min, Landing::Past { cap })
    }

    /// [`Rosenbrock::run`] on a copy of the memory, committed only on
    /// success; the statistics are counted either way.
    fn transaction<S: OdeSystem<N>>(
        &mut self,
        system: &S,
        t0: f64,
        x0: SVector<f64, N>,
        t_end: f64,
        landing: Landing,
    ) -> Result<(DenseStep<N>, Statistics), SolverError> {
        let mut stats = Statistics::default();
        let mut memory = self.memory;
        let result = self.run(system, t0, x0, t_end, landing, &mut memory, &mut stats);
        self.statistics += stats;
        let step = result?;
        self.memory = memory;
        Ok((step, stats))
    }

    /// The step loop of [`Rosenbrock::integrate`] and
    /// [`Rosenbrock::integrate_past`] on a copy of the state; returns the
    /// last accepted step.
    #[allow(clippy::too_many_arguments)]
    fn run<S: OdeSystem<N>>(
        &self,
        system: &S,
        t0: f64,
        x0: SVector<f64, N>,
        t_end: f64,
        landing: Landing,
        memory: &mut IntegratorMemory,
        stats: &mut Statistics,
    ) -> Result<DenseStep<N>, SolverError> {
        let max_step = self.settings.max_step;
        let h_min = MIN_STEP_ULPS * f64::EPSILON * t0.abs().max(t_end.abs());
        let (mut t, mut x) = (t0, x0);
        let mut h = memory.next_step;
        let mut attempts = 0usize;
        // The stage values of the current attempt, filled by `attempt` in
        // place (returned inside `Attempt::Done` they were a 384-byte
        // `memcpy` per step).
        let mut u = [[0.0; N]; STAGES];
        let mut buffer = self.jacobian.borrow_mut();
        let mut dense_jacobian;
        loop {
            // Step start: f, J and f_t at the accepted point (t, x).
            if !all_finite(&x) {
                return Err(SolverError::NonFiniteState { t });
            }
            stats.rhs_evaluations += 1;
            let fx = system.rhs(t, &x);
            if !all_finite(&fx) {
                return Err(SolverError::NonFiniteState { t });
            }
            if !(h.is_finite() && h > 0.0) {
                h = self.initial_step(system, t, &x, &fx, t_end - t, stats);
            }
            stats.jacobian_evaluations += 1;
            // With a sparsity pattern, written in place into the
            // integrator's buffer (only the pattern's entries: a Jacobian
            // zeroed, returned by value and moved into `start` was a
            // memset and two copies of 30 KB per step for the 61-state
            // model); else built in place on the stack (for the 8-state
            // plant that is cheaper than through the buffer: 500
            // instructions per step).
            let jacobian: &SMatrix<f64, N, N> = if self.sparse.is_some() {
                system.jacobian_into(t, &x, &fx, &mut buffer);
                &buffer
            } else {
                dense_jacobian = system.jacobian(t, &x, &fx);
                &dense_jacobian
            };
            let dfdt = system.time_derivative(t, &x, &fx);
            let start = StepStart {
                t,
                x,
                fx,
                jacobian,
                autonomous: dfdt.iter().all(|d| *d == 0.0),
                dfdt,
            };
            // With a sparsity pattern only its entries can be non-zero.
            let jacobian_finite = match &self.sparse {
                Some(cell) => cell.borrow().finite_on_pattern(start.jacobian),
                None => finite_slice(start.jacobian.as_slice()),
            };
            if !(jacobian_finite && all_finite(&start.dfdt)) {
                return Err(SolverError::NonFiniteState { t });
            }

            // Attempts until one is accepted.
            let mut rejected = false;
            let mut singular = 0u32;
            loop {
                if attempts >= self.settings.max_steps_per_call {
                    return Err(SolverError::TooManySteps { t, steps: attempts });
                }
                attempts += 1;
                h = h.min(max_step);
                let (h_try, last) = match landing {
                    Landing::Exact => choose_step(h, t_end - t, max_step),
                    Landing::Past { cap } => (h.min(cap), false),
                };
                if !last && h_try < h_min {
                    return Err(SolverError::StepSizeTooSmall { t, h: h_try });
                }
                let t_next = if last { t_end } else { t + h_try };
                match self.attempt(system, &start, h_try, t_next, &mut u, stats) {
                    Attempt::Done { x_new, err } if err <= 1.0 => {
                        stats.steps += 1;
                        let h_new = accepted_step(memory, h_try, err, rejected, error_root);
                        // A step shortened only to meet t_end (or the cap)
                        // says nothing against the longer proposal: keep it.
                        h = if h_try < h && !rejected {
                            h_new.max(h)
                        } else {
                            h_new
                        };
                        if last || t_next >= t_end {
                            memory.next_step = h;
                            return Ok(DenseStep::new(t, t_next, x, x_new, &u));
                        }
                        t = t_next;
                        x = x_new;
                        break;
                    }
                    Attempt::Done { err, .. } => h = h_try / step_divisor(err, error_root),
                    Attempt::NonFinite => h = h_try * MAX_SHRINK,
                    Attempt::Singular => {
                        singular += 1;
                        if singular >= MAX_SINGULAR {
                            return Err(SolverError::SingularMatrix { t });
                        }
                        h = h_try * 0.5;
                    }
                }
                stats.rejected += 1;
                rejected = true;
            }
        }
    }

    /// One Rodas4 step of size `h` from `start`, its last stages evaluated
    /// at `t_next` (= `t + h`, or exactly `t_end` for the last step); the
    /// stage values go to `u`.
    /// Stages in the transformed form of Hairer-Wanner II, Sect. IV.7:
    /// `(I/(h gamma) - J) u_i = f(t + c_i h, x + sum a_ij u_j)
    ///  + sum (C_ij/h) u_j + h d_i f_t`.
    fn attempt<S: OdeSystem<N>>(
        &self,
        system: &S,
        start: &StepStart<'_, N>,
        h: f64,
        t_next: f64,
        u: &mut [[f64; N]; STAGES],
        stats: &mut Statistics,
    ) -> Attempt<N> {
        stats.lu_decompositions += 1;
        let shift = 1.0 / (h * RODAS4.gamma);
        if let Some(cell) = &self.sparse {
            let mut sparse = cell.borrow_mut();
            if sparse.refactor_shifted(start.jacobian, shift) {
                return self.stages(system, start, h, t_next, &*sparse, u, stats);
            }
        }
        // Factored in place: a dense factorization moved after it is made
        // costs a copy of the whole matrix.
        let mut dense = Lu::new();
        if !dense.refactor_shifted(start.jacobian, shift) {
            return Attempt::Singular;
        }
        self.stages(system, start, h, t_next, &dense, u, stats)
    }

    /// The stages, the new state and the filtered error estimate of
    /// [`Rosenbrock::attempt`] with the factorization `lu`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn stages<S: OdeSystem<N>>(
        &self,
        system: &S,
        start: &StepStart<'_, N>,
        h: f64,
        t_next: f64,
        lu: &impl Factors<N>,
        u: &mut [[f64; N]; STAGES],
        stats: &mut Statistics,
    ) -> Attempt<N> {
        // Stage values u_i as plain arrays; each stage is its own
        // instantiation of `stage::<I>`, so the tableau's entries are
        // compile-time constants there (zero terms vanish, the loops over
        // earlier stages unroll).
        let ok = self.stage::<0, S>(system, start, h, t_next, lu, u, stats)
            && self.stage::<1, S>(system, start, h, t_next, lu, u, stats)
            && self.stage::<2, S>(system, start, h, t_next, lu, u, stats)
            && self.stage::<3, S>(system, start, h, t_next, lu, u, stats)
            && self.stage::<4, S>(system, start, h, t_next, lu, u, stats)
            && self.stage::<5, S>(system, start, h, t_next, lu, u, stats);
        if !ok {
            return Attempt::NonFinite;
        }
        let tab = &RODAS4;
        let x = &start.x.data.0[0];
        let mut x_new = *x;
        let mut estimate = [0.0; N];
        let mut finite = true;
        for k in 0..N {
            let (mut xn, mut est) = (x_new[k], estimate[k]);
            for (i, ui) in u.iter().enumerate() {
                xn += tab.m[i] * ui[k];
                if tab.e[i] != 0.0 {
                    est += tab.e[i] * ui[k];
                }
            }
            finite &= xn.is_finite() && est.is_finite();
            x_new[k] = xn;
            estimate[k] = est;
        }
        if !finite {
            return Attempt::NonFinite;
        }
        // Shampine's stiff filter (see `filtered_error`): the norm of
        // (I - h gamma J)^-1 estimate instead of the raw estimate.
        let err = filtered_error(&self.settings, lu, RODAS4.gamma, h, x, &x_new, estimate);
        if err.is_finite() {
            Attempt::Done {
                x_new: SVector::from(x_new),
                err,
            }
        } else {
            Attempt::NonFinite
        }
    }

    /// Stage `I` of [`Rosenbrock::attempt`]: solves
    ///
    /// ```text
    /// (I/(h gamma) - J) u_I = f(t + c_I h, x + sum_j a_Ij u_j) + sum_j (C_Ij/h) u_j + h d_I f_t
    /// ```
    ///
    /// into `u[I]`; `false` if the right-hand side is not finite.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn stage<const I: usize, S: OdeSystem<N>>(
        &self,
        system: &S,
        start: &StepStart<'_, N>,
        h: f64,
        t_next: f64,
        lu: &impl Factors<N>,
        u: &mut [[f64; N]; STAGES],
        stats: &mut Statistics,
    ) -> bool {
        let tab = &RODAS4;
        let f = if I == 0 {
            // Stage 1: c_1 = 0 and no earlier stages, so f(t, x).
            start.fx.data.0[0]
        } else {
            let mut arg = start.x.data.0[0];
            for (k, a) in arg.iter_mut().enumerate() {
                for (j, uj) in u.iter().enumerate().take(I) {
                    if tab.a[I][j] != 0.0 {
                        *a += tab.a[I][j] * uj[k];
                    }
                }
            }
            let t_stage = if tab.nodes[I] == 1.0 {
                t_next
            } else {
                start.t + tab.nodes[I] * h
            };
            stats.rhs_evaluations += 1;
            let f = system.rhs(t_stage, &SVector::from(arg));
            if !all_finite(&f) {
                return false;
            }
            f.data.0[0]
        };
        // C_Ij / h, once per stage (as many divisions as before).
        let mut hc = [0.0; STAGES];
        for (j, c) in hc.iter_mut().enumerate().take(I) {
            *c = tab.c[I][j] / h;
        }
        let hd = h * tab.gamma_sums[I];
        let dfdt = &start.dfdt.data.0[0];
        let mut rhs = f;
        for (k, r) in rhs.iter_mut().enumerate() {
            for (j, uj) in u.iter().enumerate().take(I) {
                *r += hc[j] * uj[k];
            }
            if tab.gamma_sums[I] != 0.0 && !start.autonomous {
                *r += hd * dfdt[k];
            }
        }
        lu.solve_array(&mut rhs);
        u[I] = rhs;
        true
    }

    /// Starting step size ([`super::starting_step`] over all components,
    /// with `q + 1 = 4`, the order of Rodas4's local error estimate).
    fn initial_step<S: OdeSystem<N>>(
        &self,
        system: &S,
        t: f64,
        x: &SVector<f64, N>,
        fx: &SVector<f64, N>,
        span: f64,
        stats: &mut Statistics,
    ) -> f64 {
        super::starting_step(
            &self.settings,
            x,
            fx,
            span,
            |_| true,
            error_root,
            |h0, x1| {
                stats.rhs_evaluations += 1;
                system.rhs(t + h0, x1)
            },
        )
    }

    /// Forgets the step-size history: the next call chooses a fresh
    /// starting step (Hairer-Nørsett-Wanner I, Sect. II.4). Call it when
    /// inputs jump, so that the discontinuity is not stepped over with a
    /// step tuned for the smooth past.
    pub fn restart(&mut self) {
        self.memory = IntegratorMemory::default();
    }

    /// Snapshot of the memory between calls (for FMU state save).
    pub fn memory(&self) -> IntegratorMemory {
        self.memory
    }

    /// Restores a snapshot from [`Rosenbrock::memory`]; with the same state
    /// and settings the continuation is bit-exact. Invalid values are
    /// harmless (they mean "no history").
    pub fn set_memory(&mut self, memory: IntegratorMemory) {
        self.memory = memory;
    }

    /// Cumulative statistics since construction.
    pub fn statistics(&self) -> Statistics {
        self.statistics
    }

    /// The settings in use.
    pub fn settings(&self) -> &SolverSettings<N> {
        &self.settings
    }

    /// Changes the relative tolerance (validated as in
    /// [`SolverSettings::validate`]); the step-size history is kept.
    pub fn set_rtol(&mut self, rtol: f64) -> Result<(), SolverError> {
        check_rtol(rtol)?;
        self.settings.rtol = rtol;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn choose_step_avoids_slivers() {
        // Fits within 10 %: one stretched step that is the last.
        assert_eq!(choose_step(1.0, 1.05, f64::INFINITY), (1.05, true));
        assert_eq!(choose_step(1.0, 0.3, f64::INFINITY), (0.3, true));
        // Between 1.1 h and 2 h: two equal halves instead of h + sliver.
        assert_eq!(choose_step(1.0, 1.5, f64::INFINITY), (0.75, false));
        // Far away: the proposal unchanged.
        assert_eq!(choose_step(1.0, 5.0, f64::INFINITY), (1.0, false));
        // Stretching never exceeds max_step.
        assert_eq!(choose_step(1.0, 1.05, 1.0), (0.525, false));
    }

    #[test]
    fn filter_divides_by_one_minus_h_gamma_lambda() {
        // J = diag(-1, -1e4), h = 0.01: the non-stiff component's estimate
        // is divided by 1 + h gamma = 1.0025, the stiff one's by
        // 1 + 1e4 h gamma = 26.
        let s = SolverSettings::<2> {
            rtol: 1e-2,
            atol: SVector::from([1.0, 1.0]),
            ..SolverSettings::default()
        };
        let j = SMatrix::<f64, 2, 2>::from_diagonal(&SVector::from([-1.0, -1e4]));
        let h = 0.01;
        let mut lu = Lu::new();
        assert!(lu.refactor_shifted(&j, 1.0 / (h * RODAS4.gamma)));
        let zero = [0.0; 2];
        let raw = [1.0, 2.0];
        let filtered = filtered_error(&s, &lu, RODAS4.gamma, h, &zero, &zero, raw);
        let expected = error_norm(
            &s,
            &zero,
            &zero,
            &[1.0 / (1.0 + h * 0.25), 2.0 / (1.0 + 1e4 * h * 0.25)],
            1.0,
        );
        assert!(
            (filtered - expected).abs() < 1e-14 * expected,
            "{filtered} vs {expected}"
        );
    }

    #[test]
    fn error_norm_is_weighted_rms() {
        let s = SolverSettings::<2> {
            rtol: 1e-2,
            atol: SVector::from([1.0, 2.0]),
            ..SolverSettings::default()
        };
        let x = [100.0, 0.0];
        let x_new = [0.0, -200.0];
        // Weights 1 + 1 = 2 and 2 + 2 = 4; errors 2 and 4 -> ratios 1, 1.
        let e = [2.0, -4.0];
        assert!((error_norm(&s, &x, &x_new, &e, 1.0) - 1.0).abs() < 1e-15);
        let e = [0.0, 4.0 * 2f64.sqrt()];
        assert!((error_norm(&s, &x, &x_new, &e, 1.0) - 1.0).abs() < 1e-15);
    }
}
