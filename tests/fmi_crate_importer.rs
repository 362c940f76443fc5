//! The Rust `fmi` crate (crates.io, jondo2010/rust-fmi) as a second real
//! importer: it loads TRMS.fmu from the archive, reads the model
//! description with its own schema, instantiates, steps and reads the
//! outputs, which must equal the library's own simulation; FMU states go
//! through its API too.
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
