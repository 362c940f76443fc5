//! Scenario tests of `trms diagnose`: measured records made by
//! simulating a "true rig" with an effect switched on that the handed
//! configuration lacks, its parameters a few percent off, with sensor
//! noise (2e-3 rad) and encoder quantization (4096 counts per turn), under
//! steps and a pseudo-random sequence on both motors. The hidden effect is
//! never passed to the tool. Run with `cargo test --release --test diagnose`.
//! Every "perturbed" rig also has the four re-estimated parameters off (rotor
//! spin inertias, Ram, Cdm: see `synthetic::PERTURBATION`). Each test
//! prints its time per record.
//!
//! `./test.sh` runs the thirteen quickest scenarios (each 1-10 s with
//! the machine loaded by other builds; under a minute together): no
//! effect to add, a mis-set parameter, the four parameter offsets, the
//! armature inductance, pitch damping, pitch Coulomb friction, the
//! reaction torque, rotor drag, thrust asymmetry, the interface
//! nonlinearity, the closed-loop and the 50 Hz records, and the dynamic
//! outside the library; and the leave-one-record-out cross-validation's
//! test (under a second). The other six (the cable stiffness alone and with
//! the reaction torque, two and three effects, yaw damping, yaw Coulomb
//! friction: 6-25 s each, loaded) are `#[ignore]`d: run every scenario
//! with `cargo test --release --test diagnose -- --include-ignored`.

use trms::config::Config;
use trms::plant::Effect;
use trms_tools::diagnose::accept::{self, CrossValidation, Folding};
use trms_tools::diagnose::fit::{fit, FitSpec};
use trms_tools::diagnose::prior::Priors;
use trms_tools::diagnose::synthetic::WORKED_EXAMPLE_SEED;
use trms_tools::diagnose::synthetic::{
    given_without, measure, measure_with, noise_rms, offset, true_rig, worked_example, Measurement,
    Outside,
};
use trms_tools::diagnose::{diagnose, Diagnosis, Options, Record};

/// Record length, s, at 100 Hz.
const DURATION: f64 = 40.0;

/// Diagnoses `record` against `given` and prints the time, the effects
/// added, the RMSE, and how far each informed parameter's estimate is
/// from `truth` (relative to the given value, and in posterior standard
/// uncertainties).
fn run(given: &Config, truth: &Config, record: &Record) -> Diagnosis {
    let started = std::time::Instant::now();
    let d = diagnose(record, given, &Options::default(), &|line| {
        eprintln!("{line}")
    })
    .unwrap();
    eprintln!(
        "diagnosis in {:.1} s: added {:?}; RMSE before {:.2e}/{:.2e}, after {:.2e}/{:.2e}",
        started.elapsed().as_secs_f64(),
        d.added.iter().map(|e| e.id()).collect::<Vec<_>>(),
        d.before[0].rmse,
        d.before[1].rmse,
        d.after[0].rmse,
        d.after[1].rmse
    );
    let mut worst = (0.0f64, "");
    let mut informed = Vec::new();
    for p in &d.parameters {
        let t = truth.parameters.get(p.name).unwrap();
        let z = (p.value - t) / p.std;
        if z.abs() > worst.0 {
            worst = (z.abs(), p.name);
        }
        if p.informed {
            informed.push(format!(
                "{} {:+.1} % (truth {:+.1} %, {:+.1} sd)",
                p.name,
                100.0 * (p.value / p.given - 1.0),
                100.0 * (t / p.given - 1.0),
                z
            ));
        }
    }
    eprintln!("informed estimates vs given: {}", informed.join(", "));
    eprintln!(
        "largest |estimate - truth| / posterior sd over all {} uncertain parameters: {:.1} ({})",
        d.parameters.len(),
        worst.0,
        worst.1
    );
    d
}

/// The hidden effect is named first, and it is the only effect added (the
/// tool invents no second one to soak up a remainder); the RMSE falls to
/// near the noise (1.3 times its RMS), by at least 5x on a channel where
/// it was large.
fn assert_finds(hidden: Effect, seed: u64) {
    let given = given_without(&[hidden]);
    let truth = true_rig(&given, &[hidden], true);
    let record = measure(&truth, DURATION, seed);
    let d = run(&given, &truth, &record);
    assert_eq!(d.added.first(), Some(&hidden), "first named");
    assert_eq!(d.added, [hidden], "exactly the hidden effect added");
    for c in 0..2 {
        let (b, a) = (d.before[c].rmse, d.after[c].rmse);
        assert!(
            a < 1.3 * noise_rms(),
            "{hidden:?} channel {c}: RMSE after {a:.3e}"
        );
        if b > 10.0 * noise_rms() {
            assert!(b / a >= 5.0, "{hidden:?} channel {c}: shrink {:.1}", b / a);
        }
    }
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "minutes without optimizations: run cargo test --release --test diagnose"
)]
fn finds_hidden_reaction_torque() {
    assert_finds(Effect::ReactionTorque, 11);
}

#[test]
#[ignore = "long (tens of seconds in release): run cargo test --release --test diagnose -- --include-ignored"]
fn finds_hidden_cable_stiffness() {
    assert_finds(Effect::CableStiffness, 12);
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "minutes without optimizations: run cargo test --release --test diagnose"
)]
fn finds_hidden_pitch_damping() {
    assert_finds(Effect::PitchDamping, 13);
}

#[test]
#[ignore = "long (tens of seconds in release): run cargo test --release --test diagnose -- --include-ignored"]
fn finds_hidden_yaw_damping() {
    assert_finds(Effect::YawDamping, 14);
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "minutes without optimizations: run cargo test --release --test diagnose"
)]
fn finds_hidden_rotor_drag() {
    assert_finds(Effect::RotorDrag, 15);
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "minutes without optimizations: run cargo test --release --test diagnose"
)]
fn finds_hidden_thrust_asymmetry() {
    assert_finds(Effect::ThrustAsymmetry, 16);
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "minutes without optimizations: run cargo test --release --test diagnose"
)]
fn finds_hidden_interface_nonlinearity() {
    assert_finds(Effect::InterfaceNonlinearity, 17);
}

#[test]
#[ignore = "long (tens of seconds in release): run cargo test --release --test diagnose -- --include-ignored"]
fn finds_hidden_yaw_coulomb_friction() {
    assert_finds(Effect::YawCoulombFriction, 18);
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "minutes without optimizations: run cargo test --release --test diagnose"
)]
fn finds_hidden_pitch_coulomb_friction() {
    assert_finds(Effect::PitchCoulombFriction, 19);
}

#[test]
#[ignore = "long (tens of seconds in release): run cargo test --release --test diagnose -- --include-ignored"]
fn finds_two_hidden_effects() {
    assert_finds_all(&[Effect::CableStiffness, Effect::PitchDamping], 20);
}

/// The calibrated model's residual is at the sensor noise on both channels.
fn assert_at_noise(d: &Diagnosis) {
    for c in 0..2 {
        assert!(d.after[c].rmse < 1.3 * noise_rms(), "channel {c}");
    }
}

/// With the `hidden` effects absent from the given model, exactly those
/// are added (in any order), and the residual falls to the noise.
fn assert_finds_all(hidden: &[Effect], seed: u64) {
    let given = given_without(hidden);
    let truth = true_rig(&given, hidden, true);
    let record = measure(&truth, DURATION, seed);
    let d = run(&given, &truth, &record);
    let mut added = d.added.clone();
    added.sort_by_key(|e| e.id());
    let mut expected = hidden.to_vec();
    expected.sort_by_key(|e| e.id());
    assert_eq!(added, expected);
    assert_at_noise(&d);
}

/// Two hidden effects that both act on yaw: the cable's polynomial can
/// take up part of the missing reaction torque when it is added first;
/// the reaction torque must still be found, and nothing else added.
#[test]
#[ignore = "long (tens of seconds in release): run cargo test --release --test diagnose -- --include-ignored"]
fn finds_hidden_reaction_torque_and_cable_stiffness() {
    assert_finds_all(&[Effect::ReactionTorque, Effect::CableStiffness], 24);
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "minutes without optimizations: run cargo test --release --test diagnose"
)]
fn adds_nothing_to_a_record_of_the_model_itself() {
    let given = Config::default();
    let truth = true_rig(&given, &[], false);
    let record = measure(&truth, DURATION, 21);
    let d = run(&given, &truth, &record);
    assert!(d.added.is_empty(), "invented {:?}", d.added);
    assert!(d.unexplained.is_empty(), "{:?}", d.unexplained);
    // The stop round either found the model at the noise floor, or fitted
    // every missing effect and found none significant.
    let last = d.iterations.last().unwrap();
    assert!(last.winner.is_none() && (last.base_at_noise || !last.candidates.is_empty()));
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "minutes without optimizations: run cargo test --release --test diagnose"
)]
fn re_estimates_a_mis_set_parameter_instead_of_adding_an_effect() {
    let given = Config::default();
    let truth = true_rig(&given, &[], true);
    let record = measure(&truth, DURATION, 22);
    let d = run(&given, &truth, &record);
    assert!(d.added.is_empty(), "invented {:?}", d.added);
    // Cmtp is 4 % off: reported as re-estimated. Ram and Kam, also
    // uncertain, trade with it along one direction the angles see, so
    // the truth is asserted within the posterior uncertainties, for every
    // parameter, not within a fixed 1 %.
    assert!(
        d.reestimated.iter().any(|(e, _)| e.name == "Cmtp"),
        "{:?}",
        d.reestimated
    );
    assert_recovered(&d, &truth);
    assert_at_noise(&d);
}

#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "minutes without optimizations: run cargo test --release --test diagnose"
)]
fn does_not_invent_the_armature_inductance() {
    let hidden = [Effect::ArmatureInductance];
    let given = given_without(&hidden);
    let truth = true_rig(&given, &hidden, true);
    let record = measure(&truth, DURATION, 23);
    let d = run(&given, &truth, &record);
    assert!(d.added.is_empty(), "invented {:?}", d.added);
    let c = d.iterations[0]
        .candidates
        .iter()
        .find(|c| c.effect == Effect::ArmatureInductance)
        .unwrap();
    assert!(
        c.identifiability.starts_with("not identifiable"),
        "{}",
        c.identifiability
    );
}

/// Every uncertain parameter's posterior covers the truth: within 3
/// posterior standard uncertainties.
fn assert_recovered(d: &Diagnosis, truth: &Config) {
    for p in &d.parameters {
        let t = truth.parameters.get(p.name).unwrap();
        assert!(
            (p.value - t).abs() <= 3.0 * p.std,
            "{}: estimate {:.4e} +- {:.1e}, truth {t:.4e} (given {:.4e}, informed {})",
            p.name,
            p.value,
            p.std,
            p.given,
            p.informed
        );
    }
}

/// Nothing hidden; the four parameters the tool did not fit before
/// the four re-estimated parameters are 3-4 % off: nothing added, every parameter's posterior
/// covers the truth, the residual at the noise floor.
#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "minutes without optimizations: run cargo test --release --test diagnose"
)]
fn recovers_offsets_of_the_parameters_not_fitted_before() {
    let given = Config::default();
    let mut truth = given;
    offset(
        &mut truth,
        &[
            ("Jmrz", 0.04),
            ("Jtry", -0.035),
            ("Ram", 0.035),
            ("Cdm", -0.04),
        ],
    );
    let record = measure(&truth, DURATION, 25);
    let d = run(&given, &truth, &record);
    assert!(d.added.is_empty(), "invented {:?}", d.added);
    assert!(d.unexplained.is_empty(), "{:?}", d.unexplained);
    assert_recovered(&d, &truth);
    assert_at_noise(&d);
    // The report says which parameters the record informed: some are
    // (the thrust gain at least), and the inductances are not.
    assert!(d.parameters.iter().any(|p| p.informed));
    assert!(d.parameters.iter().any(|p| p.name == "Lam" && !p.informed));
}

/// Three effects hidden at once, with the parameter offsets.
#[test]
#[ignore = "long (tens of seconds in release): run cargo test --release --test diagnose -- --include-ignored"]
fn finds_three_hidden_effects() {
    assert_finds_all(
        &[
            Effect::CableStiffness,
            Effect::PitchDamping,
            Effect::RotorDrag,
        ],
        26,
    );
}

/// A closed-loop record (PIDs on the noisy angles) with the pitch damping
/// hidden: the commands depend on the past noise, the diagnosis replays
/// them as recorded.
#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "minutes without optimizations: run cargo test --release --test diagnose"
)]
fn finds_an_effect_in_a_closed_loop_record() {
    let hidden = [Effect::PitchDamping];
    let given = given_without(&hidden);
    let m = Measurement {
        closed_loop: true,
        ..Measurement::open_loop(DURATION, 27)
    };
    let truth = true_rig(&given, &hidden, true);
    let record = measure_with(&truth, &m);
    let d = run(&given, &truth, &record);
    assert_eq!(d.added, hidden);
    assert_at_noise(&d);
}

/// A 50 Hz record with the reaction torque hidden.
#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "minutes without optimizations: run cargo test --release --test diagnose"
)]
fn finds_an_effect_at_50_hz() {
    let hidden = [Effect::ReactionTorque];
    let given = given_without(&hidden);
    let m = Measurement {
        rate: 50.0,
        ..Measurement::open_loop(DURATION, 28)
    };
    let truth = true_rig(&given, &hidden, true);
    let record = measure_with(&truth, &m);
    let d = run(&given, &truth, &record);
    assert_eq!(d.added, hidden);
    assert_at_noise(&d);
}

/// The true rig has a 3 Hz mode on the measured pitch that no effect of
/// the library describes (a flexible mount, `synthetic::Outside`): no
/// effect is named, the pitch residual is reported unexplained, and its
/// clues name the spectral peak at 3 Hz.
#[test]
#[cfg_attr(
    debug_assertions,
    ignore = "minutes without optimizations: run cargo test --release --test diagnose"
)]
fn names_no_effect_for_a_dynamic_outside_the_library() {
    let given = Config::default();
    let m = Measurement {
        outside: Some(Outside::Resonance {
            hz: 3.0,
            zeta: 0.02,
            gain: 0.02,
        }),
        ..Measurement::open_loop(DURATION, 29)
    };
    let truth = true_rig(&given, &[], true);
    let record = measure_with(&truth, &m);
    let d = run(&given, &truth, &record);
    assert!(d.added.is_empty(), "named {:?}", d.added);
    assert!(
        d.unexplained.iter().any(|u| u.starts_with("pitch")),
        "{:?}",
        d.unexplained
    );
    let pitch = d.clues.iter().find(|c| c.channel == "pitch").unwrap();
    assert!(
        (pitch.spectral_peak.0 - 3.0).abs() < 0.2,
        "{:?}",
        pitch.spectral_peak
    );
    assert!(
        pitch.hints.iter().any(|h| h.contains("resonance")),
        "{:?}",
        pitch.hints
    );
}

/// Writes the worked example of the README (run by hand:
/// `cargo test --release --test diagnose -- --ignored write_worked_example`):
/// a 60 s record of a rig with the reaction torque and the pitch damping that the
/// given configuration (`given.toml`) lacks, and a 100 s record of the same
/// rig for the benchmark (not committed, in the system's temp directory).
#[test]
#[ignore]
fn write_worked_example() {
    let (_, truth, hidden) = worked_example();
    let dir =
        std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("examples/diagnose");
    std::fs::create_dir_all(&dir).unwrap();
    let mut toml = String::from("# The model as it stands: docs/model.md defaults without the reaction torque and the pitch damping.\n[effects]\n");
    for e in hidden {
        toml.push_str(&format!("{} = false\n", e.id()));
    }
    std::fs::write(dir.join("given.toml"), toml).unwrap();
    for (duration, path) in [
        (60.0, dir.join("measured.csv")),
        (100.0, std::env::temp_dir().join("trms_measured_100s.csv")),
    ] {
        let r = measure(&truth, duration, WORKED_EXAMPLE_SEED);
        let mut text = String::from("time,Um,Ut,pitch,yaw\n");
        for k in 0..r.len() {
            text.push_str(&format!(
                "{:.2},{:.4},{:.4},{:.6},{:.6}\n",
                r.time[k], r.um[k], r.ut[k], r.pitch[k], r.yaw[k]
            ));
        }
        std::fs::write(&path, text).unwrap();
        eprintln!("wrote {}", path.display());
    }
}

/// The two cross-validations of `candidate` (the given model with the
/// pitch damping on, its `r_theta` fitted) against `given` on the records
/// `a` (20 s) and `b` (10 s) joined: over three blocks of the joined rows,
/// and leaving each record out.
fn cross_validations(given: &Config, a: Record, b: Record) -> [CrossValidation; 2] {
    let joined = Record::join(vec![a.named("a.csv"), b.named("b.csv")]).unwrap();
    let priors = Priors {
        given: *given,
        uncertainty: Options::default().uncertainty,
        added: Vec::new(),
    };
    let first = joined.first_angles(given.plant().unwrap().rest_state()[0]);
    let mut with_damping = *given;
    with_damping.effects.set(Effect::PitchDamping, true);
    let weights = [1.0 / noise_rms(); 2];
    let o = Options::default();
    // Each fold starts where the fit of all the records ended, as in the
    // diagnosis.
    let joint = |spec: FitSpec| {
        let f = fit(&joined, &spec, weights, o.rtol, o.budget).unwrap();
        eprintln!("joint fit: {:?}", f.estimates);
        priors.spec(f.config, &spec.names, &f.initial)
    };
    let base = joint(priors.spec(*given, &[], &first));
    let candidate = joint(priors.spec(with_damping, &["r_theta"], &first));
    type Folded = fn(
        &Record,
        &FitSpec,
        &FitSpec,
        [f64; 2],
        f64,
        usize,
        usize,
    ) -> Result<CrossValidation, trms_tools::diagnose::DiagnoseError>;
    let run = |cv: Folded, iterations: usize| {
        let cv = cv(
            &joined, &base, &candidate, weights, o.rtol, o.budget, iterations,
        )
        .unwrap();
        eprintln!("{:?}: {:?}", cv.folding, cv.folds);
        cv
    };
    [
        run(accept::cross_validate_blocks, o.screening_iterations),
        run(accept::cross_validate_records, o.record_fold_iterations),
    ]
}

/// Leave-one-record-out cross-validation changes the answer where an
/// element fits what one record alone shows. Two records of one rig whose
/// pitch damping was there in the first run (20 s) and gone in the second
/// (10 s): fitted on both, the damping explains the first; blocks of the
/// joined rows (two of the first record, one of the second) confirm it,
/// since two of three blocks see it in their own record; leaving each
/// record out refuses it: fitted on the first it mispredicts the second,
/// fitted on the second it improves the first by little. Where both runs
/// have the damping, leaving each record out confirms it, each left-out
/// record predicted better.
#[test]
fn leaving_each_record_out_refuses_an_element_only_one_record_shows() {
    let given = given_without(&[Effect::PitchDamping]);
    let damped = true_rig(&given, &[Effect::PitchDamping], false);
    let [blocks, records] = cross_validations(
        &given,
        measure(&damped, 20.0, 61),
        measure(&given, 10.0, 62),
    );
    assert_eq!(blocks.folding, Folding::Blocks);
    assert_eq!(records.folding, Folding::Records);
    assert_eq!(records.folds.len(), 2);
    assert_eq!(records.folds[1].held_out, "b.csv");
    assert!(blocks.passes(), "{:?}", blocks.folds);
    // Fitted on the damped record, the candidate predicts the undamped
    // one worse than the undamped base does; fitted on the undamped one,
    // it gains less on the damped one than it loses there.
    assert!(records.folds[1].candidate > records.folds[1].base);
    assert!(!records.passes(), "{:?}", records.folds);
    let [_, records] = cross_validations(
        &given,
        measure(&damped, 20.0, 63),
        measure(&damped, 10.0, 64),
    );
    assert!(records.passes(), "{:?}", records.folds);
    assert!(records.folds.iter().all(|f| f.candidate < f.base));
}
