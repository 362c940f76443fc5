//! The TRMS plant as a [`Model`] of the generic instance: the model's
//! settings before initialization, the running [`Running`] model after it
//! (the [`Simulation`] of CS with `model = reduced`, the [`FullRun`] of CS
//! with `model = full`, or the [`Continuous`] state of ME), the Get/Set
//! dispatch of the variables table, the FMU states, the directional
//! derivatives. The state machine, the settability rule and the FMU-state
//! bookkeeping are the generic instance's ([`super::instance`]); no C here.
//!
//! Choices, each documented where it is made:
//! - The FMU's time is its own: DoStep advances it by exactly h from
//!   where it is (`Simulation::step`), and `currentCommunicationPoint` is
//!   only checked against it within [`time_tolerance`], so a master's
//!   accumulated rounding is tolerated but never fed into the model.
//! - A Co-Simulation instance integrates up to |t| = [`MAX_SIMULATED_TIME`]
//!   (1e8 s): later start, stop or step-end times are refused with the
//!   reason, since the resolution of time there is too coarse for the
//!   integrator's steps after an input jump.
//! - SetReal of inputs that are already held at the values set, and
//!   GetReal of states and inputs, take a direct path (a table lookup
//!   and a comparison or a copy per value); everything else takes the
//!   checked one, with the same answers.
//! - A new SetReal of an input resets that input's slope to 0: the
//!   derivatives of fmi2SetRealInputDerivatives hold for the step that
//!   follows them (FMI 2.0 section 4.2.1), and a master that interpolates
//!   sets them again before every step.

use crate::config::Config;
use crate::plant::interface::{clamp_command, COMMAND_LIMIT};
use crate::plant::{Effect, Inputs, Plant, State, OUTPUTS, OUTPUT_NAMES, PARAMETERS, STATES};
use crate::simulation::{Simulation, TOLERANCE_RANGE};
use crate::variables::model_description::guid;
use crate::variables::{
    table, Access, Causality, Defaults, ModelKind, Type, Value, Variable, INPUT_NAMES,
};

use super::error::FmuError;
use super::fmu_state::Saved;
use super::full_model::FullRun;
use super::logging::{Category, Logger};
use super::machine::{Interface, MachineState};
use super::model::{Model, SetContext};
use super::model_exchange::{Continuous, CONTINUOUS_STATES};
use super::types::Fmi2Status;

/// Everything of an instance besides the running simulation: the
/// parameters set so far, the inputs before initialization, the
/// experiment. Plain data, saved as it is in FMU states.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Parameters and effect switches (mirrors the simulation's once running).
    pub config: Config,
    /// Relative tolerance.
    pub tolerance: f64,
    /// Start at the computed rest state.
    pub start_at_rest: bool,
    /// Initial pitch otherwise, rad.
    pub initial_pitch: f64,
    /// Initial yaw otherwise, rad.
    pub initial_yaw: f64,
    /// Commands as set before initialization, V (unclamped).
    pub inputs: [f64; 2],
    /// Their slopes, V/s.
    pub slopes: [f64; 2],
    /// fmi2SetupExperiment's startTime.
    pub start_time: f64,
    /// fmi2SetupExperiment's stopTime, if defined.
    pub stop_time: Option<f64>,
    /// The structural parameter `model`.
    pub model: ModelKind,
}

impl Settings {
    /// The settings right after instantiation.
    pub fn new(defaults: &Defaults) -> Settings {
        Settings {
            config: defaults.config,
            tolerance: defaults.tolerance,
            start_at_rest: defaults.start_at_rest,
            initial_pitch: defaults.initial_pitch,
            initial_yaw: defaults.initial_yaw,
            inputs: [0.0; 2],
            slopes: [0.0; 2],
            start_time: 0.0,
            stop_time: None,
            model: defaults.model,
        }
    }

    /// The initial state of `plant` these settings ask for.
    pub fn initial_state(&self, plant: &Plant) -> State {
        if self.start_at_rest {
            plant.rest_state()
        } else {
            plant.state_at_rest(self.initial_pitch, self.initial_yaw)
        }
    }

    /// Checks every value (for restored states: a byte string may lie).
    pub fn validate(&self) -> Result<(), String> {
        for spec in PARAMETERS {
            let v = (spec.get)(&self.config.parameters);
            if !spec.bound.admits(v) {
                return Err(format!(
                    "parameter {} = {v} is not {}",
                    spec.name,
                    spec.bound.describe()
                ));
            }
        }
        let (lo, hi) = TOLERANCE_RANGE;
        if !(self.tolerance >= lo && self.tolerance <= hi) {
            return Err(format!(
                "tolerance {} is outside [1e-12, 1e-2]",
                self.tolerance
            ));
        }
        let reals = [
            ("initial_pitch", self.initial_pitch),
            ("initial_yaw", self.initial_yaw),
            ("Um", self.inputs[0]),
            ("Ut", self.inputs[1]),
            ("der(Um)", self.slopes[0]),
            ("der(Ut)", self.slopes[1]),
            ("start time", self.start_time),
            ("stop time", self.stop_time.unwrap_or(0.0)),
        ];
        match reals.iter().find(|(_, v)| !v.is_finite()) {
            Some((name, v)) => Err(format!("{name} = {v} is not finite")),
            None => Ok(()),
        }
    }
}

/// The relative tolerance of communication-point comparisons:
/// 1e-9 max(1, |t|) (a master adding 1e6 steps of 0.01 s accumulates
/// about 1e-10 relative error; a wrong point is off by a whole step).
pub fn time_tolerance(t: f64) -> f64 {
    1e-9 * t.abs().max(1.0)
}

/// Refuses an fmi2SetupExperiment whose startTime is not finite or whose
/// stopTime is not finite or lies before startTime (both models' rule).
pub fn check_experiment_times(start_time: f64, stop_time: Option<f64>) -> Result<(), FmuError> {
    if !start_time.is_finite() {
        return Err(FmuError::InvalidArgument(format!(
            "startTime {start_time} is not finite"
        )));
    }
    if let Some(stop) = stop_time {
        if !(stop.is_finite() && stop >= start_time) {
            return Err(FmuError::InvalidArgument(format!(
                "stopTime {stop} is refused: it must be finite and >= startTime {start_time}"
            )));
        }
    }
    Ok(())
}

/// Refuses an fmi2DoStep(current, h) from the FMU's time `t` whose
/// communication point is not `t` (within [`time_tolerance`]) or that ends
/// past the stop time (both models' rule).
pub fn check_step_point(t: f64, current: f64, h: f64, stop: Option<f64>) -> Result<(), FmuError> {
    if !(current.is_finite() && (current - t).abs() <= time_tolerance(t)) {
        return Err(FmuError::InvalidArgument(format!(
            "currentCommunicationPoint {current} is not the FMU's time {t} (tolerance {:e})",
            time_tolerance(t)
        )));
    }
    if let Some(stop) = stop {
        if t + h > stop + time_tolerance(stop) {
            return Err(FmuError::InvalidArgument(format!(
                "a step of {h} s from {t} s ends past the stopTime {stop} s of fmi2SetupExperiment"
            )));
        }
    }
    Ok(())
}

/// The longest communication step: with held inputs the integrator's
/// steps are capped at [`crate::simulation::MAX_LOOKAHEAD_STEP`] (0.1 s)
/// and one call may take 10^6 of them, so a longer step would run for
/// seconds and then fail; it is refused at once instead.
pub const MAX_COMMUNICATION_STEP: f64 = 1e5;

/// What an instance is running: nothing before fmi2ExitInitializationMode
/// (and after fmi2Reset), then exactly one model, chosen by the interface
/// and the structural parameter `model`.
///
/// The reduced simulation, the hot path of every fmi2DoStep, is held
/// inline (one instance has one `Running`, inside the heap-allocated
/// component, so the size difference costs nothing); the full model,
/// many times larger, is boxed.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
pub enum Running {
    /// Not initialized: the settings are all there is.
    Nothing,
    /// CS, `model = reduced`: the simulation of the 8-state plant.
    Reduced(Simulation),
    /// CS, `model = full`: the 61-state model.
    Full(Box<FullRun>),
    /// ME: the continuous state the importer integrates.
    Continuous(Continuous),
}

/// The largest |time| a Co-Simulation instance integrates to: 1e8 s
/// (about three years). The integrator's smallest step is a few ulps of
/// t, and after an input jump it needs steps of about 1e-6 s (the
/// armature currents' time constants); the spacing of doubles grows with
/// |t| (1.5e-8 s at 1e8 s, 6e-8 s at 5e8 s, 1.2e-7 s at 1e9 s), and from
/// a few 1e8 s on a jump of Um fails the step ("step size too small").
/// The model is time-invariant, so nothing is lost by starting an
/// experiment near 0; fmi2SetupExperiment and fmi2DoStep refuse times
/// beyond this bound with that reason instead of failing inside the solver.
pub const MAX_SIMULATED_TIME: f64 = 1e8;

/// Refuses a time beyond [`MAX_SIMULATED_TIME`] (`what` names it).
fn check_simulated_time(what: &str, t: f64) -> Result<(), FmuError> {
    if t.abs() > MAX_SIMULATED_TIME {
        return Err(FmuError::InvalidArgument(format!(
            "{what} {t:e} s is refused: beyond |t| = {MAX_SIMULATED_TIME:e} s the resolution of time ({:e} s there) is too coarse for the integrator's steps after an input change; the model is time-invariant, so start the experiment nearer t = 0",
            f64::EPSILON * t.abs()
        )));
    }
    Ok(())
}

/// What the fast paths of fmi2GetReal and fmi2SetReal need of a row,
/// by value reference: a Real input or state (read or compared
/// directly), or anything else (the checked path).
#[derive(Clone, Copy, Debug)]
enum RealSlot {
    /// Command `k`.
    Input(usize),
    /// Continuous state `k`.
    State(usize),
    /// Another row, or not a Real.
    Other,
}

/// The [`RealSlot`] of every row of `variables`, in value-reference order.
fn real_slots(variables: &[Variable]) -> Vec<RealSlot> {
    variables
        .iter()
        .map(|v| match (v.ty, v.access) {
            (Type::Real, Access::Input(k)) => RealSlot::Input(k),
            (Type::Real, Access::State(k)) => RealSlot::State(k),
            _ => RealSlot::Other,
        })
        .collect()
}

/// The TRMS plant behind an instance.
#[derive(Debug)]
pub struct Trms {
    defaults: Defaults,
    variables: Vec<Variable>,
    real_slots: Vec<RealSlot>,
    interface: Interface,
    settings: Settings,
    running: Running,
    guid: String,
}

impl Trms {
    /// The plant of an instance of `interface`, with `config` as its
    /// defaults.
    pub fn new(config: Config, interface: Interface) -> Trms {
        let defaults = Defaults::new(config);
        let variables = table();
        Trms {
            settings: Settings::new(&defaults),
            defaults,
            real_slots: real_slots(&variables),
            variables,
            interface,
            running: Running::Nothing,
            guid: guid(),
        }
    }

    /// The running simulation's time (CS).
    fn simulated_time(&self) -> Result<f64, FmuError> {
        // In stepComplete the simulation exists (built on leaving
        // initialization, kept by every path into stepComplete).
        match &self.running {
            Running::Reduced(sim) => Ok(sim.time()),
            Running::Full(full) => Ok(full.time()),
            Running::Nothing | Running::Continuous(_) => Err(FmuError::InvalidArgument(
                "the instance has no simulation (not initialized)".into(),
            )),
        }
    }

    /// The simulated time (the start time before initialization).
    pub fn time(&self) -> f64 {
        match &self.running {
            Running::Reduced(sim) => sim.time(),
            Running::Continuous(c) => c.time,
            Running::Full(full) => full.time(),
            Running::Nothing => self.settings.start_time,
        }
    }

    /// Runs `f` on the plant, the state and the (clamped) commands now:
    /// the simulation's (CS), the importer's (ME), the reduced plant at
    /// the full model's equivalent state (CS, `model = full`), or before
    /// initialization the initial state the settings ask for.
    fn at_point<R>(&self, f: impl FnOnce(&Plant, &State, &Inputs) -> R) -> Result<R, FmuError> {
        match &self.running {
            Running::Reduced(sim) => return Ok(f(sim.plant(), sim.state(), &sim.inputs())),
            Running::Full(full) => {
                return Ok(f(full.plant(), &full.equivalent_state(), &full.inputs()))
            }
            Running::Continuous(c) => return Ok(f(&c.plant, &c.state, &self.commands())),
            Running::Nothing => {}
        }
        let u = self.commands();
        let s = &self.settings;
        let plant = Plant::new(s.config.parameters, s.config.effects)?;
        Ok(f(&plant, &s.initial_state(&plant), &u))
    }

    /// The commands as set (before clamping) now.
    fn commanded(&self) -> [f64; 2] {
        match &self.running {
            Running::Reduced(sim) => current_signal(sim).0,
            Running::Full(full) => full.commanded(),
            Running::Nothing | Running::Continuous(_) => self.settings.inputs,
        }
    }

    /// The clamped commands of the settings (ME and before initialization).
    fn commands(&self) -> Inputs {
        let [um, ut] = self.settings.inputs.map(|x| clamp_command(x).0);
        Inputs { um, ut }
    }

    /// The row of `vr`, if it has type `ty`.
    pub fn variable(&self, vr: u32, ty: Type) -> Result<&Variable, FmuError> {
        self.variables
            .get(vr as usize)
            .filter(|v| v.ty == ty)
            .ok_or_else(|| FmuError::UnknownValueReference { vr, ty: ty.name() })
    }

    /// Reads the variables `vrs` of type `ty` (fmi2GetReal/Boolean/...),
    /// handing each value to `write` with its position; allocates nothing.
    pub fn get(
        &self,
        vrs: &[u32],
        ty: Type,
        mut write: impl FnMut(usize, Value),
    ) -> Result<(), FmuError> {
        let mut outputs: Option<[f64; OUTPUTS]> = None;
        let mut derivatives: Option<State> = None;
        for (position, &vr) in vrs.iter().enumerate() {
            let v = self.variable(vr, ty)?;
            let s = &self.settings;
            write(
                position,
                match v.access {
                    Access::Input(k) => Value::Real(match &self.running {
                        Running::Reduced(sim) => [sim.inputs().um, sim.inputs().ut][k],
                        _ => clamp_command(self.commanded()[k]).0,
                    }),
                    Access::State(k) => Value::Real(match &self.running {
                        Running::Reduced(sim) => sim.state()[k],
                        Running::Continuous(c) => c.state[k],
                        Running::Full(full) => match full.angle(k) {
                            Some(angle) => angle,
                            None => self.at_point(|_, x, _| x[k])?,
                        },
                        Running::Nothing => self.at_point(|_, x, _| x[k])?,
                    }),
                    Access::Output(k) => {
                        let o = match (outputs, &self.running) {
                            (Some(o), _) => o,
                            (None, Running::Full(full)) => {
                                *outputs.insert(full.plant_outputs().to_array())
                            }
                            (None, _) => *outputs
                                .insert(self.at_point(|p, x, u| p.outputs(x, u).to_array())?),
                        };
                        Value::Real(o[k])
                    }
                    Access::FullOutput(k) => Value::Real(match &self.running {
                        Running::Full(full) => full.extra_outputs()[k],
                        _ => 0.0,
                    }),
                    Access::Model => Value::String(s.model.c_name().into()),
                    Access::Derivative(k) => {
                        let d = match derivatives {
                            Some(d) => d,
                            None => *derivatives.insert(self.at_point(Plant::derivatives)?),
                        };
                        Value::Real(d[k])
                    }
                    Access::Parameter(spec) => Value::Real((spec.get)(&s.config.parameters)),
                    Access::Effect(e) => Value::Boolean(s.config.effects.is_on(e)),
                    Access::Tolerance => Value::Real(s.tolerance),
                    Access::StartAtRest => Value::Boolean(s.start_at_rest),
                    Access::InitialPitch => Value::Real(s.initial_pitch),
                    Access::InitialYaw => Value::Real(s.initial_yaw),
                    Access::RestPitch => {
                        Value::Real(self.at_point(|p, _, _| p.beam().rest_pitch())?)
                    }
                },
            );
        }
        Ok(())
    }

    /// Sets the structural parameter `model` (in instantiated or
    /// initializationMode: `check_settable` has refused every other
    /// state). `full` is refused in a Model-Exchange instance: the number
    /// of continuous states (8) is fixed by modelDescription.xml, and the
    /// full model has 61. Refusing it here, at the fmi2SetString, is the
    /// earliest point and leaves nothing half-built.
    fn set_model(&mut self, text: &str) -> Result<(), FmuError> {
        let Some(kind) = ModelKind::from_name(text) else {
            return Err(FmuError::InvalidArgument(format!(
                "model = '{}' is refused: it must be 'reduced' or 'full'",
                text.escape_debug()
            )));
        };
        if kind == ModelKind::Full && self.interface == Interface::ModelExchange {
            return Err(FmuError::InvalidArgument(
                "model = 'full' is refused in Model Exchange: modelDescription.xml fixes the continuous states at the reduced model's 8, the full model has 61; use a Co-Simulation instance for the full model".into(),
            ));
        }
        if kind == ModelKind::Full && self.settings.slopes != [0.0; 2] {
            return Err(FmuError::InvalidArgument(
                "model = 'full' is refused: input derivatives were set, and the full model holds its inputs over each step".into(),
            ));
        }
        self.settings.model = kind;
        Ok(())
    }

    /// Sets command `k` (already checked finite); its slope returns to 0.
    fn set_input(&mut self, k: usize, x: f64) -> Result<(), FmuError> {
        match &mut self.running {
            Running::Full(full) => {
                let mut u = full.commanded();
                if u[k] != x {
                    u[k] = x;
                    full.set_commands(u);
                }
            }
            Running::Nothing | Running::Continuous(_) => {
                self.settings.inputs[k] = x;
                self.settings.slopes[k] = 0.0;
            }
            Running::Reduced(sim) => {
                let (mut u, mut slope) = current_signal(sim);
                if u[k] == x && slope[k] == 0.0 {
                    // The same held value again (what a master does at
                    // every step for an input that did not change).
                    return Ok(());
                }
                u[k] = x;
                slope[k] = 0.0;
                sim.set_input_slopes(slope[0], slope[1])?;
                sim.set_inputs(u[0], u[1])?;
            }
        }
        Ok(())
    }

    /// Switches an effect; a running model is rebuilt as parts.
    fn set_effect(&mut self, effect: Effect, on: bool, logger: &Logger) -> Result<(), FmuError> {
        let mut effects = self.settings.config.effects;
        effects.set(effect, on);
        let u = self.commands();
        let switched = if on { "on" } else { "off" };
        match &mut self.running {
            Running::Continuous(c) => {
                // ME (eventMode): the plant is rebuilt as parts; a current
                // that becomes a state starts at the quasi-static value it had.
                let plant = Plant::new(self.settings.config.parameters, effects)?;
                c.state = plant.carry_state(&c.plant, &c.state, &u);
                c.plant = plant;
            }
            Running::Full(full) => {
                full.set_effects(&self.settings.config, effects)?;
                let t = full.time();
                logger.info(
                    Category::Events,
                    &format!(
                        "effect {} switched {switched} at t = {t} (full model)",
                        effect.id()
                    ),
                );
            }
            Running::Reduced(sim) => {
                sim.set_effects(effects)?;
                let t = sim.time();
                logger.info(
                    Category::Events,
                    &format!("effect {} switched {switched} at t = {t}", effect.id()),
                );
            }
            Running::Nothing => {}
        }
        self.settings.config.effects = effects;
        Ok(())
    }

    /// The continuous state of an initialized ME instance.
    fn continuous(&mut self) -> Result<&mut Continuous, FmuError> {
        // In eventMode and continuousTimeMode the continuous state exists
        // (built on leaving initialization, kept by every path there).
        match &mut self.running {
            Running::Continuous(c) => Ok(c),
            _ => Err(FmuError::InvalidArgument(
                "the instance has no continuous state (not initialized)".into(),
            )),
        }
    }
}

impl Model for Trms {
    type Access = Access;
    type Saved = Saved;

    fn variables(&self) -> &[Variable] {
        &self.variables
    }

    fn guid(&self) -> &str {
        &self.guid
    }

    /// `model`: FMI 2.0's fixed parameter is FMI 3.0's structural one.
    fn is_structural(&self, v: &Variable) -> bool {
        v.is_structural()
    }

    /// Back to the instance's defaults.
    fn reset(&mut self) {
        self.settings = Settings::new(&self.defaults);
        self.running = Running::Nothing;
    }

    /// The experiment (FMI 2.0 section 2.1.6): a tolerance in
    /// [`TOLERANCE_RANGE`], start and stop times checked.
    fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<(), FmuError> {
        if let Some(t) = tolerance {
            let (lo, hi) = TOLERANCE_RANGE;
            if !(t >= lo && t <= hi) {
                return Err(FmuError::InvalidArgument(format!(
                    "tolerance {t} is refused: the integrator's relative tolerance must be in [{lo:e}, {hi:e}]"
                )));
            }
        }
        check_experiment_times(start_time, stop_time)?;
        if self.interface == Interface::CoSimulation {
            check_simulated_time("startTime", start_time)?;
            if let Some(stop) = stop_time {
                check_simulated_time("stopTime", stop)?;
            }
        }
        if let Some(t) = tolerance {
            self.settings.tolerance = t;
        }
        self.settings.start_time = start_time;
        self.settings.stop_time = stop_time;
        Ok(())
    }

    /// ExitInitializationMode: builds the simulation (CS) or the
    /// continuous state (ME, then in eventMode) from the parameters set so
    /// far, at the initial state they ask for.
    fn start(&mut self, logger: &Logger, function: &str) -> Result<(), FmuError> {
        let s = &self.settings;
        let plant = Plant::new(s.config.parameters, s.config.effects)?;
        let x0 = s.initial_state(&plant);
        if self.interface == Interface::ModelExchange {
            logger.info(
                Category::Events,
                &format!(
                    "{function}: eventMode at t = {}, pitch = {} rad, yaw = {} rad",
                    s.start_time, x0[0], x0[1]
                ),
            );
            self.running = Running::Continuous(Continuous {
                plant,
                time: s.start_time,
                state: x0,
            });
            return Ok(());
        }
        if s.model == ModelKind::Full {
            let at = (!s.start_at_rest).then_some((s.initial_pitch, s.initial_yaw));
            let mut full = FullRun::start(&s.config, at, s.start_time, s.tolerance)?;
            full.set_commands(s.inputs);
            let o = full.outputs();
            logger.info(
                Category::Events,
                &format!(
                    "{function}: running the full model (61 states, the paper's pads) from t = {}, pitch = {} rad, yaw = {} rad, rtol = {}",
                    s.start_time, o.pitch, o.yaw, s.tolerance
                ),
            );
            self.running = Running::Full(Box::new(full));
            return Ok(());
        }
        let mut sim = Simulation::new(plant, x0, s.start_time, s.tolerance)?;
        sim.set_inputs(s.inputs[0], s.inputs[1])?;
        if s.slopes != [0.0; 2] {
            sim.set_input_slopes(s.slopes[0], s.slopes[1])?;
        }
        logger.info(
            Category::Events,
            &format!(
                "{function}: running from t = {}, pitch = {} rad, yaw = {} rad, rtol = {}",
                s.start_time, x0[0], x0[1], s.tolerance
            ),
        );
        self.running = Running::Reduced(sim);
        Ok(())
    }

    fn time(&self) -> f64 {
        Trms::time(self)
    }

    fn get(
        &self,
        vrs: &[u32],
        ty: Type,
        write: &mut dyn FnMut(usize, Value),
    ) -> Result<(), FmuError> {
        Trms::get(self, vrs, ty, write)
    }

    /// The states and inputs of a running reduced simulation (what a
    /// master reads at every step), copied straight from it.
    fn get_reals_direct(&self, vrs: &[u32], out: &mut [f64]) -> bool {
        if let Running::Reduced(sim) = &self.running {
            let state = sim.state();
            let direct = vrs.iter().zip(out.iter_mut()).all(|(&vr, slot)| {
                match self.real_slots.get(vr as usize) {
                    Some(&RealSlot::State(k)) => {
                        *slot = state[k];
                        true
                    }
                    Some(&RealSlot::Input(k)) => {
                        let u = sim.inputs();
                        *slot = [u.um, u.ut][k];
                        true
                    }
                    _ => false,
                }
            });
            return direct;
        }
        false
    }

    /// Held commands of a running reduced simulation, unchanged.
    fn inputs_held(&self, vrs: &[u32], values: &[f64]) -> bool {
        if let Running::Reduced(sim) = &self.running {
            let signal = sim.input_signal();
            let held = [signal.value.um, signal.value.ut];
            let unchanged = vrs.iter().zip(values).all(|(&vr, &x)| {
                match self.real_slots.get(vr as usize) {
                    // A held (slope 0) command equal to x, inside the
                    // amplifiers' range (else fmi2Warning): NaN is never
                    // equal, so it takes the checked path.
                    Some(&RealSlot::Input(k)) => {
                        signal.slope[k] == 0.0 && held[k] == x && x.abs() <= COMMAND_LIMIT
                    }
                    _ => false,
                }
            });
            return unchanged;
        }
        false
    }

    /// Sets the row `vr`; its name is looked up only for an error
    /// message.
    fn set_value(
        &mut self,
        vr: u32,
        value: Value,
        at: &SetContext<'_>,
    ) -> Result<Fmi2Status, FmuError> {
        let access = self.variables[vr as usize].access;
        let name = |this: &Self| this.variables[vr as usize].name.clone();
        let non_finite = |this: &Self, x: f64| FmuError::NonFinite {
            name: name(this),
            value: x,
        };
        match (access, value) {
            (Access::Input(k), Value::Real(x)) => {
                if !x.is_finite() {
                    return Err(non_finite(self, x));
                }
                self.set_input(k, x)?;
                if clamp_command(x).1 {
                    at.logger.warning(&format!(
                        "{}: {} = {x} V is outside [-{COMMAND_LIMIT}, {COMMAND_LIMIT}] V: clamped to {} V (the amplifier saturates)",
                        at.function,
                        INPUT_NAMES[k],
                        clamp_command(x).0
                    ));
                    return Ok(Fmi2Status::Warning);
                }
            }
            (Access::Parameter(spec), Value::Real(x)) => {
                if !x.is_finite() {
                    return Err(non_finite(self, x));
                }
                self.settings.config.parameters.set(spec.name, x)?;
            }
            (Access::Effect(effect), Value::Boolean(on)) => {
                self.set_effect(effect, on, at.logger)?
            }
            (Access::Tolerance, Value::Real(x)) => {
                let (lo, hi) = TOLERANCE_RANGE;
                if !(x >= lo && x <= hi) {
                    return Err(FmuError::InvalidArgument(format!(
                        "tolerance = {x} is refused: it must be in [{lo:e}, {hi:e}]"
                    )));
                }
                self.settings.tolerance = x;
            }
            (Access::StartAtRest, Value::Boolean(b)) => self.settings.start_at_rest = b,
            (Access::Model, Value::String(text)) => self.set_model(&text.to_string_lossy())?,
            (Access::InitialPitch | Access::InitialYaw, Value::Real(x)) => {
                if !x.is_finite() {
                    return Err(non_finite(self, x));
                }
                if matches!(access, Access::InitialPitch) {
                    self.settings.initial_pitch = x;
                } else {
                    self.settings.initial_yaw = x;
                }
            }
            _ => {
                return Err(FmuError::NotSettable {
                    name: name(self),
                    state: at.state,
                    reason: "it is computed by the model",
                })
            }
        }
        Ok(Fmi2Status::Ok)
    }

    /// A plain-data copy of the instance's state (fmi2GetFMUstate).
    fn save(&self, machine: MachineState) -> Saved {
        Saved {
            interface: self.interface,
            machine,
            settings: self.settings,
            snapshot: match &self.running {
                Running::Reduced(sim) => Some(sim.snapshot()),
                _ => None,
            },
            continuous: match &self.running {
                Running::Continuous(c) => Some((c.time, c.state)),
                _ => None,
            },
            full: match &self.running {
                Running::Full(full) => Some(full.snapshot()),
                _ => None,
            },
        }
    }

    /// Restores a saved state (fmi2SetFMUstate), validating it.
    fn restore(&mut self, saved: &Saved) -> Result<MachineState, FmuError> {
        if saved.interface != self.interface {
            return Err(FmuError::InvalidArgument(format!(
                "the FMU state was saved by a {} instance, this one is {}",
                saved.interface.name(),
                self.interface.name()
            )));
        }
        if saved.settings.model != self.settings.model {
            return Err(FmuError::InvalidArgument(format!(
                "the FMU state was saved with model = {}, this instance has model = {}: restore it into an instance of the same model (set model before fmi2ExitInitializationMode)",
                saved.settings.model.name(),
                self.settings.model.name()
            )));
        }
        let running = saved.check()?;
        self.settings = saved.settings;
        self.running = running;
        Ok(saved.machine)
    }

    /// DoStep (FMI 2.0 section 4.2.2).
    fn do_step(&mut self, current: f64, h: f64) -> Result<(), FmuError> {
        let stop = self.settings.stop_time;
        let t = self.simulated_time()?;
        if !(h.is_finite() && h > 0.0) {
            return Err(FmuError::InvalidArgument(format!(
                "communicationStepSize {h} is refused: it must be finite and > 0"
            )));
        }
        // A step below the resolution of time at t is no step the
        // integrator can take (its smallest is a few ulps of t): refused
        // with that reason, not left to fail inside the solver.
        let resolution = 16.0 * f64::EPSILON * t.abs().max(1.0);
        if h > MAX_COMMUNICATION_STEP {
            return Err(FmuError::InvalidArgument(format!(
                "communicationStepSize {h:e} is refused: one step integrates at most {MAX_COMMUNICATION_STEP:e} s (it would exhaust the integrator's step budget)"
            )));
        }
        if h < resolution {
            return Err(FmuError::InvalidArgument(format!(
                "communicationStepSize {h:e} is below the resolution of time at t = {t} ({resolution:e} s)"
            )));
        }
        check_step_point(t, current, h, stop)?;
        check_simulated_time("the step's end", t + h)?;
        match &mut self.running {
            Running::Full(full) => full.step(h)?,
            Running::Reduced(sim) => {
                sim.step(h)?;
            }
            // simulated_time has refused these.
            Running::Nothing | Running::Continuous(_) => {}
        }
        Ok(())
    }

    /// fmi2SetRealInputDerivatives (section 4.2.1): first-order slopes of
    /// Um and Ut for the coming step.
    fn set_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> Result<(), FmuError> {
        for ((&vr, &order), &x) in vrs.iter().zip(orders).zip(values) {
            let v = self.variable(vr, Type::Real)?;
            let Access::Input(k) = v.access else {
                return Err(FmuError::InvalidArgument(format!(
                    "'{}' is not an input: derivatives can be set for Um and Ut only",
                    v.name
                )));
            };
            if order != 1 {
                return Err(FmuError::InvalidArgument(format!(
                    "derivative order {order} of '{}' is refused: only order 1 is supported",
                    v.name
                )));
            }
            if !x.is_finite() {
                return Err(FmuError::NonFinite {
                    name: format!("der({})", v.name),
                    value: x,
                });
            }
            if self.settings.model == ModelKind::Full {
                if x != 0.0 {
                    return Err(FmuError::InvalidArgument(format!(
                        "der({}) = {x} is refused: with model = full the inputs are held over each step (the 61-state model integrates piecewise-constant inputs); only the reduced model ramps them",
                        v.name
                    )));
                }
                continue;
            }
            match &mut self.running {
                Running::Reduced(sim) => {
                    let (_, mut slope) = current_signal(sim);
                    slope[k] = x;
                    sim.set_input_slopes(slope[0], slope[1])?;
                }
                _ => self.settings.slopes[k] = x,
            }
        }
        Ok(())
    }

    /// fmi2GetDirectionalDerivative (section 2.1.9): dv_unknown = J
    /// dv_known, with the unknowns among the state derivatives and the
    /// outputs and the knowns among the continuous states and the inputs,
    /// from the plant's analytic Jacobians at the current point (CS: the
    /// communication point; ME: the time and state the importer set;
    /// initializationMode: the initial state). A command outside the
    /// amplifiers' range is clamped, so the derivative with respect to it
    /// is zero. Writes `out` only when every reference is valid.
    fn directional_derivative(
        &self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Result<(), FmuError> {
        if matches!(self.running, Running::Full(_)) {
            return Err(FmuError::InvalidArgument(
                "fmi2GetDirectionalDerivative is refused with model = full: its unknowns and knowns are the reduced model's states, which the 61-state model does not have".into(),
            ));
        }
        let mut known = Vec::with_capacity(knowns.len());
        for (&vr, &dv) in knowns.iter().zip(seed) {
            let v = self.variable(vr, Type::Real)?;
            let column = match v.access {
                Access::State(j) => j,
                Access::Input(k) => STATES + k,
                _ => {
                    return Err(FmuError::InvalidArgument(format!(
                        "known '{}' (vr {vr}) is neither a continuous state nor an input: directional derivatives are with respect to states and inputs",
                        v.name
                    )))
                }
            };
            if !dv.is_finite() {
                return Err(FmuError::NonFinite {
                    name: format!("dvKnown for '{}'", v.name),
                    value: dv,
                });
            }
            known.push((column, dv));
        }
        let mut rows = Vec::with_capacity(unknowns.len());
        for &vr in unknowns {
            let v = self.variable(vr, Type::Real)?;
            let row = match v.access {
                Access::Derivative(k) => Unknown::Derivative(k),
                // Roll and the pivot deflections are 0 in the reduced model.
                Access::FullOutput(_) => Unknown::Zero,
                Access::Output(k) => Unknown::Output(k),
                Access::State(k) if v.causality == Causality::Output => Unknown::Output(
                    // pitch and yaw: the outputs of the same name.
                    OUTPUT_NAMES.iter().position(|n| *n == v.name).unwrap_or(k),
                ),
                _ => {
                    return Err(FmuError::InvalidArgument(format!(
                        "unknown '{}' (vr {vr}) is neither a state derivative nor an output",
                        v.name
                    )))
                }
            };
            rows.push(row);
        }
        let clamped = self.commanded().map(|x| clamp_command(x).1);
        let (a, b, c, d) = self.at_point(|p, x, u| {
            let (c, d) = p.output_jacobian(x, u);
            (p.jacobian(x, u), p.input_jacobian(u), c, d)
        })?;
        for (slot, row) in out.iter_mut().zip(&rows) {
            *slot = known
                .iter()
                .map(|&(j, dv)| {
                    let partial = match (*row, j) {
                        (_, j) if j >= STATES && clamped[j - STATES] => 0.0,
                        (Unknown::Derivative(i), j) if j < STATES => a[(i, j)],
                        (Unknown::Derivative(i), j) => b[(i, j - STATES)],
                        (Unknown::Output(i), j) if j < STATES => c[(i, j)],
                        (Unknown::Output(i), j) => d[(i, j - STATES)],
                        (Unknown::Zero, _) => 0.0,
                    };
                    partial * dv
                })
                .sum();
        }
        Ok(())
    }

    /// fmi2SetTime: the independent variable, finite.
    fn set_time(&mut self, t: f64) -> Result<(), FmuError> {
        if !t.is_finite() {
            return Err(FmuError::NonFinite {
                name: "time".into(),
                value: t,
            });
        }
        self.continuous()?.time = t;
        Ok(())
    }

    /// fmi2SetContinuousStates: all eight or nothing.
    fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), FmuError> {
        check_nx("nx", x.len())?;
        self.continuous()?.set_states(x)?;
        Ok(())
    }

    /// fmi2GetContinuousStates (in initializationMode: the initial state).
    fn get_continuous_states(&self, out: &mut [f64]) -> Result<(), FmuError> {
        check_nx("nx", out.len())?;
        let x = self.at_point(|_, x, _| *x)?;
        out.copy_from_slice(x.as_slice());
        Ok(())
    }

    /// fmi2GetDerivatives.
    fn get_derivatives(&self, out: &mut [f64]) -> Result<(), FmuError> {
        check_nx("nx", out.len())?;
        let d = self.at_point(Plant::derivatives)?;
        out.copy_from_slice(d.as_slice());
        Ok(())
    }

    /// fmi2GetNominalsOfContinuousStates: the table's `nominal` of each
    /// state (the model description's).
    fn get_nominals(&self, out: &mut [f64]) -> Result<(), FmuError> {
        check_nx("nx", out.len())?;
        for v in &self.variables {
            if let (Access::State(k), Some(n)) = (v.access, v.nominal) {
                out[k] = n;
            }
        }
        Ok(())
    }

    fn continuous_states(&self) -> usize {
        CONTINUOUS_STATES
    }
}

/// A row of fmi2GetDirectionalDerivative: a state derivative or an output.
#[derive(Clone, Copy)]
enum Unknown {
    Derivative(usize),
    Output(usize),
    /// An output that is identically 0 (the full model's, in the reduced).
    Zero,
}

/// Refuses an `nx` other than the number of continuous states.
fn check_nx(name: &'static str, n: usize) -> Result<(), FmuError> {
    if n != CONTINUOUS_STATES {
        return Err(FmuError::InvalidArgument(format!(
            "{name} = {n} is refused: this FMU has {CONTINUOUS_STATES} continuous states"
        )));
    }
    Ok(())
}

/// The unclamped commands at the simulation's time and their slopes.
fn current_signal(sim: &Simulation) -> ([f64; 2], [f64; 2]) {
    let signal = sim.input_signal();
    (signal.commanded_at(sim.time()), signal.slope)
}

/// Instances may run on different threads (FMI 2.0 section 2.1.5).
const _: fn() = || {
    fn send<T: Send>() {}
    send::<Trms>();
};
