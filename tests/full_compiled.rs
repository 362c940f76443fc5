//! The full TRMS's tape compiled ahead of time to straight-line Rust
//! (`src/bond_graph/codegen.rs`, the generated `compiled_trms.rs`): the
//! default model runs it, whatever its parameter values; its rates and
//! Jacobian are bit for bit the interpreter's at random states and
//! inputs; any other structure (another effect set, a text-format graph)
//! keeps the interpreter; and the checked-in module is what the generator
//! emits for today's tape.

mod committed;

use committed::assert_committed;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use trms::bond_graph::codegen;
use trms::bond_graph::trms::{FullTrms, PadValues, FULL_STATES};
use trms::bond_graph::{Equations, Workspace};
use trms::plant::{Effect, Effects, Parameters};

/// How to rewrite the checked-in module after a change of the tape's
/// structure (quoted in its header and in the failure below).
const REGENERATE: &str =
    "TRMS_BLESS=1 cargo test --profile test-release -p trms-tests --test full_compiled checked_in";

fn full(p: &Parameters, effects: Effects, pads: PadValues) -> FullTrms {
    FullTrms::new(p, effects, pads).unwrap()
}

fn default_full() -> FullTrms {
    full(
        &Parameters::default(),
        Effects::default(),
        PadValues::default(),
    )
}

/// Uniform in [-1, 1) from a seeded generator (deterministic runs).
fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    rng.random_range(-1.0..1.0)
}

fn random_point(model: &FullTrms, rng: &mut ChaCha8Rng) -> (Vec<f64>, [f64; 2]) {
    let rest = model.rest_state();
    let x = (0..FULL_STATES)
        .map(|i| {
            let scale = 10f64.powf(-6.0 + 7.0 * (uniform(rng) + 1.0) / 2.0);
            rest[i] + scale * uniform(rng)
        })
        .collect();
    (x, [3.0 * uniform(rng), 3.0 * uniform(rng)])
}

fn rates(eq: &Equations, ws: &mut Workspace, x: &[f64], u: &[f64]) -> Vec<u64> {
    let mut dx = vec![0.0; FULL_STATES];
    eq.rates_only(x, u, ws, &mut dx);
    dx.iter().map(|v| v.to_bits()).collect()
}

fn jacobian(eq: &Equations, ws: &mut Workspace, x: &[f64], u: &[f64]) -> Vec<(usize, usize, u64)> {
    let mut entries = Vec::new();
    eq.jacobian_entries(x, u, ws, |i, j, g| entries.push((i, j, g.to_bits())));
    entries
}

/// Compiled and interpreted rates and Jacobian entries of `model` agree
/// bit for bit at `points` random points; returns how many Jacobian
/// entries were compared.
fn assert_bit_identical(model: &FullTrms, points: usize, seed: u64) -> usize {
    let compiled = model.equations();
    assert!(
        compiled.is_compiled(),
        "the full TRMS must run the compiled tape"
    );
    let interpreted = compiled.interpreted();
    assert!(!interpreted.is_compiled());
    let (mut wc, mut wi) = (compiled.workspace(), interpreted.workspace());
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut compared = 0;
    for k in 0..points {
        let (x, u) = random_point(model, &mut rng);
        let (rc, ri) = (
            rates(compiled, &mut wc, &x, &u),
            rates(&interpreted, &mut wi, &x, &u),
        );
        for i in 0..FULL_STATES {
            assert_eq!(
                rc[i],
                ri[i],
                "point {k}, rate {i}: compiled {} against interpreted {}",
                f64::from_bits(rc[i]),
                f64::from_bits(ri[i])
            );
        }
        let (jc, ji) = (
            jacobian(compiled, &mut wc, &x, &u),
            jacobian(&interpreted, &mut wi, &x, &u),
        );
        assert_eq!(jc.len(), ji.len(), "point {k}: entry counts");
        for (c, i) in jc.iter().zip(&ji) {
            assert_eq!(
                c,
                i,
                "point {k}: compiled d f_{}/d v_{} = {} against interpreted {}",
                c.0,
                c.1,
                f64::from_bits(c.2),
                f64::from_bits(i.2)
            );
        }
        compared += jc.len();
    }
    compared
}

#[test]
fn compiled_rates_and_jacobian_are_the_interpreters_bit_for_bit() {
    let model = default_full();
    let compared = assert_bit_identical(&model, 300, 0x9e37_79b9_7f4a_7c15);
    // Every rate's gradient has at least its own state or input.
    assert!(compared >= 300 * FULL_STATES, "{compared}");
}

#[test]
fn other_parameter_values_run_the_compiled_code_with_their_own_numbers() {
    // Stiffer, softer pads and other rig parameters: the structure is the
    // default model's, the numbers are not.
    let mut p = Parameters::default();
    p.set("K0", 0.75 * p.get("K0").unwrap()).unwrap();
    for pads in [
        PadValues::default().scaled(10.0),
        PadValues::default().scaled(0.1),
    ] {
        let model = full(&p, Effects::default(), pads);
        assert_bit_identical(&model, 60, 0x2545_f491);
        // The numbers are read at run time: the rates differ from the
        // default model's at the same point.
        let default = default_full();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (x, u) = random_point(&default, &mut rng);
        let eq = model.equations();
        let d = default.equations();
        assert_ne!(
            rates(eq, &mut eq.workspace(), &x, &u),
            rates(d, &mut d.workspace(), &x, &u)
        );
    }
}

#[test]
fn non_finite_inputs_give_the_interpreters_bits() {
    let model = default_full();
    let (c, i) = (model.equations(), model.equations().interpreted());
    let x = model.rest_state();
    for u in [
        [f64::NAN, 0.0],
        [f64::INFINITY, -1.0],
        [0.5, f64::NEG_INFINITY],
    ] {
        let (rc, ri) = (
            rates(c, &mut c.workspace(), x.as_slice(), &u),
            rates(&i, &mut i.workspace(), x.as_slice(), &u),
        );
        assert_eq!(rc, ri, "{u:?}");
        assert_eq!(
            jacobian(c, &mut c.workspace(), x.as_slice(), &u),
            jacobian(&i, &mut i.workspace(), x.as_slice(), &u),
            "{u:?}"
        );
    }
}

#[test]
fn other_structures_keep_the_interpreter() {
    // Each effect switched from its default: those that add or remove
    // elements change the tape's structure and keep the interpreter; the
    // two that only change a law (the thrust's reverse coefficients, the
    // amplifiers' gain curve) keep the structure, and the compiled code
    // calls the tape's own laws.
    let same_structure = [Effect::ThrustAsymmetry, Effect::InterfaceNonlinearity];
    for effect in Effect::ALL {
        let mut effects = Effects::default();
        effects.set(effect, !effect.default_enabled());
        let model = full(&Parameters::default(), effects, PadValues::default());
        if same_structure.contains(&effect) {
            assert_bit_identical(&model, 30, 11);
        } else {
            assert!(
                !model.equations().is_compiled(),
                "{} toggled still runs the compiled code",
                effect.id()
            );
        }
    }
    // A text-format graph.
    let motor = include_str!("../examples/bond_graphs/dc_motor.toml");
    let eq = trms::bond_graph::text::load(motor).unwrap();
    assert!(!eq.is_compiled());
}

#[test]
fn checked_in_module_is_what_the_generator_emits() {
    let emitted = codegen::generate(default_full().equations(), REGENERATE);
    assert_committed("src/bond_graph/compiled_trms.rs", &emitted, REGENERATE);
}
