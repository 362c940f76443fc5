//! Causality assignment by the sequential causality assignment procedure
//! (SCAP; Karnopp, Margolis & Rosenberg, *System Dynamics*, sect. 5.2):
//!
//! 1. each source (and each R whose law has only one form) gets its
//!    required causality, propagated through the junctions, TFs and GYs;
//! 2. each storage element gets integral causality (I receives effort,
//!    C receives flow), propagated; one already forced the other way is a
//!    *differential causality*;
//! 3. each R still open gets a causality chosen arbitrarily (resistance
//!    form), propagated; such a choice marks a possible algebraic loop,
//!    which the equation compiler confirms or not ([`super::equations`]);
//! 4. any bond still open (a junction structure with no storage to fix
//!    it) is chosen arbitrarily too.
//!
//! A junction or two-port whose rule cannot be met is a *causal conflict*.
//! Every problem is reported with the element and the bond where it shows.

use super::graph::{BondGraph, Kind, Resistance};
use super::{BondGraphError, CausalIssue};

/// The causality of every bond: which of its two elements receives the
/// effort (the end that carries the causal stroke).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Causality {
    /// Per bond, the index of the element that receives the effort.
    pub effort_receiver: Vec<usize>,
    /// Elements and bonds whose causality was chosen arbitrarily in steps
    /// 3-4 (names), in the order chosen.
    pub arbitrary: Vec<String>,
}

impl Causality {
    /// Whether element `e` receives the effort on bond `b`.
    pub fn receives_effort(&self, e: usize, b: usize) -> bool {
        self.effort_receiver[b] == e
    }
}

struct Scap<'a> {
    g: &'a BondGraph,
    receiver: Vec<Option<usize>>,
    at: Vec<Vec<usize>>,
    issues: Vec<CausalIssue>,
}

impl Scap<'_> {
    fn other(&self, b: usize, e: usize) -> usize {
        let bond = &self.g.bonds()[b];
        if bond.from == e {
            bond.to
        } else {
            bond.from
        }
    }

    fn conflict(&mut self, e: usize, b: usize) {
        self.issues.push(CausalIssue::Conflict {
            element: self.g.elements()[e].name.clone(),
            bond: self.g.bonds()[b].name.clone(),
        });
    }

    /// Sets element `rec` to receive effort on bond `b`, on behalf of
    /// element `cause`'s rule, then propagates; a contradiction is a
    /// conflict at `cause`.
    fn set(&mut self, b: usize, rec: usize, cause: usize) {
        match self.receiver[b] {
            Some(r) if r == rec => {}
            Some(_) => self.conflict(cause, b),
            None => {
                self.receiver[b] = Some(rec);
                let bond = &self.g.bonds()[b];
                let (from, to) = (bond.from, bond.to);
                self.propagate(from);
                self.propagate(to);
            }
        }
    }

    /// Applies the causal rule of a junction, TF or GY given what is set.
    fn propagate(&mut self, e: usize) {
        let bonds = self.at[e].clone();
        match self.g.elements()[e].kind {
            Kind::Zero | Kind::One => {
                // 0: exactly one bond gives the junction its effort;
                // 1: exactly one bond takes effort from it (gives flow).
                let zero = matches!(self.g.elements()[e].kind, Kind::Zero);
                let is_strong = |s: &Self, b: usize| s.receiver[b].map(|r| (r == e) == zero);
                let strong: Vec<usize> = bonds
                    .iter()
                    .copied()
                    .filter(|&b| is_strong(self, b) == Some(true))
                    .collect();
                let open: Vec<usize> = bonds
                    .iter()
                    .copied()
                    .filter(|&b| self.receiver[b].is_none())
                    .collect();
                if strong.len() > 1 {
                    self.conflict(e, strong[1]);
                } else if strong.len() == 1 {
                    for b in open {
                        let rec = if zero { self.other(b, e) } else { e };
                        self.set(b, rec, e);
                    }
                } else if open.len() == 1 {
                    let rec = if zero { e } else { self.other(open[0], e) };
                    self.set(open[0], rec, e);
                } else if open.is_empty() {
                    self.conflict(e, bonds[0]);
                }
            }
            Kind::Tf(_) | Kind::Gy(_) => {
                let tf = matches!(self.g.elements()[e].kind, Kind::Tf(_));
                let (b1, b2) = (bonds[0], bonds[1]);
                for (known, open) in [(b1, b2), (b2, b1)] {
                    if let Some(r) = self.receiver[known] {
                        // TF: receives effort on exactly one port;
                        // GY: on both or on neither.
                        let receives_other = (r == e) != tf;
                        let rec = if receives_other {
                            e
                        } else {
                            self.other(open, e)
                        };
                        self.set(open, rec, e);
                    }
                }
            }
            _ => {}
        }
    }
}

/// Assigns causality to every bond of `g` (which must pass
/// [`BondGraph::check_structure`]); every conflict or differential
/// causality found is returned together.
pub fn assign(g: &BondGraph) -> Result<Causality, BondGraphError> {
    g.check_structure()?;
    let n_el = g.elements().len();
    let mut s = Scap {
        g,
        receiver: vec![None; g.bonds().len()],
        at: (0..n_el).map(|e| g.bonds_at(e)).collect(),
        issues: Vec::new(),
    };
    let mut arbitrary = Vec::new();
    // Step 1: sources and one-form resistances.
    for e in 0..n_el {
        let b = match s.at[e].first() {
            Some(&b) => b,
            None => continue,
        };
        // Se imposes effort; Sf receives it; an effort-form R (e = phi(f))
        // receives flow; a flow-form R (f = phi(e)) receives effort.
        let element_receives = match &g.elements()[e].kind {
            Kind::Se(_) | Kind::R(Resistance::Effort(_)) => false,
            Kind::Sf(_) | Kind::R(Resistance::Flow(_)) => true,
            _ => continue,
        };
        let rec = if element_receives { e } else { s.other(b, e) };
        s.set(b, rec, e);
    }
    // Step 2: storage in integral causality.
    for e in 0..n_el {
        let integral_receives = match g.elements()[e].kind {
            Kind::I(_) | Kind::IField(_) => true,
            Kind::C(_) | Kind::CField(_) => false,
            _ => continue,
        };
        for b in s.at[e].clone() {
            let rec = if integral_receives { e } else { s.other(b, e) };
            match s.receiver[b] {
                Some(r) if r != rec => s.issues.push(CausalIssue::Differential {
                    element: g.elements()[e].name.clone(),
                    bond: g.bonds()[b].name.clone(),
                }),
                Some(_) => {}
                None => s.set(b, rec, e),
            }
        }
    }
    // Step 3: remaining linear R elements, resistance form (R receives
    // flow, imposes effort).
    for e in 0..n_el {
        if let Kind::R(Resistance::Linear(_)) = g.elements()[e].kind {
            let b = s.at[e][0];
            if s.receiver[b].is_none() {
                arbitrary.push(g.elements()[e].name.clone());
                let rec = s.other(b, e);
                s.set(b, rec, e);
            }
        }
    }
    // Step 4: bonds between junctions still open.
    for b in 0..g.bonds().len() {
        if s.receiver[b].is_none() {
            arbitrary.push(g.bonds()[b].name.clone());
            let to = g.bonds()[b].to;
            s.set(b, to, to);
        }
    }
    if !s.issues.is_empty() {
        let mut seen = Vec::new();
        s.issues.retain(|i| {
            let new = !seen.contains(i);
            if new {
                seen.push(i.clone());
            }
            new
        });
        return Err(BondGraphError::Causality(s.issues));
    }
    Ok(Causality {
        effort_receiver: s.receiver.into_iter().map(|r| r.unwrap_or(0)).collect(),
        arbitrary,
    })
}
