//! A TOML description of a bond graph: elements with their parameters,
//! sub-model instances (fragments), and bonds. Every error names the line
//! and the element (or bond) it is about.
//!
//! ```toml
//! [[element]]
//! name = "V"
//! kind = "Se"
//! input = 0          # or: effort = 6.0
//!
//! [[element]]
//! name = "i"
//! kind = "1"
//!
//! [[element]]
//! name = "La"
//! kind = "I"
//! inertia = 0.86e-3  # f = p / inertia
//!
//! [[instance]]       # a fragment of bond_graph::fragments
//! name = "joint"
//! fragment = "pad"   # pad | dc_motor | rigid_body
//! at = "i"           # ...its parameters
//! stiffness = 1e5
//! damping = 1.0
//!
//! [[bond]]
//! from = "V"
//! to = "i"           # name = "..." optional (default "from->to")
//! ```
//!
//! Keys per kind: `Se` `effort` or `input` (times optional `gain`); `Sf`
//! `flow` or `input`; `I` `inertia`; `C` `stiffness` or `compliance`; `R`
//! `resistance`, or `law = "signed_square"` with `coefficient` (`e = c f|f|`);
//! `TF`, `GY` `modulus`; `0`, `1` nothing; `IF`, `CF` `matrix` (the
//! symmetric map from energy to co-energy variables, row by row).

use std::collections::HashMap;
use std::sync::Arc;

use serde::Deserialize;
use toml::Spanned;

use super::equations::Equations;
use super::fragments;
use super::graph::{Arg, BondGraph, Expr, Kind, Resistance};
use super::law::{Linear, LinearField, SignedSquare};
use super::{BondGraphError, CausalIssue};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[serde(default)]
    element: Vec<Spanned<ElementSpec>>,
    #[serde(default)]
    instance: Vec<Spanned<InstanceSpec>>,
    #[serde(default)]
    bond: Vec<Spanned<BondSpec>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ElementSpec {
    name: String,
    kind: String,
    effort: Option<f64>,
    flow: Option<f64>,
    input: Option<usize>,
    gain: Option<f64>,
    inertia: Option<f64>,
    stiffness: Option<f64>,
    compliance: Option<f64>,
    resistance: Option<f64>,
    law: Option<String>,
    coefficient: Option<f64>,
    modulus: Option<f64>,
    matrix: Option<Vec<Vec<f64>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct InstanceSpec {
    name: String,
    fragment: String,
    // pad
    at: Option<String>,
    to: Option<String>,
    stiffness: Option<f64>,
    damping: Option<f64>,
    // dc_motor
    voltage: Option<f64>,
    input: Option<usize>,
    ra: Option<f64>,
    la: Option<f64>,
    ka: Option<f64>,
    shaft: Option<String>,
    // rigid_body
    mass: Option<f64>,
    inertia: Option<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BondSpec {
    name: Option<String>,
    from: String,
    to: String,
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

fn positive(v: Option<f64>, key: &str, what: &str) -> Result<f64, String> {
    match v {
        Some(x) if x.is_finite() && x > 0.0 => Ok(x),
        Some(x) => Err(format!("{what}: '{key}' must be finite and > 0, got {x}")),
        None => Err(format!("{what}: missing '{key}'")),
    }
}

fn finite(v: f64, key: &str, what: &str) -> Result<f64, String> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("{what}: '{key}' must be finite"))
    }
}

fn element_kind(e: &ElementSpec) -> Result<Kind, String> {
    let what = format!("element '{}' ({})", e.name, e.kind);
    let what = what.as_str();
    let source = |value: Option<f64>, key: &str| -> Result<Expr, String> {
        match (value, e.input) {
            (Some(v), None) => Ok(Expr::constant(finite(v, key, what)?)),
            (None, Some(k)) => Ok(Expr::new(
                Linear(finite(e.gain.unwrap_or(1.0), "gain", what)?),
                vec![Arg::Input(k)],
            )),
            _ => Err(format!("{what}: give exactly one of '{key}' and 'input'")),
        }
    };
    Ok(match e.kind.as_str() {
        "Se" => Kind::Se(source(e.effort, "effort")?),
        "Sf" => Kind::Sf(source(e.flow, "flow")?),
        "I" => Kind::I(Expr::linear(1.0 / positive(e.inertia, "inertia", what)?)),
        "C" => match (e.stiffness, e.compliance) {
            (Some(k), None) => Kind::C(Expr::linear(finite(k, "stiffness", what)?)),
            (None, c @ Some(_)) => Kind::C(Expr::linear(1.0 / positive(c, "compliance", what)?)),
            _ => {
                return Err(format!(
                    "{what}: give exactly one of 'stiffness' and 'compliance'"
                ))
            }
        },
        "R" => match (e.resistance, e.law.as_deref()) {
            (Some(r), None) => Kind::R(Resistance::Linear(positive(Some(r), "resistance", what)?)),
            (None, Some("signed_square")) => {
                let c = finite(
                    e.coefficient
                        .ok_or_else(|| format!("{what}: missing 'coefficient'"))?,
                    "coefficient",
                    what,
                )?;
                Kind::R(Resistance::Effort(Expr::new(
                    SignedSquare {
                        positive: c,
                        negative: c,
                    },
                    vec![Arg::Own],
                )))
            }
            (None, Some(l)) => {
                return Err(format!("{what}: unknown law '{l}' (known: signed_square)"))
            }
            _ => {
                return Err(format!(
                    "{what}: give exactly one of 'resistance' and 'law'"
                ))
            }
        },
        "TF" | "GY" => {
            let m = finite(
                e.modulus
                    .ok_or_else(|| format!("{what}: missing 'modulus'"))?,
                "modulus",
                what,
            )?;
            if e.kind == "TF" {
                Kind::Tf(Expr::constant(m))
            } else {
                Kind::Gy(Expr::constant(m))
            }
        }
        "0" => Kind::Zero,
        "1" => Kind::One,
        "IF" | "CF" => {
            let rows = e
                .matrix
                .as_ref()
                .ok_or_else(|| format!("{what}: missing 'matrix'"))?;
            let n = rows.len();
            let flat: Vec<f64> = rows.iter().flatten().copied().collect();
            let law = LinearField::new(n, flat)
                .filter(|_| rows.iter().all(|r| r.len() == n))
                .ok_or_else(|| format!("{what}: 'matrix' must be square, finite and symmetric"))?;
            if e.kind == "IF" {
                Kind::IField(Arc::new(law))
            } else {
                Kind::CField(Arc::new(law))
            }
        }
        other => {
            return Err(format!(
                "element '{}': unknown kind '{other}' (Se, Sf, I, C, R, TF, GY, 0, 1, IF, CF)",
                e.name
            ))
        }
    })
}

fn instance(g: &mut BondGraph, s: &InstanceSpec) -> Result<(), String> {
    let what = format!("instance '{}' ({})", s.name, s.fragment);
    let what = what.as_str();
    let need =
        |v: &Option<String>, key: &str| v.clone().ok_or_else(|| format!("{what}: missing '{key}'"));
    let err = |e: BondGraphError| format!("{what}: {e}");
    match s.fragment.as_str() {
        "pad" => {
            let at = need(&s.at, "at")?;
            let k = positive(s.stiffness, "stiffness", what)?;
            let r = positive(s.damping, "damping", what)?;
            fragments::pad(g, &s.name, &at, s.to.as_deref(), k, r).map_err(err)?;
        }
        "dc_motor" => {
            let voltage = match (s.voltage, s.input) {
                (Some(v), None) => Expr::constant(finite(v, "voltage", what)?),
                (None, Some(k)) => Expr::new(Linear(1.0), vec![Arg::Input(k)]),
                _ => return Err(format!("{what}: give exactly one of 'voltage' and 'input'")),
            };
            let la = match s.la {
                Some(_) => Some(positive(s.la, "la", what)?),
                None => None,
            };
            fragments::dc_motor(
                g,
                &s.name,
                voltage,
                positive(s.ra, "ra", what)?,
                la,
                positive(s.ka, "ka", what)?,
                &need(&s.shaft, "shaft")?,
            )
            .map_err(err)?;
        }
        "rigid_body" => {
            let j = s
                .inertia
                .ok_or_else(|| format!("{what}: missing 'inertia'"))?;
            let m = positive(s.mass, "mass", what)?;
            let o = fragments::observer;
            let inertia = [[j[0], 0.0, 0.0], [0.0, j[1], 0.0], [0.0, 0.0, j[2]]];
            fragments::rigid_body(g, &s.name, m, inertia, [o(), o(), o()]).map_err(err)?;
        }
        other => {
            return Err(format!(
                "instance '{}': unknown fragment '{other}' (pad, dc_motor, rigid_body)",
                s.name
            ))
        }
    }
    Ok(())
}

/// Reads a bond graph from TOML text (see the module documentation).
pub fn parse(text: &str) -> Result<BondGraph, BondGraphError> {
    let file: File = toml::from_str(text).map_err(|e| BondGraphError::Text {
        line: e.span().map(|s| line_of(text, s.start)).unwrap_or(1),
        message: e.message().to_string(),
    })?;
    let mut g = BondGraph::new();
    let at = |span: std::ops::Range<usize>, message: String| BondGraphError::Text {
        line: line_of(text, span.start),
        message,
    };
    for e in &file.element {
        let kind = element_kind(e.get_ref()).map_err(|m| at(e.span(), m))?;
        g.add(e.get_ref().name.clone(), kind)
            .map_err(|err| at(e.span(), err.to_string()))?;
    }
    for s in &file.instance {
        instance(&mut g, s.get_ref()).map_err(|m| at(s.span(), m))?;
    }
    for b in &file.bond {
        let spec = b.get_ref();
        let name = spec
            .name
            .clone()
            .unwrap_or_else(|| format!("{}->{}", spec.from, spec.to));
        g.bond(name, &spec.from, &spec.to)
            .map_err(|err| at(b.span(), err.to_string()))?;
    }
    Ok(g)
}

/// Reads and compiles a bond graph; structure and causality errors are
/// given the line of the first element (or bond) they name.
pub fn load(text: &str) -> Result<Equations, BondGraphError> {
    let g = parse(text)?;
    // Where each element and bond was declared (fragments: the instance).
    let file: File = toml::from_str(text).map_err(|e| BondGraphError::Text {
        line: 1,
        message: e.message().to_string(),
    })?;
    let mut lines: HashMap<String, usize> = HashMap::new();
    for e in &file.element {
        lines.insert(e.get_ref().name.clone(), line_of(text, e.span().start));
    }
    for b in &file.bond {
        let s = b.get_ref();
        let name = s
            .name
            .clone()
            .unwrap_or_else(|| format!("{}->{}", s.from, s.to));
        lines.insert(name, line_of(text, b.span().start));
    }
    let instance_line = |name: &str| {
        file.instance
            .iter()
            .find(|i| {
                name.starts_with(&format!("{}.", i.get_ref().name)) || name == i.get_ref().name
            })
            .map(|i| line_of(text, i.span().start))
    };
    let line = |name: &str| lines.get(name).copied().or_else(|| instance_line(name));
    Equations::new(g).map_err(|e| {
        let named: Option<String> = match &e {
            BondGraphError::Structure { element, .. } => Some(element.clone()),
            BondGraphError::UnknownState { element, .. } => Some(element.clone()),
            BondGraphError::Causality(issues) => issues.first().map(|i| match i {
                CausalIssue::Conflict { element, .. }
                | CausalIssue::Differential { element, .. } => element.clone(),
                CausalIssue::AlgebraicLoop { elements, .. } => {
                    elements.first().cloned().unwrap_or_default()
                }
            }),
            _ => None,
        };
        match named.and_then(|n| line(&n)) {
            Some(l) => BondGraphError::Text {
                line: l,
                message: e.to_string(),
            },
            None => e,
        }
    })
}
