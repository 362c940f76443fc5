//! Graphviz DOT export of a bond graph: the element-level picture with
//! its causal strokes, drawn with one cluster per sub-model, and the
//! word-level picture with the sub-models as nodes.
//!
//! A sub-model is the part of an element's name before its first `.`
//! (the full TRMS names its elements `beam.theta`, `main_motor.La`, ...:
//! one prefix per fragment instance, docs/model.md section 7). Elements whose
//! names have no `.` belong to no sub-model.
//!
//! Element level ([`to_dot`]): each element is a node labelled
//! `KIND:name` (junctions `0`/`1` with their name below) inside the
//! `subgraph cluster_<sub-model>` of its sub-model; each bond is an edge
//! from its tail to its head with a half-arrow (`lnormal`) at the head,
//! the power direction, and a causal stroke (`tee`) at the end whose
//! element receives the effort.
//!
//! Word level ([`to_word_dot`]): as a word bond graph draws a system
//! (Srinivasarao, Samantaray and Ghoshal draw the TRMS this way), each
//! sub-model is one node and the bonds between two sub-models are one
//! edge per power direction, labelled with how many bonds it stands for
//! and the ports they reach. Bonds inside a sub-model are not drawn.

use std::collections::BTreeMap;
use std::fmt::Write;

use super::causality::Causality;
use super::graph::{BondGraph, Kind};

fn quote(s: &str) -> String {
    let escaped = s
        .replace('\\', "\\\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n");
    format!("\"{escaped}\"")
}

/// The sub-model an element belongs to: its name up to the first `.`
/// (None for a name without one).
pub fn sub_model(element: &str) -> Option<&str> {
    element.split_once('.').map(|(prefix, _)| prefix)
}

/// The DOT text of `g`, with causal strokes when `causality` is given and
/// one `subgraph cluster_<sub-model>` per sub-model.
pub fn to_dot(g: &BondGraph, causality: Option<&Causality>) -> String {
    let mut out = String::from("digraph bond_graph {\n  rankdir=LR;\n  node [shape=plaintext, fontname=\"Helvetica\"];\n  edge [fontname=\"Helvetica\", fontsize=9];\n");
    let mut clusters: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    let mut loose = Vec::new();
    for (e, el) in g.elements().iter().enumerate() {
        match sub_model(&el.name) {
            Some(prefix) => clusters.entry(prefix).or_default().push(e),
            None => loose.push(e),
        }
    }
    let node = |out: &mut String, indent: &str, e: usize| {
        let el = &g.elements()[e];
        let label = match el.kind {
            Kind::Zero | Kind::One => format!("{}\n{}", el.kind.word(), el.name),
            _ => format!("{}:{}", el.kind.word(), el.name),
        };
        // Infallible: writing into a String.
        let _ = writeln!(
            out,
            "{indent}{} [label={}];",
            quote(&el.name),
            quote(&label)
        );
    };
    for (prefix, members) in &clusters {
        let _ = writeln!(
            out,
            "  subgraph {} {{\n    label={};\n    style=rounded;\n    color=\"#888888\";",
            quote(&format!("cluster_{prefix}")),
            quote(prefix)
        );
        for &e in members {
            node(&mut out, "    ", e);
        }
        out.push_str("  }\n");
    }
    for &e in &loose {
        node(&mut out, "  ", e);
    }
    for (b, bond) in g.bonds().iter().enumerate() {
        let from = &g.elements()[bond.from].name;
        let to = &g.elements()[bond.to].name;
        let (head, tail) = match causality {
            Some(c) if c.effort_receiver[b] == bond.to => ("teelnormal", "none"),
            Some(c) if c.effort_receiver[b] == bond.from => ("lnormal", "tee"),
            _ => ("lnormal", "none"),
        };
        let _ = writeln!(
            out,
            "  {} -> {} [label={}, dir=both, arrowhead={head}, arrowtail={tail}];",
            quote(from),
            quote(to),
            quote(&bond.name)
        );
    }
    out.push_str("}\n");
    out
}

/// The word-level DOT text of `g`: one node per sub-model (an element
/// with no sub-model is a node of its own) and, for every ordered pair of
/// sub-models joined by bonds, one edge in the power direction labelled
/// with the number of bonds and the ports (element names inside the
/// receiving sub-model) they reach.
pub fn to_word_dot(g: &BondGraph) -> String {
    let group = |e: usize| {
        let name = g.elements()[e].name.as_str();
        sub_model(name).unwrap_or(name)
    };
    let port = |e: usize| {
        let name = g.elements()[e].name.as_str();
        name.split_once('.').map_or(name, |(_, rest)| rest)
    };
    let mut nodes: BTreeMap<&str, usize> = BTreeMap::new();
    for e in 0..g.elements().len() {
        *nodes.entry(group(e)).or_default() += 1;
    }
    let mut links: BTreeMap<(&str, &str), Vec<&str>> = BTreeMap::new();
    for bond in g.bonds() {
        let (from, to) = (group(bond.from), group(bond.to));
        if from != to {
            links.entry((from, to)).or_default().push(port(bond.to));
        }
    }
    let mut out = String::from("digraph word_bond_graph {\n  rankdir=LR;\n  node [shape=box, style=rounded, fontname=\"Helvetica\"];\n  edge [fontname=\"Helvetica\", fontsize=9, arrowhead=lnormal];\n");
    for (name, count) in &nodes {
        let plural = if *count == 1 { "" } else { "s" };
        // Infallible: writing into a String.
        let _ = writeln!(
            out,
            "  {} [label={}];",
            quote(name),
            quote(&format!("{name}\n({count} element{plural})"))
        );
    }
    for ((from, to), ports) in &links {
        let plural = if ports.len() == 1 { "" } else { "s" };
        let _ = writeln!(
            out,
            "  {} -> {} [label={}];",
            quote(from),
            quote(to),
            quote(&format!(
                "{} bond{plural}: {}",
                ports.len(),
                ports.join(", ")
            ))
        );
    }
    out.push_str("}\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bond_graph::graph::{Expr, Resistance};

    /// Two sub-models `a` (a source and a junction) and `b` (an inertia),
    /// and one element of no sub-model: a resistor on `a`'s junction.
    fn two_sub_models() -> BondGraph {
        let mut g = BondGraph::new();
        g.add("a.source", Kind::Se(Expr::constant(1.0))).unwrap();
        g.add("a.j", Kind::One).unwrap();
        g.add("b.mass", Kind::I(Expr::linear(1.0))).unwrap();
        g.add("R", Kind::R(Resistance::Linear(1.0))).unwrap();
        g.connect("a.source", "a.j").unwrap();
        g.connect("a.j", "b.mass").unwrap();
        g.connect("a.j", "R").unwrap();
        g
    }

    #[test]
    fn each_sub_model_is_one_cluster_holding_exactly_its_elements() {
        let dot = to_dot(&two_sub_models(), None);
        let cluster = |name: &str| {
            let start = dot
                .find(&format!("subgraph \"cluster_{name}\""))
                .unwrap_or_else(|| panic!("no cluster {name}:\n{dot}"));
            let len = dot[start..].find("\n  }\n").unwrap();
            dot[start..start + len].to_string()
        };
        let a = cluster("a");
        assert!(
            a.contains("\"a.source\" [") && a.contains("\"a.j\" ["),
            "{a}"
        );
        assert!(!a.contains("\"b.mass\" ["), "{a}");
        assert!(cluster("b").contains("\"b.mass\" ["));
        assert_eq!(dot.matches("subgraph").count(), 2, "{dot}");
        // The element of no sub-model is declared outside every cluster.
        let last_cluster_end = dot.rfind("\n  }\n").unwrap();
        assert!(dot[last_cluster_end..].contains("\"R\" ["), "{dot}");
        // Every bond is still drawn, the one between sub-models included.
        assert_eq!(dot.matches(" -> ").count(), 3);
        assert!(dot.contains("\"a.j\" -> \"b.mass\""));
    }

    #[test]
    fn word_level_draws_sub_models_and_only_the_bonds_between_them() {
        let dot = to_word_dot(&two_sub_models());
        assert!(dot.contains("\"a\" [label=\"a\\n(2 elements)\"]"), "{dot}");
        assert!(dot.contains("\"b\" [label=\"b\\n(1 element)\"]"), "{dot}");
        assert!(dot.contains("\"R\" [label=\"R\\n(1 element)\"]"), "{dot}");
        // a.source -> a.j stays inside `a`: not drawn.
        assert_eq!(dot.matches(" -> ").count(), 2, "{dot}");
        assert!(
            dot.contains("\"a\" -> \"b\" [label=\"1 bond: mass\"]"),
            "{dot}"
        );
        assert!(
            dot.contains("\"a\" -> \"R\" [label=\"1 bond: R\"]"),
            "{dot}"
        );
    }
}
