//! The FMU's variables: one table that drives fmi2Get*/fmi2Set* (through
//! the [`Access`] of each row, dispatched by the fmi2 layer) and generates
//! `modelDescription.xml` ([`model_description`]), so the two cannot
//! disagree (docs/design.md, "variables table").
//!
//! Value references are the rows' indices (0-based); the model
//! description's ModelVariables index of a row is its value reference + 1.
//! Reordering or adding a row changes the interface, hence the GUID
//! ([`model_description::guid`]).

pub mod fnv;
pub mod log_category;
pub mod model_description;
pub mod model_description_fmi3;
pub mod pid;
pub mod units;

use std::borrow::Cow;
use std::ffi::CStr;

use crate::bond_graph::trms::{PadSpec, PAD_PARAMETERS};
use crate::config::Config;
use crate::plant::parameters::{Bound, ParameterSpec};
use crate::plant::{index, output_index as o, Effect, PARAMETERS};

pub use crate::simulation::{DEFAULT_TOLERANCE, TOLERANCE_RANGE};

/// The base type of a variable (FMI 2.0 section 2.2.7, the element inside
/// ScalarVariable).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Type {
    /// `<Real>`.
    Real,
    /// `<Integer>`.
    Integer,
    /// `<Boolean>`.
    Boolean,
    /// `<String>`.
    String,
}

impl Type {
    /// The element name.
    pub fn name(self) -> &'static str {
        match self {
            Type::Real => "Real",
            Type::Integer => "Integer",
            Type::Boolean => "Boolean",
            Type::String => "String",
        }
    }
}

/// `causality` (section 2.2.7).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    /// Independent parameter, set by the user before initialization.
    Parameter,
    /// Computed from the parameters during initialization.
    CalculatedParameter,
    /// Set by the master at communication points.
    Input,
    /// Read by the master.
    Output,
    /// Visible for reading only (the continuous states that are no
    /// outputs, and the state derivatives).
    Local,
}

impl Causality {
    /// The attribute value.
    pub fn name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
        }
    }
}

/// `variability` (section 2.2.7).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    /// Fixed after initialization.
    Fixed,
    /// May change at communication points (Set* in stepComplete).
    Tunable,
    /// Changes only at communication points (non-Real inputs).
    Discrete,
    /// Changes continuously (Real only).
    Continuous,
}

impl Variability {
    /// The attribute value.
    pub fn name(self) -> &'static str {
        match self {
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

/// `initial` (section 2.2.7).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initial {
    /// The start value is used as it is.
    Exact,
    /// The start value is an iteration start (not used here).
    Approx,
    /// Computed during initialization; no start value.
    Calculated,
}

impl Initial {
    /// The attribute value.
    pub fn name(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Approx => "approx",
            Initial::Calculated => "calculated",
        }
    }
}

/// A variable's value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// An fmi2Real.
    Real(f64),
    /// An fmi2Boolean.
    Boolean(bool),
    /// An fmi2String: borrowed from a static when the FMU hands it out
    /// (fmi2GetString returns a pointer that must stay valid), owned when
    /// an importer passes it in (fmi2SetString: copied during the call).
    String(Cow<'static, CStr>),
}

/// Which plant an instance runs: the structural parameter `model`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ModelKind {
    /// The reduced 8-state model of docs/model.md (`src/plant/`), the default.
    #[default]
    Reduced,
    /// The bond-graph paper's full bond graph, 61 states
    /// ([`crate::bond_graph::trms::FullSimulation`]); Co-Simulation only.
    Full,
}

impl ModelKind {
    /// Both kinds, in serialized-code order.
    pub const ALL: [ModelKind; 2] = [ModelKind::Reduced, ModelKind::Full];

    /// The value of `model` that selects it, as a C string (fmi2GetString
    /// hands out this static pointer).
    pub fn c_name(self) -> &'static CStr {
        match self {
            ModelKind::Reduced => c"reduced",
            ModelKind::Full => c"full",
        }
    }

    /// The value of `model` that selects it.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Reduced => "reduced",
            ModelKind::Full => "full",
        }
    }

    /// The kind a value of `model` names (exact, case-sensitive).
    pub fn from_name(name: &str) -> Option<ModelKind> {
        ModelKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// What a row reads or writes in an instance (dispatched by the fmi2 layer:
/// the table itself holds no instance, so it also serves the generator).
#[derive(Clone, Copy, Debug)]
pub enum Access {
    /// Command `k` (0: Um, 1: Ut).
    Input(usize),
    /// An output, read from the plant's outputs (index into
    /// [`crate::plant::Outputs::to_array`], see [`crate::plant::output_index`]).
    Output(usize),
    /// A continuous state of the plant (index into
    /// [`crate::plant::State`]): read directly, without evaluating the
    /// outputs (masters read pitch and yaw every step).
    State(usize),
    /// The derivative dx_k/dt of state `k` (the `derivative` variables of
    /// Model Exchange).
    Derivative(usize),
    /// A plant parameter of [`PARAMETERS`].
    Parameter(&'static ParameterSpec),
    /// An effect switch `<id>.enabled`.
    Effect(Effect),
    /// The integrator's relative tolerance.
    Tolerance,
    /// Start at the computed rest state (else at initial_pitch, initial_yaw).
    StartAtRest,
    /// The initial pitch when not starting at rest.
    InitialPitch,
    /// The initial yaw when not starting at rest.
    InitialYaw,
    /// The computed rest pitch atan2(-G1, G2).
    RestPitch,
    /// The structural parameter `model` ([`ModelKind`]).
    Model,
    /// An output only the full model has (index into [`FULL_OUTPUTS`]);
    /// 0 in the reduced model, whose constraints hold exactly (no roll,
    /// a rigid pivot).
    FullOutput(usize),
    /// A pad value of the full model ([`PAD_PARAMETERS`]; unused by the
    /// reduced model).
    Pad(&'static PadSpec),
}

/// The defaults an instance starts from (and returns to on fmi2Reset):
/// the configuration baked into the FMU and the other parameters' starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Defaults {
    /// Plant parameters and effect switches.
    pub config: Config,
    /// `tolerance`.
    pub tolerance: f64,
    /// `start_at_rest`.
    pub start_at_rest: bool,
    /// `initial_pitch`, rad.
    pub initial_pitch: f64,
    /// `initial_yaw`, rad.
    pub initial_yaw: f64,
    /// `model`.
    pub model: ModelKind,
}

impl Defaults {
    /// The defaults for a configuration.
    pub fn new(config: Config) -> Defaults {
        Defaults {
            config,
            tolerance: DEFAULT_TOLERANCE,
            start_at_rest: true,
            initial_pitch: 0.0,
            initial_yaw: 0.0,
            model: ModelKind::Reduced,
        }
    }
}

/// One row of a model's table: a ScalarVariable of FMI 2.0 section
/// 2.2.7. Both models of the binary use this type, each with its own
/// `A`, what a row reads or writes in an instance ([`Access`] for the
/// TRMS plant, [`pid::Access`] for its controller), so one writer
/// ([`model_description`]) declares both.
#[derive(Clone, Debug)]
pub struct Variable<A = Access> {
    /// The name (structured naming: effect switches are `<id>.enabled`).
    pub name: String,
    /// The value reference (= the row's index).
    pub value_reference: u32,
    /// The base type.
    pub ty: Type,
    /// `causality`.
    pub causality: Causality,
    /// `variability`.
    pub variability: Variability,
    /// `initial`, when written (inputs have none).
    pub initial: Option<Initial>,
    /// SI unit (Real only).
    pub unit: Option<&'static str>,
    /// Display unit (Real only; `deg` for angles).
    pub display_unit: Option<&'static str>,
    /// What the variable is.
    pub description: String,
    /// Declared minimum (Real only).
    pub min: Option<f64>,
    /// Declared maximum (Real only).
    pub max: Option<f64>,
    /// The `nominal` attribute (continuous states only): the magnitude
    /// fmi2GetNominalsOfContinuousStates reports.
    pub nominal: Option<f64>,
    /// What the row reads or writes.
    pub access: A,
}

impl<A> Variable<A> {
    /// Whether the standard requires a start value (initial exact or
    /// approx, and every input).
    pub fn has_start(&self) -> bool {
        self.causality == Causality::Input
            || matches!(self.initial, Some(Initial::Exact | Initial::Approx))
    }
}

impl Variable {
    /// Whether the row is a structural parameter: `model`, which changes
    /// the number of states the running model has. FMI 3.0 declares it
    /// `causality="structuralParameter"` (set in Instantiated and
    /// Configuration Mode); FMI 2.0, which has no such causality, a fixed
    /// parameter.
    pub fn is_structural(&self) -> bool {
        matches!(self.access, Access::Model)
    }

    /// The start value from `defaults`, for rows that have one.
    pub fn start(&self, defaults: &Defaults) -> Option<Value> {
        if !self.has_start() {
            return None;
        }
        Some(match self.access {
            Access::Input(_) => Value::Real(0.0),
            Access::Parameter(spec) => Value::Real((spec.get)(&defaults.config.parameters)),
            Access::Effect(e) => Value::Boolean(defaults.config.effects.is_on(e)),
            Access::Tolerance => Value::Real(defaults.tolerance),
            Access::StartAtRest => Value::Boolean(defaults.start_at_rest),
            Access::InitialPitch => Value::Real(defaults.initial_pitch),
            Access::InitialYaw => Value::Real(defaults.initial_yaw),
            Access::Model => Value::String(Cow::Borrowed(defaults.model.c_name())),
            Access::Pad(spec) => Value::Real((spec.get)(&defaults.config.pads)),
            Access::Output(_)
            | Access::State(_)
            | Access::Derivative(_)
            | Access::RestPitch
            | Access::FullOutput(_) => return None,
        })
    }
}

/// The input names, by index of [`Access::Input`].
pub const INPUT_NAMES: [&str; 2] = ["Um", "Ut"];

type OutputRow = (
    &'static str,
    &'static str,
    Option<&'static str>,
    Access,
    &'static str,
);

/// The outputs, in [`crate::plant::output_index`] order: name, unit,
/// display unit, accessor, description. Their dependencies on the states
/// and inputs are the plant's Jacobian sparsity
/// ([`crate::plant::jacobian::sparsity`]).
const OUTPUTS: [OutputRow; crate::plant::OUTPUTS] = [
    ("pitch", "rad", Some("deg"), Access::State(index::THETA), "Pitch theta: elevation of the main-rotor end of the beam above the horizontal (> 0: main rotor up); a continuous state"),
    ("yaw", "rad", Some("deg"), Access::State(index::PSI), "Yaw psi: rotation of the beam about the vertical, counter-clockwise seen from above; a continuous state"),
    ("pitch_rate", "rad/s", None, Access::Output(o::PITCH_RATE), "Pitch rate theta'"),
    ("yaw_rate", "rad/s", None, Access::Output(o::YAW_RATE), "Yaw rate psi'"),
    ("omega_main", "rad/s", None, Access::Output(o::OMEGA_MAIN), "Main motor speed relative to the beam (the tachometer's)"),
    ("omega_tail", "rad/s", None, Access::Output(o::OMEGA_TAIL), "Tail motor speed relative to the beam (the tachometer's)"),
    ("i_main", "A", None, Access::Output(o::I_MAIN), "Main armature current (depends directly on Um when armature_inductance is off)"),
    ("i_tail", "A", None, Access::Output(o::I_TAIL), "Tail armature current (depends directly on Ut when armature_inductance is off)"),
    ("thrust_main", "N", None, Access::Output(o::THRUST_MAIN), "Main rotor thrust, along +z_b"),
    ("thrust_tail", "N", None, Access::Output(o::THRUST_TAIL), "Tail rotor thrust (> 0: positive yaw moment)"),
    ("stored_energy", "J", None, Access::Output(o::STORED_ENERGY), "Stored energy H: kinetic, gravitational, cable and magnetic"),
    ("electrical_power", "W", None, Access::Output(o::ELECTRICAL_POWER), "Electrical power delivered by the amplifiers, Vm i_m + Vt i_t"),
];

/// The outputs only the full model has, in [`Access::FullOutput`] order:
/// name, unit, display unit, description. They depend on no input
/// directly (roll and the pivot deflections are states of the full model;
/// in the reduced model they are 0), so their ModelStructure
/// `dependencies` are empty.
pub const FULL_OUTPUTS: [(&str, &str, Option<&str>, &str); 4] = [
    ("roll", "rad", Some("deg"), "Roll of the beam about its long axis (the roll-lock pad's deflection, bond-graph paper Fig. 12); model = full only, 0 in the reduced model (its pivot forbids roll exactly)"),
    ("pivot_deflection_x", "m", None, "Deflection of the pivot pad along the inertial x axis (bond-graph paper Fig. 13, Cp of docs/model.md section 7); model = full only, 0 in the reduced model (rigid pivot)"),
    ("pivot_deflection_y", "m", None, "Deflection of the pivot pad along the inertial y axis; model = full only, 0 in the reduced model"),
    ("pivot_deflection_z", "m", None, "Deflection of the pivot pad along the inertial z axis (negative: the column carries the TRMS's weight); model = full only, 0 in the reduced model"),
];

/// The continuous states that are no outputs (pitch and yaw are): name
/// (docs/model.md section 4), unit, nominal magnitude, description. The
/// nominals are the sizes in a typical manoeuvre (docs/model.md section 5):
/// I_y times 0.2 rad/s for the beam momenta, J_m 160 rad/s and J_t
/// 180 rad/s for the rotors, 1 A for the currents.
const LOCAL_STATES: [(&str, usize, &str, f64, &str); 6] = [
    ("p_theta", index::P_THETA, "N.m.s", 0.01, "Pitch momentum p_theta (the beam's I-field, docs/model.md section 4)"),
    ("p_psi", index::P_PSI, "N.m.s", 0.01, "Yaw momentum p_psi"),
    ("h_m", index::H_M, "N.m.s", 0.04, "Main rotor spin momentum h_m = J_m w_m"),
    ("h_t", index::H_T, "N.m.s", 0.006, "Tail rotor spin momentum h_t = J_t w_t"),
    ("i_m", index::I_M, "A", 1.0, "Main armature current state (frozen, with derivative 0, when armature_inductance is off: i_main is then quasi-static)"),
    ("i_t", index::I_T, "A", 1.0, "Tail armature current state (frozen, with derivative 0, when armature_inductance is off: i_tail is then quasi-static)"),
];

/// The units of the state derivatives, in state order.
const DERIVATIVE_UNITS: [&str; crate::plant::STATES] =
    ["rad/s", "rad/s", "N.m", "N.m", "N.m", "N.m", "A/s", "A/s"];

/// The nominal magnitudes of pitch and yaw, rad.
const ANGLE_NOMINAL: f64 = 1.0;

/// The variable table, in value-reference order: inputs, outputs, plant
/// parameters (docs/model.md order), effect switches (docs/model.md section 6
/// order), the simulation parameters, the calculated rest pitch.
///
/// Choices (FMI 2.0 section 2.2.7):
/// - `Um`, `Ut` declare no min/max: the amplifiers saturate, and the FMU
///   clamps commands outside [-2.5, 2.5] V with fmi2Warning. Declaring the
///   range would make such values a contract violation for the importer
///   (some importers refuse or clip them themselves), while the rig
///   accepts them.
/// - Plant parameters bounded below declare `min="0"`. A strictly
///   positive bound cannot be written as an exclusive minimum in FMI 2.0,
///   so 0 passes the declaration and the FMU refuses it with a logged
///   message naming the parameter.
/// - Effect switches are tunable: setting one in stepComplete rebuilds the
///   plant as parts (`Simulation::set_effects`). Every other parameter is
///   fixed.
/// - `model` is a String parameter, fixed, initial exact (FMI 2.0 has no
///   `structuralParameter` causality, which is FMI 3.0's; a fixed
///   parameter may be set exactly where a structural one must be, in
///   instantiated and initializationMode). A String rather than an
///   Enumeration: fmpy's `start_values={'model': 'full'}` sets a String
///   by name but converts an Enumeration's value with `int()`, and
///   OMSimulator (`setString`) and libcosim (string variables) set
///   Strings by name too, where an Enumeration would be an opaque integer.
///   It and the full model's outputs are the last rows, so every older
///   value reference is unchanged.
/// - The pad values of the full model ([`PAD_PARAMETERS`]) follow `model`:
///   fixed parameters like the plant's (the full model is built from them
///   in fmi2ExitInitializationMode), `min="0"`, and a value that is not
///   finite and > 0 refused at fmi2SetReal with the reason.
pub fn table() -> Vec<Variable> {
    let mut rows: Vec<Variable> = Vec::new();
    let mut push = |mut v: Variable| {
        // Row counts are small (under a hundred): the cast cannot truncate.
        v.value_reference = rows.len() as u32;
        rows.push(v);
    };
    let real = |name: &str,
                causality,
                variability,
                initial,
                unit: &'static str,
                access,
                description: &str| Variable {
        name: name.to_string(),
        value_reference: 0,
        ty: Type::Real,
        causality,
        variability,
        initial,
        unit: Some(unit),
        display_unit: None,
        description: description.to_string(),
        min: None,
        max: None,
        nominal: None,
        access,
    };
    for (k, name) in INPUT_NAMES.into_iter().enumerate() {
        let motor = if k == 0 { "main" } else { "tail" };
        push(real(
            name,
            Causality::Input,
            Variability::Continuous,
            None,
            "V",
            Access::Input(k),
            &format!("Command to the {motor} motor's amplifier, V; outside [-2.5, 2.5] V it is clamped (fmi2Warning), as the amplifier saturates"),
        ));
    }
    // An output row (the reduced model's and the full model's).
    let output = |name: &str,
                  unit: &'static str,
                  display: Option<&'static str>,
                  access: Access,
                  description: &str| Variable {
        display_unit: display,
        nominal: matches!(access, Access::State(_)).then_some(ANGLE_NOMINAL),
        ..real(
            name,
            Causality::Output,
            Variability::Continuous,
            Some(Initial::Calculated),
            unit,
            access,
            description,
        )
    };
    for (name, unit, display, access, description) in OUTPUTS {
        push(output(name, unit, display, access, description));
    }
    for spec in PARAMETERS {
        push(Variable {
            min: match spec.bound {
                Bound::Free => None,
                Bound::Positive | Bound::NonNegative => Some(0.0),
            },
            ..real(
                spec.name,
                Causality::Parameter,
                Variability::Fixed,
                Some(Initial::Exact),
                spec.unit,
                Access::Parameter(spec),
                spec.description,
            )
        });
    }
    for effect in Effect::ALL {
        push(Variable {
            name: format!("{}.enabled", effect.id()),
            ty: Type::Boolean,
            unit: None,
            description: format!(
                "Switch of the effect '{}' (docs/model.md section 6); tunable",
                effect.name()
            ),
            ..real(
                "",
                Causality::Parameter,
                Variability::Tunable,
                Some(Initial::Exact),
                "",
                Access::Effect(effect),
                "",
            )
        });
    }
    push(Variable {
        min: Some(TOLERANCE_RANGE.0),
        max: Some(TOLERANCE_RANGE.1),
        unit: None,
        ..real(
            "tolerance",
            Causality::Parameter,
            Variability::Fixed,
            Some(Initial::Exact),
            "",
            Access::Tolerance,
            "Relative tolerance of the stiff integrator (a tolerance given to fmi2SetupExperiment replaces it)",
        )
    });
    push(Variable {
        ty: Type::Boolean,
        unit: None,
        ..real(
            "start_at_rest",
            Causality::Parameter,
            Variability::Fixed,
            Some(Initial::Exact),
            "",
            Access::StartAtRest,
            "Start at the computed rest state (pitch = rest_pitch, yaw = 0, all at rest); false: start at initial_pitch, initial_yaw",
        )
    });
    for (name, access, what) in [
        ("initial_pitch", Access::InitialPitch, "pitch"),
        ("initial_yaw", Access::InitialYaw, "yaw"),
    ] {
        push(Variable {
            display_unit: Some("deg"),
            ..real(
                name,
                Causality::Parameter,
                Variability::Fixed,
                Some(Initial::Exact),
                "rad",
                access,
                &format!("Initial {what} when start_at_rest is false (beam, rotors and currents at rest)"),
            )
        });
    }
    push(Variable {
        display_unit: Some("deg"),
        ..real(
            "rest_pitch",
            Causality::CalculatedParameter,
            Variability::Fixed,
            Some(Initial::Calculated),
            "rad",
            Access::RestPitch,
            "Computed rest pitch at zero input, atan2(-G1, G2)",
        )
    });
    for (name, k, unit, nominal, description) in LOCAL_STATES {
        push(Variable {
            nominal: Some(nominal),
            ..real(
                name,
                Causality::Local,
                Variability::Continuous,
                Some(Initial::Calculated),
                unit,
                Access::State(k),
                description,
            )
        });
    }
    for (k, unit) in DERIVATIVE_UNITS.into_iter().enumerate() {
        let state = state_name(k);
        push(real(
            &format!("der({state})"),
            Causality::Local,
            Variability::Continuous,
            Some(Initial::Calculated),
            unit,
            Access::Derivative(k),
            &format!("Time derivative of {state} (docs/model.md section 4)"),
        ));
    }
    // Rows added with the full model go last, so that the value
    // references of the rows above stay what they were.
    for (k, (name, unit, display, description)) in FULL_OUTPUTS.into_iter().enumerate() {
        push(output(
            name,
            unit,
            display,
            Access::FullOutput(k),
            description,
        ));
    }
    push(Variable {
        ty: Type::String,
        unit: None,
        ..real(
            "model",
            Causality::Parameter,
            Variability::Fixed,
            Some(Initial::Exact),
            "",
            Access::Model,
            &format!("{MODEL_CHOICE}. Structural: set it before fmi2ExitInitializationMode (FMI 2.0 has no structuralParameter causality: this is a fixed parameter)"),
        )
    });
    for spec in &PAD_PARAMETERS {
        push(Variable {
            min: Some(0.0),
            ..real(
                spec.name,
                Causality::Parameter,
                Variability::Fixed,
                Some(Initial::Exact),
                spec.unit,
                Access::Pad(spec),
                spec.description,
            )
        });
    }
    rows
}

/// What the structural parameter `model` chooses, the part of its
/// description both FMI versions share (each adds when it may be set).
pub const MODEL_CHOICE: &str = "Which plant runs: 'reduced' (the 8-state model of docs/model.md, default) or 'full' (the bond-graph paper's 61-state bond graph with pads; Co-Simulation only, refused in Model Exchange, whose 8 continuous states are fixed by this description)";

/// The value reference of the independent variable `time`, which FMI 3.0
/// requires (section 2.4.7) and FMI 2.0's description does not declare:
/// outside the table (its rows take the references from 0 up, 108 of
/// them now), so no row added later can meet it soon, and the rows'
/// references are the same in both descriptions. A test checks that the
/// table stays below it.
pub const TIME_VALUE_REFERENCE: u32 = 1000;

/// The FMU's name of continuous state `k`: pitch and yaw are the outputs,
/// the others the docs/model.md symbols.
pub fn state_name(k: usize) -> &'static str {
    match k {
        index::THETA => "pitch",
        index::PSI => "yaw",
        _ => crate::plant::STATE_NAMES[k],
    }
}
