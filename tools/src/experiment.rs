//! Experiments: input signals over time (a step, a sine, or a table read
//! from CSV), run through a [`Simulation`] the way a co-simulation master
//! drives the FMU (inputs held over each step), and the recorded response
//! written as CSV. `trms simulate`, the benchmarks and the diagnosis share
//! this code.

use std::io::Write;
use std::path::Path;

use thiserror::Error;

use trms::bond_graph::trms::FullSimulation;
use trms::plant::Outputs;
use trms::simulation::{Simulation, SimulationError};

/// Errors of experiments: bad input files, failed runs, failed writes.
#[derive(Error, Debug)]
pub enum ExperimentError {
    /// The input file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// A line of an input file breaks the format.
    #[error("{path}:{line}: {message}")]
    Format {
        /// The file.
        path: String,
        /// 1-based line number.
        line: u64,
        /// What is wrong.
        message: String,
    },
    /// A setting of the experiment is invalid.
    #[error("{0}")]
    Invalid(String),
    /// The simulation failed.
    #[error("at t = {time} s: {source}")]
    Simulation {
        /// Time of the last good state.
        time: f64,
        /// The cause.
        source: SimulationError,
    },
}

/// Which motor a generated signal drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motor {
    /// Um only.
    Main,
    /// Ut only.
    Tail,
    /// Um and Ut alike.
    Both,
}

impl Motor {
    fn split(self, v: f64) -> (f64, f64) {
        match self {
            Motor::Main => (v, 0.0),
            Motor::Tail => (0.0, v),
            Motor::Both => (v, v),
        }
    }
}

/// An input signal (Um, Ut) in V as a function of time.
#[derive(Clone, Debug, PartialEq)]
pub enum InputSignal {
    /// A constant command from t = 0 on.
    Step {
        /// Motor(s) driven.
        motor: Motor,
        /// Level, V.
        amplitude: f64,
    },
    /// amplitude * sin(2 pi f t), sampled at each step start and held.
    Sine {
        /// Motor(s) driven.
        motor: Motor,
        /// Amplitude, V.
        amplitude: f64,
        /// Frequency, Hz.
        frequency: f64,
    },
    /// Rows (time, Um, Ut), each held until the next row's time.
    Table(Vec<(f64, f64, f64)>),
}

impl InputSignal {
    /// The commands at time `t` (for a table: the last row at or before t,
    /// the first row before it).
    pub fn at(&self, t: f64) -> (f64, f64) {
        match self {
            InputSignal::Step { motor, amplitude } => motor.split(*amplitude),
            InputSignal::Sine {
                motor,
                amplitude,
                frequency,
            } => motor.split(amplitude * (2.0 * std::f64::consts::PI * frequency * t).sin()),
            InputSignal::Table(rows) => {
                let k = rows.partition_point(|r| r.0 <= t).saturating_sub(1);
                (rows[k].1, rows[k].2)
            }
        }
    }

    /// The times inside (t0, t1) at which a table's value changes: the
    /// simulation must stop there to hold each row exactly from its time.
    fn breakpoints(&self, t0: f64, t1: f64) -> Vec<f64> {
        match self {
            InputSignal::Table(rows) => rows
                .iter()
                .map(|r| r.0)
                .filter(|&t| t > t0 && t < t1)
                .collect(),
            _ => Vec::new(),
        }
    }

    /// Reads a table from CSV with a header naming `time`, `Um`, `Ut`
    /// (other columns ignored), time strictly increasing, every value
    /// finite. Errors name the line.
    pub fn from_csv(path: &Path) -> Result<InputSignal, ExperimentError> {
        let table = read_columns(path, &["time", "Um", "Ut"])?;
        Ok(InputSignal::Table(
            table.into_iter().map(|r| (r[0], r[1], r[2])).collect(),
        ))
    }
}

/// Reads the named columns of a CSV file with a header row, checking that
/// every value is a finite number and the first column strictly increases.
/// Each error names the file, the line and the problem.
pub fn read_columns(path: &Path, columns: &[&str]) -> Result<Vec<Vec<f64>>, ExperimentError> {
    read_columns_with_missing(path, columns, &[])
}

/// The table of [`read_columns`], where a cell of the columns named in
/// `optional` may be missing: empty or `nan` (any case) reads as NaN
/// (a sample the logger did not take). Every other cell must be a finite
/// number; an error names the file, the line and the column.
pub fn read_columns_with_missing(
    path: &Path,
    columns: &[&str],
    optional: &[&str],
) -> Result<Vec<Vec<f64>>, ExperimentError> {
    let name = path.display().to_string();
    let format = |line: u64, message: String| ExperimentError::Format {
        path: name.clone(),
        line,
        message,
    };
    let file = std::fs::File::open(path).map_err(|source| ExperimentError::Io {
        path: name.clone(),
        source,
    })?;
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(false)
        .from_reader(file);
    let header = reader
        .headers()
        .map_err(|e| format(1, e.to_string()))?
        .clone();
    let index: Vec<usize> = columns
        .iter()
        .map(|c| {
            header.iter().position(|h| h == *c).ok_or_else(|| {
                format(
                    1,
                    format!(
                        "the header has no column '{c}' (found: {})",
                        header.iter().collect::<Vec<_>>().join(",")
                    ),
                )
            })
        })
        .collect::<Result<_, _>>()?;
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line());
            format(line, e.to_string())
        })?;
        let line = record.position().map_or(0, |p| p.line());
        let mut row = Vec::with_capacity(index.len());
        for (&i, c) in index.iter().zip(columns) {
            let text = record.get(i).unwrap_or("");
            if optional.contains(c) && (text.is_empty() || text.eq_ignore_ascii_case("nan")) {
                row.push(f64::NAN);
                continue;
            }
            let value: f64 = text
                .parse()
                .map_err(|_| format(line, format!("{c} = '{text}' is not a number")))?;
            if !value.is_finite() {
                return Err(format(line, format!("{c} = {text} is not finite")));
            }
            row.push(value);
        }
        if let Some(previous) = rows.last() {
            if row[0] <= previous[0] {
                return Err(format(
                    line,
                    format!(
                        "{} = {} does not increase (previous row: {})",
                        columns[0], row[0], previous[0]
                    ),
                ));
            }
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(format(2, "no data rows".into()));
    }
    Ok(rows)
}

/// One recorded sample: the time, the commands held from it, the outputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub time: f64,
    /// Um applied (after clamping), V.
    pub um: f64,
    /// Ut applied (after clamping), V.
    pub ut: f64,
    /// The plant's outputs.
    pub outputs: Outputs,
}

/// The CSV header of a recorded response.
pub const CSV_HEADER: &str = "time,Um,Ut,pitch,yaw,pitch_rate,yaw_rate,omega_main,omega_tail,i_main,i_tail,thrust_main,thrust_tail";

/// The most samples one run records (a bound on memory: about 1 GB of
/// samples; a longer interval records a long run).
pub const MAX_SAMPLES: usize = 10_000_000;

/// What [`run`] drives: the reduced model's [`Simulation`] or the full
/// bond-graph TRMS ([`trms::bond_graph::trms::FullSimulation`]).
pub trait Simulator {
    /// Time, s.
    fn time(&self) -> f64;
    /// Sets the commands (clamped to the amplifiers' range), held.
    fn set_inputs(&mut self, um: f64, ut: f64) -> Result<(), SimulationError>;
    /// Advances to `t` with the inputs held.
    fn advance_to(&mut self, t: f64) -> Result<(), SimulationError>;
    /// The sample now: time, applied commands, outputs.
    fn sample(&mut self) -> Sample;
}

impl Simulator for Simulation {
    fn time(&self) -> f64 {
        Simulation::time(self)
    }
    fn set_inputs(&mut self, um: f64, ut: f64) -> Result<(), SimulationError> {
        Simulation::set_inputs(self, um, ut).map(|_| ())
    }
    fn advance_to(&mut self, t: f64) -> Result<(), SimulationError> {
        Simulation::advance_to(self, t).map(|_| ())
    }
    fn sample(&mut self) -> Sample {
        let u = self.inputs();
        Sample {
            time: Simulation::time(self),
            um: u.um,
            ut: u.ut,
            outputs: self.outputs(),
        }
    }
}

impl Simulator for FullSimulation {
    fn time(&self) -> f64 {
        FullSimulation::time(self)
    }
    fn set_inputs(&mut self, um: f64, ut: f64) -> Result<(), SimulationError> {
        FullSimulation::set_inputs(self, um, ut);
        Ok(())
    }
    fn advance_to(&mut self, t: f64) -> Result<(), SimulationError> {
        Ok(FullSimulation::advance_to(self, t)?)
    }
    fn sample(&mut self) -> Sample {
        let [um, ut] = self.inputs();
        Sample {
            time: FullSimulation::time(self),
            um,
            ut,
            outputs: self.outputs().as_plant_outputs(),
        }
    }
}

/// Runs `signal` through `sim` from its current time for `duration`
/// seconds, sampling every `interval` seconds (the communication step:
/// inputs are set at each sample and held until the next, or until a
/// table row changes them). `progress` is called with the fraction done.
pub fn run<S: Simulator>(
    sim: &mut S,
    signal: &InputSignal,
    duration: f64,
    interval: f64,
    mut progress: impl FnMut(f64),
) -> Result<Vec<Sample>, ExperimentError> {
    if !(duration.is_finite() && duration > 0.0) {
        return Err(ExperimentError::Invalid(format!(
            "duration {duration} s must be finite and > 0"
        )));
    }
    if !(interval.is_finite() && interval > 0.0 && interval <= duration) {
        return Err(ExperimentError::Invalid(format!(
            "output interval {interval} s must be finite, > 0 and at most the duration"
        )));
    }
    let samples_wanted = (duration / interval).round();
    if samples_wanted > MAX_SAMPLES as f64 {
        return Err(ExperimentError::Invalid(format!(
            "{duration} s at {interval} s intervals is {samples_wanted:e} samples: more than the {MAX_SAMPLES} a run records (choose a longer interval)"
        )));
    }
    let t0 = sim.time();
    let n = samples_wanted as usize;
    let mut samples = Vec::with_capacity(n + 1);
    let failed = |sim: &S, source| ExperimentError::Simulation {
        time: sim.time(),
        source,
    };
    let apply = |sim: &mut S, t: f64| {
        let (um, ut) = signal.at(t);
        sim.set_inputs(um, ut)
    };
    apply(sim, t0).map_err(|e| failed(sim, e))?;
    samples.push(sim.sample());
    for k in 1..=n {
        let t_next = t0 + k as f64 * interval;
        for t_break in signal.breakpoints(sim.time(), t_next) {
            sim.advance_to(t_break).map_err(|e| failed(sim, e))?;
            apply(sim, t_break).map_err(|e| failed(sim, e))?;
        }
        sim.advance_to(t_next).map_err(|e| failed(sim, e))?;
        apply(sim, t_next).map_err(|e| failed(sim, e))?;
        samples.push(sim.sample());
        progress(k as f64 / n as f64);
    }
    Ok(samples)
}

/// Writes samples as CSV with [`CSV_HEADER`], full precision.
pub fn write_csv(path: &Path, samples: &[Sample]) -> Result<(), ExperimentError> {
    let io = |source| ExperimentError::Io {
        path: path.display().to_string(),
        source,
    };
    let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
    writeln!(out, "{CSV_HEADER}").map_err(io)?;
    for s in samples {
        let o = &s.outputs;
        let row = [
            s.time,
            s.um,
            s.ut,
            o.pitch,
            o.yaw,
            o.pitch_rate,
            o.yaw_rate,
            o.omega_main,
            o.omega_tail,
            o.i_main,
            o.i_tail,
            o.thrust_main,
            o.thrust_tail,
        ];
        let text: Vec<String> = row.iter().map(|v| format!("{v:e}")).collect();
        writeln!(out, "{}", text.join(",")).map_err(io)?;
    }
    out.flush().map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(text: &str) -> tempfile::NamedTempFile {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(text.as_bytes()).unwrap();
        f
    }

    #[test]
    fn table_holds_each_row_and_errors_name_the_line() {
        let f = write("time,Um,Ut,note\n0,1,0,a\n0.5,2,-1,b\n");
        let s = InputSignal::from_csv(f.path()).unwrap();
        assert_eq!(s.at(0.0), (1.0, 0.0));
        assert_eq!(s.at(0.49), (1.0, 0.0));
        assert_eq!(s.at(0.5), (2.0, -1.0));
        assert_eq!(s.at(9.0), (2.0, -1.0));
        for (text, line, needle) in [
            ("time,Um\n0,1\n", 1, "no column 'Ut'"),
            ("time,Um,Ut\n0,1,0\n0,1,0\n", 3, "does not increase"),
            ("time,Um,Ut\n0,1,0\n1,x,0\n", 3, "'x' is not a number"),
            ("time,Um,Ut\n0,1,0\n1,NaN,0\n", 3, "not finite"),
            ("time,Um,Ut\n0,1,0\n1,2\n", 3, ""),
            ("time,Um,Ut\n", 2, "no data rows"),
        ] {
            let f = write(text);
            match InputSignal::from_csv(f.path()) {
                Err(ExperimentError::Format {
                    line: l, message, ..
                }) => {
                    assert_eq!(l, line, "{text:?}: {message}");
                    assert!(message.contains(needle), "{message}");
                }
                other => panic!("{text:?}: {other:?}"),
            }
        }
    }
}
