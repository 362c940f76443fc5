//! The full TRMS of the bond-graph paper, assembled from the fragments as the
//! word bond graph of its Fig. 9 shows: the support beam (a free rigid
//! body held at the pivot by three translational pads to the support
//! column, Fig. 13, and by a roll-lock pad on its third Euler angle,
//! Fig. 12), the counterweight with its beam (Fig. 14), the main and tail
//! shields with their motors (Figs. 15-16), each a rigid body held to the
//! beam by three translational pads (inertial axes, through the CTFs) and
//! three rotational pads (body axes), and the main and tail rotors on
//! revolute joints of their shields with DC motors (Figs. 17-18).
//!
//! Parameters are those of docs/model.md section 2 ([`Parameters`]), the pads
//! those of docs/model.md section 7 ([`PadValues`]). Modelling choices, each
//! also made by the reduced model so the two can be compared:
//! - each rotor's mass and transverse inertia (axisymmetric,
//!   `(Jx+Jy)/2`) ride with its shield's body; its spin inertia is the
//!   rotor's own I on the revolute joint;
//! - the counterweight and its beam are one body (mass `mcb + mb`);
//! - rotational pads act on the difference of body-axis angular
//!   velocities (exact to first order in the pad's deflection; the
//!   translational pads are exact, in inertial axes).
//!
//! Pitch, as in docs/model.md, is minus the beam's second Euler angle; yaw is
//! its first; roll its third (the roll pad's deflection).

use std::cell::RefCell;

use nalgebra::{SMatrix, SVector};

use super::equations::{Equations, Workspace};
use super::fragments::{self, RigidBody, RotorSpec};
use super::graph::{Arg, BondGraph, Expr, Resistance};
use super::law::{FnLaw, SignedSquare};
use super::ode::GraphOde;
use super::BondGraphError;
use crate::plant::interface::{clamp_command, InterfaceGain, COMMAND_LIMIT};
use crate::plant::{Effect, Effects, Inputs, Parameters, PlantError};
use crate::simulation::{InputSignal, MAX_LOOKAHEAD_STEP};
use crate::solver::{
    DenseStep, IntegratorMemory, KeptJacobian, OdeSystem, Rosenbrock, SolverError, SolverSettings,
    Statistics, WMethod,
};

/// Number of states of the full TRMS: four rigid bodies of nine (three
/// momenta, three angular momenta, three Euler angles), 13 translational
/// and 9 rotational pad deflections (the roll lock is the beam's roll
/// angle), two rotor spins and two armature states.
pub const FULL_STATES: usize = 61;

/// The state vector of the full model.
pub type FullState = SVector<f64, FULL_STATES>;

/// Pad stiffness and damping (docs/model.md section 7, the bond-graph
/// paper's Cp and Rp): the translational pads (the pivot's three, and the
/// three that hold each body to the beam, in inertial axes) and the
/// rotational ones (three per body on the beam, in body axes, and the
/// roll lock).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PadValues {
    /// Cp of the translational pads, N/m (the paper's 1e5).
    pub translational_stiffness: f64,
    /// Rp of the translational pads, N s/m (the paper's 1).
    pub translational_damping: f64,
    /// Cp of the rotational pads, N m/rad (the paper's 10).
    pub rotational_stiffness: f64,
    /// Rp of the rotational pads, N m s/rad (the paper's 0.01).
    pub rotational_damping: f64,
}

impl Default for PadValues {
    fn default() -> Self {
        Self {
            translational_stiffness: 1e5,
            translational_damping: 1.0,
            rotational_stiffness: 10.0,
            rotational_damping: 0.01,
        }
    }
}

/// One pad value as a named parameter: the configuration key of the
/// `[pads]` table and the FMU's parameter of the same name.
#[derive(Debug)]
pub struct PadSpec {
    /// The name (the paper's symbol with the pad family).
    pub name: &'static str,
    /// SI unit, as written in the FMI model description.
    pub unit: &'static str,
    /// What the value is, physically.
    pub description: &'static str,
    /// Reads the value.
    pub get: fn(&PadValues) -> f64,
    /// Writes the value (unchecked; [`PadValues::set`] checks).
    pub set: fn(&mut PadValues, f64),
}

/// The four pad values, in the order of the configuration file and the
/// FMU's variables.
pub static PAD_PARAMETERS: [PadSpec; 4] = [
    PadSpec {
        name: "Cp_translational",
        unit: "N/m",
        description: "Stiffness Cp of the translational pads (the pivot's, and those holding the counterweight and shields to the beam; bond-graph paper, docs/model.md section 7); model = full only",
        get: |p| p.translational_stiffness,
        set: |p, v| p.translational_stiffness = v,
    },
    PadSpec {
        name: "Rp_translational",
        unit: "N.s/m",
        description: "Damping Rp of the translational pads; model = full only",
        get: |p| p.translational_damping,
        set: |p, v| p.translational_damping = v,
    },
    PadSpec {
        name: "Cp_rotational",
        unit: "N.m/rad",
        description: "Stiffness Cp of the rotational pads (the bodies' on the beam, and the roll lock); model = full only",
        get: |p| p.rotational_stiffness,
        set: |p, v| p.rotational_stiffness = v,
    },
    PadSpec {
        name: "Rp_rotational",
        unit: "N.m.s/rad",
        description: "Damping Rp of the rotational pads; model = full only",
        get: |p| p.rotational_damping,
        set: |p, v| p.rotational_damping = v,
    },
];

/// What a pad value must be, in words.
const PAD_REQUIREMENT: &str = "finite and > 0 (a pad with no stiffness or damping leaves its joint free, one with infinite stiffness is the reduced model)";

impl PadValues {
    /// All four values multiplied by `factor`: stiffer pads with the
    /// bond-graph paper's ratio of damping to stiffness (the pad's time constant
    /// `R/k` kept).
    pub fn scaled(self, factor: f64) -> Self {
        Self {
            translational_stiffness: self.translational_stiffness * factor,
            translational_damping: self.translational_damping * factor,
            rotational_stiffness: self.rotational_stiffness * factor,
            rotational_damping: self.rotational_damping * factor,
        }
    }

    /// The spec of the pad value `name` ([`PAD_PARAMETERS`]).
    pub fn spec(name: &str) -> Option<&'static PadSpec> {
        PAD_PARAMETERS.iter().find(|s| s.name == name)
    }

    /// Sets the pad value `name`: refused unless it is one of
    /// [`PAD_PARAMETERS`] and `value` is finite and > 0.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), PlantError> {
        let spec =
            Self::spec(name).ok_or_else(|| PlantError::UnknownParameter(name.to_string()))?;
        check_pad(spec, value)?;
        (spec.set)(self, value);
        Ok(())
    }

    /// Checks every value (finite and > 0), naming the first refused.
    pub fn validate(&self) -> Result<(), PlantError> {
        PAD_PARAMETERS
            .iter()
            .try_for_each(|spec| check_pad(spec, (spec.get)(self)))
    }
}

/// `Cp_translational = 100000 N/m, ...`: every value with its name and unit.
impl std::fmt::Display for PadValues {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (k, spec) in PAD_PARAMETERS.iter().enumerate() {
            let sep = if k == 0 { "" } else { ", " };
            write!(f, "{sep}{} = {} {}", spec.name, (spec.get)(self), spec.unit)?;
        }
        Ok(())
    }
}

fn check_pad(spec: &'static PadSpec, value: f64) -> Result<(), PlantError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(PlantError::InvalidParameter {
            name: spec.name,
            value,
            requirement: PAD_REQUIREMENT,
        })
    }
}

/// The outputs of the full model (those of the reduced model plus roll
/// and the pivot pad's deflections).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FullOutputs {
    /// Pitch theta, rad.
    pub pitch: f64,
    /// Yaw psi, rad.
    pub yaw: f64,
    /// Roll (the roll-lock pad's deflection), rad.
    pub roll: f64,
    /// Rotor speeds relative to their shields (tachometers), rad/s.
    pub omega: [f64; 2],
    /// The pivot pad's deflections (inertial x, y, z), m.
    pub pivot_deflection: [f64; 3],
    /// Pitch and yaw rates theta', psi', rad/s.
    pub rates: [f64; 2],
    /// Armature currents (main, tail), A.
    pub current: [f64; 2],
    /// Thrusts (main, tail), N.
    pub thrust: [f64; 2],
    /// Power from the amplifiers, W.
    pub electrical_power: f64,
    /// Energy stored in the graph (kinetic, pads, cable, magnetic; gravity
    /// is a source here, not a potential), J.
    pub stored_energy: f64,
}

impl FullOutputs {
    /// The outputs in the reduced model's form.
    pub fn as_plant_outputs(&self) -> crate::plant::Outputs {
        crate::plant::Outputs {
            pitch: self.pitch,
            yaw: self.yaw,
            pitch_rate: self.rates[0],
            yaw_rate: self.rates[1],
            omega_main: self.omega[0],
            omega_tail: self.omega[1],
            i_main: self.current[0],
            i_tail: self.current[1],
            thrust_main: self.thrust[0],
            thrust_tail: self.thrust[1],
            stored_energy: self.stored_energy,
            electrical_power: self.electrical_power,
        }
    }
}

/// The full TRMS: its compiled bond graph and the indices of its outputs.
#[derive(Clone)]
pub struct FullTrms {
    eq: Equations,
    parameters: Parameters,
    pads: PadValues,
    pitch: usize,
    yaw: usize,
    roll: usize,
    pivot: [usize; 3],
    shaft_bonds: [usize; 2],
    /// Bonds of the pitch and yaw rates (flows), the armature currents
    /// (flows), the thrusts (efforts, signed along their axes) and the
    /// amplifiers (powers).
    rate_bonds: [usize; 2],
    current_bonds: [usize; 2],
    thrust_bonds: [usize; 2],
    voltage_bonds: [usize; 2],
    /// (state index of a pad's deflection, static load along it) for the
    /// rest state.
    static_loads: Vec<(usize, f64)>,
    /// The Euler angles of every body (psi, theta, phi state indices).
    bodies: Vec<[usize; 3]>,
}

const BODY: [&str; 4] = ["beam", "counterweight", "main_shield", "tail_shield"];

fn diag(x: f64, y: f64, z: f64) -> fragments::Mat3 {
    [[x, 0.0, 0.0], [0.0, y, 0.0], [0.0, 0.0, z]]
}

fn voltage(gain: InterfaceGain, input: usize) -> Expr {
    let law = FnLaw::new("interface gain", move |u: &[f64], d: &mut [f64]| {
        d[0] = gain.slope(u[0]);
        gain.voltage(u[0])
    });
    Expr::new(law, vec![Arg::Input(input)])
}

impl FullTrms {
    /// Assembles the full TRMS with parameters `p`, the effects of
    /// docs/model.md section 6 (`armature_inductance` off makes the armature
    /// quasi-static; an observer of the charge keeps the state count) and
    /// pads `pads`.
    pub fn new(p: &Parameters, effects: Effects, pads: PadValues) -> Result<Self, BondGraphError> {
        let on = |e: Effect| effects.is_on(e);
        pads.validate().map_err(|e| BondGraphError::Structure {
            element: "pads".into(),
            bond: None,
            rule: e.to_string(),
        })?;
        let mut g = BondGraph::new();
        let m_beam = crate::plant::beam::support_beam_mass(p);
        let (kt, rt, kr, rr) = (
            pads.translational_stiffness,
            pads.translational_damping,
            pads.rotational_stiffness,
            pads.rotational_damping,
        );
        let obs = fragments::observer;
        // The support beam: centre of mass at -lb on x_b.
        let yaw_law = if on(Effect::CableStiffness) {
            fragments::flat_cable([p.K3, p.K2, p.K1, p.K0])
        } else {
            obs()
        };
        let beam = fragments::rigid_body(
            &mut g,
            BODY[0],
            m_beam,
            diag(p.Jbx, p.Jby, p.Jbz),
            [yaw_law, obs(), Expr::linear(kr)],
        )?;
        // Roll lock: the pad's R beside its C on the roll-rate junction.
        g.add("beam.roll_lock.R", super::Kind::R(Resistance::Linear(rr)))?;
        g.connect(&beam.rate[2], "beam.roll_lock.R")?;
        if on(Effect::YawDamping) {
            g.add("beam.r_psi", super::Kind::R(Resistance::Linear(p.r_psi)))?;
            g.connect(&beam.rate[0], "beam.r_psi")?;
        }
        if on(Effect::PitchDamping) {
            g.add(
                "beam.r_theta",
                super::Kind::R(Resistance::Linear(p.r_theta)),
            )?;
            g.connect(&beam.rate[1], "beam.r_theta")?;
        }
        if on(Effect::YawCoulombFriction) {
            g.add(
                "beam.Fc_yaw",
                super::Kind::R(fragments::coulomb(p.Fc_yaw, p.w_c)),
            )?;
            g.connect(&beam.rate[0], "beam.Fc_yaw")?;
        }
        if on(Effect::PitchCoulombFriction) {
            g.add(
                "beam.Fc_pitch",
                super::Kind::R(fragments::coulomb(p.Fc_pitch, p.w_c)),
            )?;
            g.connect(&beam.rate[1], "beam.Fc_pitch")?;
        }
        let beam_angles = beam.angle_args();
        let grav = p.g;
        // Gravity on the beam, through the CTF of its centre of mass.
        let beam_cg =
            fragments::ctf_rows(&mut g, "beam.ctf_G", &beam.v, &beam_angles, false, &[2])?;
        fragments::gravity(&mut g, "beam.mg", &beam_cg[0], m_beam * grav)?;
        // The pivot (bond-graph paper Fig. 13): three pads to the column.
        let pivot = fragments::point(&mut g, &beam, "p", [p.lb, 0.0, 0.0])?;
        let pivot_i = fragments::ctf(&mut g, "beam.ctf_p", &pivot, &beam_angles, false)?;
        let mut pivot_pads = Vec::new();
        for (k, j) in pivot_i.iter().enumerate() {
            let name = format!("pivot.pad{}", ["x", "y", "z"][k]);
            pivot_pads.push(fragments::pad(&mut g, &name, j, None, kt, rt)?);
        }
        // The bodies on the beam: (name, mass, inertia, position of its
        // centre of mass from the pivot in beam axes).
        let m_cw = p.mcb + p.mb;
        let z_cw = -(p.mcb * p.lcb + p.mb * p.lcb / 2.0) / m_cw;
        // Counterweight + its rod (rod from the pivot to -lcb), about the
        // combined centre of mass (parallel axes).
        let j_cw_pivot = p.mcb * p.lcb * p.lcb + p.mb * p.lcb * p.lcb / 3.0;
        let j_cw = j_cw_pivot - m_cw * z_cw * z_cw;
        let jmr = (p.Jmrx + p.Jmry) / 2.0;
        let jtr = (p.Jtrx + p.Jtrz) / 2.0;
        let parts = [
            (
                BODY[1],
                m_cw,
                diag(p.Jcx + j_cw, p.Jcy + j_cw, p.Jcz),
                [0.0, 0.0, z_cw],
            ),
            (
                BODY[2],
                p.mm + p.mmr,
                diag(p.Jmx + jmr, p.Jmy + jmr, p.Jmz),
                [p.lm, 0.0, 0.0],
            ),
            (
                BODY[3],
                p.mt + p.mtr,
                diag(p.Jtx + jtr, p.Jty, p.Jtz + jtr),
                [-p.lt, 0.0, 0.0],
            ),
        ];
        let mut bodies = vec![beam.clone()];
        let mut loads = Vec::new();
        let mut total_mass = m_beam;
        for (name, mass, inertia, at) in parts {
            total_mass += mass;
            let body = fragments::rigid_body(&mut g, name, mass, inertia, [obs(), obs(), obs()])?;
            let angles = body.angle_args();
            let cg = fragments::ctf(&mut g, &format!("{name}.ctf_G"), &body.v, &angles, false)?;
            fragments::gravity(&mut g, &format!("{name}.mg"), &cg[2], mass * grav)?;
            let r = [at[0] + p.lb, at[1], at[2]];
            let on_beam = fragments::point(&mut g, &beam, name, r)?;
            let on_beam_i = fragments::ctf(
                &mut g,
                &format!("beam.ctf_{name}"),
                &on_beam,
                &beam_angles,
                false,
            )?;
            for k in 0..3 {
                let axis = ["x", "y", "z"][k];
                let c = fragments::pad(
                    &mut g,
                    &format!("{name}.pad{axis}"),
                    &on_beam_i[k],
                    Some(&cg[k]),
                    kt,
                    rt,
                )?;
                if k == 2 {
                    // Static load: the pad holds the body's weight.
                    loads.push((c, mass * grav / kt));
                }
                fragments::pad(
                    &mut g,
                    &format!("{name}.pad_r{axis}"),
                    &beam.w[k],
                    Some(&body.w[k]),
                    kr,
                    rr,
                )?;
            }
            bodies.push(body);
        }
        loads.push((pivot_pads[2].clone(), -total_mass * grav / kt));
        // Rotors and motors.
        let coupled = on(Effect::ReactionTorque);
        let asym = on(Effect::ThrustAsymmetry);
        let drag = on(Effect::RotorDrag);
        let nonlinear = on(Effect::InterfaceNonlinearity);
        let la = |l: f64| on(Effect::ArmatureInductance).then_some(l);
        let main = fragments::rotor(
            &mut g,
            "main_rotor",
            &bodies[2],
            &bodies[2].v[2].clone(),
            RotorSpec {
                axis: 2,
                spin_inertia: p.Jmrz,
                thrust: SignedSquare {
                    positive: p.Cmtp,
                    negative: if asym { p.Cmtn } else { p.Cmtp },
                },
                thrust_sign: 1.0,
                drag: drag.then_some(p.Cdm),
                bearing: p.Cmv,
                coupled,
            },
        )?;
        let tail = fragments::rotor(
            &mut g,
            "tail_rotor",
            &bodies[3],
            &bodies[3].v[1].clone(),
            RotorSpec {
                axis: 1,
                spin_inertia: p.Jtry,
                thrust: SignedSquare {
                    positive: p.Cttp,
                    negative: if asym { p.Cttn } else { p.Cttp },
                },
                thrust_sign: -1.0,
                drag: drag.then_some(p.Cdt),
                bearing: p.Ctv,
                coupled,
            },
        )?;
        let gain = |c: [f64; 4]| InterfaceGain {
            coefficients: c,
            nonlinear,
        };
        fragments::dc_motor(
            &mut g,
            "main_motor",
            voltage(gain([p.a1, p.a2, p.a3, p.a4]), 0),
            p.Ram,
            la(p.Lam),
            p.Kam,
            &main.shaft,
        )?;
        fragments::dc_motor(
            &mut g,
            "tail_motor",
            voltage(gain([p.b1, p.b2, p.b3, p.b4]), 1),
            p.Rat,
            la(p.Lat),
            p.Kat,
            &tail.shaft,
        )?;
        let bond = |b: &str| g.bond_index(b).expect("the fragments made it");
        let shaft_bonds = [&main.shaft_bond, &tail.shaft_bond].map(|b| bond(b));
        let rate_bonds = [
            bond(&format!("{}->{}", beam.rate[1], beam.angle[1])),
            bond(&format!("{}->{}", beam.rate[0], beam.angle[0])),
        ];
        let current_bonds = [
            bond("main_motor.i->main_motor.Ra"),
            bond("tail_motor.i->tail_motor.Ra"),
        ];
        let thrust_bonds = [
            bond(&format!("main_rotor.thrust->{}", bodies[2].v[2])),
            bond(&format!("tail_rotor.thrust->{}", bodies[3].v[1])),
        ];
        let voltage_bonds = [
            bond("main_motor.V->main_motor.i"),
            bond("tail_motor.V->tail_motor.i"),
        ];
        let eq = Equations::new(g)?;
        let st = |n: &str| eq.state_index(n).expect("the fragments made it");
        assert_eq!(
            eq.states().len(),
            FULL_STATES,
            "state count of the assembly"
        );
        let static_loads = loads.iter().map(|(c, d)| (st(c), *d)).collect();
        let bodies = bodies
            .iter()
            .map(|b: &RigidBody| b.angle.clone().map(|a| st(&a)))
            .collect();
        Ok(Self {
            pitch: st(&beam.angle[1]),
            yaw: st(&beam.angle[0]),
            roll: st(&beam.angle[2]),
            pivot: [0, 1, 2].map(|k| st(&pivot_pads[k])),
            shaft_bonds,
            rate_bonds,
            current_bonds,
            thrust_bonds,
            voltage_bonds,
            static_loads,
            bodies,
            parameters: *p,
            pads,
            eq,
        })
    }

    /// The compiled equations (graph, causality, states).
    pub fn equations(&self) -> &Equations {
        &self.eq
    }

    /// The parameters.
    pub fn parameters(&self) -> &Parameters {
        &self.parameters
    }

    /// The pad values.
    pub fn pads(&self) -> PadValues {
        self.pads
    }

    /// At rest at pitch `theta` and yaw `psi`: every body at those angles,
    /// no motion, each translational pad deflected by its static load (the
    /// weight it carries over its stiffness).
    pub fn state_at_rest(&self, theta: f64, psi: f64) -> FullState {
        let mut x = FullState::zeros();
        for b in &self.bodies {
            x[b[0]] = psi;
            x[b[1]] = -theta;
        }
        for &(i, d) in &self.static_loads {
            x[i] = d;
        }
        x
    }

    /// Rest with no input: pitch at `atan2(-G1, G2)` (docs/model.md section 3).
    pub fn rest_state(&self) -> FullState {
        let p = &self.parameters;
        let m_beam = crate::plant::beam::support_beam_mass(p);
        let g1 = p.g * ((p.mm + p.mmr) * p.lm - (p.mt + p.mtr) * p.lt - m_beam * p.lb);
        let g2 = p.g * (p.mcb * p.lcb + p.mb * p.lcb / 2.0);
        self.state_at_rest((-g1).atan2(g2), 0.0)
    }

    /// Pitch and yaw at state `x`, rad: read off the beam's Euler angles
    /// (no evaluation of the graph), the same values as
    /// [`FullTrms::outputs`]' `pitch` and `yaw`.
    pub fn angles(&self, x: &FullState) -> [f64; 2] {
        [-x[self.pitch], x[self.yaw]]
    }

    /// The outputs at state `x` and clamped commands `u`.
    pub fn outputs(&self, x: &FullState, u: [f64; 2], ws: &mut Workspace) -> FullOutputs {
        self.eq.evaluate(x.as_slice(), &u, ws);
        FullOutputs {
            pitch: -x[self.pitch],
            yaw: x[self.yaw],
            roll: x[self.roll],
            omega: self.shaft_bonds.map(|b| self.eq.flow(ws, b)),
            pivot_deflection: self.pivot.map(|i| x[i]),
            rates: [
                -self.eq.flow(ws, self.rate_bonds[0]),
                self.eq.flow(ws, self.rate_bonds[1]),
            ],
            current: self.current_bonds.map(|b| self.eq.flow(ws, b)),
            // The tail's thrust acts along -y.
            thrust: [
                self.eq.effort(ws, self.thrust_bonds[0]),
                -self.eq.effort(ws, self.thrust_bonds[1]),
            ],
            electrical_power: self
                .voltage_bonds
                .iter()
                .map(|&b| self.eq.power(ws, b))
                .sum(),
            stored_energy: self.eq.stored_energy(x.as_slice()).unwrap_or(f64::NAN),
        }
    }

    /// The derivative of the outputs at state `x` and clamped commands `u`
    /// in the direction `du` of the commands, the state held: the direct
    /// feedthrough `(d outputs / du) du`, exact, from the gradients of the
    /// tape ([`Equations::differentiate`]). Pitch, yaw, roll, the pivot
    /// deflections and the stored energy are functions of the state alone
    /// (0); the rates, speeds, currents and thrusts are bond flows and
    /// efforts whose gradients carry the inputs' columns (non-zero where
    /// the graph makes them depend on the commands, e.g. the quasi-static
    /// armature currents when `armature_inductance` is off); the electrical
    /// power is `d(e f) = e df + f de` on the amplifiers' bonds.
    pub fn output_derivative(
        &self,
        x: &FullState,
        u: [f64; 2],
        du: [f64; 2],
        ws: &mut Workspace,
    ) -> FullOutputs {
        self.eq.differentiate(x.as_slice(), &u, ws);
        let along = |g: &mut dyn Iterator<Item = (usize, f64)>| -> f64 {
            g.filter(|&(j, _)| j >= FULL_STATES)
                .map(|(j, p)| p * du[j - FULL_STATES])
                .sum()
        };
        let flow = |b: usize| along(&mut self.eq.flow_gradient(ws, b));
        let effort = |b: usize| along(&mut self.eq.effort_gradient(ws, b));
        let power = |b: usize| self.eq.effort(ws, b) * flow(b) + self.eq.flow(ws, b) * effort(b);
        FullOutputs {
            pitch: 0.0,
            yaw: 0.0,
            roll: 0.0,
            omega: self.shaft_bonds.map(flow),
            pivot_deflection: [0.0; 3],
            rates: [-flow(self.rate_bonds[0]), flow(self.rate_bonds[1])],
            current: self.current_bonds.map(flow),
            thrust: [effort(self.thrust_bonds[0]), -effort(self.thrust_bonds[1])],
            electrical_power: self.voltage_bonds.iter().map(|&b| power(b)).sum(),
            stored_energy: 0.0,
        }
    }

    /// Per-state absolute tolerances: `atol` for momenta and angles, and
    /// `atol` in units of force over the stiffness for pad deflections
    /// (a deflection error of `atol / k` is a force error of `atol`).
    pub fn absolute_tolerances(&self, atol: f64) -> SVector<f64, FULL_STATES> {
        self.tolerances(atol, atol)
    }

    /// Per-state absolute tolerances: `atol` for momenta and angles, and
    /// `pad_force` (N or N m) over the stiffness for pad deflections.
    pub fn tolerances(&self, atol: f64, pad_force: f64) -> SVector<f64, FULL_STATES> {
        let mut a = SVector::repeat(atol);
        for (i, s) in self.eq.states().iter().enumerate() {
            if s.name.ends_with(".C") {
                let translational = !s.name.contains("pad_r");
                a[i] = pad_force
                    / if translational {
                        self.pads.translational_stiffness
                    } else {
                        self.pads.rotational_stiffness
                    };
            }
        }
        a
    }
}

/// Absolute tolerance of the pads' forces (N, or N m for rotational
/// pads) in [`FullSimulation`]: a pad deflection's error weight is this
/// over the pad's stiffness.
///
/// Why 1e-4 and not the 1e-6 of the momenta and angles: the pads' lightly
/// damped modes (280-5,200 rad/s, damping ratios 0.001-0.03) are excited
/// by every input change, and resolving their forces to 1e-6 N forced
/// about four Rodas4 steps per 10 ms on a 1 Hz 2.5 V sine on both motors
/// (8,082 steps and 1,240 rejections in 20 s). At 1e-4 (1e-4 of the
/// weights the pads carry) it takes one step per communication step and
/// no rejection; pitch and yaw then stay within 1.6e-7 rad of a run with
/// rtol and every atol at 1e-10 (1.0e-8 at 1e-6 N: a trade, 15 times the
/// error for a quarter of the steps, still below the reduced model's own
/// error at rtol 1e-6, 6e-7 rad). Measured with both pad families
/// loosened together; loosening either alone still needs 2.5-4 steps per
/// 10 ms. `1e-6` restores the tighter behaviour.
pub const PAD_FORCE_TOLERANCE: f64 = 1e-4;

/// Longest step of the W-method that lands on communication points when
/// the inputs change at every point ([`FullSimulation`]): a 10 ms
/// communication step is taken as two equal steps of 5 ms (the bound is
/// a little above 5 ms so that the two halves are the two steps).
///
/// Why: ROS34PW2 is of order 3, Rodas4 of order 4. In one 10 ms step the
/// lightly damped roll-yaw mode of the beam on its roll lock and the
/// shields' rotational pads (resolved at this step, not stiff) took a
/// phase error that left yaw 2.1e-6 rad off the rtol 1e-10 reference
/// over 2 s of a 1 Hz 2.5 V sine on both motors; in two steps of 5 ms it
/// is 3e-7 rad (docs/full-model.md, "The integrator"). Tightening the
/// tolerances instead (1e-8 on the beam's angles) took as many steps with
/// rejections and more factorizations.
pub const CHANGING_INPUT_MAX_STEP: f64 = 5.1e-3;

/// The tightest relative tolerance at which [`FullSimulation`] lands
/// after input changes by the W-method; below it Rodas4 lands too.
///
/// Why: an order-3 method needs its steps to shrink faster with the
/// tolerance than an order-4 one, and its 5 ms cap was chosen for the
/// FMU's default 1e-6; at tight tolerances (the reference runs of
/// `trms gap` at 1e-8, whose table is in docs/full-model.md) Rodas4 with
/// its fresh Jacobian is the method of choice and keeps those figures.
pub const W_METHOD_TIGHTEST_RTOL: f64 = 1e-7;

/// The full model with ramped inputs over an interval where no command
/// reaches the amplifiers' limit, `x' = f(x, u(t))` with `u(t)` the
/// signal's clamped commands: its Jacobian at `u(t)` and its time
/// derivative `f_t = (df/du) u'` exact from the tape (the inputs' columns
/// of [`Equations::jacobian_entries`]), with `u'` the commands' rates over
/// the interval (0 for a clamped one, [`InputSignal::rate_at`]).
struct RampedOde<'a> {
    model: &'a FullTrms,
    input: InputSignal,
    rate: [f64; 2],
    ws: RefCell<Workspace>,
}

impl RampedOde<'_> {
    fn commands(&self, t: f64) -> [f64; 2] {
        let u = self.input.at(t);
        [u.um, u.ut]
    }
}

impl OdeSystem<FULL_STATES> for RampedOde<'_> {
    fn rhs(&self, t: f64, x: &FullState) -> FullState {
        let mut dx = FullState::zeros();
        self.model.eq.rates_only(
            x.as_slice(),
            &self.commands(t),
            &mut self.ws.borrow_mut(),
            dx.as_mut_slice(),
        );
        dx
    }

    fn jacobian(
        &self,
        t: f64,
        x: &FullState,
        _fx: &FullState,
    ) -> SMatrix<f64, FULL_STATES, FULL_STATES> {
        let mut jac = SMatrix::<f64, FULL_STATES, FULL_STATES>::zeros();
        self.model.eq.jacobian_entries(
            x.as_slice(),
            &self.commands(t),
            &mut self.ws.borrow_mut(),
            |i, j, g| {
                if j < FULL_STATES {
                    jac[(i, j)] = g;
                }
            },
        );
        jac
    }

    fn time_derivative(&self, t: f64, x: &FullState, _fx: &FullState) -> FullState {
        let rate = self.rate;
        let mut ft = FullState::zeros();
        self.model.eq.jacobian_entries(
            x.as_slice(),
            &self.commands(t),
            &mut self.ws.borrow_mut(),
            |i, j, g| {
                if j >= FULL_STATES {
                    ft[i] += g * rate[j - FULL_STATES];
                }
            },
        );
        ft
    }
}

/// The full model advanced with inputs held between calls (the
/// co-simulation contract of the FMU).
///
/// As the reduced model's [`crate::simulation::Simulation`]: while the
/// inputs change from one call to the next, every call lands exactly on
/// its end, by the Rosenbrock-W method ROS34PW2 ([`WMethod`]) that keeps
/// its Jacobian and sparse factorization across steps and calls (steps of
/// at most [`CHANGING_INPUT_MAX_STEP`]; by Rodas4 at a relative tolerance
/// below [`W_METHOD_TIGHTEST_RTOL`]); once they have been held over a
/// whole call, Rodas4
/// steps past the communication points (steps of at most
/// [`MAX_LOOKAHEAD_STEP`]) and the state in between is Rodas4's
/// continuous extension of order 3 ([`DenseStep`]), so a held input costs
/// an internal step per 0.1 s at most instead of one per communication
/// step. An input change inside such a step re-lands exactly from the
/// step's start with the old inputs (see [`FullSimulation::set_inputs`]).
pub struct FullSimulation {
    model: FullTrms,
    /// Rodas4: steps past communication points (held inputs), ramps, and
    /// the re-landing inside a step past the point.
    solver: Rosenbrock<FULL_STATES>,
    /// ROS34PW2: the landings after an input change.
    changing: WMethod<FULL_STATES>,
    /// The commands `changing`'s kept Jacobian was evaluated with.
    jacobian_inputs: [f64; 2],
    /// Whether landings after input changes are `changing`'s (relative
    /// tolerance at least [`W_METHOD_TIGHTEST_RTOL`]) or Rodas4's.
    land_by_w_method: bool,
    x: FullState,
    t: f64,
    /// The clamped commands at `t`.
    u: [f64; 2],
    /// The commands over time (held, or ramped by their slopes).
    input: InputSignal,
    ws: Workspace,
    /// The last internal step, when it reaches past `t` (inputs held).
    ahead: Option<DenseStep<FULL_STATES>>,
    /// The inputs changed since the last step: the next one lands exactly.
    input_changed: bool,
}

/// The W-method's kept Jacobian with the commands it was evaluated with:
/// enough to evaluate and factor it again bit for bit (FMU states).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeptIteration {
    /// Where it was evaluated and the step it is factored for.
    pub jacobian: KeptJacobian<FULL_STATES>,
    /// The clamped commands it was evaluated with.
    pub inputs: [f64; 2],
}

/// What a [`FullSimulation`] holds beyond its time, state and inputs: the
/// internal step past the current time, whether the inputs changed since
/// the last step, and the W-method's memory and kept Jacobian (saved in
/// FMU states, so that a restored run continues bit for bit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lookahead {
    /// The internal step reaching past the current time, if any.
    pub ahead: Option<DenseStep<FULL_STATES>>,
    /// Whether the inputs changed since the last step.
    pub input_changed: bool,
    /// The W-method's step-size memory.
    pub changing_memory: IntegratorMemory,
    /// The W-method's kept Jacobian, if any.
    pub jacobian: Option<KeptIteration>,
}

impl FullSimulation {
    /// Starts at rest (no input) with relative tolerance `rtol`.
    pub fn at_rest(model: FullTrms, rtol: f64) -> Result<Self, SolverError> {
        let x = model.rest_state();
        Self::new(model, x, 0.0, rtol)
    }

    /// Starts from state `x0` at time `t0` (no input) with relative
    /// tolerance `rtol` (the FMU's initial state and start time).
    pub fn new(model: FullTrms, x0: FullState, t0: f64, rtol: f64) -> Result<Self, SolverError> {
        let settings = SolverSettings {
            rtol,
            atol: model.tolerances(1e-6, PAD_FORCE_TOLERANCE),
            ..SolverSettings::default()
        };
        let mut ws = model.eq.workspace();
        let mut solver = Rosenbrock::new(settings)?;
        let changing_settings = SolverSettings {
            max_step: CHANGING_INPUT_MAX_STEP,
            ..settings
        };
        // The Jacobian's structural nonzeros (the tape's supports, the same
        // at every state): 61 x 61 with about 6 % nonzero.
        let mut pattern = Vec::new();
        model
            .eq
            .jacobian_entries(x0.as_slice(), &[0.0; 2], &mut ws, |i, j, _| {
                if j < FULL_STATES {
                    pattern.push((i, j));
                }
            });
        let changing = WMethod::new(changing_settings, pattern.iter().copied())?;
        solver.set_sparsity(pattern);
        Ok(Self {
            solver,
            changing,
            jacobian_inputs: [0.0; 2],
            land_by_w_method: rtol >= W_METHOD_TIGHTEST_RTOL,
            model,
            x: x0,
            t: t0,
            u: [0.0; 2],
            input: InputSignal {
                t_ref: t0,
                ..InputSignal::default()
            },
            ws,
            ahead: None,
            input_changed: true,
        })
    }

    /// The integrator's step-size memory (saved in FMU states).
    pub fn memory(&self) -> IntegratorMemory {
        self.solver.memory()
    }

    /// Restores [`FullSimulation::memory`]: with the same model, state,
    /// time and inputs the continuation is bit-exact (FMU states).
    pub fn set_memory(&mut self, memory: IntegratorMemory) {
        self.solver.set_memory(memory);
    }

    /// Sets the commands (clamped to [-2.5, 2.5] V); returns whether
    /// either was clamped.
    ///
    /// The step-size history is kept across an input change: the change
    /// happens at a step boundary (inputs are held over a communication
    /// step), so no step straddles it, and the first step after it is
    /// error-controlled like any other (rejected and retried if the
    /// armature's fast response to the new voltage needs it). Forgetting
    /// the history here, as this did at first, cost a starting-step
    /// heuristic and a second step in every 10 ms communication step
    /// (2.01 steps per step instead of 1.02 on the benchmark's sines) for
    /// no accuracy: both stay within 1e-8 rad of an rtol 1e-10 reference
    /// (`cargo bench --bench bond_graph`).
    ///
    /// A change while an internal step reaches past now (inputs held
    /// before) drops that step and recomputes the state now by an exact
    /// landing from the step's start with the old inputs, so that the new
    /// inputs start from an error-controlled step end, not from the
    /// interpolant (should that landing fail, the interpolant is kept: it
    /// is within the tolerance too).
    pub fn set_inputs(&mut self, um: f64, ut: f64) -> bool {
        self.set_input_signal(InputSignal {
            value: Inputs { um, ut },
            slope: [0.0; 2],
            t_ref: self.t,
        });
        clamp_command(um).1 || clamp_command(ut).1
    }

    /// Sets the commands over time from now on: `signal.commanded_at(t)`,
    /// clamped at every instant (fmi2SetRealInputDerivatives: a ramp over
    /// the coming steps, as the reduced model's
    /// [`crate::simulation::Simulation::set_input_slopes`]). An unchanged
    /// signal changes nothing; a changed one is handled as in
    /// [`FullSimulation::set_inputs`]. While a slope is non-zero every step
    /// lands exactly on its end, with the time derivative of the inputs in
    /// Rodas4's stages (the system is then non-autonomous).
    pub fn set_input_signal(&mut self, signal: InputSignal) {
        let now = signal.at(self.t);
        let [a, b] = [now.um, now.ut];
        let same = signal.slope == self.input.slope && [a, b] == self.u;
        if !same {
            if let Some(ahead) = self.ahead.take() {
                if ahead.t0 < self.t && self.t < ahead.t1 {
                    let mut x = ahead.x0;
                    if self.integrate_exact(ahead.t0, &mut x, self.t).is_ok() {
                        self.x = x;
                    }
                }
            }
            self.input_changed = true;
        }
        self.u = [a, b];
        self.input = signal;
    }

    /// The commands over time, as set.
    pub fn input_signal(&self) -> InputSignal {
        self.input
    }

    /// Rodas4 with the inputs held from `(t0, x)` exactly to `t_end`.
    fn integrate_exact(
        &mut self,
        t0: f64,
        x: &mut FullState,
        t_end: f64,
    ) -> Result<Statistics, SolverError> {
        let u = self.u;
        let ode = GraphOde::<FULL_STATES>::new(&self.model.eq, &u, std::mem::take(&mut self.ws));
        let r = self.solver.integrate(&ode, t0, x, t_end);
        self.ws = ode.into_workspace();
        r
    }

    /// ROS34PW2 with the inputs held from `(t, x)` exactly to `t_end`,
    /// keeping the commands of a Jacobian it evaluates.
    fn integrate_changing(&mut self, x: &mut FullState, t_end: f64) -> Result<(), SolverError> {
        let u = self.u;
        let serial = self.changing.kept_jacobian().map(|k| k.serial);
        let ode = GraphOde::<FULL_STATES>::new(&self.model.eq, &u, std::mem::take(&mut self.ws));
        let r = self.changing.integrate(&ode, self.t, x, t_end);
        self.ws = ode.into_workspace();
        if self.changing.kept_jacobian().map(|k| k.serial) != serial {
            self.jacobian_inputs = u;
        }
        r.map(|_| ())
    }

    /// Advances by `h` with the inputs held (see [`FullSimulation`] for
    /// when the integrator steps past `t + h`); on error nothing changed.
    pub fn step(&mut self, h: f64) -> Result<Statistics, SolverError> {
        let t_end = self.t + h;
        if self.input.slope != [0.0; 2] {
            self.step_ramped(t_end)?;
        } else if let Some(ahead) = self.ahead.as_ref().filter(|a| t_end <= a.t1) {
            self.x = ahead.at(t_end);
        } else if !self.input_changed {
            let (t_from, x_from) = self
                .ahead
                .as_ref()
                .map_or((self.t, self.x), |a| (a.t1, a.x1));
            let u = self.u;
            let ode =
                GraphOde::<FULL_STATES>::new(&self.model.eq, &u, std::mem::take(&mut self.ws));
            let r = self
                .solver
                .integrate_past(&ode, t_from, &x_from, t_end, MAX_LOOKAHEAD_STEP);
            self.ws = ode.into_workspace();
            let (ahead, _) = r?;
            self.x = ahead.at(t_end);
            self.ahead = Some(ahead);
        } else {
            let mut x = self.x;
            if self.land_by_w_method {
                self.integrate_changing(&mut x, t_end)?;
            } else {
                self.integrate_exact(self.t, &mut x, t_end)?;
            }
            self.x = x;
            self.ahead = None;
        }
        self.t = t_end;
        self.input_changed = false;
        Ok(self.solver.statistics())
    }

    /// Rodas4 with the inputs ramped ([`RampedOde`]) exactly to `t_end`,
    /// where the clamped commands are then those of the signal; on error
    /// nothing changed.
    ///
    /// The step is cut where a ramped command reaches the amplifiers'
    /// limit: there the input's slope jumps (to 0, the clamp holding it),
    /// and a Rosenbrock step across that kink has a local error of second
    /// order that its embedded estimate, wrong the same way, does not see
    /// (measured: omega_main 6.6e-4 rad/s off a fine-step reference at
    /// rtol 1e-8 over a 10 ms step across it, 2.1e-5 with the cut).
    fn step_ramped(&mut self, t_end: f64) -> Result<(), SolverError> {
        let mut cuts = [t_end; 5];
        let mut n = 0;
        for k in 0..2 {
            let (c0, s) = (self.input.commanded_at(self.t)[k], self.input.slope[k]);
            for limit in [-COMMAND_LIMIT, COMMAND_LIMIT] {
                let at = self.t + (limit - c0) / s;
                if s != 0.0 && at > self.t && at < t_end {
                    cuts[n] = at;
                    n += 1;
                }
            }
        }
        cuts[..n].sort_by(f64::total_cmp);
        let mut ws = std::mem::take(&mut self.ws);
        let mut x = self.x;
        let mut t = self.t;
        let mut result = Ok(());
        for &t_next in &cuts[..=n] {
            if t_next <= t {
                continue;
            }
            let ode = RampedOde {
                model: &self.model,
                input: self.input,
                rate: self.input.rate_at(0.5 * (t + t_next)),
                ws: RefCell::new(ws),
            };
            result = self.solver.integrate(&ode, t, &mut x, t_next).map(|_| ());
            ws = ode.ws.into_inner();
            if result.is_err() {
                break;
            }
            t = t_next;
        }
        self.ws = ws;
        result?;
        self.x = x;
        self.ahead = None;
        let u = self.input.at(t_end);
        self.u = [u.um, u.ut];
        Ok(())
    }

    /// The internal step past now and the input-change flag (FMU states).
    pub fn lookahead(&self) -> Lookahead {
        Lookahead {
            ahead: self.ahead,
            input_changed: self.input_changed,
            changing_memory: self.changing.memory(),
            jacobian: self.changing.kept_jacobian().map(|jacobian| KeptIteration {
                jacobian,
                inputs: self.jacobian_inputs,
            }),
        }
    }

    /// Restores [`FullSimulation::lookahead`] (after the state, time,
    /// inputs and memory); refused unless its step is finite and contains
    /// the current time, and its kept Jacobian (evaluated and factored
    /// again at its point) is finite and regular.
    pub fn set_lookahead(&mut self, lookahead: Lookahead) -> Result<(), &'static str> {
        if let Some(a) = &lookahead.ahead {
            if !(a.is_valid() && a.t0 <= self.t && self.t <= a.t1) {
                return Err("its internal step past the current time is not finite or does not contain that time");
            }
        }
        let inputs = lookahead.jacobian.map_or([0.0; 2], |k| k.inputs);
        if !(inputs[0].is_finite() && inputs[1].is_finite()) {
            return Err("its kept Jacobian's commands are not finite");
        }
        let ode =
            GraphOde::<FULL_STATES>::new(&self.model.eq, &inputs, std::mem::take(&mut self.ws));
        let r = self
            .changing
            .restore_jacobian(&ode, lookahead.jacobian.map(|k| k.jacobian));
        self.ws = ode.into_workspace();
        r?;
        self.jacobian_inputs = inputs;
        self.changing.set_memory(lookahead.changing_memory);
        self.ahead = lookahead.ahead;
        self.input_changed = lookahead.input_changed;
        Ok(())
    }

    /// Advances to `t_end` (no-op if already there) with the inputs held.
    pub fn advance_to(&mut self, t_end: f64) -> Result<(), SolverError> {
        if t_end > self.t {
            self.step(t_end - self.t)?;
        }
        Ok(())
    }

    /// Time, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The state.
    pub fn state(&self) -> &FullState {
        &self.x
    }

    /// The model.
    pub fn model(&self) -> &FullTrms {
        &self.model
    }

    /// The outputs now.
    pub fn outputs(&mut self) -> FullOutputs {
        self.model.outputs(&self.x, self.u, &mut self.ws)
    }

    /// Cumulative integrator statistics (both integrators).
    pub fn statistics(&self) -> Statistics {
        let mut s = self.solver.statistics();
        s += self.changing.statistics();
        s
    }

    /// The clamped commands now.
    pub fn inputs(&self) -> [f64; 2] {
        self.u
    }
}
