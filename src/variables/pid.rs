//! The PID model's variables (`TRMS_PID.fmu`): one table of the same
//! [`Variable`] type as the plant's that drives its fmi2Get*/Set* and
//! generates its `modelDescription.xml` ([`model_description_xml`], with
//! the plant's writer of units, log categories and ScalarVariables, see
//! [`super::model_description`]). Value references are the rows'
//! indices; the ModelVariables index is the value reference + 1.
//!
//! Rows: the references and the measured angles (inputs), the commands
//! (outputs), per axis the gains, the derivative filter and anti-windup
//! time constants and the feed-forward (tunable parameters), the command
//! limit (tunable parameter), and per axis the integral and derivative
//! terms (locals, for reading).

use crate::controller::{Gains, LIMIT};
use crate::variables::model_description::{
    interface_guid, scalar_variable, write_head, DescriptionError, Head, Xml,
};
use crate::variables::{Causality, Initial, Type, Value, Variability};

/// The model identifier: `binaries/linux64/TRMS_PID.so`.
pub const MODEL_IDENTIFIER: &str = "TRMS_PID";
/// The DefaultExperiment: start, stop, communication step (the sample
/// period).
pub const DEFAULT_EXPERIMENT: (f64, f64, f64) = (0.0, 60.0, 0.01);
/// The axes, by index: 0 pitch (commands Um), 1 yaw (commands Ut).
pub const AXES: [&str; 2] = ["pitch", "yaw"];
/// The command of each axis.
pub const COMMANDS: [&str; 2] = ["Um", "Ut"];

/// A field of an axis' [`Gains`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// Kp, V/rad.
    Kp,
    /// Ki, V/(rad s).
    Ki,
    /// Kd, V s/rad.
    Kd,
    /// The derivative filter time constant, s.
    Tf,
    /// The anti-windup tracking time, s.
    Tt,
    /// The feed-forward, V.
    U0,
}

impl Field {
    /// Every field, in table order.
    pub const ALL: [Field; 6] = [
        Field::Kp,
        Field::Ki,
        Field::Kd,
        Field::Tf,
        Field::Tt,
        Field::U0,
    ];

    /// The field's value.
    pub fn get(self, g: &Gains) -> f64 {
        match self {
            Field::Kp => g.kp,
            Field::Ki => g.ki,
            Field::Kd => g.kd,
            Field::Tf => g.tf,
            Field::Tt => g.tt,
            Field::U0 => g.u0,
        }
    }

    /// Sets the field.
    pub fn set(self, g: &mut Gains, x: f64) {
        match self {
            Field::Kp => g.kp = x,
            Field::Ki => g.ki = x,
            Field::Kd => g.kd = x,
            Field::Tf => g.tf = x,
            Field::Tt => g.tt = x,
            Field::U0 => g.u0 = x,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Field::Kp => "Kp",
            Field::Ki => "Ki",
            Field::Kd => "Kd",
            Field::Tf => "Tf",
            Field::Tt => "Tt",
            Field::U0 => "u0",
        }
    }

    fn unit(self) -> &'static str {
        match self {
            Field::Kp => "V/rad",
            Field::Ki => "V/rad.s",
            Field::Kd => "V.s/rad",
            Field::Tf | Field::Tt => "s",
            Field::U0 => "V",
        }
    }

    fn describe(self) -> &'static str {
        match self {
            Field::Kp => "Proportional gain (bond-graph paper Table 2)",
            Field::Ki => "Integral gain (bond-graph paper Table 2)",
            Field::Kd => "Derivative gain (bond-graph paper Table 2)",
            Field::Tf => {
                "Time constant of the derivative's first-order filter (the bond-graph paper's C, Fig. 29), > 0"
            }
            Field::Tt => {
                "Anti-windup tracking time of the back-calculation, > 0 (default sqrt(Kd/Ki))"
            }
            Field::U0 => {
                "Feed-forward added to the command before the clamp (the operating point's command)"
            }
        }
    }
}

/// What a row reads or writes in an instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    /// Input `k` of [pitch_ref, yaw_ref, pitch, yaw].
    Input(usize),
    /// The command of axis `k` (Um, Ut).
    Command(usize),
    /// A tuning field of axis `k`.
    Gain(usize, Field),
    /// The command limit u_max.
    Limit,
    /// The integral term of axis `k`.
    Integral(usize),
    /// The filtered derivative term of axis `k` at the last sample.
    Derivative(usize),
}

/// The input names, by index of [`Access::Input`].
pub const INPUT_NAMES: [&str; 4] = ["pitch_ref", "yaw_ref", "pitch", "yaw"];

/// One row (a ScalarVariable; every variable of this model is a Real
/// with a unit).
pub type Variable = crate::variables::Variable<Access>;

/// The tuning of both axes and the limit: what the parameters set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tuning {
    /// Per axis (pitch, yaw).
    pub gains: [Gains; 2],
    /// The command limit, V.
    pub limit: f64,
}

impl Default for Tuning {
    /// Table 2 with the default filter, tracking times, feed-forward and
    /// the amplifiers' 2.5 V.
    fn default() -> Self {
        Tuning {
            gains: [Gains::pitch(), Gains::yaw()],
            limit: LIMIT,
        }
    }
}

impl Variable {
    /// The start value (inputs 0; parameters their default), if any.
    pub fn start(&self, tuning: &Tuning) -> Option<f64> {
        match self.access {
            Access::Input(_) => Some(0.0),
            Access::Gain(k, f) => Some(f.get(&tuning.gains[k])),
            Access::Limit => Some(tuning.limit),
            Access::Command(_) | Access::Integral(_) | Access::Derivative(_) => None,
        }
    }
}

/// The table, in value-reference order.
///
/// Choices (FMI 2.0 section 2.2.7): the inputs are continuous (sampled
/// signals of a continuous plant); the commands and the terms change only
/// at communication points (discrete); every tuning value is a tunable
/// parameter (changed in stepComplete, it acts from the next sample on);
/// gains, time constants and the limit declare `min="0"` (time constants
/// and the limit must be > 0, refused with a logged message otherwise).
pub fn table() -> Vec<Variable> {
    let mut rows = Vec::new();
    let mut push = |mut v: Variable| {
        // Under a hundred rows: the cast cannot truncate.
        v.value_reference = rows.len() as u32;
        rows.push(v);
    };
    let row = |name: String, causality, variability, initial, unit, access, description: String| {
        Variable {
            name,
            value_reference: 0,
            ty: Type::Real,
            causality,
            variability,
            initial,
            unit: Some(unit),
            display_unit: None,
            description,
            min: None,
            max: None,
            nominal: None,
            access,
        }
    };
    for (k, name) in INPUT_NAMES.into_iter().enumerate() {
        let axis = AXES[k % 2];
        let what = if k < 2 {
            format!("Reference (set point) of the {axis} angle")
        } else {
            format!("Measured {axis} angle (connect to TRMS.{axis})")
        };
        push(Variable {
            display_unit: Some("deg"),
            ..row(
                name.into(),
                Causality::Input,
                Variability::Continuous,
                None,
                "rad",
                Access::Input(k),
                what,
            )
        });
    }
    for (k, name) in COMMANDS.into_iter().enumerate() {
        push(row(
            name.into(),
            Causality::Output,
            Variability::Discrete,
            Some(Initial::Calculated),
            "V",
            Access::Command(k),
            format!(
                "Command of the {} loop, clamped to [-u_max, u_max], computed at each fmi2DoStep from the inputs at its start and held until the next (connect to TRMS.{name})",
                AXES[k]
            ),
        ));
    }
    for (k, axis) in AXES.into_iter().enumerate() {
        for f in Field::ALL {
            push(Variable {
                min: (f != Field::U0).then_some(0.0),
                ..row(
                    format!("{axis}.{}", f.name()),
                    Causality::Parameter,
                    Variability::Tunable,
                    Some(Initial::Exact),
                    f.unit(),
                    Access::Gain(k, f),
                    format!("{} of the {axis} loop", f.describe()),
                )
            });
        }
    }
    push(Variable {
        min: Some(0.0),
        ..row(
            "u_max".into(),
            Causality::Parameter,
            Variability::Tunable,
            Some(Initial::Exact),
            "V",
            Access::Limit,
            "Command limit of both loops (the amplifiers' range), > 0".into(),
        )
    });
    for (k, axis) in AXES.into_iter().enumerate() {
        for (term, access) in [
            ("integral", Access::Integral(k)),
            ("derivative", Access::Derivative(k)),
        ] {
            push(row(
                format!("{axis}.{term}"),
                Causality::Local,
                Variability::Discrete,
                Some(Initial::Calculated),
                "V",
                access,
                format!("The {term} term of the {axis} loop (at the last sample)"),
            ));
        }
    }
    rows
}

/// The PID model's GUID: a hash of its interface (as
/// [`crate::variables::model_description::guid`] for TRMS).
pub fn guid() -> String {
    interface_guid(&format!("{MODEL_IDENTIFIER} FMI 2.0 CS\n"), &table())
}

/// The model description with the default tuning.
pub fn model_description_xml() -> Result<String, DescriptionError> {
    let tuning = Tuning::default();
    let rows = table();
    let mut x = Xml::document();
    let head = Head {
        model_identifier: MODEL_IDENTIFIER,
        guid: guid(),
        description: "PID control of the TRMS pitch and yaw (bond-graph paper section 4, Fig. 29, Table 2): filtered derivative, +-2.5 V clamp with back-calculation anti-windup, pitch feed-forward; sampled at the communication step",
        model_exchange: false,
        can_interpolate_inputs: false,
        provides_directional_derivative: false,
        experiment: DEFAULT_EXPERIMENT,
        tolerance: None,
    };
    write_head(&mut x, &head, &rows)?;
    x.open("ModelVariables", &[]);
    for v in &rows {
        scalar_variable(&mut x, v, v.start(&tuning).map(Value::Real), None);
    }
    x.close("ModelVariables");
    // Once running, the commands are held between samples: they depend on
    // no input directly (an empty list). In initialization they are the
    // first sample's, of every known (no list).
    let index = |a: Access| {
        rows.iter()
            .find(|v| v.access == a)
            .map(|v| (v.value_reference + 1).to_string())
            .unwrap_or_default()
    };
    x.open("ModelStructure", &[]);
    x.open("Outputs", &[]);
    for k in 0..2 {
        x.empty(
            "Unknown",
            &[
                ("index", index(Access::Command(k))),
                ("dependencies", String::new()),
            ],
        );
    }
    x.close("Outputs");
    x.open("InitialUnknowns", &[]);
    for k in 0..2 {
        x.empty("Unknown", &[("index", index(Access::Command(k)))]);
    }
    x.close("InitialUnknowns");
    x.close("ModelStructure");
    x.close("fmiModelDescription");
    Ok(x.out)
}
