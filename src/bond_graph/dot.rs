//! Graphviz DOT export of a bond graph with its causal strokes.
//!
//! Each element is a node labelled `KIND:name` (junctions `0`/`1` with
//! their name below); each bond is an edge from its tail to its head with
//! a half-arrow (`lnormal`) at the head, the power direction, and a causal
//! stroke (`tee`) at the end whose element receives the effort.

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

/// The DOT text of `g`, with causal strokes when `causality` is given.
pub fn to_dot(g: &BondGraph, causality: Option<&Causality>) -> String {
    let mut out = String::from("digraph bond_graph {\n  rankdir=LR;\n  node [shape=plaintext, fontname=\"Helvetica\"];\n  edge [fontname=\"Helvetica\", fontsize=9];\n");
    for el in g.elements() {
        let label = match el.kind {
            Kind::Zero | Kind::One => format!("{}\n{}", el.kind.word(), el.name),
            _ => format!("{}:{}", el.kind.word(), el.name),
        };
        // Infallible: writing into a String.
        let _ = writeln!(out, "  {} [label={}];", quote(&el.name), quote(&label));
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
