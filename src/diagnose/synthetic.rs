//! Synthetic measured records for the scenario tests (`tests/diagnose.rs`),
//! the worked example and the benchmark (`benches/diagnose.rs`): a "true
//! rig" simulated with an effect switched on that the handed configuration
//! lacks, its parameters a few percent off, with sensor noise (2e-3 rad)
//! and encoder quantization (4096 counts per turn), under steps and a
//! pseudo-random sequence on both motors. Not part of the tool: kept here
//! so the test and the benchmark share one generator.

use crate::config::Config;
use crate::plant::Effect;

use super::record::{simulate, Record};

/// Sensor noise standard deviation, rad.
pub const NOISE: f64 = 2e-3;
/// Encoder quantum, rad (4096 counts per turn).
pub const QUANTUM: f64 = 2.0 * std::f64::consts::PI / 4096.0;

/// A reproducible uniform sequence in (0, 1) (xorshift64*).
pub struct Rng(pub u64);

impl Rng {
    /// The next uniform number in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// A standard normal number (Box-Muller).
    pub fn gaussian(&mut self) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

/// Inputs like the seed's experiments: 1 s at rest, then steps of several
/// amplitudes and both signs on each motor (5 s and 4.3 s apart), with a
/// pseudo-random binary sequence of +-0.15 V (0.3 s clock) on top of both.
/// Rows (time, Um, Ut) at 100 Hz.
pub fn inputs(duration: f64, seed: u64) -> Vec<(f64, f64, f64)> {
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
pub fn true_rig(given: &Config, hidden: &[Effect], perturbed: bool) -> Config {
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
pub fn measure(truth: &Config, duration: f64, seed: u64) -> Record {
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
pub fn given_without(missing: &[Effect]) -> Config {
    let mut c = Config::default();
    for &e in missing {
        c.effects.set(e, false);
    }
    c
}

/// The noise's RMS: Gaussian noise plus the quantization's q^2/12.
pub fn noise_rms() -> f64 {
    (NOISE * NOISE + QUANTUM * QUANTUM / 12.0).sqrt()
}

/// The worked example's rig: the reaction torque and the pitch damping
/// hidden from the given configuration (returned first), seed 31.
pub fn worked_example() -> (Config, Config, [Effect; 2]) {
    let hidden = [Effect::ReactionTorque, Effect::PitchDamping];
    let given = given_without(&hidden);
    let truth = true_rig(&given, &hidden, true);
    (given, truth, hidden)
}

/// The seed of the worked example's records.
pub const WORKED_EXAMPLE_SEED: u64 = 31;
