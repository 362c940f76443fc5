//! The bond graph as data: named elements with their laws, and named bonds
//! between them with a power direction (the half-arrow points from `from`
//! to `to`).
//!
//! Sign conventions (Karnopp, Margolis & Rosenberg, *System Dynamics*,
//! ch. 3-5): power `e f` is positive in the bond's direction. Bonds of
//! I, C and R elements point into them, bonds of sources point out of
//! them (checked by [`BondGraph::check_structure`]). A TF or GY has one
//! bond in (port 1) and one out (port 2): TF `e1 = m e2, f2 = m f1`;
//! GY `e1 = r f2, e2 = r f1`. At a 0-junction the signed flows sum to
//! zero, at a 1-junction the signed efforts, with `+` for bonds into the
//! junction.

use std::collections::hash_map::DefaultHasher;
use std::collections::HashMap;
use std::fmt;
use std::hash::BuildHasherDefault;
use std::sync::Arc;

use super::law::{Constant, FieldLaw, Law, Linear, VectorLaw};
use super::BondGraphError;

/// An argument of a law, bound by name when the graph is built and
/// resolved to a state or input index when it is compiled.
#[derive(Clone, Debug, PartialEq)]
pub enum Arg {
    /// The element's own causal input: its energy variable for I and C,
    /// the flow (resistance form) or effort (conductance form) for R.
    Own,
    /// The energy variable of port `port` of storage element `element`.
    State {
        /// Storage element's name.
        element: String,
        /// Port (0 for a one-port I or C).
        port: usize,
    },
    /// External input number `k` (e.g. a command voltage).
    Input(usize),
}

impl Arg {
    /// The energy variable of the one-port storage element `element`.
    pub fn state(element: impl Into<String>) -> Self {
        Arg::State {
            element: element.into(),
            port: 0,
        }
    }
}

/// A law with its arguments.
#[derive(Clone)]
pub struct Expr {
    /// The law.
    pub law: Arc<dyn Law>,
    /// Its arguments, in the law's order.
    pub args: Vec<Arg>,
}

impl fmt::Debug for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{:?}", self.law.describe(), self.args)
    }
}

impl Expr {
    /// `law(args)`.
    pub fn new(law: impl Law + 'static, args: Vec<Arg>) -> Self {
        Self {
            law: Arc::new(law),
            args,
        }
    }
    /// A constant (no arguments).
    pub fn constant(value: f64) -> Self {
        Self::new(Constant(value), Vec::new())
    }
    /// `k * own`: a linear storage or resistance law.
    pub fn linear(k: f64) -> Self {
        Self::new(Linear(k), vec![Arg::Own])
    }
}

/// Which form an R element's law takes, which decides the causality it
/// accepts: a linear R accepts both.
#[derive(Clone, Debug)]
pub enum Resistance {
    /// `e = R f` (and `f = e / R`).
    Linear(f64),
    /// `e = phi(f, ...)`: needs the flow as input ([`Arg::Own`] = flow).
    Effort(Expr),
    /// `f = phi(e, ...)`: needs the effort as input ([`Arg::Own`] = effort).
    Flow(Expr),
}

/// The kind of an element, with its law.
#[derive(Clone, Debug)]
pub enum Kind {
    /// Effort source `e = law(args)` (modulated when it has arguments).
    Se(Expr),
    /// Flow source `f = law(args)`.
    Sf(Expr),
    /// Inertia: `f = law(p, ...)`, state `p` with `p' = e`.
    I(Expr),
    /// Capacitance: `e = law(q, ...)`, state `q` with `q' = f`.
    C(Expr),
    /// Resistance.
    R(Resistance),
    /// Transformer with modulus `m = law(args)`.
    Tf(Expr),
    /// Gyrator with modulus `r = law(args)`.
    Gy(Expr),
    /// 0-junction (common effort).
    Zero,
    /// 1-junction (common flow).
    One,
    /// Multiport inertia field: `f = Phi(p)` over its ports, in bond order.
    IField(Arc<dyn FieldLaw>),
    /// Multiport capacitance field: `e = Phi(q)`.
    CField(Arc<dyn FieldLaw>),
}

impl fmt::Debug for dyn FieldLaw {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.describe())
    }
}

impl Kind {
    /// The element's type word (`Se`, `Sf`, `I`, `C`, `R`, `TF`, `GY`,
    /// `0`, `1`, `IF`, `CF`).
    pub fn word(&self) -> &'static str {
        match self {
            Kind::Se(_) => "Se",
            Kind::Sf(_) => "Sf",
            Kind::I(_) => "I",
            Kind::C(_) => "C",
            Kind::R(_) => "R",
            Kind::Tf(_) => "TF",
            Kind::Gy(_) => "GY",
            Kind::Zero => "0",
            Kind::One => "1",
            Kind::IField(_) => "IF",
            Kind::CField(_) => "CF",
        }
    }

    /// Number of energy variables (states) the element stores.
    pub fn states(&self) -> usize {
        match self {
            Kind::I(_) | Kind::C(_) => 1,
            Kind::IField(l) | Kind::CField(l) => l.ports(),
            _ => 0,
        }
    }
}

/// A named element.
#[derive(Clone, Debug)]
pub struct Element {
    /// Unique name.
    pub name: String,
    /// Kind and law.
    pub kind: Kind,
}

/// A bond: power positive from `from` to `to`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Bond {
    /// Unique name.
    pub name: String,
    /// Index of the element at the tail.
    pub from: usize,
    /// Index of the element at the head (the half-arrow).
    pub to: usize,
}

/// Names to indices. Hashed with fixed keys (`DefaultHasher`, SipHash):
/// the standard `RandomState` draws its keys from a thread-local, whose
/// dynamic-TLS block glibc keeps for the thread's life after the FMU's
/// library is unloaded (memcheck counts it as still reachable), and
/// element names are no attacker's input.
pub(super) type FixedMap<K, V> = HashMap<K, V, BuildHasherDefault<DefaultHasher>>;
type NameMap = FixedMap<String, usize>;

/// A bond graph under construction or ready to compile.
#[derive(Clone, Debug, Default)]
pub struct BondGraph {
    elements: Vec<Element>,
    bonds: Vec<Bond>,
    by_name: NameMap,
    bond_names: NameMap,
    inputs: usize,
    shared: Vec<(&'static str, SharedLaw)>,
}

/// A vector law shared by the elements of one graph
/// ([`BondGraph::shared_law`]).
#[derive(Clone)]
struct SharedLaw(Arc<dyn VectorLaw>);

impl fmt::Debug for SharedLaw {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("SharedLaw")
    }
}

impl BondGraph {
    /// The vector law `name` of this graph, made by `make` on its first
    /// use: the elements that read one law with the same arguments share
    /// its evaluation on the tape, which groups the entries of a vector
    /// law by its identity (a body's rotation matrix, evaluated once for
    /// all its coordinate transforms). Per graph, not per process: a
    /// process-wide static would keep its allocation after the FMU's
    /// library is unloaded (a leak under valgrind's memcheck).
    pub fn shared_law(
        &mut self,
        name: &'static str,
        make: fn() -> Arc<dyn VectorLaw>,
    ) -> Arc<dyn VectorLaw> {
        if let Some((_, law)) = self.shared.iter().find(|(n, _)| *n == name) {
            return law.0.clone();
        }
        let law = make();
        self.shared.push((name, SharedLaw(law.clone())));
        law
    }

    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds an element; its name must be new.
    pub fn add(&mut self, name: impl Into<String>, kind: Kind) -> Result<usize, BondGraphError> {
        let name = name.into();
        if self.by_name.contains_key(&name) {
            return Err(BondGraphError::DuplicateElement(name));
        }
        let inputs = match &kind {
            Kind::Se(e) | Kind::Sf(e) | Kind::I(e) | Kind::C(e) | Kind::Tf(e) | Kind::Gy(e) => {
                e.args.clone()
            }
            Kind::R(Resistance::Effort(e) | Resistance::Flow(e)) => e.args.clone(),
            _ => Vec::new(),
        };
        for a in inputs {
            if let Arg::Input(k) = a {
                self.inputs = self.inputs.max(k + 1);
            }
        }
        let index = self.elements.len();
        self.by_name.insert(name.clone(), index);
        self.elements.push(Element { name, kind });
        Ok(index)
    }

    /// Adds a bond from element `from` to element `to` (by name); the bond
    /// name must be new.
    pub fn bond(
        &mut self,
        name: impl Into<String>,
        from: &str,
        to: &str,
    ) -> Result<usize, BondGraphError> {
        let name = name.into();
        if self.bond_names.contains_key(&name) {
            return Err(BondGraphError::DuplicateBond(name));
        }
        let lookup = |n: &str| {
            self.by_name
                .get(n)
                .copied()
                .ok_or_else(|| BondGraphError::UnknownElement {
                    bond: name.clone(),
                    element: n.to_string(),
                })
        };
        let (from, to) = (lookup(from)?, lookup(to)?);
        let index = self.bonds.len();
        self.bond_names.insert(name.clone(), index);
        self.bonds.push(Bond { name, from, to });
        Ok(index)
    }

    /// Adds a bond named `"{from}->{to}"`.
    pub fn connect(&mut self, from: &str, to: &str) -> Result<usize, BondGraphError> {
        self.bond(format!("{from}->{to}"), from, to)
    }

    /// The elements, in insertion order.
    pub fn elements(&self) -> &[Element] {
        &self.elements
    }

    /// The bonds, in insertion order.
    pub fn bonds(&self) -> &[Bond] {
        &self.bonds
    }

    /// Index of the element named `name`.
    pub fn element_index(&self, name: &str) -> Option<usize> {
        self.by_name.get(name).copied()
    }

    /// Index of the bond named `name`.
    pub fn bond_index(&self, name: &str) -> Option<usize> {
        self.bond_names.get(name).copied()
    }

    /// Number of external inputs the laws refer to (largest index + 1).
    pub fn inputs(&self) -> usize {
        self.inputs
    }

    /// The bonds at element `e`, in insertion order (a field's ports).
    pub fn bonds_at(&self, e: usize) -> Vec<usize> {
        (0..self.bonds.len())
            .filter(|&b| self.bonds[b].from == e || self.bonds[b].to == e)
            .collect()
    }

    /// Checks the port counts and power directions of the conventions
    /// above, naming the element and bond that break them.
    pub fn check_structure(&self) -> Result<(), BondGraphError> {
        for (e, el) in self.elements.iter().enumerate() {
            let at = self.bonds_at(e);
            let wrong = |bond: usize, rule: &str| BondGraphError::Structure {
                element: el.name.clone(),
                bond: Some(self.bonds[bond].name.clone()),
                rule: rule.to_string(),
            };
            let count = |want: usize| -> Result<(), BondGraphError> {
                if at.len() == want {
                    Ok(())
                } else {
                    Err(BondGraphError::Structure {
                        element: el.name.clone(),
                        bond: None,
                        rule: format!(
                            "a {} element has {want} bond(s), found {}",
                            el.kind.word(),
                            at.len()
                        ),
                    })
                }
            };
            match &el.kind {
                Kind::Se(_) | Kind::Sf(_) => {
                    count(1)?;
                    if self.bonds[at[0]].from != e {
                        return Err(wrong(at[0], "a source's bond points away from it"));
                    }
                }
                Kind::I(_) | Kind::C(_) | Kind::R(_) => {
                    count(1)?;
                    if self.bonds[at[0]].to != e {
                        return Err(wrong(at[0], "a storage or R element's bond points into it"));
                    }
                }
                Kind::Tf(_) | Kind::Gy(_) => {
                    count(2)?;
                    let ins = at.iter().filter(|&&b| self.bonds[b].to == e).count();
                    if ins != 1 || self.bonds[at[0]].from == self.bonds[at[0]].to {
                        return Err(wrong(at[0], "a TF or GY has one bond in and one out"));
                    }
                }
                Kind::IField(l) | Kind::CField(l) => {
                    count(l.ports())?;
                    if let Some(&b) = at.iter().find(|&&b| self.bonds[b].to != e) {
                        return Err(wrong(b, "a field's bonds point into it"));
                    }
                }
                // A junction with one bond is a free end: no effort on a
                // 1-junction (no force on an unloaded point), no flow on
                // a 0-junction.
                Kind::Zero | Kind::One => {
                    if at.is_empty() {
                        return Err(BondGraphError::Structure {
                            element: el.name.clone(),
                            bond: None,
                            rule: "a junction has at least 1 bond".to_string(),
                        });
                    }
                }
            }
            if let Some(&b) = at.iter().find(|&&b| self.bonds[b].from == self.bonds[b].to) {
                return Err(wrong(b, "a bond joins two different elements"));
            }
        }
        Ok(())
    }

    /// The bond into a TF/GY (port 1) and the one out of it (port 2).
    pub(crate) fn two_port(&self, e: usize) -> (usize, usize) {
        let at = self.bonds_at(e);
        if self.bonds[at[0]].to == e {
            (at[0], at[1])
        } else {
            (at[1], at[0])
        }
    }
}
