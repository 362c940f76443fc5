//! The Rosenbrock-W method ROS34PW2 with its Jacobian and sparse LU kept
//! across steps and calls: the integrator of the full bond-graph TRMS
//! (61 states), where a Rodas4 step's fresh Jacobian and factorization
//! were half of its cost.
//!
//! **Method.** ROS34PW2 of J. Rang and L. Angermann, "New Rosenbrock
//! W-methods of order 3 for partial differential algebraic equations of
//! index 1", BIT Numerical Mathematics 45 (2005) 761-787: four stages,
//! order 3 with an embedded solution of order 2, stiffly accurate,
//! L-stable (`R(inf) = 0`), and a *W-method*: its order conditions hold
//! for any matrix `W` in place of the exact Jacobian (Hairer-Wanner II,
//! Sect. IV.7, "W-methods"; T. Steihaug and A. Wolfbrandt, Math. Comp. 33
//! (1979) 521-534). A Rosenbrock method such as Rodas4 keeps its order
//! only with the exact Jacobian at every step; with a Jacobian a few
//! steps old it drops to order 1 or 2 without its error estimate seeing
//! it. A W-method's order and its estimate stay valid whatever `W`, so
//! reusing `W` costs stability, step size and a larger error constant,
//! not order; the last is not what the estimate (of the embedded
//! solution's error) sees, hence the age cap below (docs/full-model.md,
//! "The integrator", measures it).
//!
//! **What is kept, and the reuse rule.** The Jacobian `W` (evaluated at
//! some earlier step start `(t_J, x_J)`) and the factorization of
//! `I/(h' gamma) - W` for the step `h'` it was made for. The
//! factorization serves only a step of that size: a step `h` with it is
//! the W-method with the matrix `W - (1/(h' gamma) - 1/(h gamma)) I`,
//! whose shift grows like `1/h`, and a `W` that is not bounded as
//! `h -> 0` breaks the order conditions (measured: with `h' = 1.2 h` the
//! local error falls only like `h`, not even consistent; the unit tests
//! below). So:
//! - the Jacobian is evaluated at a step start when none is kept, when
//!   it was kept over [`MAX_JACOBIAN_AGE`] accepted steps, and after a
//!   rejected attempt made with an older one (the step is retried from
//!   the same start with a fresh Jacobian; a rejection with a fresh one
//!   only shrinks the step);
//! - the factorization is redone when the Jacobian is new or the step
//!   differs from `h'` by more than [`SAME_STEP`] (relative: the landing
//!   steps `t_end - t` of equal communication steps differ in their last
//!   bits);
//! - the step-size controller keeps `h'` when it proposes a step between
//!   `h'` and [`KEEP_STEP_GROWTH`] times it (the hysteresis of Hairer's
//!   RADAU5, `QUOT1 = 1`, `QUOT2 = 1.2`): growing by less is not worth a
//!   factorization.
//!
//! With equal communication steps (the full TRMS at 10 ms takes each as
//! two equal steps), that is one Jacobian and one factorization per
//! [`MAX_JACOBIAN_AGE`] steps, and four right-hand sides and five sparse
//! solves (four stages, one for the error filter) per step.
//!
//! **Error estimate** `sum (b_i - bhat_i) k_i`, filtered by
//! `(I - h gamma W)^-1` as Rodas4's (Shampine 1982; see
//! [`super::rosenbrock`]), controller exponent `1/3`.
//!
//! Only exact landings: it has no continuous extension, and steps past
//! communication points (held inputs) stay with Rodas4, whose order 4
//! takes longer steps there.

use nalgebra::{SMatrix, SVector};

use super::controller::{accepted_step, step_divisor, MAX_SHRINK};
use super::lu::Lu;
use super::rosenbrock::{choose_step, filtered_error, finite_slice, Factors};
use super::sparse_lu::SparseLu;
use super::{
    check_interval, starting_step, IntegratorMemory, OdeSystem, SolverError, SolverSettings,
    Statistics,
};

/// Stages of ROS34PW2.
const STAGES: usize = 4;

/// The diagonal coefficient gamma of ROS34PW2 (Rang-Angermann, Table 2):
/// the root of `x^3 - 3x^2 + 3x/2 - 1/6` that makes the method L-stable.
const GAMMA: f64 = 4.358_665_215_084_59e-1;

/// `alpha_ij` (strictly lower) of ROS34PW2.
const ALPHA: [[f64; STAGES]; STAGES] = [
    [0.0; STAGES],
    [8.717_330_430_169_18e-1, 0.0, 0.0, 0.0],
    [
        8.445_706_001_536_942e-1,
        -1.129_906_423_648_419e-1,
        0.0,
        0.0,
    ],
    [0.0, 0.0, 1.0, 0.0],
];

/// `gamma_ij` (lower, diagonal `GAMMA`) of ROS34PW2.
const GAMMA_MATRIX: [[f64; STAGES]; STAGES] = [
    [GAMMA, 0.0, 0.0, 0.0],
    [-8.717_330_430_169_18e-1, GAMMA, 0.0, 0.0],
    [
        -9.033_805_701_304_408e-1,
        5.418_067_238_809_533e-2,
        GAMMA,
        0.0,
    ],
    [
        2.421_238_070_609_535e-1,
        -1.223_250_583_904_515,
        5.452_602_553_351_021e-1,
        GAMMA,
    ],
];

/// Weights `b_i` of the order-3 solution.
const B: [f64; STAGES] = [
    2.421_238_070_609_535e-1,
    -1.223_250_583_904_515,
    1.545_260_255_335_102,
    GAMMA,
];

/// Weights `bhat_i` of the embedded order-2 solution.
const B_HAT: [f64; STAGES] = [
    3.781_090_314_581_937e-1,
    -9.604_229_221_242_318e-2,
    0.5,
    2.179_332_607_542_295e-1,
];

/// ROS34PW2 in the transformed variables `u_i = sum_j gamma_ij k_j`
/// (Hairer-Wanner II, Sect. IV.7): with `A = alpha Gamma^-1`,
/// `C = diag(1/gamma) - Gamma^-1`, `m = b Gamma^-1`,
/// `e = (b - bhat) Gamma^-1`, the stages are
///
/// ```text
/// (I/(h gamma) - W) u_i = f(t + c_i h, x + sum_{j<i} a_ij u_j)
///                         + sum_{j<i} (C_ij / h) u_j + h d_i f_t,
/// x_new = x + sum_i m_i u_i,   error estimate = sum_i e_i u_i.
/// ```
struct Transformed {
    a: [[f64; STAGES]; STAGES],
    c: [[f64; STAGES]; STAGES],
    nodes: [f64; STAGES],
    gamma_sums: [f64; STAGES],
    m: [f64; STAGES],
    e: [f64; STAGES],
}

/// `Gamma^-1` of a lower triangular `Gamma` by forward substitution.
const fn lower_inverse(g: &[[f64; STAGES]; STAGES]) -> [[f64; STAGES]; STAGES] {
    let mut inv = [[0.0; STAGES]; STAGES];
    let mut col = 0;
    while col < STAGES {
        let mut i = col;
        while i < STAGES {
            let mut s = if i == col { 1.0 } else { 0.0 };
            let mut k = col;
            while k < i {
                s -= g[i][k] * inv[k][col];
                k += 1;
            }
            inv[i][col] = s / g[i][i];
            i += 1;
        }
        col += 1;
    }
    inv
}

/// `v Gamma^-1` (a row vector times the inverse).
const fn row_times(v: &[f64; STAGES], inv: &[[f64; STAGES]; STAGES]) -> [f64; STAGES] {
    let mut out = [0.0; STAGES];
    let mut j = 0;
    while j < STAGES {
        let mut i = 0;
        while i < STAGES {
            out[j] += v[i] * inv[i][j];
            i += 1;
        }
        j += 1;
    }
    out
}

const fn transform() -> Transformed {
    let inv = lower_inverse(&GAMMA_MATRIX);
    let mut t = Transformed {
        a: [[0.0; STAGES]; STAGES],
        c: [[0.0; STAGES]; STAGES],
        nodes: [0.0; STAGES],
        gamma_sums: [0.0; STAGES],
        m: row_times(&B, &inv),
        e: [0.0; STAGES],
    };
    let mut difference = [0.0; STAGES];
    let mut i = 0;
    while i < STAGES {
        difference[i] = B[i] - B_HAT[i];
        t.a[i] = row_times(&ALPHA[i], &inv);
        let mut j = 0;
        while j < STAGES {
            t.nodes[i] += ALPHA[i][j];
            t.gamma_sums[i] += GAMMA_MATRIX[i][j];
            if j < i {
                t.c[i][j] = -inv[i][j];
            }
            j += 1;
        }
        i += 1;
    }
    t.e = row_times(&difference, &inv);
    t
}

/// The transformed coefficients, computed at compile time.
const TAB: Transformed = transform();

/// Accepted steps a Jacobian is kept over before it is evaluated afresh
/// (besides after a rejection with an older one). Measured on the full
/// TRMS at 10 ms with a 1 Hz 2.5 V sine on both motors: see
/// docs/full-model.md ("The integrator").
pub const MAX_JACOBIAN_AGE: u32 = 20;

/// The factorization of `I/(h' gamma) - W` is reused for a step `h`
/// with `|h/h' - 1| <= SAME_STEP`: the mismatch acts as an error of
/// `SAME_STEP / gamma` in `h W`, far below any tolerance.
pub const SAME_STEP: f64 = 1e-9;

/// A proposed step between `h'` (the factored one) and this many times
/// it is replaced by `h'`.
pub const KEEP_STEP_GROWTH: f64 = 1.2;

/// Consecutive exactly singular iteration matrices tolerated.
const MAX_SINGULAR: u32 = 5;
/// Steps below this many ulps of `max(|t|, |t_end|)` are "too small".
const MIN_STEP_ULPS: f64 = 10.0;

/// `x^(1/3)`: the controller's root for the embedded order 2.
fn error_root(x: f64) -> f64 {
    x.cbrt()
}

/// Where the kept Jacobian was evaluated, and how it is factored: what an
/// FMU state must carry for a restored run to continue bit for bit (the
/// caller re-evaluates the Jacobian there, [`WMethod::restore_jacobian`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeptJacobian<const N: usize> {
    /// Time of its evaluation.
    pub t: f64,
    /// State of its evaluation.
    pub x: SVector<f64, N>,
    /// The step `h'` of the kept factorization of `I/(h' gamma) - W`.
    pub factored_step: f64,
    /// Accepted steps made with it.
    pub age: u32,
    /// Its evaluation count ([`Statistics::jacobian_evaluations`] when it
    /// was made): tells a caller that it changed during a call.
    pub serial: u64,
}

/// Which factorization is current.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Factored {
    None,
    Sparse,
    Dense,
}

/// The ROS34PW2 integrator over a sparse Jacobian pattern (see the
/// module documentation): settings, step-size memory, the kept Jacobian
/// and its factorization. Construct once; stepping does not allocate.
pub struct WMethod<const N: usize> {
    settings: SolverSettings<N>,
    memory: IntegratorMemory,
    statistics: Statistics,
    sparse: SparseLu<N>,
    /// Partial pivoting, for a Jacobian whose static pivots are refused.
    dense: Box<Lu<N>>,
    factored: Factored,
    /// The kept Jacobian (only the pattern's entries are written).
    jacobian: Box<SMatrix<f64, N, N>>,
    kept: Option<KeptJacobian<N>>,
}

/// Outcome of one step attempt.
enum Attempt<const N: usize> {
    /// The new state and the weighted norm of the filtered error.
    Done { x_new: [f64; N], err: f64 },
    /// A stage, the new state or the estimate is not finite.
    NonFinite,
}

impl<const N: usize> WMethod<N> {
    /// An integrator with validated `settings` for Jacobians zero outside
    /// `pattern` (row, column); allocates its factors once.
    pub fn new(
        settings: SolverSettings<N>,
        pattern: impl IntoIterator<Item = (usize, usize)>,
    ) -> Result<Self, SolverError> {
        settings.validate()?;
        Ok(Self {
            settings,
            memory: IntegratorMemory::default(),
            statistics: Statistics::default(),
            sparse: SparseLu::new(pattern),
            dense: Box::new(Lu::new()),
            factored: Factored::None,
            jacobian: Box::new(SMatrix::zeros()),
            kept: None,
        })
    }

    /// Advances `x` from `t0` to exactly `t_end` with error control (see
    /// [`super::Rosenbrock::integrate`] for the contract: on error, `x`
    /// and the memory are as on entry; the kept Jacobian may have been
    /// renewed, which changes no result's validity).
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
        let mut stats = Statistics::default();
        let mut memory = self.memory;
        let result = self.run(system, t0, *x, t_end, &mut memory, &mut stats);
        self.statistics += stats;
        *x = result?;
        self.memory = memory;
        Ok(stats)
    }

    /// Evaluates the Jacobian at `(t, x)` into the kept one (no
    /// factorization yet); `false` if an entry is not finite.
    fn evaluate_jacobian<S: OdeSystem<N>>(
        &mut self,
        system: &S,
        t: f64,
        x: &SVector<f64, N>,
        fx: &SVector<f64, N>,
        stats: &mut Statistics,
    ) -> bool {
        stats.jacobian_evaluations += 1;
        system.jacobian_into(t, x, fx, &mut self.jacobian);
        self.factored = Factored::None;
        let serial = self.statistics.jacobian_evaluations + stats.jacobian_evaluations;
        self.kept = Some(KeptJacobian {
            t,
            x: *x,
            factored_step: f64::NAN,
            age: 0,
            serial,
        });
        self.sparse.finite_on_pattern(&self.jacobian)
    }

    /// Factors `I/(h gamma) - W` (sparse, else dense); `false` if both
    /// are singular.
    fn factor(&mut self, h: f64, stats: &mut Statistics) -> bool {
        stats.lu_decompositions += 1;
        let shift = 1.0 / (h * GAMMA);
        self.factored = if self.sparse.refactor_shifted(&self.jacobian, shift) {
            Factored::Sparse
        } else if self.dense.refactor_shifted(&self.jacobian, shift) {
            Factored::Dense
        } else {
            Factored::None
        };
        if let Some(k) = self.kept.as_mut() {
            k.factored_step = if self.factored == Factored::None {
                f64::NAN
            } else {
                h
            };
        }
        self.factored != Factored::None
    }

    /// Whether the kept factorization serves a step of `h`.
    fn factor_serves(&self, h: f64) -> bool {
        match (&self.kept, self.factored) {
            (_, Factored::None) | (None, _) => false,
            (Some(k), _) => (h / k.factored_step - 1.0).abs() <= SAME_STEP,
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn run<S: OdeSystem<N>>(
        &mut self,
        system: &S,
        t0: f64,
        x0: SVector<f64, N>,
        t_end: f64,
        memory: &mut IntegratorMemory,
        stats: &mut Statistics,
    ) -> Result<SVector<f64, N>, SolverError> {
        let max_step = self.settings.max_step;
        let h_min = MIN_STEP_ULPS * f64::EPSILON * t0.abs().max(t_end.abs());
        let (mut t, mut x) = (t0, x0);
        let mut h = memory.next_step;
        let mut attempts = 0usize;
        let mut u = [[0.0; N]; STAGES];
        // Checked once: every later step start is an accepted step's end,
        // which `attempt` checked.
        if !finite_slice(x.as_slice()) {
            return Err(SolverError::NonFiniteState { t });
        }
        loop {
            stats.rhs_evaluations += 1;
            let fx = system.rhs(t, &x);
            if !finite_slice(fx.as_slice()) {
                return Err(SolverError::NonFiniteState { t });
            }
            if !(h.is_finite() && h > 0.0) {
                h = starting_step(
                    &self.settings,
                    &x,
                    &fx,
                    t_end - t,
                    |_| true,
                    error_root,
                    |h0, x1| {
                        stats.rhs_evaluations += 1;
                        system.rhs(t + h0, x1)
                    },
                );
            }
            let stale = self.kept.as_ref().is_none_or(|k| k.age >= MAX_JACOBIAN_AGE);
            let mut fresh = false;
            if stale {
                if !self.evaluate_jacobian(system, t, &x, &fx, stats) {
                    self.kept = None;
                    return Err(SolverError::NonFiniteState { t });
                }
                fresh = true;
            }
            let dfdt = system.time_derivative(t, &x, &fx);
            // One pass for the common case (an autonomous system: all zero,
            // hence finite), a second only for a non-zero one; over the
            // slice, which vectorizes (nalgebra's matrix iterator, which
            // handles strides, took 1,100 instructions per pass here).
            let autonomous = dfdt
                .as_slice()
                .iter()
                .fold(true, |zero, d| zero & (*d == 0.0));
            if !autonomous && !finite_slice(dfdt.as_slice()) {
                return Err(SolverError::NonFiniteState { t });
            }

            let mut rejected = false;
            let mut singular = 0u32;
            loop {
                if attempts >= self.settings.max_steps_per_call {
                    return Err(SolverError::TooManySteps { t, steps: attempts });
                }
                attempts += 1;
                h = h.min(max_step);
                let (h_try, last) = choose_step(h, t_end - t, max_step);
                if !last && h_try < h_min {
                    return Err(SolverError::StepSizeTooSmall { t, h: h_try });
                }
                if !self.factor_serves(h_try) && !self.factor(h_try, stats) {
                    singular += 1;
                    if singular >= MAX_SINGULAR {
                        return Err(SolverError::SingularMatrix { t });
                    }
                    h = h_try * 0.5;
                    stats.rejected += 1;
                    rejected = true;
                    continue;
                }
                let t_next = if last { t_end } else { t + h_try };
                // One call through a trait object (ten solves per 10 ms
                // of the full model: the dispatch is a few instructions
                // against their 11,000 each).
                let lu: &dyn Factors<N> = match self.factored {
                    Factored::Dense => &*self.dense,
                    _ => &self.sparse,
                };
                let outcome = self.attempt(
                    system, lu, t, &x, &fx, &dfdt, autonomous, h_try, t_next, &mut u, stats,
                );
                match outcome {
                    Attempt::Done { x_new, err } if err <= 1.0 => {
                        stats.steps += 1;
                        if let Some(k) = self.kept.as_mut() {
                            k.age += 1;
                        }
                        let h_new = accepted_step(memory, h_try, err, rejected, error_root);
                        h = if h_try < h && !rejected {
                            h_new.max(h)
                        } else {
                            h_new
                        };
                        if let Some(k) = &self.kept {
                            let r = h / k.factored_step;
                            if (1.0..=KEEP_STEP_GROWTH).contains(&r) {
                                h = k.factored_step;
                            }
                        }
                        let x_new = SVector::from(x_new);
                        if last || t_next >= t_end {
                            memory.next_step = h;
                            return Ok(x_new);
                        }
                        t = t_next;
                        x = x_new;
                        break;
                    }
                    Attempt::Done { err, .. } => h = h_try / step_divisor(err, error_root),
                    Attempt::NonFinite => h = h_try * MAX_SHRINK,
                }
                stats.rejected += 1;
                rejected = true;
                // A rejection with a Jacobian older than this step: retry
                // with a fresh one before trusting the smaller step alone.
                if !fresh {
                    if !self.evaluate_jacobian(system, t, &x, &fx, stats) {
                        self.kept = None;
                        return Err(SolverError::NonFiniteState { t });
                    }
                    fresh = true;
                    h = h.max(h_try * 0.5);
                }
            }
        }
    }

    /// One ROS34PW2 step of `h` from `(t, x)` with the factorization `lu`
    /// (of `I/(h' gamma) - W`); its last stage at `t_next`.
    ///
    /// Every stage combination is one pass over the components
    /// ([`combine`]): the stage's argument `x + sum_j a_ij u_j`, its
    /// right-hand side `f + sum_j (C_ij / h) u_j`, and the new state with
    /// the error estimate together (with their finiteness), instead of a
    /// pass per term. The sums are taken in the same order as term by
    /// term, so the results are the same to the bit.
    #[allow(clippy::too_many_arguments)]
    fn attempt<S: OdeSystem<N>>(
        &self,
        system: &S,
        lu: &dyn Factors<N>,
        t: f64,
        x: &SVector<f64, N>,
        fx: &SVector<f64, N>,
        dfdt: &SVector<f64, N>,
        autonomous: bool,
        h: f64,
        t_next: f64,
        u: &mut [[f64; N]; STAGES],
        stats: &mut Statistics,
    ) -> Attempt<N> {
        let x0 = &x.data.0[0];
        let ft = &dfdt.data.0[0];
        let mut arg = SVector::<f64, N>::zeros();
        for i in 0..STAGES {
            let (done, rest) = u.split_at_mut(i);
            let ui = &mut rest[0];
            if i == 0 {
                *ui = fx.data.0[0];
            } else {
                combine(&mut arg.data.0[0], x0, &TAB.a[i][..i], done);
                let t_stage = if TAB.nodes[i] == 1.0 {
                    t_next
                } else {
                    t + TAB.nodes[i] * h
                };
                stats.rhs_evaluations += 1;
                let f = system.rhs(t_stage, &arg);
                if !finite_slice(f.as_slice()) {
                    return Attempt::NonFinite;
                }
                let mut c = [0.0; STAGES];
                for (cj, &tab) in c.iter_mut().zip(&TAB.c[i][..i]) {
                    *cj = tab / h;
                }
                combine(ui, &f.data.0[0], &c[..i], done);
            }
            if !autonomous {
                let hd = h * TAB.gamma_sums[i];
                for (r, d) in ui.iter_mut().zip(ft) {
                    *r += hd * d;
                }
            }
            lu.solve_array(ui);
        }
        let mut x_new = [0.0; N];
        let mut estimate = [0.0; N];
        let [u0, u1, u2, u3] = &*u;
        let (m, e) = (TAB.m, TAB.e);
        let mut finite = true;
        for k in 0..N {
            let xk = x0[k] + m[0] * u0[k] + m[1] * u1[k] + m[2] * u2[k] + m[3] * u3[k];
            let ek = 0.0 + e[0] * u0[k] + e[1] * u1[k] + e[2] * u2[k] + e[3] * u3[k];
            finite &= xk.is_finite() & ek.is_finite();
            x_new[k] = xk;
            estimate[k] = ek;
        }
        if !finite {
            return Attempt::NonFinite;
        }
        // Shampine's filter: the norm of (I - h gamma W)^-1 estimate.
        let err = filtered_error(&self.settings, lu, GAMMA, h, x0, &x_new, estimate);
        if err.is_finite() {
            Attempt::Done { x_new, err }
        } else {
            Attempt::NonFinite
        }
    }

    /// Where the kept Jacobian was evaluated (FMU states).
    pub fn kept_jacobian(&self) -> Option<KeptJacobian<N>> {
        self.kept
    }

    /// Re-evaluates the Jacobian at `kept`'s point with `system` (which
    /// must be the system it was evaluated with) and refactors it at its
    /// step, so that the run continues as the saved one did; `None`
    /// forgets it. Refused (and forgotten) if the Jacobian is not finite
    /// there.
    pub fn restore_jacobian<S: OdeSystem<N>>(
        &mut self,
        system: &S,
        kept: Option<KeptJacobian<N>>,
    ) -> Result<(), &'static str> {
        self.factored = Factored::None;
        self.kept = None;
        let Some(k) = kept else {
            return Ok(());
        };
        if !(k.t.is_finite() && finite_slice(k.x.as_slice())) {
            return Err("its kept Jacobian's point is not finite");
        }
        let mut stats = Statistics::default();
        let fx = system.rhs(k.t, &k.x);
        if !self.evaluate_jacobian(system, k.t, &k.x, &fx, &mut stats) {
            self.kept = None;
            return Err("its kept Jacobian is not finite");
        }
        if k.factored_step.is_finite()
            && k.factored_step > 0.0
            && !self.factor(k.factored_step, &mut stats)
        {
            self.kept = None;
            return Err("its kept Jacobian's iteration matrix is singular");
        }
        if let Some(mine) = self.kept.as_mut() {
            mine.age = k.age;
            mine.serial = k.serial;
            mine.factored_step = k.factored_step;
        }
        Ok(())
    }

    /// Snapshot of the step-size memory (FMU states).
    pub fn memory(&self) -> IntegratorMemory {
        self.memory
    }

    /// Restores [`WMethod::memory`].
    pub fn set_memory(&mut self, memory: IntegratorMemory) {
        self.memory = memory;
    }

    /// Cumulative statistics since construction.
    pub fn statistics(&self) -> Statistics {
        self.statistics
    }
}

/// `out = base + sum_j w[j] v[j]` in one pass over the components, the
/// terms added left to right (the order of a pass per term, so the same
/// bits). ROS34PW2's stages combine one to three earlier stages; other
/// lengths take the same sums term by term.
#[inline(always)]
fn combine<const N: usize>(out: &mut [f64; N], base: &[f64; N], w: &[f64], v: &[[f64; N]]) {
    match (w, v) {
        ([a], [p]) => {
            for k in 0..N {
                out[k] = base[k] + a * p[k];
            }
        }
        ([a, b], [p, q]) => {
            for k in 0..N {
                out[k] = base[k] + a * p[k] + b * q[k];
            }
        }
        ([a, b, c], [p, q, r]) => {
            for k in 0..N {
                out[k] = base[k] + a * p[k] + b * q[k] + c * r[k];
            }
        }
        _ => {
            *out = *base;
            for (wj, vj) in w.iter().zip(v) {
                for (o, p) in out.iter_mut().zip(vj) {
                    *o += wj * p;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pendulum `x'' = -sin x` with a Jacobian that is any fixed
    /// matrix `w` (or the exact one for `w = None`).
    struct Pendulum {
        w: Option<[[f64; 2]; 2]>,
    }

    impl OdeSystem<2> for Pendulum {
        fn rhs(&self, _t: f64, x: &SVector<f64, 2>) -> SVector<f64, 2> {
            SVector::from([x[1], -x[0].sin()])
        }
        fn jacobian(
            &self,
            _t: f64,
            x: &SVector<f64, 2>,
            _f: &SVector<f64, 2>,
        ) -> SMatrix<f64, 2, 2> {
            let w = self.w.unwrap_or([[0.0, 1.0], [-x[0].cos(), 0.0]]);
            SMatrix::<f64, 2, 2>::new(w[0][0], w[0][1], w[1][0], w[1][1])
        }
        fn time_derivative(
            &self,
            _t: f64,
            _x: &SVector<f64, 2>,
            _f: &SVector<f64, 2>,
        ) -> SVector<f64, 2> {
            SVector::zeros()
        }
    }

    /// The pendulum's exact flow over `h` from `x`, by 4,000 classical
    /// Runge-Kutta steps (an independent integrator; its error, about
    /// 1e-17 h^4... far below the W-method's local error).
    fn flow(x: [f64; 2], h: f64) -> [f64; 2] {
        let f = |y: [f64; 2]| [y[1], -y[0].sin()];
        let n = 4000;
        let dt = h / n as f64;
        let mut y = x;
        for _ in 0..n {
            let k1 = f(y);
            let k2 = f([y[0] + 0.5 * dt * k1[0], y[1] + 0.5 * dt * k1[1]]);
            let k3 = f([y[0] + 0.5 * dt * k2[0], y[1] + 0.5 * dt * k2[1]]);
            let k4 = f([y[0] + dt * k3[0], y[1] + dt * k3[1]]);
            for k in 0..2 {
                y[k] += dt / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k]);
            }
        }
        y
    }

    /// One step's local error and error estimate, the iteration matrix
    /// factored at `factored_step` (not necessarily `h`).
    fn one_step(system: &Pendulum, h: f64, factored_step: f64) -> (f64, f64) {
        let settings = SolverSettings::<2> {
            rtol: 1e-6,
            atol: SVector::repeat(1e-6),
            ..SolverSettings::default()
        };
        let mut w = WMethod::<2>::new(settings, [(0, 0), (0, 1), (1, 0), (1, 1)]).unwrap();
        let mut stats = Statistics::default();
        let x = SVector::from([1.0, 0.5]);
        let fx = system.rhs(0.0, &x);
        assert!(w.evaluate_jacobian(system, 0.0, &x, &fx, &mut stats));
        assert!(w.factor(factored_step, &mut stats));
        let mut u = [[0.0; 2]; STAGES];
        let Attempt::Done { x_new, err } = w.attempt(
            system,
            &w.sparse,
            0.0,
            &x,
            &fx,
            &SVector::zeros(),
            true,
            h,
            h,
            &mut u,
            &mut stats,
        ) else {
            panic!("finite step")
        };
        let exact = flow([1.0, 0.5], h);
        let local = ((x_new[0] - exact[0]).powi(2) + (x_new[1] - exact[1]).powi(2)).sqrt();
        (local, err)
    }

    /// The W-property, measured: with the exact Jacobian and with a fixed
    /// matrix unrelated to it (and with a factorization made for a step
    /// longer by `SAME_STEP`), halving the step divides the local error by
    /// about 2^4 (order 3) and the error estimate by about 2^3 (the
    /// embedded order 2). A Rosenbrock method that is not a W-method
    /// (Rodas4) loses its order with the wrong matrix.
    #[test]
    fn keeps_its_order_with_any_jacobian() {
        let wrong = Some([[-3.0, 0.4], [0.7, -2.0]]);
        let close = 1.0 + SAME_STEP;
        for (w, stretch) in [(None, 1.0), (wrong, 1.0), (None, close), (wrong, close)] {
            let system = Pendulum { w };
            let h = 0.02;
            let (l1, e1) = one_step(&system, h, h * stretch);
            let (l2, e2) = one_step(&system, h / 2.0, h / 2.0 * stretch);
            let (local_ratio, estimate_ratio) = (l1 / l2, e1 / e2);
            assert!(
                (12.0..21.0).contains(&local_ratio),
                "{w:?} x{stretch}: local error ratio {local_ratio}"
            );
            assert!(
                (6.0..10.5).contains(&estimate_ratio),
                "{w:?} x{stretch}: estimate ratio {estimate_ratio}"
            );
        }
    }

    /// Why a factorization serves only its own step: made for a step 1.2
    /// times longer, the shift's error `(1 - 1/1.2)/(h gamma)` grows like
    /// `1/h` and the local error falls only like `h` (halving the step
    /// halves it: not even consistent).
    #[test]
    fn a_factorization_for_another_step_costs_the_order() {
        let system = Pendulum { w: None };
        let h = 0.02;
        let (l1, _) = one_step(&system, h, h * 1.2);
        let (l2, _) = one_step(&system, h / 2.0, h / 2.0 * 1.2);
        let ratio = l1 / l2;
        assert!((1.5..3.0).contains(&ratio), "local error ratio {ratio}");
    }

    /// `x' = -x` with a time derivative that is NaN from `t >= t_bad`
    /// (a non-autonomous system gone bad), or a right-hand side that is
    /// NaN once `x` falls below `x_bad`.
    struct Decay {
        t_bad: f64,
        x_bad: f64,
    }

    impl OdeSystem<1> for Decay {
        fn rhs(&self, _t: f64, x: &SVector<f64, 1>) -> SVector<f64, 1> {
            SVector::from([if x[0] < self.x_bad { f64::NAN } else { -x[0] }])
        }
        fn jacobian(
            &self,
            _t: f64,
            _x: &SVector<f64, 1>,
            _f: &SVector<f64, 1>,
        ) -> SMatrix<f64, 1, 1> {
            SMatrix::from([[-1.0]])
        }
        fn time_derivative(
            &self,
            t: f64,
            _x: &SVector<f64, 1>,
            _f: &SVector<f64, 1>,
        ) -> SVector<f64, 1> {
            SVector::from([if t >= self.t_bad { f64::NAN } else { 0.0 }])
        }
    }

    /// With the state checked once per call and the time derivative's
    /// finiteness only when it is not zero, a non-finite start, a time
    /// derivative that turns NaN at a later step start, and a right-hand
    /// side that turns NaN inside a stage are still refused, the state
    /// left as it was; the same system without them integrates `x' = -x`.
    #[test]
    fn refuses_non_finite_states_derivatives_and_stages() {
        let settings = SolverSettings::<1> {
            rtol: 1e-6,
            atol: SVector::repeat(1e-9),
            max_step: 0.01,
            ..SolverSettings::default()
        };
        let fresh = || WMethod::<1>::new(settings, [(0, 0)]).unwrap();
        let run = |system: &Decay, x0: f64| {
            let mut x = SVector::from([x0]);
            let r = fresh().integrate(system, 0.0, &mut x, 1.0);
            (r, x[0])
        };
        let fine = Decay {
            t_bad: f64::INFINITY,
            x_bad: f64::NEG_INFINITY,
        };
        let (r, x) = run(&fine, 1.0);
        assert!(r.is_ok() && (x - (-1.0f64).exp()).abs() < 1e-5, "{r:?} {x}");
        let (r, x) = run(&fine, f64::NAN);
        assert!(matches!(r, Err(SolverError::NonFiniteState { t }) if t == 0.0));
        assert!(x.is_nan());
        let late_derivative = Decay {
            t_bad: 0.5,
            x_bad: f64::NEG_INFINITY,
        };
        let (r, x) = run(&late_derivative, 1.0);
        assert!(
            matches!(r, Err(SolverError::NonFiniteState { t }) if (0.5..0.52).contains(&t)),
            "{r:?}"
        );
        assert_eq!(x, 1.0);
        let bad_stage = Decay {
            t_bad: f64::INFINITY,
            x_bad: 0.5,
        };
        let (r, x) = run(&bad_stage, 1.0);
        assert!(r.is_err(), "{r:?}");
        assert_eq!(x, 1.0);
    }

    /// `combine` gives the bits of a pass per term (the step loop's
    /// combinations before they were fused), for each number of terms the
    /// stages use and for the term-by-term fallback.
    #[test]
    fn combine_equals_a_pass_per_term() {
        const M: usize = 7;
        let vector = |seed: f64| -> [f64; M] {
            std::array::from_fn(|k| (seed * (k as f64 + 1.3)).sin() * 10f64.powi(k as i32 - 3))
        };
        let base = vector(0.7);
        let vs = [vector(1.1), vector(-2.3), vector(0.37), vector(5.9)];
        let ws = [0.871_733, -1.129_9e-1, 2.5, -0.3];
        for terms in 1..=4 {
            let mut by_term = base;
            for (w, v) in ws.iter().zip(&vs).take(terms) {
                for (o, p) in by_term.iter_mut().zip(v) {
                    *o += w * p;
                }
            }
            let mut fused = [0.0; M];
            combine(&mut fused, &base, &ws[..terms], &vs[..terms]);
            for k in 0..M {
                assert_eq!(
                    fused[k].to_bits(),
                    by_term[k].to_bits(),
                    "{terms} terms, {k}"
                );
            }
        }
    }

    /// The transformed coefficients reproduce the published tableau's
    /// solution weights (`m Gamma = b`) and the nodes (`c = alpha 1`:
    /// 0, 0.8717, 0.7316, 1).
    #[test]
    fn transformed_coefficients_invert_the_tableau() {
        for j in 0..STAGES {
            let b: f64 = (0..STAGES).map(|i| TAB.m[i] * GAMMA_MATRIX[i][j]).sum();
            assert!((b - B[j]).abs() < 1e-14, "b[{j}]");
        }
        assert_eq!(TAB.nodes[0], 0.0);
        assert!((TAB.nodes[2] - 0.731_579_957_8).abs() < 1e-9);
        assert_eq!(TAB.nodes[3], 1.0);
    }
}
