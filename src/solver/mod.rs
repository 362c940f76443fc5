//! Stiff ODE integration (placeholder: implemented in the solver work).
