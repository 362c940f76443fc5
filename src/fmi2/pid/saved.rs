//! The PID model's FMU states (FMI 2.0 section 2.1.8): plain data (the
//! state machine, the settings, the two axes' memory), serialized in the
//! envelope of [`crate::fmi2::bytes`] with magic `TRMSPID\0`.
//!
//! Payload, version 1: machine state code (u8); per axis Kp, Ki, Kd, Tf,
//! Tt, u0 (f64); u_max; the four inputs; start time; stop time defined
//! (u8) and value; running (u8), and then the time and per axis the
//! integral, the derivative, previous sample present (u8), its error and
//! the time since it, and the two held commands.

use crate::controller::{Axis, Gains};
use crate::fmi2::bytes::{seal, unseal, Reader, Writer};
use crate::fmi2::fmu_state::FmuStateError;
use crate::fmi2::machine::{MachineState, Standard};

use super::variables::{Field, Tuning};

/// The magic of a serialized PID state.
pub const MAGIC: [u8; 8] = *b"TRMSPID\0";
/// The format version written (and the only one read).
pub const FORMAT_VERSION: u32 = 1;

/// Everything but the running controller: tuning, inputs, experiment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Gains and limit.
    pub tuning: Tuning,
    /// pitch_ref, yaw_ref, pitch, yaw, rad.
    pub inputs: [f64; 4],
    /// fmi2SetupExperiment's startTime.
    pub start_time: f64,
    /// fmi2SetupExperiment's stopTime, if defined.
    pub stop_time: Option<f64>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            tuning: Tuning::default(),
            inputs: [0.0; 4],
            start_time: 0.0,
            stop_time: None,
        }
    }
}

impl Settings {
    /// Checks every value (a restored state's bytes may lie).
    pub fn validate(&self) -> Result<(), String> {
        for (g, axis) in self.tuning.gains.iter().zip(super::variables::AXES) {
            g.validate().map_err(|e| format!("{axis}: {e}"))?;
        }
        let l = self.tuning.limit;
        if !(l.is_finite() && l > 0.0) {
            return Err(format!("u_max = {l} is refused: it must be finite and > 0"));
        }
        let times = [self.start_time, self.stop_time.unwrap_or(self.start_time)];
        if let Some(x) = self.inputs.iter().chain(&times).find(|x| !x.is_finite()) {
            return Err(format!("an input or time is {x}: not finite"));
        }
        match self.stop_time {
            Some(stop) if stop < self.start_time => Err(format!(
                "stop time {stop} is before the start time {}",
                self.start_time
            )),
            _ => Ok(()),
        }
    }
}

/// The running controller: its time, both axes, the held commands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Running {
    /// The time reached, s.
    pub time: f64,
    /// Pitch and yaw memory.
    pub axes: [Axis; 2],
    /// The commands computed at the last sample, held until the next, V.
    pub outputs: [f64; 2],
}

impl Running {
    /// Checks every value: finite, positive sample intervals.
    pub fn validate(&self) -> Result<(), String> {
        if !self.time.is_finite() {
            return Err(format!("time {} is not finite", self.time));
        }
        if !self.outputs.iter().all(|u| u.is_finite()) {
            return Err(format!("commands {:?} are not finite", self.outputs));
        }
        for a in &self.axes {
            let (e, h) = a.previous.unwrap_or((0.0, 1.0));
            let finite = [a.integral, a.derivative, e, h]
                .iter()
                .all(|x| x.is_finite());
            if !(finite && h > 0.0) {
                return Err(format!("controller memory {a:?} is not finite"));
            }
        }
        Ok(())
    }
}

/// A saved PID state (what its fmi2FMUstate points to).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Saved {
    /// The state machine's state.
    pub machine: MachineState,
    /// The settings.
    pub settings: Settings,
    /// The controller, once initialized.
    pub running: Option<Running>,
}

impl Saved {
    /// Checks a state before it is restored.
    pub fn check(&self) -> Result<(), FmuStateError> {
        let invalid = |why: String| Err(FmuStateError::Invalid(why));
        if let Err(e) = self.settings.validate() {
            return invalid(e);
        }
        if let Some(r) = &self.running {
            if let Err(e) = r.validate() {
                return invalid(e);
            }
        }
        let name = self.machine.name();
        if matches!(
            self.machine,
            MachineState::EventMode | MachineState::ContinuousTimeMode
        ) {
            return invalid(format!("state {name} is no Co-Simulation state"));
        }
        let error = self.machine == MachineState::Error;
        if !error && self.running.is_some() != self.machine.is_running() {
            return invalid(format!(
                "state {name} {} a running controller",
                if self.running.is_some() {
                    "with"
                } else {
                    "without"
                }
            ));
        }
        Ok(())
    }

    /// The serialized bytes, for the model with `guid`, in `standard`'s
    /// envelope.
    pub fn serialize(&self, guid: &str, standard: Standard) -> Vec<u8> {
        let mut w = Writer(Vec::new());
        w.u8(self.machine as u8);
        let s = &self.settings;
        for g in &s.tuning.gains {
            for f in Field::ALL {
                w.f64(f.get(g));
            }
        }
        w.f64(s.tuning.limit);
        for x in s.inputs {
            w.f64(x);
        }
        w.f64(s.start_time);
        w.bool(s.stop_time.is_some());
        w.f64(s.stop_time.unwrap_or(0.0));
        w.bool(self.running.is_some());
        if let Some(r) = &self.running {
            w.f64(r.time);
            for a in &r.axes {
                w.f64(a.integral);
                w.f64(a.derivative);
                w.bool(a.previous.is_some());
                let (e, h) = a.previous.unwrap_or((0.0, 0.0));
                w.f64(e);
                w.f64(h);
            }
            for u in r.outputs {
                w.f64(u);
            }
        }
        seal(&MAGIC, standard, FORMAT_VERSION, guid, &w.0)
    }

    /// Reads and checks serialized bytes (envelope, then every value).
    pub fn deserialize(
        bytes: &[u8],
        guid: &str,
        standard: Standard,
    ) -> Result<Saved, FmuStateError> {
        let mut r = Reader::new(unseal(bytes, &MAGIC, standard, FORMAT_VERSION, guid)?);
        let code = r.u8()?;
        let machine = *MachineState::ALL
            .get(usize::from(code))
            .filter(|m| m.belongs_to(standard))
            .ok_or_else(|| FmuStateError::Invalid(format!("state machine code {code}")))?;
        let mut gains = [Gains::pitch(), Gains::yaw()];
        for g in &mut gains {
            for f in Field::ALL {
                f.set(g, r.f64()?);
            }
        }
        let limit = r.f64()?;
        let inputs = [r.f64()?, r.f64()?, r.f64()?, r.f64()?];
        let start_time = r.f64()?;
        let stop_defined = r.bool()?;
        let stop = r.f64()?;
        let running = if r.bool()? {
            let time = r.f64()?;
            let mut axes = [Axis::default(); 2];
            for a in &mut axes {
                a.integral = r.f64()?;
                a.derivative = r.f64()?;
                let present = r.bool()?;
                let (e, h) = (r.f64()?, r.f64()?);
                a.previous = present.then_some((e, h));
            }
            let outputs = [r.f64()?, r.f64()?];
            Some(Running {
                time,
                axes,
                outputs,
            })
        } else {
            None
        };
        r.finish()?;
        let saved = Saved {
            machine,
            settings: Settings {
                tuning: Tuning { gains, limit },
                inputs,
                start_time,
                stop_time: stop_defined.then_some(stop),
            },
            running,
        };
        saved.check()?;
        Ok(saved)
    }
}

impl crate::fmi2::model::SavedState for Saved {
    fn serialize(&self, guid: &str, standard: Standard) -> Vec<u8> {
        Saved::serialize(self, guid, standard)
    }
    fn deserialize(bytes: &[u8], guid: &str, standard: Standard) -> Result<Saved, FmuStateError> {
        Saved::deserialize(bytes, guid, standard)
    }
}
