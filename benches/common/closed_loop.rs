//! The closed-loop case of the benchmark: a discrete PID on pitch
//! and yaw with the bond-graph paper's Table 2 gains, shared by the bench and the
//! tests (`#[path]`-included), so both run the same controller.
//!
//! The controller is the library's ([`trms::controller`], the law of
//! TRMS_PID.fmu): one [`Axis`] per loop with the [`Gains`] of Table 2,
//! applied at the sample it is computed (no delay), and with the
//! benchmark's derivative filter [`BENCH_FILTER`] = 50 ms, kept from
//! before the PID FMU so that the benchmark's figures stay comparable
//! (with it the loop limit-cycles: a hard case for the integrator, which is
//! what the benchmark wants; TRMS_PID.fmu's default is 1 ms).

#![allow(dead_code)]

use trms::controller::{Axis, Gains, LIMIT};
use trms::plant::{Inputs, Plant, State, STATES};
use trms::simulation::InputSignal;
use trms::solver::{OdeSystem, Rosenbrock, SolverSettings};

/// The benchmark's derivative filter time constant, s.
pub const BENCH_FILTER: f64 = 0.05;

/// The pitch reference: a square wave between -0.25 and -0.40 rad, 15 s
/// halves, starting high.
pub fn pitch_reference(t: f64) -> f64 {
    if t.rem_euclid(30.0) < 15.0 {
        -0.25
    } else {
        -0.40
    }
}

/// The yaw reference: 0, then 0.3 rad from 5 s, -0.3 from 35 s, 0.15 from
/// 65 s, 0 from 95 s.
pub fn yaw_reference(t: f64) -> f64 {
    match t {
        t if t >= 95.0 => 0.0,
        t if t >= 65.0 => 0.15,
        t if t >= 35.0 => -0.3,
        t if t >= 5.0 => 0.3,
        _ => 0.0,
    }
}

/// Both loops.
#[derive(Clone, Copy, Debug)]
pub struct Controller {
    gains: [Gains; 2],
    axes: [Axis; 2],
}

impl Default for Controller {
    fn default() -> Self {
        Controller {
            gains: [Gains::pitch(), Gains::yaw()].map(|g| Gains {
                tf: BENCH_FILTER,
                ..g
            }),
            axes: [Axis::default(); 2],
        }
    }
}

impl Controller {
    /// (Um, Ut) at time `t` from the measured (pitch, yaw), for a step `h`.
    pub fn commands(&mut self, t: f64, pitch: f64, yaw: f64, h: f64) -> [f64; 2] {
        let e = [pitch_reference(t) - pitch, yaw_reference(t) - yaw];
        [0, 1].map(|k| self.axes[k].advance(&self.gains[k], LIMIT, e[k], h).u)
    }
}

/// The plant with inputs `u0 + slope (t - t0)` over one step, clamped
/// (the library's [`InputSignal`]).
struct Ramp<'a> {
    plant: &'a Plant,
    input: InputSignal,
}

impl OdeSystem<STATES> for Ramp<'_> {
    fn rhs(&self, t: f64, x: &State) -> State {
        self.plant.derivatives(x, &self.input.at(t))
    }
    fn jacobian(&self, t: f64, x: &State, _: &State) -> nalgebra::SMatrix<f64, STATES, STATES> {
        self.plant.jacobian(x, &self.input.at(t))
    }
}

/// The reference: Rodas4 on the full plant at rtol 1e-12, one exact
/// landing per communication step.
pub struct Reference {
    plant: Plant,
    pub solver: Rosenbrock<STATES>,
    /// The state after the last step.
    pub x: State,
}

impl Reference {
    /// At rest, rtol 1e-12.
    pub fn new(plant: Plant) -> Self {
        Self::with(plant, 1e-12)
    }

    /// At rest, at `rtol`.
    pub fn with(plant: Plant, rtol: f64) -> Self {
        let b = plant.beam();
        let p = plant.parameters();
        let scale = State::from([1.0, 1.0, b.iy, b.iz, 10.0 * p.Jmrz, 10.0 * p.Jtry, 1.0, 1.0]);
        let solver = Rosenbrock::new(SolverSettings {
            rtol,
            atol: scale * rtol,
            max_step: f64::INFINITY,
            max_steps_per_call: 10_000_000,
        })
        .unwrap();
        let x = plant.rest_state();
        Reference { plant, solver, x }
    }

    /// One communication step from `t` with inputs `u + slope (s - t)`.
    pub fn step(&mut self, t: f64, h: f64, u: [f64; 2], slope: [f64; 2]) {
        let ode = Ramp {
            plant: &self.plant,
            input: InputSignal {
                value: Inputs { um: u[0], ut: u[1] },
                slope,
                t_ref: t,
            },
        };
        self.solver.restart();
        self.solver.integrate(&ode, t, &mut self.x, t + h).unwrap();
    }
}
