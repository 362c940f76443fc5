//! Least-squares fits of model parameters to a record: Levenberg-Marquardt
//! (the `levenberg-marquardt` crate, MINPACK's algorithm) on the simulated
//! angles at every row, with parameters mapped so that they stay physical,
//! forward-difference Jacobians computed in parallel (rayon), and
//! uncertainties from the Gauss-Newton covariance at the optimum.
//!
//! A parameter with a [`Prior`] adds one residual to the data's, its
//! deviation from the prior's mean in prior standard deviations: the
//! least squares is then a maximum a posteriori estimate with a
//! log-normal prior (Gaussian in ln of the value; Gaussian in the value
//! for sign-free parameters, of a deviation relative to |value| or, for
//! the interface polynomials' coefficients, to the linear term's voltage
//! at full command: see [`Prior`]), and the Gauss-Newton covariance
//! includes the prior's precision.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt, TerminationReason};
use nalgebra::{DMatrix, DVector, Dyn, Owned};
use rayon::prelude::*;

use trms::config::Config;
use trms::plant::interface::COMMAND_LIMIT;
use trms::plant::parameters::Bound;
use trms::plant::Parameters;

use super::record::{
    simulate, simulate_segment, simulate_within, step_bound, Drive, Initial, Record, Trajectory,
    DRIVE_TERMS,
};
use super::stats;
use super::DiagnoseError;

/// How far a positive parameter may move from its start: a factor of 1000
/// either way (a "few percent" mis-set parameter, and an effect started
/// near its absence at 1/100 of its docs/model.md size, fit well inside).
pub const POSITIVE_RANGE: f64 = 1000.0;
/// Forward-difference step in the mapped coordinates (1e-3: a relative
/// change of 0.1 % for positive parameters). A step of 1e-2 was tried: it
/// changed which of two nearly collinear parameters the informedness
/// ranking took (Cttn and Cdm instead of Rat and Cmtn on the mis-set
/// Cmtp scenario), and with it the answer; with the Broyden updates it
/// was also slower on the benchmark (3874 simulations against 2953).
const FD_STEP: f64 = 1e-3;
/// Weighted residual that stands in for a row where a trial's simulation
/// failed: far above any real residual, so the trial step is rejected.
const FAILED_RESIDUAL: f64 = 1e3;

/// Simulations run for forward-difference Jacobian columns in this
/// process (every thread): the profile's share of the Jacobians.
static JACOBIAN_SIMULATIONS: std::sync::atomic::AtomicUsize =
    std::sync::atomic::AtomicUsize::new(0);

/// The number of simulations run for Jacobian columns in this process
/// (part of [`super::record::simulation_count`]).
pub fn jacobian_simulation_count() -> usize {
    JACOBIAN_SIMULATIONS.load(std::sync::atomic::Ordering::Relaxed)
}

/// How a fitted quantity is mapped to the unconstrained coordinate z
/// (z = 0 at the start value).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Map {
    /// x = x0 exp(B tanh(z / B)), B = ln(POSITIVE_RANGE): positive, within
    /// [x0/1000, 1000 x0], and x0 e^z near the start.
    Positive { x0: f64 },
    /// x = x0 + s z (polynomial coefficients and angles, sign free).
    Linear { x0: f64, scale: f64 },
}

impl Map {
    fn value(self, z: f64) -> f64 {
        match self {
            Map::Positive { x0 } => {
                let b = POSITIVE_RANGE.ln();
                x0 * (b * (z / b).tanh()).exp()
            }
            Map::Linear { x0, scale } => x0 + scale * z,
        }
    }

    fn derivative(self, z: f64) -> f64 {
        match self {
            Map::Positive { .. } => {
                let b = POSITIVE_RANGE.ln();
                self.value(z) / (z / b).cosh().powi(2)
            }
            Map::Linear { scale, .. } => scale,
        }
    }
}

/// The interface polynomials' coefficients (docs/model.md section 2):
/// the main motor's a1..a4 and the tail's b1..b4, by order 1..4.
const INTERFACE_COEFFICIENTS: [[&str; 4]; 2] = [["a1", "a2", "a3", "a4"], ["b1", "b2", "b3", "b4"]];

/// The physical unit of an interface polynomial coefficient (docs/model.md
/// section 2: V = c1 U + c2 U^2 + c3 U^3 + c4 U^4) in `parameters`: the
/// change of c_k whose term, at the full command U = 2.5 V, adds as many
/// volts as the linear term gives there, |c1| 2.5^(1-k) (|c1| itself for
/// the linear term). A coefficient of 0 (a4 and b4 in Table 1) or of
/// either sign then has a scale: an uncertainty of 1 on a2 says its
/// term may reach the linear term's voltage at full command. Where c1 is
/// 0 its docs/model.md value stands in. None for every other parameter.
pub fn interface_unit(name: &str, parameters: &Parameters) -> Option<f64> {
    let (motor, order) = INTERFACE_COEFFICIENTS
        .iter()
        .enumerate()
        .find_map(|(m, names)| names.iter().position(|n| *n == name).map(|k| (m, k as i32)))?;
    let linear = INTERFACE_COEFFICIENTS[motor][0];
    let c1 = match parameters.get(linear) {
        Ok(v) if v != 0.0 && v.is_finite() => v.abs(),
        _ => Parameters::spec(linear)?.default.abs(),
    };
    Some(c1 * COMMAND_LIMIT.powi(-order))
}

/// The prior knowledge of a parameter (see [`Prior::of`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prior {
    /// The configured value: the median.
    pub mean: f64,
    /// The configured uncertainty (finite, > 0): ln units for a
    /// log-normal prior, units of `unit` for a normal one.
    pub sigma: f64,
    /// None: log-normal (a parameter with a physical lower bound). Some:
    /// normal, of standard deviation `sigma` times this unit (a sign-free
    /// parameter: |mean|, or an interface coefficient's
    /// [`interface_unit`]).
    pub unit: Option<f64>,
}

impl Prior {
    /// The prior of `name` of median `mean` and configured uncertainty
    /// `sigma`, `given` the configuration's parameters (the interface
    /// coefficients' unit is their linear term's): log-normal for a
    /// parameter with a lower bound, normal for a sign-free one. None
    /// where `sigma` is not finite and > 0, or where a relative
    /// uncertainty of the value has no meaning: a bounded parameter given
    /// as 0, a sign-free one given as 0 that is no interface coefficient.
    pub fn of(name: &str, mean: f64, sigma: f64, given: &Parameters) -> Option<Prior> {
        if !(sigma > 0.0 && sigma.is_finite() && mean.is_finite()) {
            return None;
        }
        let unit = match Parameters::spec(name)?.bound {
            Bound::Free => Some(interface_unit(name, given).unwrap_or(mean.abs())),
            _ => None,
        };
        match unit {
            None if mean <= 0.0 => None,
            Some(u) if u <= 0.0 => None,
            _ => Some(Prior { mean, sigma, unit }),
        }
    }

    /// The residual of `value` against the prior: its deviation in prior
    /// standard deviations (the square is -2 ln of the prior density,
    /// up to a constant).
    pub fn residual(&self, value: f64) -> f64 {
        match self.unit {
            None => (value.max(f64::MIN_POSITIVE) / self.mean).ln() / self.sigma,
            Some(unit) => (value - self.mean) / (self.sigma * unit),
        }
    }

    /// The prior's standard deviation in a fit's coordinate whose unit
    /// (dx/dz) is `coordinate_unit` ([`coordinate_unit`]): `sigma` for a
    /// log-normal prior (a positive parameter's coordinate is ln of it),
    /// `sigma` unit / `coordinate_unit` for a normal one.
    pub fn deviation_in(&self, coordinate_unit: f64) -> f64 {
        match self.unit {
            None => self.sigma,
            Some(unit) => self.sigma * unit / coordinate_unit,
        }
    }

    /// `value` moved by `deviations` prior standard deviations: times
    /// exp(sigma deviations) for a log-normal prior, plus sigma unit
    /// deviations for a normal one (a coefficient of 0 moves too).
    pub fn moved(&self, value: f64, deviations: f64) -> f64 {
        match self.unit {
            None => value * (self.sigma * deviations).exp(),
            Some(unit) => value + self.sigma * unit * deviations,
        }
    }

    /// The unit the configured `sigma` is in, in SI: the median for a
    /// log-normal prior (to first order), `unit` for a normal one.
    pub fn sigma_unit(&self) -> f64 {
        self.unit.unwrap_or(self.mean)
    }
}

/// One fitted quantity: its value, its standard uncertainty, its start.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// The docs/model.md parameter name, or `initial_pitch` / `initial_yaw`
    /// (with several segments `initial_pitch_1`, `initial_yaw_1`, ...).
    pub name: String,
    /// Fitted value (SI).
    pub value: f64,
    /// Standard uncertainty from the Gauss-Newton covariance, scaled by
    /// the residual variance (infinite where the record does not
    /// identify the parameter at all).
    pub std: f64,
    /// The value the fit started from (the configuration's).
    pub start: f64,
}

/// The result of one fit.
#[derive(Clone, Debug)]
pub struct Fit {
    /// The configuration with the fitted values.
    pub config: Config,
    /// Fitted initial angles (pitch, yaw) of every segment, rad.
    pub initial: Initial,
    /// Every fitted quantity, parameters first, then the initial angles
    /// (pitch, yaw of each segment).
    pub estimates: Vec<Estimate>,
    /// Sum of squared residuals per channel (pitch, yaw), rad^2.
    pub sse: [f64; 2],
    /// Measured rows per channel (pitch, yaw).
    pub n: [usize; 2],
    /// Number of fitted quantities without a prior (the parameters of
    /// effects the diagnosis adds, and the 2 initial angles per segment):
    /// the BIC's k.
    /// A parameter with a prior pays with its prior residual instead.
    pub k: usize,
    /// Sum of the squared prior residuals at the optimum (-2 ln of the
    /// prior density, up to a constant).
    pub prior_penalty: f64,
    /// The BIC of [`stats::bic`] with `k` quantities, plus `prior_penalty`:
    /// -2 ln of the posterior at the optimum, up to a constant, with the
    /// BIC's penalty for the quantities that have no prior.
    pub bic: f64,
    /// The simulated angles at the optimum.
    pub trajectory: Trajectory,
    /// Simulations run by the fit.
    pub simulations: usize,
    /// Whether the optimizer met its convergence test (else it stopped on
    /// its evaluation budget, at the best point found).
    pub converged: bool,
    /// Why the optimizer stopped (its termination reason, for the log).
    pub termination: String,
}

impl Fit {
    /// Whether [`screen`] stopped it at its iteration limit (neither
    /// converged nor out of budget): [`fit`] it from here to complete it.
    pub fn stopped_by_screening(&self) -> bool {
        self.termination == SCREENING_LIMIT
    }

    /// Marks the fit as stopped by screening (it fitted fewer quantities
    /// than its completion will): [`Fit::stopped_by_screening`] then holds.
    pub fn mark_screened(&mut self) {
        self.termination = SCREENING_LIMIT.to_string();
        self.converged = false;
    }

    /// RMSE per channel (pitch, yaw), rad.
    pub fn rmse(&self) -> [f64; 2] {
        [0, 1].map(|c| (self.sse[c] / self.n[c].max(1) as f64).sqrt())
    }
}

/// What to fit: a configuration (its effects, and the start values of
/// every parameter), the names of the parameters to fit, and the start
/// of the initial angles.
#[derive(Clone, Debug)]
pub struct FitSpec {
    /// Effects and start values.
    pub config: Config,
    /// The parameters to fit, by docs/model.md name.
    pub names: Vec<&'static str>,
    /// Start of the initial angles (pitch, yaw) of every segment, rad.
    pub initial: Initial,
    /// The prior of each parameter of `names` (None: flat).
    pub priors: Vec<Option<Prior>>,
    /// Rows left out of the fit (blocked cross-validation): simulated,
    /// but their residuals do not count.
    pub held_out: Option<std::ops::Range<usize>>,
}

struct Problem<'a> {
    record: &'a Record,
    base: Config,
    /// The drive of the start (its free terms replaced by the fit's).
    drive: Drive,
    names: Vec<&'static str>,
    maps: Vec<Map>,
    priors: Vec<Option<Prior>>,
    held_out: std::ops::Range<usize>,
    weights: [f64; 2],
    rtol: f64,
    z: DVector<f64>,
    residuals: DVector<f64>,
    simulations: std::sync::atomic::AtomicUsize,
    /// Jacobians the optimizer asked for.
    jacobians: std::sync::atomic::AtomicUsize,
    /// The screening limit: no Jacobian beyond this many (the optimizer
    /// then stops at its best point).
    max_jacobians: Option<usize>,
    /// The bound on the integrator's step attempts of every trial and
    /// Jacobian column (see [`TRIAL_COST_FACTOR`]).
    max_steps: u64,
    /// The Jacobian the optimizer was last handed, with the point and
    /// residuals it belongs to, and how many Broyden updates it has had
    /// since its forward differences (see [`BROYDEN_UPDATES`]).
    last_jacobian: std::sync::Mutex<Option<LastJacobian>>,
    /// The last few points the optimizer set, by the bits of z, with
    /// their weighted residuals and trajectories: the optimizer returns
    /// to its best point after a rejected last step, and the fit reads
    /// the trajectory at the optimum, without simulating either again.
    cache: std::sync::Mutex<Vec<CachedPoint>>,
}

/// A Jacobian handed to the optimizer: the point z, the residuals there,
/// the matrix, and the Broyden updates since its forward differences.
struct LastJacobian {
    z: DVector<f64>,
    residuals: DVector<f64>,
    jacobian: DMatrix<f64>,
    updates: usize,
}

/// Levenberg-Marquardt iterations between two forward-difference
/// Jacobians: after each accepted step the Jacobian is updated by
/// Broyden's rank-one formula (J += (dr - J dz) dz^T / dz^T dz, the
/// "good" Broyden update: exact along the step just taken, unchanged
/// across it) instead of p new simulations, this many times in a row;
/// then forward differences again. 91 % of the benchmark's simulations
/// were forward-difference columns, one iteration each: with two updates
/// between them an iteration costs a third as many on average. A fit
/// whose optimizer stops on an updated Jacobian is restarted from its end
/// with forward differences (see [`fit`]), so convergence is always
/// judged on a true Jacobian.
const BROYDEN_UPDATES: usize = 2;

/// A trial or Jacobian column of a fit may take at most this many times
/// the integrator steps of the fit's start (plus one per row), else it is
/// refused like a failed simulation (see
/// [`super::record::simulate_within`]): a normal change of parameters
/// changes the cost by a few percent; a trial 10 times as costly has
/// left the physical range (on the cable-stiffness scenario, 334 trials
/// of dry frictions in stick-slip chatter took 4 s each, 300 times a
/// normal simulation, and the diagnosis 473 s instead of 20).
const TRIAL_COST_FACTOR: u64 = 10;

/// The step bound of a fit's trials from its start's step attempts,
/// never beyond the record's own bound ([`step_bound`]).
fn trial_bound(start_steps: u64, record: &Record) -> u64 {
    TRIAL_COST_FACTOR
        .saturating_mul(start_steps)
        .saturating_add(record.len() as u64)
        .min(step_bound(record))
}

/// Restarts of the optimizer with a forward-difference Jacobian after it
/// stopped on a Broyden-updated one, at most.
const RESTARTS: usize = 4;

/// The termination of a fit [`screen`] stopped at its iteration limit.
const SCREENING_LIMIT: &str = "screening limit";

/// A point of [`Problem::cache`]: the bits of z, the weighted residuals,
/// the trajectory (None where the simulation failed).
type CachedPoint = (Vec<u64>, DVector<f64>, Option<Trajectory>);

/// Points kept in [`Problem::cache`].
const CACHED_POINTS: usize = 3;

fn bits(z: &DVector<f64>) -> Vec<u64> {
    z.iter().map(|v| v.to_bits()).collect()
}

impl Problem<'_> {
    /// The configuration and initial angles at z.
    fn at(&self, z: &DVector<f64>) -> Result<(Config, Initial), DiagnoseError> {
        let mut config = self.base;
        let p = self.names.len();
        for (k, name) in self.names.iter().enumerate() {
            config.parameters.set(name, self.maps[k].value(z[k]))?;
        }
        let mut drive = self.drive;
        let free = free_drive(self.record);
        for (d, &term) in free.iter().enumerate() {
            let v = self.maps[p + d].value(z[p + d]);
            match term {
                0 | 1 => drive.gain[term] = v,
                _ => drive.delay = v,
            }
        }
        let first = p + free.len();
        let angles = (0..self.record.segments.len())
            .map(|i| {
                let j = first + 2 * i;
                (self.maps[j].value(z[j]), self.maps[j + 1].value(z[j + 1]))
            })
            .collect();
        Ok((config, Initial { angles, drive }))
    }

    fn trajectory(&self, z: &DVector<f64>) -> Result<Trajectory, DiagnoseError> {
        self.simulations
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let (config, initial) = self.at(z)?;
        simulate_within(&config, self.record, &initial, self.rtol, self.max_steps).map(|(tr, _)| tr)
    }

    /// The weighted data residuals of `z` that differ from `r0`'s where
    /// only the initial angle of column `j` (of segment `i`) changed: only
    /// that segment is simulated, the others keep `r0`. None where the
    /// segment does not simulate within the bound.
    fn segment_difference(
        &self,
        z: &DVector<f64>,
        r0: &DVector<f64>,
        i: usize,
    ) -> Option<(DVector<f64>, [f64; 2])> {
        self.simulations
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let (config, initial) = self.at(z).ok()?;
        let spent = std::sync::atomic::AtomicU64::new(0);
        let part = simulate_segment(
            &config,
            self.record,
            i,
            (initial.angles[i], initial.drive),
            self.rtol,
            self.max_steps,
            &spent,
        )
        .ok()?;
        let n = self.record.len();
        let rows = self.record.segment_rows(i);
        let mut r = r0.clone();
        for c in 0..2 {
            let (m, s) = (
                self.record.channel(c),
                if c == 0 { &part.pitch } else { &part.yaw },
            );
            for (j, k) in rows.clone().enumerate() {
                r[c * n + k] = self.weighted_row(m[k], s[j], k, c);
            }
        }
        Some((r, part.shift))
    }

    /// The weighted residual of row `k` of channel `c`: 0 where the angle
    /// is not measured or the row is held out.
    fn weighted_row(&self, measured: f64, simulated: f64, k: usize, c: usize) -> f64 {
        if measured.is_nan() || self.held_out.contains(&k) {
            0.0
        } else {
            (measured - simulated) * self.weights[c]
        }
    }

    /// The weighted data residuals (rows held out and angles not
    /// measured: 0), then one prior residual per parameter with a prior,
    /// at z.
    fn weighted_of(&self, z: &DVector<f64>, tr: Option<&Trajectory>) -> DVector<f64> {
        let n = self.record.len();
        let priors = self.priors.iter().flatten().count();
        match tr {
            Some(tr) => DVector::from_iterator(
                2 * n + priors,
                (0..2)
                    .flat_map(|c| {
                        let (m, s) = (self.record.channel(c), tr.channel(c));
                        (0..n).map(move |k| self.weighted_row(m[k], s[k], k, c))
                    })
                    .chain(self.prior_residuals(z)),
            ),
            None => DVector::from_element(2 * n + priors, FAILED_RESIDUAL),
        }
    }

    /// The prior residuals at z, in the order of `names`.
    fn prior_residuals<'a>(&'a self, z: &'a DVector<f64>) -> impl Iterator<Item = f64> + 'a {
        self.priors
            .iter()
            .enumerate()
            .filter_map(move |(k, prior)| prior.map(|p| p.residual(self.maps[k].value(z[k]))))
    }

    /// Remembers the point z with its trajectory (None: it failed).
    fn remember(&self, z: &DVector<f64>, residuals: &DVector<f64>, tr: Option<Trajectory>) {
        let mut cache = self.cache.lock().unwrap();
        if cache.len() == CACHED_POINTS {
            cache.remove(0);
        }
        cache.push((bits(z), residuals.clone(), tr));
    }

    /// The cached residuals and trajectory at z, if it was set before.
    fn recall(&self, z: &DVector<f64>) -> Option<(DVector<f64>, Option<Trajectory>)> {
        let key = bits(z);
        let cache = self.cache.lock().unwrap();
        cache
            .iter()
            .rev()
            .find(|e| e.0 == key)
            .map(|e| (e.1.clone(), e.2.clone()))
    }

    fn jacobian_at(&self, z: &DVector<f64>, r0: &DVector<f64>) -> DMatrix<f64> {
        self.jacobian_and_shifts(z, r0, &[]).0
    }

    /// The Jacobian of [`Self::jacobian_at`], with the derivatives of the
    /// estimated offsets' shifts ([`Trajectory::shift`]) by the same
    /// differences: rows 2 i + c for segment i, channel c, from the
    /// shifts `shift0` at z (empty: no shift rows; the optimizer needs
    /// none).
    fn jacobian_and_shifts(
        &self,
        z: &DVector<f64>,
        r0: &DVector<f64>,
        shift0: &[[f64; 2]],
    ) -> (DMatrix<f64>, DMatrix<f64>) {
        JACOBIAN_SIMULATIONS.fetch_add(z.len(), std::sync::atomic::Ordering::Relaxed);
        let flat = |shift: &[[f64; 2]]| -> DVector<f64> {
            DVector::from_iterator(2 * shift.len(), shift.iter().flatten().copied())
        };
        let s0 = flat(shift0);
        let columns: Vec<(DVector<f64>, DVector<f64>)> = (0..z.len())
            .into_par_iter()
            .map(|j| {
                // r = (measured - simulated) w, so dr/dz is the negated
                // change of the simulated angles. Where the forward point
                // does not simulate (or costs too much), the backward
                // one; where neither does, the column is left zero (the
                // optimizer then does not move that quantity this
                // iteration) rather than filled with the failure's
                // stand-in.
                // A segment's initial angle moves only that segment
                // (where there are several): only it is simulated.
                let angles_from = self.names.len() + free_drive(self.record).len();
                let segment = (self.record.segments.len() > 1)
                    .then(|| j.checked_sub(angles_from).map(|a| a / 2))
                    .flatten();
                let difference = |h: f64| {
                    let mut zj = z.clone();
                    zj[j] += h;
                    let (r, shift) = match segment {
                        Some(i) => {
                            let (r, part) = self.segment_difference(&zj, r0, i)?;
                            let mut shift = shift0.to_vec();
                            if let Some(s) = shift.get_mut(i) {
                                *s = part;
                            }
                            (r, shift)
                        }
                        None => {
                            let tr = self.trajectory(&zj).ok()?;
                            (self.weighted_of(&zj, Some(&tr)), tr.shift)
                        }
                    };
                    let ds = if shift0.is_empty() {
                        DVector::zeros(0)
                    } else {
                        (flat(&shift) - &s0) / h
                    };
                    Some(((r - r0) / h, ds))
                };
                difference(FD_STEP)
                    .or_else(|| difference(-FD_STEP))
                    .unwrap_or_else(|| (DVector::zeros(r0.len()), DVector::zeros(s0.len())))
            })
            .collect();
        let (residual, shift): (Vec<_>, Vec<_>) = columns.into_iter().unzip();
        (
            DMatrix::from_columns(&residual),
            DMatrix::from_columns(&shift),
        )
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, z: &DVector<f64>) {
        self.z = z.clone();
        if let Some((r, _)) = self.recall(z) {
            self.residuals = r;
            return;
        }
        let tr = self.trajectory(z).ok();
        self.residuals = self.weighted_of(z, tr.as_ref());
        self.remember(z, &self.residuals, tr);
    }

    fn params(&self) -> DVector<f64> {
        self.z.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        Some(self.residuals.clone())
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let done = self
            .jacobians
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        if self.max_jacobians.is_some_and(|m| done >= m) {
            return None;
        }
        let mut last = self.last_jacobian.lock().unwrap();
        let jacobian = match last.take() {
            Some(l) if l.updates < BROYDEN_UPDATES && l.z != self.z => {
                let mut j = l.jacobian;
                broyden_update(&mut j, &(&self.z - &l.z), &(&self.residuals - &l.residuals));
                *last = Some(LastJacobian {
                    z: self.z.clone(),
                    residuals: self.residuals.clone(),
                    jacobian: j.clone(),
                    updates: l.updates + 1,
                });
                j
            }
            _ => {
                let j = self.jacobian_at(&self.z, &self.residuals);
                *last = Some(LastJacobian {
                    z: self.z.clone(),
                    residuals: self.residuals.clone(),
                    jacobian: j.clone(),
                    updates: 0,
                });
                j
            }
        };
        Some(jacobian)
    }
}

/// Broyden's ("good") rank-one update of the Jacobian `j` after a step
/// `dz` that changed the residuals by `dr`: J += (dr - J dz) dz^T /
/// (dz^T dz), the smallest change (Frobenius norm) that makes J dz = dr
/// (Dennis and Schnabel 1983, section 8.1).
fn broyden_update(j: &mut DMatrix<f64>, dz: &DVector<f64>, dr: &DVector<f64>) {
    let miss = dr - &*j * dz;
    j.ger(1.0 / dz.norm_squared(), &miss, dz, 1.0);
}

/// The maps of a fit's quantities: its parameters', then the free
/// [`Drive`] quantities' (a command factor positive, the delay in rows),
/// then the initial angles' of every segment (0.01 rad per unit).
fn maps_for(spec: &FitSpec, record: &Record) -> Result<Vec<Map>, DiagnoseError> {
    let mut maps: Vec<Map> = spec
        .names
        .iter()
        .map(|name| map_for(name, &spec.config.parameters))
        .collect::<Result<_, _>>()?;
    for term in free_drive(record) {
        maps.push(match term {
            0 | 1 => Map::Positive {
                x0: spec.initial.drive.gain[term],
            },
            _ => Map::Linear {
                x0: spec.initial.drive.delay,
                scale: record.duration() / (record.len() - 1) as f64,
            },
        });
    }
    for &(pitch, yaw) in &spec.initial.angles {
        for x0 in [pitch, yaw] {
            maps.push(Map::Linear { x0, scale: 0.01 });
        }
    }
    Ok(maps)
}

/// The [`Drive`] quantities `record` leaves to estimate, as indices of
/// [`DRIVE_TERMS`]: fitted after the parameters, before the angles.
fn free_drive(record: &Record) -> Vec<usize> {
    (0..3).filter(|&j| record.free_drive[j]).collect()
}

/// The mapping of parameter `name` from its start value in `parameters`
/// and its bound: a bounded parameter is positive (from its docs/model.md
/// value where it starts at 0); a sign-free one moves by its
/// [`interface_unit`] per unit of z where it is an interface coefficient
/// (so a coefficient of 0 has a physical scale), else by |start| (0.01
/// where it starts at 0).
fn map_for(name: &str, parameters: &Parameters) -> Result<Map, DiagnoseError> {
    let start = parameters.get(name)?;
    Ok(match Parameters::spec(name) {
        Some(spec) if spec.bound != Bound::Free => Map::Positive {
            // A positive map cannot start at 0: start from the docs/model.md
            // default then (an effect that was off with a zero value).
            x0: if start > 0.0 { start } else { spec.default },
        },
        _ => Map::Linear {
            x0: start,
            scale: interface_unit(name, parameters).unwrap_or(if start != 0.0 {
                start.abs()
            } else {
                0.01
            }),
        },
    })
}

/// The unit of parameter `name`'s fitted coordinate at `parameters`
/// (dx/dz at z = 0, SI): its value for a bounded parameter (whose
/// coordinate is ln of it), the map's scale for a sign-free one. A
/// Jacobian column of [`jacobian`] times this is the sensitivity to the
/// parameter in SI.
pub fn coordinate_unit(name: &str, parameters: &Parameters) -> Result<f64, DiagnoseError> {
    Ok(map_for(name, parameters)?.derivative(0.0))
}

/// Fits `spec` to `record`, residuals weighted per channel by `weights`
/// (1 / the channel's noise floor, so both channels count by their
/// information), with at most `budget` residual evaluations beyond the
/// Jacobians (per parameter + 1).
pub fn fit(
    record: &Record,
    spec: &FitSpec,
    weights: [f64; 2],
    rtol: f64,
    budget: usize,
) -> Result<Fit, DiagnoseError> {
    fit_limited(record, spec, weights, rtol, budget, None)
}

/// Screens `spec`: the fit of [`fit`], stopped after `iterations`
/// Levenberg-Marquardt iterations (Jacobians). A fit that converged
/// within them is complete; one stopped by the limit has `converged`
/// false, `termination` "screening limit", and no uncertainties (std
/// NaN): [`fit`] it again from its result to complete it.
pub fn screen(
    record: &Record,
    spec: &FitSpec,
    weights: [f64; 2],
    rtol: f64,
    budget: usize,
    iterations: usize,
) -> Result<Fit, DiagnoseError> {
    fit_limited(record, spec, weights, rtol, budget, Some(iterations))
}

fn fit_limited(
    record: &Record,
    spec: &FitSpec,
    weights: [f64; 2],
    rtol: f64,
    budget: usize,
    max_jacobians: Option<usize>,
) -> Result<Fit, DiagnoseError> {
    let maps = maps_for(spec, record)?;
    let p = maps.len();
    // The start must simulate: a failure here is the model's, reported.
    let (start, start_steps) = simulate_within(
        &spec.config,
        record,
        &spec.initial,
        rtol,
        step_bound(record),
    )?;
    let mut problem = Problem {
        record,
        base: spec.config,
        drive: spec.initial.drive,
        names: spec.names.clone(),
        maps,
        priors: spec.priors.clone(),
        held_out: spec.held_out.clone().unwrap_or(0..0),
        weights,
        rtol,
        z: DVector::zeros(p),
        residuals: DVector::zeros(0),
        simulations: 0.into(),
        jacobians: 0.into(),
        max_jacobians,
        max_steps: trial_bound(start_steps, record),
        last_jacobian: Default::default(),
        cache: Default::default(),
    };
    let z0 = DVector::zeros(p);
    let r_start = problem.weighted_of(&z0, Some(&start));
    problem.remember(&z0, &r_start, Some(start));
    problem.set_params(&z0);
    let lm = LevenbergMarquardt::new()
        .with_ftol(1e-6)
        .with_xtol(1e-5)
        .with_patience(budget.max(1));
    let (mut problem, mut report) = lm.minimize(problem);
    // Converged on a Broyden-updated Jacobian: judged again with forward
    // differences from where it stopped (the optimizer's first step then
    // uses them), until it stops on a true Jacobian (a fit out of budget
    // or at the screening limit stops there).
    for _ in 0..RESTARTS {
        let updated = problem
            .last_jacobian
            .lock()
            .unwrap()
            .as_ref()
            .is_some_and(|l| l.updates > 0);
        let stopped_converged = matches!(
            report.termination,
            TerminationReason::Converged { .. }
                | TerminationReason::Orthogonal
                | TerminationReason::NoImprovementPossible(_)
        );
        if !updated || !stopped_converged {
            break;
        }
        *problem.last_jacobian.lock().unwrap() = None;
        let z = problem.z.clone();
        problem.set_params(&z);
        (problem, report) = lm.minimize(problem);
    }
    let z = problem.z.clone();
    let r0 = problem.residuals.clone();
    let limited = report.termination == TerminationReason::User("jacobian");
    let (config, initial) = problem.at(&z)?;
    let (trajectory, missed) = match problem.recall(&z) {
        Some((_, Some(tr))) => (tr, 0),
        _ => (simulate(&config, record, &initial, rtol)?, 1),
    };
    let n = record.len();
    let data_rows = 2 * n;
    let observed = [0, 1].map(|c| record.observed(c));
    let fitted_rows: usize = (0..2)
        .map(|c| {
            let m = record.channel(c);
            (0..n)
                .filter(|&k| !m[k].is_nan() && !problem.held_out.contains(&k))
                .count()
        })
        .sum();
    let dof = fitted_rows.saturating_sub(p).max(1) as f64;
    let s2 = r0.rows(0, data_rows).norm_squared() / dof;
    let prior_penalty = r0.rows(data_rows, r0.len() - data_rows).norm_squared();
    // A screened fit stopped by its limit gets no uncertainties: it is
    // either completed by a full fit or reported as screened only.
    let cov = if limited {
        DMatrix::from_element(p, p, f64::NAN)
    } else {
        let fresh = problem
            .last_jacobian
            .lock()
            .unwrap()
            .take()
            .filter(|l| l.updates == 0 && l.z == z)
            .map(|l| l.jacobian);
        let jac = fresh.unwrap_or_else(|| problem.jacobian_at(&z, &r0));
        covariance(&information(&jac, data_rows, s2))
    };
    let sse = [0, 1].map(|c| record.sse(c, trajectory.channel(c), 0..n));
    let segments = record.segments.len();
    let drive_terms = free_drive(record);
    let mut estimates = Vec::with_capacity(p);
    for (k, map) in problem.maps.iter().enumerate() {
        let name = match k.checked_sub(spec.names.len()) {
            None => spec.names[k].to_string(),
            Some(d) if d < drive_terms.len() => DRIVE_TERMS[drive_terms[d]].to_string(),
            Some(a) => {
                let a = a - drive_terms.len();
                let angle = ["initial_pitch", "initial_yaw"][a % 2];
                if segments == 1 {
                    angle.to_string()
                } else {
                    format!("{angle}_{}", a / 2 + 1)
                }
            }
        };
        let start = match *map {
            Map::Positive { x0 } | Map::Linear { x0, .. } => x0,
        };
        estimates.push(Estimate {
            name,
            value: map.value(z[k]),
            std: cov[(k, k)].sqrt() * map.derivative(z[k]).abs(),
            start,
        });
    }
    let simulations = problem
        .simulations
        .load(std::sync::atomic::Ordering::Relaxed)
        // The start's check, and the trajectory at the optimum where
        // the cache did not have it.
        + 1
        + missed;
    let free = p - spec.priors.iter().flatten().count();
    Ok(Fit {
        config,
        initial,
        estimates,
        sse,
        n: observed,
        k: free,
        prior_penalty,
        bic: stats::bic(sse, observed, free) + prior_penalty,
        trajectory,
        simulations,
        converged: report.termination.was_successful(),
        termination: if limited {
            SCREENING_LIMIT.to_string()
        } else {
            format!("{:?}", report.termination)
        },
    })
}

/// The information matrix of a weighted Jacobian whose first `data_rows`
/// rows are the data's, of residual variance `s2` (1 when the weights are
/// the true noise), and whose other rows are prior residuals (variance 1
/// by construction): J_d^T J_d / s2 + J_p^T J_p.
fn information(jac: &DMatrix<f64>, data_rows: usize, s2: f64) -> DMatrix<f64> {
    let d = jac.rows(0, data_rows);
    let pr = jac.rows(data_rows, jac.nrows() - data_rows);
    d.transpose() * d / s2.max(f64::MIN_POSITIVE) + pr.transpose() * pr
}

/// The Jacobian of the weighted data residuals of `spec` (rows: pitch
/// then yaw, one per record row; held-out rows zero) with respect to its
/// mapped coordinates at the start (columns: `names`, then the initial
/// pitch and yaw): for a positive parameter the coordinate is ln of its
/// value relative to the start, for a sign-free one its change in units
/// of [`coordinate_unit`] (|start|, or an interface coefficient's
/// [`interface_unit`]), for an angle its change in units of 0.01 rad. Forward
/// differences, in parallel. Returned with the weighted residuals at the
/// start.
pub fn jacobian(
    record: &Record,
    spec: &FitSpec,
    weights: [f64; 2],
    rtol: f64,
) -> Result<(DMatrix<f64>, DVector<f64>), DiagnoseError> {
    jacobian_with_shifts(record, spec, weights, rtol).map(|(jac, r0, _)| (jac, r0))
}

/// What [`jacobian_with_shifts`] returns: the Jacobian, the residuals,
/// the shifts' derivatives.
pub type WithShifts = (DMatrix<f64>, DVector<f64>, DMatrix<f64>);

/// The Jacobian of [`jacobian`], its residuals, and the derivatives of
/// the estimated offsets' shifts by the same coordinates (rows 2 i + c
/// for segment i, channel c, rad per unit; see [`Trajectory::shift`]: an
/// estimated offset is its conversion's minus its shift, so these are
/// the offsets' negated sensitivities), from the same simulations.
pub fn jacobian_with_shifts(
    record: &Record,
    spec: &FitSpec,
    weights: [f64; 2],
    rtol: f64,
) -> Result<WithShifts, DiagnoseError> {
    let maps = maps_for(spec, record)?;
    let p = maps.len();
    let (start, start_steps) = simulate_within(
        &spec.config,
        record,
        &spec.initial,
        rtol,
        step_bound(record),
    )?;
    let problem = Problem {
        record,
        base: spec.config,
        drive: spec.initial.drive,
        names: spec.names.clone(),
        maps,
        // The data's rows only.
        priors: vec![None; spec.names.len()],
        held_out: spec.held_out.clone().unwrap_or(0..0),
        weights,
        rtol,
        z: DVector::zeros(p),
        residuals: DVector::zeros(0),
        simulations: 0.into(),
        jacobians: 0.into(),
        max_jacobians: None,
        max_steps: trial_bound(start_steps, record),
        last_jacobian: Default::default(),
        cache: Default::default(),
    };
    let z0 = DVector::zeros(p);
    let r0 = problem.weighted_of(&z0, Some(&start));
    let (jac, shifts) = problem.jacobian_and_shifts(&z0, &r0, &start.shift);
    Ok((jac, r0, shifts))
}

/// The inverse of an information matrix by symmetric eigen-decomposition,
/// with directions the record does not inform (eigenvalue below 1e-12 of
/// the largest) given infinite variance instead of a made-up finite one.
pub fn covariance(jtj: &DMatrix<f64>) -> DMatrix<f64> {
    let p = jtj.nrows();
    let eig = jtj.clone().symmetric_eigen();
    let top = eig.eigenvalues.iter().fold(0.0f64, |m, v| m.max(*v));
    let mut cov = DMatrix::zeros(p, p);
    for (i, &lambda) in eig.eigenvalues.iter().enumerate() {
        let v = eig.eigenvectors.column(i);
        let inv = if lambda > 1e-12 * top {
            1.0 / lambda
        } else {
            f64::INFINITY
        };
        for a in 0..p {
            for b in 0..p {
                let w = v[a] * v[b];
                // Round-off leaves tiny components in every eigenvector:
                // only a real share of an uninformed direction counts.
                if w.abs() > 1e-12 {
                    cov[(a, b)] += inv * w;
                }
            }
        }
    }
    cov
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_start_at_the_start_and_keep_positive_parameters_in_their_box() {
        let m = Map::Positive { x0: 2.0 };
        assert_eq!(m.value(0.0), 2.0);
        assert!((m.derivative(0.0) - 2.0).abs() < 1e-12);
        assert!(m.value(1e6) <= 2000.0 * (1.0 + 1e-12));
        assert!(m.value(-1e6) >= 0.002 * (1.0 - 1e-12));
        let l = Map::Linear {
            x0: -0.5,
            scale: 0.5,
        };
        assert_eq!(l.value(2.0), 0.5);
        // A bounded parameter and a sign-free one that is no interface
        // coefficient, at 0.
        let p = Parameters {
            Cmtp: 0.0,
            K1: 0.0,
            ..Default::default()
        };
        assert!(matches!(map_for("Cmtp", &p), Ok(Map::Positive { x0 }) if x0 == 1.2e-5));
        assert!(matches!(map_for("K1", &p), Ok(Map::Linear { scale, .. }) if scale == 0.01));
    }

    /// The interface coefficients' unit by hand: a1 = 6.5 (docs/model.md
    /// section 2), so a4's term a4 U^4 at U = 2.5 V equals the linear
    /// term's 6.5 x 2.5 = 16.25 V for a4 = 16.25 / 2.5^4 = 0.416.
    #[test]
    fn an_interface_coefficient_of_zero_has_the_linear_terms_scale() {
        let mut p = Parameters::default();
        assert!((interface_unit("a4", &p).unwrap() - 0.416).abs() < 1e-12);
        assert!((interface_unit("a2", &p).unwrap() - 2.6).abs() < 1e-12);
        assert_eq!(interface_unit("a1", &p), Some(6.5));
        // The tail's coefficients scale with b1 = 5.3: b3 = 5.3 / 6.25.
        assert!((interface_unit("b3", &p).unwrap() - 0.848).abs() < 1e-12);
        assert_eq!(interface_unit("Kam", &p), None);
        // A zero linear term: its docs/model.md value stands in.
        p.a1 = 0.0;
        assert!((interface_unit("a4", &p).unwrap() - 0.416).abs() < 1e-12);
        // The fit's coordinate moves a4 by that unit, from 0.
        let p = Parameters::default();
        assert!(
            matches!(map_for("a4", &p), Ok(Map::Linear { x0, scale }) if x0 == 0.0 && (scale - 0.416).abs() < 1e-12)
        );
        assert!((coordinate_unit("a4", &p).unwrap() - 0.416).abs() < 1e-12);
        assert!((coordinate_unit("Cmtp", &p).unwrap() - 1.2e-5).abs() < 1e-18);
    }

    /// A zero-mean coefficient's prior: a4 = 0 with [uncertainty] a4 =
    /// 0.5 is normal of deviation 0.5 x 0.416 = 0.208; a4 = 0.104 is half
    /// a deviation, and in the fit's coordinate (0.416 per unit) the
    /// prior's deviation is 0.5.
    #[test]
    fn a_zero_mean_coefficient_has_a_finite_prior_in_its_physical_scale() {
        let given = Parameters::default();
        let prior = Prior::of("a4", 0.0, 0.5, &given).unwrap();
        assert!((prior.unit.unwrap() - 0.416).abs() < 1e-12);
        assert!((prior.residual(0.104) - 0.5).abs() < 1e-12);
        assert!((prior.residual(-0.208) + 1.0).abs() < 1e-12);
        assert_eq!(prior.residual(0.0), 0.0);
        assert!((prior.deviation_in(0.416) - 0.5).abs() < 1e-12);
        assert!((prior.moved(0.0, 2.0) - 0.416).abs() < 1e-12);
        // The prior residual's derivative along the fit's coordinate is
        // 1 / the deviation there (the Jacobian's prior row).
        let map = map_for("a4", &given).unwrap();
        let h = 1e-6;
        let slope = (prior.residual(map.value(h)) - prior.residual(map.value(0.0))) / h;
        assert!((slope - 2.0).abs() < 1e-6, "{slope}");
        // A positive parameter keeps its log-normal prior: ln 2 / 0.9.
        let thrust = Prior::of("Cmtp", 1.2e-5, 0.9, &given).unwrap();
        assert_eq!(thrust.unit, None);
        assert!((thrust.residual(2.4e-5) - 2f64.ln() / 0.9).abs() < 1e-12);
        assert!((thrust.moved(1.2e-5, 1.0) - 1.2e-5 * 0.9f64.exp()).abs() < 1e-18);
        // A relative uncertainty of a value of 0 has no meaning elsewhere.
        assert_eq!(Prior::of("K1", 0.0, 0.5, &given), None);
        assert_eq!(Prior::of("r_theta", 0.0, 0.5, &given), None);
        // A sign-free parameter that is not 0: relative to |mean|.
        let cable = Prior::of("K1", -0.021, 0.5, &given).unwrap();
        assert!((cable.residual(-0.0105) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn broyden_update_meets_the_secant_condition_and_keeps_the_rest() {
        let mut j = DMatrix::from_row_slice(3, 2, &[1.0, 2.0, 0.0, 1.0, -1.0, 3.0]);
        let j0 = j.clone();
        let dz = DVector::from_column_slice(&[0.5, -0.25]);
        let dr = DVector::from_column_slice(&[0.1, 0.7, -2.0]);
        broyden_update(&mut j, &dz, &dr);
        // The step's change is reproduced exactly ...
        assert!((&j * &dz - &dr).amax() < 1e-14);
        // ... and a direction orthogonal to the step is not touched.
        let across = DVector::from_column_slice(&[0.25, 0.5]);
        assert!((&j * &across - &j0 * &across).amax() < 1e-14);
    }

    #[test]
    fn covariance_of_an_uninformed_direction_is_infinite() {
        let jac = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 2.0, 0.0, 2.0, 0.0]);
        let cov = covariance(&(jac.transpose() * &jac));
        assert!((cov[(0, 0)] - 1.0 / 9.0).abs() < 1e-12);
        assert!(cov[(1, 1)].is_infinite());
    }
}
