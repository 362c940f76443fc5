//! LU decomposition with partial pivoting on a stack matrix.
//!
//! Own code rather than nalgebra's `lu()` because the latter needs
//! `Const<N>: DimMin<Const<N>>` (typenum) bounds for a generic const `N`,
//! which would leak into every public signature. Gaussian elimination with
//! row pivoting (Golub & Van Loan, *Matrix Computations*, Alg. 3.4.1),
//! entirely on the stack.

use nalgebra::{SMatrix, SVector};

/// `P A = L U` of an `N x N` matrix: unit lower `L` and upper `U` stored in
/// one matrix, `pivots[k]` = row swapped with row `k` at elimination step
/// `k`.
pub(crate) struct Lu<const N: usize> {
    lu: SMatrix<f64, N, N>,
    pivots: [usize; N],
}

impl<const N: usize> Lu<N> {
    /// Factors `a`; `None` if a pivot is exactly zero or not finite (the
    /// matrix is singular or contains non-finite entries).
    pub(crate) fn factor(mut a: SMatrix<f64, N, N>) -> Option<Self> {
        let mut pivots = [0usize; N];
        for k in 0..N {
            let mut p = k;
            let mut max = a[(k, k)].abs();
            for i in k + 1..N {
                let v = a[(i, k)].abs();
                if v > max {
                    max = v;
                    p = i;
                }
            }
            if !(max > 0.0 && max.is_finite()) {
                return None;
            }
            pivots[k] = p;
            if p != k {
                a.swap_rows(k, p);
            }
            let inv = 1.0 / a[(k, k)];
            for i in k + 1..N {
                a[(i, k)] *= inv;
            }
            // Column-major storage: the inner loop runs down a column.
            for j in k + 1..N {
                let akj = a[(k, j)];
                if akj != 0.0 {
                    for i in k + 1..N {
                        a[(i, j)] -= a[(i, k)] * akj;
                    }
                }
            }
        }
        Some(Self { lu: a, pivots })
    }

    /// Overwrites `b` with the solution of `A y = b`.
    pub(crate) fn solve_in_place(&self, b: &mut SVector<f64, N>) {
        for (k, &p) in self.pivots.iter().enumerate() {
            if p != k {
                b.swap_rows(k, p);
            }
        }
        // Forward substitution with the unit lower factor (column-oriented).
        for j in 0..N {
            let bj = b[j];
            if bj != 0.0 {
                for i in j + 1..N {
                    b[i] -= self.lu[(i, j)] * bj;
                }
            }
        }
        // Back substitution with the upper factor (column-oriented).
        for j in (0..N).rev() {
            b[j] /= self.lu[(j, j)];
            let bj = b[j];
            for i in 0..j {
                b[i] -= self.lu[(i, j)] * bj;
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
