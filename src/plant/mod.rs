//! The TRMS plant: the reduced-order bond-graph model of docs/model.md section 4
//! (the bond-graph paper's multibody bond graph with the pads made rigid and
//! roll locked), assembled from sub-models that each own their parameters
//! and expose their port variables:
//!
//! | sub-model | bond-graph part | module |
//! | --- | --- | --- |
//! | interface gain | modulated Se after the amplifier polynomial (seed 2.2) | [`interface`] |
//! | DC motor | electrical 1-junction (Se, R, I) + GY Ka | [`motor`] |
//! | rotor | spin I, thrust, drag R, bearing R | [`rotor`] |
//! | beam | I-field with GY/centrifugal terms, gravity, rotor-beam 0-junctions | [`beam`] |
//! | flat cable | nonlinear C on yaw (bond-graph paper eq. 10) | [`cable`] |
//! | beam damping, Coulomb friction | R elements on pitch and yaw | [`damping`] |
//!
//! An effect of docs/model.md section 6 that is off is a part that is absent
//! (`None`), not a coefficient set to zero somewhere inside an equation.

pub mod beam;
pub mod cable;
pub mod damping;
pub mod effects;
pub mod interface;
pub mod jacobian;
pub mod motor;
pub mod parameters;
pub mod rotor;
mod split;
pub mod trig;

pub use split::ARMATURE_SLOTS;

use nalgebra::SVector;
use thiserror::Error;

use beam::Beam;
use cable::FlatCable;
use damping::{CoulombFriction, ViscousDamping};
pub use effects::{Effect, Effects};
use interface::InterfaceGain;
use motor::DcMotor;
pub use parameters::{Parameters, PARAMETERS};
use rotor::Rotor;
use trig::sin_cos;

/// Number of states.
pub const STATES: usize = 8;

/// The state vector x = [theta, psi, p_theta, p_psi, h_m, h_t, i_m, i_t]
/// (docs/model.md section 4): the energy variables of the storage elements.
pub type State = SVector<f64, STATES>;

/// Index of each state in [`State`].
pub mod index {
    /// Pitch angle theta, rad.
    pub const THETA: usize = 0;
    /// Yaw angle psi, rad.
    pub const PSI: usize = 1;
    /// Pitch momentum p_theta, N m s.
    pub const P_THETA: usize = 2;
    /// Yaw momentum p_psi, N m s.
    pub const P_PSI: usize = 3;
    /// Main rotor spin momentum h_m, N m s.
    pub const H_M: usize = 4;
    /// Tail rotor spin momentum h_t, N m s.
    pub const H_T: usize = 5;
    /// Main armature current i_m, A.
    pub const I_M: usize = 6;
    /// Tail armature current i_t, A.
    pub const I_T: usize = 7;
}
use index::*;

/// The names of the states, in [`State`] order (for messages and files).
pub const STATE_NAMES: [&str; STATES] = [
    "theta", "psi", "p_theta", "p_psi", "h_m", "h_t", "i_m", "i_t",
];

/// Errors of the plant layer.
#[derive(Error, Debug, Clone, PartialEq)]
pub enum PlantError {
    /// A name that is no parameter of docs/model.md.
    #[error("unknown parameter '{0}'")]
    UnknownParameter(String),
    /// A name that is no effect id of docs/model.md section 6.
    #[error("unknown effect '{0}'")]
    UnknownEffect(String),
    /// A parameter value outside its physical bound.
    #[error("parameter {name} = {value} is invalid: it must be {requirement}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// The refused value.
        value: f64,
        /// The bound, in words.
        requirement: &'static str,
    },
    /// A combination of values that makes the model unphysical.
    #[error("unphysical model: {0}")]
    Unphysical(String),
    /// An input (or initial value) that is not a finite number.
    #[error("{name} = {value} is not a finite number")]
    NonFinite {
        /// The input or state.
        name: &'static str,
        /// The refused value.
        value: f64,
    },
}

/// The commands to the two amplifiers, V, within [-2.5, 2.5]
/// (see [`interface::clamp_command`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Inputs {
    /// Main motor command Um, V.
    pub um: f64,
    /// Tail motor command Ut, V.
    pub ut: f64,
}

/// Every port variable of the plant at one (x, u): what the state rates,
/// the power audit and the outputs are computed from, once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PortVariables {
    /// theta', rad/s.
    pub pitch_rate: f64,
    /// psi', rad/s.
    pub yaw_rate: f64,
    /// Absolute spins w_m, w_t, rad/s.
    pub spin: [f64; 2],
    /// Speeds relative to the beam W_m, W_t (the tachometers'), rad/s.
    pub relative_speed: [f64; 2],
    /// Motor voltages Vm, Vt after the interface gain, V.
    pub voltage: [f64; 2],
    /// Armature currents i_m, i_t, A.
    pub current: [f64; 2],
    /// Thrusts F_m, F_t, N.
    pub thrust: [f64; 2],
    /// Drag torques D_m, D_t, N m.
    pub drag: [f64; 2],
    /// Bearing friction torques Cmv W_m, Ctv W_t, N m.
    pub bearing: [f64; 2],
    /// Beam damping torques (pitch, yaw), N m (zero when off).
    pub viscous: [f64; 2],
    /// Beam Coulomb friction torques (pitch, yaw), N m (zero when off).
    pub coulomb: [f64; 2],
    /// Cable torque M_cable(psi), N m (zero when off).
    pub cable: f64,
}

/// The power audit of docs/model.md section 4: every flow of energy into (+)
/// or out of (-) the stored energy H, W. Their sum is dH/dt.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PowerFlows {
    /// Electrical power delivered by the amplifiers, Vm i_m + Vt i_t.
    pub electrical: f64,
    /// Work of the thrusts on the beam, lm F_m theta' + lt F_t cos(theta) psi'.
    pub thrust: f64,
    /// Armature copper losses, -(Ram i_m^2 + Rat i_t^2).
    pub armature_loss: f64,
    /// Rotor bearing losses, -(Cmv W_m^2 + Ctv W_t^2).
    pub bearing_loss: f64,
    /// Aerodynamic drag losses, -(D_m w_m + D_t w_t).
    pub drag_loss: f64,
    /// Beam viscous damping losses, -(r_theta theta'^2 + r_psi psi'^2).
    pub damping_loss: f64,
    /// Beam Coulomb friction losses.
    pub friction_loss: f64,
}

impl PowerFlows {
    /// dH/dt, the sum of all flows.
    pub fn net(&self) -> f64 {
        self.electrical
            + self.thrust
            + self.armature_loss
            + self.bearing_loss
            + self.drag_loss
            + self.damping_loss
            + self.friction_loss
    }

    /// The sum of the absolute values: the energy throughput rate that
    /// relative audit errors are measured against.
    pub fn throughput(&self) -> f64 {
        self.electrical.abs()
            + self.thrust.abs()
            + self.armature_loss.abs()
            + self.bearing_loss.abs()
            + self.drag_loss.abs()
            + self.damping_loss.abs()
            + self.friction_loss.abs()
    }
}

/// The stored energy H by storage element, J.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StoredEnergy {
    /// Kinetic energy of the beam and the rotors.
    pub kinetic: f64,
    /// Gravitational potential V(theta).
    pub gravity: f64,
    /// Elastic energy of the cable.
    pub cable: f64,
    /// Magnetic energy of the armatures.
    pub magnetic: f64,
}

impl StoredEnergy {
    /// H, J.
    pub fn total(&self) -> f64 {
        self.kinetic + self.gravity + self.cable + self.magnetic
    }
}

/// What the plant shows to the outside (the FMU's outputs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Outputs {
    /// Pitch theta, rad.
    pub pitch: f64,
    /// Yaw psi, rad.
    pub yaw: f64,
    /// theta', rad/s.
    pub pitch_rate: f64,
    /// psi', rad/s.
    pub yaw_rate: f64,
    /// Main motor speed relative to the beam W_m, rad/s.
    pub omega_main: f64,
    /// Tail motor speed relative to the beam W_t, rad/s.
    pub omega_tail: f64,
    /// Main armature current, A.
    pub i_main: f64,
    /// Tail armature current, A.
    pub i_tail: f64,
    /// Main thrust, N.
    pub thrust_main: f64,
    /// Tail thrust, N.
    pub thrust_tail: f64,
    /// Stored energy H, J.
    pub stored_energy: f64,
    /// Electrical power from the amplifiers, W.
    pub electrical_power: f64,
}

/// Number of outputs ([`Outputs`]).
pub const OUTPUTS: usize = 12;

/// Index of each output in [`Outputs::to_array`] (and in the rows of
/// [`Plant::output_jacobian`]).
pub mod output_index {
    /// Pitch, rad.
    pub const PITCH: usize = 0;
    /// Yaw, rad.
    pub const YAW: usize = 1;
    /// Pitch rate, rad/s.
    pub const PITCH_RATE: usize = 2;
    /// Yaw rate, rad/s.
    pub const YAW_RATE: usize = 3;
    /// Main motor speed relative to the beam, rad/s.
    pub const OMEGA_MAIN: usize = 4;
    /// Tail motor speed relative to the beam, rad/s.
    pub const OMEGA_TAIL: usize = 5;
    /// Main armature current, A.
    pub const I_MAIN: usize = 6;
    /// Tail armature current, A.
    pub const I_TAIL: usize = 7;
    /// Main thrust, N.
    pub const THRUST_MAIN: usize = 8;
    /// Tail thrust, N.
    pub const THRUST_TAIL: usize = 9;
    /// Stored energy, J.
    pub const STORED_ENERGY: usize = 10;
    /// Electrical power, W.
    pub const ELECTRICAL_POWER: usize = 11;
}

/// The names of the outputs, in [`output_index`] order (the FMU's names).
pub const OUTPUT_NAMES: [&str; OUTPUTS] = [
    "pitch",
    "yaw",
    "pitch_rate",
    "yaw_rate",
    "omega_main",
    "omega_tail",
    "i_main",
    "i_tail",
    "thrust_main",
    "thrust_tail",
    "stored_energy",
    "electrical_power",
];

impl Outputs {
    /// The outputs as an array in [`output_index`] order.
    pub fn to_array(&self) -> [f64; OUTPUTS] {
        [
            self.pitch,
            self.yaw,
            self.pitch_rate,
            self.yaw_rate,
            self.omega_main,
            self.omega_tail,
            self.i_main,
            self.i_tail,
            self.thrust_main,
            self.thrust_tail,
            self.stored_energy,
            self.electrical_power,
        ]
    }
}

/// The assembled plant: its sub-models, built from parameters and effects.
#[derive(Clone, Debug, PartialEq)]
pub struct Plant {
    parameters: Parameters,
    effects: Effects,
    gain: [InterfaceGain; 2],
    motor: [DcMotor; 2],
    rotor: [Rotor; 2],
    beam: Beam,
    cable: Option<FlatCable>,
    damping: [Option<ViscousDamping>; 2],
    friction: [Option<CoulombFriction>; 2],
}

const MAIN: usize = 0;
const TAIL: usize = 1;
const PITCH: usize = 0;
const YAW: usize = 1;

impl Plant {
    /// Builds the plant, refusing parameters outside their physical bounds.
    pub fn new(parameters: Parameters, effects: Effects) -> Result<Self, PlantError> {
        parameters.validate()?;
        let p = &parameters;
        let on = |e| effects.is_on(e);
        let nonlinear = on(Effect::InterfaceNonlinearity);
        let inductive = on(Effect::ArmatureInductance);
        let asymmetric = on(Effect::ThrustAsymmetry);
        let drag = on(Effect::RotorDrag);
        let motor = |ra, la, ka| DcMotor {
            resistance: ra,
            inductance: inductive.then_some(la),
            torque_constant: ka,
        };
        let rotor = |j, cp, cn, cd, cv| Rotor {
            spin_inertia: j,
            thrust_forward: cp,
            thrust_reverse: if asymmetric { cn } else { cp },
            drag: drag.then_some(cd),
            bearing_friction: cv,
        };
        let plant = Plant {
            gain: [
                InterfaceGain {
                    coefficients: [p.a1, p.a2, p.a3, p.a4],
                    nonlinear,
                },
                InterfaceGain {
                    coefficients: [p.b1, p.b2, p.b3, p.b4],
                    nonlinear,
                },
            ],
            motor: [motor(p.Ram, p.Lam, p.Kam), motor(p.Rat, p.Lat, p.Kat)],
            rotor: [
                rotor(p.Jmrz, p.Cmtp, p.Cmtn, p.Cdm, p.Cmv),
                rotor(p.Jtry, p.Cttp, p.Cttn, p.Cdt, p.Ctv),
            ],
            beam: Beam::new(p, on(Effect::ReactionTorque)),
            cable: on(Effect::CableStiffness).then_some(FlatCable {
                coefficients: [p.K3, p.K2, p.K1, p.K0],
            }),
            damping: [
                on(Effect::PitchDamping).then_some(ViscousDamping {
                    coefficient: p.r_theta,
                }),
                on(Effect::YawDamping).then_some(ViscousDamping {
                    coefficient: p.r_psi,
                }),
            ],
            friction: [
                on(Effect::PitchCoulombFriction).then_some(CoulombFriction {
                    torque_level: p.Fc_pitch,
                    rate_scale: p.w_c,
                }),
                on(Effect::YawCoulombFriction).then_some(CoulombFriction {
                    torque_level: p.Fc_yaw,
                    rate_scale: p.w_c,
                }),
            ],
            parameters,
            effects,
        };
        if plant.beam.g1 == 0.0 && plant.beam.g2 == 0.0 {
            return Err(PlantError::Unphysical(
                "the beam has no gravity moment (G1 = G2 = 0): no rest state".into(),
            ));
        }
        Ok(plant)
    }

    /// The parameters the plant was built from.
    pub fn parameters(&self) -> &Parameters {
        &self.parameters
    }

    /// The effects switched on.
    pub fn effects(&self) -> Effects {
        self.effects
    }

    /// The derived beam quantities (composite inertias, gravity moments).
    pub fn beam(&self) -> &Beam {
        &self.beam
    }

    /// The rest state at zero input: theta0 = atan2(-G1, G2) (the minimum of
    /// V), psi = 0 (the cable's rest), every momentum and current zero.
    pub fn rest_state(&self) -> State {
        self.state_at_rest(self.beam.rest_pitch(), 0.0)
    }

    /// A state at the given angles with the beam, the rotors and the
    /// currents at rest (zero flows: zero momenta).
    pub fn state_at_rest(&self, theta: f64, psi: f64) -> State {
        let mut x = State::zeros();
        x[THETA] = theta;
        x[PSI] = psi;
        x
    }

    /// Every port variable at (x, u): the junction structure solved once.
    pub fn port_variables(&self, x: &State, u: &Inputs) -> PortVariables {
        self.port_variables_at(x, u, sin_cos(x[THETA]))
    }

    /// [`Plant::port_variables`] with `trig = (sin theta, cos theta)`
    /// already computed: one `sin_cos` per evaluation of the rates, shared
    /// by the beam's flows, its moments and the rates.
    #[inline(always)]
    fn port_variables_at(&self, x: &State, u: &Inputs, trig: (f64, f64)) -> PortVariables {
        self.port_variables_with(x, self.motor_voltages(u), trig)
    }

    /// [`Plant::port_variables_at`] with the motor voltages `voltage`
    /// ([`Plant::motor_voltages`]) already computed.
    #[inline(always)]
    fn port_variables_with(&self, x: &State, voltage: [f64; 2], trig: (f64, f64)) -> PortVariables {
        let (h_m, h_t) = (x[H_M], x[H_T]);
        let flows = self.beam.flows_at(trig, x[P_THETA], x[P_PSI], h_m, h_t);
        let spin = [self.rotor[MAIN].spin(h_m), self.rotor[TAIL].spin(h_t)];
        // Rotor-beam 0-junctions: relative speed = absolute spin minus the
        // beam's rate about the rotor axis (z_b: psi' cos theta; y_b: -theta').
        let relative_speed = if self.beam.rotor_coupling {
            [
                spin[MAIN] - flows.yaw_rate * trig.1,
                spin[TAIL] + flows.pitch_rate,
            ]
        } else {
            spin
        };
        let current = [
            self.motor[MAIN].current(x[I_M], voltage[MAIN], relative_speed[MAIN]),
            self.motor[TAIL].current(x[I_T], voltage[TAIL], relative_speed[TAIL]),
        ];
        let rates = [flows.pitch_rate, flows.yaw_rate];
        let per_rotor = |f: &dyn Fn(&Rotor, usize) -> f64| {
            [f(&self.rotor[MAIN], MAIN), f(&self.rotor[TAIL], TAIL)]
        };
        PortVariables {
            pitch_rate: flows.pitch_rate,
            yaw_rate: flows.yaw_rate,
            spin,
            relative_speed,
            voltage,
            current,
            thrust: per_rotor(&|r, k| r.thrust(spin[k])),
            drag: per_rotor(&|r, k| r.drag_torque(spin[k])),
            bearing: per_rotor(&|r, k| r.bearing_torque(relative_speed[k])),
            viscous: [0, 1].map(|k| self.damping[k].map_or(0.0, |d| d.torque(rates[k]))),
            coulomb: [0, 1].map(|k| self.friction[k].map_or(0.0, |f| f.torque(rates[k]))),
            cable: self.cable.map_or(0.0, |c| c.torque(x[PSI])),
        }
    }

    /// The motor voltages (Vm, Vt) the interface gain gives for the
    /// commands `u`, V.
    pub fn motor_voltages(&self, u: &Inputs) -> [f64; 2] {
        [self.gain[MAIN].voltage(u.um), self.gain[TAIL].voltage(u.ut)]
    }

    /// The state rates dx/dt of docs/model.md section 4.
    pub fn derivatives(&self, x: &State, u: &Inputs) -> State {
        let trig = sin_cos(x[THETA]);
        let v = self.port_variables_at(x, u, trig);
        self.rates_at(x, &v, trig)
    }

    /// The state rates from already solved port variables.
    pub fn rates(&self, x: &State, v: &PortVariables) -> State {
        self.rates_at(x, v, sin_cos(x[THETA]))
    }

    /// [`Plant::rates`] with `trig = (sin theta, cos theta)`.
    #[inline]
    fn rates_at(&self, x: &State, v: &PortVariables, trig: (f64, f64)) -> State {
        let cos = trig.1;
        let coupled = self.beam.rotor_coupling;
        // Reactions of the rotors' drag on the beam pass through the
        // 0-junctions only when they are in the graph.
        let (drag_on_pitch, drag_on_yaw) = if coupled {
            (v.drag[TAIL], -v.drag[MAIN] * cos)
        } else {
            (0.0, 0.0)
        };
        let mut dx = State::zeros();
        dx[THETA] = v.pitch_rate;
        dx[PSI] = v.yaw_rate;
        dx[P_THETA] = self.beam.inertial_pitch_moment_at(trig, v.yaw_rate, x[H_M])
            + self.beam.gravity_moment_at(trig)
            + self.beam.lm * v.thrust[MAIN]
            + drag_on_pitch
            - v.viscous[PITCH]
            - v.coulomb[PITCH];
        dx[P_PSI] = self.beam.lt * v.thrust[TAIL] * cos + drag_on_yaw
            - v.viscous[YAW]
            - v.coulomb[YAW]
            - v.cable;
        for (k, (h, i)) in [(H_M, I_M), (H_T, I_T)].into_iter().enumerate() {
            dx[h] = self.motor[k].torque(v.current[k]) - v.bearing[k] - v.drag[k];
            dx[i] = self.motor[k].current_rate(v.voltage[k], x[i], v.relative_speed[k]);
        }
        dx
    }

    /// The stored energy H(x) by element (docs/model.md section 4).
    pub fn stored_energy(&self, x: &State) -> StoredEnergy {
        let flows = self
            .beam
            .flows(x[THETA], x[P_THETA], x[P_PSI], x[H_M], x[H_T]);
        // With inductance off the current is algebraic and stores nothing;
        // magnetic_energy then returns 0 whatever the frozen state holds.
        StoredEnergy {
            kinetic: self.beam.kinetic_energy(&flows)
                + self.rotor[MAIN].kinetic_energy(x[H_M])
                + self.rotor[TAIL].kinetic_energy(x[H_T]),
            gravity: self.beam.potential_energy(x[THETA]),
            cable: self.cable.map_or(0.0, |c| c.energy(x[PSI])),
            magnetic: self.motor[MAIN].magnetic_energy(x[I_M])
                + self.motor[TAIL].magnetic_energy(x[I_T]),
        }
    }

    /// Every power flow into or out of H at (x, u) (docs/model.md section 4).
    pub fn power_flows(&self, x: &State, v: &PortVariables) -> PowerFlows {
        let both = |f: &dyn Fn(usize) -> f64| f(MAIN) + f(TAIL);
        PowerFlows {
            electrical: both(&|k| v.voltage[k] * v.current[k]),
            thrust: self.beam.lm * v.thrust[MAIN] * v.pitch_rate
                + self.beam.lt * v.thrust[TAIL] * sin_cos(x[THETA]).1 * v.yaw_rate,
            armature_loss: -both(&|k| self.motor[k].resistive_loss(v.current[k])),
            bearing_loss: -both(&|k| v.bearing[k] * v.relative_speed[k]),
            drag_loss: -both(&|k| v.drag[k] * v.spin[k]),
            damping_loss: -(v.viscous[PITCH] * v.pitch_rate + v.viscous[YAW] * v.yaw_rate),
            friction_loss: -(v.coulomb[PITCH] * v.pitch_rate + v.coulomb[YAW] * v.yaw_rate),
        }
    }

    /// The outputs at (x, u).
    pub fn outputs(&self, x: &State, u: &Inputs) -> Outputs {
        let v = self.port_variables(x, u);
        let power = self.power_flows(x, &v);
        Outputs {
            pitch: x[THETA],
            yaw: x[PSI],
            pitch_rate: v.pitch_rate,
            yaw_rate: v.yaw_rate,
            omega_main: v.relative_speed[MAIN],
            omega_tail: v.relative_speed[TAIL],
            i_main: v.current[MAIN],
            i_tail: v.current[TAIL],
            thrust_main: v.thrust[MAIN],
            thrust_tail: v.thrust[TAIL],
            stored_energy: self.stored_energy(x).total(),
            electrical_power: power.electrical,
        }
    }

    /// The state to continue from when the effects change at run time:
    /// when the armature inductance is switched on, its current states
    /// take the quasi-static currents the motors carried just before.
    pub fn carry_state(&self, previous: &Plant, x: &State, u: &Inputs) -> State {
        let mut y = *x;
        if previous.motor[MAIN].inductance.is_none() && self.motor[MAIN].inductance.is_some() {
            let v = previous.port_variables(x, u);
            y[I_M] = v.current[MAIN];
            y[I_T] = v.current[TAIL];
        }
        y
    }
}

/// Checks that every component of a state is finite, naming the first
/// that is not.
pub fn check_state(x: &State) -> Result<(), PlantError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(k) => Err(PlantError::NonFinite {
            name: STATE_NAMES[k],
            value: x[k],
        }),
        None => Ok(()),
    }
}
