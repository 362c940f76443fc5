//! FMU states (FMI 2.0 section 2.1.8): a saved copy of an instance, and
//! its serialized byte form.
//!
//! A saved state is plain data (no pointers): the interface, the state
//! machine, the settings, and the simulation's [`Snapshot`] (CS), the full
//! model's [`FullSnapshot`] (CS, `model = full`: 61 states and the
//! integrator's memory) or the time and continuous state (ME). Restoring
//! it rebuilds the simulation with `Simulation::restore` or
//! `FullRun::restore`, which reproduce the trajectory to the last bit, or
//! the ME plant from the settings.
//!
//! Byte format, version 8 (7 before the full model's integrator kept its
//! Jacobian; a version-7 state is refused by its version): the envelope of [`super::bytes`] (magic
//! `TRMSFMU\0`, version, GUID, length, FNV-1a checksum) around the payload
//! of [`Saved::write`], every number little-endian.

use thiserror::Error;

use crate::plant::{Effects, Inputs, Plant, State, PARAMETERS, STATES};
use crate::simulation::{InputSignal, Simulation, SimulationError, Snapshot, SplitStage};
use crate::solver::{DenseStep, IntegratorMemory, KeptJacobian, Statistics};

use super::bytes::{seal, unseal, Reader, Writer};
use super::full_model::{FullRun, FullSnapshot};
use super::machine::{Interface, MachineState, Standard};
use super::model_exchange::Continuous;
use super::trms::{Running, Settings};
use crate::bond_graph::trms::{
    FullState, KeptIteration, Lookahead, PadValues, FULL_STATES, PAD_PARAMETERS,
};
use crate::variables::ModelKind;

/// The magic at the start of a serialized state.
pub const MAGIC: [u8; 8] = *b"TRMSFMU\0";
/// The format version written (and the only one read).
pub const FORMAT_VERSION: u32 = 8;

/// Why a saved or serialized state is refused.
#[derive(Error, Debug, Clone, PartialEq)]
pub enum FmuStateError {
    /// The FMUstate pointer is none this instance handed out.
    #[error("the FMUstate {0:#x} was not created by this instance (or was freed)")]
    Foreign(usize),
    /// The bytes end too early or have bytes left over.
    #[error("serialized FMU state: {0}")]
    Length(String),
    /// Not a TRMS FMU state.
    #[error("serialized FMU state: bad magic (not a TRMS FMU state)")]
    Magic,
    /// Saved through the other standard's instance.
    #[error("serialized FMU state: it was saved by an {saved} instance and cannot be restored into an {instance} one (their state machines differ)")]
    OtherStandard {
        /// The standard of the instance that saved it.
        saved: &'static str,
        /// This instance's standard.
        instance: &'static str,
    },
    /// Another format version.
    #[error("serialized FMU state: format version {0} is not the one this FMU reads")]
    Version(u32),
    /// From another model (interface).
    #[error("serialized FMU state: it belongs to the model with GUID {0}")]
    Guid(String),
    /// The checksum does not match: corrupted bytes.
    #[error("serialized FMU state: checksum mismatch (corrupted)")]
    Checksum,
    /// A value that no state can have.
    #[error("FMU state: {0}")]
    Invalid(String),
    /// The simulation refused the snapshot.
    #[error("FMU state: {0}")]
    Simulation(#[from] SimulationError),
    /// The full model refused the snapshot.
    #[error("FMU state: {0}")]
    Full(#[from] super::full_model::FullModelError),
}

/// A saved instance state (what an fmi2FMUstate points to).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Saved {
    /// The interface of the instance that saved it.
    pub interface: Interface,
    /// The state machine's state.
    pub machine: MachineState,
    /// The settings.
    pub settings: Settings,
    /// CS: the simulation, once initialized.
    pub snapshot: Option<Snapshot>,
    /// ME: the time and the continuous state, once initialized.
    pub continuous: Option<(f64, State)>,
    /// CS with `model = full`: the full model, once initialized.
    pub full: Option<FullSnapshot>,
}

fn effects(bits: u16) -> Result<Effects, FmuStateError> {
    Effects::from_bits(bits).map_err(|e| FmuStateError::Invalid(e.to_string()))
}

impl Saved {
    /// Checks the state and rebuilds its simulation (CS), full model (CS)
    /// or continuous state (ME), if any: every value is validated, since a
    /// state may come from bytes.
    pub fn check(&self) -> Result<Running, FmuStateError> {
        self.settings.validate().map_err(FmuStateError::Invalid)?;
        let invalid = |why: &str| {
            Err(FmuStateError::Invalid(format!(
                "{} state {} {why}",
                self.interface.name(),
                self.machine.name()
            )))
        };
        if self
            .machine
            .interface()
            .is_some_and(|i| i != self.interface)
        {
            return invalid("belongs to the other interface");
        }
        let running = self.snapshot.is_some() || self.continuous.is_some() || self.full.is_some();
        let error = self.machine == MachineState::Error;
        if !error && running != self.machine.is_running() {
            return invalid(if running {
                "with a running model"
            } else {
                "without a running model"
            });
        }
        let full_model = self.settings.model == ModelKind::Full;
        if full_model && self.interface == Interface::ModelExchange {
            return invalid("with model = full (Model Exchange runs the reduced model only)");
        }
        if (full_model && self.snapshot.is_some()) || (!full_model && self.full.is_some()) {
            return invalid("with the other model's simulation");
        }
        match (self.interface, &self.snapshot, &self.continuous) {
            (Interface::CoSimulation, Some(s), None) => {
                Ok(Running::Reduced(Simulation::restore(s)?))
            }
            (Interface::CoSimulation, None, None) => Ok(match &self.full {
                Some(f) => Running::Full(Box::new(FullRun::restore(
                    &self.settings.config,
                    self.settings.tolerance,
                    f,
                )?)),
                None => Running::Nothing,
            }),
            (Interface::ModelExchange, None, Some((t, x))) => {
                let config = &self.settings.config;
                let plant =
                    Plant::new(config.parameters, config.effects).map_err(SimulationError::from)?;
                Ok(Running::Continuous(
                    Continuous::restore(plant, *t, *x).map_err(SimulationError::from)?,
                ))
            }
            (Interface::ModelExchange, None, None) => Ok(Running::Nothing),
            _ => invalid("with the other interface's model"),
        }
    }

    /// The payload: machine state code (u8); the settings (parameter count
    /// u32 and values f64 in table order, effect bits u16, the four pad
    /// values f64 of `PAD_PARAMETERS` (since version 7), tolerance,
    /// start_at_rest u8, initial pitch and yaw, inputs, slopes, start time,
    /// stop time defined u8 and value); snapshot present u8, and then the
    /// snapshot (parameters as above, effect bits, rtol, time, the 8
    /// states, input values, slopes, reference time, the Rodas4 and then the
    /// exponential split's memory, each next/previous step and previous
    /// error, the split's last stage present u8 and then its 8 rates, 2
    /// currents and 2 commands, the 5 statistics counters
    /// u64, input-changed u8, internal step past the time present u8 and
    /// then its t0, t1 and 4 x 8 values x0, x1, d2, d3); the interface
    /// (u8, 0 ME, 1 CS), continuous state present u8, and then the time
    /// and the 8 states. Format version 2 added the pending step and
    /// input-changed fields, version 3 the interface and the ME state,
    /// version 4 the exponential split's memory and last stage; then
    /// (version 5) the model (u8, 0 reduced, 1 full), full snapshot
    /// present u8, and then its time, 61 states, the two commands as set
    /// and Rodas4's memory (next step, previous step, previous error);
    /// version 6 added after them the full model's input-changed u8 and
    /// internal step past the time present u8, then its t0, t1 and 4 x 61
    /// values x0, x1, d2, d3; version 7 the pad values (above) and, after
    /// the full snapshot's internal step, its two input slopes and the
    /// inputs' reference time; version 8 after them the full model's
    /// W-method memory (next step, previous step, previous error), its
    /// kept Jacobian present u8, and then its time, 61 states, factored
    /// step f64, age u32, serial u64 and the two commands it was evaluated
    /// with (ROS34PW2 reuses it across steps: a restored run evaluates it
    /// again there, bit for bit).
    fn write(&self, w: &mut Writer) {
        w.u8(self.machine as u8);
        let s = &self.settings;
        write_parameters(w, &s.config.parameters);
        w.u16(s.config.effects.bits());
        for spec in &PAD_PARAMETERS {
            w.f64((spec.get)(&s.config.pads));
        }
        w.f64(s.tolerance);
        w.bool(s.start_at_rest);
        for x in [
            s.initial_pitch,
            s.initial_yaw,
            s.inputs[0],
            s.inputs[1],
            s.slopes[0],
            s.slopes[1],
            s.start_time,
        ] {
            w.f64(x);
        }
        w.bool(s.stop_time.is_some());
        w.f64(s.stop_time.unwrap_or(0.0));
        w.bool(self.snapshot.is_some());
        if let Some(n) = &self.snapshot {
            write_parameters(w, &n.parameters);
            w.u16(n.effects.bits());
            w.f64(n.rtol);
            w.f64(n.time);
            write_state(w, &n.state);
            let i = &n.input;
            for x in [i.value.um, i.value.ut, i.slope[0], i.slope[1], i.t_ref] {
                w.f64(x);
            }
            for m in [&n.integrator, &n.split] {
                for x in [m.next_step, m.previous_step, m.previous_error] {
                    w.f64(x);
                }
            }
            w.bool(n.split_stage.is_some());
            if let Some(st) = &n.split_stage {
                write_state(w, &st.rates);
                for x in [st.currents[0], st.currents[1], st.input.um, st.input.ut] {
                    w.f64(x);
                }
            }
            let c = &n.statistics;
            for x in [
                c.steps,
                c.rejected,
                c.rhs_evaluations,
                c.jacobian_evaluations,
                c.lu_decompositions,
            ] {
                w.u64(x);
            }
            w.bool(n.input_changed);
            w.bool(n.ahead.is_some());
            if let Some(a) = &n.ahead {
                w.f64(a.t0);
                w.f64(a.t1);
                for v in [&a.x0, &a.x1, &a.d2, &a.d3] {
                    write_state(w, v);
                }
            }
        }
        w.u8(match self.interface {
            Interface::ModelExchange => 0,
            Interface::CoSimulation => 1,
        });
        w.bool(self.continuous.is_some());
        if let Some((t, x)) = &self.continuous {
            w.f64(*t);
            write_state(w, x);
        }
        w.u8(match self.settings.model {
            ModelKind::Reduced => 0,
            ModelKind::Full => 1,
        });
        w.bool(self.full.is_some());
        if let Some(f) = &self.full {
            w.f64(f.time);
            for x in f.state.iter() {
                w.f64(*x);
            }
            let m = &f.memory;
            for x in [
                f.input.value.um,
                f.input.value.ut,
                m.next_step,
                m.previous_step,
                m.previous_error,
            ] {
                w.f64(x);
            }
            w.bool(f.lookahead.input_changed);
            w.bool(f.lookahead.ahead.is_some());
            if let Some(a) = &f.lookahead.ahead {
                w.f64(a.t0);
                w.f64(a.t1);
                for v in [&a.x0, &a.x1, &a.d2, &a.d3] {
                    for x in v.iter() {
                        w.f64(*x);
                    }
                }
            }
            for x in [f.input.slope[0], f.input.slope[1], f.input.t_ref] {
                w.f64(x);
            }
            let m = &f.lookahead.changing_memory;
            for x in [m.next_step, m.previous_step, m.previous_error] {
                w.f64(x);
            }
            w.bool(f.lookahead.jacobian.is_some());
            if let Some(k) = &f.lookahead.jacobian {
                w.f64(k.jacobian.t);
                for x in k.jacobian.x.iter() {
                    w.f64(*x);
                }
                w.f64(k.jacobian.factored_step);
                w.u32(k.jacobian.age);
                w.u64(k.jacobian.serial);
                w.f64(k.inputs[0]);
                w.f64(k.inputs[1]);
            }
        }
    }

    fn read(r: &mut Reader) -> Result<Saved, FmuStateError> {
        let code = r.u8()?;
        let machine = *MachineState::ALL
            .get(usize::from(code))
            .ok_or_else(|| FmuStateError::Invalid(format!("state machine code {code}")))?;
        let mut settings = Settings {
            config: crate::config::Config {
                parameters: read_parameters(r)?,
                effects: effects(r.u16()?)?,
                pads: read_pads(r)?,
            },
            tolerance: r.f64()?,
            start_at_rest: r.bool()?,
            initial_pitch: 0.0,
            initial_yaw: 0.0,
            inputs: [0.0; 2],
            slopes: [0.0; 2],
            start_time: 0.0,
            stop_time: None,
            model: ModelKind::Reduced,
        };
        settings.initial_pitch = r.f64()?;
        settings.initial_yaw = r.f64()?;
        settings.inputs = [r.f64()?, r.f64()?];
        settings.slopes = [r.f64()?, r.f64()?];
        settings.start_time = r.f64()?;
        let stop_defined = r.bool()?;
        let stop = r.f64()?;
        settings.stop_time = stop_defined.then_some(stop);
        let snapshot = if r.bool()? {
            let parameters = read_parameters(r)?;
            let effects = effects(r.u16()?)?;
            let rtol = r.f64()?;
            let time = r.f64()?;
            let state = read_state(r)?;
            let input = InputSignal {
                value: Inputs {
                    um: r.f64()?,
                    ut: r.f64()?,
                },
                slope: [r.f64()?, r.f64()?],
                t_ref: r.f64()?,
            };
            let mut memory = || -> Result<IntegratorMemory, FmuStateError> {
                Ok(IntegratorMemory {
                    next_step: r.f64()?,
                    previous_step: r.f64()?,
                    previous_error: r.f64()?,
                })
            };
            let integrator = memory()?;
            let split = memory()?;
            let split_stage = if r.bool()? {
                Some(SplitStage {
                    rates: read_state(r)?,
                    currents: [r.f64()?, r.f64()?],
                    input: Inputs {
                        um: r.f64()?,
                        ut: r.f64()?,
                    },
                })
            } else {
                None
            };
            let statistics = Statistics {
                steps: r.u64()?,
                rejected: r.u64()?,
                rhs_evaluations: r.u64()?,
                jacobian_evaluations: r.u64()?,
                lu_decompositions: r.u64()?,
            };
            let input_changed = r.bool()?;
            let ahead = if r.bool()? {
                Some(DenseStep {
                    t0: r.f64()?,
                    t1: r.f64()?,
                    x0: read_state(r)?,
                    x1: read_state(r)?,
                    d2: read_state(r)?,
                    d3: read_state(r)?,
                })
            } else {
                None
            };
            Some(Snapshot {
                parameters,
                effects,
                rtol,
                time,
                state,
                input,
                integrator,
                split,
                split_stage,
                statistics,
                ahead,
                input_changed,
            })
        } else {
            None
        };
        let interface = match r.u8()? {
            0 => Interface::ModelExchange,
            1 => Interface::CoSimulation,
            b => return Err(FmuStateError::Invalid(format!("interface code {b}"))),
        };
        let continuous = if r.bool()? {
            Some((r.f64()?, read_state(r)?))
        } else {
            None
        };
        let code = r.u8()?;
        settings.model = *ModelKind::ALL
            .get(usize::from(code))
            .ok_or_else(|| FmuStateError::Invalid(format!("model code {code}")))?;
        let full = if r.bool()? {
            let time = r.f64()?;
            let read_full = |r: &mut Reader| -> Result<FullState, FmuStateError> {
                let mut state = FullState::zeros();
                for k in 0..FULL_STATES {
                    state[k] = r.f64()?;
                }
                Ok(state)
            };
            let state = read_full(r)?;
            let commanded = [r.f64()?, r.f64()?];
            let memory = IntegratorMemory {
                next_step: r.f64()?,
                previous_step: r.f64()?,
                previous_error: r.f64()?,
            };
            let input_changed = r.bool()?;
            let ahead = if r.bool()? {
                Some(DenseStep {
                    t0: r.f64()?,
                    t1: r.f64()?,
                    x0: read_full(r)?,
                    x1: read_full(r)?,
                    d2: read_full(r)?,
                    d3: read_full(r)?,
                })
            } else {
                None
            };
            let input = InputSignal {
                value: Inputs {
                    um: commanded[0],
                    ut: commanded[1],
                },
                slope: [r.f64()?, r.f64()?],
                t_ref: r.f64()?,
            };
            let changing_memory = IntegratorMemory {
                next_step: r.f64()?,
                previous_step: r.f64()?,
                previous_error: r.f64()?,
            };
            let jacobian = if r.bool()? {
                Some(KeptIteration {
                    jacobian: KeptJacobian {
                        t: r.f64()?,
                        x: read_full(r)?,
                        factored_step: r.f64()?,
                        age: r.u32()?,
                        serial: r.u64()?,
                    },
                    inputs: [r.f64()?, r.f64()?],
                })
            } else {
                None
            };
            Some(FullSnapshot {
                time,
                state,
                input,
                memory,
                lookahead: Lookahead {
                    ahead,
                    input_changed,
                    changing_memory,
                    jacobian,
                },
            })
        } else {
            None
        };
        Ok(Saved {
            interface,
            machine,
            settings,
            snapshot,
            continuous,
            full,
        })
    }

    /// The serialized bytes, for the model with `guid`, in `standard`'s
    /// envelope.
    pub fn serialize(&self, guid: &str, standard: Standard) -> Vec<u8> {
        let mut payload = Writer(Vec::new());
        self.write(&mut payload);
        seal(&MAGIC, standard, FORMAT_VERSION, guid, &payload.0)
    }

    /// Reads and checks serialized bytes: magic, version, GUID, lengths,
    /// checksum, then every value (see [`Saved::check`]).
    pub fn deserialize(
        bytes: &[u8],
        guid: &str,
        standard: Standard,
    ) -> Result<Saved, FmuStateError> {
        let payload = unseal(bytes, &MAGIC, standard, FORMAT_VERSION, guid)?;
        let mut r = Reader::new(payload);
        let saved = Saved::read(&mut r)?;
        r.finish()?;
        if !saved.machine.belongs_to(standard) {
            return Err(FmuStateError::Invalid(format!(
                "state machine code {}",
                saved.machine as u8
            )));
        }
        saved.check()?;
        Ok(saved)
    }
}

fn write_parameters(w: &mut Writer, p: &crate::plant::Parameters) {
    // The table has 60 rows: the cast cannot truncate.
    w.u32(PARAMETERS.len() as u32);
    for spec in PARAMETERS {
        w.f64((spec.get)(p));
    }
}

/// Eight f64 values: a state vector (or a vector of the same size).
fn write_state(w: &mut Writer, v: &State) {
    for x in v.iter() {
        w.f64(*x);
    }
}

/// Reads what [`write_state`] wrote.
fn read_state(r: &mut Reader) -> Result<State, FmuStateError> {
    let mut state = State::zeros();
    for k in 0..STATES {
        state[k] = r.f64()?;
    }
    Ok(state)
}

/// The four pad values of [`PAD_PARAMETERS`], in order (checked by
/// [`Settings::validate`]).
fn read_pads(r: &mut Reader) -> Result<PadValues, FmuStateError> {
    let mut pads = PadValues::default();
    for spec in &PAD_PARAMETERS {
        (spec.set)(&mut pads, r.f64()?);
    }
    Ok(pads)
}

fn read_parameters(r: &mut Reader) -> Result<crate::plant::Parameters, FmuStateError> {
    let n = r.u32()? as usize;
    if n != PARAMETERS.len() {
        return Err(FmuStateError::Invalid(format!(
            "{n} parameters, this FMU has {}",
            PARAMETERS.len()
        )));
    }
    let mut p = crate::plant::Parameters::default();
    for spec in PARAMETERS {
        (spec.set)(&mut p, r.f64()?);
    }
    Ok(p)
}

impl super::model::SavedState for Saved {
    fn serialize(&self, guid: &str, standard: Standard) -> Vec<u8> {
        Saved::serialize(self, guid, standard)
    }
    fn deserialize(bytes: &[u8], guid: &str, standard: Standard) -> Result<Saved, FmuStateError> {
        Saved::deserialize(bytes, guid, standard)
    }
}
