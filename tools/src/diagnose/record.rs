//! The measured record: `time,Um,Ut,pitch,yaw` rows (s, V, V, rad, rad),
//! and the simulation of a model against it (inputs held from each row's
//! time to the next row's, as the rig's data logger applied them).

use std::path::Path;

use crate::experiment::read_columns;
use trms::config::Config;
use trms::plant::Outputs;
use trms::simulation::Simulation;

use super::stats;
use super::DiagnoseError;

/// A measured record, one entry per row, time strictly increasing.
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    /// Sample times, s.
    pub time: Vec<f64>,
    /// Main motor command Um, V, held from this row to the next.
    pub um: Vec<f64>,
    /// Tail motor command Ut, V, held from this row to the next.
    pub ut: Vec<f64>,
    /// Measured pitch, rad.
    pub pitch: Vec<f64>,
    /// Measured yaw, rad.
    pub yaw: Vec<f64>,
    /// The encoder step of pitch and yaw, rad: given, or detected from
    /// the record ([`stats::quantization_step`]); 0 where the channel
    /// shows no quantization.
    pub resolution: [f64; 2],
    /// Whether the offset of pitch and yaw is estimated: then every
    /// simulation of the record is shifted by the mean residual of the
    /// channel (the least-squares offset for that trajectory, so a fit
    /// optimizes the offset with the parameters at no cost; see
    /// [`Trajectory::shift`]).
    pub free_offset: [bool; 2],
}

/// The smallest record the diagnosis accepts: correlation tests over
/// +-20 lags and a noise-floor estimate need far more, but fewer rows
/// than this cannot even be fitted.
pub const MIN_ROWS: usize = 50;

impl Record {
    /// Reads a record from CSV (header row naming `time,Um,Ut,pitch,yaw`,
    /// other columns ignored). Every error names the file, the line and
    /// the problem (see [`read_columns`]).
    pub fn load(path: &Path) -> Result<Record, DiagnoseError> {
        let rows = read_columns(path, &["time", "Um", "Ut", "pitch", "yaw"])?;
        Record::from_rows(rows.iter().map(|r| [r[0], r[1], r[2], r[3], r[4]]))
    }

    /// A record from rows `[time, Um, Ut, pitch, yaw]`, checked like a file.
    pub fn from_rows(rows: impl IntoIterator<Item = [f64; 5]>) -> Result<Record, DiagnoseError> {
        let mut r = Record {
            time: Vec::new(),
            um: Vec::new(),
            ut: Vec::new(),
            pitch: Vec::new(),
            yaw: Vec::new(),
            resolution: [0.0; 2],
            free_offset: [false; 2],
        };
        for (k, row) in rows.into_iter().enumerate() {
            if row.iter().any(|v| !v.is_finite()) {
                return Err(DiagnoseError::Record(format!(
                    "row {k}: a value is not finite"
                )));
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
        r.resolution = [0, 1].map(|c| stats::quantization_step(r.channel(c)));
        Ok(r)
    }

    /// The noise floor of channel `c` (0 pitch, 1 yaw), rad: the
    /// model-free estimate, at least the rounding error of its encoder
    /// step ([`stats::quantized_noise_floor`]).
    pub fn noise_floor(&self, c: usize) -> f64 {
        stats::quantized_noise_floor(self.channel(c), self.resolution[c])
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Whether the record has no rows (never true for a checked record).
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Duration, s.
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
    /// The constant added to pitch and yaw where the record's offset is
    /// estimated ([`Record::free_offset`]; 0 elsewhere), rad: the record's
    /// offset is the one its conversion applied minus this.
    pub shift: [f64; 2],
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

/// Simulates `config` with the record's inputs from the beam at rest at
/// the angles `initial` (pitch, yaw) at the first row's time, and returns
/// the angles at every row. The outputs are needed at every row; where the
/// inputs are held from row to row the integrator steps past the rows and
/// interpolates (see [`Simulation::step`]); after an input jump the
/// exponential split takes the steps to the next rows. Refused with
/// [`DiagnoseError::TooCostly`] beyond the record's [`step_bound`].
pub fn simulate(
    config: &Config,
    record: &Record,
    initial: (f64, f64),
    rtol: f64,
) -> Result<Trajectory, DiagnoseError> {
    simulate_within(config, record, initial, rtol, step_bound(record)).map(|(tr, _)| tr)
}

/// The simulation of [`simulate`], refused with
/// [`DiagnoseError::TooCostly`] once its integrator has taken more than
/// `max_steps` step attempts (accepted and rejected); returned with the
/// attempts it took. The fits bound their trials so: a parameter set
/// whose simulation costs many times the start's (a dry friction pushed
/// into stick-slip chatter took 670 000 steps for a 40 s record, 300
/// times a normal simulation) is refused as a failed trial instead of
/// stalling the diagnosis.
pub fn simulate_within(
    config: &Config,
    record: &Record,
    initial: (f64, f64),
    rtol: f64,
    max_steps: u64,
) -> Result<(Trajectory, u64), DiagnoseError> {
    SIMULATIONS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let n = record.len();
    let mut out = Trajectory {
        pitch: Vec::with_capacity(n),
        yaw: Vec::with_capacity(n),
        shift: [0.0; 2],
    };
    let steps = run(config, record, initial, rtol, max_steps, |o| {
        out.pitch.push(o.pitch);
        out.yaw.push(o.yaw);
    })?;
    for c in (0..2).filter(|&c| record.free_offset[c]) {
        let m = record.channel(c);
        let s = if c == 0 { &mut out.pitch } else { &mut out.yaw };
        let d = m.iter().zip(s.iter()).map(|(a, b)| a - b).sum::<f64>() / n as f64;
        s.iter_mut().for_each(|v| *v += d);
        out.shift[c] = d;
    }
    Ok((out, steps))
}

/// The plant's outputs (angles, rates, rotor speeds, currents, thrusts)
/// at every row of `record`, simulated as in [`simulate`]: for the clues
/// of an unexplained residual, which compare it with the states.
pub fn simulate_outputs(
    config: &Config,
    record: &Record,
    initial: (f64, f64),
    rtol: f64,
) -> Result<Vec<Outputs>, DiagnoseError> {
    let mut out = Vec::with_capacity(record.len());
    run(config, record, initial, rtol, step_bound(record), |o| {
        out.push(o)
    })?;
    Ok(out)
}

/// The simulation of [`simulate`], handing the outputs at every row to
/// `take`, refused beyond `max_steps` step attempts; returns the attempts.
fn run(
    config: &Config,
    record: &Record,
    initial: (f64, f64),
    rtol: f64,
    max_steps: u64,
    mut take: impl FnMut(Outputs),
) -> Result<u64, DiagnoseError> {
    let plant = config.plant()?;
    let x0 = plant.state_at_rest(initial.0, initial.1);
    let mut sim = Simulation::new(plant, x0, record.time[0], rtol)?;
    let attempts = |sim: &Simulation| {
        let s = sim.statistics();
        s.steps + s.rejected
    };
    for k in 0..record.len() {
        if k > 0 {
            sim.advance_to(record.time[k])
                .map_err(|source| DiagnoseError::Simulation {
                    time: record.time[k - 1],
                    source,
                })?;
            if attempts(&sim) > max_steps {
                return Err(DiagnoseError::TooCostly {
                    time: record.time[k],
                    steps: max_steps,
                });
            }
        }
        sim.set_inputs(record.um[k], record.ut[k])?;
        take(sim.outputs());
    }
    Ok(attempts(&sim))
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
        let free = simulate(&config, &record, (-0.6, 0.0), 1e-6).unwrap();
        let (bounded, steps) =
            simulate_within(&config, &record, (-0.6, 0.0), 1e-6, u64::MAX).unwrap();
        assert_eq!(bounded, free);
        assert!(steps > 0);
        // Its own count is within the bound; half of it is not.
        assert!(simulate_within(&config, &record, (-0.6, 0.0), 1e-6, steps).is_ok());
        let e = simulate_within(&config, &record, (-0.6, 0.0), 1e-6, steps / 2).unwrap_err();
        assert!(matches!(e, DiagnoseError::TooCostly { .. }), "{e}");
    }

    #[test]
    fn normal_simulations_are_far_within_the_bound_of_the_record() {
        for (rate, rtol) in [(100.0, 1e-6), (500.0, 1e-6), (50.0, 1e-8)] {
            let rows = super::super::synthetic::inputs_at(20.0, 7, rate);
            let record =
                Record::from_rows(rows.iter().map(|r| [r.0, r.1, r.2, -0.6, 0.0])).unwrap();
            let mut config = Config::default();
            let (_, steps) =
                simulate_within(&config, &record, (-0.6, 0.0), rtol, u64::MAX).unwrap();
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
            let (_, steps) =
                simulate_within(&config, &record, (-0.6, 0.0), rtol, u64::MAX).unwrap();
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
        let (_, steps) =
            simulate_within(&Config::default(), &record, (-0.6, 0.0), 1e-6, u64::MAX).unwrap();
        eprintln!("chirp: {steps} attempts for {} rows", record.len());
        assert!(steps * 2 < step_bound(&record), "{steps}");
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
