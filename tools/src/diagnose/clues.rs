//! What an unexplained residual looks like: when no effect of
//! the library brings a channel's residual to the noise floor, these
//! measurements point at the kind of dynamic that is missing.
//!
//! - Cross-correlation with each input and each input's rate over lags of
//!   +-1 s: a peak away from lag 0 says the residual follows the input
//!   later than the model does (a delay or a missing lag element).
//! - The residual's spectrum: a narrow peak well above the median density
//!   is an oscillation the model does not reproduce (a resonance it lacks).
//! - Where it concentrates: in time (ten windows), and by operating region
//!   (direction of motion, speed, input level), as RMS per bin.
//! - Correlation with the simulated states (angles, rates, their signs,
//!   rotor speeds): a strong one suggests a missing force law in that state.
//!
//! Each is a measurement with its own threshold; a hint is written only
//! where a measurement passes its threshold, so a white residual gets none.

use super::record::Record;
use super::stats;
use trms::plant::Outputs;

/// A hint is written for an input correlation beyond this many 95 %
/// bands (4: the family-wise band of 200 lags is about 1.9 bands; 4 bands
/// is a correlation no white residual reaches by chance).
pub const CORRELATION_BANDS: f64 = 4.0;
/// A spectral peak counts when its density is at least this many times
/// the median density above [`LOW_FREQUENCY`] (a Welch estimate of white
/// noise with about 40 segments scatters by some 20 % per bin: 10 times
/// is a line, not scatter).
pub const PEAK_PROMINENCE: f64 = 10.0;
/// Frequencies below this are slow drifts, not resonances (0.2 Hz: the
/// beam's slowest modes are above it): the spectral peak is sought above.
pub const LOW_FREQUENCY: f64 = 0.2;
/// A bin of an operating region whose RMS differs from another's by this
/// factor is reported (1.5: beyond what a few hundred rows of noise
/// scatter, some 5 %).
pub const REGION_RATIO: f64 = 1.5;
/// A state correlation of at least this magnitude is reported.
pub const STATE_CORRELATION: f64 = 0.3;

/// The peak of a cross-correlation over lags.
#[derive(Clone, Debug, PartialEq)]
pub struct LagPeak {
    /// What is correlated with the residual, e.g. "Um" or "dUm/dt".
    pub name: String,
    /// The lag of the peak, s (positive: the residual follows it).
    pub lag: f64,
    /// The correlation there.
    pub value: f64,
    /// The 95 % band of one lag, 1.96/sqrt(N).
    pub band: f64,
}

/// RMS of the residual per bin of an operating variable.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    /// The variable, e.g. "pitch rate" or "Um".
    pub variable: String,
    /// (bin label, residual RMS in rad, rows in the bin).
    pub bins: Vec<(String, f64, usize)>,
}

impl Region {
    /// The largest over the smallest RMS of bins with at least 5 % of the rows.
    pub fn ratio(&self) -> f64 {
        let total: usize = self.bins.iter().map(|b| b.2).sum();
        let big: Vec<f64> = self
            .bins
            .iter()
            .filter(|b| b.2 * 20 >= total)
            .map(|b| b.1)
            .collect();
        let (lo, hi) = big
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
        if lo > 0.0 && hi.is_finite() {
            hi / lo
        } else {
            1.0
        }
    }
}

/// The clues of one channel's residual.
#[derive(Clone, Debug, PartialEq)]
pub struct Clues {
    /// "pitch" or "yaw".
    pub channel: &'static str,
    /// Cross-correlation peaks with Um, Ut, dUm/dt, dUt/dt.
    pub inputs: Vec<LagPeak>,
    /// The spectral peak above [`LOW_FREQUENCY`]: (Hz, its density over
    /// the median density).
    pub spectral_peak: (f64, f64),
    /// The share of the residual's energy in its worst tenth of the
    /// record, and that window (s, s).
    pub time_concentration: (f64, f64, f64),
    /// RMS by operating region.
    pub regions: Vec<Region>,
    /// Correlation with each simulated state: (state, r).
    pub states: Vec<(String, f64)>,
    /// The hints, one sentence each, strongest evidence first.
    pub hints: Vec<String>,
}

fn derivative(u: &[f64], dt: f64) -> Vec<f64> {
    let n = u.len();
    (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            (u[b] - u[a]) / ((b - a).max(1) as f64 * dt)
        })
        .collect()
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    stats::cross_correlation(a, b, 0)[0]
}

/// Bins of `x` into terciles (or by sign, with `by_sign`) with the RMS of
/// `e` in each.
fn region(variable: &str, x: &[f64], e: &[f64], by_sign: bool, labels: [&str; 3]) -> Region {
    let n = x.len();
    let edges = if by_sign {
        (0.0, 0.0)
    } else {
        let mut s = x.to_vec();
        s.sort_by(f64::total_cmp);
        (s[n / 3], s[2 * n / 3])
    };
    let bin = |v: f64| {
        if by_sign {
            usize::from(v >= 0.0) * 2
        } else if v < edges.0 {
            0
        } else if v < edges.1 {
            1
        } else {
            2
        }
    };
    let mut sums = [0.0; 3];
    let mut counts = [0usize; 3];
    for k in 0..n {
        let b = bin(x[k]);
        sums[b] += e[k] * e[k];
        counts[b] += 1;
    }
    Region {
        variable: variable.to_string(),
        bins: (0..3)
            .filter(|&b| counts[b] > 0)
            .map(|b| {
                (
                    labels[b].to_string(),
                    (sums[b] / counts[b] as f64).sqrt(),
                    counts[b],
                )
            })
            .collect(),
    }
}

/// The clues of channel `c` (0 pitch, 1 yaw) with residual `e`, the
/// record and the calibrated model's simulated outputs at every row.
pub fn clues(record: &Record, outputs: &[Outputs], c: usize, e: &[f64]) -> Clues {
    let n = record.len();
    let dt = record.duration() / (n - 1) as f64;
    let max_lag = ((1.0 / dt).round() as usize).clamp(1, n / 4);
    let band = stats::band95(n);
    let dum = derivative(&record.um, dt);
    let dut = derivative(&record.ut, dt);
    let inputs: Vec<LagPeak> = [
        ("Um", &record.um),
        ("Ut", &record.ut),
        ("dUm/dt", &dum),
        ("dUt/dt", &dut),
    ]
    .iter()
    .map(|(name, u)| {
        let phi = stats::cross_correlation(u, e, max_lag);
        let (i, v) = phi
            .iter()
            .copied()
            .enumerate()
            .fold((max_lag, 0.0f64), |a, (i, v)| {
                if v.abs() > a.1.abs() {
                    (i, v)
                } else {
                    a
                }
            });
        LagPeak {
            name: name.to_string(),
            lag: (i as f64 - max_lag as f64) * dt,
            value: v,
            band,
        }
    })
    .collect();
    let psd = stats::welch_psd(e, dt, 512);
    let above: Vec<(f64, f64)> = psd
        .iter()
        .copied()
        .filter(|p| p.0 >= LOW_FREQUENCY)
        .collect();
    let median = stats::median(&above.iter().map(|p| p.1).collect::<Vec<_>>());
    let peak = above
        .iter()
        .copied()
        .fold((0.0, 0.0f64), |a, p| if p.1 > a.1 { p } else { a });
    let spectral_peak = (peak.0, if median > 0.0 { peak.1 / median } else { 0.0 });
    let energy: f64 = e.iter().map(|v| v * v).sum();
    let time_concentration = (0..10)
        .map(|w| {
            let (a, b) = (w * n / 10, ((w + 1) * n / 10).max(w * n / 10 + 1).min(n));
            let s: f64 = e[a..b].iter().map(|v| v * v).sum();
            (
                s / energy.max(f64::MIN_POSITIVE),
                record.time[a],
                record.time[b - 1],
            )
        })
        .fold((0.0, 0.0, 0.0), |a, w| if w.0 > a.0 { w } else { a });
    let get = |f: fn(&Outputs) -> f64| outputs.iter().map(f).collect::<Vec<f64>>();
    let (pitch, yaw) = (get(|o| o.pitch), get(|o| o.yaw));
    let (dpitch, dyaw) = (get(|o| o.pitch_rate), get(|o| o.yaw_rate));
    let (wm, wt) = (get(|o| o.omega_main), get(|o| o.omega_tail));
    let rate = if c == 0 { &dpitch } else { &dyaw };
    let channel = ["pitch", "yaw"][c];
    let speed: Vec<f64> = rate.iter().map(|v| v.abs()).collect();
    let regions = vec![
        region(
            &format!("direction of {channel} motion"),
            rate,
            e,
            true,
            ["decreasing", "", "increasing"],
        ),
        region(
            &format!("{channel} speed |rate|"),
            &speed,
            e,
            false,
            ["slowest third", "middle third", "fastest third"],
        ),
        region(
            "Um",
            &record.um,
            e,
            false,
            ["lowest third", "middle third", "highest third"],
        ),
        region(
            "Ut",
            &record.ut,
            e,
            false,
            ["lowest third", "middle third", "highest third"],
        ),
    ];
    let sign = |v: &[f64]| v.iter().map(|x| x.signum()).collect::<Vec<f64>>();
    let states: Vec<(String, f64)> = [
        ("pitch", pitch.clone()),
        ("yaw", yaw.clone()),
        ("pitch rate", dpitch.clone()),
        ("yaw rate", dyaw.clone()),
        ("sign of the pitch rate", sign(&dpitch)),
        ("sign of the yaw rate", sign(&dyaw)),
        ("main rotor speed", wm),
        ("tail rotor speed", wt),
    ]
    .into_iter()
    .map(|(name, x)| (name.to_string(), correlation(&x, e)))
    .collect();
    let mut hints: Vec<(f64, String)> = Vec::new();
    if spectral_peak.1 >= PEAK_PROMINENCE {
        hints.push((
            spectral_peak.1,
            format!(
                "a narrow peak in the residual's spectrum at {:.2} Hz, {:.0} times its median \
                 density: an oscillation the model does not reproduce (a resonance it lacks)",
                spectral_peak.0, spectral_peak.1
            ),
        ));
    }
    for p in &inputs {
        let bands = p.value.abs() / band;
        if bands >= CORRELATION_BANDS && p.lag.abs() > 1.5 * dt {
            hints.push((
                bands,
                format!(
                    "the residual follows {} by {:.2} s (correlation {:.2}, {:.0} times the 95 % \
                     band): the rig responds {} than the model (a delay or a missing lag \
                     element)",
                    p.name,
                    p.lag,
                    p.value,
                    bands,
                    if p.lag > 0.0 { "later" } else { "earlier" }
                ),
            ));
        }
    }
    for (name, r) in &states {
        if r.abs() >= STATE_CORRELATION {
            hints.push((
                r.abs() / band,
                format!(
                    "it correlates with the {name} (r = {r:.2}): a force law in the {name} \
                     that the model lacks or misstates"
                ),
            ));
        }
    }
    for reg in &regions {
        let ratio = reg.ratio();
        if ratio >= REGION_RATIO {
            let (lo, hi) = reg
                .bins
                .iter()
                .fold((&reg.bins[0], &reg.bins[0]), |(l, h), b| {
                    (if b.1 < l.1 { b } else { l }, if b.1 > h.1 { b } else { h })
                });
            hints.push((
                ratio,
                format!(
                    "it is {ratio:.1} times larger where the {} is in its {} (RMS {:.2e} rad) \
                     than in its {} ({:.2e} rad)",
                    reg.variable, hi.0, hi.1, lo.0, lo.1
                ),
            ));
        }
    }
    if time_concentration.0 >= 0.3 {
        hints.push((
            time_concentration.0 * 10.0,
            format!(
                "{:.0} % of its energy lies in {:.1}-{:.1} s, a tenth of the record",
                100.0 * time_concentration.0,
                time_concentration.1,
                time_concentration.2
            ),
        ));
    }
    hints.sort_by(|a, b| b.0.total_cmp(&a.0));
    Clues {
        channel,
        inputs,
        spectral_peak,
        time_concentration,
        regions,
        states,
        hints: hints.into_iter().map(|h| h.1).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::synthetic::Rng;

    fn record(n: usize, um: &dyn Fn(usize) -> f64) -> Record {
        Record::from_rows((0..n).map(|k| [k as f64 * 0.01, um(k), 0.0, 0.0, 0.0])).unwrap()
    }

    fn outputs(n: usize) -> Vec<Outputs> {
        let p = trms::config::Config::default().plant().unwrap();
        let x = p.rest_state();
        let o = p.outputs(&x, &trms::plant::Inputs::default());
        vec![o; n]
    }

    #[test]
    fn white_noise_gets_no_hint() {
        let n = 6000;
        let mut rng = Rng(3);
        let e: Vec<f64> = (0..n).map(|_| 2e-3 * rng.gaussian()).collect();
        let mut r2 = Rng(4);
        let prbs: Vec<f64> = (0..n).map(|_| r2.uniform()).collect();
        let r = record(n, &|k| if prbs[k / 30 * 30] < 0.5 { 1.0 } else { 1.3 });
        let c = clues(&r, &outputs(n), 0, &e);
        assert!(c.hints.is_empty(), "{:?}", c.hints);
    }

    #[test]
    fn a_resonance_and_a_delayed_input_are_pointed_at() {
        let n = 6000;
        let mut rng = Rng(5);
        // A 3 Hz line in noise.
        let e: Vec<f64> = (0..n)
            .map(|k| {
                2e-3 * rng.gaussian()
                    + 3e-3 * (2.0 * std::f64::consts::PI * 3.0 * k as f64 * 0.01).sin()
            })
            .collect();
        let r = record(n, &|_| 0.0);
        let c = clues(&r, &outputs(n), 0, &e);
        assert!(
            (c.spectral_peak.0 - 3.0).abs() < 0.2,
            "{:?}",
            c.spectral_peak
        );
        assert!(c.hints[0].contains("resonance"), "{:?}", c.hints);
        // A residual that is the input 0.25 s later (plus noise).
        let mut r2 = Rng(6);
        let u: Vec<f64> = (0..n).map(|_| r2.gaussian()).collect();
        let r = record(n, &|k| u[k]);
        let e: Vec<f64> = (0..n)
            .map(|k| 2e-3 * rng.gaussian() + if k >= 25 { 1e-3 * u[k - 25] } else { 0.0 })
            .collect();
        let c = clues(&r, &outputs(n), 0, &e);
        let um = &c.inputs[0];
        assert!((um.lag - 0.25).abs() < 1e-9, "{um:?}");
        assert!(
            c.hints.iter().any(|h| h.contains("follows Um by 0.25 s")),
            "{:?}",
            c.hints
        );
    }
}
