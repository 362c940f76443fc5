//! Input interpolation through the C API (canInterpolateInputs,
//! fmi2SetRealInputDerivatives of order 1): a 1 Hz, 2.5 V sine on both
//! motors at 10 ms communication steps, against the exact-input solution
//! (the plant with u(t) = 2.5 sin(2 pi t) as a function of time,
//! integrated with the library's Rodas4 at rtol 1e-11).
//!
//! Theory: a held input is the signal delayed by h/2 on average plus a
//! zero-order-hold ripple: error O(h). A first-order ramp u(t_k) +
//! u'(t_k)(t - t_k) misses the signal by u'' s^2/2 within the step: error
//! O(h^2). So with slopes the error must be far smaller, and it must fall
//! about 4x when h halves, where the held error falls about 2x.
//!
//! Measured (20 s): at 10 ms the ramp's error is about 6x below the held
//! one; the ratio grows as 1/h (about 60x at 1 ms). The angles see the
//! rotor thrust, which low-passes the input (rotor time constants 1.5 s
//! and 0.45 s) and responds to the input's amplitude more than to its
//! phase, so the held input's O(h) phase lag costs less than a naive
//! estimate, and the ramp's O(h^2) amplitude bias (u'' h^2/6 on average,
//! the tangent lies outside a concave arc) more.

mod common;

use common::{running_instance, INPUTS, OUTPUTS};
use nalgebra::SMatrix;
use trms::fmi2::exports::*;
use trms::fmi2::types::*;
use trms::plant::{Effects, Inputs, Parameters, Plant, State, STATES};
use trms::solver::{OdeSystem, Rosenbrock, SolverSettings};

const HORIZON: f64 = 20.0;
const GRID: f64 = 0.01;
const W: f64 = 2.0 * std::f64::consts::PI;

fn sine(t: f64) -> f64 {
    2.5 * (W * t).sin()
}

fn sine_slope(t: f64) -> f64 {
    2.5 * W * (W * t).cos()
}

/// How the master passes the input.
#[derive(Clone, Copy, PartialEq)]
enum Drive {
    Held,
    /// The exact derivative at the communication point.
    Tangent,
    /// (u(t + h) - u(t)) / h: a continuous piecewise-linear input.
    Secant,
}

/// (pitch, yaw) at every GRID point, the sine driven through the C API
/// at communication step `h` (a divisor of GRID), default tolerance.
fn run_fmu(h: f64, drive: Drive) -> Vec<[f64; 2]> {
    let (inputs, outputs, orders) = (INPUTS, OUTPUTS, [1i32, 1]);
    let every = (GRID / h).round() as usize;
    let n = (HORIZON / h).round() as usize;
    let mut out = Vec::new();
    // SAFETY: the FMI 2.0 calling sequence with valid pointers.
    unsafe {
        let c = running_instance("interp");
        for k in 0..n {
            let t = k as f64 * h;
            let u = [sine(t); 2];
            assert_eq!(
                fmi2SetReal(c, inputs.as_ptr(), 2, u.as_ptr()),
                Fmi2Status::Ok
            );
            let slope = match drive {
                Drive::Held => None,
                Drive::Tangent => Some(sine_slope(t)),
                Drive::Secant => Some((sine(t + h) - sine(t)) / h),
            };
            if let Some(d) = slope {
                let d = [d; 2];
                let s =
                    fmi2SetRealInputDerivatives(c, inputs.as_ptr(), 2, orders.as_ptr(), d.as_ptr());
                assert_eq!(s, Fmi2Status::Ok);
            }
            assert_eq!(fmi2DoStep(c, t, h, FMI2_TRUE), Fmi2Status::Ok);
            if (k + 1) % every == 0 {
                let mut y = [0.0; 2];
                assert_eq!(
                    fmi2GetReal(c, outputs.as_ptr(), 2, y.as_mut_ptr()),
                    Fmi2Status::Ok
                );
                out.push(y);
            }
        }
        fmi2FreeInstance(c);
    }
    out
}

/// The plant with the exact sine as a function of time.
struct ExactSine(Plant);

impl ExactSine {
    fn u(t: f64) -> Inputs {
        Inputs {
            um: sine(t),
            ut: sine(t),
        }
    }
}

impl OdeSystem<STATES> for ExactSine {
    fn rhs(&self, t: f64, x: &State) -> State {
        self.0.derivatives(x, &Self::u(t))
    }
    fn jacobian(&self, t: f64, x: &State, _: &State) -> SMatrix<f64, STATES, STATES> {
        self.0.jacobian(x, &Self::u(t))
    }
    fn time_derivative(&self, t: f64, x: &State, _: &State) -> State {
        let d = 1e-6;
        (self.rhs(t + d, x) - self.rhs(t - d, x)) / (2.0 * d)
    }
}

fn exact_reference() -> Vec<[f64; 2]> {
    let plant = Plant::new(Parameters::default(), Effects::default()).unwrap();
    let (b, p) = (*plant.beam(), *plant.parameters());
    let scale = State::from([1.0, 1.0, b.iy, b.iz, 10.0 * p.Jmrz, 10.0 * p.Jtry, 1.0, 1.0]);
    let rtol = 1e-11;
    let mut solver = Rosenbrock::new(SolverSettings {
        rtol,
        atol: scale * rtol,
        ..SolverSettings::default()
    })
    .unwrap();
    let mut x = plant.rest_state();
    let ode = ExactSine(plant);
    let n = (HORIZON / GRID).round() as usize;
    (0..n)
        .map(|k| {
            let (t0, t1) = (k as f64 * GRID, (k + 1) as f64 * GRID);
            solver.integrate(&ode, t0, &mut x, t1).unwrap();
            [x[0], x[1]]
        })
        .collect()
}

fn max_error(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).abs().max((p[1] - q[1]).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn slopes_make_the_sine_error_far_smaller_and_second_order() {
    let reference = exact_reference();
    let e = |h, d| max_error(&run_fmu(h, d), &reference);
    let (held10, held5) = (e(0.01, Drive::Held), e(0.005, Drive::Held));
    let (ramp10, ramp5) = (e(0.01, Drive::Tangent), e(0.005, Drive::Tangent));
    let secant10 = e(0.01, Drive::Secant);
    eprintln!(
        "10 ms: held {held10:.2e}, tangent slopes {ramp10:.2e} ({:.1}x), secant slopes {secant10:.2e} ({:.1}x); 5 ms: held {held5:.2e}, tangent {ramp5:.2e}",
        held10 / ramp10,
        held10 / secant10
    );
    // Far below: the measured ratio is about 6 at 10 ms (see the module
    // comment for why not more); 4x leaves room for the noise of a
    // different machine's libm, none for a broken ramp.
    assert!(
        ramp10 * 4.0 < held10,
        "held {held10:e} vs slopes {ramp10:e}"
    );
    assert!(
        secant10 * 4.0 < held10,
        "held {held10:e} vs secant {secant10:e}"
    );
    // The orders: halving h halves the held error (O(h)) and quarters the
    // ramp's (O(h^2)).
    let (held_order, ramp_order) = ((held10 / held5).log2(), (ramp10 / ramp5).log2());
    assert!((0.7..1.4).contains(&held_order), "held order {held_order}");
    assert!((1.7..2.4).contains(&ramp_order), "ramp order {ramp_order}");
}

/// A finite but huge slope (1e308 V/s on Ut): the ramp leaves the
/// amplifier's range at once, and value + slope (t - t_ref) exceeds the
/// largest f64 after 1.8 s. The command must stay at the +2.5 V limit and
/// setting the other input afterwards must work (found by the hostile-caller
/// campaign: fmi2SetReal of a finite Um answered "Ut = inf is not a finite
/// number").
#[test]
fn a_huge_slope_holds_the_limit_and_never_overflows_the_command() {
    let (inputs, orders) = (INPUTS, [1i32]);
    // SAFETY: the FMI 2.0 calling sequence with valid pointers.
    unsafe {
        let c = running_instance("huge slope");
        let slope = [1e308];
        assert_eq!(
            fmi2SetRealInputDerivatives(c, &inputs[1], 1, orders.as_ptr(), slope.as_ptr()),
            Fmi2Status::Ok
        );
        let h = 0.01;
        for k in 0..300 {
            assert_eq!(fmi2DoStep(c, k as f64 * h, h, FMI2_TRUE), Fmi2Status::Ok);
        }
        let um = [1.0];
        assert_eq!(fmi2SetReal(c, &inputs[0], 1, um.as_ptr()), Fmi2Status::Ok);
        let mut u = [0.0; 2];
        assert_eq!(
            fmi2GetReal(c, inputs.as_ptr(), 2, u.as_mut_ptr()),
            Fmi2Status::Ok
        );
        assert_eq!(u, [1.0, 2.5], "Um as set, Ut at the amplifier's limit");
        assert_eq!(fmi2DoStep(c, 3.0, h, FMI2_TRUE), Fmi2Status::Ok);
        fmi2FreeInstance(c);
    }
}
