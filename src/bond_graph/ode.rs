//! Compiled bond-graph equations as an [`OdeSystem`] for the stiff
//! integrator, with the exact Jacobian of [`Equations::jacobian`] and the
//! inputs held (the co-simulation contract: piecewise-constant inputs
//! between communication points).

use std::cell::RefCell;

use nalgebra::{SMatrix, SVector};

use super::equations::{Equations, Workspace};
use crate::solver::OdeSystem;

/// `x' = f(x, u)` of a bond graph with `N` states and held inputs `u`.
pub struct GraphOde<'a, const N: usize> {
    eq: &'a Equations,
    u: &'a [f64],
    ws: RefCell<Workspace>,
}

impl<'a, const N: usize> GraphOde<'a, N> {
    /// The ODE of `eq` with inputs `u`, evaluated in `ws` (taken back by
    /// [`GraphOde::into_workspace`]). Panics unless `eq` has `N` states
    /// and `u` holds its inputs: a programming error, not a data error.
    pub fn new(eq: &'a Equations, u: &'a [f64], ws: Workspace) -> Self {
        assert_eq!(eq.states().len(), N, "state count of the graph");
        assert!(u.len() >= eq.inputs(), "inputs of the graph");
        Self {
            eq,
            u,
            ws: RefCell::new(ws),
        }
    }

    /// The workspace back.
    pub fn into_workspace(self) -> Workspace {
        self.ws.into_inner()
    }
}

impl<const N: usize> OdeSystem<N> for GraphOde<'_, N> {
    fn rhs(&self, _t: f64, x: &SVector<f64, N>) -> SVector<f64, N> {
        let mut dx = SVector::<f64, N>::zeros();
        self.eq.rates_only(
            x.as_slice(),
            self.u,
            &mut self.ws.borrow_mut(),
            dx.as_mut_slice(),
        );
        dx
    }

    /// The exact Jacobian, its structural nonzeros
    /// ([`Equations::jacobian_entries`]) written into a zero matrix.
    fn jacobian(&self, t: f64, x: &SVector<f64, N>, fx: &SVector<f64, N>) -> SMatrix<f64, N, N> {
        let mut jac = SMatrix::<f64, N, N>::zeros();
        self.jacobian_into(t, x, fx, &mut jac);
        jac
    }

    /// The structural nonzeros alone: they are the tape's supports, the
    /// same at every state, so the other entries of `jac` stay zero.
    fn jacobian_into(
        &self,
        _t: f64,
        x: &SVector<f64, N>,
        _fx: &SVector<f64, N>,
        jac: &mut SMatrix<f64, N, N>,
    ) {
        let mut ws = self.ws.borrow_mut();
        self.eq
            .jacobian_entries(x.as_slice(), self.u, &mut ws, |i, j, g| {
                if j < N {
                    jac[(i, j)] = g;
                }
            });
    }

    /// Held inputs: the system is autonomous.
    fn time_derivative(
        &self,
        _t: f64,
        _x: &SVector<f64, N>,
        _fx: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        SVector::zeros()
    }
}
