//! The modes of a linear model: its eigenvalues, the physical motion each
//! belongs to, and whether the inputs reach it and pitch and yaw see it.
//!
//! nalgebra gives the eigenvalues of a general real matrix (Schur form)
//! but no eigenvectors; the right and left eigenvector of each (simple)
//! eigenvalue come from one step of inverse iteration, a complex LU solve
//! of (A - lambda I) v = 1 with lambda shifted by a relative 1e-10 (a few
//! lines; the alternative, faer's eigendecomposition, would add a large
//! dependency to a build that already takes minutes).
//!
//! Naming: the participation factors p_k = |w_k v_k| / |w^T v|
//! (Perez-Arriaga, Verghese, Schweppe 1982), scale-free, summed over the
//! states of each physical part (pitch: theta, p_theta; yaw: psi, p_psi;
//! the rotors; the armatures); the largest names the mode.
//!
//! Controllability and observability: the PBH eigenvector test (Hautus):
//! a mode is controllable iff w^T B != 0 (w^T A = lambda w^T) and
//! observable from pitch and
//! yaw iff C_py v != 0, measured relative to |w| |B| and |v| |C_py|. A
//! measure below [`PBH_THRESHOLD`] (1e-12, rounding level) counts as zero;
//! the measure itself is reported, since a mode can be reachable through
//! a weak path only (at rest the rotors' thrust has zero slope and the
//! beam is reached through the motors' reaction torques alone: measures
//! near 1e-6).

use nalgebra::{Complex, DMatrix, DVector};

use super::LinearModel;

/// The threshold of the PBH tests (relative): below it a mode is
/// uncontrollable (unobservable); the exact zeros of a decoupled structure
/// come out near 1e-20.
pub const PBH_THRESHOLD: f64 = 1e-12;

/// One eigenvalue of A and what it is.
#[derive(Clone, Debug, PartialEq)]
pub struct Mode {
    /// The eigenvalue, 1/s.
    pub eigenvalue: Complex<f64>,
    /// The physical motion it belongs to.
    pub name: &'static str,
    /// Natural frequency |lambda|, rad/s.
    pub natural_frequency: f64,
    /// Damping ratio -Re(lambda)/|lambda| (1 for a real stable pole).
    pub damping: f64,
    /// The participation factors by state (sum 1).
    pub participation: Vec<f64>,
    /// |w^T B| / (|w| |B|): how strongly the inputs reach the mode.
    pub controllability: f64,
    /// |C_py v| / (|C_py| |v|): how strongly pitch and yaw see it.
    pub observability: f64,
}

impl Mode {
    /// Controllable from (Um, Ut) by the PBH test.
    pub fn controllable(&self) -> bool {
        self.controllability > PBH_THRESHOLD
    }

    /// Observable from (pitch, yaw) by the PBH test.
    pub fn observable(&self) -> bool {
        self.observability > PBH_THRESHOLD
    }
}

/// The physical parts, by the states they own (FMU names).
const PARTS: [(&str, &[&str]); 6] = [
    ("pitch pendulum", &["pitch", "p_theta"]),
    ("yaw with the cable", &["yaw", "p_psi"]),
    ("main rotor spin-up", &["h_m"]),
    ("tail rotor spin-up", &["h_t"]),
    ("main armature", &["i_m"]),
    ("tail armature", &["i_t"]),
];

fn complex(m: &DMatrix<f64>) -> DMatrix<Complex<f64>> {
    m.map(|x| Complex::new(x, 0.0))
}

/// Two inverse-iteration steps: a vector in the null space of
/// (M - lambda I) up to about (1e-10)^2 of the other directions (one step
/// leaves 1e-10, which would blur an exact zero of the PBH tests).
fn null_vector(m: &DMatrix<Complex<f64>>, lambda: Complex<f64>) -> DVector<Complex<f64>> {
    let n = m.nrows();
    let shift = lambda + Complex::new(1e-10 * lambda.norm().max(1e-6), 0.0);
    let lu = (m - DMatrix::<Complex<f64>>::identity(n, n) * shift).lu();
    let mut v = DVector::from_element(n, Complex::new(1.0, 0.0));
    for _ in 0..2 {
        v = lu.solve(&v).unwrap_or(v);
        let norm = v.norm();
        if norm > 0.0 && norm.is_finite() {
            v /= Complex::new(norm, 0.0);
        }
    }
    v
}

/// The modes of `model`, ordered by decreasing time scale (slowest first).
pub fn modes(model: &LinearModel) -> Vec<Mode> {
    let a = complex(&model.a);
    let at = a.transpose();
    let b = complex(&model.b);
    // Rows of pitch and yaw among the outputs.
    let py: Vec<usize> = ["pitch", "yaw"]
        .iter()
        .filter_map(|n| model.outputs.iter().position(|o| o == n))
        .collect();
    let c = complex(&model.c.select_rows(&py));
    let mut eigenvalues: Vec<Complex<f64>> =
        model.a.complex_eigenvalues().iter().copied().collect();
    eigenvalues.sort_by(|x, y| x.norm().total_cmp(&y.norm()).then(x.im.total_cmp(&y.im)));
    eigenvalues
        .into_iter()
        .map(|lambda| {
            let v = null_vector(&a, lambda);
            let w = null_vector(&at, lambda);
            let dot: Complex<f64> = w.iter().zip(v.iter()).map(|(p, q)| p * q).sum();
            let scale = dot.norm().max(f64::MIN_POSITIVE);
            let participation: Vec<f64> = w
                .iter()
                .zip(v.iter())
                .map(|(p, q)| (p * q).norm() / scale)
                .collect();
            let name = PARTS
                .iter()
                .map(|(name, states)| {
                    let sum: f64 = model
                        .states
                        .iter()
                        .zip(&participation)
                        .filter(|(s, _)| states.contains(s))
                        .map(|(_, p)| p)
                        .sum();
                    (*name, sum)
                })
                .max_by(|x, y| x.1.total_cmp(&y.1))
                .map_or("?", |(name, _)| name);
            let wb = w.transpose() * &b;
            let cv = &c * &v;
            let norm = lambda.norm();
            Mode {
                eigenvalue: lambda,
                name,
                natural_frequency: norm,
                damping: if norm > 0.0 { -lambda.re / norm } else { 0.0 },
                participation,
                controllability: wb.norm() / (w.norm() * b.norm()).max(f64::MIN_POSITIVE),
                observability: cv.norm() / (v.norm() * c.norm()).max(f64::MIN_POSITIVE),
            }
        })
        .collect()
}
