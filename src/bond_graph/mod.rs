//! A bond-graph core: elements, junctions and bonds as data
//! ([`graph`]), causality by the sequential causality assignment procedure
//! ([`causality`]), state equations with an exact Jacobian and the power on
//! every bond ([`equations`]), a TOML text format ([`text`]), Graphviz DOT
//! export ([`dot`]), reusable multibody sub-models ([`fragments`]) and the
//! TRMS of the bond-graph paper assembled from them ([`trms`]).
//!
//! The reduced plant ([`crate::plant`]) does not depend on this module;
//! the full model built here checks it (see `tests/full_trms.rs`).
//!
//! The API follows BondGraphTools' idea of a bond graph as data:
//! components with ports, bonds between ports, a constitutive relation per
//! component, and the equations derived from the graph.

pub mod causality;
pub mod dot;
pub mod equations;
pub mod fragments;

pub mod graph;
pub mod law;
pub mod ode;
pub mod tape;
pub mod text;
pub mod trms;

pub use causality::Causality;
pub use equations::{Equations, PowerAudit, Workspace};
pub use graph::{Arg, BondGraph, Expr, Kind, Resistance};
pub use ode::GraphOde;

use std::fmt;

/// A causality problem, named by element and bond.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CausalIssue {
    /// The rule of `element` cannot be met on `bond` (two efforts imposed
    /// on a 0-junction, two flows on a 1-junction, a TF given effort on
    /// both sides, a source against another source, ...).
    Conflict {
        /// Where the rule fails.
        element: String,
        /// The bond on which it fails.
        bond: String,
    },
    /// The storage element `element` is forced into derivative causality
    /// on `bond` (its state is not independent).
    Differential {
        /// The storage element.
        element: String,
        /// Its bond.
        bond: String,
    },
    /// The equations cannot be ordered: these bond variables depend on
    /// each other (an algebraic loop through R elements, or a causal loop
    /// of junctions and transformers).
    AlgebraicLoop {
        /// The elements at the loop's bonds.
        elements: Vec<String>,
        /// The loop's variables, as `bond.e` / `bond.f`.
        bonds: Vec<String>,
    },
}

impl fmt::Display for CausalIssue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CausalIssue::Conflict { element, bond } => {
                write!(f, "causal conflict at element '{element}' on bond '{bond}'")
            }
            CausalIssue::Differential { element, bond } => write!(
                f,
                "differential causality of storage element '{element}' on bond '{bond}'"
            ),
            CausalIssue::AlgebraicLoop { elements, bonds } => write!(
                f,
                "algebraic loop through [{}] on [{}]",
                elements.join(", "),
                bonds.join(", ")
            ),
        }
    }
}

/// Errors of building, checking and compiling a bond graph.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum BondGraphError {
    /// Two elements with one name.
    #[error("duplicate element name '{0}'")]
    DuplicateElement(String),
    /// Two bonds with one name.
    #[error("duplicate bond name '{0}'")]
    DuplicateBond(String),
    /// A bond refers to an element that does not exist.
    #[error("bond '{bond}' refers to unknown element '{element}'")]
    UnknownElement {
        /// The bond.
        bond: String,
        /// The missing element's name.
        element: String,
    },
    /// A law refers to a state that does not exist.
    #[error("element '{element}' refers to unknown state '{state}'")]
    UnknownState {
        /// The element whose law refers to it.
        element: String,
        /// The missing state.
        state: String,
    },
    /// A port count or power direction breaks the conventions of
    /// [`graph`].
    #[error("element '{element}'{}: {rule}", bond.as_ref().map(|b| format!(" (bond '{b}')")).unwrap_or_default())]
    Structure {
        /// The element.
        element: String,
        /// The bond, when one is at fault.
        bond: Option<String>,
        /// The rule broken.
        rule: String,
    },
    /// Causality problems, all of those found.
    #[error("{}", .0.iter().map(|i| i.to_string()).collect::<Vec<_>>().join("; "))]
    Causality(Vec<CausalIssue>),
    /// A text description could not be read.
    #[error("line {line}: {message}")]
    Text {
        /// 1-based line number.
        line: usize,
        /// What is wrong, naming the element.
        message: String,
    },
}
