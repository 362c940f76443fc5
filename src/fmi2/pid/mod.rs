//! The PID controller as a Co-Simulation model (`TRMS_PID.fmu`): the law
//! of [`crate::controller`] behind the same fmi2 layer as the plant (the
//! [`Model`] trait; the state machine, masks, logging and errors are the
//! layer's). The binary is the same library as `TRMS.so`, packaged a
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
use crate::variables::{Causality, Initial, Type, Value, Variability};

use super::error::FmuError;
use super::instance::{check_experiment_times, check_step_point, Interface, MachineState};
use super::logging::{Category, Logger};
use super::model::{Kept, Model};
use super::types::{Fmi2FmuState, Fmi2Status};

use saved::{Running, Saved, Settings};
use variables::{table, Access, Variable, INPUT_NAMES};

/// One PID instance.
#[derive(Debug)]
pub struct PidInstance {
    logger: Logger,
    machine: MachineState,
    settings: Settings,
    running: Option<Running>,
    saved: Kept<Saved>,
    variables: Vec<Variable>,
    guid: String,
}

impl PidInstance {
    /// An instance in state instantiated with the default tuning.
    pub fn new(logger: Logger) -> PidInstance {
        PidInstance {
            logger,
            machine: MachineState::Instantiated,
            settings: Settings::default(),
            running: None,
            saved: Kept::default(),
            variables: table(),
            guid: variables::guid(),
        }
    }

    fn variable(&self, vr: u32, ty: Type) -> Result<&Variable, FmuError> {
        self.variables
            .get(vr as usize)
            .filter(|_| ty == Type::Real)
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

    fn check_settable(&self, v: &Variable) -> Result<(), FmuError> {
        let ok = match v.causality {
            Causality::Input => true,
            Causality::Parameter => match self.machine {
                MachineState::Instantiated | MachineState::InitializationMode => {
                    v.initial == Some(Initial::Exact)
                }
                _ => v.variability == Variability::Tunable,
            },
            _ => false,
        };
        if ok {
            return Ok(());
        }
        Err(FmuError::NotSettable {
            name: v.name.clone(),
            state: self.machine.name(),
            reason:
                "only inputs and (tunable) parameters can be set; outputs and locals are computed",
        })
    }

    fn set_one(&mut self, access: Access, name: &str, x: f64) -> Result<(), FmuError> {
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
                    state: self.machine.name(),
                    reason: "it is computed by the controller",
                })
            }
        }
        self.settings.tuning = tuning;
        Ok(())
    }
}

impl Model for PidInstance {
    fn logger(&mut self) -> &mut Logger {
        &mut self.logger
    }
    fn machine(&self) -> MachineState {
        self.machine
    }
    fn interface(&self) -> Interface {
        Interface::CoSimulation
    }
    fn enter_error(&mut self) {
        self.machine = MachineState::Error;
    }

    /// Back to instantiated with the default tuning (saved FMU states stay
    /// valid).
    fn reset(&mut self) -> Result<Fmi2Status, FmuError> {
        self.settings = Settings::default();
        self.running = None;
        self.machine = MachineState::Instantiated;
        self.logger.info(
            Category::Events,
            "fmi2Reset: back to instantiated with the defaults",
        );
        Ok(Fmi2Status::Ok)
    }

    /// The tolerance is not used (the controller integrates nothing but a
    /// sum); start and stop time are checked and kept.
    fn setup_experiment(
        &mut self,
        _tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<Fmi2Status, FmuError> {
        check_experiment_times(start_time, stop_time)?;
        self.settings.start_time = start_time;
        self.settings.stop_time = stop_time;
        Ok(Fmi2Status::Ok)
    }

    fn enter_initialization_mode(&mut self) -> Result<Fmi2Status, FmuError> {
        self.machine = MachineState::InitializationMode;
        Ok(Fmi2Status::Ok)
    }

    /// Starts the controller at the start time with empty memory.
    fn exit_initialization_mode(&mut self) -> Result<Fmi2Status, FmuError> {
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
        self.machine = MachineState::StepComplete;
        self.logger.info(
            Category::Events,
            &format!(
                "fmi2ExitInitializationMode: sampling from t = {}",
                self.settings.start_time
            ),
        );
        Ok(Fmi2Status::Ok)
    }

    fn terminate(&mut self) -> Result<Fmi2Status, FmuError> {
        self.machine = MachineState::Terminated;
        self.logger.info(Category::Events, "fmi2Terminate");
        Ok(Fmi2Status::Ok)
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

    fn set(
        &mut self,
        vrs: &[u32],
        ty: Type,
        values: &mut dyn Iterator<Item = Value>,
    ) -> Result<Fmi2Status, FmuError> {
        for (&vr, value) in vrs.iter().zip(values) {
            let v = self.variable(vr, ty)?;
            self.check_settable(v)?;
            let (access, name) = (v.access, v.name.clone());
            let Value::Real(x) = value else {
                // Every row is Real and `variable` matched the type.
                return Err(FmuError::UnknownValueReference { vr, ty: ty.name() });
            };
            self.set_one(access, &name, x)?;
        }
        Ok(Fmi2Status::Ok)
    }

    fn get_fmu_state(&mut self, slot: &mut Fmi2FmuState) -> Result<(), FmuError> {
        let saved = Saved {
            machine: self.machine,
            settings: self.settings,
            running: self.running,
        };
        self.saved.save_into(slot, saved)
    }

    fn set_fmu_state(&mut self, state: Fmi2FmuState) -> Result<Fmi2Status, FmuError> {
        let saved = *self.saved.get(state)?;
        saved.check()?;
        self.machine = saved.machine;
        self.settings = saved.settings;
        self.running = saved.running;
        self.logger.info(
            Category::Events,
            &format!(
                "fmi2SetFMUstate: state {} at t = {}",
                self.machine.name(),
                self.time()
            ),
        );
        Ok(Fmi2Status::Ok)
    }

    fn free_fmu_state(&mut self, state: Fmi2FmuState) -> bool {
        self.saved.release(state)
    }

    fn serialize_fmu_state(&mut self, state: Fmi2FmuState) -> Result<Vec<u8>, FmuError> {
        self.saved.serialize(state, &self.guid)
    }

    fn deserialize_fmu_state(&mut self, bytes: &[u8]) -> Result<Fmi2FmuState, FmuError> {
        self.saved.deserialize(bytes, &self.guid)
    }

    /// One sample: the memory moves over `h` from the inputs as set now.
    /// Refused: a non-finite or non-positive `h`, one too small to move
    /// the time, a wrong communication point, a step past the stop time.
    fn do_step(&mut self, current: f64, h: f64) -> Result<Fmi2Status, FmuError> {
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
        Ok(Fmi2Status::Ok)
    }

    fn set_input_derivatives(
        &mut self,
        _vrs: &[u32],
        _orders: &[i32],
        _values: &[f64],
    ) -> Result<Fmi2Status, FmuError> {
        Err(FmuError::Unsupported(
            "canInterpolateInputs is false: TRMS_PID samples its inputs at communication points",
        ))
    }

    fn last_successful_time(&self) -> f64 {
        self.time()
    }
}

/// Instances may run on different threads (FMI 2.0 section 2.1.5).
const _: fn() = || {
    fn send<T: Send>() {}
    send::<PidInstance>();
};
