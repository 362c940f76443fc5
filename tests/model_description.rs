//! The generated model description: equal to the committed file, valid
//! XML, every variable present with a unique value reference, and the
//! ModelStructure sets that FMI 2.0 section 2.2.8 requires, derived here
//! from the parsed XML's attributes (not from the generator's code).
//!
//! To regenerate the committed file after an interface change:
//! `TRMS_BLESS=1 cargo test --test model_description`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use quick_xml::events::Event;
use quick_xml::Reader;

use trms::config::Config;
use trms::variables::model_description::{guid, model_description_xml};
use trms::variables::table;

const COMMITTED: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/modelDescription/modelDescription.xml"
);

fn generated() -> String {
    model_description_xml(&Config::default()).expect("every unit of the table decomposes")
}

#[test]
fn generated_equals_committed() {
    let text = generated();
    if std::env::var_os("TRMS_BLESS").is_some() {
        std::fs::create_dir_all(Path::new(COMMITTED).parent().unwrap()).unwrap();
        std::fs::write(COMMITTED, &text).unwrap();
    }
    let committed = std::fs::read_to_string(COMMITTED).unwrap_or_default();
    assert!(
        committed == text,
        "modelDescription/modelDescription.xml differs from the generator: \
         regenerate it with `TRMS_BLESS=1 cargo test --test model_description` and review the diff"
    );
}

/// An element with its attributes, and its parent chain.
#[derive(Debug, Clone)]
struct Element {
    path: Vec<String>,
    attributes: BTreeMap<String, String>,
}

fn element(stack: &[String], e: &quick_xml::events::BytesStart) -> Element {
    let name = String::from_utf8(e.name().as_ref().to_vec()).unwrap();
    let mut attributes = BTreeMap::new();
    for a in e.attributes() {
        let a = a.expect("well-formed attribute");
        let key = String::from_utf8(a.key.as_ref().to_vec()).unwrap();
        let value = a.unescape_value().unwrap().into_owned();
        assert!(
            attributes.insert(key, value).is_none(),
            "duplicate attribute"
        );
    }
    let mut path = stack.to_vec();
    path.push(name);
    Element { path, attributes }
}

fn parse(text: &str) -> Vec<Element> {
    let mut reader = Reader::from_str(text);
    let mut stack: Vec<String> = Vec::new();
    let mut out = Vec::new();
    loop {
        match reader.read_event().expect("well-formed XML") {
            Event::Start(e) => {
                let element = element(&stack, &e);
                stack.push(element.path.last().cloned().unwrap_or_default());
                out.push(element);
            }
            Event::Empty(e) => out.push(element(&stack, &e)),
            Event::End(_) => {
                stack.pop();
            }
            Event::Eof => break,
            _ => {}
        }
    }
    assert!(stack.is_empty(), "unbalanced XML");
    out
}

fn path_is(e: &Element, p: &[&str]) -> bool {
    e.path.len() == p.len() && e.path.iter().zip(p).all(|(a, b)| a == b)
}

#[test]
fn structure_follows_the_standard() {
    let text = generated();
    let elements = parse(&text);
    let root = &elements[0];
    assert_eq!(root.path, ["fmiModelDescription"]);
    assert_eq!(root.attributes["fmiVersion"], "2.0");
    assert_eq!(root.attributes["guid"], guid());
    assert_eq!(root.attributes["variableNamingConvention"], "structured");

    // Top-level order per the XSD.
    let order = [
        "CoSimulation",
        "UnitDefinitions",
        "LogCategories",
        "DefaultExperiment",
        "ModelVariables",
        "ModelStructure",
    ];
    let top: Vec<&str> = elements
        .iter()
        .filter(|e| e.path.len() == 2)
        .map(|e| e.path[1].as_str())
        .collect();
    assert_eq!(top, order);
    let cs = elements
        .iter()
        .find(|e| path_is(e, &["fmiModelDescription", "CoSimulation"]))
        .unwrap();
    assert_eq!(cs.attributes["modelIdentifier"], "TRMS");
    for flag in [
        "canHandleVariableCommunicationStepSize",
        "canGetAndSetFMUstate",
        "canSerializeFMUstate",
        "canInterpolateInputs",
        "canNotUseMemoryManagementFunctions",
    ] {
        assert_eq!(cs.attributes[flag], "true", "{flag}");
    }

    // Variables: one per row, unique names and value references.
    let variables: Vec<&Element> = elements
        .iter()
        .filter(|e| {
            path_is(
                e,
                &["fmiModelDescription", "ModelVariables", "ScalarVariable"],
            )
        })
        .collect();
    let types: Vec<&Element> = elements
        .iter()
        .filter(|e| e.path.len() == 4 && e.path[2] == "ScalarVariable")
        .collect();
    assert_eq!(variables.len(), types.len());
    let rows = table();
    assert_eq!(variables.len(), rows.len());
    let names: BTreeSet<&str> = variables
        .iter()
        .map(|v| v.attributes["name"].as_str())
        .collect();
    let vrs: BTreeSet<&str> = variables
        .iter()
        .map(|v| v.attributes["valueReference"].as_str())
        .collect();
    assert_eq!(names.len(), rows.len(), "names unique");
    assert_eq!(vrs.len(), rows.len(), "value references unique");
    for row in &rows {
        assert!(names.contains(row.name.as_str()), "{} missing", row.name);
    }

    // Units used are defined; display units are defined under their unit.
    let units: BTreeSet<&str> = elements
        .iter()
        .filter(|e| path_is(e, &["fmiModelDescription", "UnitDefinitions", "Unit"]))
        .map(|e| e.attributes["name"].as_str())
        .collect();
    for t in &types {
        if let Some(u) = t.attributes.get("unit") {
            assert!(units.contains(u.as_str()), "unit {u} undefined");
        }
        if t.attributes.contains_key("displayUnit") {
            assert_eq!(t.attributes["unit"], "rad");
        }
    }

    // Start values exactly where section 2.2.7 requires/permits them.
    for (v, t) in variables.iter().zip(&types) {
        let causality = v.attributes["causality"].as_str();
        let initial = v.attributes.get("initial").map(String::as_str);
        let has_start = t.attributes.contains_key("start");
        let name = &v.attributes["name"];
        match causality {
            "input" => assert!(has_start && initial.is_none(), "{name}"),
            "parameter" => assert!(has_start && initial == Some("exact"), "{name}"),
            "output" | "calculatedParameter" => {
                assert!(!has_start && initial == Some("calculated"), "{name}")
            }
            other => panic!("unexpected causality {other}"),
        }
        if t.path[3] != "Real" {
            assert_ne!(v.attributes["variability"], "continuous", "{name}");
        }
    }

    // ModelStructure: Outputs = every output; InitialUnknowns = outputs
    // with initial approx/calculated plus calculatedParameters; sorted.
    let index_of = |pred: &dyn Fn(&Element) -> bool| -> Vec<usize> {
        variables
            .iter()
            .enumerate()
            .filter(|(_, v)| pred(v))
            .map(|(k, _)| k + 1)
            .collect()
    };
    let expected_outputs = index_of(&|v| v.attributes["causality"] == "output");
    let expected_initial = index_of(&|v| {
        let c = v.attributes["causality"].as_str();
        let i = v
            .attributes
            .get("initial")
            .map(String::as_str)
            .unwrap_or("calculated");
        (c == "output" && i != "exact") || c == "calculatedParameter"
    });
    let listed = |section: &str| -> Vec<usize> {
        elements
            .iter()
            .filter(|e| {
                path_is(
                    e,
                    &["fmiModelDescription", "ModelStructure", section, "Unknown"],
                )
            })
            .map(|e| e.attributes["index"].parse().unwrap())
            .collect()
    };
    assert_eq!(listed("Outputs"), expected_outputs);
    assert_eq!(listed("InitialUnknowns"), expected_initial);
    assert_eq!(expected_outputs.len(), 12);
    // Output dependencies name inputs only.
    let inputs = index_of(&|v| v.attributes["causality"] == "input");
    for e in elements.iter().filter(|e| {
        path_is(
            e,
            &[
                "fmiModelDescription",
                "ModelStructure",
                "Outputs",
                "Unknown",
            ],
        )
    }) {
        for d in e.attributes["dependencies"].split_whitespace() {
            assert!(
                inputs.contains(&d.parse().unwrap()),
                "dependency {d} is no input"
            );
        }
    }
}
