//! The generated model description: equal to the committed file, valid
//! XML, every variable present with a unique value reference, and the
//! ModelStructure sets that FMI 2.0 section 2.2.8 requires, derived here
//! from the parsed XML's attributes (not from the generator's code).
//!
//! To regenerate the committed file after an interface change:
//! `TRMS_BLESS=1 cargo test --test model_description`.

mod committed;
mod xml;

use std::collections::{BTreeMap, BTreeSet};

use committed::assert_committed;
use xml::{parse, path_is, Element};

use trms::config::Config;
use trms::variables::model_description::{guid, model_description_xml};
use trms::variables::table;

fn generated() -> String {
    model_description_xml(&Config::default()).expect("every unit of the table decomposes")
}

#[test]
fn generated_equals_committed() {
    assert_committed(
        "modelDescription/modelDescription.xml",
        &generated(),
        "TRMS_BLESS=1 cargo test --test model_description",
    );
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
        "ModelExchange",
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
    let me = elements
        .iter()
        .find(|e| path_is(e, &["fmiModelDescription", "ModelExchange"]))
        .unwrap();
    assert_eq!(me.attributes["modelIdentifier"], "TRMS", "one binary");
    for flag in [
        "canGetAndSetFMUstate",
        "canSerializeFMUstate",
        "providesDirectionalDerivative",
        "completedIntegratorStepNotNeeded",
    ] {
        assert_eq!(me.attributes[flag], "true", "ModelExchange {flag}");
    }
    assert_eq!(cs.attributes["providesDirectionalDerivative"], "true");
    assert_eq!(root.attributes["numberOfEventIndicators"], "0");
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
            "output" | "calculatedParameter" | "local" => {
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
    // States: the variables some `derivative` attribute points to.
    let derivative_of = |k: usize| {
        types[k]
            .attributes
            .get("derivative")
            .map(|d| d.parse::<usize>().unwrap())
    };
    let states: BTreeSet<usize> = (0..types.len()).filter_map(derivative_of).collect();
    let derivatives: Vec<usize> = (0..types.len())
        .filter(|&k| derivative_of(k).is_some())
        .map(|k| k + 1)
        .collect();
    let expected_initial = index_of(&|v| {
        let c = v.attributes["causality"].as_str();
        let i = v
            .attributes
            .get("initial")
            .map(String::as_str)
            .unwrap_or("calculated");
        let k: usize = v.attributes["valueReference"].parse::<usize>().unwrap() + 1;
        let continuous = states.contains(&k) || derivatives.contains(&k);
        (c == "output" && i != "exact")
            || c == "calculatedParameter"
            || (continuous && i != "exact")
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
    assert_eq!(
        listed("Derivatives"),
        derivatives,
        "every derivative, in order"
    );
    // The reduced model's 12 and the full model's roll and pivot
    // deflections.
    assert_eq!(expected_outputs.len(), 12 + 4);
    // The structural parameter: a fixed String parameter, start "reduced".
    let model = variables
        .iter()
        .zip(&types)
        .find(|(v, _)| v.attributes["name"] == "model")
        .expect("a variable model");
    assert_eq!(model.1.path[3], "String");
    assert_eq!(model.0.attributes["causality"], "parameter");
    assert_eq!(model.0.attributes["variability"], "fixed");
    assert_eq!(model.1.attributes["start"], "reduced");
    assert_eq!(states.len(), 8);
    // Every state has a positive nominal.
    for &k in &states {
        let n: f64 = types[k - 1].attributes["nominal"].parse().unwrap();
        assert!(n > 0.0);
    }
    // Output and derivative dependencies name inputs and states only.
    let mut inputs = index_of(&|v| v.attributes["causality"] == "input");
    inputs.extend(states.iter().copied());
    for e in elements.iter().filter(|e| {
        path_is(
            e,
            &[
                "fmiModelDescription",
                "ModelStructure",
                "Outputs",
                "Unknown",
            ],
        ) || path_is(
            e,
            &[
                "fmiModelDescription",
                "ModelStructure",
                "Derivatives",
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

/// The dependencies of Outputs and Derivatives are exactly the non-zero
/// partial derivatives found by central differences of the nonlinear
/// plant (its rates and outputs, not its Jacobians), over every effect
/// combination, at three generic points of this test's own.
#[test]
fn dependencies_are_the_non_zeros_of_central_differences() {
    use trms::plant::{Effect, Effects, Inputs, Parameters, Plant, State, OUTPUT_NAMES};
    let text = generated();
    let elements = parse(&text);
    let variables: Vec<&Element> = elements
        .iter()
        .filter(|e| {
            path_is(
                e,
                &["fmiModelDescription", "ModelVariables", "ScalarVariable"],
            )
        })
        .collect();
    let name_of = |index: usize| variables[index - 1].attributes["name"].clone();
    let listed = |section: &str| -> BTreeMap<String, BTreeSet<String>> {
        elements
            .iter()
            .filter(|e| {
                path_is(
                    e,
                    &["fmiModelDescription", "ModelStructure", section, "Unknown"],
                )
            })
            .map(|e| {
                let deps = e.attributes["dependencies"]
                    .split_whitespace()
                    .map(|d| name_of(d.parse().unwrap()))
                    .collect();
                (name_of(e.attributes["index"].parse().unwrap()), deps)
            })
            .collect()
    };
    let state_names = [
        "pitch", "yaw", "p_theta", "p_psi", "h_m", "h_t", "i_m", "i_t",
    ];
    let known_names: Vec<&str> = state_names.iter().copied().chain(["Um", "Ut"]).collect();
    let mut found_der: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut found_out: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for s in state_names {
        found_der.insert(format!("der({s})"), BTreeSet::new());
    }
    for o in OUTPUT_NAMES {
        found_out.insert(o.to_string(), BTreeSet::new());
    }
    // The full model's outputs are identically 0 in the reduced model
    // (no roll, a rigid pivot): no dependency at all.
    for (o, ..) in trms::variables::FULL_OUTPUTS {
        found_out.insert(o.to_string(), BTreeSet::new());
    }
    let points = [
        (
            [0.12, 0.45, -0.031, 0.017, 0.052, -0.0081, 0.8, -0.35],
            [0.9, 1.3],
        ),
        (
            [-0.5, -1.2, 0.007, -0.04, -0.012, 0.0031, -0.2, 0.6],
            [-1.4, -0.7],
        ),
        ([1.1, 0.3, 0.02, 0.002, 0.03, 0.004, 0.1, 0.1], [2.1, 0.2]),
    ];
    for bits in 0..(1u16 << Effect::ALL.len()) {
        let plant = Plant::new(Parameters::default(), Effects::from_bits(bits).unwrap()).unwrap();
        for (x, u) in points {
            let x = State::from(x);
            let eval = |z: &[f64; 10]| {
                let xs = State::from_column_slice(&z[..8]);
                let us = Inputs { um: z[8], ut: z[9] };
                (
                    plant.derivatives(&xs, &us),
                    plant.outputs(&xs, &us).to_array(),
                )
            };
            let mut z = [0.0; 10];
            z[..8].copy_from_slice(x.as_slice());
            z[8] = u[0];
            z[9] = u[1];
            for j in 0..10 {
                let h = 1e-6 * z[j].abs().max(1e-3);
                let (mut a, mut b) = (z, z);
                a[j] += h;
                b[j] -= h;
                let (da, ya) = eval(&a);
                let (db, yb) = eval(&b);
                for i in 0..8 {
                    if da[i] != db[i] {
                        found_der
                            .get_mut(&format!("der({})", state_names[i]))
                            .unwrap()
                            .insert(known_names[j].to_string());
                    }
                }
                for i in 0..OUTPUT_NAMES.len() {
                    if ya[i] != yb[i] {
                        found_out
                            .get_mut(OUTPUT_NAMES[i])
                            .unwrap()
                            .insert(known_names[j].to_string());
                    }
                }
            }
        }
    }
    assert_eq!(listed("Derivatives"), found_der);
    assert_eq!(listed("Outputs"), found_out);
}
