//! Trim and linearization of the plant, for controller design: the
//! steady state and the commands that hold a given pitch and yaw (or the
//! steady state a given pair of commands reaches), and the linear model
//! (A, B, C, D) at an operating point from the plant's analytic Jacobians
//! ([`Plant::jacobian`], [`Plant::input_jacobian`],
//! [`Plant::output_jacobian`]), with its modes ([`modes`]) and its export
//! as JSON and MATLAB MAT file ([`export`]).
//!
//! The same plant as the FMU and the simulation: a trim point is a fixed
//! point of [`Plant::derivatives`], and the linear model is the exact
//! derivative of the FMU's ModelExchange right-hand side there.

pub mod export;
pub mod modes;

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

use trms::plant::interface::COMMAND_LIMIT;
use trms::plant::{
    check_state, index::*, Effect, Inputs, Parameters, Plant, PlantError, State, OUTPUTS,
    OUTPUT_NAMES, STATES,
};
use trms::variables::{state_name, INPUT_NAMES};

/// The largest state rate a trimmed point may leave (every component of
/// dx/dt, in SI units per second).
pub const TRIM_TOLERANCE: f64 = 1e-10;

/// What to hold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TrimTarget {
    /// Pitch and yaw, rad: find the commands and the rotor speeds.
    Angles {
        /// Pitch, rad.
        pitch: f64,
        /// Yaw, rad.
        yaw: f64,
    },
    /// Commands Um, Ut, V: find where the beam settles.
    Commands {
        /// Main command, V.
        um: f64,
        /// Tail command, V.
        ut: f64,
    },
}

/// A state with the commands that go with it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OperatingPoint {
    /// The state x (docs/model.md section 4 order).
    pub state: State,
    /// The commands, V, within [-2.5, 2.5].
    pub inputs: Inputs,
}

/// Why a trim or a linearization is refused.
#[derive(Error, Debug, Clone, PartialEq)]
pub enum LinearizeError {
    /// A target, state or command that is not a finite number.
    #[error("{name} = {value} is not a finite number")]
    NonFinite {
        /// What was given.
        name: String,
        /// The value.
        value: f64,
    },
    /// A command outside the amplifiers' range.
    #[error("{command} = {value} V is outside the amplifiers' range [-{COMMAND_LIMIT}, {COMMAND_LIMIT}] V")]
    CommandRange {
        /// Um or Ut.
        command: &'static str,
        /// The value.
        value: f64,
    },
    /// A target that needs a motor voltage the amplifier cannot give
    /// within +-2.5 V.
    #[error("{target} cannot be held within +-{COMMAND_LIMIT} V: it needs a {motor} motor voltage of {needed:.3} V, and {command} in [-{COMMAND_LIMIT}, {COMMAND_LIMIT}] V gives [{low:.3}, {high:.3}] V")]
    VoltageOutOfReach {
        /// The target, in words.
        target: String,
        /// main or tail.
        motor: &'static str,
        /// Um or Ut.
        command: &'static str,
        /// The voltage the steady state needs, V.
        needed: f64,
        /// The amplifier's voltage at -2.5 V.
        low: f64,
        /// The amplifier's voltage at +2.5 V.
        high: f64,
    },
    /// No steady state found (Newton's method did not converge).
    #[error("no steady state for {target}: {why}")]
    NoSteadyState {
        /// The target, in words.
        target: String,
        /// What went wrong.
        why: String,
    },
    /// The plant refused its parameters.
    #[error(transparent)]
    Plant(#[from] PlantError),
}

/// The states that carry dynamics: all eight, or the first six when the
/// armature inductance is off (the current states are then frozen and
/// the currents quasi-static).
pub fn active_states(plant: &Plant) -> usize {
    if plant.effects().is_on(Effect::ArmatureInductance) {
        STATES
    } else {
        I_M
    }
}

fn finite(name: &str, value: f64) -> Result<(), LinearizeError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(LinearizeError::NonFinite {
            name: name.to_string(),
            value,
        })
    }
}

impl TrimTarget {
    fn describe(&self) -> String {
        match *self {
            TrimTarget::Angles { pitch, yaw } => format!("pitch = {pitch} rad, yaw = {yaw} rad"),
            TrimTarget::Commands { um, ut } => format!("Um = {um} V, Ut = {ut} V"),
        }
    }
}

/// An initial guess of the rotor speed that gives `thrust` with
/// coefficients (forward, reverse), rad/s.
fn speed_for_thrust(thrust: f64, forward: f64, reverse: f64) -> f64 {
    if thrust >= 0.0 {
        (thrust / forward).sqrt()
    } else {
        -(-thrust / reverse).sqrt()
    }
}

/// The first guess of the steady state for a target: rotor speeds from
/// the moments to balance (angles) or from the motors' balance with the
/// linear gain (commands), momenta and currents to match. Newton's method
/// refines it on the full model.
fn first_guess(p: &Parameters, plant: &Plant, target: TrimTarget) -> (State, Inputs) {
    let beam = plant.beam();
    let (theta, psi, wm, wt) = match target {
        TrimTarget::Angles { pitch, yaw } => {
            let gravity = beam.g1 * pitch.cos() + beam.g2 * pitch.sin();
            let wm = speed_for_thrust(gravity / p.lm, p.Cmtp, p.Cmtn);
            let cable = [p.K3, p.K2, p.K1, p.K0];
            let a = yaw.abs();
            let m =
                yaw * (((cable[0] / 4.0 * a + cable[1] / 3.0) * a + cable[2] / 2.0) * a + cable[3]);
            let drag = p.Cdm * wm * wm.abs() * pitch.cos();
            let wt = speed_for_thrust((m + drag) / (p.lt * pitch.cos()), p.Cttp, p.Cttn);
            (pitch, yaw, wm, wt)
        }
        TrimTarget::Commands { um, ut } => {
            // Ka (V - Ka w)/Ra = Cv w + Cd w|w|: a quadratic in |w|.
            let w = |v: f64, ka: f64, ra: f64, cv: f64, cd: f64| {
                let (b, c) = (cv + ka * ka / ra, ka * v.abs() / ra);
                v.signum() * (2.0 * c / (b + (b * b + 4.0 * cd * c).sqrt()))
            };
            let [vm, vt] = plant.motor_voltages(&Inputs { um, ut });
            let wm = w(vm, p.Kam, p.Ram, p.Cmv, p.Cdm);
            let wt = w(vt, p.Kat, p.Rat, p.Ctv, p.Cdt);
            let thrust = if wm >= 0.0 { p.Cmtp } else { p.Cmtn } * wm * wm.abs();
            let r = beam.g1.hypot(beam.g2);
            let alpha = beam.g1.atan2(beam.g2);
            let theta = (p.lm * thrust / r).clamp(-1.0, 1.0).asin() - alpha;
            let moment = p.lt * p.Cttp * wt * wt.abs() * theta.cos();
            (theta, moment / p.K0.max(1e-6), wm, wt)
        }
    };
    let mut x = State::zeros();
    x[THETA] = theta;
    x[PSI] = psi;
    x[H_M] = p.Jmrz * wm;
    x[H_T] = p.Jtry * wt;
    if plant.effects().is_on(Effect::ReactionTorque) {
        // Beam at rest: theta' = (p_theta + h_t)/I_y = 0, psi' = 0.
        x[P_THETA] = -x[H_T];
        x[P_PSI] = x[H_M] * theta.cos();
    }
    x[I_M] = (p.Cmv * wm) / p.Kam;
    x[I_T] = (p.Ctv * wt) / p.Kat;
    let u = match target {
        TrimTarget::Commands { um, ut } => Inputs { um, ut },
        TrimTarget::Angles { .. } => Inputs {
            um: (p.Ram * x[I_M] + p.Kam * wm) / p.a1,
            ut: (p.Rat * x[I_T] + p.Kat * wt) / p.b1,
        },
    };
    (x, u)
}

/// The steady state for `target`: a fixed point of the plant's rates
/// (every component of dx/dt below [`TRIM_TOLERANCE`]), found by Newton's
/// method on the rates with the analytic Jacobian (the unknowns: the
/// states besides pitch and yaw and the two commands for an angle target,
/// all states for a command target), from a physical first guess, with
/// the step halved until the Newton correction shrinks (the natural
/// monotonicity test, Deuflhard). A target that needs a command outside
/// +-2.5 V is refused, naming the command it needs. With the armature
/// inductance off the current states are set to the quasi-static
/// currents (they carry no dynamics).
pub fn trim(plant: &Plant, target: TrimTarget) -> Result<OperatingPoint, LinearizeError> {
    let TrimTarget::Angles { .. } = target else {
        return solve_trim(plant, target);
    };
    // The steady state depends on the commands only through the motor
    // voltages: solve with the linear gain V = a1 U, b1 U (no limit on U,
    // no stationary point of the polynomial for Newton to stall on), then
    // find the commands that give those voltages through the actual gain.
    let p = plant.parameters();
    let mut effects = plant.effects();
    effects.set(Effect::InterfaceNonlinearity, false);
    let linear = Plant::new(*p, effects)?;
    let point = solve_trim(&linear, target)?;
    let voltages = linear.motor_voltages(&point.inputs);
    let mut u = [0.0; 2];
    for k in 0..2 {
        let gain = |x: f64| {
            let c = if k == 0 {
                Inputs { um: x, ut: 0.0 }
            } else {
                Inputs { um: 0.0, ut: x }
            };
            plant.motor_voltages(&c)[k]
        };
        let (lo, hi) = (gain(-COMMAND_LIMIT), gain(COMMAND_LIMIT));
        if !(lo..=hi).contains(&voltages[k]) {
            return Err(LinearizeError::VoltageOutOfReach {
                target: target.describe(),
                motor: ["main", "tail"][k],
                command: INPUT_NAMES[k],
                needed: voltages[k],
                low: lo,
                high: hi,
            });
        }
        // The gain is monotone on the range (docs/model.md section 2): bisection.
        let (mut a, mut b) = (-COMMAND_LIMIT, COMMAND_LIMIT);
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if gain(m) < voltages[k] {
                a = m;
            } else {
                b = m;
            }
        }
        u[k] = 0.5 * (a + b);
    }
    let point = OperatingPoint {
        state: point.state,
        inputs: Inputs { um: u[0], ut: u[1] },
    };
    let rate = plant.derivatives(&point.state, &point.inputs).amax();
    if rate > TRIM_TOLERANCE {
        return Err(LinearizeError::NoSteadyState {
            target: target.describe(),
            why: format!("the commands through the nonlinear gain leave a rate of {rate:e}"),
        });
    }
    Ok(point)
}

fn solve_trim(plant: &Plant, target: TrimTarget) -> Result<OperatingPoint, LinearizeError> {
    let described = target.describe();
    match target {
        TrimTarget::Angles { pitch, yaw } => {
            finite("pitch", pitch)?;
            finite("yaw", yaw)?;
            if pitch.cos() <= 0.0 {
                return Err(LinearizeError::NoSteadyState {
                    target: described,
                    why: "the beam is past the vertical (|pitch| >= pi/2): the tail thrust cannot hold the yaw there".into(),
                });
            }
        }
        TrimTarget::Commands { um, ut } => {
            finite("Um", um)?;
            finite("Ut", ut)?;
            for (command, value) in [("Um", um), ("Ut", ut)] {
                if value.abs() > COMMAND_LIMIT {
                    return Err(LinearizeError::CommandRange { command, value });
                }
            }
            if !plant.effects().is_on(Effect::CableStiffness) {
                return Err(LinearizeError::NoSteadyState {
                    target: described,
                    why: "cable_stiffness is off: nothing restores the yaw, so constant commands hold no yaw angle (trim by angles instead)".into(),
                });
            }
        }
    }
    let n = active_states(plant);
    let by_angles = matches!(target, TrimTarget::Angles { .. });
    // Unknown k: a state index (< STATES) or STATES + input index.
    let unknowns: Vec<usize> = if by_angles {
        (P_THETA..n).chain([STATES, STATES + 1]).collect()
    } else {
        (0..n).collect()
    };
    let (mut x, mut u) = first_guess(plant.parameters(), plant, target);
    let get = |x: &State, u: &Inputs| -> DVector<f64> {
        DVector::from_iterator(
            n,
            unknowns.iter().map(|&k| match k {
                STATES => u.um,
                k if k == STATES + 1 => u.ut,
                k => x[k],
            }),
        )
    };
    let put = |z: &DVector<f64>, x: &mut State, u: &mut Inputs| {
        for (&k, &v) in unknowns.iter().zip(z.iter()) {
            match k {
                STATES => u.um = v,
                k if k == STATES + 1 => u.ut = v,
                k => x[k] = v,
            }
        }
    };
    let residual = |x: &State, u: &Inputs| -> DVector<f64> {
        let f = plant.derivatives(x, u);
        DVector::from_iterator(n, f.iter().take(n).copied())
    };
    let jacobian = |x: &State, u: &Inputs| -> DMatrix<f64> {
        let (a, b) = (plant.jacobian(x, u), plant.input_jacobian(u));
        DMatrix::from_fn(n, n, |i, j| match unknowns[j] {
            k if k >= STATES => b[(i, k - STATES)],
            k => a[(i, k)],
        })
    };
    let newton_step = |x: &State, u: &Inputs, j: &DMatrix<f64>| -> Option<DVector<f64>> {
        j.clone().lu().solve(&residual(x, u))
    };
    let fail = |why: String| LinearizeError::NoSteadyState {
        target: described.clone(),
        why,
    };
    if let TrimTarget::Commands { .. } = target {
        // The main thrust's moment against the largest gravity moment
        // R = sqrt(G1^2 + G2^2) (at the first guess's rotor speed).
        let lift = plant.parameters().lm * plant.port_variables(&x, &u).thrust[0];
        let r = plant.beam().g1.hypot(plant.beam().g2);
        if lift.abs() > r {
            return Err(fail(format!(
                "the main thrust's moment, about {lift:.4} N m, exceeds the largest gravity moment {r:.4} N m: the beam turns over"
            )));
        }
    }
    // Converged: every rate ten times below the requirement (rounding in
    // di/dt = (V - Ra i - Ka W)/La alone is about 3e-12 A/s).
    let done = |x: &State, u: &Inputs| residual(x, u).amax() <= 0.1 * TRIM_TOLERANCE;
    let mut converged = done(&x, &u);
    for _ in 0..200 {
        if converged {
            break;
        }
        let j = jacobian(&x, &u);
        let dz = newton_step(&x, &u, &j).ok_or_else(|| {
            fail("the Jacobian is singular (the steady state is not unique)".into())
        })?;
        let z = get(&x, &u);
        let size = dz.norm();
        let mut lambda = 1.0;
        loop {
            let (mut xt, mut ut) = (x, u);
            put(&(&z - &dz * lambda), &mut xt, &mut ut);
            let next = j.clone().lu().solve(&residual(&xt, &ut));
            let shrinks = next
                .as_ref()
                .is_some_and(|d| d.iter().all(|v| v.is_finite()) && d.norm() < size);
            if shrinks || done(&xt, &ut) {
                x = xt;
                u = ut;
                break;
            }
            lambda *= 0.5;
            if lambda < 1e-10 {
                return Err(fail(
                    "Newton's method stalls (no steady state near the first guess)".into(),
                ));
            }
        }
        converged = done(&x, &u);
    }
    if !converged {
        return Err(fail(
            "Newton's method did not converge in 200 iterations".into(),
        ));
    }
    if n < STATES {
        let v = plant.port_variables(&x, &u);
        x[I_M] = v.current[0];
        x[I_T] = v.current[1];
    }
    Ok(OperatingPoint {
        state: x,
        inputs: u,
    })
}

/// The linear model dx = A dx + B du, dy = C dx + D du at an operating
/// point, over the active states (see [`active_states`]) and the 12
/// outputs, every row and column named.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearModel {
    /// The operating point.
    pub point: OperatingPoint,
    /// The names of the states (the FMU's: pitch, yaw, p_theta, ...).
    pub states: Vec<&'static str>,
    /// The inputs: Um, Ut.
    pub inputs: Vec<&'static str>,
    /// The outputs (the FMU's).
    pub outputs: Vec<&'static str>,
    /// A = df/dx.
    pub a: DMatrix<f64>,
    /// B = df/du.
    pub b: DMatrix<f64>,
    /// C = dy/dx.
    pub c: DMatrix<f64>,
    /// D = dy/du.
    pub d: DMatrix<f64>,
}

/// Linearizes `plant` at `point`: the analytic Jacobians, restricted to
/// the active states. Refuses a non-finite state or command and a
/// command outside +-2.5 V (the clamp has no derivative there).
pub fn linearize(plant: &Plant, point: &OperatingPoint) -> Result<LinearModel, LinearizeError> {
    check_state(&point.state)?;
    let u = point.inputs;
    for (command, value) in [("Um", u.um), ("Ut", u.ut)] {
        finite(command, value)?;
        if value.abs() > COMMAND_LIMIT {
            return Err(LinearizeError::CommandRange { command, value });
        }
    }
    let n = active_states(plant);
    let x = &point.state;
    let (a, b) = (plant.jacobian(x, &u), plant.input_jacobian(&u));
    let (c, d) = plant.output_jacobian(x, &u);
    Ok(LinearModel {
        point: *point,
        states: (0..n).map(state_name).collect(),
        inputs: INPUT_NAMES.to_vec(),
        outputs: OUTPUT_NAMES.to_vec(),
        a: DMatrix::from_fn(n, n, |i, j| a[(i, j)]),
        b: DMatrix::from_fn(n, 2, |i, j| b[(i, j)]),
        c: DMatrix::from_fn(OUTPUTS, n, |i, j| c[(i, j)]),
        d: DMatrix::from_fn(OUTPUTS, 2, |i, j| d[(i, j)]),
    })
}
