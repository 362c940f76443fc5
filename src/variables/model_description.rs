//! `modelDescription.xml` (FMI 2.0 section 2.2), generated from the
//! variable table, so the description and the binary cannot disagree.
//!
//! Element and attribute order follow `fmi2ModelDescription.xsd`:
//! CoSimulation, UnitDefinitions, LogCategories, DefaultExperiment,
//! ModelVariables, ModelStructure (Outputs, InitialUnknowns). The text is
//! deterministic (no generation date), so the committed file can be
//! compared byte for byte.

use std::collections::BTreeSet;
use std::fmt::Write;

use quick_xml::escape::escape;

use super::fnv::{fnv1a64, OFFSET_BASIS};
use super::log_category::Category;
use super::units::{base_unit, UnknownUnit};
use super::{state_name, table, Access, Causality, Defaults, Initial, Type, Value, Variable};
use crate::config::Config;
use crate::plant::jacobian::sparsity;
use crate::plant::{Parameters, PlantError, OUTPUT_NAMES, STATES};

/// The model identifier: the binary's name (`binaries/linux64/TRMS.so`)
/// and the CoSimulation element's attribute.
pub const MODEL_IDENTIFIER: &str = "TRMS";
/// The model's `description` attribute (FMI 2.0 and 3.0 alike).
pub const MODEL_TEXT: &str = "Twin-rotor MIMO system (Feedback Instruments 33-220): bond-graph plant model with DC motors, rotors, beam, flat cable; stiff integrator inside";
/// The DefaultExperiment (section 2.2.5): start, stop, communication step.
pub const DEFAULT_EXPERIMENT: (f64, f64, f64) = (0.0, 60.0, 0.01);
/// One degree in radians' display factor: deg = factor * rad.
pub const DEG_PER_RAD: f64 = 57.29577951308232;

/// The model's GUID: a 128-bit hash of the interface (every row's name,
/// value reference, type, causality, variability, initial and unit, and
/// the model identifier), formatted as `{8-4-4-4-12}` hex digits. It is
/// stable across builds and changes exactly when the interface changes;
/// it does not depend on start values, so an FMU packaged with a
/// calibrated configuration has the same GUID (its start values differ,
/// its interface does not).
pub fn guid() -> String {
    interface_guid(&format!("{MODEL_IDENTIFIER} FMI 2.0 ME CS\n"), &table())
}

/// The GUID of a model's interface: `header` (model identifier,
/// version, interfaces) and one line per row with what the interface
/// is (name, value reference, type, causality, variability, initial,
/// unit), hashed by [`guid_of`]. Both models of the binary use it.
pub fn interface_guid<A>(header: &str, rows: &[Variable<A>]) -> String {
    let mut text = header.to_string();
    for v in rows {
        let _ = writeln!(
            text,
            "{} {} {} {} {} {} {}",
            v.name,
            v.value_reference,
            v.ty.name(),
            v.causality.name(),
            v.variability.name(),
            v.initial.map_or("-", Initial::name),
            v.unit.unwrap_or("-"),
        );
    }
    guid_of(&text)
}

/// A GUID from a text describing an interface: two FNV-1a 64 hashes
/// (different offset bases) formatted as `{8-4-4-4-12}` hex digits.
pub fn guid_of(text: &str) -> String {
    let a = fnv1a64(OFFSET_BASIS, text.as_bytes());
    let b = fnv1a64(0x6c62_272e_07bb_0142, text.as_bytes());
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

/// Formats a Real for XML: the shortest text that reads back to the same
/// double (Rust's `Debug` of f64 is round-trip exact, and is a valid
/// xs:double: `0.246`, `8.0`, `1e-6`).
pub fn real(x: f64) -> String {
    format!("{x:?}")
}

/// A tiny indenting writer of elements with escaped attributes (also
/// used by the PID model's description, [`super::pid`]).
pub struct Xml {
    /// The text so far.
    pub out: String,
    depth: usize,
}

impl Xml {
    /// A document with the XML declaration.
    pub fn document() -> Xml {
        Xml {
            out: String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"),
            depth: 0,
        }
    }

    fn tag(&mut self, name: &str, attributes: &[(&str, String)], close: bool) {
        let _ = write!(self.out, "{:width$}<{name}", "", width = 2 * self.depth);
        for (key, value) in attributes {
            let _ = write!(self.out, " {key}=\"{}\"", escape(value.as_str()));
        }
        self.out.push_str(if close { "/>\n" } else { ">\n" });
        if !close {
            self.depth += 1;
        }
    }

    /// An opening tag.
    pub fn open(&mut self, name: &str, attributes: &[(&str, String)]) {
        self.tag(name, attributes, false);
    }

    /// An empty element.
    pub fn empty(&mut self, name: &str, attributes: &[(&str, String)]) {
        self.tag(name, attributes, true);
    }

    /// The closing tag of the innermost open element.
    pub fn close(&mut self, name: &str) {
        self.depth -= 1;
        let _ = writeln!(self.out, "{:width$}</{name}>", "", width = 2 * self.depth);
    }
}

/// An XML boolean.
pub fn yes(b: bool) -> String {
    b.to_string()
}

/// What the head of a model's description says: the root element's
/// attributes, the interfaces and their capabilities, the default
/// experiment. Both models of the binary write their head with
/// [`write_head`].
pub struct Head<'a> {
    /// `modelName` (and `modelIdentifier` of every interface element).
    pub model_identifier: &'a str,
    /// `guid`.
    pub guid: String,
    /// `description`.
    pub description: &'a str,
    /// Whether the model has a Model-Exchange interface (else
    /// Co-Simulation only).
    pub model_exchange: bool,
    /// `canInterpolateInputs` (Co-Simulation).
    pub can_interpolate_inputs: bool,
    /// `providesDirectionalDerivative` (every interface).
    pub provides_directional_derivative: bool,
    /// The DefaultExperiment: start, stop, communication step.
    pub experiment: (f64, f64, f64),
    /// The DefaultExperiment's tolerance, if the model has one.
    pub tolerance: Option<f64>,
}

/// The head of a model description (FMI 2.0 section 2.2, in the order of
/// `fmi2ModelDescription.xsd`): the open `fmiModelDescription` element,
/// ModelExchange (if any) and CoSimulation, UnitDefinitions of `rows`,
/// LogCategories and DefaultExperiment. The caller writes ModelVariables
/// and ModelStructure and closes the root.
pub fn write_head<A>(
    x: &mut Xml,
    head: &Head<'_>,
    rows: &[Variable<A>],
) -> Result<(), UnknownUnit> {
    x.open(
        "fmiModelDescription",
        &[
            ("fmiVersion", "2.0".into()),
            ("modelName", head.model_identifier.into()),
            ("guid", head.guid.clone()),
            ("description", head.description.into()),
            ("version", env!("CARGO_PKG_VERSION").into()),
            (
                "generationTool",
                format!("trms {}", env!("CARGO_PKG_VERSION")),
            ),
            ("variableNamingConvention", "structured".into()),
            ("numberOfEventIndicators", "0".into()),
        ],
    );
    let state_capabilities = [
        ("canBeInstantiatedOnlyOncePerProcess", yes(false)),
        ("canNotUseMemoryManagementFunctions", yes(true)),
        ("canGetAndSetFMUstate", yes(true)),
        ("canSerializeFMUstate", yes(true)),
        (
            "providesDirectionalDerivative",
            yes(head.provides_directional_derivative),
        ),
    ];
    // One binary for both interfaces (same modelIdentifier); the
    // ModelExchange element comes first (fmi2ModelDescription.xsd).
    if head.model_exchange {
        let mut attributes = vec![
            ("modelIdentifier", head.model_identifier.into()),
            ("needsExecutionTool", yes(false)),
            ("completedIntegratorStepNotNeeded", yes(true)),
        ];
        attributes.extend(state_capabilities.iter().cloned());
        x.empty("ModelExchange", &attributes);
    }
    let mut attributes = vec![
        ("modelIdentifier", head.model_identifier.into()),
        ("needsExecutionTool", yes(false)),
        ("canHandleVariableCommunicationStepSize", yes(true)),
        ("canInterpolateInputs", yes(head.can_interpolate_inputs)),
        ("maxOutputDerivativeOrder", "0".into()),
        ("canRunAsynchronuously", yes(false)),
    ];
    attributes.extend(state_capabilities.iter().cloned());
    x.empty("CoSimulation", &attributes);
    unit_definitions(x, rows)?;
    log_categories(x);
    let (start, stop, step) = head.experiment;
    let mut experiment = vec![("startTime", real(start)), ("stopTime", real(stop))];
    if let Some(tolerance) = head.tolerance {
        experiment.push(("tolerance", real(tolerance)));
    }
    experiment.push(("stepSize", real(step)));
    x.empty("DefaultExperiment", &experiment);
    Ok(())
}

/// The model description for a configuration (start values from it).
///
/// Fails only if a unit of the table cannot be decomposed (a programming
/// error caught by the tests).
pub fn model_description_xml(config: &Config) -> Result<String, DescriptionError> {
    let defaults = Defaults::new(*config);
    let rows = table();
    let mut x = Xml::document();
    let head = Head {
        model_identifier: MODEL_IDENTIFIER,
        guid: guid(),
        description: MODEL_TEXT,
        model_exchange: true,
        can_interpolate_inputs: true,
        provides_directional_derivative: true,
        experiment: DEFAULT_EXPERIMENT,
        tolerance: Some(defaults.tolerance),
    };
    write_head(&mut x, &head, &rows)?;
    x.open("ModelVariables", &[]);
    for v in &rows {
        let derivative_of = match v.access {
            Access::Derivative(k) => Some(index(state_row(&rows, k))),
            _ => None,
        };
        scalar_variable(&mut x, v, v.start(&defaults), derivative_of);
    }
    x.close("ModelVariables");
    model_structure(&mut x, &rows, &config.parameters)?;
    x.close("fmiModelDescription");
    Ok(x.out)
}

/// The LogCategories element: the categories the logger uses (both
/// models log the same ones).
pub fn log_categories(x: &mut Xml) {
    log_categories_with(x, str::to_string);
}

/// The LogCategories element with each description passed through
/// `text` (the FMI 3.0 description names the fmi3 functions).
pub(super) fn log_categories_with(x: &mut Xml, text: impl Fn(&str) -> String) {
    x.open("LogCategories", &[]);
    for c in Category::ALL {
        x.empty(
            "Category",
            &[
                ("name", c.name().into()),
                ("description", text(c.description())),
            ],
        );
    }
    x.close("LogCategories");
}

/// The UnitDefinitions element: every unit of `rows`, with its SI base
/// units and the display units rows declare for it (deg for rad).
pub fn unit_definitions<A>(x: &mut Xml, rows: &[Variable<A>]) -> Result<(), UnknownUnit> {
    let uses: Vec<UnitUse> = rows.iter().map(|v| (v.unit, v.display_unit)).collect();
    unit_definitions_of(x, &uses)
}

/// A unit and the display unit one variable declares with it.
pub(super) type UnitUse = (Option<&'static str>, Option<&'static str>);

/// The UnitDefinitions element of the units in `uses` (the same element in
/// FMI 2.0 and 3.0: `Unit`, `BaseUnit`, `DisplayUnit`, with display =
/// factor * unit in both).
pub(super) fn unit_definitions_of(x: &mut Xml, uses: &[UnitUse]) -> Result<(), UnknownUnit> {
    let units: BTreeSet<&str> = uses.iter().filter_map(|u| u.0).collect();
    x.open("UnitDefinitions", &[]);
    for unit in units {
        let base = base_unit(unit)?;
        let displays: BTreeSet<&str> = uses
            .iter()
            .filter(|u| u.0 == Some(unit))
            .filter_map(|u| u.1)
            .collect();
        if base.is_empty() && displays.is_empty() {
            x.empty("Unit", &[("name", unit.into())]);
            continue;
        }
        x.open("Unit", &[("name", unit.into())]);
        if !base.is_empty() {
            x.empty("BaseUnit", &base);
        }
        for d in displays {
            // Only angles have a display unit (deg).
            x.empty(
                "DisplayUnit",
                &[("name", d.into()), ("factor", real(DEG_PER_RAD))],
            );
        }
        x.close("Unit");
    }
    x.close("UnitDefinitions");
    Ok(())
}

/// One ScalarVariable element: the row's attributes, its type element
/// with unit, display unit, bounds and nominal (Real), `start`, and for a
/// state derivative the ModelVariables index of its state.
pub fn scalar_variable<A>(
    x: &mut Xml,
    v: &Variable<A>,
    start: Option<Value>,
    derivative_of: Option<String>,
) {
    let mut attributes = vec![
        ("name", v.name.clone()),
        ("valueReference", v.value_reference.to_string()),
        ("description", v.description.clone()),
        ("causality", v.causality.name().into()),
        ("variability", v.variability.name().into()),
    ];
    if let Some(initial) = v.initial {
        attributes.push(("initial", initial.name().into()));
    }
    x.open("ScalarVariable", &attributes);
    let mut inner: Vec<(&str, String)> = Vec::new();
    if v.ty == Type::Real {
        if let Some(u) = v.unit {
            inner.push(("unit", u.into()));
        }
        if let Some(d) = v.display_unit {
            inner.push(("displayUnit", d.into()));
        }
        if let Some(m) = v.min {
            inner.push(("min", real(m)));
        }
        if let Some(m) = v.max {
            inner.push(("max", real(m)));
        }
        if let Some(n) = v.nominal {
            inner.push(("nominal", real(n)));
        }
    }
    match start {
        Some(Value::Real(s)) => inner.push(("start", real(s))),
        Some(Value::Boolean(b)) => inner.push(("start", yes(b))),
        Some(Value::String(t)) => inner.push(("start", t.to_string_lossy().into_owned())),
        None => {}
    }
    if let Some(state) = derivative_of {
        inner.push(("derivative", state));
    }
    x.empty(v.ty.name(), &inner);
    x.close("ScalarVariable");
}

/// The 1-based ModelVariables index of a row.
fn index(v: &Variable) -> String {
    (v.value_reference + 1).to_string()
}

/// The row of continuous state `k` (pitch, yaw or a local state).
pub(super) fn state_row(rows: &[Variable], k: usize) -> &Variable {
    // Every state has a row (the table's construction); a missing one is
    // caught by the model-description tests, never reached at run time.
    rows.iter()
        .find(|v| matches!(v.access, Access::State(j) if j == k))
        .expect("every state has a row")
}

/// The knowns one unknown depends on: the rows of the states `j` with
/// `on_state[j]` and of the inputs `k` with `on_input[k]`, in
/// value-reference order (the rows' order).
fn dependency_rows<'a>(
    rows: &'a [Variable],
    on_state: &[bool],
    on_input: &[bool],
) -> Vec<&'a Variable> {
    rows.iter()
        .filter(|v| match v.access {
            Access::State(j) => on_state[j],
            Access::Input(k) => on_input[k],
            _ => false,
        })
        .collect()
}

/// An unknown of the ModelStructure and the knowns it depends on.
pub(super) type Unknown<'a> = (&'a Variable, Vec<&'a Variable>);

/// The content of ModelStructure, the same in FMI 2.0 (section 2.2.8) and
/// 3.0 (section 2.4.8), which differ only in how they name a variable
/// (index or value reference) and in the element names.
pub(super) struct Structure<'a> {
    /// Every output, in value-reference order, with its dependencies.
    pub outputs: Vec<Unknown<'a>>,
    /// Every state derivative, in state order (the order of the
    /// continuous-state vector), with its dependencies.
    pub derivatives: Vec<Unknown<'a>>,
    /// The initial unknowns, in value-reference order, each depending on
    /// every known (no `dependencies` attribute).
    pub initial_unknowns: Vec<&'a Variable>,
}

/// The ModelStructure of `rows` for a plant with `parameters`. Outputs
/// and derivatives depend on the states and inputs the plant's Jacobian
/// sparsity says ([`sparsity`]: the union over the tunable effect
/// switches); the full model's outputs depend on nothing of the
/// description (no direct dependence on an input, and roll and the pivot
/// deflections are states of the full model only): an empty list.
/// The initial unknowns are the outputs, the calculated parameter, the
/// states and the derivatives, on every known: in initialization mode the
/// knowns are the inputs and the exact parameters, and the initial state
/// itself is computed from the parameters (the rest pitch atan2(-G1, G2)
/// from a dozen masses and lengths), a dependency the Jacobian does not
/// describe.
pub(super) fn structure<'a>(
    rows: &'a [Variable],
    parameters: &Parameters,
) -> Result<Structure<'a>, DescriptionError> {
    let s = sparsity(parameters)?;
    let mut outputs = Vec::new();
    for v in rows.iter().filter(|v| v.causality == Causality::Output) {
        let deps = match v.access {
            Access::FullOutput(_) => Vec::new(),
            _ => {
                let k = OUTPUT_NAMES
                    .iter()
                    .position(|n| *n == v.name)
                    .ok_or_else(|| DescriptionError::NoOutput(v.name.clone()))?;
                dependency_rows(rows, &s.c[k], &s.d[k])
            }
        };
        outputs.push((v, deps));
    }
    let mut derivatives = Vec::new();
    for k in 0..STATES {
        let v = rows
            .iter()
            .find(|v| matches!(v.access, Access::Derivative(j) if j == k))
            .ok_or_else(|| DescriptionError::NoOutput(format!("der({})", state_name(k))))?;
        derivatives.push((v, dependency_rows(rows, &s.a[k], &s.b[k])));
    }
    let initial_unknowns = rows
        .iter()
        .filter(|v| {
            (v.causality == Causality::Output
                && matches!(v.initial, Some(Initial::Approx | Initial::Calculated)))
                || v.causality == Causality::CalculatedParameter
                || matches!(v.access, Access::State(_) | Access::Derivative(_))
        })
        .collect();
    Ok(Structure {
        outputs,
        derivatives,
        initial_unknowns,
    })
}

/// A list of variables as one attribute: their names by `name`, joined.
pub(super) fn list(rows: &[&Variable], name: impl Fn(&Variable) -> String) -> String {
    rows.iter().map(|v| name(v)).collect::<Vec<_>>().join(" ")
}

/// ModelStructure (section 2.2.8) of [`structure`], naming variables by
/// their 1-based ModelVariables index.
fn model_structure(
    x: &mut Xml,
    rows: &[Variable],
    parameters: &Parameters,
) -> Result<(), DescriptionError> {
    let s = structure(rows, parameters)?;
    x.open("ModelStructure", &[]);
    for (section, unknowns) in [("Outputs", &s.outputs), ("Derivatives", &s.derivatives)] {
        x.open(section, &[]);
        for (v, deps) in unknowns {
            x.empty(
                "Unknown",
                &[("index", index(v)), ("dependencies", list(deps, index))],
            );
        }
        x.close(section);
    }
    x.open("InitialUnknowns", &[]);
    for v in &s.initial_unknowns {
        x.empty("Unknown", &[("index", index(v))]);
    }
    x.close("InitialUnknowns");
    x.close("ModelStructure");
    Ok(())
}

/// Why the model description cannot be generated (programming errors
/// in the table, caught by the tests).
#[derive(Debug, thiserror::Error)]
pub enum DescriptionError {
    /// A unit that does not decompose into SI base units.
    #[error(transparent)]
    Unit(#[from] UnknownUnit),
    /// The plant refused the parameters (no sparsity).
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// An output or derivative row the plant does not know.
    #[error("no plant output or derivative for the row '{0}'")]
    NoOutput(String),
}
