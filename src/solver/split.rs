//! The exponential split integrator for inputs that change at every
//! communication point: the stiff linear modes (the armature currents)
//! advanced by their exact exponential, the rest by the explicit
//! Bogacki-Shampine 3(2) pair (P. Bogacki, L. F. Shampine, Appl. Math.
//! Lett. 2 (1989) 321-325; the `ode23` pair), on variables from which the
//! fast modes have been removed.
//!
//! The system: `N` states, `M` of them fast linear modes
//! `i' = (F(t, x) - i)/tau` (a [`FastSlot`] each, a constant of the system,
//! with its [`FastMode`] constants), which enter the other
//! ("slow") rates only as `coupling * i` in the rate of one slow state
//! `h` (a DC motor: `h' = Ka i - ...`, `La i' = V - Ra i - Ka W`). Then
//! `p = h + coupling tau i` obeys `p' = G(x)`, the slow rates with every
//! fast mode at its quasi-static value `F` (the currents cancel:
//! `Ka i + Ka tau (F - i)/tau = Ka F`). `p` has no boundary layer after an
//! input jump: the transient the jump starts in `i` (0.11 ms on the TRMS)
//! is in `i` alone, and the slow states depend on it only through the
//! small shift `coupling tau i` between `p` and `h`. So:
//!
//! - `p` is advanced by the explicit pair with steps chosen by the
//!   accuracy of the slow motion (tens of ms on the TRMS), not by the
//!   transient; the stages are evaluated at `h = p - coupling tau i(t)`;
//! - `i(t)` is the exact solution of the linear equation for `F` linear
//!   over the step: `i(s) = F0 + (F(s) - F0) psi(s/tau) + (i0 - F0) e^(-s/tau)`
//!   with `psi(y) = 1 - (1 - e^-y)/y` (exponential time differencing of
//!   order 2, Cox and Matthews, J. Comput. Phys. 176 (2002) 430-455; `F(s)`
//!   extrapolated from the earlier stages inside the step, exact `F` at
//!   the step end);
//! - the transient `(i0 - F0) e^(-s/tau)` reaches the slow rates (through
//!   the shift) at the stage points; the stages' weights would integrate it
//!   to `b1 h` instead of its exact integral `tau (1 - e^(-h/tau))` (a
//!   boundary layer under-resolved by an explicit quadrature), so its
//!   amplitude at the inner stages is corrected by a common `delta` that
//!   makes the propagating weights integrate it exactly (to first order in
//!   the shift, which is `2e-6` relative on the TRMS).
//!
//! The pair is FSAL: the last stage is evaluated at the step's end, so an
//! accepted step costs 3 evaluations of `G` (plus one at the start of
//! each call). The error is estimated on the slow states only: the fast
//! ones are exact up to the linearity of `F` over the step. Stability:
//! the slow part must be non-stiff (its eigenvalues times the step inside
//! the pair's stability region, `|h lambda| < 2.5`); on the TRMS the
//! slowest-to-fastest slow modes are 0.2-7 /s, so steps up to 0.3 s are
//! stable and accuracy sets them. Why hand-written: no crate offers an
//! allocation-free exponential split on fixed-size vectors.

use nalgebra::SVector;

use super::{IntegratorMemory, SolverError, SolverSettings, Statistics};

/// Where a stiff linear mode `x[index]' = (F - x[index]) / tau` sits in
/// the state: its own index and that of the slow state `x[slow]` whose
/// rate it enters (only, as `coupling * x[index]`; see the module
/// documentation). A system's slots are constants
/// ([`SplitSystem::SLOTS`]), so that every index is known when the
/// integrator is compiled for it: no bounds checks, no loads of indices
/// inside the stages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FastSlot {
    /// Index of the fast state (an armature current).
    pub index: usize,
    /// Index of the slow state it drives (its rotor's momentum).
    pub slow: usize,
}

/// The constants of the stiff linear mode of one [`FastSlot`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FastMode {
    /// The coefficient of the fast state in the slow rate (Ka).
    pub coupling: f64,
    /// The mode's time constant, s (La/Ra); finite and `>= 0`.
    pub tau: f64,
}

/// An ODE with `M` fast linear modes, for [`ExponentialSplit`].
pub trait SplitSystem<const N: usize, const M: usize> {
    /// Where the `M` fast modes sit in the state (distinct fast indices,
    /// each slow index no fast one, all below `N`).
    const SLOTS: [FastSlot; M];

    /// The constants of the fast modes; `None` for a slot without one
    /// (e.g. a quasi-static current: its state is then a slow state of
    /// rate zero).
    fn fast_modes(&self) -> [Option<FastMode>; M];

    /// At `(t, x)`: the slow rates with every fast mode at its
    /// quasi-static value (the fast states' entries of `x` are not read;
    /// their rows are ignored), and the quasi-static values `F` of the
    /// `M` slots (ignored for `None` slots).
    fn quasi_static(&self, t: f64, x: &SVector<f64, N>) -> (SVector<f64, N>, [f64; M]);
}

/// Nodes of the Bogacki-Shampine pair.
const NODES: [f64; 4] = [0.0, 0.5, 0.75, 1.0];
/// Its propagating (order 3) weights, also the last stage's coefficients
/// (FSAL).
const WEIGHTS: [f64; 3] = [2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0];
/// Order-3 minus order-2 weights (the embedded weights are 7/24, 1/4,
/// 1/3, 1/8).
const ERROR_WEIGHTS: [f64; 4] = [-5.0 / 72.0, 1.0 / 12.0, 1.0 / 9.0, -1.0 / 8.0];
/// The controller's exponent `1/(q+1)`, `q = 2` the embedded order.
const ERROR_EXPONENT: f64 = 1.0 / 3.0;
/// Safety factor, growth and shrink limits of the step-size controller
/// (as for Rodas4, Hairer-Wanner II, Sect. IV.8).
const SAFETY: f64 = 0.9;
const MAX_GROWTH: f64 = 6.0;
const MAX_SHRINK: f64 = 0.2;
/// The last step of a call may be up to this factor longer than proposed.
const STRETCH: f64 = 1.1;
/// Steps below this many ulps of `max(|t|, |t_end|)` are "too small".
const MIN_STEP_ULPS: f64 = 10.0;

/// The exponential split integrator (see the module documentation):
/// settings, step-size memory between calls, cumulative statistics.
#[derive(Clone, Debug)]
pub struct ExponentialSplit<const N: usize, const M: usize> {
    settings: SolverSettings<N>,
    memory: IntegratorMemory,
    statistics: Statistics,
    /// The modes' step scalars for the last step size and modes (a pure
    /// function of them: caching it changes no result; a co-simulation
    /// repeats the same step size).
    cache: ModeCache<M>,
}

/// The quasi-static rates and values at a state ([`SplitSystem::quasi_static`]).
pub type QuasiStatic<const N: usize, const M: usize> = (SVector<f64, N>, [f64; M]);

/// The step scalars of the modes for one step size, and what they were
/// computed from.
#[derive(Clone, Copy, Debug)]
struct ModeCache<const M: usize> {
    /// The step size; NaN until the first step (no step equals it).
    h: f64,
    /// The modes.
    modes: [Option<FastMode>; M],
    /// Their step scalars (`None` where a slot has no mode).
    steps: [Option<ModeStep>; M],
    /// The number of slow states (the error norm's count): `N` minus the
    /// modes present, at least 1.
    slow_count: usize,
}

/// The scalars of one fast mode in one step of `r = h/tau` time
/// constants, at the four nodes.
#[derive(Clone, Copy, Debug, PartialEq)]
struct ModeStep {
    /// `coupling tau`, the shift between the slow state and `p` per unit
    /// of the fast state.
    shift: f64,
    /// `e^(-c r)`.
    decay: [f64; 4],
    /// `psi(c r)`, the share of F's change over `[0, c h]` the current
    /// has followed.
    follow: [f64; 4],
    /// The transient's amplitude at the stage points (`decay`, with the
    /// inner stages corrected so that the weights integrate it exactly).
    weight: [f64; 4],
}

impl ModeStep {
    fn new(mode: FastMode, h: f64) -> Self {
        let r = h / mode.tau;
        // e^(-r/4) = 1 + m; the powers and their complements from m, so
        // that nothing cancels when r is small.
        let m = (-0.25 * r).exp_m1();
        let e = 1.0 + m;
        let decay = [1.0, e * e, e * e * e, (e * e) * (e * e)];
        let complement = [
            0.0,
            -m * (2.0 + m),
            -m * (3.0 + m * (3.0 + m)),
            -m * (2.0 + m) * (2.0 + m * (2.0 + m)),
        ];
        let mut follow = [0.0; 4];
        for k in 1..4 {
            let y = NODES[k] * r;
            follow[k] = if y.is_finite() {
                1.0 - complement[k] / y
            } else {
                1.0
            };
        }
        // Exact integral over the step / h = (1 - e^-r)/r = 1 - psi(r);
        // what the weights give with the plain decay, minus that:
        let missing =
            (1.0 - follow[3]) - (WEIGHTS[0] + WEIGHTS[1] * decay[1] + WEIGHTS[2] * decay[2]);
        let delta = missing / (WEIGHTS[1] + WEIGHTS[2]);
        let weight = [1.0, decay[1] + delta, decay[2] + delta, decay[3]];
        ModeStep {
            shift: mode.coupling * mode.tau,
            decay,
            follow,
            weight,
        }
    }
}

/// Whether `slots` are valid for `N` states: indices below `N`, the fast
/// ones distinct, no slow one fast (checked when the integrator is
/// compiled for a system).
const fn valid_slots<const N: usize, const M: usize>(slots: &[FastSlot; M]) -> bool {
    let mut k = 0;
    while k < M {
        if slots[k].index >= N || slots[k].slow >= N {
            return false;
        }
        let mut j = 0;
        while j < M {
            if (j != k && slots[j].index == slots[k].index) || slots[j].index == slots[k].slow {
                return false;
            }
            j += 1;
        }
        k += 1;
    }
    true
}

impl<const N: usize, const M: usize> ExponentialSplit<N, M> {
    /// An integrator with validated `settings`, no history, zero counts.
    pub fn new(settings: SolverSettings<N>) -> Result<Self, SolverError> {
        settings.validate()?;
        Ok(Self {
            settings,
            memory: IntegratorMemory::default(),
            statistics: Statistics::default(),
            cache: ModeCache {
                h: f64::NAN,
                modes: [None; M],
                steps: [None; M],
                slow_count: N.max(1),
            },
        })
    }

    /// Integrates from `(t0, x)` exactly to `t_end`, writing the result
    /// into `x`; on error `x` and the memory are unchanged. Allocates
    /// nothing. `first`: [`SplitSystem::quasi_static`] at `(t0, x)` if the
    /// caller has it (the last stage of its previous call, FSAL), else it
    /// is evaluated. Returns the counts of the call (`rhs_evaluations`
    /// counts calls of [`SplitSystem::quasi_static`]; no Jacobian, no LU)
    /// and the quasi-static rates at the end (the next call's `first`;
    /// zero in the fast states' rows).
    pub fn integrate<S: SplitSystem<N, M>>(
        &mut self,
        system: &S,
        t0: f64,
        x: &mut SVector<f64, N>,
        t_end: f64,
        first: Option<QuasiStatic<N, M>>,
    ) -> Result<(Statistics, QuasiStatic<N, M>), SolverError> {
        const { assert!(valid_slots::<N, M>(&S::SLOTS), "invalid fast slots") };
        // The condition of `check_interval` written out: through it this
        // hot path (a step per communication point) measured 25
        // instructions dearer per 1 ms step (callgrind, fat LTO).
        if !(t0.is_finite() && t_end.is_finite() && t_end > t0) {
            return Err(SolverError::InvalidInterval { t0, t_end });
        }
        let mut stats = Statistics::default();
        let mut memory = self.memory;
        let result = self.run(system, t0, x, t_end, first, &mut memory, &mut stats);
        self.statistics += stats;
        let last = result?;
        self.memory = memory;
        Ok((stats, last))
    }

    /// Makes the cache hold the modes' step scalars for a step `h`
    /// (recomputed only when `h` or the modes differ from the last ones);
    /// read in place, as `self.cache.steps`.
    fn refresh_mode_steps(&mut self, modes: &[Option<FastMode>; M], h: f64) {
        let cache = &mut self.cache;
        if !(cache.h == h && cache.modes == *modes) {
            cache.h = h;
            cache.modes = *modes;
            cache.steps = modes.map(|m| m.map(|m| ModeStep::new(m, h)));
            let present = modes.iter().flatten().count();
            cache.slow_count = (N - present).max(1);
        }
    }

    /// The integration of [`ExponentialSplit::integrate`]: on success
    /// `x` holds the end state; on error it is unchanged.
    #[allow(clippy::too_many_arguments)]
    fn run<S: SplitSystem<N, M>>(
        &mut self,
        system: &S,
        t0: f64,
        x_io: &mut SVector<f64, N>,
        t_end: f64,
        first: Option<QuasiStatic<N, M>>,
        memory: &mut IntegratorMemory,
        stats: &mut Statistics,
    ) -> Result<QuasiStatic<N, M>, SolverError> {
        let modes = system.fast_modes();
        let max_step = self.settings.max_step;
        let h_min = MIN_STEP_ULPS * f64::EPSILON * t0.abs().max(t_end.abs());
        let mut t = t0;
        let mut x = x_io.data.0[0];
        if !finite(&x) {
            return Err(SolverError::NonFiniteState { t });
        }
        let (g, mut f) = first.unwrap_or_else(|| {
            stats.rhs_evaluations += 1;
            system.quasi_static(t, x_io)
        });
        let mut g = g.data.0[0];
        zero_fast_rows::<S, N, M>(&mut g, &modes);
        if !(finite(&g) && finite(&f)) {
            return Err(SolverError::NonFiniteState { t });
        }
        let mut h = memory.next_step;
        if !(h.is_finite() && h > 0.0) {
            h = self.initial_step(system, t, x_io, &g, &modes, t_end - t, stats);
        }
        let mut attempts = 0usize;
        let mut rejected = false;
        loop {
            if attempts >= self.settings.max_steps_per_call {
                return Err(SolverError::TooManySteps { t, steps: attempts });
            }
            attempts += 1;
            h = h.min(max_step);
            let remaining = t_end - t;
            let (h_try, last) = if remaining <= STRETCH * h && remaining <= max_step {
                (remaining, true)
            } else if remaining < 2.0 * h {
                (0.5 * remaining, false)
            } else {
                (h, false)
            };
            if !last && h_try < h_min {
                return Err(SolverError::StepSizeTooSmall { t, h: h_try });
            }
            let t_next = if last { t_end } else { t + h_try };
            self.refresh_mode_steps(&modes, h_try);
            match self.attempt(system, t, &mut x, &mut g, &mut f, h_try, t_next, stats) {
                Ok(err) => {
                    stats.steps += 1;
                    memory.previous_step = h_try;
                    memory.previous_error = err;
                    // A step shortened only to meet t_end says nothing
                    // against the longer proposal: keep it (without
                    // the root when even the largest growth stays
                    // below it, as at 1 ms communication steps).
                    h = if rejected {
                        (h_try * growth(err)).min(h_try)
                    } else if h_try < h && h_try * MAX_GROWTH <= h {
                        h
                    } else if h_try < h {
                        (h_try * growth(err)).max(h)
                    } else {
                        h_try * growth(err)
                    };
                    t = t_next;
                    rejected = false;
                    if last || t >= t_end {
                        memory.next_step = h;
                        *x_io = SVector::from(x);
                        return Ok((SVector::from(g), f));
                    }
                    continue;
                }
                // Too large an error, or (infinite) a value that is not
                // finite: the step shrinks by at most MAX_SHRINK.
                Err(err) => h = h_try * growth(err).min(1.0),
            }
            stats.rejected += 1;
            rejected = true;
        }
    }

    /// One step of size `h` from `(t, x)` with `g, f = quasi_static(t, x)`,
    /// its last stage at `t_next`: on acceptance (error norm `<= 1`) `x`,
    /// `g`, `f` become the end's and the norm is returned; else they are
    /// unchanged and the norm (infinite if a value was not finite) is the
    /// error. On plain arrays, each stage its own instantiation of
    /// [`Stage::point`] with the pair's coefficients and the system's
    /// slots as constants.
    #[allow(clippy::too_many_arguments)]
    fn attempt<S: SplitSystem<N, M>>(
        &self,
        system: &S,
        t: f64,
        x: &mut [f64; N],
        g: &mut [f64; N],
        f: &mut [f64; M],
        h: f64,
        t_next: f64,
        stats: &mut Statistics,
    ) -> Result<f64, f64> {
        let steps = &self.cache.steps;
        // p = x + coupling tau i on the driven slow states.
        let mut p = *x;
        let mut transient = [0.0; M];
        for k in 0..M {
            if let Some(s) = &steps[k] {
                let slot = S::SLOTS[k];
                p[slot.slow] += s.shift * x[slot.index];
                transient[k] = x[slot.index] - f[k];
            }
        }
        let mut gs = [*g, [0.0; N], [0.0; N], [0.0; N]];
        let mut fs = [*f; 4];
        let mut point = p;
        let stage = Stage {
            slots: &S::SLOTS,
            p: &p,
            f,
            transient: &transient,
            steps,
            h,
        };
        stage.point::<1>(&gs, &fs, &mut point);
        evaluate(
            system,
            t + NODES[1] * h,
            &point,
            steps,
            &mut gs[1],
            &mut fs[1],
            stats,
        );
        stage.point::<2>(&gs, &fs, &mut point);
        evaluate(
            system,
            t + NODES[2] * h,
            &point,
            steps,
            &mut gs[2],
            &mut fs[2],
            stats,
        );
        stage.point::<3>(&gs, &fs, &mut point);
        // No check of the stages: every stage's rates enter the error
        // estimate with a non-zero weight and every F the next stage's
        // point or the end's currents, so a non-finite value makes the
        // estimate or the end state non-finite (checked below), and the
        // last stage's values are checked before they are returned.
        evaluate(system, t_next, &point, steps, &mut gs[3], &mut fs[3], stats);
        // The end: the last stage's point (FSAL), with the currents from
        // the exact F there.
        let mut x_new = point;
        for k in 0..M {
            if let Some(s) = &steps[k] {
                x_new[S::SLOTS[k].index] =
                    f[k] + (fs[3][k] - f[k]) * s.follow[3] + s.decay[3] * transient[k];
            }
        }
        if !finite(&x_new) {
            return Err(f64::INFINITY);
        }
        // The fast rows of every stage are zero: they add nothing.
        let st = &self.settings;
        let mut sum = 0.0;
        for i in 0..N {
            let mut e = ERROR_WEIGHTS[0] * gs[0][i];
            for k in 1..4 {
                e += ERROR_WEIGHTS[k] * gs[k][i];
            }
            let sc = st.atol[i] + st.rtol * x[i].abs().max(x_new[i].abs());
            let r = h * e / sc;
            sum += r * r;
        }
        let err = (sum / self.cache.slow_count as f64).sqrt();
        if !(err.is_finite() && finite(&fs[3])) {
            return Err(f64::INFINITY);
        }
        if err > 1.0 {
            return Err(err);
        }
        (*x, *g, *f) = (x_new, gs[3], fs[3]);
        Ok(err)
    }

    /// Starting step ([`super::starting_step`]) on the slow states, with
    /// the order-3 estimate's exponent.
    #[allow(clippy::too_many_arguments)]
    fn initial_step<S: SplitSystem<N, M>>(
        &self,
        system: &S,
        t: f64,
        x: &SVector<f64, N>,
        g: &[f64; N],
        modes: &[Option<FastMode>; M],
        span: f64,
        stats: &mut Statistics,
    ) -> f64 {
        let fast = |i: usize| (0..M).any(|k| modes[k].is_some() && S::SLOTS[k].index == i);
        super::starting_step(
            &self.settings,
            x,
            &SVector::from(*g),
            span,
            |i| !fast(i),
            |r| r.powf(ERROR_EXPONENT),
            |h0, x1| {
                stats.rhs_evaluations += 1;
                system.quasi_static(t + h0, x1).0
            },
        )
    }

    /// Snapshot of the memory between calls (for FMU state save).
    pub fn memory(&self) -> IntegratorMemory {
        self.memory
    }

    /// Restores a snapshot from [`ExponentialSplit::memory`]; with the same
    /// state and settings the continuation is bit-exact. Invalid values
    /// mean "no history".
    pub fn set_memory(&mut self, memory: IntegratorMemory) {
        self.memory = memory;
    }

    /// Forgets the step-size history.
    pub fn restart(&mut self) {
        self.memory = IntegratorMemory::default();
    }

    /// Cumulative statistics since construction.
    pub fn statistics(&self) -> Statistics {
        self.statistics
    }
}

/// What every stage of one attempt shares ([`ExponentialSplit::attempt`]).
struct Stage<'a, const N: usize, const M: usize> {
    /// The system's slots ([`SplitSystem::SLOTS`], a constant).
    slots: &'a [FastSlot; M],
    /// `p` at the step start.
    p: &'a [f64; N],
    /// The quasi-static values `F` at the step start.
    f: &'a [f64; M],
    /// The currents' distance from `F` at the step start.
    transient: &'a [f64; M],
    steps: &'a [Option<ModeStep>; M],
    h: f64,
}

impl<const N: usize, const M: usize> Stage<'_, N, M> {
    /// The point of stage `S` (1, 2 or 3) into `point`: the slow states
    /// `p + h sum_j a_Sj G_j` (stage 3: the weights), then the fast states
    /// by the exponential solution with `F` extrapolated linearly from the
    /// step start through the last stage, and the slow states they drive
    /// shifted back from `p` to the momentum.
    #[inline(always)]
    fn point<const S: usize>(&self, gs: &[[f64; N]; 4], fs: &[[f64; M]; 4], point: &mut [f64; N]) {
        let a: [f64; 3] = match S {
            1 => [0.5, 0.0, 0.0],
            2 => [0.0, 0.75, 0.0],
            _ => WEIGHTS,
        };
        let h = self.h;
        for (i, v) in point.iter_mut().enumerate() {
            let mut acc = self.p[i];
            for j in 0..S {
                if a[j] != 0.0 {
                    acc += (h * a[j]) * gs[j][i];
                }
            }
            *v = acc;
        }
        for (k, step) in self.steps.iter().enumerate() {
            if let Some(s) = step {
                let slot = self.slots[k];
                let f = self.f[k];
                let reach = if S == 1 {
                    0.0
                } else {
                    (fs[S - 1][k] - f) * (NODES[S] / NODES[S - 1])
                };
                let i = f + reach * s.follow[S] + s.weight[S] * self.transient[k];
                point[slot.slow] -= s.shift * i;
                point[slot.index] = i;
            }
        }
    }
}

/// One evaluation of [`SplitSystem::quasi_static`] at a stage point into
/// `g`, `f`, with the fast rows of `g` zeroed.
#[inline(always)]
fn evaluate<S: SplitSystem<N, M>, const N: usize, const M: usize>(
    system: &S,
    t: f64,
    point: &[f64; N],
    steps: &[Option<ModeStep>; M],
    g: &mut [f64; N],
    f: &mut [f64; M],
    stats: &mut Statistics,
) {
    stats.rhs_evaluations += 1;
    let (rates, values) = system.quasi_static(t, &SVector::from(*point));
    *g = rates.data.0[0];
    *f = values;
    for k in 0..M {
        if steps[k].is_some() {
            g[S::SLOTS[k].index] = 0.0;
        }
    }
}

/// Zeroes the rows of the fast states of the modes present in `g` (the
/// error estimate sums every row).
fn zero_fast_rows<S: SplitSystem<N, M>, const N: usize, const M: usize>(
    g: &mut [f64; N],
    modes: &[Option<FastMode>; M],
) {
    for k in 0..M {
        if modes[k].is_some() {
            g[S::SLOTS[k].index] = 0.0;
        }
    }
}

/// `h_new / h` of the standard controller, `SAFETY err^(-1/(q+1))`, within
/// `[MAX_SHRINK, MAX_GROWTH]`.
fn growth(err: f64) -> f64 {
    if err <= 0.0 {
        return MAX_GROWTH;
    }
    (SAFETY / err.cbrt()).clamp(MAX_SHRINK, MAX_GROWTH)
}

/// Whether every entry of `v` is finite: `0 c` is zero for a finite `c`
/// and NaN for an infinite or NaN one, and a NaN stays in the sum (two
/// instructions an entry, no branch).
fn finite(v: &[f64]) -> bool {
    v.iter().fold(0.0, |sum, &c| sum + 0.0 * c) == 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The branch-free finiteness check refuses every infinity and NaN
    /// in any position and passes the extreme finite values.
    #[test]
    fn finite_refuses_infinities_and_nan_anywhere() {
        let ok = [f64::MAX, -f64::MAX, f64::MIN_POSITIVE, -0.0, 0.0, 1e-320];
        assert!(finite(&ok));
        assert!(finite(&[]));
        for bad in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
            for k in 0..ok.len() {
                let mut v = ok;
                v[k] = bad;
                assert!(!finite(&v), "{bad} at {k}");
            }
        }
    }

    /// The corrected transient weights integrate e^(-s/tau) exactly for
    /// every h/tau, and tend to the plain decay for h << tau.
    #[test]
    fn transient_weights_integrate_the_decay_exactly() {
        for r in [1e-6, 1e-3, 0.1, 1.0, 9.3, 93.0, 1e4] {
            let mode = FastMode {
                coupling: 1.0,
                tau: 1.0,
            };
            let s = ModeStep::new(mode, r);
            let exact = -(-r).exp_m1() / r;
            let got: f64 = (0..3).map(|k| WEIGHTS[k] * s.weight[k]).sum();
            assert!((got - exact).abs() < 1e-14, "r {r}: {got} vs {exact}");
            for (k, c) in NODES.iter().enumerate() {
                assert!((s.decay[k] - (-c * r).exp()).abs() < 1e-15);
                let y = c * r;
                let psi = if y == 0.0 {
                    0.0
                } else {
                    1.0 + (-y).exp_m1() / y
                };
                assert!((s.follow[k] - psi).abs() < 1e-12, "{k} {r}");
            }
            if r < 1e-2 {
                assert!((s.weight[1] - s.decay[1]).abs() < 1e-8);
            }
        }
    }
}
