//! LU decomposition with partial pivoting on a stack matrix.
//!
//! Own code rather than nalgebra's `lu()` because the latter needs
//! `Const<N>: DimMin<Const<N>>` (typenum) bounds for a generic const `N`,
//! which would leak into every public signature. Gaussian elimination with
//! row pivoting (Golub & Van Loan, *Matrix Computations*, Alg. 3.4.1),
//! entirely on the stack.
//!
//! Storage is plain column-major `[[f64; N]; N]` (`col[j][i]` = entry
//! `(i, j)`), and every loop runs over sub-slices split off with
//! `split_at_mut`, so the inner loops carry no per-element index checks
//! (one range check per slice, outside the loop) and the fixed `N` lets
//! the compiler unroll them. The integrator factors `I/(h gamma) - J`
//! directly from `J` ([`Lu::refactor_shifted`], in place), without forming
//! the matrix first.

use nalgebra::{SMatrix, SVector};

/// `P A = L U` of an `N x N` matrix: unit lower `L` and upper `U` stored in
/// one matrix, `pivots[k]` = row swapped with row `k` at elimination step
/// `k`.
pub(crate) struct Lu<const N: usize> {
    /// Columns of `L \ U`: `col[j][i]` is entry `(i, j)`.
    col: [[f64; N]; N],
    pivots: [usize; N],
}

/// Largest `N` whose elimination steps are unrolled (see
/// [`Lu::eliminate`]); larger matrices take the plain loop.
const UNROLLED: usize = 16;

impl<const N: usize> Lu<N> {
    /// Factors `a`; `None` if a pivot is exactly zero or not finite (the
    /// matrix is singular or contains non-finite entries).
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) fn factor(a: SMatrix<f64, N, N>) -> Option<Self> {
        // nalgebra's storage is column-major: `data.0[j][i]` = a(i, j).
        let mut lu = Self {
            col: a.data.0,
            pivots: [0; N],
        };
        lu.eliminate().then_some(lu)
    }

    /// Factors `diagonal I - jacobian` (the Rosenbrock iteration matrix
    /// `I/(h gamma) - J`) into `self`, whatever it held before, without
    /// forming the matrix first; `false` if singular (then `self` holds no
    /// usable factorization). Bit-identical to [`Lu::factor`] of
    /// `-jacobian` with `diagonal` added to its diagonal. In place, so
    /// that the 576-byte factorization is not moved out of a returned
    /// `Option` (that cost two `memcpy` calls per Rodas4 step).
    pub(crate) fn refactor_shifted(
        &mut self,
        jacobian: &SMatrix<f64, N, N>,
        diagonal: f64,
    ) -> bool {
        for (j, (cj, jj)) in self.col.iter_mut().zip(&jacobian.data.0).enumerate() {
            for (c, &v) in cj.iter_mut().zip(jj) {
                *c = -v;
            }
            cj[j] += diagonal;
        }
        self.eliminate()
    }

    /// An empty factorization to [`Lu::refactor_shifted`] into.
    pub(crate) fn new() -> Self {
        Self {
            col: [[0.0; N]; N],
            pivots: [0; N],
        }
    }

    /// Gaussian elimination of `self.col` in place; `false` at a zero or
    /// non-finite pivot. For `N <= UNROLLED` every step `k` is its own
    /// inlined copy with a constant `k`, so that its pivot search and
    /// column updates have compile-time lengths and are unrolled (the loop
    /// over a variable `k` was not: about 1,500 instructions for the 8 x 8
    /// iteration matrix of the TRMS plant, about 700 unrolled; callgrind,
    /// together with the in-place [`Lu::refactor_shifted`]: 9,785 -> 8,677
    /// instructions per `fmi2DoStep` of one Rodas4 step). The same
    /// operations in the same order either way (tested against the plain
    /// loop), so the results are bit-identical.
    fn eliminate(&mut self) -> bool {
        if N > UNROLLED {
            return (0..N).all(|k| self.step(k));
        }
        macro_rules! steps {
            ($($k:literal)*) => {
                $(if $k < N && !self.step($k) {
                    return false;
                })*
            };
        }
        steps!(0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15);
        true
    }

    /// Elimination step `k`: pivot, multipliers in column `k`, update of
    /// the columns `j > k`.
    #[inline(always)]
    fn step(&mut self, k: usize) -> bool {
        let col = &mut self.col;
        // Pivot: the largest |a(i, k)|, i >= k (first one on ties).
        let mut p = k;
        let mut max = col[k][k].abs();
        for (i, v) in col[k].iter().enumerate().skip(k + 1) {
            if v.abs() > max {
                max = v.abs();
                p = i;
            }
        }
        if !(max > 0.0 && max.is_finite()) {
            return false;
        }
        self.pivots[k] = p;
        if p != k {
            for c in col.iter_mut() {
                c.swap(k, p);
            }
        }
        // Columns k (the multipliers) and j > k (updated): disjoint
        // borrows from one split.
        let (left, right) = col.split_at_mut(k + 1);
        let ck = &mut left[k];
        let inv = 1.0 / ck[k];
        for l in &mut ck[k + 1..] {
            *l *= inv;
        }
        let lk = &ck[k + 1..];
        // Column-major storage: the inner loop runs down a column; a zero
        // `a(k, j)` (common: the plant's Jacobian is sparse) changes nothing.
        for cj in right {
            let akj = cj[k];
            if akj != 0.0 {
                for (a, &l) in cj[k + 1..].iter_mut().zip(lk) {
                    *a -= l * akj;
                }
            }
        }
        true
    }

    /// Overwrites `b` with the solution of `A y = b`.
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) fn solve_in_place(&self, b: &mut SVector<f64, N>) {
        self.solve_array(&mut b.data.0[0]);
    }

    /// Overwrites `b` with the solution of `A y = b` (plain array).
    pub(crate) fn solve_array(&self, b: &mut [f64; N]) {
        for (k, &p) in self.pivots.iter().enumerate() {
            if p != k {
                b.swap(k, p);
            }
        }
        // Forward substitution with the unit lower factor (column-oriented).
        for (j, cj) in self.col.iter().enumerate() {
            let (head, tail) = b.split_at_mut(j + 1);
            let bj = head[j];
            if bj != 0.0 {
                for (bi, &l) in tail.iter_mut().zip(&cj[j + 1..]) {
                    *bi -= l * bj;
                }
            }
        }
        // Back substitution with the upper factor (column-oriented).
        for (j, cj) in self.col.iter().enumerate().rev() {
            let (head, tail) = b.split_at_mut(j);
            tail[0] /= cj[j];
            let bj = tail[0];
            for (bi, &u) in head.iter_mut().zip(&cj[..j]) {
                *bi -= u * bj;
            }
        }
    }
}
#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Vector3};

    #[test]
    fn solves_a_system_that_needs_pivoting() {
        // a[0][0] = 0 forces a row swap; exact solution (1, -2, 3).
        let a = Matrix3::new(0.0, 2.0, 1.0, 1.0, 1.0, 1.0, 4.0, -1.0, 2.0);
        let y = Vector3::new(1.0, -2.0, 3.0);
        let mut b = a * y;
        Lu::factor(a).expect("nonsingular").solve_in_place(&mut b);
        assert!((b - y).amax() < 1e-14, "{b}");
    }

    #[test]
    fn detects_singular_and_non_finite_matrices() {
        let singular = Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0);
        assert!(Lu::factor(singular).is_none());
        let mut nan = Matrix3::identity();
        nan[(1, 1)] = f64::NAN;
        assert!(Lu::factor(nan).is_none());
    }

    #[test]
    fn matches_a_random_like_8x8_system() {
        // Deterministic, diagonally non-dominant matrix.
        let a = SMatrix::<f64, 8, 8>::from_fn(|i, j| {
            ((i * 7 + j * 3) % 11) as f64 - 5.0 + (i == j) as u8 as f64 * 0.5
        });
        let y = SVector::<f64, 8>::from_fn(|i, _| i as f64 - 3.5);
        let mut b = a * y;
        Lu::factor(a).expect("nonsingular").solve_in_place(&mut b);
        assert!((b - y).amax() < 1e-10, "{b}");
    }

    /// xorshift64*: deterministic pseudo-random numbers in [-1, 1).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let r = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d);
            (r >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    /// A random `N x N` matrix: each entry non-zero with probability
    /// `density`; `diagonal` added to the diagonal (large: no pivoting
    /// needed; zero: row swaps almost surely).
    fn random<const N: usize>(rng: &mut Rng, density: f64, diagonal: f64) -> SMatrix<f64, N, N> {
        SMatrix::from_fn(|i, j| {
            let keep = (rng.next() + 1.0) / 2.0 < density;
            let v = if keep { 10.0 * rng.next() } else { 0.0 };
            v + if i == j { diagonal } else { 0.0 }
        })
    }

    /// The elimination as plain loops over a runtime `k` (the code before
    /// the unrolled steps): the unrolled one must match it bit for bit.
    /// Textbook index loops on purpose.
    #[allow(clippy::needless_range_loop)]
    fn reference<const N: usize>(a: SMatrix<f64, N, N>) -> Option<([[f64; N]; N], [usize; N])> {
        let mut col = a.data.0;
        let mut pivots = [0; N];
        for k in 0..N {
            let mut p = k;
            let mut max = col[k][k].abs();
            for i in k + 1..N {
                if col[k][i].abs() > max {
                    max = col[k][i].abs();
                    p = i;
                }
            }
            if !(max > 0.0 && max.is_finite()) {
                return None;
            }
            pivots[k] = p;
            for c in col.iter_mut() {
                c.swap(k, p);
            }
            let inv = 1.0 / col[k][k];
            for i in k + 1..N {
                col[k][i] *= inv;
            }
            for j in k + 1..N {
                let akj = col[j][k];
                for i in k + 1..N {
                    col[j][i] -= col[k][i] * akj;
                }
            }
        }
        Some((col, pivots))
    }

    /// Random sparse and dense matrices with and without row swaps, of a
    /// size `N`: the factors equal the reference's bit for bit (up to the
    /// sign of exact zeros, which the skipped zero updates may keep), the
    /// shifted factorization equals the plain one of the shifted matrix,
    /// and the solution agrees with nalgebra's own LU.
    #[allow(clippy::needless_range_loop)]
    fn check_random<const N: usize>(seed: u64) {
        let mut rng = Rng(seed);
        let mut swaps = 0;
        let mut lu = Lu::<N>::new();
        for case in 0..200 {
            let density = [0.2, 0.5, 1.0][case % 3];
            let diagonal = [0.0, 1.0, 1e3][case / 3 % 3];
            let a = random::<N>(&mut rng, density, diagonal);
            let Some((col, pivots)) = reference(a) else {
                assert!(Lu::factor(a).is_none());
                continue;
            };
            let f = Lu::factor(a).expect("reference found it regular");
            assert_eq!(f.pivots, pivots);
            swaps += pivots.iter().enumerate().filter(|(k, p)| *k != **p).count();
            for j in 0..N {
                for i in 0..N {
                    assert!(f.col[j][i] == col[j][i], "{N} {case} ({i},{j})");
                }
            }
            // The same matrix as diagonal I - J, factored into a used `lu`.
            let jacobian = -a + SMatrix::<f64, N, N>::identity() * 2.5;
            let shifted = -jacobian + SMatrix::<f64, N, N>::identity() * 2.5;
            if let Some(g) = Lu::factor(shifted) {
                assert!(lu.refactor_shifted(&jacobian, 2.5));
                assert_eq!(lu.pivots, g.pivots);
                assert_eq!(lu.col, g.col);
            }
            let y = SVector::<f64, N>::from_fn(|_, _| rng.next());
            let b = a * y;
            let mut x = b;
            f.solve_in_place(&mut x);
            let expected = nalgebra::DMatrix::from_column_slice(N, N, a.as_slice())
                .lu()
                .solve(&nalgebra::DVector::from_column_slice(b.as_slice()))
                .expect("nonsingular");
            let scale = expected.amax().max(1.0);
            for i in 0..N {
                assert!(
                    (x[i] - expected[i]).abs() <= 1e-8 * scale,
                    "{N} {case}: {x} vs {expected}"
                );
            }
        }
        if N > 1 {
            assert!(swaps > 0, "no case needed pivoting");
        }
    }

    #[test]
    fn random_sparse_and_dense_matrices_match_the_reference_and_nalgebra() {
        check_random::<1>(1);
        check_random::<2>(2);
        check_random::<3>(3);
        check_random::<5>(5);
        check_random::<8>(8);
        check_random::<16>(16);
        // Beyond UNROLLED: the plain loop.
        check_random::<17>(17);
    }
}
