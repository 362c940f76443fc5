//! The Rust `fmi` crate (crates.io, jondo2010/rust-fmi) as a second real
//! importer: it loads TRMS.fmu from the archive, reads the model
//! description with its own schema, instantiates, steps and reads the
//! outputs, which must equal the library's own simulation; FMU states go
//! through its API too. Its FMI 3.0 importer (feature `fmi3`) does the
//! same with TRMS-fmi3.fmu, Co-Simulation and Model Exchange, on a copy
//! of the description without what its schema cannot read (below).
//!
//! What that crate does that an FMU must survive (read in fmi-sys 0.6.0,
//! `src/fmi2/logger.c` and `logger.rs`): its variadic logger passes the
//! FMU's message to `vsnprintf` as a format, so an unescaped `%n` or `%s`
//! in a message would write or read through garbage pointers; and it
//! calls `CStr::from_ptr` on the category and instance name without a
//! NULL check, so a NULL category crashes the host. TRMS.fmu always
//! passes a declared category and doubles `%`, so a message carrying
//! `%s%n` (here: an undeclared log category of that name) arrives intact,
//! and the instance recovers with fmi2Reset.

use std::sync::Mutex;

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common};
use fmi::traits::{FmiImport, FmiStatus};

use trms::config::Config;
use trms::plant::Plant;
use trms::simulation::Simulation;
use trms::variables::model_description::guid;
use trms::variables::{table, DEFAULT_TOLERANCE};

/// The messages the crate hands to the `log` facade.
static MESSAGES: Mutex<Vec<(log::Level, String)>> = Mutex::new(Vec::new());

struct Capture;

impl log::Log for Capture {
    fn enabled(&self, _: &log::Metadata) -> bool {
        true
    }
    fn log(&self, record: &log::Record) {
        if record.module_path() == Some("logger") {
            MESSAGES
                .lock()
                .unwrap()
                .push((record.level(), record.args().to_string()));
        }
    }
    fn flush(&self) {}
}

static CAPTURE: Capture = Capture;

fn fmu() -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("trms-fmi-crate-{}", std::process::id()));
    trms_package::package(&Config::default(), &dir.join("TRMS.fmu")).expect("packaging")
}

#[test]
fn the_fmi_crate_loads_steps_and_matches_the_library() {
    log::set_logger(&CAPTURE).unwrap();
    log::set_max_level(log::LevelFilter::Trace);
    let path = fmu();
    let import: Fmi2Import = fmi::import::from_path(&path).expect("the fmi crate loads TRMS.fmu");

    // The model description, as the crate's schema reads it.
    let md = import.model_description();
    assert_eq!(md.fmi_version, "2.0");
    assert_eq!(md.model_name, "TRMS");
    assert_eq!(md.guid, guid());
    assert_eq!(md.co_simulation.as_ref().unwrap().model_identifier, "TRMS");
    let rows = table();
    let vars: Vec<_> = md.get_model_variables().collect();
    assert_eq!(vars.len(), rows.len());
    for (v, row) in vars.iter().zip(&rows) {
        assert_eq!(
            (v.name.as_str(), v.value_reference),
            (row.name.as_str(), row.value_reference)
        );
    }
    let vr = |name: &str| {
        rows.iter()
            .find(|r| r.name == name)
            .unwrap()
            .value_reference
    };

    // A pitch and yaw step response through the crate...
    let mut cs = import.instantiate_cs("rust-fmi", false, true).unwrap();
    assert_eq!(cs.get_version(), "2.0");
    cs.setup_experiment(Some(DEFAULT_TOLERANCE), 0.0, Some(10.0))
        .unwrap();
    cs.enter_initialization_mode().unwrap();
    cs.exit_initialization_mode().unwrap();
    cs.set_real(&[vr("Um"), vr("Ut")], &[1.2, 0.4]).unwrap();
    // ... and the library's own simulation of the same experiment.
    let plant = Plant::new(Config::default().parameters, Config::default().effects).unwrap();
    let mut sim = Simulation::at_rest(plant, DEFAULT_TOLERANCE).unwrap();
    sim.set_inputs(1.2, 0.4).unwrap();
    let h = 0.01;
    let mut worst = 0.0f64;
    let mut saved = None;
    for n in 0..500 {
        let t = n as f64 * h;
        cs.do_step(t, h, true).unwrap();
        sim.step(h).unwrap();
        let mut y = [0.0; 2];
        cs.get_real(&[vr("pitch"), vr("yaw")], &mut y).unwrap();
        let x = sim.state();
        worst = worst.max((y[0] - x[0]).abs()).max((y[1] - x[1]).abs());
        if n == 249 {
            saved = Some(cs.get_fmu_state().unwrap());
        }
    }
    assert!(worst <= 1e-12, "fmi crate vs library: {worst:e} rad");
    let mut end = [0.0; 2];
    cs.get_real(&[vr("pitch"), vr("yaw")], &mut end).unwrap();
    assert!(
        end[0] - sim.plant().beam().rest_pitch() > 0.1,
        "pitch rose under Um"
    );

    // FMU states through the crate: serialized, deserialized, restored,
    // the same last 250 steps again, to the bit.
    let saved = saved.unwrap();
    let bytes = cs.serialize_fmu_state(&saved).unwrap();
    let restored = cs.deserialize_fmu_state(&bytes).unwrap();
    cs.set_fmu_state(&restored).ok().unwrap();
    for n in 250..500 {
        cs.do_step(n as f64 * h, h, true).unwrap();
    }
    let mut again = [0.0; 2];
    cs.get_real(&[vr("pitch"), vr("yaw")], &mut again).unwrap();
    assert_eq!(again.map(f64::to_bits), end.map(f64::to_bits));

    // A message with printf conversions passes the crate's vsnprintf as
    // text; the call fails, the instance recovers with fmi2Reset.
    let hostile = "%s%s%n%x%%";
    assert!(cs.set_debug_logging(true, &[hostile]).is_err());
    let messages = MESSAGES.lock().unwrap().clone();
    assert!(
        messages
            .iter()
            .any(|(level, m)| *level == log::Level::Error && m.contains(&format!("'{hostile}'"))),
        "{messages:?}"
    );
    assert!(cs.do_step(5.0, h, true).is_err(), "in the error state");
    cs.reset().unwrap();
    cs.setup_experiment(None, 0.0, None).unwrap();
    cs.enter_initialization_mode().unwrap();
    cs.exit_initialization_mode().unwrap();
    cs.do_step(0.0, h, true).unwrap();
    drop(cs);
    std::fs::remove_file(&path).ok();
}

/// The attributes of a `<Float64>` that fmi-schema 0.8.0 does not read
/// (its FmiFloat64 has only start, initial, min, max, derivative and
/// reinit of the XSD's fmi3RealBaseAttributes and fmi3Float64Attributes),
/// though the FMI 3.0 XSD declares them.
const UNREAD_FLOAT64_ATTRIBUTES: [&str; 3] = ["unit", "displayUnit", "nominal"];

/// `line` without the attribute `name="..."`.
fn without_attribute(line: &str, name: &str) -> String {
    let key = format!(" {name}=\"");
    match line.find(&key) {
        Some(at) => {
            let rest = &line[at + key.len()..];
            let end = rest.find('"').expect("a closed attribute value");
            format!("{}{}", &line[..at], &rest[end + 1..])
        }
        None => line.to_string(),
    }
}

/// A copy of the FMU at `out` whose description is the one fmi-schema
/// 0.8.0 reads (it reads strictly and refuses what it does not know):
/// the BaseUnit exponent of the ampere spelt `a` (not the XSD's `A`; the
/// description has no `K`, and no other attribute named `A`), and no
/// [`UNREAD_FLOAT64_ATTRIBUTES`] on the Float64 variables. Every other
/// entry, the binary included, is as it is.
fn with_crate_spelling(fmu: &std::path::Path, out: &std::path::Path) -> std::path::PathBuf {
    use std::io::{Read, Write};
    let mut archive = zip::ZipArchive::new(std::fs::File::open(fmu).unwrap()).unwrap();
    let mut copy = zip::ZipWriter::new(std::fs::File::create(out).unwrap());
    for k in 0..archive.len() {
        let mut entry = archive.by_index(k).unwrap();
        let name = entry.name().to_string();
        let mut data = Vec::new();
        entry.read_to_end(&mut data).unwrap();
        if name == "modelDescription.xml" {
            let xml = String::from_utf8(data).unwrap();
            let mut text = String::new();
            for line in xml.lines() {
                let mut line = line.to_string();
                if line.trim_start().starts_with("<BaseUnit") {
                    line = line.replace(" A=\"", " a=\"");
                } else {
                    assert!(!line.contains(" A=\""), "{line}");
                }
                if line.trim_start().starts_with("<Float64") {
                    for attribute in UNREAD_FLOAT64_ATTRIBUTES {
                        line = without_attribute(&line, attribute);
                    }
                }
                text.push_str(&line);
                text.push('\n');
            }
            data = text.into_bytes();
        }
        copy.start_file(name, zip::write::SimpleFileOptions::default())
            .unwrap();
        copy.write_all(&data).unwrap();
    }
    copy.finish().unwrap();
    out.to_path_buf()
}

/// The crate's FMI 3.0 importer (its feature `fmi3`) with TRMS-fmi3.fmu:
/// the description as its own FMI 3.0 schema reads it (version, token,
/// every variable with its 2.0 value reference, the structural
/// parameter), then a Co-Simulation step response equal to the library's
/// `Simulation` to 1e-12 rad, and a Model Exchange instance whose states
/// and derivatives at the rest state are the plant's.
#[test]
fn the_fmi_crate_loads_and_runs_the_fmi3_fmu() {
    use fmi::fmi3::import::Fmi3Import;
    use fmi::fmi3::schema::Causality;
    use fmi::fmi3::{CoSimulation, Common, Fmi3Model, GetSet, ModelExchange};
    use trms::variables::TIME_VALUE_REFERENCE;

    let dir = tempfile::tempdir().unwrap();
    let path = trms_package::package_fmi3_for(
        &Config::default(),
        None,
        &[],
        &dir.path().join("TRMS-fmi3.fmu"),
    )
    .expect("packaging");
    // fmi-schema 0.8.0 reads FMI 3.0's BaseUnit exponents `A` and `K` as
    // attributes `a` and `k` (its FMI 2.0 reader has them right), and its
    // Float64 variables without unit, displayUnit or nominal; reading
    // strictly, it refuses the standard's attributes: it cannot load an
    // FMI 3.0 FMU with a unit involving amperes, nor one whose Float64
    // variables declare their unit. Seen here, so that a fixed release
    // shows up as this assertion failing; the rest of the test runs on a
    // copy whose description says what the crate reads.
    let refused = fmi::import::from_path::<Fmi3Import>(&path).unwrap_err();
    assert!(
        format!("{refused:?}").contains("UnknownField { name: \"BaseUnit\", field: \"A\" }"),
        "{refused:?}"
    );
    let path = with_crate_spelling(&path, &dir.path().join("TRMS-fmi3-crate.fmu"));
    let import: Fmi3Import =
        fmi::import::from_path(&path).expect("the fmi crate loads TRMS-fmi3.fmu");
    let md = import.model_description();
    assert_eq!(md.fmi_version, "3.0");
    assert_eq!(md.model_name, "TRMS");
    assert_eq!(md.instantiation_token, guid());
    assert_eq!(md.co_simulation.as_ref().unwrap().model_identifier, "TRMS");
    assert_eq!(md.model_exchange.as_ref().unwrap().model_identifier, "TRMS");
    let rows = table();
    let vars: Vec<_> = md.model_variables.iter_abstract().collect();
    assert_eq!(vars.len(), rows.len() + 1, "the rows and time");
    assert_eq!(
        (
            vars[0].name(),
            vars[0].value_reference(),
            vars[0].causality()
        ),
        ("time", TIME_VALUE_REFERENCE, Causality::Independent)
    );
    for (v, row) in vars[1..].iter().zip(&rows) {
        assert_eq!(
            (v.name(), v.value_reference()),
            (row.name.as_str(), row.value_reference)
        );
    }
    let model = vars.iter().find(|v| v.name() == "model").unwrap();
    assert_eq!(model.causality(), Causality::StructuralParameter);
    assert_eq!(md.model_structure.continuous_state_derivatives().count(), 8);
    let vr = |name: &str| {
        rows.iter()
            .find(|r| r.name == name)
            .unwrap()
            .value_reference
    };

    // Co-Simulation: the step response of the FMI 2.0 test above.
    let mut cs = import
        .instantiate_cs("rust-fmi-3", false, true, false, false, &[])
        .expect("fmi3InstantiateCoSimulation");
    assert!(cs.get_version().starts_with("3."), "{}", cs.get_version());
    cs.enter_initialization_mode(Some(DEFAULT_TOLERANCE), 0.0, None)
        .unwrap();
    cs.exit_initialization_mode().unwrap();
    cs.set_float64(&[vr("Um"), vr("Ut")], &[1.2, 0.4]).unwrap();
    let plant = Plant::new(Config::default().parameters, Config::default().effects).unwrap();
    let mut sim = Simulation::at_rest(plant, DEFAULT_TOLERANCE).unwrap();
    sim.set_inputs(1.2, 0.4).unwrap();
    let h = 0.01;
    let mut worst = 0.0f64;
    for n in 0..500 {
        let t = n as f64 * h;
        let (mut event, mut terminate, mut early, mut last) = (true, true, true, f64::NAN);
        cs.do_step(
            t,
            h,
            true,
            &mut event,
            &mut terminate,
            &mut early,
            &mut last,
        )
        .unwrap();
        assert!(
            !event && !terminate && !early,
            "step {n}: no event, no early return"
        );
        sim.step(h).unwrap();
        assert_eq!(last, sim.time(), "lastSuccessfulTime: the end of the step");
        let mut y = [0.0; 2];
        cs.get_float64(&[vr("pitch"), vr("yaw")], &mut y).unwrap();
        let x = sim.state();
        worst = worst.max((y[0] - x[0]).abs()).max((y[1] - x[1]).abs());
    }
    assert!(
        worst <= 1e-12,
        "fmi crate (FMI 3.0) vs library: {worst:e} rad"
    );
    // The independent variable reads as the instance's time, beside a row.
    let mut now = [0.0; 2];
    cs.get_float64(&[TIME_VALUE_REFERENCE, vr("pitch")], &mut now)
        .unwrap();
    assert_eq!(now, [sim.time(), sim.state()[0]]);
    assert!(
        sim.state()[0] - sim.plant().beam().rest_pitch() > 0.1,
        "pitch rose under Um"
    );
    drop(cs);

    // Model Exchange: the states and derivatives at the rest state with
    // the inputs set are the plant's own.
    let mut me = import
        .instantiate_me("rust-fmi-3-me", false, true)
        .expect("fmi3InstantiateModelExchange");
    me.enter_initialization_mode(None, 0.0, None).unwrap();
    me.exit_initialization_mode().unwrap();
    let mut flags = fmi::EventFlags::default();
    me.update_discrete_states(&mut flags).unwrap();
    assert!(!flags.discrete_states_need_update && !flags.terminate_simulation);
    me.enter_continuous_time_mode().unwrap();
    me.set_float64(&[vr("Um"), vr("Ut")], &[1.2, 0.4]).unwrap();
    let mut x = [0.0; 8];
    me.get_continuous_states(&mut x).unwrap();
    let mut dx = [0.0; 8];
    me.get_continuous_state_derivatives(&mut dx).unwrap();
    let plant = Plant::new(Config::default().parameters, Config::default().effects).unwrap();
    let rest = Simulation::at_rest(plant.clone(), DEFAULT_TOLERANCE).unwrap();
    assert_eq!(x, rest.state().as_slice(), "the rest state");
    let expected = plant.derivatives(
        &trms::plant::State::from_column_slice(&x),
        &trms::plant::Inputs { um: 1.2, ut: 0.4 },
    );
    for k in 0..8 {
        assert!(
            (dx[k] - expected[k]).abs() <= 1e-12 * expected[k].abs().max(1.0),
            "der {k}: {} vs {}",
            dx[k],
            expected[k]
        );
    }
    assert!(
        dx.iter().any(|d| d.abs() > 1e-3),
        "the inputs drive the state"
    );
}
