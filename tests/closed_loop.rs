//! The integration after input changes (the exponential split,
//! `trms::solver::ExponentialSplit`) against an independent reference: the
//! full 8-state plant integrated by Rodas4 at rtol 1e-12 between the same
//! held (or ramped) inputs, landing on every communication point. Cases:
//! the seed paper's sine inputs sampled at every communication point and
//! the PID closed loop of the benchmark, at 1, 10 and 50 ms, with and
//! without armature inductance, with and without input derivatives.

#[path = "../benches/common/closed_loop.rs"]
mod closed_loop;

use closed_loop::Controller;
use trms::plant::{index, Effect, Effects, Inputs, Parameters, Plant, State, STATES};
use trms::simulation::{Simulation, DEFAULT_TOLERANCE};
use trms::solver::{OdeSystem, Rosenbrock, SolverSettings};

/// The plant with inputs `u0 + slope (t - t0)` over one step.
struct Ramp<'a> {
    plant: &'a Plant,
    u0: [f64; 2],
    slope: [f64; 2],
    t0: f64,
}

impl Ramp<'_> {
    fn u(&self, t: f64) -> Inputs {
        let c = |k: usize| (self.u0[k] + self.slope[k] * (t - self.t0)).clamp(-2.5, 2.5);
        Inputs { um: c(0), ut: c(1) }
    }
}

impl OdeSystem<STATES> for Ramp<'_> {
    fn rhs(&self, t: f64, x: &State) -> State {
        self.plant.derivatives(x, &self.u(t))
    }
    fn jacobian(&self, t: f64, x: &State, _: &State) -> nalgebra::SMatrix<f64, STATES, STATES> {
        self.plant.jacobian(x, &self.u(t))
    }
}

/// The reference: Rodas4 on the full plant at rtol 1e-12, one exact
/// landing per communication step.
struct Reference {
    plant: Plant,
    solver: Rosenbrock<STATES>,
    x: State,
}

impl Reference {
    fn new(plant: Plant) -> Self {
        Self::with(plant, 1e-12)
    }

    fn with(plant: Plant, rtol: f64) -> Self {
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

    fn step(&mut self, t: f64, h: f64, u: [f64; 2], slope: [f64; 2]) {
        let ode = Ramp {
            plant: &self.plant,
            u0: u,
            slope,
            t0: t,
        };
        self.solver.restart();
        self.solver.integrate(&ode, t, &mut self.x, t + h).unwrap();
    }
}

/// How the inputs are chosen at each communication point.
#[derive(Clone, Copy, Debug)]
enum Drive {
    /// (Um, Ut) as functions of time, passed with their exact slopes or not.
    Sine {
        um: (f64, f64),
        ut: (f64, f64),
        slopes: bool,
    },
    /// The benchmark's PID from the measured pitch and yaw.
    Pid,
}

/// Largest differences from the reference over the run: angles (rad),
/// rotor momenta (relative to the largest momentum), currents (A) at the
/// communication points; and the internal steps per communication step.
#[derive(Debug)]
struct Deviation {
    angle: f64,
    angle_30s: f64,
    rotor: f64,
    current: f64,
    steps_per_cs: f64,
}

fn run(effects: Effects, drive: Drive, h: f64, duration: f64) -> Deviation {
    run_at(effects, drive, h, duration, DEFAULT_TOLERANCE)
}

fn run_at(effects: Effects, drive: Drive, h: f64, duration: f64, rtol: f64) -> Deviation {
    let plant = Plant::new(Parameters::default(), effects).unwrap();
    let mut reference = Reference::new(plant.clone());
    let mut sim = Simulation::at_rest(plant, rtol).unwrap();
    let (mut pid_sim, mut pid_ref) = (Controller::default(), Controller::default());
    let n = (duration / h).round() as usize;
    let mut d = Deviation {
        angle: 0.0,
        angle_30s: 0.0,
        rotor: 0.0,
        current: 0.0,
        steps_per_cs: 0.0,
    };
    let (mut h_max, mut rotor_err) = ([0.0f64; 2], [0.0f64; 2]);
    for k in 0..n {
        let t = k as f64 * h;
        let sine = |(a, f): (f64, f64)| {
            let w = 2.0 * std::f64::consts::PI * f;
            (a * (w * t).sin(), a * w * (w * t).cos())
        };
        let (u_sim, u_ref, slope) = match drive {
            Drive::Sine { um, ut, slopes } => {
                let (a, b) = (sine(um), sine(ut));
                let s = if slopes { [a.1, b.1] } else { [0.0; 2] };
                ([a.0, b.0], [a.0, b.0], s)
            }
            Drive::Pid => {
                let (x, r) = (sim.state(), reference.x);
                (
                    pid_sim.commands(t, x[index::THETA], x[index::PSI], h),
                    pid_ref.commands(t, r[index::THETA], r[index::PSI], h),
                    [0.0; 2],
                )
            }
        };
        sim.set_inputs(u_sim[0], u_sim[1]).unwrap();
        sim.set_input_slopes(slope[0], slope[1]).unwrap();
        sim.step(h).unwrap();
        reference.step(t, h, u_ref, slope);
        let (x, r) = (sim.state(), &reference.x);
        let angle = (x[index::THETA] - r[index::THETA])
            .abs()
            .max((x[index::PSI] - r[index::PSI]).abs());
        d.angle = d.angle.max(angle);
        if t + h <= 30.0 + 1e-9 {
            d.angle_30s = d.angle_30s.max(angle);
        }
        for (j, (hi, ii)) in [(index::H_M, index::I_M), (index::H_T, index::I_T)]
            .into_iter()
            .enumerate()
        {
            h_max[j] = h_max[j].max(r[hi].abs());
            rotor_err[j] = rotor_err[j].max((x[hi] - r[hi]).abs());
            d.current = d.current.max((x[ii] - r[ii]).abs());
        }
    }
    d.rotor = (0..2)
        .map(|j| rotor_err[j] / h_max[j].max(1e-300))
        .fold(0.0, f64::max);
    d.steps_per_cs = sim.statistics().steps as f64 / n as f64;
    d
}

fn effects(inductance: bool) -> Effects {
    Effects::default().with(Effect::ArmatureInductance, inductance)
}

#[test]
fn explore() {
    for h in [1e-3, 1e-2, 5e-2] {
        for ind in [true, false] {
            let t0 = std::time::Instant::now();
            let d = run(effects(ind), Drive::Pid, h, 30.0);
            println!("pid h {h} ind {ind}: {d:?} {:?}", t0.elapsed());
        }
    }
}
