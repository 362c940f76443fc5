//! The simulation: the plant's state, its inputs held (or ramped) over a
//! communication step, and the stiff integrator that advances them to
//! exactly the next communication point. The FMU, the command line, the
//! benchmarks and the diagnosis all drive the plant through this one type.

use nalgebra::{SMatrix, SVector};
use thiserror::Error;

use crate::plant::interface::{clamp_command, COMMAND_LIMIT};
use crate::plant::{
    check_state, Effects, Inputs, Outputs, Parameters, Plant, PlantError, PowerFlows, State,
    StoredEnergy, ARMATURE_SLOTS, STATES,
};
use crate::solver::{
    DenseStep, ExponentialSplit, FastMode, FastSlot, IntegratorMemory, OdeSystem, Rosenbrock,
    SolverError, SolverSettings, SplitSystem, Statistics,
};

/// The default relative tolerance of the integrator.
pub const DEFAULT_TOLERANCE: f64 = 1e-6;
/// The admissible range of the relative tolerance.
pub const TOLERANCE_RANGE: (f64, f64) = (1e-12, 1e-2);
/// The longest internal step when the integrator steps past communication
/// points (held inputs), s. About 1/34 of the pitch pendulum's period
/// (3.43 s, docs/model.md section 5): over such a step the pendulum turns by at
/// most about 11 degrees of phase, so the order-3 interpolant between the
/// step's ends stays as accurate as the ends (measured: the 100 s step
/// response's error against rtol 1e-12 is 6e-7 rad at the default rtol;
/// without the cap steps grow to 1 s and it is 9e-6 rad). A fixed time,
/// not a multiple of the communication step, so that the internal steps do
/// not depend on how often the master looks.
pub const MAX_LOOKAHEAD_STEP: f64 = 0.1;

/// The longest step of the exponential split (the steps after an input
/// change), s: 1/343 of the pitch pendulum's period. The split's error
/// control (an order-2 estimate per step) lets the global error grow with
/// the step where nothing else cuts it; measured on the bond-graph paper's
/// 1.5 V 0.16 Hz sine held at 50 ms against Rodas4 at 1e-12 (default
/// rtol): no cap 2.7e-5 rad (1.46 steps per communication step), 25 ms
/// 5.5e-6, 16.7 ms 2.4e-6, 12.5 ms 8.5e-7 (4.7); 12.5 ms still let a
/// random piecewise-constant input held at 50 ms part from the 1 ms run by
/// 1.44e-6 rad in 60 s (tests/python/test_step_independence.py bounds it
/// at 1e-6), so 10 ms, plus 1 % so that a 10 ms communication step stays
/// one step whatever the rounding of its end time. Communication steps of
/// 10 ms or less are not affected.
pub const MAX_SPLIT_STEP: f64 = 0.0101;

/// Errors of the simulation layer.
#[derive(Error, Debug, Clone, PartialEq)]
pub enum SimulationError {
    /// The plant refused its parameters, effects or an input.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// The integrator failed; the state is unchanged.
    #[error("integration failed: {0}")]
    Solver(#[from] SolverError),
    /// A relative tolerance outside [`TOLERANCE_RANGE`].
    #[error("relative tolerance {0} is out of range: it must be in [1e-12, 1e-2]")]
    InvalidTolerance(f64),
    /// A step that is not positive and finite.
    #[error("step size {0} is invalid: it must be finite and > 0")]
    InvalidStep(f64),
    /// A restored snapshot whose pending internal step is unusable.
    #[error("invalid snapshot: {0}")]
    InvalidSnapshot(&'static str),
}

/// Which commands were clamped to the amplifiers' range by a
/// [`Simulation::set_inputs`] call.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Clamped {
    /// Um was outside [-2.5, 2.5] V.
    pub um: bool,
    /// Ut was outside [-2.5, 2.5] V.
    pub ut: bool,
}

/// The inputs over the current step: u(t) = value + slope (t - t_ref),
/// clamped to the amplifiers' range at every instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InputSignal {
    /// The commands at t_ref, V (as set, before clamping).
    pub value: Inputs,
    /// dUm/dt, dUt/dt, V/s (zero: held constant, the co-simulation default).
    pub slope: [f64; 2],
    /// The time the value refers to, s.
    pub t_ref: f64,
}

impl InputSignal {
    /// The clamped commands at time `t`.
    pub fn at(&self, t: f64) -> Inputs {
        let [um, ut] = self.commanded_at(t);
        Inputs {
            um: clamp_command(um).0,
            ut: clamp_command(ut).0,
        }
    }

    /// The commands at time `t` as the master set them (before clamping):
    /// value + slope (t - t_ref), V, saturated at ±f64::MAX. A finite slope
    /// can be huge (fmi2SetRealInputDerivatives accepts any finite value):
    /// 1e308 V/s overflows to infinity after 1.8 s, and an infinite command
    /// would then be refused when the master sets the other input. Far
    /// outside the amplifiers' ±2.5 V the magnitude does not matter (the
    /// clamp holds the limit), so saturating keeps the signal finite
    /// without changing what the plant sees.
    pub fn commanded_at(&self, t: f64) -> [f64; 2] {
        let dt = t - self.t_ref;
        [
            self.value.um + self.slope[0] * dt,
            self.value.ut + self.slope[1] * dt,
        ]
        .map(|u| u.clamp(-f64::MAX, f64::MAX))
    }

    /// The rates of the clamped commands at time `t`, V/s: a command's
    /// slope while it is inside the amplifiers' range (or on the limit and
    /// moving inwards), 0 while the clamp holds it.
    pub fn rate_at(&self, t: f64) -> [f64; 2] {
        let commanded = self.commanded_at(t);
        [0, 1].map(|k| {
            let (c, s) = (commanded[k], self.slope[k]);
            let inside = c.abs() < COMMAND_LIMIT
                || (c >= COMMAND_LIMIT && s < 0.0)
                || (c <= -COMMAND_LIMIT && s > 0.0);
            if inside {
                s
            } else {
                0.0
            }
        })
    }
}

/// The plant with its inputs, as an ODE for the integrator.
struct PlantOde<'a> {
    plant: &'a Plant,
    input: InputSignal,
    /// The motor voltages of held commands (slope zero), computed once
    /// for every evaluation of the step; `None` for a ramp.
    held_voltage: Option<[f64; 2]>,
}

impl<'a> PlantOde<'a> {
    /// The plant with `input`, for Rodas4 (which evaluates the full rates).
    fn new(plant: &'a Plant, input: InputSignal) -> Self {
        PlantOde {
            plant,
            input,
            held_voltage: None,
        }
    }

    /// The plant with `input`, for the exponential split: held commands'
    /// motor voltages computed once.
    fn for_split(plant: &'a Plant, input: InputSignal) -> Self {
        let held = input.slope[0] == 0.0 && input.slope[1] == 0.0;
        let held_voltage = held.then(|| plant.motor_voltages(&input.at(input.t_ref)));
        PlantOde {
            plant,
            input,
            held_voltage,
        }
    }
}

impl OdeSystem<STATES> for PlantOde<'_> {
    fn rhs(&self, t: f64, x: &State) -> State {
        self.plant.derivatives(x, &self.input.at(t))
    }

    fn jacobian(&self, t: f64, x: &State, _fx: &State) -> SMatrix<f64, STATES, STATES> {
        self.plant.jacobian(x, &self.input.at(t))
    }

    /// `f_t = (df/du) u'(t)` exactly: the plant depends on time only
    /// through its inputs ([`Plant::input_jacobian`]), and a clamped
    /// command does not move (its slope counts only while it is inside
    /// the range, or on the limit and moving inwards, as the forward
    /// difference this replaces saw it). No rhs evaluation.
    fn time_derivative(&self, t: f64, _x: &State, _fx: &State) -> State {
        if self.input.slope == [0.0, 0.0] {
            // Held inputs: the plant is autonomous.
            return State::zeros();
        }
        let [dum, dut] = self.input.rate_at(t);
        self.plant.input_jacobian(&self.input.at(t)) * nalgebra::Vector2::new(dum, dut)
    }
}

/// The plant's armature currents as the fast linear modes of the
/// exponential split ([`Plant::armature_modes`], [`Plant::quasi_static_rates`]).
impl SplitSystem<STATES, 2> for PlantOde<'_> {
    const SLOTS: [FastSlot; 2] = ARMATURE_SLOTS;

    fn fast_modes(&self) -> [Option<FastMode>; 2] {
        self.plant.armature_modes()
    }

    /// Inlined into the integrator's stages with the plant's rates (a
    /// call and two copies of the rates less per stage).
    #[inline(always)]
    fn quasi_static(&self, t: f64, x: &State) -> (State, [f64; 2]) {
        match self.held_voltage {
            Some(voltage) => self.plant.quasi_static_rates_at(x, voltage),
            None => self.plant.quasi_static_rates(x, &self.input.at(t)),
        }
    }
}

/// The exponential split's last stage: the quasi-static rates and
/// currents ([`Plant::quasi_static_rates`]) at the simulation's state, for
/// the inputs `input` at that time. The next step after an input change
/// starts from it, shifted to the new inputs
/// ([`Plant::shift_quasi_static`]), instead of a new evaluation (first
/// same as last across calls).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SplitStage {
    /// The quasi-static rates.
    pub rates: State,
    /// The quasi-static currents, A.
    pub currents: [f64; 2],
    /// The (clamped) commands they were evaluated with.
    pub input: Inputs,
}

impl SplitStage {
    /// Whether every number is finite.
    pub fn is_valid(&self) -> bool {
        self.rates
            .iter()
            .chain(&self.currents)
            .all(|v| v.is_finite())
            && self.input.um.is_finite()
            && self.input.ut.is_finite()
    }
}

/// A plain-data copy of everything that determines the simulation's
/// future: restoring it reproduces the trajectory to the last bit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Snapshot {
    /// The parameters.
    pub parameters: Parameters,
    /// The effects switched on.
    pub effects: Effects,
    /// The relative tolerance.
    pub rtol: f64,
    /// Simulated time, s.
    pub time: f64,
    /// The state.
    pub state: State,
    /// The inputs over the current step.
    pub input: InputSignal,
    /// The Rodas4 integrator's step-size memory (held inputs).
    pub integrator: IntegratorMemory,
    /// The exponential split's step-size memory (changing inputs).
    pub split: IntegratorMemory,
    /// The split's last stage at `state`, if any.
    pub split_stage: Option<SplitStage>,
    /// The integrator's cumulative counts.
    pub statistics: Statistics,
    /// The internal step that reaches past `time`, if any (see
    /// [`Simulation::step`]).
    pub ahead: Option<DenseStep<STATES>>,
    /// Whether the inputs changed since the last step.
    pub input_changed: bool,
}

/// A running simulation of the plant.
#[derive(Clone, Debug)]
pub struct Simulation {
    plant: Plant,
    time: f64,
    state: State,
    input: InputSignal,
    integrator: Rosenbrock<STATES>,
    /// The integrator of the steps after an input change (see `step`).
    split: ExponentialSplit<STATES, 2>,
    /// The split's last stage at `state`, if the last step was the split's.
    split_stage: Option<SplitStage>,
    statistics: Statistics,
    /// The last internal step, when it reaches past `time` (inputs held):
    /// `state` is its continuous extension at `time`, and integration
    /// continues from its end.
    ahead: Option<DenseStep<STATES>>,
    /// The inputs changed (as functions of time) since the last step: the
    /// next step lands exactly on its end instead of stepping past it.
    input_changed: bool,
}

impl Simulation {
    /// A simulation at time `t0` from state `x0` with inputs zero.
    pub fn new(plant: Plant, x0: State, t0: f64, rtol: f64) -> Result<Self, SimulationError> {
        check_state(&x0)?;
        if !t0.is_finite() {
            return Err(PlantError::NonFinite {
                name: "start time",
                value: t0,
            }
            .into());
        }
        let settings = solver_settings(&plant, rtol)?;
        let integrator = Rosenbrock::new(settings)?;
        let split = ExponentialSplit::new(split_settings(settings))?;
        Ok(Simulation {
            plant,
            split,
            split_stage: None,
            time: t0,
            state: x0,
            input: InputSignal {
                t_ref: t0,
                ..InputSignal::default()
            },
            integrator,
            statistics: Statistics::default(),
            ahead: None,
            input_changed: true,
        })
    }

    /// A simulation from the plant's rest state at t = 0.
    pub fn at_rest(plant: Plant, rtol: f64) -> Result<Self, SimulationError> {
        let x0 = plant.rest_state();
        Self::new(plant, x0, 0.0, rtol)
    }

    /// Sets the commands (V), held from now on. Non-finite commands are
    /// refused and nothing changes; commands outside [-2.5, 2.5] V are
    /// clamped (reported, so the caller can warn). After a change of the
    /// inputs the steps are taken by the exponential split
    /// (`src/solver/split.rs`), which advances the currents' jump by its
    /// exact exponential, until the inputs have been held over a whole step.
    pub fn set_inputs(&mut self, um: f64, ut: f64) -> Result<Clamped, SimulationError> {
        for (name, value) in [("Um", um), ("Ut", ut)] {
            if !value.is_finite() {
                return Err(PlantError::NonFinite { name, value }.into());
            }
        }
        let new = InputSignal {
            value: Inputs { um, ut },
            slope: self.input.slope,
            t_ref: self.time,
        };
        self.replace_input(new);
        Ok(Clamped {
            um: clamp_command(um).1,
            ut: clamp_command(ut).1,
        })
    }

    /// Sets the inputs' slopes (V/s) over the coming step(s), so a master
    /// that knows the input derivatives gets a ramp instead of a held value
    /// (FMI 2.0 fmi2SetRealInputDerivatives, first order). Non-finite
    /// slopes are refused.
    pub fn set_input_slopes(&mut self, dum: f64, dut: f64) -> Result<(), SimulationError> {
        for (name, value) in [("der(Um)", dum), ("der(Ut)", dut)] {
            if !value.is_finite() {
                return Err(PlantError::NonFinite { name, value }.into());
            }
        }
        let [um, ut] = self.input.commanded_at(self.time);
        self.replace_input(InputSignal {
            value: Inputs { um, ut },
            slope: [dum, dut],
            t_ref: self.time,
        });
        Ok(())
    }

    /// Sets the commands now (V, as set, before clamping) and their slopes
    /// (V/s) over the coming step(s) in one call: [`Simulation::set_inputs`]
    /// and [`Simulation::set_input_slopes`] together, for a caller that
    /// changes both (an FMU's fmi2SetReal of the two inputs). Non-finite
    /// values are refused and nothing changes.
    pub fn set_input_signal(
        &mut self,
        commands: [f64; 2],
        slopes: [f64; 2],
    ) -> Result<(), SimulationError> {
        for (name, value) in [
            ("Um", commands[0]),
            ("Ut", commands[1]),
            ("der(Um)", slopes[0]),
            ("der(Ut)", slopes[1]),
        ] {
            if !value.is_finite() {
                return Err(PlantError::NonFinite { name, value }.into());
            }
        }
        self.replace_input(InputSignal {
            value: Inputs {
                um: commands[0],
                ut: commands[1],
            },
            slope: slopes,
            t_ref: self.time,
        });
        Ok(())
    }

    /// Installs `new` as the input signal. If it differs from the current
    /// one from now on, the step reaching past now (made with the old
    /// inputs) is dropped, and the state now is recomputed by integrating
    /// the old inputs from that step's start exactly to now (usually one
    /// step), so that the new inputs start from an error-controlled step
    /// end, not from the order-3 interpolant. (Should that integration
    /// fail, the interpolant is kept: it is within the tolerance too.)
    fn replace_input(&mut self, new: InputSignal) {
        let same = new.slope == self.input.slope
            && new.commanded_at(self.time) == self.input.commanded_at(self.time);
        if !same {
            // Read in place, then dropped: `take` would copy the whole
            // step out first.
            if let Some(ahead) = &self.ahead {
                if ahead.t0 < self.time && self.time < ahead.t1 {
                    let ode = PlantOde::new(&self.plant, self.input);
                    let mut x = ahead.x0;
                    if let Ok(stats) = self.integrator.integrate(&ode, ahead.t0, &mut x, self.time)
                    {
                        self.state = x;
                        self.statistics += stats;
                    }
                }
                self.ahead = None;
            }
            self.input_changed = true;
        }
        self.input = new;
    }

    /// Advances the simulation by `h` seconds, to `time + h`. On error the
    /// state and time are unchanged.
    ///
    /// How: while the inputs change from one call to the next (or are
    /// ramped), the integrator lands exactly on `time + h`, so the next
    /// inputs start from a step end. Once they have been held over a whole
    /// call, the integrator takes its steps as the error control chooses,
    /// past `time + h` (none longer than [`MAX_LOOKAHEAD_STEP`]), and the
    /// state at `time + h` is the last step's continuous extension of
    /// order 3 (Rodas4's dense output, [`DenseStep`]); later calls inside
    /// that step cost no integration at all, and integration continues
    /// from the step's end. If the inputs change inside such a step, the
    /// step is dropped and the state at the change is recomputed by an
    /// exact landing from that step's start (see `replace_input`), so the
    /// trajectory itself is the same as with exact landings at every input
    /// change; only the outputs in between are interpolated (as CVODE's
    /// `CV_NORMAL` mode steps past `tout` and interpolates). Both ways the error is
    /// controlled by the tolerance; the second does not cut the steps at
    /// communication points, which makes held inputs at 1 ms or 10 ms
    /// communication steps several times cheaper.
    pub fn step(&mut self, h: f64) -> Result<Statistics, SimulationError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(SimulationError::InvalidStep(h));
        }
        let t_end = self.time + h;
        // Inside the step past now (inputs held): its continuous extension,
        // no integration; the cheapest and commonest case first.
        if let Some(ahead) = &self.ahead {
            if t_end <= ahead.t1 {
                self.state = ahead.at(t_end);
                self.split_stage = None;
                self.time = t_end;
                self.input_changed = false;
                return Ok(Statistics::default());
            }
        }
        let stats;
        if self.input.slope == [0.0, 0.0] && !self.input_changed {
            let ode = PlantOde::new(&self.plant, self.input);
            // From the end of the step past the last call (read in place),
            // or from now.
            let (t_from, x_from) = match &self.ahead {
                Some(a) => (a.t1, &a.x1),
                None => (self.time, &self.state),
            };
            let (ahead, call) =
                self.integrator
                    .integrate_past(&ode, t_from, x_from, t_end, MAX_LOOKAHEAD_STEP)?;
            stats = call;
            self.state = ahead.at(t_end);
            self.ahead = Some(ahead);
            self.split_stage = None;
        } else {
            let stage = self.split_stage.take();
            let ode = PlantOde::for_split(&self.plant, self.input);
            let mut x = self.state;
            let now = self.input.at(self.time);
            let first = stage.map(|s| {
                let voltage = ode
                    .held_voltage
                    .unwrap_or_else(|| self.plant.motor_voltages(&now));
                self.plant
                    .shift_quasi_static((s.rates, s.currents), &s.input, &now, voltage)
            });
            let (call, (rates, currents)) =
                match self.split.integrate(&ode, self.time, &mut x, t_end, first) {
                    Ok(done) => done,
                    Err(e) => {
                        self.split_stage = stage;
                        return Err(e.into());
                    }
                };
            stats = call;
            self.split_stage = Some(SplitStage {
                rates,
                currents,
                input: self.input.at(t_end),
            });
            self.state = x;
            self.ahead = None;
            // Should the inputs now be held, Rodas4 continues from here
            // with the split's proposal (the transient has decayed by
            // e^(-h/tau)) and no controller history.
            self.integrator.set_memory(IntegratorMemory {
                next_step: self.split.memory().next_step,
                ..IntegratorMemory::default()
            });
        }
        self.time = t_end;
        self.input_changed = false;
        self.statistics += stats;
        Ok(stats)
    }

    /// Advances to `t_end` (> time) in one call.
    pub fn advance_to(&mut self, t_end: f64) -> Result<Statistics, SimulationError> {
        self.step(t_end - self.time)
    }

    /// Switches effects at run time: the plant is rebuilt as parts, and the
    /// state carried over (see [`Plant::carry_state`]).
    pub fn set_effects(&mut self, effects: Effects) -> Result<(), SimulationError> {
        if effects == self.plant.effects() {
            return Ok(());
        }
        let plant = Plant::new(*self.plant.parameters(), effects)?;
        self.state = plant.carry_state(&self.plant, &self.state, &self.input.at(self.time));
        self.plant = plant;
        self.integrator.restart();
        self.split.restart();
        self.split_stage = None;
        self.ahead = None;
        self.input_changed = true;
        Ok(())
    }

    /// Sets the relative tolerance (the absolute ones follow it).
    pub fn set_tolerance(&mut self, rtol: f64) -> Result<(), SimulationError> {
        let (memory, split) = (self.integrator.memory(), self.split.memory());
        let settings = solver_settings(&self.plant, rtol)?;
        self.integrator = Rosenbrock::new(settings)?;
        self.integrator.set_memory(memory);
        self.split = ExponentialSplit::new(split_settings(settings))?;
        self.split.set_memory(split);
        // The step past now was made at the old tolerance.
        self.ahead = None;
        Ok(())
    }

    /// The plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The commands now, V, clamped.
    pub fn inputs(&self) -> Inputs {
        self.input.at(self.time)
    }

    /// The input signal over the current step, as set (before clamping).
    pub fn input_signal(&self) -> &InputSignal {
        &self.input
    }

    /// The relative tolerance.
    pub fn tolerance(&self) -> f64 {
        self.integrator.settings().rtol
    }

    /// The outputs now.
    pub fn outputs(&self) -> Outputs {
        self.plant.outputs(&self.state, &self.inputs())
    }

    /// The stored energy now, by element.
    pub fn stored_energy(&self) -> StoredEnergy {
        self.plant.stored_energy(&self.state)
    }

    /// The power flows now.
    pub fn power_flows(&self) -> PowerFlows {
        let u = self.inputs();
        let v = self.plant.port_variables(&self.state, &u);
        self.plant.power_flows(&self.state, &v)
    }

    /// The integrator's counts since the simulation was made.
    pub fn statistics(&self) -> Statistics {
        self.statistics
    }

    /// Everything that determines the future, as plain data.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            parameters: *self.plant.parameters(),
            effects: self.plant.effects(),
            rtol: self.tolerance(),
            time: self.time,
            state: self.state,
            input: self.input,
            integrator: self.integrator.memory(),
            split: self.split.memory(),
            split_stage: self.split_stage,
            statistics: self.statistics,
            ahead: self.ahead,
            input_changed: self.input_changed,
        }
    }

    /// Rebuilds a simulation from a snapshot, validating every part of it
    /// (a snapshot may come from a file).
    pub fn restore(snapshot: &Snapshot) -> Result<Self, SimulationError> {
        let plant = Plant::new(snapshot.parameters, snapshot.effects)?;
        let mut sim = Simulation::new(plant, snapshot.state, snapshot.time, snapshot.rtol)?;
        let i = &snapshot.input;
        for (name, value) in [
            ("Um", i.value.um),
            ("Ut", i.value.ut),
            ("der(Um)", i.slope[0]),
            ("der(Ut)", i.slope[1]),
            ("input time", i.t_ref),
        ] {
            if !value.is_finite() {
                return Err(PlantError::NonFinite { name, value }.into());
            }
        }
        if let Some(ahead) = &snapshot.ahead {
            if !(ahead.is_valid() && ahead.t0 <= snapshot.time && snapshot.time <= ahead.t1) {
                return Err(SimulationError::InvalidSnapshot(
                    "its internal step past the current time is not finite or does not contain that time",
                ));
            }
        }
        sim.input = snapshot.input;
        sim.integrator.set_memory(snapshot.integrator);
        sim.split.set_memory(snapshot.split);
        if let Some(stage) = &snapshot.split_stage {
            if !stage.is_valid() {
                return Err(SimulationError::InvalidSnapshot(
                    "its last stage of the split integrator is not finite",
                ));
            }
        }
        sim.split_stage = snapshot.split_stage;
        sim.statistics = snapshot.statistics;
        sim.ahead = snapshot.ahead;
        sim.input_changed = snapshot.input_changed;
        Ok(sim)
    }
}

/// The exponential split's settings: the integrator's, with steps of at
/// most [`MAX_SPLIT_STEP`].
fn split_settings(settings: SolverSettings<STATES>) -> SolverSettings<STATES> {
    SolverSettings {
        max_step: MAX_SPLIT_STEP,
        ..settings
    }
}

/// The integrator's settings for a plant: the relative tolerance, and
/// absolute tolerances scaled to each state's natural size (1 rad for
/// angles, the momentum of 1 rad/s for the beam, of 10 rad/s for the
/// rotors, 1 A for currents), times rtol.
fn solver_settings(plant: &Plant, rtol: f64) -> Result<SolverSettings<STATES>, SimulationError> {
    if !(rtol.is_finite() && rtol >= TOLERANCE_RANGE.0 && rtol <= TOLERANCE_RANGE.1) {
        return Err(SimulationError::InvalidTolerance(rtol));
    }
    let b = plant.beam();
    let p = plant.parameters();
    let scale = SVector::<f64, STATES>::from([
        1.0,
        1.0,
        b.iy,
        b.iz,
        10.0 * p.Jmrz,
        10.0 * p.Jtry,
        1.0,
        1.0,
    ]);
    Ok(SolverSettings {
        rtol,
        atol: scale * rtol,
        max_step: f64::INFINITY,
        max_steps_per_call: 1_000_000,
    })
}
