//! The configuration's values as prior knowledge: which
//! uncertain parameters a record informs, decided from the record's own
//! sensitivities, and the posterior of every uncertain parameter after a
//! fit.
//!
//! Informedness is an orthogonalised-sensitivity ranking (Yao et al.
//! 2003, "Modeling ethylene/butene copolymerization with multi-site
//! catalysts: parameter estimability and experimental design"; Lund and
//! Foss 2008): each uncertain parameter's sensitivity column, in ln of
//! the parameter and scaled by its prior deviation (so its squared norm
//! is the record's information about it relative to the prior's
//! precision), is taken in order of the largest norm left after
//! projecting out the columns already taken (the initial angles, always
//! fitted, come first). A parameter is informed while that orthogonalised
//! norm squared is at least [`INFORMED_RATIO`]: the record, beyond the
//! parameters ranked before it, knows it at least that many times better
//! than the prior. The others are held at their configured values, the
//! prior's median, which is their maximum a posteriori value to first
//! order (the record does not move them), and their posterior deviation
//! is computed with the informed ones (see [`posterior`]).

use nalgebra::{DMatrix, DVector};

use trms::config::{Config, Uncertainty};
use trms::plant::interface::InterfaceGain;
use trms::plant::Effect;

use super::fit::{
    coordinate_unit, covariance, jacobian, jacobian_with_shifts, Fit, FitSpec, Prior,
};
use super::record::{Initial, Record};
use super::stats;
use super::DiagnoseError;

/// A prior at least this wide (relative standard uncertainty, ln units
/// for positive parameters) is "wide": the parameter is not known from
/// the reference unit, and the diagnosis fits it first on its own (see
/// the staged identification in [`super::engine::diagnose`]). 0.5: a
/// factor of 1.65 at one deviation; the twin-rig prior gives 0.7-1.1,
/// an estimated command gain 1.0; the default 0.05.
pub const WIDE: f64 = 0.5;

/// The informedness threshold: the orthogonalised information about a
/// parameter must be at least 10 times its prior precision, i.e. the
/// record alone would cut the prior's standard uncertainty by a factor
/// of 3 or more. Below that the record's say on it is too weak to be
/// worth a column of every Jacobian, and it is comparable to the
/// finite-difference noise of an adaptive simulation (rtol 1e-6) on a
/// parameter that does not act at the record's time scale (the armature
/// inductances at 100 Hz).
pub const INFORMED_RATIO: f64 = 10.0;

/// The prior of each parameter: the given configuration's value and the
/// configured relative uncertainty, except the parameters of effects the
/// given configuration lacks (see [`Priors::of`]).
#[derive(Clone, Debug)]
pub struct Priors {
    /// The given configuration (the priors' medians).
    pub given: Config,
    /// The configured uncertainties.
    pub uncertainty: Uncertainty,
    /// Effects added by the diagnosis.
    pub added: Vec<Effect>,
}

impl Priors {
    /// The prior of `name` (None: flat, or held). The parameters of an
    /// effect the given configuration lacks have none: the library's
    /// value of an element the configuration does not have is no
    /// knowledge of the rig.
    pub fn of(&self, name: &str) -> Option<Prior> {
        if Effect::ALL
            .iter()
            .any(|e| e.parameters().contains(&name) && !self.given.effects.is_on(*e))
        {
            return None;
        }
        let sigma = self.uncertainty.get(name).ok()?;
        let mean = self.given.parameters.get(name).ok()?;
        Prior::of(name, mean, sigma, &self.given.parameters)
    }

    /// The priors of `names`, in order.
    pub fn for_names(&self, names: &[&'static str]) -> Vec<Option<Prior>> {
        names.iter().map(|n| self.of(n)).collect()
    }

    /// A fit specification of `names` from `config` and `initial`, with
    /// these priors and every row fitted.
    pub fn spec(&self, config: Config, names: &[&'static str], initial: &Initial) -> FitSpec {
        FitSpec {
            config,
            names: names.to_vec(),
            initial: initial.clone(),
            priors: self.for_names(names),
            held_out: None,
        }
    }

    /// The uncertain parameters that act in a model with the given
    /// configuration's effects: every parameter with a non-zero
    /// uncertainty, except those of effects that are off, those whose
    /// relative uncertainty has no meaning (given as 0, see
    /// [`Prior::of`]: held), and the interface coefficients `record`
    /// cannot separate ([`held_interface`]).
    pub fn uncertain_in(&self, record: &Record) -> Vec<&'static str> {
        self.uncertainty
            .uncertain()
            .filter(|(n, sigma)| !sigma.is_finite() || self.of(n).is_some())
            .map(|(n, _)| n)
            .filter(|n| {
                Effect::ALL
                    .iter()
                    .all(|e| !e.parameters().contains(n) || self.given.effects.is_on(*e))
            })
            .filter(|n| !held_interface(record).contains(n))
            .collect()
    }
}

/// Distinct command levels a motor's records must drive before the bend
/// of its interface curve (c2..c4, docs/model.md section 2) is estimated:
/// the curve acts only at the commands the records hold, m levels give m
/// voltages, the motor constants take their common scale, so the three
/// higher coefficients need three more.
pub const CURVE_LEVELS: usize = 4;

/// The distinct levels of a command column: 0.1 V bins of the signed
/// command (0 excluded) that hold at least 0.5 % of the rows (a step
/// held for 0.075 s of 15 s; a sine sweeps every bin it crosses).
pub fn command_levels(command: &[f64]) -> usize {
    let mut bins: Vec<i64> = command
        .iter()
        .map(|u| (u / 0.1).round() as i64)
        .filter(|&b| b != 0)
        .collect();
    bins.sort_unstable();
    let min_rows = (command.len() / 200).max(1);
    bins.chunk_by(|a, b| a == b)
        .filter(|run| run.len() >= min_rows)
        .count()
}

/// The interface coefficients (docs/model.md section 2: a1..a4 of the
/// main motor, b1..b4 of the tail) that `record` cannot separate, held at
/// their given values whatever their uncertainty:
///
/// - every coefficient of a motor whose command gain is estimated. Below
///   the 2.5 V clamp the motor sees c1 g U + c2 g^2 U^2 + c3 g^3 U^3 +
///   c4 g^4 U^4 of the record's command U: only the products c_k g^k are
///   determined, so the linear term and the gain trade off exactly, and
///   the gain is told from the motor constants by the curve's known shape
///   alone (with the shape free, a record of two PRBS levels fitted a
///   gain 27 % off at the noise floor, and held-out records of other
///   levels missed by 2.6 floors). The gain carries the curve's scale in
///   the record's units, the given polynomial its shape. Only a command
///   that drives the clamp would tell them apart (the clamp sits at 2.5 V
///   after the gain, whatever the polynomial).
/// - the higher coefficients c2..c4 of a motor whose commands take fewer
///   than [`CURVE_LEVELS`] levels ([`command_levels`]): a PRBS between two
///   levels gives two voltages, which the motor constants and the reverse
///   thrust already fit.
pub fn held_interface(record: &Record) -> Vec<&'static str> {
    let mut held = Vec::new();
    let curves = [["a1", "a2", "a3", "a4"], ["b1", "b2", "b3", "b4"]];
    for (m, names) in curves.into_iter().enumerate() {
        if record.free_drive[m] {
            held.extend(names);
        } else if command_levels(if m == 0 { &record.um } else { &record.ut }) < CURVE_LEVELS {
            held.extend(&names[1..]);
        }
    }
    held
}

/// One uncertain parameter's standing in the record.
#[derive(Clone, Debug, PartialEq)]
pub struct Informedness {
    /// The docs/model.md name.
    pub name: &'static str,
    /// The relative prior uncertainty (ln units; infinite: flat).
    pub sigma: f64,
    /// The record's information about it beyond the parameters ranked
    /// before it, relative to its prior precision (infinite for a flat
    /// prior with any sensitivity; 0 for an interface coefficient held by
    /// [`held_interface`], which is not ranked).
    pub ratio: f64,
    /// Its place in the ranking (0: the most informed).
    pub rank: usize,
    /// Whether the ratio reaches [`INFORMED_RATIO`].
    pub informed: bool,
}

/// Ranks the sensitivity columns of `jac` (in ln units; the first
/// `sigmas.len()` the parameters', the rest the initial angles') scaled by
/// `sigmas` (ln units), after the initial angles; see the module
/// documentation.
pub fn rank(jac: &DMatrix<f64>, sigmas: &[f64]) -> Vec<(usize, f64)> {
    let p = sigmas.len();
    let mut basis: Vec<DVector<f64>> = Vec::new();
    let project = |v: &mut DVector<f64>, basis: &[DVector<f64>]| {
        // Twice (modified Gram-Schmidt, re-orthogonalised): the columns
        // are nearly collinear, where one pass leaves round-off.
        for _ in 0..2 {
            for q in basis {
                let c = q.dot(v);
                v.axpy(-c, q, 1.0);
            }
        }
    };
    for j in p..jac.ncols() {
        let mut v = jac.column(j).into_owned();
        project(&mut v, &basis);
        let norm = v.norm();
        if norm > 0.0 {
            basis.push(v / norm);
        }
    }
    let mut left: Vec<usize> = (0..p).collect();
    let mut order = Vec::with_capacity(p);
    while !left.is_empty() {
        let scored: Vec<(usize, DVector<f64>, f64)> = left
            .iter()
            .map(|&j| {
                let mut v = jac.column(j).into_owned();
                project(&mut v, &basis);
                let ratio = if sigmas[j].is_finite() {
                    v.norm_squared() * sigmas[j] * sigmas[j]
                } else if v.norm_squared() > 0.0 {
                    f64::INFINITY
                } else {
                    0.0
                };
                (j, v, ratio)
            })
            .collect();
        let (best, v, ratio) = scored
            .into_iter()
            .max_by(|a, b| a.2.total_cmp(&b.2))
            .expect("a column is left");
        order.push((best, ratio));
        left.retain(|&j| j != best);
        let norm = v.norm();
        if norm > 0.0 {
            basis.push(v / norm);
        }
    }
    order
}

/// The informedness of every uncertain parameter of `priors` in `record`
/// at the given configuration, from one forward-difference Jacobian
/// (weighted by `weights`, 1 / the noise floors).
pub fn informedness(
    record: &Record,
    priors: &Priors,
    initial: &Initial,
    weights: [f64; 2],
    rtol: f64,
) -> Result<Vec<Informedness>, DiagnoseError> {
    let names = priors.uncertain_in(record);
    let spec = priors.spec(priors.given, &names, initial);
    let (jac, _) = jacobian(record, &spec, weights, rtol)?;
    // The prior deviation in each column's coordinate: ln units for a
    // positive parameter, the map's unit for a sign-free one (for the
    // interface coefficients the prior's own unit, so the configured
    // sigma; infinite: flat).
    let sigmas: Vec<f64> = names
        .iter()
        .zip(&spec.priors)
        .map(|(n, prior)| match prior {
            Some(p) => coordinate_unit(n, &priors.given.parameters).map(|u| p.deviation_in(u)),
            None => Ok(priors.uncertainty.get(n).unwrap_or(f64::INFINITY)),
        })
        .collect::<Result<_, _>>()?;
    let mut out: Vec<Informedness> = rank(&jac, &sigmas)
        .into_iter()
        .enumerate()
        .map(|(rank, (j, ratio))| Informedness {
            name: names[j],
            sigma: priors.uncertainty.get(names[j]).unwrap_or(f64::NAN),
            ratio,
            rank,
            informed: ratio >= INFORMED_RATIO,
        })
        .collect();
    // An uninformed parameter ranks after every informed one (the ranking
    // stops counting there), in the order found.
    out.sort_by_key(|i| (!i.informed, i.rank));
    // The interface coefficients the record cannot separate come last,
    // held (their prior still counts in the posterior).
    let held = held_interface(record);
    for name in priors
        .uncertainty
        .uncertain()
        .map(|(n, _)| n)
        .filter(|n| held.contains(n) && priors.of(n).is_some())
    {
        out.push(Informedness {
            name,
            sigma: priors.uncertainty.get(name).unwrap_or(f64::NAN),
            ratio: 0.0,
            rank: out.len(),
            informed: false,
        });
    }
    Ok(out)
}

/// One uncertain parameter after the diagnosis: the given value, the
/// estimate, the posterior deviation and whether the record informed it.
#[derive(Clone, Debug, PartialEq)]
pub struct Posterior {
    /// The docs/model.md name.
    pub name: &'static str,
    /// The configured value (the prior's median).
    pub given: f64,
    /// The relative prior uncertainty.
    pub prior_sigma: f64,
    /// The calibrated value (the given one where it was not estimated).
    pub value: f64,
    /// Its posterior standard uncertainty (SI).
    pub std: f64,
    /// The deviation `std` would be were every parameter held at its
    /// given value exactly right (SI): the fit's covariance alone,
    /// without the consider term of [`consider_covariance`]. For a held
    /// parameter its prior deviation, as `std`.
    pub std_conditional: f64,
    /// The posterior standard uncertainty in the units of the prior's
    /// sigma (ln units, or the unit of a sign-free parameter's normal
    /// prior: see [`Prior::unit`]), as an `[uncertainty]` entry of the
    /// next configuration would give it.
    pub sigma: f64,
    /// The unit of `sigma` in SI: the given value for a relative prior,
    /// an interface coefficient's [`super::fit::interface_unit`]. Changes
    /// are reported in it (a coefficient given as 0 has no relative
    /// change).
    pub unit: f64,
    /// Whether the record informed it (and it was estimated).
    pub informed: bool,
    /// The record's information relative to the prior's (see [`rank`]).
    pub ratio: f64,
}

/// One point of a motor's interface curve after the diagnosis
/// (docs/model.md section 2: V = c1 U + c2 U^2 + c3 U^3 + c4 U^4): the
/// records determine the curve, not each coefficient (the coefficients'
/// estimates are strongly correlated), so its uncertainty is the one to
/// read.
#[derive(Clone, Debug, PartialEq)]
pub struct CurvePoint {
    /// "main" (a1..a4) or "tail" (b1..b4).
    pub motor: &'static str,
    /// The command at the interface's input U, V.
    pub command: f64,
    /// The given configuration's motor voltage there, V.
    pub given: f64,
    /// The calibrated one, V.
    pub value: f64,
    /// Its posterior standard uncertainty, V (from the covariance of every
    /// coefficient that was estimated or has a prior, including the
    /// effect of the held parameters' prior uncertainty: see
    /// [`consider_covariance`]).
    pub std: f64,
    /// The same conditional on the held parameters being exactly right,
    /// V.
    pub std_conditional: f64,
}

/// The commands at which [`CurvePoint`]s are reported, V: both signs, up
/// to the interface's clamp.
pub const CURVE_COMMANDS: [f64; 10] = [-2.5, -2.0, -1.5, -1.0, -0.5, 0.5, 1.0, 1.5, 2.0, 2.5];

/// The interface curves of the motors some of whose coefficients are
/// among `names`, at [`CURVE_COMMANDS`], with the uncertainty from
/// `cov` (the covariance of `names`' coordinates, whose units are
/// `units`): dV/dc_k = U^k, so var V(U) = g^T C g with g_k = U^k times
/// c_k's coordinate unit.
fn interface_curves(
    given: &Config,
    last: &Config,
    names: &[&'static str],
    units: &[f64],
    cov: &Consider,
) -> Vec<CurvePoint> {
    let mut points = Vec::new();
    for (motor, coefficients) in [
        ("main", ["a1", "a2", "a3", "a4"]),
        ("tail", ["b1", "b2", "b3", "b4"]),
    ] {
        let columns: Vec<(usize, i32)> = coefficients
            .iter()
            .enumerate()
            .filter_map(|(k, c)| names.iter().position(|n| n == c).map(|j| (j, k as i32 + 1)))
            .collect();
        if columns.is_empty() {
            continue;
        }
        let curve = |config: &Config| InterfaceGain {
            coefficients: coefficients.map(|c| config.parameters.get(c).unwrap_or(f64::NAN)),
            nonlinear: config.effects.is_on(Effect::InterfaceNonlinearity),
        };
        let (before, after) = (curve(given), curve(last));
        for u in CURVE_COMMANDS {
            let g: Vec<(usize, f64)> = columns
                .iter()
                .map(|&(j, k)| (j, u.powi(k) * units[j]))
                .collect();
            points.push(CurvePoint {
                motor,
                command: u,
                given: before.voltage(u),
                value: after.voltage(u),
                std: quadratic_form(&cov.full, &g).sqrt(),
                std_conditional: quadratic_form(&cov.conditional, &g).sqrt(),
            });
        }
    }
    points
}

/// The covariance of a fit's quantities with and without the consider
/// term (Schmidt's consider analysis; Tapley, Schutz and Born 2004,
/// "Statistical Orbit Determination", section 6.3), in the coordinates
/// of the Jacobian's columns.
#[derive(Clone, Debug, PartialEq)]
pub struct Consider {
    /// The covariance that counts the held quantities' prior
    /// uncertainty: C + S P_h S^T for the fitted ones, S P_h between
    /// fitted and held, P_h for the held.
    pub full: DMatrix<f64>,
    /// The covariance conditional on the held quantities being exactly
    /// at their given values: C for the fitted ones, 0 for the held.
    pub conditional: DMatrix<f64>,
}

/// The consider covariance of a fit that estimated the quantities not
/// `held` and held the others at their prior means: `data` is the data's
/// information over every column (J^T W J), `prior_variance` each
/// column's prior variance (infinite: flat). With f the fitted and h the
/// held columns, C = (J_f^T W J_f + P_f^-1)^-1 is the fitted quantities'
/// covariance were the held ones exact; a held one off by dh moves the
/// estimate by S dh, S = -C J_f^T W J_h, so over the held ones' prior
/// P_h the estimate's covariance is C + S P_h S^T. A held quantity with
/// a flat prior counts only where the data do not depend on it (else
/// its term is infinite); a direction the fit does not inform stays
/// infinite ([`covariance`]).
pub fn consider_covariance(data: &DMatrix<f64>, prior_variance: &[f64], held: &[bool]) -> Consider {
    let n = data.nrows();
    let fitted: Vec<usize> = (0..n).filter(|&j| !held[j]).collect();
    let kept: Vec<usize> = (0..n).filter(|&j| held[j]).collect();
    let mut a = DMatrix::from_fn(fitted.len(), fitted.len(), |r, c| {
        data[(fitted[r], fitted[c])]
    });
    for (r, &j) in fitted.iter().enumerate() {
        if prior_variance[j].is_finite() {
            a[(r, r)] += 1.0 / prior_variance[j];
        }
    }
    let c = covariance(&a);
    // S = -C J_f^T W J_h, a product that skips exact zeros (an infinite
    // variance times no dependence is no term).
    let sensitivity = DMatrix::from_fn(fitted.len(), kept.len(), |r, h| {
        -(0..fitted.len())
            .map(|k| (c[(r, k)], data[(fitted[k], kept[h])]))
            .filter(|&(x, y)| x != 0.0 && y != 0.0)
            .map(|(x, y)| x * y)
            .sum::<f64>()
    });
    let mut full = DMatrix::zeros(n, n);
    let mut conditional = DMatrix::zeros(n, n);
    let term = |x: f64, y: f64| if x == 0.0 || y == 0.0 { 0.0 } else { x * y };
    for (r, &jr) in fitted.iter().enumerate() {
        for (q, &jq) in fitted.iter().enumerate() {
            let spread: f64 = (0..kept.len())
                .map(|h| {
                    term(
                        sensitivity[(r, h)],
                        term(prior_variance[kept[h]], sensitivity[(q, h)]),
                    )
                })
                .sum();
            conditional[(jr, jq)] = c[(r, q)];
            full[(jr, jq)] = c[(r, q)] + spread;
        }
        for (h, &jh) in kept.iter().enumerate() {
            let cross = term(sensitivity[(r, h)], prior_variance[jh]);
            full[(jr, jh)] = cross;
            full[(jh, jr)] = cross;
        }
    }
    for &j in &kept {
        full[(j, j)] = prior_variance[j];
    }
    Consider { full, conditional }
}

/// g^T C g over the columns of `g` ((column, coefficient) pairs), at
/// least 0; infinite where an infinite or undefined variance enters.
fn quadratic_form(cov: &DMatrix<f64>, g: &[(usize, f64)]) -> f64 {
    let mut v = 0.0;
    for &(a, ga) in g {
        for &(b, gb) in g {
            if ga != 0.0 && gb != 0.0 && cov[(a, b)] != 0.0 {
                v += ga * cov[(a, b)] * gb;
            }
        }
    }
    if v.is_nan() {
        f64::INFINITY
    } else {
        v.max(0.0)
    }
}

/// A deviation with the consider term and without it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Deviation {
    /// Including the effect of the held parameters' prior uncertainty.
    pub std: f64,
    /// Conditional on the held parameters being exactly right.
    pub conditional: f64,
}

impl Deviation {
    /// The deviation of the linear function g^T z of the coordinates.
    fn of(cov: &Consider, g: &[(usize, f64)]) -> Deviation {
        Deviation {
            std: quadratic_form(&cov.full, g).sqrt(),
            conditional: quadratic_form(&cov.conditional, g).sqrt(),
        }
    }
}

/// What [`posterior`] returns: every uncertain parameter, the interface
/// curves, and the deviations of the estimated record conventions.
#[derive(Clone, Debug, PartialEq)]
pub struct PosteriorSummary {
    /// Every uncertain parameter, in the order of the ranking.
    pub parameters: Vec<Posterior>,
    /// The interface curves of the motors whose coefficients are
    /// uncertain.
    pub curves: Vec<CurvePoint>,
    /// Per [`super::record::DRIVE_TERMS`] quantity that was estimated
    /// (the command gains' fitted factors, dimensionless; the delay, s):
    /// its deviation.
    pub drive: [Option<Deviation>; 3],
    /// Per segment, per channel (pitch, yaw): the deviation of its
    /// estimated offset's shift ([`super::record::Trajectory::shift`])
    /// that comes from the uncertainty of the fitted and held quantities,
    /// rad (0 where the offset is not estimated; the mean residual's own
    /// noise is [`super::rig::estimated`]'s).
    pub offset_shift: Vec<[Deviation; 2]>,
}

/// The posterior of every uncertain parameter at the fit `last`: one
/// Jacobian over all of them (informed or not), the effects' fitted
/// parameters, the estimated record conventions and the initial angles,
/// the record's information (J^T J / s^2 in the coordinates, deflated
/// for the serial correlation of its residual,
/// [`stats::correlation_inflation`]) with the priors' precision. The
/// informed parameters, the effects' parameters, the conventions and the
/// angles were estimated; the uninformed ones were held at their
/// medians, which may be wrong by their prior deviation: every reported
/// deviation is the consider covariance's ([`consider_covariance`]),
/// which counts what the held ones' prior uncertainty moves the
/// estimates by, beside the deviation conditional on them being exactly
/// right. A held parameter's own deviation is its prior's (the record
/// did not move it). Costs one Jacobian: one simulation per column, the
/// held parameters' included.
pub fn posterior(
    record: &Record,
    priors: &Priors,
    ranking: &[Informedness],
    last: &Fit,
    weights: [f64; 2],
    rtol: f64,
) -> Result<PosteriorSummary, DiagnoseError> {
    let mut names: Vec<&'static str> = ranking.iter().map(|i| i.name).collect();
    for e in &priors.added {
        for p in e.parameters() {
            if !names.contains(p) {
                names.push(p);
            }
        }
    }
    let spec = priors.spec(last.config, &names, &last.initial);
    let (jac, r0, shifts) = jacobian_with_shifts(record, &spec, weights, rtol)?;
    let measured = record.observed(0) + record.observed(1);
    let dof = (measured.saturating_sub(jac.ncols())).max(1) as f64;
    let s2 = (r0.norm_squared() / dof).max(f64::MIN_POSITIVE);
    // Each parameter column's coordinate unit at the fit (dx/dz, SI).
    let units: Vec<f64> = names
        .iter()
        .map(|n| coordinate_unit(n, &last.config.parameters))
        .collect::<Result<_, _>>()?;
    // The Gauss-Newton information assumes independent rows: the data's
    // share is deflated for the serial correlation of the residual (an
    // encoder record's is far from white), the priors' is not.
    let residuals = [0, 1].map(|c| record.residual(c, last.trajectory.channel(c)));
    let inflation = stats::correlation_inflation([&residuals[0], &residuals[1]]);
    let data = jac.transpose() * &jac / (s2 * inflation * inflation);
    let mut prior_variance = vec![f64::INFINITY; jac.ncols()];
    for (k, prior) in spec.priors.iter().enumerate() {
        if let Some(p) = prior {
            prior_variance[k] = p.deviation_in(units[k]).powi(2);
        }
    }
    let held: Vec<bool> = (0..jac.ncols())
        .map(|k| ranking.get(k).is_some_and(|i| !i.informed))
        .collect();
    // The interface coefficients the records cannot separate
    // ([`held_interface`]) are held as conventions of the estimates, not
    // for want of information: an estimated command gain carries its
    // motor's curve in the record's units relative to the given
    // polynomial, and between fewer than [`CURVE_LEVELS`] command levels
    // the motor constants and the reverse thrust absorb the curve's bend
    // by design. The estimates are conditional on them (their own
    // deviation stays their prior's).
    let by_definition = held_interface(record);
    let considered: Vec<f64> = prior_variance
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            if names.get(k).is_some_and(|n| by_definition.contains(n)) {
                0.0
            } else {
                v
            }
        })
        .collect();
    let mut cov = consider_covariance(&data, &considered, &held);
    for (k, name) in names.iter().enumerate() {
        if held[k] && by_definition.contains(name) {
            cov.full[(k, k)] = prior_variance[k];
        }
    }
    let curves = interface_curves(&priors.given, &last.config, &names, &units, &cov);
    let parameters = ranking
        .iter()
        .enumerate()
        .map(|(k, i)| {
            let value = last.config.parameters.get(i.name).unwrap_or(f64::NAN);
            let given = priors.given.parameters.get(i.name).unwrap_or(f64::NAN);
            // The coordinate's deviation in SI (the positive map's
            // coordinate is ln(value / start): times the value).
            let mut d = Deviation::of(&cov, &[(k, units[k])]);
            if held[k] {
                // Held: its prior, with or without the others.
                d.conditional = d.std;
            }
            let prior = spec.priors[k];
            Posterior {
                name: i.name,
                given,
                prior_sigma: i.sigma,
                value,
                std: d.std,
                std_conditional: d.conditional,
                // In the prior's units: ln units (std / value, to first
                // order) for a log-normal prior, the prior's unit for a
                // normal one.
                sigma: match prior.and_then(|p| p.unit) {
                    Some(unit) => d.std / unit,
                    None => d.std / value.abs(),
                },
                unit: prior.map_or(given.abs(), |p| p.sigma_unit().abs()),
                informed: i.informed,
                ratio: i.ratio,
            }
        })
        .collect();
    // The drive's columns follow the parameters' (see
    // [`super::fit::jacobian`]): a command factor's coordinate is ln of
    // it, the delay's in rows.
    let mut drive = [None; 3];
    let mut column = names.len();
    for (term, slot) in drive.iter_mut().enumerate() {
        if !record.free_drive[term] {
            continue;
        }
        let unit = match term {
            0 | 1 => last.initial.drive.gain[term],
            _ => record.duration() / (record.len() - 1) as f64,
        };
        *slot = Some(Deviation::of(&cov, &[(column, unit)]));
        column += 1;
    }
    let all: Vec<usize> = (0..jac.ncols()).collect();
    let offset_shift = (0..record.segments.len())
        .map(|i| {
            [0, 1].map(|c| {
                let g: Vec<(usize, f64)> =
                    all.iter().map(|&j| (j, shifts[(2 * i + c, j)])).collect();
                Deviation::of(&cov, &g)
            })
        })
        .collect();
    Ok(PosteriorSummary {
        parameters,
        curves,
        drive,
        offset_shift,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A PRBS between two duty levels has two levels; steps at four,
    /// with a level held for 0.05 s of 15 s (under 0.5 % of the rows)
    /// not counted, four; a sine of 2 V amplitude crosses 41 bins of 0.1
    /// V, 40 of them not 0.
    #[test]
    fn command_levels_count_the_held_levels() {
        let prbs: Vec<f64> = (0..1500)
            .map(|k| if (k / 30) % 3 == 0 { 0.6 } else { 1.5 })
            .collect();
        assert_eq!(command_levels(&prbs), 2);
        let mut steps: Vec<f64> = (0..1500)
            .map(|k| [0.0, 0.5, 1.0, -1.0, 1.75][k / 300])
            .collect();
        for u in steps.iter_mut().skip(700).take(5) {
            *u = 2.5;
        }
        assert_eq!(command_levels(&steps), 4);
        let sine: Vec<f64> = (0..1500).map(|k| 2.0 * (k as f64 * 0.01).sin()).collect();
        assert_eq!(command_levels(&sine), 40);
    }

    /// Steps at four main levels and a tail PRBS of two: the main curve's
    /// bend is estimable, the tail's held; with the main command's gain
    /// to estimate, every main coefficient is held too.
    #[test]
    fn the_interface_coefficients_a_record_cannot_separate_are_held() {
        let rows = (0..1500).map(|k| {
            let um = [0.5, 1.0, 1.5, 2.0, 0.75][k / 300];
            let ut = if (k / 30) % 2 == 0 { -1.0 } else { 1.0 };
            [k as f64 * 0.01, um, ut, 0.0, 0.0]
        });
        let mut record = Record::from_rows(rows).unwrap();
        assert_eq!(held_interface(&record), vec!["b2", "b3", "b4"]);
        record.free_drive[0] = true;
        assert_eq!(
            held_interface(&record),
            vec!["a1", "a2", "a3", "a4", "b2", "b3", "b4"]
        );
    }

    /// The design of the consider tests: y = a x1 + c x2 + b x3 over 40
    /// rows, the three columns correlated (x3 leans on x1), unit noise.
    fn consider_design() -> DMatrix<f64> {
        DMatrix::from_fn(40, 3, |k, j| {
            let t = k as f64 / 40.0;
            match j {
                0 => 1.0 + t,
                1 => (6.0 * t).sin(),
                _ => 0.8 * (1.0 + t) + 0.3 * (3.0 * t).cos(),
            }
        })
    }

    /// One fitted quantity a with a normal prior, one held b: by hand,
    /// the estimate with b held at b0 is a(b0) = (x1^T x1 + 1 / p_a)^-1
    /// (x1^T (y - b0 x3) + a0 / p_a) (unit noise), so it moves by
    /// -x1^T x3 / (x1^T x1 + 1 / p_a) per unit of b0, and over b's prior
    /// variance P its variance is 1 / (x1^T x1 + 1 / p_a) + that squared
    /// times P; the covariance of the errors of a and b is the slope
    /// times P, and b's own is P.
    #[test]
    fn the_consider_covariance_of_one_fitted_and_one_held_quantity_is_the_hand_derived_one() {
        let x = consider_design();
        let (x1, x3) = (x.column(0), x.column(2));
        let data = DMatrix::from_fn(2, 2, |r, c| {
            let col = |j: usize| if j == 0 { x1 } else { x3 };
            col(r).dot(&col(c))
        });
        let (p_a, p_b) = (0.5, 0.09);
        let precision = x1.dot(&x1) + 1.0 / p_a;
        let slope = -x1.dot(&x3) / precision;
        let cov = consider_covariance(&data, &[p_a, p_b], &[false, true]);
        let close = |got: f64, want: f64| (got - want).abs() <= 1e-12 * want.abs().max(1e-300);
        assert!(close(cov.conditional[(0, 0)], 1.0 / precision));
        assert!(close(
            cov.full[(0, 0)],
            1.0 / precision + slope * slope * p_b
        ));
        assert!(close(cov.full[(0, 1)], slope * p_b));
        assert!(close(cov.full[(1, 1)], p_b));
        assert_eq!(cov.conditional[(0, 1)], 0.0);
        assert_eq!(cov.conditional[(1, 1)], 0.0);
        // The term matters here: x3 leans on x1.
        assert!(cov.full[(0, 0)] > 2.0 * cov.conditional[(0, 0)]);
    }

    /// Monte Carlo, independent of the formula: records of y = a x1 + c
    /// x2 + b x3 + noise with b drawn from its prior N(b0, P) each time,
    /// a and c fitted by least squares (no prior) with b held at b0. The
    /// errors' sample covariance over 20 000 records matches the consider
    /// covariance (within 4 %: the sampling error of a variance over N
    /// draws is sqrt(2 / N) = 1 %), and not the conditional one.
    #[test]
    fn the_consider_covariance_is_the_spread_of_fits_whose_held_value_is_wrong() {
        let x = consider_design();
        let noise = 0.05;
        let p_b = 0.04;
        let weight = 1.0 / (noise * noise);
        let data = x.transpose() * &x * weight;
        let cov = consider_covariance(
            &data,
            &[f64::INFINITY, f64::INFINITY, p_b],
            &[false, false, true],
        );
        let fitted = x.columns(0, 2).into_owned();
        let normal = (fitted.transpose() * &fitted).try_inverse().unwrap();
        let (a, c, b0) = (1.5, -0.7, 2.0);
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        let mut gaussian = || {
            let mut u = || {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                (rng >> 11) as f64 / (1u64 << 53) as f64
            };
            let (u1, u2) = (u().max(1e-300), u());
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        };
        let draws = 20_000;
        let mut sum = DMatrix::<f64>::zeros(2, 2);
        for _ in 0..draws {
            let b = b0 + p_b.sqrt() * gaussian();
            let y = DVector::from_fn(40, |k, _| {
                a * x[(k, 0)] + c * x[(k, 1)] + b * x[(k, 2)] + noise * gaussian()
            });
            let estimate = &normal * fitted.transpose() * (y - x.column(2) * b0);
            let error = DVector::from_vec(vec![estimate[0] - a, estimate[1] - c]);
            sum += &error * error.transpose();
        }
        let sample = sum / draws as f64;
        for (r, q) in [(0, 0), (1, 1), (0, 1)] {
            let want = cov.full[(r, q)];
            assert!(
                (sample[(r, q)] - want).abs()
                    <= 0.04 * (cov.full[(r, r)] * cov.full[(q, q)]).sqrt(),
                "({r}, {q}): sample {} against consider {want}",
                sample[(r, q)]
            );
        }
        // The conditional variance of a alone misses the spread.
        assert!(sample[(0, 0)] > 2.0 * cov.conditional[(0, 0)]);
    }

    #[test]
    fn ranking_drops_a_collinear_column_and_a_weak_one() {
        // Rows: 100. Columns: a (strong), b = 2 a (collinear), c (weak,
        // orthogonal), then two "initial angle" columns.
        let n = 100;
        let col = |f: &dyn Fn(usize) -> f64| DVector::from_iterator(n, (0..n).map(f));
        let a = col(&|k| (k as f64 * 0.1).sin());
        let b = &a * 2.0;
        let c = col(&|k| if k % 2 == 0 { 0.01 } else { -0.01 });
        let i0 = col(&|k| if k < 50 { 1.0 } else { 0.0 });
        let i1 = col(&|k| if k >= 50 { 1.0 } else { 0.0 });
        let jac = DMatrix::from_columns(&[a.clone(), b, c, i0, i1]);
        let sig = [1.0, 1.0, 1.0];
        let order = rank(&jac, &sig);
        // b (norm^2 = 4 |a|^2) first; a then has nothing left.
        assert_eq!(order[0].0, 1);
        let a_left = order.iter().find(|o| o.0 == 0).unwrap().1;
        assert!(a_left < 1e-12 * a.norm_squared(), "{a_left}");
        // c: its own information 100 * 1e-4 = 0.01 (almost orthogonal to
        // the step columns: it alternates).
        let c_ratio = order.iter().find(|o| o.0 == 2).unwrap().1;
        assert!((c_ratio - 0.01).abs() < 1e-3, "{c_ratio}");
        // Scaling by the prior deviation scales the ratio by its square.
        let order = rank(&jac, &[1.0, 1.0, 100.0]);
        let c_ratio = order.iter().find(|o| o.0 == 2).unwrap().1;
        assert!((c_ratio - 100.0).abs() < 10.0, "{c_ratio}");
    }
}
