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
use super::record::Record;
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

/// Blocks of the cross-validation over time: 3 contiguous thirds, each
/// held out once (long enough to contain steps of every kind of the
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

/// The outcome of the blocked cross-validation of a candidate against
/// its base: per fold, the held-out weighted sums of squares of the base
/// and of the candidate, each fitted on the other folds.
#[derive(Clone, Debug, PartialEq)]
pub struct CrossValidation {
    /// (start time, end time, base, candidate) per held-out block, s, s,
    /// weighted rad^2.
    pub folds: Vec<(f64, f64, f64, f64)>,
    /// Simulations the fits ran.
    pub simulations: usize,
}

impl CrossValidation {
    /// Whether the candidate predicts the held-out blocks better than the
    /// base in sum (a fold without the element's excitation may go either
    /// way by a little; an element that only fits noise or takes up
    /// another fault loses in sum).
    pub fn passes(&self) -> bool {
        let (b, c) = self
            .folds
            .iter()
            .fold((0.0, 0.0), |(b, c), f| (b + f.2, c + f.3));
        c < b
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

/// Weighted sum of squares of `f` over `rows`.
fn held_out_sse(record: &Record, f: &Fit, rows: std::ops::Range<usize>, w: [f64; 2]) -> f64 {
    (0..2)
        .map(|c| record.sse(c, f.trajectory.channel(c), rows.clone()) * w[c] * w[c])
        .sum()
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
pub fn cross_validate(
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
            (
                record.time[rows.start],
                record.time[rows.end - 1],
                held_out_sse(record, &fits[2 * k], rows.clone(), weights),
                held_out_sse(record, &fits[2 * k + 1], rows, weights),
            )
        })
        .collect();
    Ok(CrossValidation {
        folds,
        simulations: fits.iter().map(|f| f.simulations).sum(),
    })
}
