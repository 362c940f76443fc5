//! LU factorization of the Rosenbrock iteration matrix `c I - J` over the
//! Jacobian's known sparsity pattern, for the full bond-graph TRMS (61
//! states, about 6 % of the Jacobian's entries nonzero), where the dense
//! elimination of [`super::lu`] spent about 200,000 instructions per
//! step on zeros.
//!
//! Method (Davis, *Direct Methods for Sparse Linear Systems*, SIAM 2006,
//! chapters 4 and 7): a fill-reducing symmetric order by minimum degree on
//! the pattern of `A + A^T` with the diagonal (the shift `c` makes every
//! diagonal entry structurally nonzero), the symbolic factorization of
//! that order (the elimination graph's fill), and then, per
//! factorization, Gaussian elimination restricted to the structural
//! nonzeros of `L` and `U` with the pivots on the diagonal (static
//! pivoting). Static pivots are safe for `c I - J` when `c = 1/(h gamma)`
//! dominates, and checked always: a pivot below [`PIVOT_THRESHOLD`] times
//! the largest entry of its column is refused, and the integrator then
//! takes the dense factorization with partial pivoting for that step.
//!
//! Why hand-written rather than a sparse crate (faer's sparse LU): the
//! matrix is 61 x 61 with a fixed pattern, factored twice per step inside
//! an FMU that must not allocate while stepping; the elimination lists
//! below are a few hundred lines' worth of index arithmetic, computed
//! once, and the numeric work is exactly the sparse flop count, with no
//! supernode or allocation machinery around it.

use nalgebra::SMatrix;

/// Smallest accepted ratio of a static pivot to the largest magnitude in
/// its column (of the partially eliminated matrix). Below it the
/// factorization is refused and the caller falls back to partial
/// pivoting: the growth of the entries, and with it the rounding error,
/// is bounded by the inverse of this ratio per elimination step.
pub(crate) const PIVOT_THRESHOLD: f64 = 1e-6;

/// Size of the solves' work array: every `u8` index is in range.
const WORK: usize = 256;

/// The symbolic analysis and the numeric factors of `c I - J` for one
/// sparsity pattern of `J`.
#[derive(Clone, Debug)]
pub(crate) struct SparseLu<const N: usize> {
    /// `order[k]`: the original index eliminated at step `k`.
    order: [usize; N],
    /// Per step `k`: the rows `i > k` (in the new order) with a structural
    /// `L(i, k)`, as a range into `rows` (and `lower`).
    row_span: Vec<(usize, usize)>,
    rows: Vec<usize>,
    /// Per step `k`: the columns `j > k` with a structural `U(k, j)`, as
    /// a range into `cols` (and `upper`).
    col_span: Vec<(usize, usize)>,
    cols: Vec<usize>,
    /// The factors packed in the order the solves read them, each entry
    /// beside its index: `(L(i, k), i)` column by column (the column
    /// `k` ends at `lower_end[k]`), `(U(k, j), j)` row by row (ending at
    /// `upper_end[k]`), and `1/U(k, k)`. Indices as `u8`, so that the
    /// solves' reads and writes of a 256-entry work array need no bounds
    /// check (the solves cost about 13 instructions per entry with
    /// `usize` indices into an `N`-entry array, 8 this way).
    lower: Vec<(f64, u8)>,
    upper: Vec<(f64, u8)>,
    lower_end: [u32; N],
    upper_end: [u32; N],
    inverse_diagonal: [f64; N],
    /// Every structural position (new order) of `L + U`, with the
    /// original (row, column) of `J` it is loaded from: `(new row, new
    /// column, original row, original column)`.
    load: Vec<(u32, u32, u32, u32)>,
    /// The factors in the new order, dense storage: `a[i * N + j]`; only
    /// the structural positions are ever written or read.
    a: Vec<f64>,
}

impl<const N: usize> SparseLu<N> {
    /// The analysis for a Jacobian whose structural nonzeros are
    /// `pattern` (row, column pairs; repetitions and out-of-range pairs
    /// are ignored). Allocates; the factorizations after it do not.
    pub(crate) fn new(pattern: impl IntoIterator<Item = (usize, usize)>) -> Self {
        assert!(N <= WORK, "the sparse LU indexes its factors by u8");
        // Symmetrized pattern with the diagonal.
        let mut adj = vec![false; N * N];
        for (i, j) in pattern {
            if i < N && j < N {
                adj[i * N + j] = true;
                adj[j * N + i] = true;
            }
        }
        for i in 0..N {
            adj[i * N + i] = true;
        }
        // Minimum degree on the elimination graph (ties: lowest index),
        // filling in each eliminated node's neighbours as a clique.
        let mut graph = adj.clone();
        let mut done = [false; N];
        let mut order = [0usize; N];
        for slot in order.iter_mut() {
            let degree = |v: usize| {
                (0..N)
                    .filter(|&w| w != v && !done[w] && graph[v * N + w])
                    .count()
            };
            let v = (0..N)
                .filter(|&v| !done[v])
                .min_by_key(|&v| degree(v))
                .expect("a node is left");
            let neighbours: Vec<usize> = (0..N)
                .filter(|&w| w != v && !done[w] && graph[v * N + w])
                .collect();
            for &p in &neighbours {
                for &q in &neighbours {
                    graph[p * N + q] = true;
                }
            }
            done[v] = true;
            *slot = v;
        }
        let mut position = [0usize; N];
        for (k, &v) in order.iter().enumerate() {
            position[v] = k;
        }
        // Symbolic factorization in the new order: the filled pattern
        // (symmetric, since the eliminated graph is).
        let mut filled = vec![false; N * N];
        for i in 0..N {
            for j in 0..N {
                if adj[order[i] * N + order[j]] {
                    filled[i * N + j] = true;
                }
            }
        }
        for k in 0..N {
            let below: Vec<usize> = (k + 1..N).filter(|&i| filled[i * N + k]).collect();
            for &p in &below {
                for &q in &below {
                    filled[p * N + q] = true;
                }
            }
        }
        let (mut row_span, mut rows, mut col_span, mut cols) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for k in 0..N {
            let r0 = rows.len();
            rows.extend((k + 1..N).filter(|&i| filled[i * N + k]));
            row_span.push((r0, rows.len()));
            let c0 = cols.len();
            cols.extend((k + 1..N).filter(|&j| filled[k * N + j]));
            col_span.push((c0, cols.len()));
        }
        let mut load = Vec::new();
        for i in 0..N {
            for j in 0..N {
                if filled[i * N + j] {
                    load.push((i as u32, j as u32, order[i] as u32, order[j] as u32));
                }
            }
        }
        let lower_end = std::array::from_fn(|k| row_span[k].1 as u32);
        let upper_end = std::array::from_fn(|k| col_span[k].1 as u32);
        Self {
            order,
            lower: rows.iter().map(|&i| (0.0, i as u8)).collect(),
            upper: cols.iter().map(|&j| (0.0, j as u8)).collect(),
            lower_end,
            upper_end,
            inverse_diagonal: [0.0; N],
            row_span,
            rows,
            col_span,
            cols,
            load,
            a: vec![0.0; N * N],
        }
    }

    /// Structural nonzeros of `L + U` (the fill included).
    #[cfg(test)]
    pub(crate) fn factor_entries(&self) -> usize {
        self.load.len()
    }

    /// Factors `diagonal I - jacobian` with the analysis' static pivots;
    /// `false` if a pivot is not finite or below [`PIVOT_THRESHOLD`] of
    /// its column (then nothing usable is held). Entries of `jacobian`
    /// outside the pattern given to [`SparseLu::new`] are ignored: they
    /// must be zero.
    pub(crate) fn refactor_shifted(
        &mut self,
        jacobian: &SMatrix<f64, N, N>,
        diagonal: f64,
    ) -> bool {
        let a = &mut self.a;
        for &(i, j, oi, oj) in &self.load {
            let v = -jacobian[(oi as usize, oj as usize)];
            a[i as usize * N + j as usize] = if i == j { v + diagonal } else { v };
        }
        for k in 0..N {
            let (r0, r1) = self.row_span[k];
            let (c0, c1) = self.col_span[k];
            let pivot = a[k * N + k];
            let mut column_max = pivot.abs();
            for &i in &self.rows[r0..r1] {
                column_max = column_max.max(a[i * N + k].abs());
            }
            if !(pivot.is_finite()
                && pivot.abs() > PIVOT_THRESHOLD * column_max
                && column_max.is_finite())
            {
                return false;
            }
            let inverse = 1.0 / pivot;
            self.inverse_diagonal[k] = inverse;
            let cols = &self.cols[c0..c1];
            for (&j, u) in cols.iter().zip(&mut self.upper[c0..c1]) {
                u.0 = a[k * N + j];
            }
            let (above, below) = a.split_at_mut((k + 1) * N);
            let pivot_row = &above[k * N..];
            for (&i, l) in self.rows[r0..r1].iter().zip(&mut self.lower[r0..r1]) {
                let row = &mut below[(i - k - 1) * N..(i - k) * N];
                let m = row[k] * inverse;
                l.0 = m;
                for &j in cols {
                    row[j] -= m * pivot_row[j];
                }
            }
        }
        true
    }

    /// Whether every entry of `jacobian` at a structural position of the
    /// factors is finite (the others must be zero, see
    /// [`SparseLu::refactor_shifted`]): the check of a step's Jacobian
    /// over its pattern instead of all `N^2` entries.
    pub(crate) fn finite_on_pattern(&self, jacobian: &SMatrix<f64, N, N>) -> bool {
        self.load.iter().fold(true, |ok, &(_, _, oi, oj)| {
            ok & jacobian[(oi as usize, oj as usize)].is_finite()
        })
    }

    /// Solves `A x = b` in place with the last successful factorization.
    pub(crate) fn solve_array(&self, b: &mut [f64; N]) {
        let mut y = [0.0; WORK];
        for (yk, &o) in y.iter_mut().zip(&self.order) {
            *yk = b[o];
        }
        let mut start = 0;
        for (k, &end) in self.lower_end.iter().enumerate() {
            let yk = y[k];
            for &(l, i) in &self.lower[start..end as usize] {
                y[usize::from(i)] -= l * yk;
            }
            start = end as usize;
        }
        for k in (0..N).rev() {
            let (c0, c1) = (
                if k == 0 { 0 } else { self.upper_end[k - 1] },
                self.upper_end[k],
            );
            let mut s = y[k];
            for &(u, j) in &self.upper[c0 as usize..c1 as usize] {
                s -= u * y[usize::from(j)];
            }
            y[k] = s * self.inverse_diagonal[k];
        }
        for (&yk, &o) in y.iter().zip(&self.order) {
            b[o] = yk;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::lu::Lu;

    /// A deterministic pseudo-random sequence in [-1, 1) (a 64-bit LCG).
    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    /// On random sparse matrices (15 % of entries, off-diagonal entries up
    /// to 25 times the shift: far from diagonally dominant, so the static
    /// pivots grow the entries), the sparse factorization's solution
    /// solves the system to within 1e-9 of the matrix's scale (residual
    /// against the matrix itself, an independent check; a wrong fill or
    /// order gives residuals of order one) and agrees with the dense
    /// partial-pivoting LU.
    #[test]
    fn solves_random_sparse_systems() {
        const N: usize = 20;
        let mut seed = 7;
        for trial in 0..50 {
            let mut j = SMatrix::<f64, N, N>::zeros();
            let mut pattern = Vec::new();
            for r in 0..N {
                for c in 0..N {
                    if r != c && lcg(&mut seed).abs() < 0.15 {
                        j[(r, c)] = lcg(&mut seed) * 10f64.powi(trial % 5);
                        pattern.push((r, c));
                    }
                }
                j[(r, r)] = -lcg(&mut seed).abs() * 100.0;
                pattern.push((r, r));
            }
            let shift = 400.0;
            let mut sparse = SparseLu::<N>::new(pattern);
            assert!(sparse.refactor_shifted(&j, shift), "trial {trial}");
            let mut dense = Lu::<N>::new();
            assert!(dense.refactor_shifted(&j, shift));
            let b: [f64; N] = std::array::from_fn(|_| lcg(&mut seed));
            let (mut xs, mut xd) = (b, b);
            sparse.solve_array(&mut xs);
            dense.solve_array(&mut xd);
            let a = SMatrix::<f64, N, N>::identity() * shift - j;
            let residual =
                a * nalgebra::SVector::<f64, N>::from(xs) - nalgebra::SVector::<f64, N>::from(b);
            let scale = a.abs().max() * xs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(
                residual.amax() < 1e-9 * scale,
                "trial {trial}: residual {}",
                residual.amax()
            );
            for k in 0..N {
                assert!(
                    (xs[k] - xd[k]).abs() < 1e-8 * xd[k].abs().max(1e-3),
                    "trial {trial} k {k}"
                );
            }
        }
    }

    /// A fill-reducing order: an arrow matrix (dense last row and column)
    /// eliminated in the natural order with the arrow's head first would
    /// fill completely; minimum degree eliminates the head last and keeps
    /// the factors as sparse as the matrix (3N - 2 entries).
    #[test]
    fn minimum_degree_avoids_the_arrow_fill() {
        const N: usize = 12;
        let pattern = (0..N).flat_map(|i| [(0, i), (i, 0), (i, i)]);
        let lu = SparseLu::<N>::new(pattern);
        assert_eq!(lu.factor_entries(), 3 * N - 2);
    }

    /// A zero pivot in the static order (a structurally present but
    /// numerically singular 2 x 2 block) is refused, not divided by.
    #[test]
    fn refuses_a_vanishing_static_pivot() {
        const N: usize = 2;
        let mut j = SMatrix::<f64, N, N>::zeros();
        // c I - J = [[0, 1], [1, 0]] for c = 1: static pivots fail,
        // partial pivoting would not.
        j[(0, 0)] = 1.0;
        j[(1, 1)] = 1.0;
        j[(0, 1)] = -1.0;
        j[(1, 0)] = -1.0;
        let mut lu = SparseLu::<N>::new([(0, 0), (0, 1), (1, 0), (1, 1)]);
        assert!(!lu.refactor_shifted(&j, 1.0));
    }
}
