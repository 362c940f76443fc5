//! Scenario tests of `trms diagnose` (issue 5): measured records made by
//! simulating a "true rig" with an effect switched on that the handed
//! configuration lacks, its parameters a few percent off, with sensor
//! noise (2e-3 rad) and encoder quantization (4096 counts per turn), under
//! steps and a pseudo-random sequence on both motors. The hidden effect is
//! never passed to the tool. Run with `cargo test --release --test diagnose`.

use trms::config::Config;
use trms::diagnose::{diagnose, simulate, Diagnosis, Options, Record};
use trms::plant::Effect;

/// Sensor noise standard deviation, rad.
const NOISE: f64 = 2e-3;
/// Encoder quantum, rad (4096 counts per turn).
const QUANTUM: f64 = 2.0 * std::f64::consts::PI / 4096.0;
/// Record length, s, at 100 Hz.
const DURATION: f64 = 40.0;

/// A reproducible uniform sequence in (0, 1) (xorshift64*).
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn gaussian(&mut self) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

/// Inputs like the seed's experiments: 1 s at rest, then steps of several
/// amplitudes and both signs on each motor (5 s and 4.3 s apart), with a
/// pseudo-random binary sequence of +-0.15 V (0.3 s clock) on top of both.
fn inputs(duration: f64, seed: u64) -> Vec<(f64, f64, f64)> {
    let um_levels = [1.0, 0.5, 1.5, -0.8, 0.8, 0.2, 1.2, -0.5, 1.0, 0.0, 1.3, 0.6];
    let ut_levels = [
        0.6, -0.6, 0.3, 1.0, -0.9, 0.0, 0.5, -0.4, 0.8, -0.2, 0.4, -0.7,
    ];
    let mut rng = Rng(seed);
    let (mut prbs_m, mut prbs_t) = (0.15, -0.15);
    let n = (duration * 100.0).round() as usize;
    (0..=n)
        .map(|k| {
            let t = k as f64 * 0.01;
            if k % 30 == 0 {
                if rng.uniform() < 0.5 {
                    prbs_m = -prbs_m;
                }
                if rng.uniform() < 0.5 {
                    prbs_t = -prbs_t;
                }
            }
            if t < 1.0 {
                return (t, 0.0, 0.0);
            }
            let um = um_levels[((t - 1.0) / 5.0) as usize % um_levels.len()];
            let ut = ut_levels[((t - 1.0) / 4.3) as usize % ut_levels.len()];
            (t, um + prbs_m, ut + prbs_t)
        })
        .collect()
}

/// The "true rig": the given configuration with `hidden` effects on (their
/// parameters 10 % above the library's values) and, when `perturbed`, the
/// re-estimable parameters a few percent off.
fn true_rig(given: &Config, hidden: &[Effect], perturbed: bool) -> Config {
    let mut truth = *given;
    for &e in hidden {
        truth.effects.set(e, true);
        // The hidden element's own values differ from the library's too.
        for name in e.parameters() {
            let v = truth.parameters.get(name).unwrap();
            truth.parameters.set(name, v * 1.1).unwrap();
        }
    }
    if perturbed {
        let p = &mut truth.parameters;
        p.Cmtp *= 1.04;
        p.Cttp *= 0.97;
        p.Jmy *= 1.05;
        p.Jmz *= 0.96;
        p.r_theta *= 1.05;
        p.r_psi *= 0.95;
    }
    truth
}

/// A measured record of `truth`: simulated from its rest, plus noise,
/// quantized.
fn measure(truth: &Config, duration: f64, seed: u64) -> Record {
    let rows = inputs(duration, seed);
    let clean = Record::from_rows(rows.iter().map(|r| [r.0, r.1, r.2, 0.0, 0.0])).unwrap();
    let rest = truth.plant().unwrap().rest_state();
    let sim = simulate(truth, &clean, (rest[0], rest[1]), 1e-8).unwrap();
    let mut rng = Rng(seed ^ 0x9E37_79B9_7F4A_7C15);
    let mut noisy = |y: f64| ((y + NOISE * rng.gaussian()) / QUANTUM).round() * QUANTUM;
    Record::from_rows(
        rows.iter()
            .enumerate()
            .map(|(k, r)| [r.0, r.1, r.2, noisy(sim.pitch[k]), noisy(sim.yaw[k])]),
    )
    .unwrap()
}

/// The given configuration: the defaults with `missing` effects off.
fn given_without(missing: &[Effect]) -> Config {
    let mut c = Config::default();
    for &e in missing {
        c.effects.set(e, false);
    }
    c
}

fn run(given: &Config, record: &Record) -> Diagnosis {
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
    d
}

/// The noise's RMS: Gaussian noise plus the quantization's q^2/12.
fn noise_rms() -> f64 {
    (NOISE * NOISE + QUANTUM * QUANTUM / 12.0).sqrt()
}

/// The hidden effect is named first, and it is the only effect added (the
/// tool invents no second one to soak up a remainder); the RMSE falls to
/// near the noise (1.3 times its RMS), by at least 5x on a channel where
/// it was large.
fn assert_finds(hidden: Effect, seed: u64) {
    let given = given_without(&[hidden]);
    let record = measure(&true_rig(&given, &[hidden], true), DURATION, seed);
    let d = run(&given, &record);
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
fn finds_hidden_reaction_torque() {
    assert_finds(Effect::ReactionTorque, 11);
}

#[test]
fn finds_hidden_cable_stiffness() {
    assert_finds(Effect::CableStiffness, 12);
}

#[test]
fn finds_hidden_pitch_damping() {
    assert_finds(Effect::PitchDamping, 13);
}

#[test]
fn finds_hidden_yaw_damping() {
    assert_finds(Effect::YawDamping, 14);
}

#[test]
fn finds_hidden_rotor_drag() {
    assert_finds(Effect::RotorDrag, 15);
}

#[test]
fn finds_hidden_thrust_asymmetry() {
    assert_finds(Effect::ThrustAsymmetry, 16);
}

#[test]
fn finds_hidden_interface_nonlinearity() {
    assert_finds(Effect::InterfaceNonlinearity, 17);
}

#[test]
fn finds_hidden_yaw_coulomb_friction() {
    assert_finds(Effect::YawCoulombFriction, 18);
}

#[test]
fn finds_hidden_pitch_coulomb_friction() {
    assert_finds(Effect::PitchCoulombFriction, 19);
}

#[test]
fn finds_two_hidden_effects() {
    let hidden = [Effect::CableStiffness, Effect::PitchDamping];
    let given = given_without(&hidden);
    let record = measure(&true_rig(&given, &hidden, true), DURATION, 20);
    let d = run(&given, &record);
    let mut added = d.added.clone();
    added.sort_by_key(|e| e.id());
    assert_eq!(added, [Effect::CableStiffness, Effect::PitchDamping]);
    for c in 0..2 {
        assert!(d.after[c].rmse < 1.3 * noise_rms(), "channel {c}");
    }
}

/// Two hidden effects that both act on yaw: the cable's polynomial can
/// take up part of the missing reaction torque when it is added first;
/// the reaction torque must still be found, and nothing else added.
#[test]
fn finds_hidden_reaction_torque_and_cable_stiffness() {
    let hidden = [Effect::ReactionTorque, Effect::CableStiffness];
    let given = given_without(&hidden);
    let record = measure(&true_rig(&given, &hidden, true), DURATION, 24);
    let d = run(&given, &record);
    let mut added = d.added.clone();
    added.sort_by_key(|e| e.id());
    assert_eq!(added, [Effect::CableStiffness, Effect::ReactionTorque]);
    for c in 0..2 {
        assert!(d.after[c].rmse < 1.3 * noise_rms(), "channel {c}");
    }
}

#[test]
fn adds_nothing_to_a_record_of_the_model_itself() {
    let given = Config::default();
    let record = measure(&true_rig(&given, &[], false), DURATION, 21);
    let d = run(&given, &record);
    assert!(d.added.is_empty(), "invented {:?}", d.added);
    assert!(d.unexplained.is_empty(), "{:?}", d.unexplained);
    // The stop round either found the model at the noise floor, or fitted
    // every missing effect and found none significant.
    let last = d.iterations.last().unwrap();
    assert!(last.winner.is_none() && (last.base_at_noise || !last.candidates.is_empty()));
}

#[test]
fn re_estimates_a_mis_set_parameter_instead_of_adding_an_effect() {
    let given = Config::default();
    let truth = true_rig(&given, &[], true);
    let record = measure(&truth, DURATION, 22);
    let d = run(&given, &record);
    assert!(d.added.is_empty(), "invented {:?}", d.added);
    // Cmtp is 4 % off: reported as re-estimated, within 1 % of the truth.
    let cmtp = d
        .reestimated
        .iter()
        .find(|(e, _)| e.name == "Cmtp")
        .expect("Cmtp reported as re-estimated");
    assert!(
        (cmtp.0.value / truth.parameters.Cmtp - 1.0).abs() < 0.01,
        "{cmtp:?}"
    );
    for c in 0..2 {
        assert!(d.after[c].rmse < 1.3 * noise_rms(), "channel {c}");
    }
}

#[test]
fn does_not_invent_the_armature_inductance() {
    let hidden = [Effect::ArmatureInductance];
    let given = given_without(&hidden);
    let record = measure(&true_rig(&given, &hidden, true), DURATION, 23);
    let d = run(&given, &record);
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

/// Writes the worked example of the README (run by hand:
/// `cargo test --release --test diagnose -- --ignored write_worked_example`):
/// a 60 s record of a rig with the reaction torque and the pitch damping that the
/// given configuration (`given.toml`) lacks, and a 100 s record of the same
/// rig for the benchmark (not committed, in the system's temp directory).
#[test]
#[ignore]
fn write_worked_example() {
    let hidden = [Effect::ReactionTorque, Effect::PitchDamping];
    let given = given_without(&hidden);
    let truth = true_rig(&given, &hidden, true);
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/diagnose");
    std::fs::create_dir_all(&dir).unwrap();
    let mut toml = String::from("# The model as it stands: MODEL.md defaults without the reaction torque and the pitch damping.\n[effects]\n");
    for e in hidden {
        toml.push_str(&format!("{} = false\n", e.id()));
    }
    std::fs::write(dir.join("given.toml"), toml).unwrap();
    for (duration, path) in [
        (60.0, dir.join("measured.csv")),
        (100.0, std::env::temp_dir().join("trms_measured_100s.csv")),
    ] {
        let r = measure(&truth, duration, 31);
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
