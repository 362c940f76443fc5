//! The Rodas4 coefficients in the transformed ("W-free") form used by
//! Hairer's `rodas.f`.
//!
//! Source of the numbers: E. Hairer, G. Wanner, *Solving Ordinary
//! Differential Equations II*, 2nd ed., Springer 1996, Sect. VI.4 (method
//! RODAS, embedded pair of orders 4(3)), as tabulated in subroutine
//! `ROCOE` (`METH = 1`) of `rodas.f` by Hairer & Wanner. The transformed
//! variables `u_i = sum_j gamma_ij k_j` of Sect. IV.7 ("Implementation of
//! Rosenbrock-type methods") turn the stages of eq. (7.4) into
//!
//! ```text
//! (I/(h*gamma) - J) u_i = f(t + c_i h, x + sum_{j<i} a_ij u_j)
//!                         + sum_{j<i} (C_ij / h) u_j + h d_i f_t(t, x),
//! x_new = x + sum_i m_i u_i,      error estimate = sum_i e_i u_i,
//! ```
//!
//! with `A = alpha Gamma^-1`, `C = diag(1/gamma) - Gamma^-1`,
//! `m = b Gamma^-1`, `c_i = sum_j alpha_ij`, `d_i = sum_j gamma_ij`.
//! The unit tests below transform back to `(alpha, Gamma, b)` and check the
//! order conditions of Table IV.7.1 and the stability function.

/// Number of stages of Rodas4.
pub(crate) const STAGES: usize = 6;

/// Coefficients of a Rosenbrock method in transformed form (see the module
/// documentation for the meaning of each array).
pub(crate) struct Tableau {
    /// Diagonal coefficient gamma (the same for every stage).
    pub gamma: f64,
    /// Strictly lower triangular `A`: stage arguments.
    pub a: [[f64; STAGES]; STAGES],
    /// Strictly lower triangular `C`: coupling of earlier stages, divided by h.
    pub c: [[f64; STAGES]; STAGES],
    /// Nodes `c_i = alpha_i` (stage times `t + c_i h`).
    pub nodes: [f64; STAGES],
    /// `d_i = gamma_i = sum_j gamma_ij`: weights of `h f_t` per stage.
    pub gamma_sums: [f64; STAGES],
    /// Weights of the order-4 solution.
    pub m: [f64; STAGES],
    /// Weights of the error estimate (order-4 minus order-3 solution).
    pub e: [f64; STAGES],
    /// Order of the embedded solution; the error estimate is O(h^(q+1)),
    /// so the step-size controller uses the exponent 1/(q+1).
    pub embedded_order: i32,
    /// Weights of the continuous extension (`rodas.f`: `D21..D35`): rows
    /// `d2 = sum_j dense[0][j] u_j`, `d3 = sum_j dense[1][j] u_j`, and
    /// `x(t0 + s h) = (1 - s) x0 + s (x1 + (1 - s) (d2 + s d3))`
    /// (`rodas.f`, function `CONTRO`), of order 3.
    pub dense: [[f64; STAGES]; 2],
}

const A51: f64 = 1.221_224_509_226_641;
const A52: f64 = 6.019_134_481_288_629;
const A53: f64 = 12.537_083_329_320_87;
const A54: f64 = -0.687_886_036_105_895;

/// Rodas4 (Hairer & Wanner II, Sect. VI.4; `rodas.f`, `ROCOE`, `METH = 1`).
/// Stiffly accurate (both solutions are stage arguments at `t + h`) and
/// L-stable.
pub(crate) const RODAS4: Tableau = Tableau {
    gamma: 0.25,
    a: [
        [0.0; STAGES],
        [1.544, 0.0, 0.0, 0.0, 0.0, 0.0],
        [
            0.946_678_528_081_582_6,
            0.255_701_169_898_328_4,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            3.314_825_187_068_521,
            2.896_124_015_972_201,
            0.998_641_913_997_781_7,
            0.0,
            0.0,
            0.0,
        ],
        [A51, A52, A53, A54, 0.0, 0.0],
        [A51, A52, A53, A54, 1.0, 0.0],
    ],
    c: [
        [0.0; STAGES],
        [-5.668_8, 0.0, 0.0, 0.0, 0.0, 0.0],
        [
            -2.430_093_356_833_875,
            -0.206_359_915_709_191_5,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            -0.107_352_905_815_137_5,
            -9.594_562_251_023_355,
            -20.470_286_148_096_16,
            0.0,
            0.0,
            0.0,
        ],
        [
            7.496_443_313_967_647,
            -10.246_804_314_643_52,
            -33.999_903_528_199_05,
            11.708_908_932_061_6,
            0.0,
            0.0,
        ],
        [
            8.083_246_795_921_522,
            -7.981_132_988_064_893,
            -31.521_594_328_743_71,
            16.319_305_431_231_36,
            -6.058_818_238_834_054,
            0.0,
        ],
    ],
    nodes: [0.0, 0.386, 0.21, 0.63, 1.0, 1.0],
    gamma_sums: [0.25, -0.1043, 0.1035, -0.036_200_000_000_000_23, 0.0, 0.0],
    m: [A51, A52, A53, A54, 1.0, 1.0],
    e: [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
    embedded_order: 3,
    dense: [
        [
            10.126_235_083_445_86,
            -7.487_995_877_610_167,
            -34.800_918_615_557_47,
            -7.992_771_707_568_823,
            1.025_137_723_295_662,
            0.0,
        ],
        [
            -0.676_280_339_280_125_3,
            6.087_714_651_680_015,
            16.430_843_208_924_78,
            24.767_225_114_183_86,
            -6.594_389_125_716_872,
            0.0,
        ],
    ],
};

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Complex, SMatrix, SVector};

    type M6 = SMatrix<f64, STAGES, STAGES>;
    type V6 = SVector<f64, STAGES>;

    /// The classical coefficients (alpha, Gamma, b, b_hat) of eq. (7.4),
    /// recovered from the transformed ones.
    struct Classical {
        alpha: M6,
        gamma: M6,
        b: V6,
        b_hat: V6,
    }

    fn classical(t: &Tableau) -> Classical {
        let a = M6::from_fn(|i, j| t.a[i][j]);
        let c = M6::from_fn(|i, j| t.c[i][j]);
        let gamma_inv = M6::from_diagonal_element(1.0 / t.gamma) - c;
        let gamma = gamma_inv
            .try_inverse()
            .expect("Gamma^-1 is lower triangular with diagonal 1/gamma != 0");
        let alpha = a * gamma;
        let m = V6::from_fn(|i, _| t.m[i]);
        let m_hat = V6::from_fn(|i, _| t.m[i] - t.e[i]);
        Classical {
            alpha,
            gamma,
            b: gamma.transpose() * m,
            b_hat: gamma.transpose() * m_hat,
        }
    }

    /// The residuals of the order conditions of Hairer-Wanner II, Table
    /// IV.7.1, up to order 4, for weights `b`: `[(order, residual)]`.
    fn order_residuals(cl: &Classical, b: &V6, gamma: f64) -> Vec<(u32, f64)> {
        let s = STAGES;
        let al = &cl.alpha;
        // beta_ij = alpha_ij + gamma_ij for j < i (strictly lower part).
        let beta = M6::from_fn(|i, j| {
            if j < i {
                al[(i, j)] + cl.gamma[(i, j)]
            } else {
                0.0
            }
        });
        let alpha_i = V6::from_fn(|i, _| (0..s).map(|j| al[(i, j)]).sum());
        let beta_i = V6::from_fn(|i, _| (0..s).map(|j| beta[(i, j)]).sum());
        let g = gamma;
        let a2 = alpha_i.component_mul(&alpha_i);
        vec![
            (1, b.sum() - 1.0),
            (2, b.dot(&beta_i) - (0.5 - g)),
            (3, b.dot(&a2) - 1.0 / 3.0),
            (3, b.dot(&(beta * beta_i)) - (1.0 / 6.0 - g + g * g)),
            (4, b.dot(&a2.component_mul(&alpha_i)) - 0.25),
            (
                4,
                b.dot(&alpha_i.component_mul(&(al * beta_i))) - (1.0 / 8.0 - g / 3.0),
            ),
            (4, b.dot(&(beta * a2)) - (1.0 / 12.0 - g / 3.0)),
            (
                4,
                b.dot(&(beta * (beta * beta_i))) - (1.0 / 24.0 - g / 2.0 + 1.5 * g * g - g * g * g),
            ),
        ]
    }

    #[test]
    fn transformed_coefficients_are_consistent() {
        let cl = classical(&RODAS4);
        for i in 0..STAGES {
            // alpha strictly lower triangular, Gamma lower with diagonal gamma.
            for j in i..STAGES {
                assert!(cl.alpha[(i, j)].abs() < 1e-12, "alpha[{i}][{j}]");
            }
            for j in i + 1..STAGES {
                assert!(cl.gamma[(i, j)].abs() < 1e-12, "gamma[{i}][{j}]");
            }
            assert!((cl.gamma[(i, i)] - RODAS4.gamma).abs() < 1e-14);
            let alpha_i: f64 = (0..STAGES).map(|j| cl.alpha[(i, j)]).sum();
            let gamma_i: f64 = (0..STAGES).map(|j| cl.gamma[(i, j)]).sum();
            assert!(
                (alpha_i - RODAS4.nodes[i]).abs() < 1e-12,
                "c_{i}: {alpha_i}"
            );
            assert!(
                (gamma_i - RODAS4.gamma_sums[i]).abs() < 1e-12,
                "d_{i}: {gamma_i}"
            );
        }
    }

    #[test]
    fn main_method_has_order_4() {
        let cl = classical(&RODAS4);
        for (order, res) in order_residuals(&cl, &cl.b, RODAS4.gamma) {
            assert!(res.abs() < 1e-10, "order {order} residual {res}");
        }
    }

    #[test]
    fn embedded_method_has_order_3_not_4() {
        let cl = classical(&RODAS4);
        let res = order_residuals(&cl, &cl.b_hat, RODAS4.gamma);
        for &(order, r) in res.iter().filter(|(o, _)| *o <= 3) {
            assert!(r.abs() < 1e-10, "order {order} residual {r}");
        }
        // The estimate is O(h^4) only if some order-4 condition fails.
        let worst = res
            .iter()
            .filter(|(o, _)| *o == 4)
            .map(|(_, r)| r.abs())
            .fold(0.0, f64::max);
        assert!(worst > 1e-3, "embedded method is accidentally of order 4");
        assert_eq!(RODAS4.embedded_order, 3);
    }

    #[test]
    fn both_solutions_are_stiffly_accurate() {
        // m equals the last stage argument plus u_6 (b_i = beta_6i), and
        // the embedded weights m - e equal the last stage argument.
        let cl = classical(&RODAS4);
        for j in 0..STAGES {
            let beta_6j = cl.alpha[(5, j)] + cl.gamma[(5, j)];
            let beta_5j = cl.alpha[(4, j)] + cl.gamma[(4, j)];
            assert!((cl.b[j] - beta_6j).abs() < 1e-12);
            assert!((cl.b_hat[j] - beta_5j).abs() < 1e-12);
        }
        assert_eq!(RODAS4.nodes[4], 1.0);
        assert_eq!(RODAS4.nodes[5], 1.0);
    }

    /// R(z) of the order-4 solution (`main`) or embedded one, from the
    /// classical form: R(z) = 1 + z b^T (I - z B)^-1 1, B = alpha + Gamma
    /// (Hairer-Wanner II, Sect. IV.7); (I - z B) is lower triangular, so
    /// forward substitution suffices.
    fn stability(cl: &Classical, main: bool, z: Complex<f64>) -> Complex<f64> {
        let b = if main { &cl.b } else { &cl.b_hat };
        let bb = cl.alpha + cl.gamma;
        let one = Complex::new(1.0, 0.0);
        let mut v = [Complex::new(0.0, 0.0); STAGES];
        for i in 0..STAGES {
            let mut s = one;
            for j in 0..i {
                s += z * bb[(i, j)] * v[j];
            }
            v[i] = s / (one - z * bb[(i, i)]);
        }
        one + z * (0..STAGES).map(|i| b[i] * v[i]).sum::<Complex<f64>>()
    }

    #[test]
    fn stability_function_is_l_stable() {
        let cl = classical(&RODAS4);
        // R(z) -> 0 as z -> -inf (like 1/z for a stiffly accurate method).
        let mut previous = f64::INFINITY;
        for k in 3..=12 {
            let z = Complex::new(-(10f64.powi(k)), 0.0);
            let r = stability(&cl, true, z).norm();
            assert!(r < 50.0 / 10f64.powi(k), "|R(-1e{k})| = {r}");
            assert!(r < previous);
            previous = r;
        }
        // A-stability: |R(iy)| <= 1 on the imaginary axis (R is analytic in
        // the left half plane, poles at 1/gamma > 0), and R(0) = 1.
        for k in -400..=400 {
            let y = 10f64.powf(k as f64 / 50.0);
            for sign in [-1.0, 1.0] {
                let r = stability(&cl, true, Complex::new(0.0, sign * y)).norm();
                assert!(r <= 1.0 + 1e-12, "|R({y}i)| = {r}");
            }
        }
        assert!((stability(&cl, true, Complex::new(0.0, 0.0)).re - 1.0).abs() < 1e-15);
        // The embedded method is stiffly accurate too: R_hat(-inf) = 0.
        let r_hat = stability(&cl, false, Complex::new(-1e12, 0.0)).norm();
        assert!(r_hat < 1e-9, "{r_hat}");
    }
}
