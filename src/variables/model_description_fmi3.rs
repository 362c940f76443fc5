//! The FMI 3.0 `modelDescription.xml` (FMI 3.0 section 2.4), written from
//! the same variable table as the FMI 2.0 description
//! ([`super::model_description`]), so the two descriptions and the binary
//! cannot disagree: the same names, value references, units, start values,
//! causalities and dependencies.
//!
//! What FMI 3.0 changes, and what this writer does about it:
//! - the root carries `instantiationToken` (FMI 2.0's `guid`): the same
//!   token, [`guid`], since one binary serves both archives;
//! - the types are the sized ones of section 2.4.7: `Real` becomes
//!   `Float64`, `Integer` `Int32`, `Boolean` and `String` keep their names
//!   ([`fmi3_type`]); a String's start is a `<Start value=".."/>` child;
//! - `model` is a `structuralParameter` (FMI 2.0 had no such causality);
//! - exactly one variable is `independent`: `time`, at
//!   [`TIME_VALUE_REFERENCE`] (FMI 2.0 left it implicit);
//! - a state derivative's `derivative` attribute and the ModelStructure's
//!   `dependencies` name value references, not ModelVariables indices
//!   (section 2.4.8), and ModelStructure lists `Output`,
//!   `ContinuousStateDerivative` and `InitialUnknown` elements directly;
//! - the capability flags are FMI 3.0's (`canGetAndSetFMUState`,
//!   `providesDirectionalDerivatives`, `providesAdjointDerivatives`,
//!   `needsCompletedIntegratorStep`, `hasEventMode`, ...).
//!
//! Element order follows `fmi3ModelDescription.xsd` (ModelExchange,
//! CoSimulation, UnitDefinitions, LogCategories, DefaultExperiment,
//! ModelVariables, ModelStructure); the text is deterministic, so the
//! committed file is compared byte for byte.

use super::model_description::{
    guid, list, log_categories_with, real, state_row, structure, unit_definitions_of, yes,
    DescriptionError, UnitUse, Xml, DEFAULT_EXPERIMENT, MODEL_IDENTIFIER, MODEL_TEXT,
};
use super::{table, Access, Defaults, Type, Value, Variable, MODEL_CHOICE, TIME_VALUE_REFERENCE};
use crate::config::Config;

/// The `fmiVersion` attribute.
pub const FMI_VERSION: &str = "3.0";

/// The name of the independent variable.
pub const TIME_NAME: &str = "time";

/// The FMI 3.0 element of a table type (section 2.4.7): the 64-bit float
/// for Real, the 32-bit integer FMI 2.0's fmi2Integer is.
pub fn fmi3_type(ty: Type) -> &'static str {
    match ty {
        Type::Real => "Float64",
        Type::Integer => "Int32",
        Type::Boolean => "Boolean",
        Type::String => "String",
    }
}

/// The FMI 3.0 causality of a row: `model` is the one structural
/// parameter; every other row keeps its FMI 2.0 causality.
pub fn fmi3_causality(v: &Variable) -> &'static str {
    if v.is_structural() {
        "structuralParameter"
    } else {
        v.causality.name()
    }
}

/// A row's description as the FMI 3.0 FMU behaves: the functions named
/// are fmi3's (the tolerance comes with fmi3EnterInitializationMode), and
/// `model` says when a structural parameter may be set.
pub fn fmi3_description(v: &Variable) -> String {
    if let Access::Model = v.access {
        return format!(
            "{MODEL_CHOICE}. A structural parameter: set it after instantiation, directly or in Configuration Mode (between fmi3EnterConfigurationMode and fmi3ExitConfigurationMode), before fmi3EnterInitializationMode"
        );
    }
    fmi3_text(&v.description)
}

/// A text written for the fmi2 functions, with the fmi3 ones named.
fn fmi3_text(text: &str) -> String {
    text.replace("fmi2SetupExperiment", "fmi3EnterInitializationMode")
        .replace("fmi2", "fmi3")
}

/// The FMI 3.0 model description for a configuration (start values from
/// it), as `TRMS-fmi3.fmu` ships it.
///
/// Fails only if a unit of the table cannot be decomposed or the plant
/// refuses the configuration's parameters (the sparsity needs a plant).
pub fn model_description_fmi3_xml(config: &Config) -> Result<String, DescriptionError> {
    let defaults = Defaults::new(*config);
    let rows = table();
    let mut x = Xml::document();
    x.open(
        "fmiModelDescription",
        &[
            ("fmiVersion", FMI_VERSION.into()),
            ("modelName", MODEL_IDENTIFIER.into()),
            ("instantiationToken", guid()),
            ("description", MODEL_TEXT.into()),
            ("version", env!("CARGO_PKG_VERSION").into()),
            (
                "generationTool",
                format!("trms {}", env!("CARGO_PKG_VERSION")),
            ),
            ("variableNamingConvention", "structured".into()),
        ],
    );
    // The capabilities both interfaces share (fmi3InterfaceType).
    let common = [
        ("modelIdentifier", MODEL_IDENTIFIER.into()),
        ("needsExecutionTool", yes(false)),
        ("canBeInstantiatedOnlyOncePerProcess", yes(false)),
        ("canGetAndSetFMUState", yes(true)),
        ("canSerializeFMUState", yes(true)),
        ("providesDirectionalDerivatives", yes(true)),
        ("providesAdjointDerivatives", yes(true)),
        ("providesPerElementDependencies", yes(false)),
    ];
    let mut me = common.to_vec();
    me.extend([
        ("needsCompletedIntegratorStep", yes(false)),
        ("providesEvaluateDiscreteStates", yes(false)),
    ]);
    x.empty("ModelExchange", &me);
    let mut cs = common.to_vec();
    cs.extend([
        ("canHandleVariableCommunicationStepSize", yes(true)),
        ("maxOutputDerivativeOrder", "0".into()),
        ("providesIntermediateUpdate", yes(false)),
        ("mightReturnEarlyFromDoStep", yes(false)),
        ("canReturnEarlyAfterIntermediateUpdate", yes(false)),
        ("hasEventMode", yes(false)),
        ("providesEvaluateDiscreteStates", yes(false)),
    ]);
    x.empty("CoSimulation", &cs);
    let mut uses: Vec<UnitUse> = vec![(Some("s"), None)];
    uses.extend(rows.iter().map(|v| (v.unit, v.display_unit)));
    unit_definitions_of(&mut x, &uses)?;
    log_categories_with(&mut x, fmi3_text);
    let (start, stop, step) = DEFAULT_EXPERIMENT;
    x.empty(
        "DefaultExperiment",
        &[
            ("startTime", real(start)),
            ("stopTime", real(stop)),
            ("tolerance", real(defaults.tolerance)),
            ("stepSize", real(step)),
        ],
    );
    x.open("ModelVariables", &[]);
    // The independent variable first, as the standard's examples do; it
    // has neither start nor initial (section 2.4.7).
    x.empty(
        "Float64",
        &[
            ("name", TIME_NAME.into()),
            ("valueReference", TIME_VALUE_REFERENCE.to_string()),
            ("description", "Simulation time".into()),
            ("causality", "independent".into()),
            ("variability", "continuous".into()),
            ("unit", "s".into()),
        ],
    );
    for v in &rows {
        let derivative_of = match v.access {
            Access::Derivative(k) => Some(state_row(&rows, k).value_reference),
            _ => None,
        };
        variable(&mut x, v, v.start(&defaults), derivative_of);
    }
    x.close("ModelVariables");
    model_structure(&mut x, &rows, config)?;
    x.close("fmiModelDescription");
    Ok(x.out)
}

/// One variable element: the row's attributes, unit, display unit,
/// bounds and nominal (Float64), `start` (an attribute, or for a String a
/// `<Start>` child), and for a state derivative the value reference of
/// its state.
fn variable(x: &mut Xml, v: &Variable, start: Option<Value>, derivative_of: Option<u32>) {
    let mut attributes = vec![
        ("name", v.name.clone()),
        ("valueReference", v.value_reference.to_string()),
        ("description", fmi3_description(v)),
        ("causality", fmi3_causality(v).into()),
        ("variability", v.variability.name().into()),
    ];
    if let Some(initial) = v.initial {
        attributes.push(("initial", initial.name().into()));
    }
    if v.ty == Type::Real {
        if let Some(u) = v.unit {
            attributes.push(("unit", u.into()));
        }
        if let Some(d) = v.display_unit {
            attributes.push(("displayUnit", d.into()));
        }
        if let Some(m) = v.min {
            attributes.push(("min", real(m)));
        }
        if let Some(m) = v.max {
            attributes.push(("max", real(m)));
        }
        if let Some(n) = v.nominal {
            attributes.push(("nominal", real(n)));
        }
    }
    if let Some(state) = derivative_of {
        attributes.push(("derivative", state.to_string()));
    }
    let element = fmi3_type(v.ty);
    match start {
        Some(Value::String(text)) => {
            x.open(element, &attributes);
            x.empty("Start", &[("value", text.to_string_lossy().into_owned())]);
            x.close(element);
        }
        other => {
            match other {
                Some(Value::Real(s)) => attributes.push(("start", real(s))),
                Some(Value::Boolean(b)) => attributes.push(("start", yes(b))),
                Some(Value::String(_)) | None => {}
            }
            x.empty(element, &attributes);
        }
    }
}

/// A variable's value reference, as FMI 3.0 names variables.
fn vr(v: &Variable) -> String {
    v.value_reference.to_string()
}

/// ModelStructure (section 2.4.8) of the FMI 2.0 description's content
/// ([`structure`]), naming variables by value reference: every `Output`,
/// every `ContinuousStateDerivative` in state order (the order of
/// fmi3GetContinuousStates), every `InitialUnknown`.
fn model_structure(
    x: &mut Xml,
    rows: &[Variable],
    config: &Config,
) -> Result<(), DescriptionError> {
    let s = structure(rows, &config.parameters)?;
    x.open("ModelStructure", &[]);
    for (element, unknowns) in [
        ("Output", &s.outputs),
        ("ContinuousStateDerivative", &s.derivatives),
    ] {
        for (v, deps) in unknowns {
            x.empty(
                element,
                &[("valueReference", vr(v)), ("dependencies", list(deps, vr))],
            );
        }
    }
    for v in &s.initial_unknowns {
        x.empty("InitialUnknown", &[("valueReference", vr(v))]);
    }
    x.close("ModelStructure");
    Ok(())
}
