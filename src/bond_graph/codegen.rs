//! Ahead-of-time compilation of a `Tape` to straight-line Rust: the
//! generator of the checked-in module `compiled_trms.rs` (the full TRMS
//! with the default effects) and the structural fingerprint that decides
//! whether a tape may run it.
//!
//! Why: the interpreter (`Tape::rates`, `Tape::differentiate_rates`)
//! pays for its generality on every instruction (the enum dispatch, the
//! spans into the flat arrays, bounds checks): about 39 machine
//! instructions per tape instruction on the full TRMS, where a weighted
//! sum's term or a product needs about four. The emitted code runs the
//! same instructions in the same order with every slot, span, gradient
//! offset and chain-rule map as a literal index into fixed-size arrays, so
//! the compiler checks the bounds once and nothing is dispatched.
//!
//! What is baked in and what is not. The emitted code relies on the
//! tape's *structure* (instruction kinds and order, slots, spans, term
//! counts, which constants are exactly `+0.0`, the rate slots, the
//! gradient specs, their operands, maps and storage, the sizes), and the
//! `fingerprint` hashes exactly that. It reads the *numbers* at run time
//! from the tape's own arrays (the weights of every weighted sum, the
//! nonzero constants) and calls the tape's own scalar and vector laws, so
//! a tape of the same structure with other parameter values (the pads,
//! the masses, the motor constants a user sets) runs the compiled code
//! with its own values. A parameter that changes the structure (a weight
//! exactly 0 drops a term, a weight exactly 1 makes a copy, another
//! effect set adds or removes elements) changes the fingerprint, and the
//! tape keeps the interpreter.
//!
//! Bit-identical results. Each value and each gradient entry is the same
//! sequence of IEEE operations as in the interpreter: a weighted sum
//! starts from its constant, or from its first product when the constant
//! is `+0` (`k_0 a_0 + k_1 a_1 + ...`, left to right, no fused
//! multiply-add: Rust does not contract), a gradient entry from its
//! first operand's product when that operand has the target's support and
//! from `0.0` otherwise, then adds the other operands' products in their
//! order. The one rewrite is `p * 1.0 = p` for the gradient of an
//! independent variable (exact for every value but a signalling NaN,
//! which no arithmetic produces; the optimizer makes it anyway).
//!
//! The fingerprint is FNV-1a over 128 bits, hand-written (twenty lines):
//! it must be stable across Rust releases, which `std`'s hasher does not
//! promise, and the crate keeps its dependencies few.

use std::fmt::Write;

use super::equations::Equations;
use super::tape::{Instr, Tape, IDENTITY};

/// Statements per emitted function: one huge function takes LLVM long
/// to optimize under fat LTO; calls between pieces cost a few
/// instructions each.
const STATEMENTS_PER_FUNCTION: usize = 400;

/// FNV-1a over 128 bits (offset basis and prime of the FNV reference).
struct Fnv(u128);

impl Fnv {
    const PRIME: u128 = 0x0000_0000_0100_0000_0000_0000_0000_013B;
    const BASIS: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;

    fn word(&mut self, w: u64) {
        for byte in w.to_le_bytes() {
            self.0 ^= u128::from(byte);
            self.0 = self.0.wrapping_mul(Self::PRIME);
        }
    }

    fn words(&mut self, ws: impl IntoIterator<Item = u64>) {
        for w in ws {
            self.word(w);
        }
    }
}

/// The structural fingerprint of `t`: a hash of everything the emitted
/// code relies on (see the module documentation), none of the weights,
/// constants or laws it reads at run time.
pub(super) fn fingerprint(t: &Tape) -> u128 {
    let mut h = Fnv(Fnv::BASIS);
    let u = |x: usize| x as u64;
    h.words(
        [
            t.vars,
            t.states,
            t.inputs,
            t.slots,
            t.instrs.len(),
            t.terms.len(),
            t.arg_slots.len(),
            t.out_slots.len(),
            t.grad.len(),
            t.specs.len(),
            t.ops.len(),
            t.maps.len(),
            t.storage.len(),
            t.index.len(),
            t.max_args,
            t.max_partials,
            t.rates_program.len(),
            t.rate_slots.len(),
        ]
        .map(u),
    );
    for ins in &t.instrs {
        match ins {
            Instr::Affine { target, c, terms } => h.words([
                0,
                (*target).into(),
                u64::from(c.to_bits() == 0),
                terms.0.into(),
                terms.1.into(),
            ]),
            Instr::Copy { target, source } => h.words([5, (*target).into(), (*source).into()]),
            Instr::Mul { target, a, b } => h.words([1, (*target).into(), (*a).into(), (*b).into()]),
            Instr::Div { target, a, b } => h.words([2, (*target).into(), (*a).into(), (*b).into()]),
            Instr::Law { target, args, .. } => {
                h.words([3, (*target).into(), args.0.into(), args.1.into()])
            }
            Instr::Vector { law, args, outputs } => h.words([
                4,
                args.0.into(),
                args.1.into(),
                outputs.0.into(),
                outputs.1.into(),
                u(law.outputs()),
                u(law.arity()),
            ]),
        }
    }
    h.words(t.terms.iter().map(|&(_, s)| s.into()));
    h.words(t.arg_slots.iter().map(|&s| s.into()));
    h.words(t.out_slots.iter().map(|&s| s.into()));
    for g in &t.grad {
        h.words([g.0.into(), g.1.into()]);
    }
    for s in &t.specs {
        h.words([
            s.target.into(),
            s.len.into(),
            s.ops.0.into(),
            s.ops.1.into(),
        ]);
    }
    for o in &t.ops {
        h.words([o.partial.into(), o.src.into(), o.len.into(), o.map.into()]);
    }
    h.words(t.maps.iter().map(|&m| m.into()));
    for &(off, len) in &t.storage {
        h.words([off.into(), len.into()]);
    }
    h.words(t.index.iter().map(|&i| i.into()));
    h.words(t.rates_program.iter().map(|&i| i.into()));
    h.words(t.rate_slots.iter().map(|&s| s.into()));
    h.0
}

/// The Rust source of the compiled module for `eq`'s tape (the file
/// `src/bond_graph/compiled_trms.rs` when `eq` is the full TRMS with the
/// default effects). `command` is how to regenerate it, quoted in the
/// file's header.
pub fn generate(eq: &Equations, command: &str) -> String {
    Emitter::new(eq.tape()).module(command)
}

/// The emitter's view of one tape: the ordinal of every law among the
/// scalar (resp. vector) laws, the order of the run-time arrays.
struct Emitter<'t> {
    t: &'t Tape,
    ordinal: Vec<usize>,
}

impl<'t> Emitter<'t> {
    fn new(t: &'t Tape) -> Self {
        let (mut laws, mut vectors) = (0, 0);
        let ordinal = t
            .instrs
            .iter()
            .map(|ins| match ins {
                Instr::Law { .. } => {
                    laws += 1;
                    laws - 1
                }
                Instr::Vector { .. } => {
                    vectors += 1;
                    vectors - 1
                }
                _ => 0,
            })
            .collect();
        Self { t, ordinal }
    }

    fn module(&self, command: &str) -> String {
        let t = self.t;
        let count = |f: fn(&Instr) -> bool| t.instrs.iter().filter(|i| f(i)).count();
        let laws = count(|i| matches!(i, Instr::Law { .. }));
        let vectors = count(|i| matches!(i, Instr::Vector { .. }));
        let mut s = String::new();
        let w = &mut s;
        let _ = writeln!(
            w,
            "//! The tape of the full TRMS (default effects) as straight-line code:\n\
             //! generated by `src/bond_graph/codegen.rs`, do not edit. Regenerate with\n\
             //! `{command}`\n\
             //! (tests/full_compiled.rs fails while this file differs from what the\n\
             //! generator produces).\n\
             //!\n\
             //! The tape (`src/bond_graph/tape.rs`) runs this code when its fingerprint\n\
             //! is [`FINGERPRINT`]. Every slot, span and gradient offset is a literal\n\
             //! index into a fixed-size array; the weights and constants are read from\n\
             //! the tape's arrays and the laws called through its trait objects.\n\
             //! The lints allowed below are the emitter's style: every piece takes\n\
             //! every array (seven or eight) whether it reads it or not.\n\
             #![allow(unused_variables, clippy::too_many_arguments)]\n\
             \n\
             use std::sync::Arc;\n\
             \n\
             use super::law::{{Law, VectorLaw}};\n\
             use super::tape::RunTime;\n\
             \n\
             /// The structural fingerprint of the tape this code was generated from.\n\
             pub(super) const FINGERPRINT: u128 = 0x{:032x};\n\
             \n\
             type Weights = [(f64, u32); {}];\n\
             type Constants = [f64; {}];\n\
             type Laws = [Arc<dyn Law>; {laws}];\n\
             type Vectors = [Arc<dyn VectorLaw>; {vectors}];\n\
             type Values = [f64; {}];\n\
             type Grads = [f64; {}];\n\
             type Partials = [f64; {}];",
            fingerprint(t),
            t.terms.len(),
            t.instrs.len(),
            t.slots,
            t.index.len(),
            t.max_partials,
        );
        self.entry(w, "rates", false);
        self.entry(w, "differentiate_rates", true);
        s
    }

    /// One entry point and its pieces: `gradients` false for the rates'
    /// values (into `dx`), true for values and gradients.
    fn entry(&self, w: &mut String, name: &str, gradients: bool) {
        let t = self.t;
        let mut statements = Vec::new();
        for &i in &t.rates_program {
            let i = i as usize;
            self.value(i, gradients, &mut statements);
            if gradients {
                self.chain_rule(i, &mut statements);
            }
        }
        let pieces: Vec<&[String]> = statements.chunks(STATEMENTS_PER_FUNCTION).collect();
        let (doc, extra_param, extra_arg, extra_check) = if gradients {
            (
                "The values and sparse gradients of the rates (`Tape::differentiate_rates`)",
                "grads: &mut [f64]",
                "g",
                "<&mut Grads>::try_from(grads)".to_string(),
            )
        } else {
            (
                "The rates (`Tape::rates`)",
                "dx: &mut [f64]",
                "dx",
                format!("<&mut [f64; {}]>::try_from(dx)", t.rate_slots.len()),
            )
        };
        let _ = writeln!(
            w,
            "\n/// {doc}: false, with nothing written, when an array's size is not this\n\
             /// tape's.\n\
             pub(super) fn {name}(weights: &[(f64, u32)], run: &RunTime, values: &mut [f64], {extra_param}) -> bool {{\n\
             \x20   let (Ok(w), Ok(c), Ok(l), Ok(vl), Ok(v), Ok({extra_arg})) = (\n\
             \x20       <&Weights>::try_from(weights),\n\
             \x20       <&Constants>::try_from(&run.constants[..]),\n\
             \x20       <&Laws>::try_from(&run.laws[..]),\n\
             \x20       <&Vectors>::try_from(&run.vectors[..]),\n\
             \x20       <&mut Values>::try_from(values),\n\
             \x20       {extra_check},\n\
             \x20   ) else {{\n\
             \x20       return false;\n\
             \x20   }};\n\
             \x20   let mut p: Partials = [0.0; {}];",
            t.max_partials,
        );
        let g = if gradients { ", g" } else { "" };
        for k in 0..pieces.len() {
            let _ = writeln!(w, "    {name}_{k}(w, c, l, vl, v{g}, &mut p);");
        }
        if !gradients {
            for (i, s) in t.rate_slots.iter().enumerate() {
                let _ = writeln!(w, "    dx[{i}] = v[{s}];");
            }
        }
        let _ = writeln!(w, "    true\n}}");
        let g = if gradients { ", g: &mut Grads" } else { "" };
        for (k, piece) in pieces.iter().enumerate() {
            let _ = writeln!(
                w,
                "\n#[inline(never)]\n\
                 fn {name}_{k}(w: &Weights, c: &Constants, l: &Laws, vl: &Vectors, v: &mut Values{g}, p: &mut Partials) {{"
            );
            for st in piece.iter() {
                let _ = writeln!(w, "    {st}");
            }
            let _ = writeln!(w, "}}");
        }
    }

    /// Instruction `i`'s value (and, with `partials`, its partials into
    /// `p` where they are not read from elsewhere), as in
    /// `Tape::rates`' `value`.
    fn value(&self, i: usize, partials: bool, out: &mut Vec<String>) {
        let t = self.t;
        let args = |span: super::tape::Span| {
            let a: Vec<String> = span
                .of(&t.arg_slots)
                .iter()
                .map(|s| format!("v[{s}]"))
                .collect();
            a.join(", ")
        };
        match &t.instrs[i] {
            Instr::Affine { target, c, terms } => {
                let products = terms.of(&t.terms).iter().enumerate();
                let mut products =
                    products.map(|(j, &(_, s))| format!("w[{}].0 * v[{s}]", terms.0 as usize + j));
                let mut e = match products.next() {
                    Some(first) if c.to_bits() == 0 => first,
                    Some(first) => format!("c[{i}] + {first}"),
                    None if c.to_bits() == 0 => "0.0".to_string(),
                    None => format!("c[{i}]"),
                };
                for product in products {
                    let _ = write!(e, " + {product}");
                }
                out.push(format!("v[{target}] = {e};"));
            }
            Instr::Copy { target, source } => out.push(format!("v[{target}] = v[{source}];")),
            Instr::Mul { target, a, b } => out.push(format!("v[{target}] = v[{a}] * v[{b}];")),
            Instr::Div { target, a, b } => {
                out.push(format!("v[{target}] = v[{a}] / v[{b}];"));
                if partials {
                    out.push(format!("p[0] = 1.0 / v[{b}];"));
                    out.push(format!("p[1] = -v[{target}] / v[{b}];"));
                }
            }
            Instr::Law {
                target, args: a, ..
            } => out.push(format!(
                "v[{target}] = l[{}].eval(&[{}], &mut p[..{}]);",
                self.ordinal[i],
                args(*a),
                a.1 - a.0
            )),
            Instr::Vector {
                args: a, outputs, ..
            } => {
                let outs = outputs.of(&t.out_slots);
                let first = outs[0] as usize;
                out.push(format!(
                    "vl[{}].{}(&[{}], &mut v[{first}..{}], &mut p[..{}]);",
                    self.ordinal[i],
                    if partials { "eval" } else { "values" },
                    args(*a),
                    first + outs.len(),
                    outs.len() * (a.1 - a.0) as usize
                ));
            }
        }
    }

    /// The expression of instruction `i`'s partial number `j`.
    fn partial(&self, i: usize, j: u32) -> String {
        match &self.t.instrs[i] {
            Instr::Affine { terms, .. } => format!("w[{}].0", terms.0 + j),
            Instr::Mul { a, b, .. } => format!("v[{}]", if j == 0 { b } else { a }),
            Instr::Copy { .. } => "1.0".to_string(),
            _ => format!("p[{j}]"),
        }
    }

    /// Instruction `i`'s chain rules: one assignment per gradient entry,
    /// its operands' products in the interpreter's order.
    fn chain_rule(&self, i: usize, out: &mut Vec<String>) {
        let t = self.t;
        let independent = (t.states + t.inputs) as u32;
        for spec in t.grad[i].of(&t.specs) {
            let ops = spec.ops.of(&t.ops);
            let assigns = ops.first().is_some_and(|op| op.map == IDENTITY);
            let mut entries: Vec<Vec<String>> = vec![Vec::new(); spec.len as usize];
            for op in ops {
                let p = self.partial(i, op.partial);
                for k in 0..op.len {
                    let src = op.src + k;
                    let at = if op.map == IDENTITY {
                        k
                    } else {
                        t.maps[(op.map + k) as usize]
                    };
                    entries[at as usize].push(if src < independent {
                        p.clone()
                    } else {
                        format!("{p} * g[{src}]")
                    });
                }
            }
            for (k, products) in entries.iter().enumerate() {
                let mut e = if assigns {
                    String::new()
                } else {
                    "0.0".to_string()
                };
                for (n, product) in products.iter().enumerate() {
                    if !e.is_empty() || n > 0 {
                        e.push_str(" + ");
                    }
                    e.push_str(product);
                }
                out.push(format!("g[{}] = {e};", spec.target as usize + k));
            }
        }
    }
}
