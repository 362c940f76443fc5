//! Constitutive laws of bond-graph elements: scalar functions of a few
//! arguments that return their value *and* their partial derivatives, so
//! the evaluator can propagate exact gradients along the causal schedule
//! (forward-mode differentiation at the level of elements, see
//! [`super::equations`]).
//!
//! Why hand-written rather than a dual-number crate: a law is called
//! through a trait object (the graph is built at run time, from code or
//! from a text file), and generic methods are not object safe; a law that
//! reports its own partials keeps the trait object-safe and costs one call
//! per law and evaluation.

use std::fmt;
use std::sync::Arc;

/// A scalar constitutive law `y = phi(a_0, ..., a_{k-1})`.
pub trait Law: Send + Sync {
    /// Writes `d phi / d a_j` into `partials[j]` (`partials.len() ==
    /// args.len()`) and returns `phi(args)`.
    fn eval(&self, args: &[f64], partials: &mut [f64]) -> f64;

    /// `integral_0^x phi(s) ds` for a one-argument storage law (the stored
    /// energy as a function of the energy variable); `None` when unknown.
    fn energy(&self, x: f64) -> Option<f64> {
        let _ = x;
        None
    }

    /// A short description for messages and the DOT export.
    fn describe(&self) -> String;

    /// The law's affine form `y = c + sum_j k_j a_j` as `(c, [k_j])`,
    /// when it has one; the compiled tape ([`super::tape`]) then folds
    /// it into a weighted sum instead of calling it. Default: none.
    fn affine(&self) -> Option<(f64, Vec<f64>)> {
        None
    }

    /// When the law is output `k` of a [`VectorLaw`] (an entry of a
    /// rotation matrix, say), that law and `k`: the compiled tape
    /// evaluates the vector law once per distinct argument list and
    /// shares it between its entries (common-subexpression elimination).
    /// Default: none.
    fn entry_of(&self) -> Option<(Arc<dyn VectorLaw>, usize)> {
        None
    }
}

/// A function of a few arguments with several outputs that share their
/// work (the nine entries of a rotation matrix share three `sin_cos`),
/// evaluated once with all its partials; single entries become laws
/// through [`Entry`].
pub trait VectorLaw: Send + Sync {
    /// Number of outputs.
    fn outputs(&self) -> usize;
    /// Number of arguments.
    fn arity(&self) -> usize;
    /// Writes output `k` into `values[k]` and `d values[k] / d args[j]`
    /// into `partials[k * arity + j]`.
    fn eval(&self, args: &[f64], values: &mut [f64], partials: &mut [f64]);
    /// The outputs alone, for evaluations that need no derivative (the
    /// right-hand side): `partials` is scratch space of the size
    /// [`VectorLaw::eval`] writes. Default: [`VectorLaw::eval`]; a law
    /// whose partials cost more than its values overrides it.
    fn values(&self, args: &[f64], values: &mut [f64], partials: &mut [f64]) {
        self.eval(args, values, partials);
    }
    /// A short description of output `k`.
    fn describe(&self, k: usize) -> String;
}

/// Output `k` of a [`VectorLaw`] as a scalar [`Law`]. Its own
/// [`Law::eval`] evaluates the whole vector law (allocating its buffers):
/// the compiled tape does not call it, it shares one evaluation between
/// the entries (see [`Law::entry_of`]).
#[derive(Clone)]
pub struct Entry {
    law: Arc<dyn VectorLaw>,
    k: usize,
}

impl Entry {
    /// Output `k` of `law`; `None` unless `k < law.outputs()`.
    pub fn new(law: Arc<dyn VectorLaw>, k: usize) -> Option<Self> {
        (k < law.outputs()).then_some(Self { law, k })
    }
}

impl Law for Entry {
    fn eval(&self, args: &[f64], partials: &mut [f64]) -> f64 {
        let (n, a) = (self.law.outputs(), self.law.arity());
        let mut values = vec![0.0; n];
        let mut all = vec![0.0; n * a];
        self.law.eval(args, &mut values, &mut all);
        partials.copy_from_slice(&all[self.k * a..(self.k + 1) * a]);
        values[self.k]
    }
    fn describe(&self) -> String {
        self.law.describe(self.k)
    }
    fn entry_of(&self) -> Option<(Arc<dyn VectorLaw>, usize)> {
        Some((self.law.clone(), self.k))
    }
}

/// `y = k a_0`: a linear law (an inertia `f = p / m` is `Linear(1/m)`, a
/// spring `e = q / C` is `Linear(1/C)`, a resistance `e = R f` is
/// `Linear(R)`, a constant modulus is `Linear` of nothing, see
/// [`Constant`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linear(pub f64);

impl Law for Linear {
    fn eval(&self, args: &[f64], partials: &mut [f64]) -> f64 {
        partials[0] = self.0;
        self.0 * args[0]
    }
    fn energy(&self, x: f64) -> Option<f64> {
        Some(0.5 * self.0 * x * x)
    }
    fn describe(&self) -> String {
        format!("{}", self.0)
    }
    fn affine(&self) -> Option<(f64, Vec<f64>)> {
        Some((0.0, vec![self.0]))
    }
}

/// `y = sum_j k_j a_j`: a weighted sum of the arguments (the modulus
/// `m w_i = m (J^-1 L)_i` of the Euler junction structure, say).
#[derive(Clone, Debug, PartialEq)]
pub struct Weighted(pub Vec<f64>);

impl Law for Weighted {
    fn eval(&self, args: &[f64], partials: &mut [f64]) -> f64 {
        partials.copy_from_slice(&self.0);
        self.0.iter().zip(args).map(|(k, a)| k * a).sum()
    }
    fn describe(&self) -> String {
        format!("weighted sum {:?}", self.0)
    }
    fn affine(&self) -> Option<(f64, Vec<f64>)> {
        Some((0.0, self.0.clone()))
    }
}

/// `y = c`: a constant (an unmodulated source or modulus; no arguments).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constant(pub f64);

impl Law for Constant {
    fn eval(&self, _args: &[f64], _partials: &mut [f64]) -> f64 {
        self.0
    }
    fn describe(&self) -> String {
        format!("{}", self.0)
    }
    fn affine(&self) -> Option<(f64, Vec<f64>)> {
        Some((self.0, Vec::new()))
    }
}

/// The signature of a closure law: value from the arguments, partials
/// written into the slice.
pub type LawFn = dyn Fn(&[f64], &mut [f64]) -> f64 + Send + Sync;

/// A nonlinear law given as a closure (with an optional energy function
/// for storage laws).
#[derive(Clone)]
pub struct FnLaw {
    name: String,
    f: Arc<LawFn>,
    energy: Option<Arc<dyn Fn(f64) -> f64 + Send + Sync>>,
}

impl FnLaw {
    /// A law named `name` (shown in messages and drawings) computing `f`.
    pub fn new(
        name: impl Into<String>,
        f: impl Fn(&[f64], &mut [f64]) -> f64 + Send + Sync + 'static,
    ) -> Self {
        Self {
            name: name.into(),
            f: Arc::new(f),
            energy: None,
        }
    }

    /// Adds the stored energy `integral_0^x phi` of a one-argument storage
    /// law.
    pub fn with_energy(mut self, energy: impl Fn(f64) -> f64 + Send + Sync + 'static) -> Self {
        self.energy = Some(Arc::new(energy));
        self
    }
}

impl fmt::Debug for FnLaw {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "FnLaw({})", self.name)
    }
}

impl Law for FnLaw {
    fn eval(&self, args: &[f64], partials: &mut [f64]) -> f64 {
        (self.f)(args, partials)
    }
    fn energy(&self, x: f64) -> Option<f64> {
        self.energy.as_ref().map(|e| e(x))
    }
    fn describe(&self) -> String {
        self.name.clone()
    }
}

/// `y = c a_0 |a_0|`: the quadratic law of rotor thrust and aerodynamic
/// drag (bond-graph paper eqs. 4-5), with a separate coefficient for `a_0 < 0` (thrust
/// asymmetry).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignedSquare {
    /// Coefficient for `a_0 >= 0`.
    pub positive: f64,
    /// Coefficient for `a_0 < 0`.
    pub negative: f64,
}

impl Law for SignedSquare {
    fn eval(&self, args: &[f64], partials: &mut [f64]) -> f64 {
        let w = args[0];
        let c = if w >= 0.0 {
            self.positive
        } else {
            self.negative
        };
        partials[0] = 2.0 * c * w.abs();
        c * w * w.abs()
    }
    fn energy(&self, x: f64) -> Option<f64> {
        let c = if x >= 0.0 {
            self.positive
        } else {
            self.negative
        };
        Some(c * x.abs().powi(3) / 3.0)
    }
    fn describe(&self) -> String {
        if self.positive == self.negative {
            format!("{} x|x|", self.positive)
        } else {
            format!("({}|{}) x|x|", self.positive, self.negative)
        }
    }
}

/// A multiport storage law (I or C field): `y = Phi(x)` for the field's
/// `n` energy variables `x`, with its Jacobian.
pub trait FieldLaw: Send + Sync {
    /// The number of ports `n`.
    fn ports(&self) -> usize;
    /// Writes `Phi(x)` into `y` and `dPhi_i/dx_j` into `jac[i * n + j]`.
    fn eval(&self, x: &[f64], y: &mut [f64], jac: &mut [f64]);
    /// The stored energy at `x`, if known.
    fn energy(&self, x: &[f64]) -> Option<f64>;
    /// A short description.
    fn describe(&self) -> String;
    /// The field's matrix `M` (row-major `n x n`) when it is linear,
    /// `y = M x`: the compiled tape then folds each port into a weighted
    /// sum of the states. Default: none.
    fn matrix(&self) -> Option<&[f64]> {
        None
    }
}

/// A linear field `y = M x` with `M` symmetric (an I field's inverse mass
/// matrix, a C field's stiffness matrix); energy `x^T M x / 2`.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearField {
    n: usize,
    /// Row-major `n x n`.
    m: Vec<f64>,
}

impl LinearField {
    /// `m` row-major `n x n`; `None` unless it is square and symmetric.
    pub fn new(n: usize, m: Vec<f64>) -> Option<Self> {
        if m.len() != n * n || m.iter().any(|v| !v.is_finite()) {
            return None;
        }
        for i in 0..n {
            for j in 0..i {
                let (a, b) = (m[i * n + j], m[j * n + i]);
                if (a - b).abs() > 1e-12 * (a.abs() + b.abs()) {
                    return None;
                }
            }
        }
        Some(Self { n, m })
    }
}

impl FieldLaw for LinearField {
    fn ports(&self) -> usize {
        self.n
    }
    fn eval(&self, x: &[f64], y: &mut [f64], jac: &mut [f64]) {
        jac.copy_from_slice(&self.m);
        for (i, yi) in y.iter_mut().enumerate() {
            *yi = (0..self.n).map(|j| self.m[i * self.n + j] * x[j]).sum();
        }
    }
    fn energy(&self, x: &[f64]) -> Option<f64> {
        let mut e = 0.0;
        for i in 0..self.n {
            for j in 0..self.n {
                e += 0.5 * x[i] * self.m[i * self.n + j] * x[j];
            }
        }
        Some(e)
    }
    fn describe(&self) -> String {
        format!("linear {}-port", self.n)
    }
    fn matrix(&self) -> Option<&[f64]> {
        Some(&self.m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_square_partial_matches_central_difference() {
        let law = SignedSquare {
            positive: 1.2e-5,
            negative: 6.8e-6,
        };
        for w in [-150.0, -1.0, 0.3, 160.0] {
            let mut d = [0.0];
            law.eval(&[w], &mut d);
            let h = 1e-6 * (1.0 + f64::abs(w));
            let (mut s0, mut s1) = ([0.0], [0.0]);
            let fd = (law.eval(&[w + h], &mut s0) - law.eval(&[w - h], &mut s1)) / (2.0 * h);
            assert!((d[0] - fd).abs() <= 1e-8 * fd.abs().max(1e-9), "{w}");
        }
    }

    #[test]
    fn linear_field_rejects_asymmetric_matrices() {
        assert!(LinearField::new(2, vec![1.0, 2.0, 3.0, 4.0]).is_none());
        assert!(LinearField::new(2, vec![1.0, 2.0, 2.0]).is_none());
        let f = LinearField::new(2, vec![2.0, 1.0, 1.0, 3.0]).unwrap();
        // x^T M x / 2 at (1, 1) = (2 + 1 + 1 + 3) / 2.
        assert_eq!(f.energy(&[1.0, 1.0]), Some(3.5));
    }
}
