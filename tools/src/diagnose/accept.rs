//! The rules an effect must pass to be added, beside the BIC
//! margin of [`super::Options::bic_margin`]: a margin that still holds
//! when the residual's correlation is modelled, a stated share of the
//! excess over the noise floor, and a confirmation out of sample.
//!
//! Why: with white residuals the BIC is -2 ln L plus a penalty, but a
//! model that misses something leaves a coloured residual, and the white
//! likelihood then counts every row as new evidence although neighbouring
//! rows repeat one another. A small element (a dry friction 30 times
//! below its library value) that bends a slow misfit a little then gains
//! a BIC of hundreds while explaining under 1 % of it. The three rules
//! below each refuse such a candidate for a different reason.

use rayon::prelude::*;

use super::fit::{screen, Fit, FitSpec};
use super::record::{simulate, Initial, Record, Trajectory};
use super::stats;
use super::DiagnoseError;

/// Order of the autoregressive noise model of [`whitened_delta_bic`]: 4
/// rows (40 ms at 100 Hz) whiten a residual whose colour comes from
/// dynamics slower than the sampling (the misfit of a mechanical mode at
/// 0.1-3 Hz is predicted from 4 rows to within the noise).
pub const AR_ORDER: usize = 4;

/// The share of the base's weighted residual in excess of the noise
/// floor that an effect must remove: 10 %. A real missing element is
/// the cause of a large part of the misfit it is named for (in the
/// scenario records every hidden effect removes more than half of the
/// excess when it is the only one, and over 20 % when three are hidden);
/// the effects that took up other faults on the blind records removed
/// under 1 %.
pub const EXCESS_SHARE: f64 = 0.1;

/// Blocks of the cross-validation over time of a single record: 3
/// contiguous thirds, each held out once (long enough to contain steps of every kind of the
/// record, few enough that the six fits cost about one candidate's).
pub const FOLDS: usize = 3;

/// The residual of channel `c`, 0 where the angle is not measured (a
/// missing sample is neither fitted nor scored; as a gap in a time series
/// it is closest to a residual of no information).
fn residual(record: &Record, f: &Fit, c: usize) -> Vec<f64> {
    stats::zero_filled(&record.residual(c, f.trajectory.channel(c)))
}

/// The BIC difference of `candidate` over `base` with prewhitened
/// residuals: per channel, an autoregressive model of order [`AR_ORDER`]
/// is fitted to the candidate's residual (the larger model's, closer to
/// the noise) and both residuals are filtered with it; their mean squares
/// replace the raw ones in n ln(SSE/n), the penalties and prior terms as
/// in [`Fit::bic`]. For white residuals the filter is the identity and
/// this is the plain difference. For coloured ones it counts what the
/// candidate explains beyond what the residual's own past predicts: a
/// change confined to the slow, predictable part of the misfit (an
/// element that bends a drift a little) shrinks to what it is worth. One
/// filter for both: filters fitted to each residual would credit a base
/// whose large smooth drift is AR-predictable with a small innovation.
pub fn whitened_delta_bic(record: &Record, base: &Fit, candidate: &Fit) -> f64 {
    let measured = [0, 1].map(|c| record.observed(c) as f64);
    let data: f64 = (0..2)
        .filter(|&c| measured[c] > 0.0)
        .map(|c| {
            let (eb, ec) = (residual(record, base, c), residual(record, candidate, c));
            let a = stats::ar_fit(&ec, AR_ORDER);
            let (sb, sc) = (
                stats::prewhitened_mean_square(&eb, &a),
                stats::prewhitened_mean_square(&ec, &a),
            );
            measured[c] * (sc.max(f64::MIN_POSITIVE) / sb.max(f64::MIN_POSITIVE)).ln()
        })
        .sum();
    let rows = (measured[0] + measured[1]).max(1.0);
    data + (candidate.k as f64 - base.k as f64) * rows.ln() + candidate.prior_penalty
        - base.prior_penalty
}

/// One held-out part of a cross-validation: a block of rows of a single
/// record, or one whole record of several fitted jointly.
#[derive(Clone, Debug, PartialEq)]
pub struct Fold {
    /// What was held out: "rows t0-t1 s" of a single record, or the
    /// left-out record's source.
    pub held_out: String,
    /// Its first and last time in the (joined) record, s.
    pub start: f64,
    /// See `start`, s.
    pub end: f64,
    /// The base's weighted sum of squares there, fitted without it.
    pub base: f64,
    /// The candidate's, fitted the same way.
    pub candidate: f64,
}

/// How a cross-validation folds the fitted data.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Folding {
    /// [`FOLDS`] contiguous blocks of one record ([`cross_validate_blocks`]).
    Blocks,
    /// Each fitted record left out in turn ([`cross_validate_records`]).
    Records,
}

impl Folding {
    /// Its key in `report.json`: "blocks" or "records".
    pub fn id(self) -> &'static str {
        match self {
            Folding::Blocks => "blocks",
            Folding::Records => "records",
        }
    }

    /// What one fold holds out, in the plural, for the report.
    pub fn folds_held_out(self) -> &'static str {
        match self {
            Folding::Blocks => "blocks of the record",
            Folding::Records => "left-out records",
        }
    }
}

/// The outcome of the cross-validation of a candidate against its base:
/// per fold, the held-out weighted sums of squares of the base and of the
/// candidate, each fitted without that fold.
#[derive(Clone, Debug, PartialEq)]
pub struct CrossValidation {
    /// How the data were folded.
    pub folding: Folding,
    /// The folds, in order.
    pub folds: Vec<Fold>,
    /// Simulations the fits and predictions ran.
    pub simulations: usize,
}

impl CrossValidation {
    /// Whether the candidate predicts the held-out folds better than the
    /// base. Blocks of one record: in sum of the weighted squares (a
    /// block without the element's excitation may go either way by a
    /// little; an element that only fits noise or takes up another fault
    /// loses in sum). Left-out records: in geometric mean of the ratio
    /// candidate / base over the records ([`CrossValidation::log_ratio`]
    /// below 0): each record is one run of the rig and counts alike,
    /// however large its base misfit. In a plain sum, one record whose
    /// base misses by far (an element that one run alone shows) outweighs
    /// the others, and any trace of the element left in a fold's fit on
    /// the other records would confirm it there; a property of the rig
    /// predicts the runs that excite it much better, and the others
    /// alike.
    pub fn passes(&self) -> bool {
        match self.folding {
            Folding::Blocks => {
                let (b, c) = self.totals();
                c < b
            }
            // NaN (a fold neither model can simulate) refuses.
            Folding::Records => self.log_ratio() < 0.0,
        }
    }

    /// The sum over the folds of ln(candidate / base) of the held-out
    /// weighted sums of squares (negative: the candidate predicts better
    /// in geometric mean).
    pub fn log_ratio(&self) -> f64 {
        self.folds.iter().map(|f| (f.candidate / f.base).ln()).sum()
    }

    /// The held-out weighted sums of squares, base and candidate, over
    /// all folds.
    pub fn totals(&self) -> (f64, f64) {
        self.folds
            .iter()
            .fold((0.0, 0.0), |(b, c), f| (b + f.base, c + f.candidate))
    }
}

/// The rows of fold `k` of [`FOLDS`]. The first 5 % of the record are
/// never held out: the initial angles are fitted quantities, and with the
/// record's start held out nothing but the later dynamics would pin them
/// (the first fold's fits could then put them anywhere, and its held-out
/// score would measure that, not the element).
fn block(n: usize, k: usize) -> std::ops::Range<usize> {
    let start = if k == 0 { n / 20 } else { k * n / FOLDS };
    start..(k + 1) * n / FOLDS
}

/// Weighted sum of squares of `trajectory` over `rows` of `record`.
fn weighted_sse(
    record: &Record,
    trajectory: &Trajectory,
    rows: std::ops::Range<usize>,
    w: [f64; 2],
) -> f64 {
    (0..2)
        .map(|c| record.sse(c, trajectory.channel(c), rows.clone()) * w[c] * w[c])
        .sum()
}

/// The cross-validation that decides whether `candidate` confirms out of
/// sample: with two or more fitted records (segments of `record`), each
/// record left out in turn ([`cross_validate_records`]); with one, the
/// blocks over time ([`cross_validate_blocks`]). Blocks of a joined record
/// would cut across records and hold out a record's start, and a block's
/// fit still sees the rest of its record: an element that fits what one
/// record alone shows (a rig whose friction changed between two runs)
/// would predict its own record's other blocks. Left-out records ask
/// what the rig is for: one parameter set that predicts a run it has not
/// seen. `iterations`: the Levenberg-Marquardt iterations of each fold's
/// fits, blocks and left-out records.
pub fn cross_validate(
    record: &Record,
    base: &FitSpec,
    candidate: &FitSpec,
    weights: [f64; 2],
    rtol: f64,
    budget: usize,
    iterations: [usize; 2],
) -> Result<CrossValidation, DiagnoseError> {
    if record.segments.len() >= 2 {
        cross_validate_records(
            record,
            base,
            candidate,
            weights,
            rtol,
            budget,
            iterations[1],
        )
    } else {
        cross_validate_blocks(
            record,
            base,
            candidate,
            weights,
            rtol,
            budget,
            iterations[0],
        )
    }
}

/// Blocked cross-validation over time: for each of [`FOLDS`] contiguous
/// blocks, the base and the candidate are fitted with the block's
/// residuals left out, and judged on the block. The simulation runs
/// through the held-out block (the beam's state is continuous); only its
/// residuals do not count. Each fold's fit starts at the whole record's
/// optimum and runs at most `iterations` Levenberg-Marquardt iterations
/// (the optimum of two thirds of a record lies near that of the whole, and
/// a full fit per fold would cost six candidates' fits; base and candidate
/// are treated alike, so a start that favours the held-out block favours
/// both).
pub fn cross_validate_blocks(
    record: &Record,
    base: &FitSpec,
    candidate: &FitSpec,
    weights: [f64; 2],
    rtol: f64,
    budget: usize,
    iterations: usize,
) -> Result<CrossValidation, DiagnoseError> {
    let n = record.len();
    let jobs: Vec<(usize, &FitSpec)> = (0..FOLDS)
        .flat_map(|k| [(k, base), (k, candidate)])
        .collect();
    let fits: Vec<Fit> = jobs
        .par_iter()
        .map(|&(k, spec)| {
            let mut s = spec.clone();
            s.held_out = Some(block(n, k));
            screen(record, &s, weights, rtol, budget, iterations)
        })
        .collect::<Result<_, _>>()?;
    let folds = (0..FOLDS)
        .map(|k| {
            let rows = block(n, k);
            let (start, end) = (record.time[rows.start], record.time[rows.end - 1]);
            Fold {
                held_out: format!("rows {start:.2}-{end:.2} s"),
                start,
                end,
                base: weighted_sse(record, &fits[2 * k].trajectory, rows.clone(), weights),
                candidate: weighted_sse(record, &fits[2 * k + 1].trajectory, rows, weights),
            }
        })
        .collect();
    Ok(CrossValidation {
        folding: Folding::Blocks,
        folds,
        simulations: fits.iter().map(|f| f.simulations).sum(),
    })
}

/// Leave-one-record-out cross-validation of a joint fit: for each fitted
/// record (segment of `record`), the base and the candidate are fitted on
/// the other records alone, and each predicts the left-out record as a
/// held-out record is predicted: simulated from its first samples, the
/// beam at rest ([`Record::first_angles`]), with the fitted gains and
/// delay (one value for the rig) and, where the offsets are estimated,
/// the least-squares offset of that prediction on the record's own rows
/// (the mean residual, the one quantity taken from it: an offset is one
/// value per record, and nothing of the others tells it). Its initial
/// angles are not fitted on it: a fit of them on the left-out rows would
/// let both models absorb some of their misfit there. Each fold's fits
/// start at the whole records' optimum and run at most `iterations`
/// Levenberg-Marquardt iterations, as in [`cross_validate_blocks`]; the
/// start there knows the left-out record, so the fits need enough
/// iterations to leave it where the other records disagree
/// ([`super::Options::record_fold_iterations`]). A prediction that fails
/// to simulate scores infinity.
pub fn cross_validate_records(
    record: &Record,
    base: &FitSpec,
    candidate: &FitSpec,
    weights: [f64; 2],
    rtol: f64,
    budget: usize,
    iterations: usize,
) -> Result<CrossValidation, DiagnoseError> {
    let records = record.segments.len();
    let training: Vec<Record> = (0..records)
        .map(|k| record.without_segment(k))
        .collect::<Result<_, _>>()?;
    let jobs: Vec<(usize, &FitSpec)> = (0..records)
        .flat_map(|k| [(k, base), (k, candidate)])
        .collect();
    let outcomes: Vec<(f64, usize)> = jobs
        .par_iter()
        .map(|&(k, spec)| {
            let mut s = spec.clone();
            s.initial.angles.remove(k);
            let f = screen(&training[k], &s, weights, rtol, budget, iterations)?;
            let left_out = record.segment(k);
            let sse = predict_sse(&f, &left_out, weights, rtol);
            Ok::<_, DiagnoseError>((sse, f.simulations + 1))
        })
        .collect::<Result<_, _>>()?;
    let folds = (0..records)
        .map(|k| {
            let rows = record.segment_rows(k);
            Fold {
                held_out: record.segments[k].source.clone(),
                start: record.time[rows.start],
                end: record.time[rows.end - 1],
                base: outcomes[2 * k].0,
                candidate: outcomes[2 * k + 1].0,
            }
        })
        .collect();
    Ok(CrossValidation {
        folding: Folding::Records,
        folds,
        simulations: outcomes.iter().map(|o| o.1).sum(),
    })
}

/// The weighted sum of squares of `fit`'s prediction of `record` (one
/// record it was not fitted to), simulated from its first samples at
/// rest with the fit's drive; infinity where the model cannot simulate it.
fn predict_sse(fit: &Fit, record: &Record, weights: [f64; 2], rtol: f64) -> f64 {
    let Ok(plant) = fit.config.plant() else {
        return f64::INFINITY;
    };
    let initial = Initial {
        drive: fit.initial.drive,
        ..record.first_angles(plant.rest_state()[0])
    };
    match simulate(&fit.config, record, &initial, rtol) {
        Ok(tr) => weighted_sse(record, &tr, 0..record.len(), weights),
        Err(_) => f64::INFINITY,
    }
}
