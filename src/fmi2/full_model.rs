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
//! Input ramps (fmi2SetRealInputDerivatives) are not supported with the
//! full model: [`FullSimulation`] integrates with its inputs held (the
//! co-simulation contract), so a non-zero slope is refused with a reason
//! by the instance.

use std::cell::{Cell, RefCell};
use std::fmt;

use crate::bond_graph::equations::Workspace;
use crate::bond_graph::trms::{FullOutputs, FullSimulation, FullState, FullTrms, Lookahead};
use crate::bond_graph::BondGraphError;
use crate::config::Config;
use crate::plant::index::{H_M, H_T, I_M, I_T, PSI, P_PSI, P_THETA, THETA};
use crate::plant::interface::clamp_command;
use crate::plant::{Effect, Effects, Inputs, Outputs, Plant, PlantError, State};
use crate::solver::{IntegratorMemory, SolverError};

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
    /// The commands as the master set them (before clamping), V.
    pub commanded: [f64; 2],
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
    commanded: [f64; 2],
    rtol: f64,
    ws: RefCell<Workspace>,
    outputs: Cell<Option<FullOutputs>>,
}

impl fmt::Debug for FullRun {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("FullRun")
            .field("time", &self.sim.time())
            .field("commanded", &self.commanded)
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
            commanded: [0.0; 2],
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
        if let Some((name, v)) = [("Um", snapshot.commanded[0]), ("Ut", snapshot.commanded[1])]
            .into_iter()
            .find(|(_, v)| !v.is_finite())
        {
            return Err(FullModelError::Invalid(format!(
                "{name} = {v} is not finite"
            )));
        }
        let model = FullTrms::new(&config.parameters, config.effects, config.pads)?;
        let mut run = Self::build(config, model, snapshot.state, snapshot.time, rtol)?;
        run.set_commands(snapshot.commanded);
        // After set_commands, which restarts the integrator on a change.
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
            commanded: self.commanded,
            memory: self.sim.memory(),
            lookahead: self.sim.lookahead(),
        }
    }

    /// Sets both commands (finite; clamped to the amplifiers' range, as in
    /// the reduced model).
    pub fn set_commands(&mut self, commanded: [f64; 2]) {
        self.commanded = commanded;
        self.sim.set_inputs(commanded[0], commanded[1]);
        self.outputs.set(None);
    }

    /// The commands as set (before clamping), V.
    pub fn commanded(&self) -> [f64; 2] {
        self.commanded
    }

    /// The clamped commands, V.
    pub fn inputs(&self) -> Inputs {
        let [um, ut] = self.commanded.map(|x| clamp_command(x).0);
        Inputs { um, ut }
    }

    /// Advances by `h` with the inputs held; on error nothing changed.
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
        next.set_commands(self.commanded);
        *self = next;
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
