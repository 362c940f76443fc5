//! The PID controller as a Co-Simulation model (`TRMS_PID.fmu`): the law
//! of [`crate::controller`] behind the same fmi2 layer as the plant (the
//! [`Model`] trait; the state machine, masks, settability rule, logging,
//! FMU-state bookkeeping and errors are the generic instance's). The binary is the same library as `TRMS.so`, packaged a
//! second time under the model identifier `TRMS_PID`; fmi2Instantiate
//! chooses this model by its GUID ([`variables::guid`]).
//!
//! Sampling: fmi2DoStep(t, h) samples the inputs as set at t, computes the
//! commands of that sample and holds them as the outputs Um, Ut until the
//! next step (a sampled controller with one step of computation delay),
//! and moves the memory over the step (the integral over h, the
//! derivative's previous sample). So the outputs change only in fmi2DoStep
//! and never depend directly on the inputs once running: every master,
//! Jacobi (libcosim, fmpy's SSP runner) or Gauss-Seidel, sees the same
//! controller. (A direct feedthrough read after the step would mix the new
//! memory with the old inputs: the derivative of an unchanged error, near
//! zero, which destabilizes the loop in a Jacobi master.) In
//! initializationMode the outputs are the first sample's commands for the
//! inputs as set (an importer iterating the initial values sees them
//! follow), and fmi2ExitInitializationMode holds them. Changing a tuning
//! parameter in stepComplete takes effect at the next sample.
//!
//! - [`variables`]: its variable table and model description (in
//!   [`crate::variables::pid`], beside the plant's, of the same type).
//! - [`saved`]: its FMU states and their byte form.

pub mod saved;
pub use crate::variables::pid as variables;

use crate::controller::{Axis, Command};
use crate::variables::{Type, Value};

use super::error::FmuError;
use super::logging::{Category, Logger};
use super::machine::MachineState;
use super::model::{Model, SetContext};
use super::trms::{check_experiment_times, check_step_point};
use super::types::Fmi2Status;

use saved::{Running, Saved, Settings};
use variables::{table, Access, Variable, INPUT_NAMES};

/// The PID controller behind an instance.
#[derive(Debug)]
pub struct Pid {
    settings: Settings,
    running: Option<Running>,
    variables: Vec<Variable>,
    guid: String,
}

impl Default for Pid {
    /// The controller with the default tuning.
    fn default() -> Pid {
        Pid {
            settings: Settings::default(),
            running: None,
            variables: table(),
            guid: variables::guid(),
        }
    }
}

impl Pid {
    fn variable(&self, vr: u32, ty: Type) -> Result<&Variable, FmuError> {
        self.variables
            .get(vr as usize)
            .filter(|v| v.ty == ty)
            .ok_or(FmuError::UnknownValueReference { vr, ty: ty.name() })
    }

    /// The memory of axis `k` now (fresh before initialization).
    fn axis(&self, k: usize) -> Axis {
        self.running.map(|r| r.axes[k]).unwrap_or_default()
    }

    /// The error of axis `k`: reference - measured.
    fn error(&self, k: usize) -> f64 {
        self.settings.inputs[k] - self.settings.inputs[k + 2]
    }

    /// The command of axis `k` for the inputs as set now.
    fn command(&self, k: usize) -> Command {
        // Before running: the fresh memory (the first sample).
        let t = &self.settings.tuning;
        self.axis(k).command(&t.gains[k], t.limit, self.error(k))
    }

    fn time(&self) -> f64 {
        self.running
            .map(|r| r.time)
            .unwrap_or(self.settings.start_time)
    }

    fn set_one(
        &mut self,
        access: Access,
        name: &str,
        x: f64,
        state: &'static str,
    ) -> Result<(), FmuError> {
        if !x.is_finite() {
            return Err(FmuError::NonFinite {
                name: name.to_string(),
                value: x,
            });
        }
        let mut tuning = self.settings.tuning;
        match access {
            Access::Input(k) => {
                self.settings.inputs[k] = x;
                return Ok(());
            }
            Access::Gain(k, f) => {
                f.set(&mut tuning.gains[k], x);
                tuning.gains[k]
                    .validate()
                    .map_err(|e| FmuError::InvalidArgument(format!("{name}: {e}")))?;
            }
            Access::Limit => {
                if x <= 0.0 {
                    return Err(FmuError::InvalidArgument(format!(
                        "u_max = {x} is refused: it must be > 0"
                    )));
                }
                tuning.limit = x;
            }
            Access::Command(_) | Access::Integral(_) | Access::Derivative(_) => {
                return Err(FmuError::NotSettable {
                    name: name.to_string(),
                    state,
                    reason: "it is computed by the controller",
                })
            }
        }
        self.settings.tuning = tuning;
        Ok(())
    }
}

impl Model for Pid {
    type Access = Access;
    type Saved = Saved;

    fn variables(&self) -> &[Variable] {
        &self.variables
    }

    fn guid(&self) -> &str {
        &self.guid
    }

    /// The default tuning again.
    fn reset(&mut self) {
        self.settings = Settings::default();
        self.running = None;
    }

    /// The tolerance is not used (the controller integrates nothing but a
    /// sum); start and stop time are checked and kept.
    fn setup_experiment(
        &mut self,
        _tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<(), FmuError> {
        check_experiment_times(start_time, stop_time)?;
        self.settings.start_time = start_time;
        self.settings.stop_time = stop_time;
        Ok(())
    }

    /// Starts the controller at the start time with empty memory.
    fn start(&mut self, logger: &Logger, function: &str) -> Result<(), FmuError> {
        let outputs = [self.command(0).u, self.command(1).u];
        let running = Running {
            time: self.settings.start_time,
            axes: [Axis::default(); 2],
            outputs,
        };
        running.validate().map_err(|why| {
            FmuError::InvalidArgument(format!(
                "the initial commands overflow ({why}): inputs {:?}",
                self.settings.inputs
            ))
        })?;
        self.running = Some(running);
        logger.info(
            Category::Events,
            &format!("{function}: sampling from t = {}", self.settings.start_time),
        );
        Ok(())
    }

    fn time(&self) -> f64 {
        Pid::time(self)
    }

    fn get(
        &self,
        vrs: &[u32],
        ty: Type,
        write: &mut dyn FnMut(usize, Value),
    ) -> Result<(), FmuError> {
        // Checked whole first: nothing is written for a bad reference.
        for &vr in vrs {
            self.variable(vr, ty)?;
        }
        let t = &self.settings.tuning;
        for (position, &vr) in vrs.iter().enumerate() {
            let x = match self.variables[vr as usize].access {
                Access::Input(k) => self.settings.inputs[k],
                Access::Command(k) if self.running.is_some() => {
                    self.running.map_or(0.0, |r| r.outputs[k])
                }
                Access::Command(k) => {
                    let u = self.command(k).u;
                    if u.is_nan() {
                        return Err(FmuError::InvalidArgument(format!(
                            "{} is not a number: the {} loop's terms overflow (inputs {:?})",
                            variables::COMMANDS[k],
                            variables::AXES[k],
                            self.settings.inputs
                        )));
                    }
                    u
                }
                Access::Gain(k, f) => f.get(&t.gains[k]),
                Access::Limit => t.limit,
                Access::Integral(k) => self.axis(k).integral,
                Access::Derivative(k) => self.axis(k).derivative,
            };
            write(position, Value::Real(x));
        }
        Ok(())
    }

    fn set_value(
        &mut self,
        vr: u32,
        value: Value,
        at: &SetContext<'_>,
    ) -> Result<Fmi2Status, FmuError> {
        let v = &self.variables[vr as usize];
        let (access, name) = (v.access, v.name.clone());
        let Value::Real(x) = value else {
            // Every row is Real and the instance matched the type.
            return Err(FmuError::UnknownValueReference { vr, ty: "Real" });
        };
        self.set_one(access, &name, x, at.state)?;
        Ok(Fmi2Status::Ok)
    }

    fn save(&self, machine: MachineState) -> Saved {
        Saved {
            machine,
            settings: self.settings,
            running: self.running,
        }
    }

    fn restore(&mut self, saved: &Saved) -> Result<MachineState, FmuError> {
        saved.check()?;
        self.settings = saved.settings;
        self.running = saved.running;
        Ok(saved.machine)
    }

    /// One sample: the memory moves over `h` from the inputs as set now.
    /// Refused: a non-finite or non-positive `h`, one too small to move
    /// the time, a wrong communication point, a step past the stop time.
    fn do_step(&mut self, current: f64, h: f64) -> Result<(), FmuError> {
        let e = [self.error(0), self.error(1)];
        let stop = self.settings.stop_time;
        let tuning = self.settings.tuning;
        let Some(r) = self.running.as_mut() else {
            return Err(FmuError::InvalidArgument(
                "the instance has no controller (not initialized)".into(),
            ));
        };
        let t = r.time;
        if !(h.is_finite() && h > 0.0 && t + h > t) {
            return Err(FmuError::InvalidArgument(format!(
                "communicationStepSize {h:e} is refused: it must be finite, > 0 and move the time {t}"
            )));
        }
        check_step_point(t, current, h, stop)?;
        let mut next = *r;
        for (k, e) in e.into_iter().enumerate() {
            next.outputs[k] = next.axes[k].advance(&tuning.gains[k], tuning.limit, e, h).u;
        }
        next.time = t + h;
        // The inputs are finite and the gains valid, but a huge error times
        // a huge gain overflows: refused, the memory unchanged.
        if let Err(why) = next.validate() {
            return Err(FmuError::InvalidArgument(format!(
                "the step from t = {t} overflows ({why}): inputs {:?}",
                INPUT_NAMES
                    .iter()
                    .zip(self.settings.inputs)
                    .collect::<Vec<_>>()
            )));
        }
        *r = next;
        Ok(())
    }

    fn set_input_derivatives(
        &mut self,
        _vrs: &[u32],
        _orders: &[i32],
        _values: &[f64],
    ) -> Result<(), FmuError> {
        Err(FmuError::Unsupported(
            "canInterpolateInputs is false: TRMS_PID samples its inputs at communication points",
        ))
    }
}

/// Instances may run on different threads (FMI 2.0 section 2.1.5).
const _: fn() = || {
    fn send<T: Send>() {}
    send::<Pid>();
};
