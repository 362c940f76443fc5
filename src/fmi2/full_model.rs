//! The Co-Simulation side of an instance that runs the full model
//! (`model = full`): the bond-graph paper's 61-state bond graph
//! ([`FullSimulation`]) behind the same inputs and outputs as the reduced
//! model, the outputs cached between changes, and the plain-data
//! [`FullSnapshot`] of FMU states.
//!
//! The reduced model's continuous states and derivatives are variables of
//! the model description (Model Exchange needs them); in a full instance
//! they read as the reduced model's *equivalent* state
//! ([`equivalent_state`]: the full model's pitch, yaw, rates, rotor speeds
//! and currents, expressed as the reduced model's momenta) and the
//! reduced model's rates there, so a master that records every variable
//! gets meaningful numbers, not an error.
//!
//! Inputs are held over each step or ramped by the slopes of
//! fmi2SetRealInputDerivatives ([`FullRun::set_slope`], the reduced
//! model's semantics), and fmi2GetDirectionalDerivative gives the exact
//! derivatives of the outputs and `der(x)` with respect to the inputs
//! ([`FullRun::directional_derivative`]).

use std::cell::{Cell, RefCell};
use std::fmt;

use crate::bond_graph::equations::Workspace;
use crate::bond_graph::trms::{FullOutputs, FullSimulation, FullState, FullTrms, Lookahead};
use crate::bond_graph::BondGraphError;
use crate::config::Config;
use crate::plant::index::{H_M, H_T, I_M, I_T, PSI, P_PSI, P_THETA, THETA};
use crate::plant::interface::clamp_command;
use crate::plant::{Effect, Effects, Inputs, Outputs, Plant, PlantError, State};
use crate::simulation::InputSignal;
use crate::solver::{IntegratorMemory, SolverError};
use crate::variables::{Access, Causality, Variable};

use super::error::FmuError;

/// Why the full model cannot be built, stepped or restored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FullModelError {
    /// The bond graph refused the parameters (a programming error for
    /// parameters the reduced model accepts, reported all the same).
    #[error("the full model cannot be assembled: {0}")]
    Graph(String),
    /// The reduced plant (for the equivalent state) refused them.
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// The integrator failed; the state is unchanged.
    #[error("full model: integration failed: {0}")]
    Solver(#[from] SolverError),
    /// A value no state of the full model can have.
    #[error("full model: {0}")]
    Invalid(String),
}

impl From<BondGraphError> for FullModelError {
    fn from(e: BondGraphError) -> Self {
        FullModelError::Graph(e.to_string())
    }
}

/// A plain-data copy of everything that determines the full model's
/// future (the model itself is rebuilt from the instance's settings):
/// restoring it reproduces the trajectory to the last bit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FullSnapshot {
    /// Simulated time, s.
    pub time: f64,
    /// The 61 states.
    pub state: FullState,
    /// The commands as the master set them (before clamping) and their
    /// slopes (fmi2SetRealInputDerivatives).
    pub input: InputSignal,
    /// Rodas4's step-size memory.
    pub memory: IntegratorMemory,
    /// The internal step past `time` and the input-change flag.
    pub lookahead: Lookahead,
}

/// A running full model.
pub struct FullRun {
    sim: FullSimulation,
    /// The reduced plant of the same parameters and effects: the
    /// equivalent state's rates and the rest pitch.
    plant: Plant,
    rtol: f64,
    ws: RefCell<Workspace>,
    outputs: Cell<Option<FullOutputs>>,
}

impl fmt::Debug for FullRun {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("FullRun")
            .field("time", &self.sim.time())
            .field("input", &self.sim.input_signal())
            .finish_non_exhaustive()
    }
}

impl FullRun {
    /// The full model with `config` from its rest state (`at_rest`) or at
    /// rest at `pitch` and `yaw`, at `t0`, with relative tolerance `rtol`.
    pub fn start(
        config: &Config,
        at_rest: Option<(f64, f64)>,
        t0: f64,
        rtol: f64,
    ) -> Result<FullRun, FullModelError> {
        let model = FullTrms::new(&config.parameters, config.effects, config.pads)?;
        let x0 = match at_rest {
            None => model.rest_state(),
            Some((pitch, yaw)) => model.state_at_rest(pitch, yaw),
        };
        Self::build(config, model, x0, t0, rtol)
    }

    fn build(
        config: &Config,
        model: FullTrms,
        x0: FullState,
        t0: f64,
        rtol: f64,
    ) -> Result<FullRun, FullModelError> {
        if let Some(k) = x0.iter().position(|v| !v.is_finite()) {
            return Err(FullModelError::Invalid(format!(
                "state {} ({}) is {}",
                k,
                model.equations().states()[k].name,
                x0[k]
            )));
        }
        if !t0.is_finite() {
            return Err(FullModelError::Invalid(format!("time {t0} is not finite")));
        }
        let plant = Plant::new(config.parameters, config.effects)?;
        let ws = RefCell::new(model.equations().workspace());
        Ok(FullRun {
            sim: FullSimulation::new(model, x0, t0, rtol)?,
            plant,
            rtol,
            ws,
            outputs: Cell::new(None),
        })
    }

    /// Rebuilds a saved full model with `config` and `rtol` (from the
    /// saved settings), validating every value (a state may come from
    /// bytes).
    pub fn restore(
        config: &Config,
        rtol: f64,
        snapshot: &FullSnapshot,
    ) -> Result<FullRun, FullModelError> {
        let i = &snapshot.input;
        if let Some((name, v)) = [
            ("Um", i.value.um),
            ("Ut", i.value.ut),
            ("der(Um)", i.slope[0]),
            ("der(Ut)", i.slope[1]),
            ("the inputs' reference time", i.t_ref),
        ]
        .into_iter()
        .find(|(_, v)| !v.is_finite())
        {
            return Err(FullModelError::Invalid(format!(
                "{name} = {v} is not finite"
            )));
        }
        let model = FullTrms::new(&config.parameters, config.effects, config.pads)?;
        let mut run = Self::build(config, model, snapshot.state, snapshot.time, rtol)?;
        run.sim.set_input_signal(snapshot.input);
        // After the inputs, which restart the integrator on a change.
        run.sim.set_memory(snapshot.memory);
        run.sim
            .set_lookahead(snapshot.lookahead)
            .map_err(|e| FullModelError::Invalid(e.into()))?;
        Ok(run)
    }

    /// The plain-data copy of FMU states.
    pub fn snapshot(&self) -> FullSnapshot {
        FullSnapshot {
            time: self.sim.time(),
            state: *self.sim.state(),
            input: self.sim.input_signal(),
            memory: self.sim.memory(),
            lookahead: self.sim.lookahead(),
        }
    }

    /// Sets both commands (finite; clamped to the amplifiers' range, as in
    /// the reduced model), held from now on.
    pub fn set_commands(&mut self, commanded: [f64; 2]) {
        self.sim.set_inputs(commanded[0], commanded[1]);
        self.outputs.set(None);
    }

    /// Sets command `k` (finite) from now on, held: its slope returns to 0
    /// (the other input keeps its value and slope), as a new fmi2SetReal
    /// does in the reduced model. The same held value again changes nothing.
    pub fn set_command(&mut self, k: usize, x: f64) {
        let mut signal = self.rereferenced();
        if k == 0 {
            signal.value.um = x;
        } else {
            signal.value.ut = x;
        }
        signal.slope[k] = 0.0;
        self.set_signal(signal);
    }

    /// Sets the slope of command `k` (finite, V/s) from now on
    /// (fmi2SetRealInputDerivatives, first order): the command ramps from
    /// its value now over the coming steps, clamped at every instant.
    pub fn set_slope(&mut self, k: usize, slope: f64) {
        let mut signal = self.rereferenced();
        signal.slope[k] = slope;
        self.set_signal(signal);
    }

    /// The signal referred to now (the same commands from now on).
    fn rereferenced(&self) -> InputSignal {
        let old = self.sim.input_signal();
        let [um, ut] = old.commanded_at(self.sim.time());
        InputSignal {
            value: Inputs { um, ut },
            slope: old.slope,
            t_ref: self.sim.time(),
        }
    }

    fn set_signal(&mut self, signal: InputSignal) {
        let old = self.sim.input_signal();
        let t = self.sim.time();
        if signal.slope == old.slope && signal.commanded_at(t) == old.commanded_at(t) {
            return;
        }
        self.sim.set_input_signal(signal);
        self.outputs.set(None);
    }

    /// The commands as set (before clamping) now, V.
    pub fn commanded(&self) -> [f64; 2] {
        self.sim.input_signal().commanded_at(self.sim.time())
    }

    /// The slopes of the commands, V/s (0: held).
    pub fn slopes(&self) -> [f64; 2] {
        self.sim.input_signal().slope
    }

    /// The clamped commands now, V.
    pub fn inputs(&self) -> Inputs {
        let [um, ut] = self.sim.inputs();
        Inputs { um, ut }
    }

    /// Advances by `h` with the inputs held or ramped by their slopes; on
    /// error nothing changed.
    pub fn step(&mut self, h: f64) -> Result<(), FullModelError> {
        self.sim.step(h)?;
        self.outputs.set(None);
        Ok(())
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.sim.time()
    }

    /// The full model's outputs now (evaluated once per change).
    pub fn outputs(&self) -> FullOutputs {
        if let Some(o) = self.outputs.get() {
            return o;
        }
        let o = self.sim.model().outputs(
            self.sim.state(),
            self.sim.inputs(),
            &mut self.ws.borrow_mut(),
        );
        self.outputs.set(Some(o));
        o
    }

    /// Component `k` of [`FullRun::equivalent_state`] when it is pitch or
    /// yaw, read off the state without evaluating the graph (what a master
    /// asks for at every communication step); `None` for the others.
    pub fn angle(&self, k: usize) -> Option<f64> {
        let [pitch, yaw] = self.sim.model().angles(self.sim.state());
        match k {
            THETA => Some(pitch),
            PSI => Some(yaw),
            _ => None,
        }
    }

    /// The outputs in the reduced model's form, with the same meaning:
    /// `stored_energy` adds the gravitational potential at the full
    /// model's pitch (`Beam::potential_energy`, docs/model.md section 3) to the
    /// graph's stored energy, since the bond graph has gravity as a
    /// source, not a potential (its stored energy is kinetic, pads, cable
    /// and magnetic).
    pub fn plant_outputs(&self) -> Outputs {
        let mut o = self.outputs().as_plant_outputs();
        o.stored_energy += self.plant.beam().potential_energy(o.pitch);
        o
    }

    /// The outputs only the full model has, in
    /// [`crate::variables::FULL_OUTPUTS`] order.
    pub fn extra_outputs(&self) -> [f64; 4] {
        let o = self.outputs();
        let [x, y, z] = o.pivot_deflection;
        [o.roll, x, y, z]
    }

    /// The reduced plant of the same parameters and effects.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The reduced model's state equivalent to the full model's now
    /// ([`equivalent_state`]).
    pub fn equivalent_state(&self) -> State {
        equivalent_state(&self.plant, &self.plant_outputs())
    }

    /// Switches effects at run time: the bond graph is rebuilt with them
    /// and the 61 states carried over when they keep their meaning (the
    /// same state names: every switch but `armature_inductance`, which
    /// trades the armature's flux linkage for a charge observer and is
    /// refused with that reason).
    pub fn set_effects(&mut self, config: &Config, effects: Effects) -> Result<(), FullModelError> {
        let model = FullTrms::new(&config.parameters, effects, config.pads)?;
        let names = |m: &FullTrms| -> Vec<String> {
            m.equations()
                .states()
                .iter()
                .map(|s| s.name.clone())
                .collect()
        };
        if names(&model) != names(self.sim.model())
            || effects.is_on(Effect::ArmatureInductance)
                != self.plant.effects().is_on(Effect::ArmatureInductance)
        {
            return Err(FullModelError::Invalid(
                "armature_inductance cannot be switched while the full model runs: its armature state changes meaning (flux linkage or charge observer); set it before fmi2ExitInitializationMode".into(),
            ));
        }
        let config = Config { effects, ..*config };
        let mut next = Self::build(
            &config,
            model,
            *self.sim.state(),
            self.sim.time(),
            self.rtol,
        )?;
        next.sim.set_input_signal(self.sim.input_signal());
        *self = next;
        Ok(())
    }
}

impl FullRun {
    /// fmi2GetDirectionalDerivative with `model = full` (FMI 2.0 section
    /// 2.1.9; in Co-Simulation the partial derivatives of the outputs
    /// with respect to the inputs at the communication point): `out =
    /// (d unknowns / d knowns) seed`, exact, with the full model's state
    /// held. The knowns are the inputs Um and Ut (the continuous states of
    /// the model description are the reduced model's, which the 61-state
    /// model reads out but does not have: refused with that reason). The
    /// unknowns are the outputs (their direct feedthrough from the tape,
    /// [`FullTrms::output_derivative`]) and the state derivatives `der(x)`,
    /// which read the reduced model's rates at the equivalent state, so
    /// their derivative is `A dx_eq + B du`, the reduced model's Jacobians
    /// at that state applied to the change of the equivalent state (through
    /// the outputs it is made of) and of the commands. A command outside
    /// the amplifiers' range is clamped: the derivative with respect to it
    /// is 0. Writes `out` only when every row is valid.
    pub fn directional_derivative(
        &self,
        unknowns: &[&Variable],
        knowns: &[(&Variable, f64)],
        out: &mut [f64],
    ) -> Result<(), FmuError> {
        let mut du = [0.0; 2];
        for &(v, dv) in knowns {
            let Access::Input(k) = v.access else {
                return Err(FmuError::InvalidArgument(format!(
                    "known '{}' (vr {}) is refused with model = full: the knowns are the inputs Um and Ut (the continuous states of modelDescription.xml are the reduced model's, which the 61-state model reads out but does not have as independent states)",
                    v.name, v.value_reference
                )));
            };
            if !dv.is_finite() {
                return Err(FmuError::NonFinite {
                    name: format!("dvKnown for '{}'", v.name),
                    value: dv,
                });
            }
            du[k] += dv;
        }
        for v in unknowns {
            let valid = matches!(
                v.access,
                Access::Output(_) | Access::Derivative(_) | Access::FullOutput(_)
            ) || (matches!(v.access, Access::State(_))
                && v.causality == Causality::Output);
            if !valid {
                return Err(FmuError::InvalidArgument(format!(
                    "unknown '{}' (vr {}) is neither a state derivative nor an output",
                    v.name, v.value_reference
                )));
            }
        }
        let commanded = self.commanded();
        for k in 0..2 {
            if clamp_command(commanded[k]).1 {
                du[k] = 0.0;
            }
        }
        let u = self.inputs();
        let d = self
            .sim
            .model()
            .output_derivative(
                self.sim.state(),
                [u.um, u.ut],
                du,
                &mut self.ws.borrow_mut(),
            )
            .as_plant_outputs();
        let d_outputs = d.to_array();
        // The equivalent state is linear in the rates, speeds and currents
        // at a given pitch, which does not depend on the commands.
        let x_eq = self.equivalent_state();
        let mut d_eq = equivalent_state(
            &self.plant,
            &Outputs {
                pitch: x_eq[THETA],
                ..d
            },
        );
        d_eq[THETA] = 0.0;
        d_eq[PSI] = 0.0;
        let d_rates = self.plant.jacobian(&x_eq, &u) * d_eq
            + self.plant.input_jacobian(&u) * nalgebra::Vector2::new(du[0], du[1]);
        for (slot, v) in out.iter_mut().zip(unknowns) {
            *slot = match v.access {
                Access::Output(i) => d_outputs[i],
                Access::Derivative(k) => d_rates[k],
                // Pitch, yaw, roll and the pivot deflections are states.
                _ => 0.0,
            };
        }
        Ok(())
    }
}

/// The reduced model's state equivalent to outputs `o` (of the full model):
/// pitch and yaw; the rotors' absolute spin momenta `h = J (w_rel + beam
/// rate about the rotor axis)` (`psi' cos theta` for the main rotor on
/// z_b, `-theta'` for the tail rotor on y_b, when the rotors are coupled to
/// the beam); the beam's momenta from the rates, inverting
/// [`crate::plant::beam::Beam::flows`] (`p_theta = I_y theta' - h_t`,
/// `p_psi = J_psi(theta) psi' + h_m cos theta`); the armature currents.
/// For outputs of the reduced model itself it returns the state they came
/// from (a test checks it).
pub fn equivalent_state(plant: &Plant, o: &Outputs) -> State {
    let p = plant.parameters();
    let b = plant.beam();
    let coupled = b.rotor_coupling;
    let cos = o.pitch.cos();
    let (spin_m, spin_t) = if coupled {
        (o.omega_main + o.yaw_rate * cos, o.omega_tail - o.pitch_rate)
    } else {
        (o.omega_main, o.omega_tail)
    };
    let (h_m, h_t) = (p.Jmrz * spin_m, p.Jtry * spin_t);
    let (p_theta, p_psi) = {
        let (pt, pp) = (b.iy * o.pitch_rate, b.yaw_inertia(o.pitch) * o.yaw_rate);
        if coupled {
            (pt - h_t, pp + h_m * cos)
        } else {
            (pt, pp)
        }
    };
    let mut x = State::zeros();
    x[THETA] = o.pitch;
    x[PSI] = o.yaw;
    x[P_THETA] = p_theta;
    x[P_PSI] = p_psi;
    x[H_M] = h_m;
    x[H_T] = h_t;
    x[I_M] = o.i_main;
    x[I_T] = o.i_tail;
    x
}
