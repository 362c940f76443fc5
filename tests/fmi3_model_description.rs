//! The FMI 3.0 model description: equal to the committed file, and what
//! the one variable table says, checked by comparing the parsed 3.0 XML
//! with the parsed 2.0 XML variable by variable (names, value references,
//! units, bounds, starts, causality, variability, initial, and the type
//! mapping of FMI 3.0 section 2.4.7: Real -> Float64, Integer -> Int32,
//! Boolean and String unchanged), and the ModelStructure: the same
//! dependencies as FMI 2.0's, translated from ModelVariables indices to
//! value references (section 2.4.8), and the sets the standard requires,
//! derived here from the parsed attributes.
//!
//! To regenerate the committed file after an interface change:
//! `TRMS_BLESS=1 cargo test --test fmi3_model_description`.

mod committed;
mod xml;

use std::collections::{BTreeMap, BTreeSet};

use committed::assert_committed;
use xml::{parse, path_is, Element};

use trms::config::Config;
use trms::variables::model_description::{guid, model_description_xml};
use trms::variables::model_description_fmi3::model_description_fmi3_xml;
use trms::variables::{table, TIME_VALUE_REFERENCE};

fn generated() -> String {
    model_description_fmi3_xml(&Config::default()).expect("every unit of the table decomposes")
}

#[test]
fn generated_equals_committed() {
    assert_committed(
        "modelDescription/modelDescription-fmi3.xml",
        &generated(),
        "TRMS_BLESS=1 cargo test --test fmi3_model_description",
    );
}

const ROOT: &str = "fmiModelDescription";

fn top<'a>(elements: &'a [Element], name: &str) -> &'a Element {
    elements
        .iter()
        .find(|e| path_is(e, &[ROOT, name]))
        .unwrap_or_else(|| panic!("no {name}"))
}

/// The FMI 3.0 variables: (element name, attributes), in document order.
fn variables3(elements: &[Element]) -> Vec<(&str, &Element)> {
    elements
        .iter()
        .filter(|e| e.path.len() == 3 && e.path[1] == "ModelVariables")
        .map(|e| (e.path[2].as_str(), e))
        .collect()
}

/// The FMI 2.0 variables: (ScalarVariable, its type element), in order.
fn variables2(elements: &[Element]) -> Vec<(&Element, &Element)> {
    let vars = elements
        .iter()
        .filter(|e| path_is(e, &[ROOT, "ModelVariables", "ScalarVariable"]));
    let types = elements
        .iter()
        .filter(|e| e.path.len() == 4 && e.path[2] == "ScalarVariable");
    vars.zip(types).collect()
}

#[test]
fn header_and_capabilities_are_fmi3() {
    let elements = parse(&generated());
    let root = &elements[0];
    assert_eq!(root.path, [ROOT]);
    assert_eq!(root.attributes["fmiVersion"], "3.0");
    // The same token as the 2.0 description's guid: one binary checks it.
    assert_eq!(root.attributes["instantiationToken"], guid());
    assert!(!root.attributes.contains_key("guid"), "a 2.0 attribute");
    assert!(!root.attributes.contains_key("numberOfEventIndicators"));
    assert_eq!(root.attributes["variableNamingConvention"], "structured");
    // Top-level order of fmi3ModelDescription.xsd.
    let order: Vec<&str> = elements
        .iter()
        .filter(|e| e.path.len() == 2)
        .map(|e| e.path[1].as_str())
        .collect();
    assert_eq!(
        order,
        [
            "ModelExchange",
            "CoSimulation",
            "UnitDefinitions",
            "LogCategories",
            "DefaultExperiment",
            "ModelVariables",
            "ModelStructure",
        ]
    );
    let me = top(&elements, "ModelExchange");
    let cs = top(&elements, "CoSimulation");
    for (interface, e) in [("ModelExchange", me), ("CoSimulation", cs)] {
        assert_eq!(e.attributes["modelIdentifier"], "TRMS", "one binary");
        for flag in [
            "canGetAndSetFMUState",
            "canSerializeFMUState",
            "providesDirectionalDerivatives",
            "providesAdjointDerivatives",
        ] {
            assert_eq!(e.attributes[flag], "true", "{interface} {flag}");
        }
        assert_eq!(e.attributes["needsExecutionTool"], "false");
        assert_eq!(e.attributes["canBeInstantiatedOnlyOncePerProcess"], "false");
        // FMI 2.0 spellings must not survive.
        for old in [
            "canGetAndSetFMUstate",
            "providesDirectionalDerivative",
            "canNotUseMemoryManagementFunctions",
            "completedIntegratorStepNotNeeded",
            "canInterpolateInputs",
            "canRunAsynchronuously",
        ] {
            assert!(!e.attributes.contains_key(old), "{interface} {old}");
        }
    }
    assert_eq!(me.attributes["needsCompletedIntegratorStep"], "false");
    assert_eq!(
        cs.attributes["canHandleVariableCommunicationStepSize"],
        "true"
    );
    assert_eq!(cs.attributes["hasEventMode"], "false");
    assert_eq!(cs.attributes["mightReturnEarlyFromDoStep"], "false");
    assert_eq!(cs.attributes["providesIntermediateUpdate"], "false");
    // The experiment and log categories of the 2.0 description.
    let elements2 = parse(&model_description_xml(&Config::default()).unwrap());
    assert_eq!(
        top(&elements, "DefaultExperiment").attributes,
        top(&elements2, "DefaultExperiment").attributes
    );
    let categories = |es: &[Element]| -> Vec<String> {
        es.iter()
            .filter(|e| path_is(e, &[ROOT, "LogCategories", "Category"]))
            .map(|e| e.attributes["name"].clone())
            .collect()
    };
    assert_eq!(categories(&elements), categories(&elements2));
    assert!(!generated().contains("fmi2"), "no fmi2 function named");
}

/// The type mapping of FMI 3.0 section 2.4.7 (the 2.0 type -> the 3.0
/// element).
fn fmi3_element(fmi2_type: &str) -> &'static str {
    match fmi2_type {
        "Real" => "Float64",
        "Integer" => "Int32",
        "Boolean" => "Boolean",
        "String" => "String",
        other => panic!("FMI 2.0 type {other}"),
    }
}

#[test]
fn variables_are_the_fmi2_variables_with_fmi3_types() {
    let text3 = generated();
    let text2 = model_description_xml(&Config::default()).unwrap();
    let elements3 = parse(&text3);
    let elements2 = parse(&text2);
    let v3 = variables3(&elements3);
    let v2 = variables2(&elements2);
    // One more in 3.0: the independent variable.
    assert_eq!(v3.len(), v2.len() + 1);
    assert_eq!(v2.len(), table().len());
    let (time_type, time) = v3[0];
    assert_eq!(time_type, "Float64");
    assert_eq!(time.attributes["name"], "time");
    assert_eq!(time.attributes["causality"], "independent");
    assert_eq!(time.attributes["variability"], "continuous");
    assert_eq!(
        time.attributes["valueReference"],
        TIME_VALUE_REFERENCE.to_string()
    );
    assert!(!time.attributes.contains_key("start"));
    assert!(!time.attributes.contains_key("initial"));
    assert_eq!(
        v3.iter()
            .filter(|(_, e)| e.attributes["causality"] == "independent")
            .count(),
        1,
        "exactly one independent variable"
    );
    let vrs: BTreeSet<&str> = v3
        .iter()
        .map(|(_, e)| e.attributes["valueReference"].as_str())
        .collect();
    assert_eq!(vrs.len(), v3.len(), "value references unique");

    // The String start of 3.0 is a <Start value=".."/> child.
    let mut string_starts: BTreeMap<String, String> = BTreeMap::new();
    let mut variable = String::new();
    for e in &elements3 {
        if e.path.len() == 3 && e.path[1] == "ModelVariables" {
            variable = e.attributes["name"].clone();
        } else if path_is(e, &[ROOT, "ModelVariables", "String", "Start"]) {
            string_starts.insert(variable.clone(), e.attributes["value"].clone());
        }
    }
    assert_eq!(string_starts.keys().collect::<Vec<_>>(), ["model"]);

    for ((ty3, e3), (sv, t2)) in v3[1..].iter().zip(&v2) {
        let name = &sv.attributes["name"];
        assert_eq!(&e3.attributes["name"], name, "same order");
        assert_eq!(*ty3, fmi3_element(&t2.path[3]), "{name}: type");
        for key in ["valueReference", "variability", "initial"] {
            assert_eq!(
                e3.attributes.get(key),
                sv.attributes.get(key),
                "{name}: {key}"
            );
        }
        let causality2 = sv.attributes["causality"].as_str();
        let causality3 = e3.attributes["causality"].as_str();
        if name == "model" {
            // FMI 3.0's structural parameter, a fixed parameter in 2.0.
            assert_eq!(
                (causality2, causality3),
                ("parameter", "structuralParameter")
            );
        } else {
            assert_eq!(causality3, causality2, "{name}: causality");
        }
        for key in ["unit", "displayUnit", "min", "max", "nominal"] {
            assert_eq!(
                e3.attributes.get(key),
                t2.attributes.get(key),
                "{name}: {key}"
            );
        }
        if *ty3 == "String" {
            assert_eq!(
                string_starts.get(name.as_str()),
                t2.attributes.get("start"),
                "{name}: start"
            );
            assert!(!e3.attributes.contains_key("start"));
        } else {
            assert_eq!(
                e3.attributes.get("start"),
                t2.attributes.get("start"),
                "{name}: start"
            );
        }
        // derivative: an index (1-based) in 2.0, a value reference in 3.0.
        let d2 = t2.attributes.get("derivative").map(|i| {
            let index: usize = i.parse().unwrap();
            v2[index - 1].0.attributes["valueReference"].clone()
        });
        assert_eq!(e3.attributes.get("derivative"), d2.as_ref(), "{name}");
        if *ty3 != "Float64" {
            assert_ne!(e3.attributes["variability"], "continuous", "{name}");
        }
    }

    // Every unit used is defined, display units under their unit, with
    // the 2.0 description's definitions (plus s, the unit of time).
    let units = |es: &[Element]| -> BTreeMap<String, Vec<BTreeMap<String, String>>> {
        let mut out: BTreeMap<String, Vec<BTreeMap<String, String>>> = BTreeMap::new();
        let mut current = String::new();
        for e in es {
            if path_is(e, &[ROOT, "UnitDefinitions", "Unit"]) {
                current = e.attributes["name"].clone();
                out.insert(current.clone(), Vec::new());
            } else if e.path.len() == 4 && e.path[2] == "Unit" {
                let mut a = e.attributes.clone();
                a.insert("element".into(), e.path[3].clone());
                out.get_mut(&current).unwrap().push(a);
            }
        }
        out
    };
    let mut units3 = units(&elements3);
    let units2 = units(&elements2);
    for (_, e) in &v3 {
        if let Some(u) = e.attributes.get("unit") {
            assert!(units3.contains_key(u), "unit {u} undefined");
        }
        if let Some(d) = e.attributes.get("displayUnit") {
            let u = &e.attributes["unit"];
            assert!(
                units3[u]
                    .iter()
                    .any(|a| a["element"] == "DisplayUnit" && &a["name"] == d),
                "display unit {d} of {u} undefined"
            );
        }
    }
    let s = units3.remove("s").expect("the unit of time");
    assert_eq!(s.len(), 1);
    assert_eq!(s[0]["s"], "1");
    assert_eq!(units3, units2);
}

#[test]
fn model_structure_is_the_fmi2_structure_by_value_reference() {
    let elements3 = parse(&generated());
    let elements2 = parse(&model_description_xml(&Config::default()).unwrap());
    let v2 = variables2(&elements2);
    let v3 = variables3(&elements3);
    // 2.0: a 1-based index -> its value reference.
    let vr_of_index = |i: &str| -> u32 {
        let index: usize = i.parse().unwrap();
        v2[index - 1].0.attributes["valueReference"]
            .parse()
            .unwrap()
    };
    let listed2 = |section: &str| -> Vec<(u32, Option<Vec<u32>>)> {
        elements2
            .iter()
            .filter(|e| path_is(e, &[ROOT, "ModelStructure", section, "Unknown"]))
            .map(|e| {
                (
                    vr_of_index(&e.attributes["index"]),
                    e.attributes
                        .get("dependencies")
                        .map(|d| d.split_whitespace().map(vr_of_index).collect()),
                )
            })
            .collect()
    };
    let listed3 = |element: &str| -> Vec<(u32, Option<Vec<u32>>)> {
        elements3
            .iter()
            .filter(|e| path_is(e, &[ROOT, "ModelStructure", element]))
            .map(|e| {
                (
                    e.attributes["valueReference"].parse().unwrap(),
                    e.attributes
                        .get("dependencies")
                        .map(|d| d.split_whitespace().map(|x| x.parse().unwrap()).collect()),
                )
            })
            .collect()
    };
    let outputs = listed3("Output");
    let derivatives = listed3("ContinuousStateDerivative");
    let initial = listed3("InitialUnknown");
    assert_eq!(outputs, listed2("Outputs"));
    assert_eq!(derivatives, listed2("Derivatives"));
    assert_eq!(initial, listed2("InitialUnknowns"));
    // ModelStructure's element order of the XSD.
    let order: Vec<&str> = elements3
        .iter()
        .filter(|e| e.path.len() == 3 && e.path[1] == "ModelStructure")
        .map(|e| e.path[2].as_str())
        .collect();
    let mut sorted = order.clone();
    let rank = |n: &str| {
        ["Output", "ContinuousStateDerivative", "InitialUnknown"]
            .iter()
            .position(|x| *x == n)
            .unwrap_or_else(|| panic!("unexpected {n}"))
    };
    sorted.sort_by_key(|n| rank(n));
    assert_eq!(order, sorted);

    // The sets of section 2.4.8, from the 3.0 attributes alone.
    let attr = |e: &Element, k: &str| e.attributes.get(k).cloned().unwrap_or_default();
    let vr = |e: &Element| -> u32 { e.attributes["valueReference"].parse().unwrap() };
    let expected_outputs: Vec<u32> = v3
        .iter()
        .filter(|(_, e)| attr(e, "causality") == "output")
        .map(|(_, e)| vr(e))
        .collect();
    assert_eq!(
        outputs.iter().map(|o| o.0).collect::<Vec<_>>(),
        expected_outputs
    );
    assert_eq!(expected_outputs.len(), 12 + 4);
    let state_of: BTreeMap<u32, u32> = v3
        .iter()
        .filter_map(|(_, e)| {
            e.attributes
                .get("derivative")
                .map(|s| (vr(e), s.parse().unwrap()))
        })
        .collect();
    assert_eq!(state_of.len(), 8);
    assert_eq!(
        derivatives.iter().map(|d| d.0).collect::<BTreeSet<_>>(),
        state_of.keys().copied().collect::<BTreeSet<_>>()
    );
    let states: BTreeSet<u32> = state_of.values().copied().collect();
    let expected_initial: BTreeSet<u32> = v3
        .iter()
        .filter(|(_, e)| {
            let c = attr(e, "causality");
            let calculated = matches!(attr(e, "initial").as_str(), "calculated" | "approx");
            (c == "output" && calculated)
                || c == "calculatedParameter"
                || ((states.contains(&vr(e)) || state_of.contains_key(&vr(e))) && calculated)
        })
        .map(|(_, e)| vr(e))
        .collect();
    assert_eq!(
        initial.iter().map(|u| u.0).collect::<BTreeSet<_>>(),
        expected_initial
    );
    assert!(initial.iter().all(|u| u.1.is_none()), "on every known");
    // Dependencies name inputs and continuous states only, sorted.
    let inputs: BTreeSet<u32> = v3
        .iter()
        .filter(|(_, e)| attr(e, "causality") == "input")
        .map(|(_, e)| vr(e))
        .collect();
    for (unknown, deps) in outputs.iter().chain(&derivatives) {
        let deps = deps.as_ref().expect("a dependencies attribute");
        assert!(deps.windows(2).all(|w| w[0] < w[1]), "{unknown}: sorted");
        for d in deps {
            assert!(
                inputs.contains(d) || states.contains(d),
                "{unknown} depends on {d}, no input or state"
            );
        }
    }
}

#[test]
fn time_has_a_value_reference_no_row_has() {
    let rows = table();
    assert!(
        rows.iter()
            .all(|v| v.value_reference < TIME_VALUE_REFERENCE),
        "the table has grown to the value reference of time: move it"
    );
}
