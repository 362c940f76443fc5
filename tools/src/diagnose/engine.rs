//! The diagnosis loop of issues 5 and 12: measure the disagreement, rank
//! the uncertain parameters by what the record tells about them, fit
//! every missing effect of the library with the informed parameters
//! re-estimated beside it (maximum a posteriori, the configuration's
//! values as priors), score by BIC, add the winner if it passes the
//! rules of [`super::accept`], and go on until no candidate does.

use rayon::prelude::*;

use trms::config::{Config, Uncertainty};
use trms::plant::Effect;

use super::accept::{self, CrossValidation};
use super::clues::{self, Clues};
use super::fit::{fit, screen, Estimate, Fit};
use super::prior::{self, Informedness, Posterior, Priors};
use super::record::{simulate, Drive, Initial, Record, Trajectory};
use super::stats::{self, CorrelationTest};
use super::DiagnoseError;

/// Settings of the diagnosis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// Relative tolerance of the simulations.
    pub rtol: f64,
    /// A candidate is significant when it lowers the BIC by more than
    /// this (10: "very strong" evidence, Kass and Raftery 1995).
    pub bic_margin: f64,
    /// Two significant candidates whose BICs differ by less than this
    /// are reported as scoring alike.
    pub alike_margin: f64,
    /// Lags of the correlation tests (Rahideh et al. (2008) uses +-20).
    pub max_lag: usize,
    /// Evaluation budget of one candidate fit (Levenberg-Marquardt
    /// patience: at most budget x (parameters + 1) residual evaluations,
    /// Jacobians aside).
    pub budget: usize,
    /// Evaluation budget of the refit of the model each round goes on with.
    pub refit_budget: usize,
    /// Levenberg-Marquardt iterations (Jacobians) of the screening fit of
    /// every start of every candidate.
    pub screening_iterations: usize,
    /// Candidates fitted fully after screening: the best this many by
    /// their screened BIC, and any other within `alike_margin` of the best.
    pub full_fits: usize,
    /// How well the given configuration's values are known (the priors;
    /// the `[uncertainty]` table of the configuration file).
    pub uncertainty: Uncertainty,
    /// Informed parameters re-estimated in screening (the most informed
    /// this many; full fits re-estimate all).
    pub screening_parameters: usize,
    /// Candidates cross-validated per round at most (in BIC order, each
    /// one that passes the other rules, until one passes all).
    pub max_cross_validations: usize,
    /// Levenberg-Marquardt iterations of each fit of the
    /// leave-one-record-out cross-validation (several fitted records;
    /// one record's blocks take `screening_iterations`). More than the
    /// blocks': a fold starts at the optimum of every record, the
    /// left-out one among them, and on records that do not show an
    /// element its parameter moves slowly toward its absence (measured in
    /// the test `leaving_each_record_out_refuses_an_element_only_one_record_shows`:
    /// a pitch damping started at the optimum of a damped and an undamped
    /// record and fitted on the undamped one still improved the
    /// prediction of the damped one by 22 % after 3 iterations, by 6 %
    /// after 8 and after 20).
    pub record_fold_iterations: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            rtol: 1e-6,
            bic_margin: 10.0,
            alike_margin: 10.0,
            max_lag: 20,
            budget: 8,
            refit_budget: 30,
            screening_iterations: 3,
            full_fits: 2,
            uncertainty: Uncertainty::default(),
            max_cross_validations: 2,
            record_fold_iterations: 8,
            screening_parameters: 6,
        }
    }
}

/// Where and how one channel's residual disagrees.
#[derive(Clone, Debug)]
pub struct ChannelAnalysis {
    /// "pitch" or "yaw".
    pub channel: &'static str,
    /// Root mean square error over the measured rows, rad.
    pub rmse: f64,
    /// Rows at which the angle is measured (0: the record does not log
    /// it; then nothing is left to explain there).
    pub measured: usize,
    /// Largest absolute error, rad.
    pub max_error: f64,
    /// The time of the largest error, s.
    pub max_error_time: f64,
    /// The measurement noise estimated from the record alone, at least
    /// the rounding error of its encoder step ([`Record::noise_floor`]), rad.
    pub noise_floor: f64,
    /// The encoder step of the channel, rad (0: not quantized).
    pub resolution: f64,
    /// Share of the rows whose residual lies within half an encoder step
    /// ([`stats::share_within_resolution`]; 0 when not quantized).
    pub within_resolution: f64,
    /// RMS error in ten equal time windows: (start, end, rms), s, s, rad.
    pub windows: Vec<(f64, f64, f64)>,
    /// The residual's Welch power spectral density: (Hz, rad^2/Hz).
    pub spectrum: Vec<(f64, f64)>,
    /// The frequency of the PSD's peak (DC excluded), Hz.
    pub dominant_frequency: f64,
    /// Share of the residual variance below 1 Hz (white noise at 100 Hz
    /// puts 2 % there).
    pub low_frequency_share: f64,
    /// Ljung-Box Q over `max_lag` lags and its p-value.
    pub ljung_box: (f64, f64),
    /// The correlation tests of Rahideh et al. (2008) against Um and Ut.
    pub tests: Vec<CorrelationTest>,
    /// The residual, measured minus simulated, rad, one per row (NaN
    /// where the angle is not measured).
    pub residual: Vec<f64>,
}

impl ChannelAnalysis {
    /// The window with the largest RMS error.
    pub fn worst_window(&self) -> (f64, f64, f64) {
        self.windows
            .iter()
            .copied()
            .fold((0.0, 0.0, -1.0), |w, v| if v.2 > w.2 { v } else { w })
    }

    /// The correlation test farthest outside its band, relative to it.
    pub fn strongest_correlation(&self) -> Option<&CorrelationTest> {
        self.tests
            .iter()
            .max_by(|a, b| (a.peak.1.abs() / a.band).total_cmp(&(b.peak.1.abs() / b.band)))
    }

    /// Whether the residual is at the noise: RMSE within 1.5 times the
    /// noise floor, and white by the Ljung-Box test at the 0.1 % level.
    pub fn at_noise(&self) -> bool {
        self.measured == 0
            || (self.rmse <= 1.5 * self.noise_floor && self.ljung_box.1 > 1e-3)
            || self.at_resolution()
    }

    /// Whether the residual is the encoder's rounding: on a quantized
    /// channel, at least [`AT_RESOLUTION_SHARE`] of the rows within half
    /// a step of the model. Such a residual is not white (a beam at rest
    /// keeps one rounding error for seconds), so the whiteness and
    /// correlation tests would reject a model that is exact; this test
    /// replaces them there.
    pub fn at_resolution(&self) -> bool {
        self.resolution > 0.0 && self.within_resolution >= AT_RESOLUTION_SHARE
    }
}

/// Whether a model leaves nothing but noise in the record: on every
/// channel the RMSE is not significantly above the model-free noise floor
/// and the residual passes the whiteness and correlation tests.
///
/// The statistics: with n rows of white noise of deviation s, the squared
/// RMSE of the residual estimates s^2 with a relative standard error of
/// sqrt(2/n), and the floor's mean square of second differences (see
/// [`stats::noise_floor`]) with about 2/sqrt(n) (the second differences
/// are a moving average of order 2, their squares correlated at lags 1
/// and 2 by 4/9 and 1/36). The ratio RMSE / floor then has a standard
/// error near sqrt(1.5 / n) (1.9 % at 4000 rows), and a residual is taken
/// for noise while the ratio stays within 3 of those above 1 (the 0.13 %
/// one-sided point: 5.8 % at 4000 rows, 3.7 % at 10000). Such a residual
/// also passes the Ljung-Box test over the lags of the correlation tests
/// at the 1 % level and every correlation test of Rahideh et al. (2008) as a family
/// ([`CorrelationTest::passes`]). A model that meets all this leaves the
/// record no structure for an effect to explain: a candidate that still
/// lowers the BIC there does so by fitting the noise, or by taking up a
/// remainder of the base's optimization, not by a missing element.
///
/// On a quantized channel the residual of a model that follows the true
/// angle is the rounding error, which is neither white nor uncorrelated
/// with the inputs (it follows the angle's slow motion): there the
/// channel is at the floor when [`ChannelAnalysis::at_resolution`] holds.
pub fn at_noise_floor(analysis: &[ChannelAnalysis; 2]) -> bool {
    analysis.iter().all(|a| {
        let n = a.measured.max(1) as f64;
        a.measured == 0
            || a.at_resolution()
            || (a.rmse <= (1.0 + 3.0 * (1.5 / n).sqrt()) * a.noise_floor
                && a.ljung_box.1 > 0.01
                && a.tests.iter().all(CorrelationTest::passes))
    })
}

/// The share of a quantized channel's rows that must lie within half an
/// encoder step of the model for its residual to count as rounding
/// ([`ChannelAnalysis::at_resolution`]): 99 %. A model that is exact up
/// to the simulation's tolerance leaves all of them there; one that
/// misses an element by a tenth of a step over a few per cent of the
/// record does not.
pub const AT_RESOLUTION_SHARE: f64 = 0.99;

/// The disagreement of a simulated trajectory with the record, per channel.
pub fn analyse(record: &Record, sim: &Trajectory, max_lag: usize) -> [ChannelAnalysis; 2] {
    let n = record.len();
    let dt = record.duration() / (n - 1) as f64;
    [0, 1].map(|c| {
        // NaN where the angle is not measured: scored nowhere; the
        // statistics of a time series see a zero there.
        let e = record.residual(c, sim.channel(c));
        let measured = stats::measured(&e);
        let filled = stats::zero_filled(&e);
        let kmax = (0..n).fold(0, |a, k| {
            if filled[k].abs() > filled[a].abs() {
                k
            } else {
                a
            }
        });
        let windows = (0..10)
            .map(|w| {
                let (a, b) = (w * n / 10, ((w + 1) * n / 10).max(w * n / 10 + 1).min(n));
                (
                    record.time[a],
                    record.time[b - 1],
                    stats::rms(&stats::measured(&e[a..b])),
                )
            })
            .collect();
        let e_all = e;
        let e = filled;
        let spectrum = stats::welch_psd(&e, dt, 512);
        let total: f64 = spectrum.iter().skip(1).map(|p| p.1).sum();
        let low: f64 = spectrum
            .iter()
            .skip(1)
            .filter(|p| p.0 < 1.0)
            .map(|p| p.1)
            .sum();
        let dominant = spectrum
            .iter()
            .skip(1)
            .fold(
                (0.0, -1.0),
                |a: (f64, f64), &p| if p.1 > a.1 { p } else { a },
            )
            .0;
        let mut tests = stats::correlation_tests(&e, &record.um, "Um", max_lag, true);
        tests.extend(stats::correlation_tests(
            &e, &record.ut, "Ut", max_lag, false,
        ));
        ChannelAnalysis {
            channel: ["pitch", "yaw"][c],
            rmse: stats::rms(&measured),
            measured: measured.len(),
            max_error: e[kmax].abs(),
            max_error_time: record.time[kmax],
            noise_floor: record.noise_floor(c),
            resolution: record.resolution[c],
            within_resolution: stats::share_within_resolution(&measured, record.resolution[c]),
            windows,
            dominant_frequency: dominant,
            low_frequency_share: if total > 0.0 { low / total } else { 0.0 },
            spectrum,
            ljung_box: stats::ljung_box(&e, max_lag),
            tests,
            residual: e_all,
        }
    })
}

/// One candidate effect, fitted and scored.
#[derive(Clone, Debug)]
pub struct Candidate {
    /// The effect.
    pub effect: Effect,
    /// The fit with the effect on, or why it failed.
    pub fit: Result<Fit, String>,
    /// BIC of the candidate minus BIC of the round's base (negative: better).
    pub delta_bic: f64,
    /// Likelihood-ratio statistic 2 ln(L1/L0) against the base (nested
    /// models; chi-square with `extra_parameters` degrees of freedom
    /// under white Gaussian residuals).
    pub likelihood_ratio: f64,
    /// Parameters the candidate adds.
    pub extra_parameters: usize,
    /// Share of the base's noise-weighted residual sum of squares it removes.
    pub explained: f64,
    /// Share of the base's residual in excess of the noise floor it removes.
    pub excess_explained: f64,
    /// The BIC difference with prewhitened residuals
    /// ([`accept::whitened_delta_bic`]).
    pub whitened_delta_bic: f64,
    /// The blocked cross-validation, where it was run.
    pub cross_validation: Option<CrossValidation>,
    /// Why it was not added although it was fitted, if so.
    pub rejected: Option<String>,
    /// What the record can or cannot reveal about it.
    pub identifiability: String,
    /// Simulations its fits ran (every start, screening included).
    pub simulations: usize,
    /// Whether it was fitted fully; false: screened only (see
    /// [`Options::full_fits`]), its BIC an upper bound of a full fit's.
    pub fully_fitted: bool,
}

impl Candidate {
    /// `effect` not (yet) fitted, with `why` as its fit's error and what
    /// `record` can reveal about it in a model like `config`.
    fn unfitted(effect: Effect, record: &Record, config: &Config, why: &str) -> Candidate {
        Candidate {
            effect,
            identifiability: identifiability(record, config, effect),
            fit: Err(why.into()),
            delta_bic: f64::INFINITY,
            likelihood_ratio: 0.0,
            extra_parameters: 0,
            explained: 0.0,
            excess_explained: 0.0,
            whitened_delta_bic: f64::INFINITY,
            cross_validation: None,
            rejected: None,
            simulations: 0,
            fully_fitted: false,
        }
    }
}

/// One round of the loop.
#[derive(Clone, Debug)]
pub struct Iteration {
    /// The current model with its identifiable parameters re-estimated.
    pub base: Fit,
    /// The parameters the base re-estimated.
    pub base_names: Vec<&'static str>,
    /// Every missing effect, fitted and scored (sorted by BIC).
    pub candidates: Vec<Candidate>,
    /// The significant winner, if any.
    pub winner: Option<Effect>,
    /// Other significant candidates scoring alike with the winner.
    pub alike: Vec<Effect>,
    /// Whether the round's base already explains the record to the noise
    /// ([`at_noise_floor`]): then no candidate is significant, whatever
    /// its BIC.
    pub base_at_noise: bool,
    /// Simulations the round ran (candidates, the equal-effort refits of
    /// the base, and the refit of the winner).
    pub simulations: usize,
}

/// The outcome of a diagnosis.
#[derive(Clone, Debug)]
pub struct Diagnosis {
    /// The configuration handed in.
    pub given: Config,
    /// The given model simulated from the first measured angles.
    pub given_trajectory: Trajectory,
    /// Its disagreement with the record.
    pub before: [ChannelAnalysis; 2],
    /// The rounds.
    pub iterations: Vec<Iteration>,
    /// Effects added, in order.
    pub added: Vec<Effect>,
    /// The final fit (calibrated configuration).
    pub last: Fit,
    /// Its disagreement with the record.
    pub after: [ChannelAnalysis; 2],
    /// Re-estimated parameters that moved significantly (|change| > 3
    /// standard uncertainties) from the given configuration:
    /// (estimate, given value).
    pub reestimated: Vec<(Estimate, f64)>,
    /// How much the record informs each uncertain parameter (the ranking
    /// of [`prior::informedness`]; informed first).
    pub informedness: Vec<Informedness>,
    /// Every uncertain parameter after calibration: given value,
    /// estimate, posterior uncertainty, informed or not.
    pub parameters: Vec<Posterior>,
    /// The interface curves whose coefficients have a prior or were
    /// estimated, with their posterior uncertainty.
    pub interface_curves: Vec<prior::CurvePoint>,
    /// The deviations of the estimated record conventions' fitted
    /// quantities (command factors, delay) and of the offsets' shifts
    /// ([`prior::PosteriorSummary`]): with the held parameters' prior
    /// uncertainty and without; [`super::rig::estimated`] reports them.
    pub drive_deviation: [Option<prior::Deviation>; 3],
    /// Per segment and channel: see [`prior::PosteriorSummary::offset_shift`].
    pub offset_shift_deviation: Vec<[prior::Deviation; 2]>,
    /// Statements about residuals no effect of the library explains.
    pub unexplained: Vec<String>,
    /// What the unexplained residual looks like, per channel not at the
    /// noise (empty when both are).
    pub clues: Vec<Clues>,
    /// The held-out records' predictions, before and after calibration.
    pub holdout: Vec<HoldOut>,
    /// Every fitted record (segment) on its own: its RMSE before and
    /// after calibration and its noise floor.
    pub records: Vec<RecordFit>,
}

/// One fitted record of a joint diagnosis, scored on its own rows.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordFit {
    /// Where the record came from (its file).
    pub source: String,
    /// Its rows.
    pub rows: std::ops::Range<usize>,
    /// RMSE of the given model, pitch and yaw, over its measured rows,
    /// rad (NaN: the record does not log that angle).
    pub rmse_before: [f64; 2],
    /// RMSE of the calibrated model, pitch and yaw, rad.
    pub rmse_after: [f64; 2],
    /// Its noise floors, pitch and yaw, rad.
    pub noise_floor: [f64; 2],
}

/// Each segment of `record` scored on its own rows: the given and the
/// calibrated trajectory's RMSE and the segment's noise floor.
fn record_fits(record: &Record, given: &Trajectory, last: &Trajectory) -> Vec<RecordFit> {
    (0..record.segments.len())
        .map(|i| {
            let own = record.segment(i);
            RecordFit {
                source: record.segments[i].source.clone(),
                rows: record.segment_rows(i),
                rmse_before: [0, 1].map(|c| record.segment_rmse(c, given.channel(c), i)),
                rmse_after: [0, 1].map(|c| record.segment_rmse(c, last.channel(c), i)),
                noise_floor: [0, 1].map(|c| own.noise_floor(c)),
            }
        })
        .collect()
}

/// The parameters re-estimated for a model to which the diagnosis added
/// `added`: the informed uncertain parameters of the given configuration
/// (with their priors), and every parameter of the effects added (flat).
/// The other uncertain parameters stay at their configured values (their
/// prior median; see [`prior`]), and the ones with no uncertainty
/// (geometry, masses, the given cable and interface polynomials) are held.
fn base_names(informed: &[&'static str], added: &[Effect]) -> Vec<&'static str> {
    let mut unique: Vec<&'static str> = informed.to_vec();
    for n in added.iter().flat_map(|e| e.parameters()) {
        if !unique.contains(n) {
            unique.push(n);
        }
    }
    unique
}

/// The uncertain parameters with a wide prior ([`prior::WIDE`]) that the
/// records inform in the model of `fit` (an effect just added,
/// `priors.added`) and did not in the given model: an element can carry
/// a parameter's effect onto the angles (the reaction torque carries the
/// rotors' drag torques onto the beam, so the drag coefficients, which
/// set only the rotor speeds before, move the angles; held at their
/// given values, a twin rig's drag a factor 2 off stays in the residual).
/// The ranking of [`prior::informedness`] at the fit's optimum, one
/// Jacobian; the parameters it finds informed are marked so in
/// `informedness` (their ratio the new one) and returned. Only wide
/// priors: a parameter known to a few per cent held at its median is
/// off by about that, which the free parameters take up (with the
/// default 5 % priors, re-estimating the newly informed armature
/// resistance of the benchmark cost 53 % more simulations for the same
/// answer); one known to a factor of 2-3 is not.
fn newly_informed(
    record: &Record,
    priors: &Priors,
    fit: &Fit,
    informedness: &mut [Informedness],
    weights: [f64; 2],
    rtol: f64,
) -> Result<Vec<&'static str>, DiagnoseError> {
    if !informedness
        .iter()
        .any(|i| !i.informed && i.sigma >= prior::WIDE)
    {
        return Ok(Vec::new());
    }
    let at_fit = Priors {
        given: fit.config,
        ..priors.clone()
    };
    let ranked = prior::informedness(record, &at_fit, &fit.initial, weights, rtol)?;
    let mut joining = Vec::new();
    for i in informedness
        .iter_mut()
        .filter(|i| !i.informed && i.sigma >= prior::WIDE)
    {
        if let Some(r) = ranked.iter().find(|r| r.name == i.name && r.informed) {
            i.informed = true;
            i.ratio = r.ratio;
            joining.push(i.name);
        }
    }
    Ok(joining)
}

/// Starts of the global stage of the first base fit ([`diagnose`]): at
/// most this many, the given start among them.
pub const MULTI_STARTS: usize = 6;

/// The starts of the global stage, (configuration, input delay in s):
/// `config` itself, and, where some of `core` have a wide prior
/// ([`prior::WIDE`]), [`MULTI_STARTS`] - 1 more with each wide one moved
/// in ln units by 1.5 prior deviations times a point of the Halton
/// sequence mapped to [-1, 1] (one prime base per parameter: the starts
/// cover the box evenly, and the same every run). Where `record` leaves
/// the delay to estimate, the starts take 0, 1 and 2 rows in turn (a
/// delay's misfit has a valley per row where a step of the command meets
/// the wrong row; the fit refines it within its valley).
fn global_starts(
    priors: &Priors,
    config: Config,
    core: &[&'static str],
    record: &Record,
) -> Vec<(Config, f64)> {
    let dt = record.duration() / (record.len() - 1) as f64;
    let delays: Vec<f64> = if record.free_drive[2] {
        vec![0.0, dt, 2.0 * dt]
    } else {
        vec![0.0]
    };
    let delay = |j: usize| delays[j % delays.len()];
    const PRIMES: [u64; 8] = [2, 3, 5, 7, 11, 13, 17, 19];
    let wide: Vec<(&'static str, super::fit::Prior)> = core
        .iter()
        .filter_map(|n| {
            priors
                .of(n)
                .filter(|p| p.sigma >= prior::WIDE)
                .map(|p| (*n, p))
        })
        .collect();
    let mut starts = vec![(config, delay(0))];
    if wide.is_empty() {
        starts.extend((1..delays.len()).map(|j| (config, delay(j))));
        return starts;
    }
    let halton = |mut j: u64, base: u64| {
        let (mut f, mut r) = (1.0, 0.0);
        while j > 0 {
            f /= base as f64;
            r += f * (j % base) as f64;
            j /= base;
        }
        r
    };
    for j in 1..MULTI_STARTS as u64 {
        let mut c = config;
        for (i, (name, prior)) in wide.iter().enumerate() {
            let u = 2.0 * halton(j, PRIMES[i % PRIMES.len()]) - 1.0;
            if let Ok(v) = c.parameters.get(name) {
                let _ = c.parameters.set(name, prior.moved(v, 1.5 * u));
            }
        }
        starts.push((c, delay(j as usize)));
    }
    starts
}

/// What a record can reveal about `effect`: a sentence, starting with
/// "not identifiable" where the record lacks the excitation.
pub fn identifiability(record: &Record, config: &Config, effect: Effect) -> String {
    let n = record.len() as f64;
    let share = |f: &dyn Fn(usize) -> bool| (0..record.len()).filter(|&k| f(k)).count() as f64 / n;
    match effect {
        Effect::ThrustAsymmetry => {
            let neg = share(&|k| record.um[k] < -0.1 || record.ut[k] < -0.1);
            if neg == 0.0 {
                "not identifiable: no negative command, so no rotor turns backwards".into()
            } else {
                format!(
                    "negative commands during {:.0} % of the record",
                    100.0 * neg
                )
            }
        }
        Effect::InterfaceNonlinearity => {
            let levels = |u: &[f64]| {
                let mut bins: Vec<i64> = u.iter().map(|v| (v.abs() / 0.1).round() as i64).collect();
                bins.sort_unstable();
                bins.dedup();
                bins.len()
            };
            let (lm, lt) = (levels(&record.um), levels(&record.ut));
            if lm.max(lt) < 3 {
                "not identifiable: fewer than 3 command amplitudes (0.1 V bins)".into()
            } else {
                format!("{lm} amplitude levels of Um, {lt} of Ut (0.1 V bins)")
            }
        }
        Effect::ArmatureInductance => {
            let tau = (config.parameters.Lam / config.parameters.Ram)
                .max(config.parameters.Lat / config.parameters.Rat);
            let dt = record.duration() / (n - 1.0);
            if tau < 0.1 * dt {
                format!(
                    "not identifiable from angles: the electrical time constant {tau:.1e} s is \
                     {:.0} times shorter than the sample interval {dt:.1e} s",
                    dt / tau
                )
            } else {
                format!("electrical time constant {tau:.1e} s, sample interval {dt:.1e} s")
            }
        }
        Effect::PitchCoulombFriction | Effect::YawCoulombFriction => {
            let c = usize::from(effect == Effect::YawCoulombFriction);
            let r = reversals(record, c);
            if r == 0 {
                "not identifiable: the angle never reverses its motion".into()
            } else {
                format!("{r} reversals of the {} rate", ["pitch", "yaw"][c])
            }
        }
        _ => "revealed by any record that moves the beam".into(),
    }
}

/// Reversals of a channel's motion: sign changes of the slope of the
/// 0.2 s moving average, with a hysteresis of 3 noise floors so noise
/// alone does not count.
fn reversals(record: &Record, c: usize) -> usize {
    let y = &stats::measured(record.channel(c));
    let n = y.len();
    let dt = record.duration() / (n - 1) as f64;
    let w = ((0.2 / dt).round() as usize).max(1);
    let smooth: Vec<f64> = (0..n.saturating_sub(w))
        .map(|k| y[k..k + w].iter().sum::<f64>() / w as f64)
        .collect();
    let threshold = 3.0 * record.noise_floor(c).max(1e-6);
    let (mut count, mut direction, mut anchor) = (0, 0i8, smooth.first().copied().unwrap_or(0.0));
    for &v in &smooth {
        let d = v - anchor;
        if d.abs() > threshold {
            let s = if d > 0.0 { 1 } else { -1 };
            if direction != 0 && s != direction {
                count += 1;
            }
            direction = s;
            anchor = v;
        }
    }
    count
}

/// Sets the candidate's parameters where its element (nearly) vanishes,
/// for the second start of its fit, at the base model (the candidate is
/// nested in the base): damping, friction and drag at
/// 1/100 of the docs/model.md value (a positive map cannot start at zero; the
/// map reaches from there to 10 times the docs/model.md value), the cable and
/// the interface's higher terms at zero, the reverse thrust equal to the
/// forward one. The armature inductance keeps the configuration's value:
/// its quasi-static limit L = 0 is not a valid parameter.
fn start_near_absence(config: &mut Config, effect: Effect) {
    let p = &mut config.parameters;
    match effect {
        Effect::ThrustAsymmetry => {
            p.Cmtn = p.Cmtp;
            p.Cttn = p.Cttp;
        }
        Effect::CableStiffness | Effect::InterfaceNonlinearity => {
            for name in effect.parameters() {
                // Polynomial coefficients are free: 0 is always valid.
                let _ = p.set(name, 0.0);
            }
        }
        Effect::PitchDamping
        | Effect::YawDamping
        | Effect::RotorDrag
        | Effect::PitchCoulombFriction
        | Effect::YawCoulombFriction => {
            for name in effect.parameters() {
                if let Some(spec) = trms::plant::Parameters::spec(name) {
                    (spec.set)(p, spec.default / 100.0);
                }
            }
        }
        Effect::ReactionTorque | Effect::ArmatureInductance => {}
    }
}

/// A candidate in the round: its score, the parameters its fits
/// re-estimate, and the fit of every start (screened or full).
type Screened = (Candidate, Vec<&'static str>, Vec<Result<Fit, String>>);

/// Takes the best of a candidate's start fits (by BIC) as its fit,
/// counts their simulations, and scores it against `base`.
fn settle(
    c: &mut Candidate,
    record: &Record,
    fits: &[Result<Fit, String>],
    base: &Fit,
    weights: [f64; 2],
    noise: [f64; 2],
) {
    c.simulations = fits
        .iter()
        .map(|f| f.as_ref().map_or(0, |f| f.simulations))
        .sum();
    c.fit = fits
        .iter()
        .cloned()
        .reduce(|a, b| match (a, b) {
            (Ok(a), Ok(b)) => Ok(if b.bic < a.bic { b } else { a }),
            (Ok(a), Err(_)) | (Err(_), Ok(a)) => Ok(a),
            (Err(e), Err(_)) => Err(e),
        })
        .unwrap_or_else(|| Err("no start".into()));
    score(c, record, base, weights, noise);
}

/// Scores a fitted candidate against `base`: its BIC difference, the
/// likelihood-ratio statistic, the parameters it adds, and the shares of
/// the base's weighted residual (in all, and in excess of the noise
/// floors `noise`) it removes.
fn score(c: &mut Candidate, record: &Record, base: &Fit, weights: [f64; 2], noise: [f64; 2]) {
    let base_w = weighted_sse(base, weights);
    // The part of base_w that the noise alone would leave.
    let excess_floor = (0..2)
        .map(|k| base.n[k] as f64 * (noise[k] * weights[k]).powi(2))
        .sum::<f64>();
    match &c.fit {
        Ok(f) => {
            let w = weighted_sse(f, weights);
            c.delta_bic = f.bic - base.bic;
            c.whitened_delta_bic = accept::whitened_delta_bic(record, base, f);
            c.likelihood_ratio =
                (base.bic - f.bic) + (f.k as f64 - base.k as f64) * ((f.n[0] + f.n[1]) as f64).ln();
            c.extra_parameters = f.k.saturating_sub(base.k);
            c.explained = 1.0 - w / base_w;
            c.excess_explained = (base_w - w) / (base_w - excess_floor).max(f64::MIN_POSITIVE);
        }
        Err(_) => {
            c.delta_bic = f64::INFINITY;
            c.whitened_delta_bic = f64::INFINITY;
            c.likelihood_ratio = 0.0;
            c.extra_parameters = 0;
            c.explained = 0.0;
            c.excess_explained = 0.0;
        }
    }
}

fn weighted_sse(f: &Fit, w: [f64; 2]) -> f64 {
    f.sse[0] * w[0] * w[0] + f.sse[1] * w[1] * w[1]
}

/// How a model predicts a held-out record of the same rig: never fitted
/// to it, simulated from the record's first angles (the beam at rest, as
/// a record starts), its estimated offsets (if any) the only quantities
/// taken from it.
#[derive(Clone, Debug)]
pub struct HoldOut {
    /// Where the record came from (its file).
    pub source: String,
    /// The record, in model units.
    pub record: Record,
    /// The given model's prediction.
    pub before: Trajectory,
    /// The calibrated model's prediction.
    pub after: Trajectory,
    /// RMSE of the given model, pitch and yaw, rad.
    pub rmse_before: [f64; 2],
    /// RMSE of the calibrated model, pitch and yaw, rad.
    pub rmse_after: [f64; 2],
    /// The record's noise floors, pitch and yaw, rad.
    pub noise_floor: [f64; 2],
}

/// A model's prediction of a held-out record and its RMSE per channel,
/// its commands driven by `drive` (the fitted records' factors and delay:
/// one value for the rig).
fn predict(
    config: &Config,
    drive: Drive,
    record: &Record,
    rtol: f64,
) -> Result<(Trajectory, [f64; 2]), DiagnoseError> {
    let rest_pitch = config.plant()?.rest_state()[0];
    let initial = Initial {
        drive,
        ..record.first_angles(rest_pitch)
    };
    let tr = simulate(config, record, &initial, rtol)?;
    // NaN for an angle the record does not log.
    let rmse = [0, 1].map(|c| {
        let e = stats::measured(&record.residual(c, tr.channel(c)));
        if e.is_empty() {
            f64::NAN
        } else {
            stats::rms(&e)
        }
    });
    Ok((tr, rmse))
}

/// The sum over held-out records of their squared RMSE per channel, each
/// over its noise floor squared: the prediction error a candidate must
/// lower to be added when held-out records are given. A prediction that
/// fails to simulate scores infinity.
fn holdout_score(fit: &Fit, holdouts: &[(String, Record)], rtol: f64) -> f64 {
    holdouts
        .iter()
        .map(
            |(_, r)| match predict(&fit.config, fit.initial.drive, r, rtol) {
                Ok((_, rmse)) => (0..2)
                    .map(|c| (rmse[c] / r.noise_floor(c).max(1e-6)).powi(2))
                    .sum::<f64>(),
                Err(_) => f64::INFINITY,
            },
        )
        .sum()
}

/// Runs the diagnosis on `record` against `given`, reporting
/// progress lines through `progress`.
pub fn diagnose(
    record: &Record,
    given: &Config,
    options: &Options,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Diagnosis, DiagnoseError> {
    diagnose_with_holdouts(record, given, options, &[], progress)
}

/// The diagnosis of [`diagnose`], with `holdouts` (source, record) never
/// fitted: a candidate that passes every other rule is added only if it
/// also predicts them better than the round's base
/// ([`holdout_score`]), and the outcome carries how the given and the
/// calibrated model predict each ([`Diagnosis::holdout`]).
pub fn diagnose_with_holdouts(
    record: &Record,
    given: &Config,
    options: &Options,
    holdouts: &[(String, Record)],
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Diagnosis, DiagnoseError> {
    let first = record.first_angles(given.plant()?.rest_state()[0]);
    let given_trajectory = simulate(given, record, &first, options.rtol)?;
    let before = analyse(record, &given_trajectory, options.max_lag);
    let noise = [before[0].noise_floor, before[1].noise_floor];
    // Weights 1/noise: a record without noise (synthetic) still gets a
    // finite weight from a floor of 1e-6 rad.
    let weights = noise.map(|s| 1.0 / s.max(1e-6));
    progress(&format!(
        "given model: RMSE pitch {:.3e} rad, yaw {:.3e} rad; noise floor {:.2e}, {:.2e} rad",
        before[0].rmse, before[1].rmse, noise[0], noise[1]
    ));
    let mut added: Vec<Effect> = Vec::new();
    let mut current = *given;
    let mut priors = Priors {
        given: *given,
        uncertainty: options.uncertainty,
        added: Vec::new(),
    };
    let mut informedness = prior::informedness(record, &priors, &first, weights, options.rtol)?;
    let mut informed: Vec<&'static str> = informedness
        .iter()
        .filter(|i| i.informed)
        .map(|i| i.name)
        .collect();
    progress(&format!(
        "informed by the record (information / prior precision >= {}): {}; held at their \
         given values: {}",
        prior::INFORMED_RATIO,
        informedness
            .iter()
            .filter(|i| i.informed)
            .map(|i| format!("{} ({:.0})", i.name, i.ratio))
            .collect::<Vec<_>>()
            .join(", "),
        informedness
            .iter()
            .filter(|i| !i.informed)
            .map(|i| i.name)
            .collect::<Vec<_>>()
            .join(", ")
    ));
    let names = base_names(&informed, &added);
    // The most informed parameters: the only ones screening re-estimates
    // (a screened candidate is then always fitted fully before it counts),
    // and the first stage of the first base fit, which takes the given
    // model near the record cheaply before every informed parameter joins.
    let core: Vec<&'static str> = informed
        .iter()
        .copied()
        .take(options.screening_parameters)
        .collect();
    let mut start = (current, first.clone());
    // Staged identification: the informed parameters with a wide prior
    // (a gain to be estimated, the parameters of a twin rig) are fitted
    // alone first, every other parameter at its given value. Fitted
    // together from the start, a gain far from its start and the motor
    // and thrust constants that trade off against it (the static curve
    // from command to angle depends on their product) end the fit in the
    // valley between them wherever the optimizer's budget ran out; fitted
    // alone, the gain is set by the record against the given physics, and
    // the joint fit then starts near the prior's optimum.
    let wide: Vec<&'static str> = informed
        .iter()
        .copied()
        .filter(|n| priors.of(n).is_some_and(|p| p.sigma >= prior::WIDE))
        .collect();
    if !wide.is_empty() && wide.len() < informed.len() {
        let near = fit(
            record,
            &priors.spec(current, &wide, &first),
            weights,
            options.rtol,
            options.refit_budget,
        )?;
        progress(&format!(
            "wide-prior stage ({}): RMSE {:.3e}/{:.3e} rad, {} simulations",
            wide.join(", "),
            near.rmse()[0],
            near.rmse()[1],
            near.simulations
        ));
        start = (near.config, near.initial.clone());
    }
    if core.len() < informed.len() || record.free_drive[2] {
        // A global stage where the core has wide priors: the first stage
        // from several starts in log space (the given values, and
        // [`MULTI_STARTS`] - 1 points of a Halton sequence over +-1.5
        // prior deviations of each wide core parameter), in parallel; the
        // best by its posterior (the BIC with the prior penalty) goes on.
        // A gain to be estimated and the thrust and motor constants it
        // trades off with (the static curve depends on their product) end
        // a single start in whichever end of their valley it reached;
        // starts spread over it let the record choose.
        let starts = global_starts(&priors, start.0, &core, record);
        let finished = std::sync::atomic::AtomicUsize::new(0);
        let fits: Vec<Result<Fit, DiagnoseError>> = starts
            .par_iter()
            .enumerate()
            .map(|(k, (config, delay))| {
                let mut initial = start.1.clone();
                initial.drive.delay = *delay;
                let f = fit(
                    record,
                    &priors.spec(*config, &core, &initial),
                    weights,
                    options.rtol,
                    options.refit_budget,
                );
                // A stage of minutes on a long record: a line per start.
                let done = finished.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                progress(&match &f {
                    Ok(f) => format!(
                        "  global stage: start {} done ({done} of {}): RMSE {:.3e}/{:.3e} rad, \
                         {} simulations",
                        k + 1,
                        starts.len(),
                        f.rmse()[0],
                        f.rmse()[1],
                        f.simulations
                    ),
                    Err(e) => format!(
                        "  global stage: start {} failed ({done} of {}): {e}",
                        k + 1,
                        starts.len()
                    ),
                });
                f
            })
            .collect();
        let tried = fits.len();
        let simulations: usize = fits
            .iter()
            .map(|f| f.as_ref().map_or(0, |f| f.simulations))
            .sum();
        let near = fits
            .into_iter()
            .filter_map(Result::ok)
            .min_by(|a, b| a.bic.total_cmp(&b.bic))
            .map_or_else(
                || {
                    fit(
                        record,
                        &priors.spec(start.0, &core, &start.1),
                        weights,
                        options.rtol,
                        options.refit_budget,
                    )
                },
                Ok,
            )?;
        progress(&format!(
            "first stage ({}) from {tried} start(s): best RMSE {:.3e}/{:.3e} rad, {simulations} \
             simulations",
            core.join(", "),
            near.rmse()[0],
            near.rmse()[1],
        ));
        start = (near.config, near.initial.clone());
    }
    let mut base = fit(
        record,
        &priors.spec(start.0, &names, &start.1),
        weights,
        options.rtol,
        options.refit_budget,
    )?;
    progress(&format!(
        "base fit ({} parameters and {} initial angles): RMSE {:.3e}/{:.3e} rad, {} simulations, {}",
        names.len(),
        2 * first.angles.len(),
        base.rmse()[0],
        base.rmse()[1],
        base.simulations,
        base.termination
    ));
    let mut base_names_now = names;
    let mut iterations = Vec::new();
    loop {
        let round_start = super::record::simulation_count();
        current = base.config;
        let missing: Vec<Effect> = Effect::ALL
            .into_iter()
            .filter(|e| !current.effects.is_on(*e))
            .collect();
        if missing.is_empty() {
            break;
        }
        progress(&format!(
            "round {}: fitting {} candidate(s): {}",
            iterations.len() + 1,
            missing.len(),
            missing
                .iter()
                .map(|e| e.id())
                .collect::<Vec<_>>()
                .join(", ")
        ));
        let base_analysis = analyse(record, &base.trajectory, options.max_lag);
        let base_at_noise = at_noise_floor(&base_analysis);
        progress(&format!(
            "base: RMSE / noise floor {:.3} (pitch), {:.3} (yaw); Ljung-Box p {:.1e}, {:.1e}",
            base_analysis[0].rmse / base_analysis[0].noise_floor,
            base_analysis[1].rmse / base_analysis[1].noise_floor,
            base_analysis[0].ljung_box.1,
            base_analysis[1].ljung_box.1
        ));
        if base_at_noise {
            // No candidate can be significant (see [`at_noise_floor`]):
            // fitting them would only spend time.
            progress("the model explains the record to the noise floor: stop");
            // Listed unfitted, with what the record can reveal about each
            // (an effect the record cannot reveal is said so either way).
            let unfitted = missing
                .iter()
                .map(|&effect| {
                    let why = "not fitted: the model is at the noise floor";
                    let mut c = Candidate::unfitted(effect, record, &current, why);
                    c.rejected = Some(why.into());
                    c
                })
                .collect();
            iterations.push(Iteration {
                base: base.clone(),
                base_names: base_names_now.clone(),
                candidates: unfitted,
                winner: None,
                alike: Vec::new(),
                base_at_noise,
                simulations: super::record::simulation_count() - round_start,
            });
            break;
        }
        // Weights 1/RMSE of the round's base per channel: a weighted least
        // squares with them is, to first order about the base, the
        // maximum of the per-channel Gaussian likelihood that the BIC
        // scores, so the fit and its score agree. At the noise they are
        // 1/noise floor.
        let weights = base.rmse().map(|r| 1.0 / r.max(1e-6));
        // Every candidate is first screened: each start fitted for at most
        // `screening_iterations` iterations. Then only the best
        // `full_fits` by their screened BIC, and any other within
        // `alike_margin` of the best, are fitted fully (each start that
        // did not converge in screening goes on from where it stopped).
        // A full fit goes on from the screened end and lowers the weighted
        // sum of squares further (the BIC with it, to within a fraction of
        // a unit: the optimizer does not minimize the BIC itself), so the
        // candidates left screened stay behind the fully fitted best: the
        // decision is made on full fits. Should the equal-effort check below reach a
        // screened-only candidate, it is fitted fully first.
        let mut screened: Vec<Screened> = missing
            .par_iter()
            .map(|&effect| {
                let mut library = current;
                library.effects.set(effect, true);
                let mut absent = library;
                start_near_absence(&mut absent, effect);
                let mut names: Vec<&'static str> = base_names_now.clone();
                let mut screened_names = base_names(&core, &added);
                for p in effect.parameters() {
                    if !names.contains(p) {
                        names.push(p);
                    }
                    if !screened_names.contains(p) {
                        screened_names.push(p);
                    }
                }
                let subset = screened_names.len() < names.len();
                // Three starts: the element at the configuration's
                // (library) values; near its absence (where the candidate
                // equals the base, so the fit can only improve on it); and
                // every parameter as handed in, with the element at its
                // library values and the initial angles as measured. The
                // last is the start that matters where the base bent its
                // re-estimated parameters (or an effect added before) to
                // make up for the missing element: from there, the base's
                // optimum can be a valley the element's fit does not leave.
                // The best fit counts. Effects without parameters need no
                // absent start; a start equal to another is fitted once.
                let mut pristine = *given;
                pristine.effects = library.effects;
                let mut starts = vec![(library, base.initial.clone())];
                if !effect.parameters().is_empty() && absent != library {
                    starts.push((absent, base.initial.clone()));
                }
                if !starts.iter().any(|(c, _)| *c == pristine) {
                    starts.push((pristine, first.clone()));
                }
                let fits: Vec<Result<Fit, String>> = starts
                    .into_par_iter()
                    .map(|(config, initial)| {
                        let spec = priors.spec(config, &screened_names, &initial);
                        screen(
                            record,
                            &spec,
                            weights,
                            options.rtol,
                            options.budget,
                            options.screening_iterations,
                        )
                        .map(|mut f| {
                            // Fitted with the core parameters only: to be
                            // completed with all of them before it counts.
                            if subset {
                                f.mark_screened();
                            }
                            f
                        })
                        .map_err(|e| e.to_string())
                    })
                    .collect();
                let mut c = Candidate::unfitted(effect, record, &current, "no start");
                settle(&mut c, record, &fits, &base, weights, noise);
                c.fully_fitted = !fits
                    .iter()
                    .any(|f| f.as_ref().is_ok_and(Fit::stopped_by_screening));
                progress(&format!(
                    "  {:<24} dBIC {:>12.1}  explains {:>5.1} %  (screened: {} simulations)",
                    effect.id(),
                    c.delta_bic,
                    100.0 * c.explained,
                    c.simulations
                ));
                (c, names, fits)
            })
            .collect();
        screened.sort_by(|a, b| a.0.delta_bic.total_cmp(&b.0.delta_bic));
        let best_screened = screened.first().map_or(f64::INFINITY, |s| s.0.delta_bic);
        let complete = |entry: &mut Screened, base: &Fit| {
            let (c, names, fits) = entry;
            if c.fully_fitted {
                return;
            }
            // Only the starts that screened best go on: those within
            // `alike_margin` of the candidate's best screened start. The
            // others, behind after the same screening effort from the same
            // model, are dropped: a full fit of each would cost as much as
            // the best one's and (measured on the benchmark's and the
            // scenarios' records) never overtook it.
            let best_start = fits
                .iter()
                .filter_map(|f| f.as_ref().ok().map(|f| f.bic))
                .fold(f64::INFINITY, f64::min);
            // (A failed start is kept: it costs nothing to complete, and
            // its error is the candidate's message if every start failed.)
            let kept = |f: &Result<Fit, String>| {
                f.as_ref()
                    .map_or(true, |f| f.bic - best_start < options.alike_margin)
            };
            let dropped: usize = fits
                .iter()
                .filter(|f| !kept(f))
                .map(|f| f.as_ref().map_or(0, |f| f.simulations))
                .sum();
            fits.retain(kept);
            let done: Vec<Result<Fit, String>> = fits
                .par_iter()
                .map(|f| match f {
                    Ok(s) if s.stopped_by_screening() => {
                        let spec = priors.spec(s.config, names, &s.initial);
                        match fit(record, &spec, weights, options.rtol, options.budget) {
                            Ok(mut full) => {
                                full.simulations += s.simulations;
                                // The start is the screening's.
                                for e in full.estimates.iter_mut() {
                                    if let Some(e0) = s.estimates.iter().find(|x| x.name == e.name)
                                    {
                                        e.start = e0.start;
                                    }
                                }
                                // The fit run to its end counts, as
                                // without screening (its BIC can be a
                                // little above the screened one's: the
                                // optimizer lowers the weighted sum of
                                // squares, not the BIC).
                                Ok(full)
                            }
                            // The screened fit's end simulated: a failure
                            // here is not expected, and leaves the
                            // screened fit.
                            Err(_) => Ok(s.clone()),
                        }
                    }
                    other => other.clone(),
                })
                .collect();
            *fits = done;
            settle(c, record, fits, base, weights, noise);
            c.simulations += dropped;
            c.fully_fitted = true;
            progress(&format!(
                "  {:<24} dBIC {:>12.1}  explains {:>5.1} %  (full fit: {} simulations in all, {})",
                c.effect.id(),
                c.delta_bic,
                100.0 * c.explained,
                c.simulations,
                match &c.fit {
                    Err(e) => format!("fit failed: {e}"),
                    Ok(f) => f.termination.clone(),
                }
            ));
        };
        screened
            .par_iter_mut()
            .enumerate()
            .filter(|(k, s)| {
                *k < options.full_fits || s.0.delta_bic - best_screened < options.alike_margin
            })
            .for_each(|(_, s)| complete(s, &base));
        screened.sort_by(|a, b| a.0.delta_bic.total_cmp(&b.0.delta_bic));
        // Equal effort: a candidate's fit ran on from the base, and part
        // of what it gains can be the base's own optimization left
        // unfinished (a long valley, a noisy finite-difference gradient),
        // which any candidate would then claim alike. So before a
        // candidate counts as significant, the base is refitted from the
        // candidate's optimum with the candidate switched off: the
        // candidate must beat that too. A better base found so replaces
        // the round's base, every candidate is scored against it, and the
        // next candidate in order is checked the same way.
        let mut checked: Vec<Effect> = Vec::new();
        while let Some(entry) = screened.first_mut() {
            let c = &entry.0;
            let f = match &c.fit {
                Ok(f) if c.delta_bic < -options.bic_margin && !checked.contains(&c.effect) => f,
                _ => break,
            };
            if !c.fully_fitted {
                complete(entry, &base);
                screened.sort_by(|a, b| a.0.delta_bic.total_cmp(&b.0.delta_bic));
                continue;
            }
            checked.push(c.effect);
            let effect = c.effect;
            let mut off = f.config;
            off.effects.set(effect, false);
            // The screening budget, and as many iterations: where the
            // candidate's element is large, the base cannot follow it from
            // there, and a fit run to its end would only spend a refit's
            // effort to learn so (measured: 68 iterations, 1174
            // simulations, for the reaction torque of the benchmark). A
            // refit that beats the base within them is completed.
            let spec = priors.spec(off, &base_names_now, &f.initial);
            let rebased = screen(
                record,
                &spec,
                weights,
                options.rtol,
                options.budget,
                options.budget,
            )
            .and_then(|r| {
                if r.bic < base.bic && r.stopped_by_screening() {
                    let spec = priors.spec(r.config, &base_names_now, &r.initial);
                    fit(record, &spec, weights, options.rtol, options.budget).map(|mut full| {
                        full.simulations += r.simulations;
                        full
                    })
                } else {
                    Ok(r)
                }
            });
            match rebased {
                Ok(r) if r.bic < base.bic => {
                    progress(&format!(
                        "  base refitted from the optimum of {}: BIC {:.1} lower ({} simulations)",
                        effect.id(),
                        base.bic - r.bic,
                        r.simulations
                    ));
                    base = r;
                    for s in screened.iter_mut() {
                        score(&mut s.0, record, &base, weights, noise);
                    }
                    screened.sort_by(|a, b| a.0.delta_bic.total_cmp(&b.0.delta_bic));
                }
                _ => break,
            }
        }
        let mut candidates: Vec<Candidate> = screened.into_iter().map(|s| s.0).collect();
        // The rules of [`accept`], in BIC order: the first candidate that
        // passes them all wins. The cheap ones first; the
        // cross-validation only for a candidate that passed them.
        let mut validations = 0;
        let mut winner_index = None;
        for (k, c) in candidates.iter_mut().enumerate() {
            let f = match &c.fit {
                Ok(f) if c.delta_bic < -options.bic_margin && !base_at_noise => f.clone(),
                _ => break,
            };
            if !c.fully_fitted {
                c.rejected = Some("screened only: its full fit was not reached".into());
                continue;
            }
            if c.explained <= 0.0 || c.excess_explained <= 0.0 {
                c.rejected = Some(format!(
                    "its own fit explains {:.1} % of the weighted residual and {:.1} % of the \
                     excess over the noise floor: a BIC gain with no share explained comes \
                     from trading one channel against the other, not from a missing element",
                    100.0 * c.explained,
                    100.0 * c.excess_explained
                ));
                continue;
            }
            if c.whitened_delta_bic >= -options.bic_margin {
                c.rejected = Some(format!(
                    "with an AR({}) noise model its BIC gain is {:.1}, not beyond the margin \
                     of {}: what it fits, the residual's own past predicts",
                    accept::AR_ORDER,
                    -c.whitened_delta_bic,
                    options.bic_margin
                ));
                continue;
            }
            if c.excess_explained < accept::EXCESS_SHARE {
                c.rejected = Some(format!(
                    "explains {:.1} % of the excess over the noise floor, under the {:.0} % \
                     required: it takes up a part of another fault",
                    100.0 * c.excess_explained,
                    100.0 * accept::EXCESS_SHARE
                ));
                continue;
            }
            if validations == options.max_cross_validations {
                c.rejected = Some("not cross-validated: the round's budget was spent".into());
                continue;
            }
            validations += 1;
            let mut names = base_names_now.clone();
            for p in c.effect.parameters() {
                if !names.contains(p) {
                    names.push(p);
                }
            }
            let cv = accept::cross_validate(
                record,
                &priors.spec(base.config, &base_names_now, &base.initial),
                &priors.spec(f.config, &names, &f.initial),
                weights,
                options.rtol,
                options.budget,
                [options.screening_iterations, options.record_fold_iterations],
            )?;
            progress(&format!(
                "  {:<24} cross-validation over {} {}: held-out weighted SSE {} ({} \
                 simulations)",
                c.effect.id(),
                cv.folds.len(),
                cv.folding.folds_held_out(),
                cv.folds
                    .iter()
                    .map(|f| format!("{:.0} -> {:.0}", f.base, f.candidate))
                    .collect::<Vec<_>>()
                    .join(", "),
                cv.simulations
            ));
            let passes = cv.passes();
            c.simulations += cv.simulations;
            c.cross_validation = Some(cv);
            if passes && !holdouts.is_empty() {
                let (b, a) = (
                    holdout_score(&base, holdouts, options.rtol),
                    holdout_score(&f, holdouts, options.rtol),
                );
                progress(&format!(
                    "  {:<24} held-out records: sum of (RMSE / noise floor)^2 {b:.1} -> {a:.1}",
                    c.effect.id()
                ));
                if a >= b {
                    c.rejected = Some(format!(
                        "it predicts the held-out records worse than the base (sum of \
                         (RMSE / noise floor)^2 {b:.1} -> {a:.1}): not confirmed on data it \
                         was not fitted to"
                    ));
                    continue;
                }
            }
            if passes {
                winner_index = Some(k);
                break;
            }
            c.rejected = Some(match c.cross_validation.as_ref().map(|cv| cv.folding) {
                Some(accept::Folding::Records) => "fitted on the other records, it predicts \
                     each left-out record worse than the base in sum: what it fits is not one \
                     property of the rig shared by every record"
                    .into(),
                _ => "fitted on two thirds of the record, it predicts the held-out third \
                     worse than the base in sum: not confirmed out of sample"
                    .into(),
            });
        }
        let winner = winner_index.map(|k| candidates[k].effect);
        // Alike: other candidates that pass the cheap rules with a BIC
        // within the margin of the winner's.
        let alike: Vec<Effect> = match winner_index {
            Some(w) => candidates
                .iter()
                .enumerate()
                .filter(|&(k, c)| {
                    k != w
                        && c.fit.is_ok()
                        && c.rejected.is_none()
                        && c.delta_bic - candidates[w].delta_bic < options.alike_margin
                        && c.whitened_delta_bic < -options.bic_margin
                        && c.excess_explained >= accept::EXCESS_SHARE
                })
                .map(|(_, c)| c.effect)
                .collect(),
            None => Vec::new(),
        };
        for c in &candidates {
            if let Some(r) = &c.rejected {
                progress(&format!("  {:<24} not added: {r}", c.effect.id()));
            }
        }
        let next = winner_index.and_then(|k| candidates[k].fit.as_ref().ok().cloned());
        iterations.push(Iteration {
            base: base.clone(),
            base_names: base_names_now.clone(),
            candidates,
            winner,
            alike,
            base_at_noise,
            simulations: 0,
        });
        match (winner, next) {
            (Some(effect), Some(f)) => {
                added.push(effect);
                priors.added = added.clone();
                let joining = newly_informed(
                    record,
                    &priors,
                    &f,
                    &mut informedness,
                    weights,
                    options.rtol,
                )?;
                if !joining.is_empty() {
                    progress(&format!(
                        "with {} the records also inform {}: re-estimated from here on",
                        effect.id(),
                        joining.join(", ")
                    ));
                    informed.extend(joining);
                }
                base_names_now = base_names(&informed, &added);
                progress(&format!(
                    "added {} ({}); refitting {} quantities to convergence",
                    effect.id(),
                    effect.name(),
                    base_names_now.len() + 2
                ));
                // The candidate's fit had the screening budget; the model
                // that goes on is refitted with a larger one, so a slow
                // convergence of the winner is not left for the next
                // round's candidates to absorb.
                let refit = fit(
                    record,
                    &priors.spec(f.config, &base_names_now, &f.initial),
                    weights,
                    options.rtol,
                    options.refit_budget,
                )?;
                progress(&format!(
                    "refit: {} simulations, {}; RMSE {:.3e}/{:.3e} rad (candidate fit {:.3e}/{:.3e})",
                    refit.simulations,
                    refit.termination,
                    refit.rmse()[0],
                    refit.rmse()[1],
                    f.rmse()[0],
                    f.rmse()[1]
                ));
                base = if refit.bic <= f.bic { refit } else { f };
                if let Some(it) = iterations.last_mut() {
                    it.simulations = super::record::simulation_count() - round_start;
                }
            }
            _ => {
                if let Some(it) = iterations.last_mut() {
                    it.simulations = super::record::simulation_count() - round_start;
                }
                progress("no candidate is significant: stop");
                break;
            }
        }
    }
    let after = analyse(record, &base.trajectory, options.max_lag);
    let final_weights = base.rmse().map(|r| 1.0 / r.max(1e-6));
    let posterior = prior::posterior(
        record,
        &priors,
        &informedness,
        &base,
        final_weights,
        options.rtol,
    )?;
    let parameters = posterior.parameters;
    let reestimated = parameters
        .iter()
        // A test of the given configuration against the records: under
        // its null hypothesis every given value is right, the held ones'
        // included, so the scale is the deviation conditional on them.
        .filter(|p| p.informed && (p.value - p.given).abs() > 3.0 * p.std_conditional)
        .map(|p| {
            (
                Estimate {
                    name: p.name.to_string(),
                    value: p.value,
                    std: p.std,
                    start: p.given,
                },
                p.given,
            )
        })
        .collect();
    let unexplained_channels: Vec<usize> = (0..2).filter(|&c| !after[c].at_noise()).collect();
    let clues: Vec<Clues> = if unexplained_channels.is_empty() {
        Vec::new()
    } else {
        let outputs =
            super::record::simulate_outputs(&base.config, record, &base.initial, options.rtol)?;
        unexplained_channels
            .iter()
            .map(|&c| clues::clues(record, &outputs, c, &stats::zero_filled(&after[c].residual)))
            .collect()
    };
    let unexplained = unexplained_channels
        .iter()
        .zip(&clues)
        .map(|(&c, cl)| describe_unexplained(&after[c], cl))
        .collect();
    let holdout = holdouts
        .iter()
        .map(|(source, r)| {
            let (before, rmse_before) = predict(given, first.drive, r, options.rtol)?;
            let (after, rmse_after) = predict(&base.config, base.initial.drive, r, options.rtol)?;
            progress(&format!(
                "held out {source}: RMSE pitch {:.3e} -> {:.3e} rad, yaw {:.3e} -> {:.3e} rad",
                rmse_before[0], rmse_after[0], rmse_before[1], rmse_after[1]
            ));
            Ok(HoldOut {
                source: source.clone(),
                record: r.clone(),
                before,
                after,
                rmse_before,
                rmse_after,
                noise_floor: [r.noise_floor(0), r.noise_floor(1)],
            })
        })
        .collect::<Result<Vec<_>, DiagnoseError>>()?;
    Ok(Diagnosis {
        records: record_fits(record, &given_trajectory, &base.trajectory),
        holdout,
        given: *given,
        given_trajectory,
        before,
        iterations,
        added,
        last: base,
        after,
        reestimated,
        informedness,
        parameters,
        interface_curves: posterior.curves,
        drive_deviation: posterior.drive,
        offset_shift_deviation: posterior.offset_shift,
        unexplained,
        clues,
    })
}

/// Where an unexplained residual lies: channel, time, frequency, what it
/// correlates with, and the clues' hints.
fn describe_unexplained(a: &ChannelAnalysis, clues: &Clues) -> String {
    let (t0, t1, w) = a.worst_window();
    let corr = a.strongest_correlation().map_or(String::new(), |t| {
        format!(
            "; strongest correlation {} = {:.3} at lag {} (95 % band +-{:.3})",
            t.name, t.peak.1, t.peak.0, t.band
        )
    });
    format!(
        "{}: residual unexplained by the library: RMSE {:.2e} rad against a noise floor of \
         {:.2e} rad (Ljung-Box p = {:.1e}); largest in {t0:.1}-{t1:.1} s (RMS {w:.2e} rad), \
         maximum {:.2e} rad at {:.2} s; {:.0} % of its variance below 1 Hz, spectral peak at \
         {:.2} Hz{corr}{}",
        a.channel,
        a.rmse,
        a.noise_floor,
        a.ljung_box.1,
        a.max_error,
        a.max_error_time,
        100.0 * a.low_frequency_share,
        a.dominant_frequency,
        if clues.hints.is_empty() {
            String::new()
        } else {
            format!(". Clues: {}", clues.hints.join("; "))
        }
    )
}
