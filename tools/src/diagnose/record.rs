//! The measured record: `time,Um,Ut,pitch,yaw` rows (s, V, V, rad, rad),
//! one record or several of one rig joined into segments, and the
//! simulation of a model against it (inputs held from each row's time to
//! the next row's, as the rig's data logger applied them; each segment
//! from its own initial state, the segments in parallel).
//!
//! A missing angle (NaN: an empty cell or `nan` in the file) is simulated
//! through but neither fitted nor scored: [`Record::residual`] leaves it
//! NaN, and every sum over residuals skips it.

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

use crate::experiment::read_columns_with_missing;
use trms::config::Config;
use trms::plant::Outputs;
use trms::simulation::Simulation;

use super::stats;
use super::DiagnoseError;

/// One record of a joined [`Record`]: its first row, where it came from,
/// and the time added to its rows to keep the joined time increasing.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// Its first row in the joined record.
    pub start: usize,
    /// Where the record came from (its file; empty if made in memory).
    pub source: String,
    /// Added to the record's own times, s (0 for the first segment).
    pub time_shift: f64,
}

/// How the record's command columns drive the motors, where the record
/// leaves it to estimate: a factor on each command (on top of the gain
/// the conversion applied) and an input delay. One value for the rig,
/// shared by every segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drive {
    /// Factors on Um and Ut (1: the commands as converted).
    pub gain: [f64; 2],
    /// Time from a command's row to the motors, s (>= 0; a fraction of a
    /// row moves the switching time between rows).
    pub delay: f64,
}

impl Default for Drive {
    /// The commands as converted, no delay.
    fn default() -> Self {
        Drive {
            gain: [1.0; 2],
            delay: 0.0,
        }
    }
}

/// The quantities a simulation of a record starts from: the initial
/// angles (pitch, yaw) of every segment, rad (the beam at rest there when
/// the segment starts), and the [`Drive`] of the commands.
#[derive(Clone, Debug, PartialEq)]
pub struct Initial {
    /// Pitch and yaw at each segment's first row, rad.
    pub angles: Vec<(f64, f64)>,
    /// The commands' factors and delay.
    pub drive: Drive,
}

impl Initial {
    /// `angles` with the commands as converted.
    pub fn at(angles: Vec<(f64, f64)>) -> Initial {
        Initial {
            angles,
            drive: Drive::default(),
        }
    }
}

/// The [`Drive`] quantities a record leaves to estimate: the Um factor,
/// the Ut factor, the delay.
pub const DRIVE_TERMS: [&str; 3] = ["Um_gain", "Ut_gain", "delay"];

/// A measured record, one entry per row, time strictly increasing: one
/// record of a rig, or several joined ([`Record::join`]), each a
/// [`Segment`] simulated from its own initial state.
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    /// Sample times, s (a later segment's shifted past the earlier ones).
    pub time: Vec<f64>,
    /// Main motor command Um, V, held from this row to the next.
    pub um: Vec<f64>,
    /// Tail motor command Ut, V, held from this row to the next.
    pub ut: Vec<f64>,
    /// Measured pitch, rad (NaN: not measured at that row).
    pub pitch: Vec<f64>,
    /// Measured yaw, rad (NaN: not measured at that row).
    pub yaw: Vec<f64>,
    /// The encoder step of pitch and yaw, rad: given, or detected from
    /// the record ([`stats::quantization_step`]); 0 where the channel
    /// shows no quantization.
    pub resolution: [f64; 2],
    /// Whether the offset of pitch and yaw is estimated: then every
    /// simulation of a segment is shifted by the mean residual of the
    /// channel there (the least-squares offset for that trajectory, so a
    /// fit optimizes the offset with the parameters at no cost; see
    /// [`Trajectory::shift`]).
    pub free_offset: [bool; 2],
    /// The records joined here, in row order (one for a single record).
    pub segments: Vec<Segment>,
    /// Which of the [`Drive`] quantities ([`DRIVE_TERMS`]: the Um and Ut
    /// factors, the delay) every fit estimates with the parameters.
    pub free_drive: [bool; 3],
}

/// The smallest record the diagnosis accepts: correlation tests over
/// +-20 lags and a noise-floor estimate need far more, but fewer rows
/// than this cannot even be fitted.
pub const MIN_ROWS: usize = 50;

/// The record columns, in the order of a row.
pub const COLUMNS: [&str; 5] = ["time", "Um", "Ut", "pitch", "yaw"];

impl Record {
    /// Reads a record from CSV (header row naming `time,Um,Ut,pitch,yaw`,
    /// other columns ignored; an empty or `nan` angle cell is a missing
    /// angle). Every error names the file, the line and the problem (see
    /// [`read_columns_with_missing`]).
    pub fn load(path: &Path) -> Result<Record, DiagnoseError> {
        let rows = read_columns_with_missing(path, &COLUMNS, &COLUMNS[3..])?;
        let mut r = Record::from_rows(rows.iter().map(|r| [r[0], r[1], r[2], r[3], r[4]]))?;
        r.segments[0].source = path.display().to_string();
        Ok(r)
    }

    /// A record from rows `[time, Um, Ut, pitch, yaw]`, checked like a
    /// file: time and commands finite, an angle finite or NaN (missing).
    pub fn from_rows(rows: impl IntoIterator<Item = [f64; 5]>) -> Result<Record, DiagnoseError> {
        let mut r = Record {
            time: Vec::new(),
            um: Vec::new(),
            ut: Vec::new(),
            pitch: Vec::new(),
            yaw: Vec::new(),
            resolution: [0.0; 2],
            free_offset: [false; 2],
            segments: vec![Segment {
                start: 0,
                source: String::new(),
                time_shift: 0.0,
            }],
            free_drive: [false; 3],
        };
        for (k, row) in rows.into_iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let missing_angle = j >= 3 && v.is_nan();
                if !v.is_finite() && !missing_angle {
                    return Err(DiagnoseError::Record(format!(
                        "row {k}: {} = {v} is not finite{}",
                        COLUMNS[j],
                        if j < 3 {
                            " (time and commands must be given at every row)"
                        } else {
                            ""
                        }
                    )));
                }
            }
            if r.time.last().is_some_and(|&t| row[0] <= t) {
                return Err(DiagnoseError::Record(format!(
                    "row {k}: time {} does not increase",
                    row[0]
                )));
            }
            r.time.push(row[0]);
            r.um.push(row[1]);
            r.ut.push(row[2]);
            r.pitch.push(row[3]);
            r.yaw.push(row[4]);
        }
        if r.len() < MIN_ROWS {
            return Err(DiagnoseError::Record(format!(
                "{} rows: a diagnosis needs at least {MIN_ROWS}",
                r.len()
            )));
        }
        if r.observed(0) + r.observed(1) == 0 {
            return Err(DiagnoseError::Record(
                "no angle is measured at any row: nothing to fit".into(),
            ));
        }
        r.resolution = [0, 1].map(|c| stats::quantization_step(r.channel(c)));
        Ok(r)
    }

    /// The record with `source` as the name of its (only) segment.
    pub fn named(mut self, source: &str) -> Record {
        if let [segment] = self.segments.as_mut_slice() {
            segment.source = source.to_string();
        }
        self
    }

    /// Several records of one rig as one, each a [`Segment`]: the rows in
    /// order, each later record's times shifted to start one of its mean
    /// intervals after the previous record's end (the dynamics do not
    /// depend on the time itself, and every segment restarts its
    /// simulation). The encoder step of a channel is the smallest any
    /// record shows (a record that barely moves may not show it); the
    /// offsets are free where any record's is.
    pub fn join(records: Vec<Record>) -> Result<Record, DiagnoseError> {
        let mut records = records.into_iter();
        let mut joined = records
            .next()
            .ok_or_else(|| DiagnoseError::Record("no record to fit".into()))?;
        for r in records {
            let n = r.len();
            let dt = r.duration() / (n - 1) as f64;
            let last = joined.time[joined.len() - 1];
            let shift = last + dt - r.time[0];
            let start = joined.len();
            for s in &r.segments {
                joined.segments.push(Segment {
                    start: start + s.start,
                    source: s.source.clone(),
                    time_shift: s.time_shift + shift,
                });
            }
            joined.time.extend(r.time.iter().map(|t| t + shift));
            joined.um.extend(&r.um);
            joined.ut.extend(&r.ut);
            joined.pitch.extend(&r.pitch);
            joined.yaw.extend(&r.yaw);
            for c in 0..2 {
                let (a, b) = (joined.resolution[c], r.resolution[c]);
                joined.resolution[c] = match (a > 0.0, b > 0.0) {
                    (true, true) => a.min(b),
                    (false, _) => b,
                    (true, false) => a,
                };
                joined.free_offset[c] |= r.free_offset[c];
            }
            for j in 0..3 {
                joined.free_drive[j] |= r.free_drive[j];
            }
        }
        Ok(joined)
    }

    /// The rows of segment `i`.
    pub fn segment_rows(&self, i: usize) -> std::ops::Range<usize> {
        let end = self.segments.get(i + 1).map_or(self.len(), |s| s.start);
        self.segments[i].start..end
    }

    /// Segment `i` as a record of its own (its own times, its source).
    pub fn segment(&self, i: usize) -> Record {
        let rows = self.segment_rows(i);
        let shift = self.segments[i].time_shift;
        Record {
            time: self.time[rows.clone()].iter().map(|t| t - shift).collect(),
            um: self.um[rows.clone()].to_vec(),
            ut: self.ut[rows.clone()].to_vec(),
            pitch: self.pitch[rows.clone()].to_vec(),
            yaw: self.yaw[rows].to_vec(),
            resolution: self.resolution,
            free_offset: self.free_offset,
            segments: vec![Segment {
                start: 0,
                source: self.segments[i].source.clone(),
                time_shift: 0.0,
            }],
            free_drive: self.free_drive,
        }
    }

    /// The record with segment `k` left out: the others joined as
    /// [`Record::join`] joins records (the leave-one-record-out fits of
    /// the cross-validation).
    pub fn without_segment(&self, k: usize) -> Result<Record, DiagnoseError> {
        Record::join(
            (0..self.segments.len())
                .filter(|&i| i != k)
                .map(|i| self.segment(i))
                .collect(),
        )
    }

    /// The first measured angles of every segment, the beam at rest there
    /// (the start of every fit's initial angles): a channel not measured
    /// at the segment's first row takes its first measured value, one
    /// never measured `rest_pitch` (pitch) or 0 (yaw).
    pub fn first_angles(&self, rest_pitch: f64) -> Initial {
        Initial::at(self.first_angle_pairs(rest_pitch))
    }

    /// The angles of [`Record::first_angles`].
    fn first_angle_pairs(&self, rest_pitch: f64) -> Vec<(f64, f64)> {
        (0..self.segments.len())
            .map(|i| {
                let rows = self.segment_rows(i);
                let first = |c: usize, default: f64| {
                    self.channel(c)[rows.clone()]
                        .iter()
                        .copied()
                        .find(|v| !v.is_nan())
                        .unwrap_or(default)
                };
                (first(0, rest_pitch), first(1, 0.0))
            })
            .collect()
    }

    /// The noise floor of channel `c` (0 pitch, 1 yaw), rad: the
    /// model-free estimate pooled over the segments (mean square weighted
    /// by their rows; second differences never across a segment's start
    /// or a missing angle), at least the rounding error of its encoder
    /// step ([`stats::quantized_noise_floor`]).
    pub fn noise_floor(&self, c: usize) -> f64 {
        let (mut ms, mut rows) = (0.0, 0usize);
        for i in 0..self.segments.len() {
            let y = &self.channel(c)[self.segment_rows(i)];
            let n = y.iter().filter(|v| !v.is_nan()).count();
            ms += stats::noise_floor(y).powi(2) * n as f64;
            rows += n;
        }
        let pooled = (ms / rows.max(1) as f64).sqrt();
        pooled.max(self.resolution[c] / 12f64.sqrt())
    }

    /// Rows at which channel `c` is measured.
    pub fn observed(&self, c: usize) -> usize {
        self.channel(c).iter().filter(|v| !v.is_nan()).count()
    }

    /// Measured minus simulated angle of channel `c` at every row (NaN
    /// where the angle is not measured).
    pub fn residual(&self, c: usize, simulated: &[f64]) -> Vec<f64> {
        self.channel(c)
            .iter()
            .zip(simulated)
            .map(|(m, s)| m - s)
            .collect()
    }

    /// The sum of squared residuals of channel `c` over `rows` (missing
    /// angles skipped), rad^2.
    pub fn sse(&self, c: usize, simulated: &[f64], rows: std::ops::Range<usize>) -> f64 {
        let m = self.channel(c);
        rows.filter(|&k| !m[k].is_nan())
            .map(|k| (m[k] - simulated[k]).powi(2))
            .sum()
    }

    /// Root mean square of channel `c`'s residual over the measured rows
    /// of segment `i`, rad (NaN where none is measured: there is no RMSE
    /// of an angle the record does not log).
    pub fn segment_rmse(&self, c: usize, simulated: &[f64], i: usize) -> f64 {
        let rows = self.segment_rows(i);
        let m = self.channel(c);
        let n = rows.clone().filter(|&k| !m[k].is_nan()).count();
        if n == 0 {
            return f64::NAN;
        }
        (self.sse(c, simulated, rows) / n as f64).sqrt()
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Whether the record has no rows (never true for a checked record).
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Duration, s (of the joined rows).
    pub fn duration(&self) -> f64 {
        self.time[self.len() - 1] - self.time[0]
    }

    /// The measured channel `c` (0 pitch, 1 yaw).
    pub fn channel(&self, c: usize) -> &[f64] {
        if c == 0 {
            &self.pitch
        } else {
            &self.yaw
        }
    }
}

/// Simulated pitch and yaw at the record's times.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// Pitch, rad, one per row.
    pub pitch: Vec<f64>,
    /// Yaw, rad, one per row.
    pub yaw: Vec<f64>,
    /// Per segment, the constant added to pitch and yaw where the
    /// record's offset is estimated ([`Record::free_offset`]; 0
    /// elsewhere), rad: the segment's offset is the one its conversion
    /// applied minus this.
    pub shift: Vec<[f64; 2]>,
}

impl Trajectory {
    /// The simulated channel `c` (0 pitch, 1 yaw).
    pub fn channel(&self, c: usize) -> &[f64] {
        if c == 0 {
            &self.pitch
        } else {
            &self.yaw
        }
    }
}

/// Simulates `config` with the record's inputs, each segment from the
/// beam at rest at its angles of `initial` (pitch, yaw) at the segment's
/// first row, and returns the angles at every row. The outputs are needed
/// at every row; where the inputs are held from row to row the integrator
/// steps past the rows and interpolates (see [`Simulation::step`]); after
/// an input jump the exponential split takes the steps to the next rows.
/// Refused with [`DiagnoseError::TooCostly`] beyond the record's
/// [`step_bound`].
pub fn simulate(
    config: &Config,
    record: &Record,
    initial: &Initial,
    rtol: f64,
) -> Result<Trajectory, DiagnoseError> {
    simulate_within(config, record, initial, rtol, step_bound(record)).map(|(tr, _)| tr)
}

/// The simulation of [`simulate`], refused with
/// [`DiagnoseError::TooCostly`] once its integrator has taken more than
/// `max_steps` step attempts (accepted and rejected, summed over the
/// segments); returned with the attempts it took. The segments run in
/// parallel. The fits bound their trials so: a parameter set whose
/// simulation costs many times the start's (a dry friction pushed into
/// stick-slip chatter took 670 000 steps for a 40 s record, 300 times a
/// normal simulation) is refused as a failed trial instead of stalling
/// the diagnosis.
pub fn simulate_within(
    config: &Config,
    record: &Record,
    initial: &Initial,
    rtol: f64,
    max_steps: u64,
) -> Result<(Trajectory, u64), DiagnoseError> {
    SIMULATIONS.fetch_add(1, Ordering::Relaxed);
    let spent = AtomicU64::new(0);
    let segments = record.segments.len();
    let run_one = |i: usize| {
        let start = (initial.angles[i], initial.drive);
        simulate_segment(config, record, i, start, rtol, max_steps, &spent)
    };
    let parts: Vec<SegmentTrajectory> = if segments == 1 {
        vec![run_one(0)?]
    } else {
        (0..segments)
            .into_par_iter()
            .map(run_one)
            .collect::<Result<_, _>>()?
    };
    let n = record.len();
    let mut out = Trajectory {
        pitch: Vec::with_capacity(n),
        yaw: Vec::with_capacity(n),
        shift: Vec::with_capacity(segments),
    };
    for p in parts {
        out.pitch.extend(p.pitch);
        out.yaw.extend(p.yaw);
        out.shift.push(p.shift);
    }
    Ok((out, spent.load(Ordering::Relaxed)))
}

/// The simulated angles of one segment (its rows only) and its offset
/// shift ([`Trajectory::shift`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentTrajectory {
    /// Pitch, rad, one per row of the segment.
    pub pitch: Vec<f64>,
    /// Yaw, rad, one per row of the segment.
    pub yaw: Vec<f64>,
    /// The shift of an estimated offset, pitch and yaw, rad.
    pub shift: [f64; 2],
}

/// Simulates segment `i` of `record` from `initial` (its angles, and the
/// drive of the commands), its step attempts
/// added to `spent` (shared by the segments of one simulation), refused
/// once `spent` exceeds `max_steps`. Counted as no simulation of its own
/// (see [`simulation_count`]): a fit's Jacobian column of a segment's
/// initial angle runs only that segment.
pub fn simulate_segment(
    config: &Config,
    record: &Record,
    i: usize,
    initial: ((f64, f64), Drive),
    rtol: f64,
    max_steps: u64,
    spent: &AtomicU64,
) -> Result<SegmentTrajectory, DiagnoseError> {
    let rows = record.segment_rows(i);
    let mut out = SegmentTrajectory {
        pitch: Vec::with_capacity(rows.len()),
        yaw: Vec::with_capacity(rows.len()),
        shift: [0.0; 2],
    };
    run(
        config,
        record,
        rows.clone(),
        initial,
        rtol,
        max_steps,
        spent,
        |o| {
            out.pitch.push(o.pitch);
            out.yaw.push(o.yaw);
        },
    )?;
    for c in (0..2).filter(|&c| record.free_offset[c]) {
        let m = &record.channel(c)[rows.clone()];
        let s = if c == 0 { &mut out.pitch } else { &mut out.yaw };
        let (sum, count) = m
            .iter()
            .zip(s.iter())
            .filter(|(a, _)| !a.is_nan())
            .fold((0.0, 0usize), |(sum, n), (a, b)| (sum + a - b, n + 1));
        let d = if count > 0 { sum / count as f64 } else { 0.0 };
        s.iter_mut().for_each(|v| *v += d);
        out.shift[c] = d;
    }
    Ok(out)
}

/// The plant's outputs (angles, rates, rotor speeds, currents, thrusts)
/// at every row of `record`, simulated as in [`simulate`]: for the clues
/// of an unexplained residual, which compare it with the states.
pub fn simulate_outputs(
    config: &Config,
    record: &Record,
    initial: &Initial,
    rtol: f64,
) -> Result<Vec<Outputs>, DiagnoseError> {
    let mut out = Vec::with_capacity(record.len());
    let spent = AtomicU64::new(0);
    for (i, &x0) in initial
        .angles
        .iter()
        .enumerate()
        .take(record.segments.len())
    {
        let rows = record.segment_rows(i);
        let start = (x0, initial.drive);
        run(
            config,
            record,
            rows,
            start,
            rtol,
            step_bound(record),
            &spent,
            |o| out.push(o),
        )?;
    }
    Ok(out)
}

/// The simulation of `rows` of `record` from rest at the angles of
/// `initial`, the commands driven by its [`Drive`] (each times its
/// factor, switched `delay` after its row: the first command holds until
/// then, as a rig that rested before the record started), handing the
/// outputs at every row to `take`; its step attempts are added to
/// `spent`, and it is refused once `spent` exceeds `max_steps`.
#[allow(clippy::too_many_arguments)]
fn run(
    config: &Config,
    record: &Record,
    rows: std::ops::Range<usize>,
    initial: ((f64, f64), Drive),
    rtol: f64,
    max_steps: u64,
    spent: &AtomicU64,
    mut take: impl FnMut(Outputs),
) -> Result<(), DiagnoseError> {
    let ((pitch, yaw), drive) = initial;
    let plant = config.plant()?;
    let x0 = plant.state_at_rest(pitch, yaw);
    let t0 = record.time[rows.start];
    let mut sim = Simulation::new(plant, x0, t0, rtol)?;
    let attempts = |sim: &Simulation| {
        let s = sim.statistics();
        s.steps + s.rejected
    };
    let command = |j: usize| (drive.gain[0] * record.um[j], drive.gain[1] * record.ut[j]);
    // |delay|: a fit that steps below 0 sees the mirror image, not a
    // flat misfit it could not leave.
    let delay = drive.delay.abs();
    // Switching times within this of a row's time are taken at the row
    // (a delay of a whole number of rows, up to rounding).
    let slack = 1e-9 * (record.time[rows.end - 1] - t0).max(1e-9);
    let (mut now, mut counted) = (t0, 0);
    let advance = |sim: &mut Simulation, t: f64, now: &mut f64| -> Result<(), DiagnoseError> {
        if t > *now {
            sim.advance_to(t)
                .map_err(|source| DiagnoseError::Simulation { time: *now, source })?;
            *now = t;
        }
        Ok(())
    };
    let (um, ut) = command(rows.start);
    sim.set_inputs(um, ut)?;
    let mut next = rows.start + 1;
    for k in rows.clone() {
        if k > rows.start {
            // Every command whose switching time has come, in order.
            while next < rows.end && record.time[next] + delay <= record.time[k] + slack {
                let at = (record.time[next] + delay).min(record.time[k]);
                advance(&mut sim, at, &mut now)?;
                let (um, ut) = command(next);
                sim.set_inputs(um, ut)?;
                next += 1;
            }
            advance(&mut sim, record.time[k], &mut now)?;
            let steps = attempts(&sim);
            let total = spent.fetch_add(steps - counted, Ordering::Relaxed) + steps - counted;
            counted = steps;
            if total > max_steps {
                return Err(DiagnoseError::TooCostly {
                    time: record.time[k],
                    steps: max_steps,
                });
            }
        }
        take(sim.outputs());
    }
    Ok(())
}

/// Integrator step attempts (accepted and rejected) that any one
/// simulation of a record may take, per row: see [`step_bound`].
pub const STEPS_PER_ROW: u64 = 10;

/// The most integrator step attempts any simulation of `record` may take,
/// fixed by the record before anything runs: [`STEPS_PER_ROW`] per row
/// plus 2000. A normal simulation takes under one per row where the
/// inputs are held for several rows (the integrator steps past rows and
/// interpolates; 0.2 per row on the PRBS-and-steps inputs of the
/// scenarios at 100 Hz, 0.04 at 500 Hz) and a few where a command changes
/// at every row (each change restarts the step size control); a dry
/// friction pushed into stick-slip chatter took 167 per row, and a
/// fit of such trials ran for minutes. With this bound, and the fits'
/// bound of ten times their start's cost on every trial, the cost of
/// every fit is bounded before it starts.
pub fn step_bound(record: &Record) -> u64 {
    STEPS_PER_ROW * record.len() as u64 + 2000
}

/// Simulations run by [`simulate`] in this process (every thread).
static SIMULATIONS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// The number of simulations [`simulate`] has run in this process, for
/// the per-round counts of the diagnosis and the benchmark.
pub fn simulation_count() -> usize {
    SIMULATIONS.load(std::sync::atomic::Ordering::Relaxed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn load(text: &str) -> Result<Record, DiagnoseError> {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(text.as_bytes()).unwrap();
        Record::load(f.path())
    }

    #[test]
    fn a_simulation_beyond_its_step_bound_is_refused() {
        let rows = super::super::synthetic::inputs(10.0, 3);
        let record = Record::from_rows(rows.iter().map(|r| [r.0, r.1, r.2, -0.6, 0.0])).unwrap();
        let config = Config::default();
        let free = simulate(&config, &record, &Initial::at(vec![(-0.6, 0.0)]), 1e-6).unwrap();
        let (bounded, steps) = simulate_within(
            &config,
            &record,
            &Initial::at(vec![(-0.6, 0.0)]),
            1e-6,
            u64::MAX,
        )
        .unwrap();
        assert_eq!(bounded, free);
        assert!(steps > 0);
        // Its own count is within the bound; half of it is not.
        assert!(simulate_within(
            &config,
            &record,
            &Initial::at(vec![(-0.6, 0.0)]),
            1e-6,
            steps
        )
        .is_ok());
        let e = simulate_within(
            &config,
            &record,
            &Initial::at(vec![(-0.6, 0.0)]),
            1e-6,
            steps / 2,
        )
        .unwrap_err();
        assert!(matches!(e, DiagnoseError::TooCostly { .. }), "{e}");
    }

    #[test]
    fn normal_simulations_are_far_within_the_bound_of_the_record() {
        for (rate, rtol) in [(100.0, 1e-6), (500.0, 1e-6), (50.0, 1e-8)] {
            let rows = super::super::synthetic::inputs_at(20.0, 7, rate);
            let record =
                Record::from_rows(rows.iter().map(|r| [r.0, r.1, r.2, -0.6, 0.0])).unwrap();
            let mut config = Config::default();
            let (_, steps) = simulate_within(
                &config,
                &record,
                &Initial::at(vec![(-0.6, 0.0)]),
                rtol,
                u64::MAX,
            )
            .unwrap();
            eprintln!(
                "{rate} Hz rtol {rtol}: {steps} attempts for {} rows",
                record.len()
            );
            assert!(steps * 4 < step_bound(&record), "{steps} at {rate} Hz");
            // Both dry frictions on: still within.
            config
                .effects
                .set(trms::plant::Effect::PitchCoulombFriction, true);
            config
                .effects
                .set(trms::plant::Effect::YawCoulombFriction, true);
            let (_, steps) = simulate_within(
                &config,
                &record,
                &Initial::at(vec![(-0.6, 0.0)]),
                rtol,
                u64::MAX,
            )
            .unwrap();
            eprintln!("  with dry friction: {steps}");
            assert!(steps < step_bound(&record), "{steps} at {rate} Hz");
        }
    }

    #[test]
    fn a_command_changing_at_every_row_is_within_the_bound() {
        // A chirp sampled at 200 Hz: every row is a new input.
        let record = Record::from_rows((0..3000).map(|k| {
            let t = k as f64 / 200.0;
            [
                t,
                1.0 + 0.8 * (t * (0.5 + 0.3 * t)).sin(),
                0.5 * (2.0 * t).cos(),
                -0.6,
                0.0,
            ]
        }))
        .unwrap();
        let (_, steps) = simulate_within(
            &Config::default(),
            &record,
            &Initial::at(vec![(-0.6, 0.0)]),
            1e-6,
            u64::MAX,
        )
        .unwrap();
        eprintln!("chirp: {steps} attempts for {} rows", record.len());
        assert!(steps * 2 < step_bound(&record), "{steps}");
    }

    /// A record of `n` rows at 100 Hz: Um steps from 0 to 1.5 V at row 20.
    fn stepped(n: usize) -> Record {
        Record::from_rows((0..n).map(|k| {
            let um = if k >= 20 { 1.5 } else { 0.0 };
            [k as f64 * 0.01, um, 0.0, -0.6, 0.0]
        }))
        .unwrap()
    }

    #[test]
    fn missing_angles_are_neither_fitted_nor_scored_and_a_missing_command_is_refused() {
        let mut rows: Vec<[f64; 5]> = (0..60)
            .map(|k| [k as f64 * 0.01, 0.0, 0.0, 0.1 * k as f64, 0.0])
            .collect();
        rows[3][3] = f64::NAN;
        rows[7][4] = f64::NAN;
        let r = Record::from_rows(rows.clone()).unwrap();
        assert_eq!((r.observed(0), r.observed(1)), (59, 59));
        // Against a simulated pitch of 0 the squared residuals are
        // (0.1 k)^2 over every k but 3.
        let sse: f64 = (0..60)
            .filter(|&k| k != 3)
            .map(|k| (0.1 * k as f64).powi(2))
            .sum();
        assert!((r.sse(0, &[0.0; 60], 0..60) - sse).abs() < 1e-9);
        assert!((r.segment_rmse(0, &[0.0; 60], 0) - (sse / 59.0).sqrt()).abs() < 1e-12);
        let unlogged = Record::from_rows((0..60).map(|k| [k as f64, 0.0, 0.0, 0.0, f64::NAN]));
        assert!(unlogged.unwrap().segment_rmse(1, &[0.0; 60], 0).is_nan());
        assert!(r.residual(0, &[0.0; 60])[3].is_nan());
        let mut bad = rows;
        bad[9][1] = f64::NAN;
        let e = Record::from_rows(bad).unwrap_err().to_string();
        assert!(e.contains("row 9: Um = NaN is not finite"), "{e}");
        // A file's empty and `nan` angle cells read as missing; an empty
        // command cell names its line.
        let good: String = (2..60)
            .map(|k| format!("{},0,0,-0.6,0\n", k as f64 * 0.01))
            .collect();
        let r = load(&format!(
            "time,Um,Ut,pitch,yaw\n0,0,0,,0\n0.01,0,0,-0.6,NaN\n{good}"
        ))
        .unwrap();
        assert!(r.pitch[0].is_nan() && r.yaw[1].is_nan() && r.pitch[1] == -0.6);
        let e = load(&format!("time,Um,Ut,pitch,yaw\n0,,0,-0.6,0\n{good}"))
            .unwrap_err()
            .to_string();
        assert!(e.contains(":2: Um = '' is not a number"), "{e}");
    }

    #[test]
    fn joined_records_keep_their_rows_and_restart_from_their_own_state() {
        let (a, b) = (stepped(80).named("a"), stepped(60).named("b"));
        let joined = Record::join(vec![a.clone(), b.clone()]).unwrap();
        assert_eq!(joined.len(), 140);
        assert!(joined.time.windows(2).all(|w| w[1] > w[0]));
        assert_eq!(joined.segment_rows(1), 80..140);
        assert_eq!(joined.segment(0), a);
        // The second comes back up to the rounding of its time shift.
        let back = joined.segment(1);
        assert!(back
            .time
            .iter()
            .zip(&b.time)
            .all(|(x, y)| (x - y).abs() < 1e-12));
        assert_eq!(
            (back.um, back.pitch, back.segments),
            (b.um.clone(), b.pitch.clone(), b.segments.clone())
        );
        // Each segment simulates as its own record from its own angles.
        let config = Config::default();
        let start = Initial::at(vec![(-0.6, 0.0), (-0.5, 0.1)]);
        let both = simulate(&config, &joined, &start, 1e-8).unwrap();
        let alone = simulate(&config, &b, &Initial::at(vec![(-0.5, 0.1)]), 1e-8).unwrap();
        for k in 0..60 {
            assert!((both.pitch[80 + k] - alone.pitch[k]).abs() < 1e-9);
            assert!((both.yaw[80 + k] - alone.yaw[k]).abs() < 1e-9);
        }
    }

    #[test]
    fn a_delay_of_one_row_equals_the_commands_shifted_by_a_row() {
        let record = stepped(200);
        let shifted = Record::from_rows((0..200).map(|k| {
            let um = if k >= 21 { 1.5 } else { 0.0 };
            [k as f64 * 0.01, um, 0.0, -0.6, 0.0]
        }))
        .unwrap();
        let config = Config::default();
        let mut delayed = Initial::at(vec![(-0.6, 0.0)]);
        delayed.drive.delay = 0.01;
        let a = simulate(&config, &record, &delayed, 1e-9).unwrap();
        let b = simulate(&config, &shifted, &Initial::at(vec![(-0.6, 0.0)]), 1e-9).unwrap();
        let gap = (0..200).fold(0.0f64, |m, k| m.max((a.pitch[k] - b.pitch[k]).abs()));
        assert!(gap < 1e-7, "{gap}");
        // Half a row lies between no delay and one row.
        delayed.drive.delay = 0.005;
        let half = simulate(&config, &record, &delayed, 1e-9).unwrap();
        let none = simulate(&config, &record, &Initial::at(vec![(-0.6, 0.0)]), 1e-9).unwrap();
        for k in [40, 80, 150] {
            let (lo, hi) = (b.pitch[k].min(none.pitch[k]), b.pitch[k].max(none.pitch[k]));
            assert!(hi - lo > 1e-7, "{k}: {lo} {hi}");
            assert!(
                half.pitch[k] > lo && half.pitch[k] < hi,
                "{k}: {}",
                half.pitch[k]
            );
        }
        // A factor on the command is the command scaled.
        let mut scaled = Initial::at(vec![(-0.6, 0.0)]);
        scaled.drive.gain[0] = 0.5;
        let half_volts = Record::from_rows(
            (0..200).map(|k| [k as f64 * 0.01, 0.5 * record.um[k], 0.0, -0.6, 0.0]),
        )
        .unwrap();
        let c = simulate(&config, &record, &scaled, 1e-9).unwrap();
        let d = simulate(&config, &half_volts, &Initial::at(vec![(-0.6, 0.0)]), 1e-9).unwrap();
        assert_eq!(c.pitch, d.pitch);
    }

    #[test]
    fn bad_files_give_one_error_naming_the_line() {
        let good: String = (0..60)
            .map(|k| format!("{},0,0,-0.6,0\n", k as f64 * 0.01))
            .collect();
        assert_eq!(
            load(&format!("time,Um,Ut,pitch,yaw\n{good}"))
                .unwrap()
                .len(),
            60
        );
        for (text, needle) in [
            (
                format!("time,Um,Ut,pitch\n{good}"),
                ":1: the header has no column 'yaw'",
            ),
            (
                format!("time,Um,Ut,pitch,yaw\n{good}0.1,0,0,0,0\n"),
                ":62: time = 0.1 does not increase",
            ),
            (
                format!("time,Um,Ut,pitch,yaw\n0,0,0,x,0\n{good}"),
                ":2: pitch = 'x' is not a number",
            ),
            (
                format!("time,Um,Ut,pitch,yaw\n{good}9,0,0,inf,0\n"),
                ":62: pitch = inf is not finite",
            ),
            (
                "time,Um,Ut,pitch,yaw\n0,0,0,0,0\n".to_string(),
                "at least 50",
            ),
        ] {
            let e = load(&text).unwrap_err().to_string();
            assert!(e.contains(needle), "{e}");
        }
    }
}
