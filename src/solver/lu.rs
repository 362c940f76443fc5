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
//! directly from `J` ([`Lu::factor_shifted`]), without forming the matrix
//! first.

use nalgebra::{SMatrix, SVector};

/// `P A = L U` of an `N x N` matrix: unit lower `L` and upper `U` stored in
/// one matrix, `pivots[k]` = row swapped with row `k` at elimination step
/// `k`.
pub(crate) struct Lu<const N: usize> {
    /// Columns of `L \ U`: `col[j][i]` is entry `(i, j)`.
    col: [[f64; N]; N],
    pivots: [usize; N],
}

impl<const N: usize> Lu<N> {
    /// Factors `a`; `None` if a pivot is exactly zero or not finite (the
    /// matrix is singular or contains non-finite entries).
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) fn factor(a: SMatrix<f64, N, N>) -> Option<Self> {
        // nalgebra's storage is column-major: `data.0[j][i]` = a(i, j).
        Self::factor_columns(a.data.0)
    }

    /// Factors `diagonal I - jacobian` (the Rosenbrock iteration matrix
    /// `I/(h gamma) - J`) without forming it first. Bit-identical to
    /// [`Lu::factor`] of `-jacobian` with `diagonal` added to its diagonal.
    pub(crate) fn factor_shifted(jacobian: &SMatrix<f64, N, N>, diagonal: f64) -> Option<Self> {
        let mut col = [[0.0; N]; N];
        for (j, (cj, jj)) in col.iter_mut().zip(&jacobian.data.0).enumerate() {
            for (c, &v) in cj.iter_mut().zip(jj) {
                *c = -v;
            }
            cj[j] += diagonal;
        }
        Self::factor_columns(col)
    }

    fn factor_columns(mut col: [[f64; N]; N]) -> Option<Self> {
        let mut pivots = [0usize; N];
        for k in 0..N {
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
                return None;
            }
            pivots[k] = p;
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
            // Column-major storage: the inner loop runs down a column.
            for cj in right {
                let akj = cj[k];
                if akj != 0.0 {
                    for (a, &l) in cj[k + 1..].iter_mut().zip(lk) {
                        *a -= l * akj;
                    }
                }
            }
        }
        Some(Self { col, pivots })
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
}
