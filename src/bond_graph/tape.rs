//! The compiled tape: the ordered assignment schedule of
//! [`super::equations`] flattened into a few instruction kinds over one
//! array of slots, with a sparse forward-mode gradient beside it.
//!
//! Why: the schedule as written by the compiler calls a trait object per
//! bond variable and carried a dense gradient row of `n + m` entries for
//! each of about 1,100 variables (the full TRMS: 61 states, 2 inputs),
//! although a bond variable depends on a handful of states. The tape
//! - folds every affine law ([`Law::affine`]: linear, constant, weighted
//!   sums), junction sum and linear field port ([`FieldLaw::matrix`]) into
//!   one weighted-sum instruction, and pure copies (the common variable of
//!   a junction) into aliases whose gradient is their source's;
//! - evaluates a vector law ([`Law::entry_of`], e.g. a rotation matrix
//!   whose nine entries are the moduli of a CTF's nine TFs) once per
//!   distinct argument list, and a nonlinear field once for all its ports
//!   (common-subexpression elimination);
//! - gives every slot its *support*, the sorted set of states and inputs
//!   it depends on (known when it is compiled), and stores only those
//!   partials; the chain rule of an instruction adds each operand's
//!   partials into the target's through a precomputed index map, so the
//!   Jacobian costs one multiply-add per structural nonzero of each
//!   instruction's chain rule instead of `n + m`.
//!
//! Slots: `0..vars` are the bond variables and moduli (the indices of
//! [`super::equations`]), then the `n` states, the `m` inputs, then the
//! outputs of vector laws. Every slot is written once per evaluation
//! (single assignment), in an order where each instruction follows those
//! it reads, so a slot's gradient storage is allocated after those of its
//! operands and the chain rule reads below the target and writes above.
//!
//! The rates and their gradients (`Tape::rates`,
//! `Tape::differentiate_rates`) of a tape whose structure is the full
//! TRMS's run as straight-line code compiled ahead of time
//! ([`super::codegen`]), with the same results bit for bit; every other
//! tape runs the interpreter below.

use super::graph::FixedMap;
use std::sync::Arc;

use super::equations::{Assignment, Op, Operand};
use super::law::{FieldLaw, Law, VectorLaw};
use super::{codegen, compiled_trms};

pub(super) type Slot = u32;

/// A range `start..end` into one of the tape's flat arrays.
#[derive(Clone, Copy, Debug)]
pub(super) struct Span(pub(super) u32, pub(super) u32);

impl Span {
    pub(super) fn of<T>(self, v: &[T]) -> &[T] {
        &v[self.0 as usize..self.1 as usize]
    }
}

/// One instruction of the tape.
#[derive(Clone)]
pub(super) enum Instr {
    /// `target = c + sum k_j slot_j` over `terms[span]`, added left to
    /// right from `c`, or from the first product when `c` is `+0`.
    Affine { target: Slot, c: f64, terms: Span },
    /// `target = source`: the common variable of a junction, an entry of
    /// a vector law. A copy by the graph's structure, never by a
    /// parameter's value (a law `y = 1 a` is a weighted sum), so that
    /// the tape's structure does not depend on the numbers.
    Copy { target: Slot, source: Slot },
    /// `target = a * b`.
    Mul { target: Slot, a: Slot, b: Slot },
    /// `target = a / b`.
    Div { target: Slot, a: Slot, b: Slot },
    /// `target = law(args)` over `arg_slots[args]`.
    Law {
        target: Slot,
        law: Arc<dyn Law>,
        args: Span,
    },
    /// `out_slots[outputs] = law(arg_slots[args])`.
    Vector {
        law: Arc<dyn VectorLaw>,
        args: Span,
        outputs: Span,
    },
}

/// One operand of a chain rule: the partial number `partial` of its
/// instruction times the gradient stored at `src..src + len`, added into
/// the target's gradient at the positions `maps[map..map + len]`
/// (`IDENTITY`: the same positions, the supports being equal).
#[derive(Clone, Copy, Debug)]
pub(super) struct GradOp {
    pub(super) partial: u32,
    pub(super) src: u32,
    pub(super) len: u32,
    pub(super) map: u32,
}

/// The `map` of a [`GradOp`] whose source has the target's support.
pub(super) const IDENTITY: u32 = u32::MAX;

/// The chain rule of one output of an instruction: its gradient at
/// `target..target + len`, the sum of `ops`.
#[derive(Clone, Copy, Debug)]
pub(super) struct GradSpec {
    pub(super) target: u32,
    pub(super) len: u32,
    pub(super) ops: Span,
}

/// The flat tape of one compiled graph.
#[derive(Clone)]
pub(super) struct Tape {
    pub(super) vars: usize,
    pub(super) states: usize,
    pub(super) inputs: usize,
    pub(super) slots: usize,
    pub(super) instrs: Vec<Instr>,
    pub(super) terms: Vec<(f64, Slot)>,
    pub(super) arg_slots: Vec<Slot>,
    pub(super) out_slots: Vec<Slot>,
    /// Per instruction, its chain rules in `specs`.
    pub(super) grad: Vec<Span>,
    pub(super) specs: Vec<GradSpec>,
    pub(super) ops: Vec<GradOp>,
    pub(super) maps: Vec<u32>,
    /// Per slot, where its gradient is stored (offset, length).
    pub(super) storage: Vec<(u32, u32)>,
    /// The independent variable (state `< n`, input `n + k`) of every
    /// stored gradient entry.
    pub(super) index: Vec<u32>,
    /// Largest arity of a law, partial count of a vector law.
    pub(super) max_args: usize,
    pub(super) max_partials: usize,
    /// The instructions the rates need, in order, without copies (see
    /// [`Tape::rates`]).
    pub(super) rates_program: Vec<u32>,
    /// The slot each rate is read from (its variable or, if that is a
    /// copy, the copy's source).
    pub(super) rate_slots: Vec<Slot>,
    /// When the tape's structure is that of the checked-in compiled
    /// module ([`codegen::fingerprint`]), what that code reads at run
    /// time; `None`: the interpreter runs.
    compiled: Option<RunTime>,
}

/// The numbers and laws of a tape that the compiled code of
/// `compiled_trms.rs` reads at run time (its structure is baked in):
/// every instruction's constant (`0.0` but for weighted sums), and the
/// scalar and vector laws in instruction order.
#[derive(Clone)]
pub(super) struct RunTime {
    pub(super) constants: Vec<f64>,
    pub(super) laws: Vec<Arc<dyn Law>>,
    pub(super) vectors: Vec<Arc<dyn VectorLaw>>,
}

/// Evaluation buffers of a [`Tape`].
#[derive(Clone, Debug, Default)]
pub(super) struct Buffers {
    pub(super) values: Vec<f64>,
    pub(super) grads: Vec<f64>,
    args: Vec<f64>,
    partials: Vec<f64>,
}

/// Treats a nonlinear field's law as a vector law of its states.
struct FieldVector(Arc<dyn FieldLaw>);

impl VectorLaw for FieldVector {
    fn outputs(&self) -> usize {
        self.0.ports()
    }
    fn arity(&self) -> usize {
        self.0.ports()
    }
    fn eval(&self, args: &[f64], values: &mut [f64], partials: &mut [f64]) {
        self.0.eval(args, values, partials);
    }
    fn describe(&self, k: usize) -> String {
        format!("{}[{k}]", self.0.describe())
    }
}

fn thin<T: ?Sized>(a: &Arc<T>) -> usize {
    Arc::as_ptr(a) as *const () as usize
}

impl Tape {
    /// Flattens `schedule` (ordered: each assignment after those it
    /// reads) of a graph with `vars` variables, `states` states and
    /// `inputs` inputs.
    pub(super) fn compile(
        schedule: &[Assignment],
        vars: usize,
        states: usize,
        inputs: usize,
        rate_vars: &[usize],
    ) -> Self {
        let state = |i: usize| (vars + i) as Slot;
        let slot_of = |o: &Operand| -> Slot {
            match *o {
                Operand::Var(v) => v as Slot,
                Operand::State(i) => state(i),
                Operand::Input(k) => (vars + states + k) as Slot,
            }
        };
        let mut t = Tape {
            vars,
            states,
            inputs,
            slots: vars + states + inputs,
            instrs: Vec::new(),
            terms: Vec::new(),
            arg_slots: Vec::new(),
            out_slots: Vec::new(),
            grad: Vec::new(),
            specs: Vec::new(),
            ops: Vec::new(),
            maps: Vec::new(),
            storage: Vec::new(),
            index: Vec::new(),
            max_args: 0,
            max_partials: 2,
            rates_program: Vec::new(),
            rate_slots: Vec::new(),
            compiled: None,
        };
        // Vector laws already emitted: (law, argument slots) -> first
        // output slot.
        let mut vectors: FixedMap<(usize, Vec<Slot>), Slot> = FixedMap::default();
        let mut adapters: FixedMap<usize, Arc<dyn VectorLaw>> = FixedMap::default();
        let mut vector = |t: &mut Tape, law: Arc<dyn VectorLaw>, args: Vec<Slot>, k: usize| {
            let key = (thin(&law), args.clone());
            let first = *vectors.entry(key).or_insert_with(|| {
                let first = t.slots as Slot;
                let a0 = t.arg_slots.len() as u32;
                t.arg_slots.extend(&args);
                let o0 = t.out_slots.len() as u32;
                t.out_slots
                    .extend((0..law.outputs()).map(|j| first + j as Slot));
                t.slots += law.outputs();
                t.max_args = t.max_args.max(args.len());
                t.max_partials = t.max_partials.max(law.outputs() * law.arity());
                t.instrs.push(Instr::Vector {
                    law,
                    args: Span(a0, t.arg_slots.len() as u32),
                    outputs: Span(o0, t.out_slots.len() as u32),
                });
                first
            });
            first + k as Slot
        };
        let affine = |t: &mut Tape, target: Slot, c: f64, terms: Vec<(f64, Slot)>| {
            let s0 = t.terms.len() as u32;
            t.terms.extend(terms.into_iter().filter(|&(k, _)| k != 0.0));
            t.max_partials = t.max_partials.max(t.terms.len() - s0 as usize);
            t.instrs.push(Instr::Affine {
                target,
                c,
                terms: Span(s0, t.terms.len() as u32),
            });
        };
        for a in schedule {
            let target = a.target as Slot;
            match &a.op {
                Op::Law { law, args } => {
                    let slots: Vec<Slot> = args.iter().map(slot_of).collect();
                    if let Some((c, k)) = law.affine() {
                        let terms = k.into_iter().zip(slots).collect();
                        affine(&mut t, target, c, terms);
                    } else if let Some((v, k)) = law.entry_of() {
                        let source = vector(&mut t, v, slots, k);
                        t.instrs.push(Instr::Copy { target, source });
                    } else {
                        let a0 = t.arg_slots.len() as u32;
                        t.max_args = t.max_args.max(slots.len());
                        t.max_partials = t.max_partials.max(slots.len());
                        t.arg_slots.extend(slots);
                        t.instrs.push(Instr::Law {
                            target,
                            law: law.clone(),
                            args: Span(a0, t.arg_slots.len() as u32),
                        });
                    }
                }
                Op::Scale { modulus, x, divide } => {
                    let (a, b) = (*x as Slot, *modulus as Slot);
                    t.instrs.push(if *divide {
                        Instr::Div { target, a, b }
                    } else {
                        Instr::Mul { target, a, b }
                    });
                }
                Op::Sum(terms) => match terms[..] {
                    [(1.0, v)] => t.instrs.push(Instr::Copy {
                        target,
                        source: v as Slot,
                    }),
                    _ => {
                        let terms = terms.iter().map(|&(c, v)| (c, v as Slot)).collect();
                        affine(&mut t, target, 0.0, terms);
                    }
                },
                Op::Field { law, states, k } => {
                    let slots: Vec<Slot> = states.iter().map(|&i| state(i)).collect();
                    if let Some(m) = law.matrix() {
                        let p = law.ports();
                        let row = m[k * p..(k + 1) * p].iter().copied();
                        affine(&mut t, target, 0.0, row.zip(slots).collect());
                    } else {
                        // One adapter per field, shared by its ports.
                        let v = adapters
                            .entry(thin(law))
                            .or_insert_with(|| Arc::new(FieldVector(law.clone())))
                            .clone();
                        let source = vector(&mut t, v, slots, *k);
                        t.instrs.push(Instr::Copy { target, source });
                    }
                }
            }
        }
        t.propagate_copies(rate_vars);
        t.compile_gradients();
        if codegen::fingerprint(&t) == compiled_trms::FINGERPRINT {
            t.compiled = Some(t.run_time());
        }
        t
    }

    /// What the compiled code reads from this tape (see [`RunTime`]).
    fn run_time(&self) -> RunTime {
        let mut run = RunTime {
            constants: Vec::with_capacity(self.instrs.len()),
            laws: Vec::new(),
            vectors: Vec::new(),
        };
        for ins in &self.instrs {
            run.constants.push(match ins {
                Instr::Affine { c, .. } => *c,
                _ => 0.0,
            });
            match ins {
                Instr::Law { law, .. } => run.laws.push(law.clone()),
                Instr::Vector { law, .. } => run.vectors.push(law.clone()),
                _ => {}
            }
        }
        run
    }

    /// True when [`Tape::rates`] and [`Tape::differentiate_rates`] run
    /// the checked-in straight-line code rather than the interpreter.
    pub(super) fn is_compiled(&self) -> bool {
        self.compiled.is_some()
    }

    /// This tape with the interpreter only (the reference the compiled
    /// code is checked against).
    pub(super) fn interpreted(&self) -> Self {
        Self {
            compiled: None,
            ..self.clone()
        }
    }

    /// Copy propagation and dead-code elimination for the rates: every
    /// read of a copy's target is redirected to its source (the copies
    /// stay in the full evaluation, which fills every bond variable, but
    /// nothing waits for them), and the instructions the rates need are
    /// listed in `rates_program`.
    fn propagate_copies(&mut self, rate_vars: &[usize]) {
        let mut root: Vec<Slot> = (0..self.slots as Slot).collect();
        for ins in &self.instrs {
            if let Instr::Copy { target, source } = ins {
                // Sources are assigned earlier: their root is final.
                root[*target as usize] = root[*source as usize];
            }
        }
        for (_, s) in self.terms.iter_mut() {
            *s = root[*s as usize];
        }
        for s in self.arg_slots.iter_mut() {
            *s = root[*s as usize];
        }
        for ins in self.instrs.iter_mut() {
            match ins {
                Instr::Mul { a, b, .. } | Instr::Div { a, b, .. } => {
                    *a = root[*a as usize];
                    *b = root[*b as usize];
                }
                Instr::Copy { source, .. } => *source = root[*source as usize],
                _ => {}
            }
        }
        self.rate_slots = rate_vars.iter().map(|&v| root[v]).collect();
        let mut needed = vec![false; self.slots];
        for &s in &self.rate_slots {
            needed[s as usize] = true;
        }
        let mut program = Vec::new();
        for (i, ins) in self.instrs.iter().enumerate().rev() {
            let reads: Vec<Slot> = match ins {
                Instr::Affine { target, terms, .. } if needed[*target as usize] => {
                    terms.of(&self.terms).iter().map(|&(_, s)| s).collect()
                }
                Instr::Mul { target, a, b } | Instr::Div { target, a, b }
                    if needed[*target as usize] =>
                {
                    vec![*a, *b]
                }
                Instr::Law { target, args, .. } if needed[*target as usize] => {
                    args.of(&self.arg_slots).to_vec()
                }
                Instr::Vector { args, outputs, .. }
                    if outputs
                        .of(&self.out_slots)
                        .iter()
                        .any(|&o| needed[o as usize]) =>
                {
                    args.of(&self.arg_slots).to_vec()
                }
                // Copies included: nothing reads their targets.
                _ => continue,
            };
            for s in reads {
                needed[s as usize] = true;
            }
            program.push(i as u32);
        }
        program.reverse();
        self.rates_program = program;
    }

    /// Supports, gradient storage and chain-rule maps of every
    /// instruction (see the module documentation).
    fn compile_gradients(&mut self) {
        let n_ind = self.states + self.inputs;
        let mut support: Vec<Vec<u32>> = vec![Vec::new(); self.slots];
        self.storage = vec![(0, 0); self.slots];
        // The independent variables: gradient 1 at their own index.
        for i in 0..n_ind {
            let s = self.vars + i;
            support[s] = vec![i as u32];
            self.storage[s] = (i as u32, 1);
            self.index.push(i as u32);
        }
        let union = |sets: &[&[u32]]| -> Vec<u32> {
            let mut u: Vec<u32> = sets.iter().flat_map(|s| s.iter().copied()).collect();
            u.sort_unstable();
            u.dedup();
            u
        };
        // Slots some instruction reads (a vector law's unused outputs
        // get no gradient).
        let mut read = vec![false; self.slots];
        for ins in &self.instrs {
            match ins {
                Instr::Affine { terms, .. } => {
                    for &(_, s) in terms.of(&self.terms) {
                        read[s as usize] = true;
                    }
                }
                Instr::Mul { a, b, .. } | Instr::Div { a, b, .. } => {
                    read[*a as usize] = true;
                    read[*b as usize] = true;
                }
                Instr::Copy { source, .. } => read[*source as usize] = true,
                Instr::Law { args, .. } | Instr::Vector { args, .. } => {
                    for &s in args.of(&self.arg_slots) {
                        read[s as usize] = true;
                    }
                }
            }
        }
        for i in 0..self.instrs.len() {
            let s0 = self.specs.len() as u32;
            // (target, operand slots with their partial numbers)
            let mut outs: Vec<(Slot, Vec<(u32, Slot)>)> = Vec::new();
            match &self.instrs[i] {
                Instr::Copy { target, source } => {
                    // The target shares its source's gradient.
                    support[*target as usize] = support[*source as usize].clone();
                    self.storage[*target as usize] = self.storage[*source as usize];
                    self.grad.push(Span(s0, s0));
                    continue;
                }
                Instr::Affine { target, terms, .. } => {
                    let ops = terms.of(&self.terms).iter().enumerate();
                    outs.push((*target, ops.map(|(j, &(_, s))| (j as u32, s)).collect()));
                }
                Instr::Mul { target, a, b } | Instr::Div { target, a, b } => {
                    outs.push((*target, vec![(0, *a), (1, *b)]));
                }
                Instr::Law { target, args, .. } => {
                    let ops = args.of(&self.arg_slots).iter().enumerate();
                    outs.push((*target, ops.map(|(j, &s)| (j as u32, s)).collect()));
                }
                Instr::Vector { law, args, outputs } => {
                    let a = law.arity() as u32;
                    let args = args.of(&self.arg_slots).to_vec();
                    for (o, &target) in outputs.of(&self.out_slots).iter().enumerate() {
                        if !read[target as usize] {
                            continue;
                        }
                        let o = o as u32;
                        let ops = args.iter().enumerate();
                        outs.push((target, ops.map(|(j, &s)| (o * a + j as u32, s)).collect()));
                    }
                }
            }
            for (target, operands) in outs {
                let sets: Vec<&[u32]> = operands
                    .iter()
                    .map(|&(_, s)| support[s as usize].as_slice())
                    .collect();
                let sup = union(&sets);
                let off = self.index.len() as u32;
                let len = sup.len() as u32;
                let o0 = self.ops.len() as u32;
                for &(partial, s) in &operands {
                    let src = &support[s as usize];
                    if src.is_empty() {
                        continue;
                    }
                    let map = if *src == sup {
                        IDENTITY
                    } else {
                        let m0 = self.maps.len() as u32;
                        self.maps.extend(
                            src.iter()
                                .map(|v| sup.binary_search(v).expect("in the union") as u32),
                        );
                        m0
                    };
                    let (src_off, src_len) = self.storage[s as usize];
                    self.ops.push(GradOp {
                        partial,
                        src: src_off,
                        len: src_len,
                        map,
                    });
                }
                // An operand with the target's own support first (see
                // `differentiate`).
                if let Some(k) = self.ops[o0 as usize..]
                    .iter()
                    .position(|op| op.map == IDENTITY)
                {
                    self.ops.swap(o0 as usize, o0 as usize + k);
                }
                if len > 0 {
                    self.specs.push(GradSpec {
                        target: off,
                        len,
                        ops: Span(o0, self.ops.len() as u32),
                    });
                    self.index.extend(&sup);
                }
                self.storage[target as usize] = (off, len);
                support[target as usize] = sup;
            }
            self.grad.push(Span(s0, self.specs.len() as u32));
        }
    }

    /// Buffers sized for this tape.
    pub(super) fn buffers(&self) -> Buffers {
        Buffers {
            values: vec![0.0; self.slots],
            grads: vec![0.0; self.index.len()],
            args: vec![0.0; self.max_args],
            partials: vec![0.0; self.max_partials],
        }
    }

    fn prepare(&self, x: &[f64], u: &[f64], b: &mut Buffers) {
        if b.values.len() != self.slots || b.args.len() < self.max_args {
            *b = self.buffers();
        }
        let (v, n) = (self.vars, self.states);
        b.values[v..v + n].copy_from_slice(x);
        b.values[v + n..v + n + self.inputs].copy_from_slice(&u[..self.inputs]);
    }

    /// The rates `dx` at `(x, u)`: only the instructions they need, copies
    /// left out (the other slots of `b.values` are stale afterwards).
    pub(super) fn rates(&self, x: &[f64], u: &[f64], b: &mut Buffers, dx: &mut [f64]) {
        self.prepare(x, u, b);
        if let Some(run) = &self.compiled {
            if compiled_trms::rates(&self.terms, run, &mut b.values, dx) {
                return;
            }
        }
        for &i in &self.rates_program {
            self.value(&self.instrs[i as usize], b, false);
        }
        for (d, &s) in dx.iter_mut().zip(&self.rate_slots) {
            *d = b.values[s as usize];
        }
    }

    /// Every slot's value at `(x, u)` into `b.values`.
    pub(super) fn evaluate(&self, x: &[f64], u: &[f64], b: &mut Buffers) {
        self.prepare(x, u, b);
        for ins in &self.instrs {
            self.value(ins, b, false);
        }
    }

    /// One instruction's value(s); with `partials`, its partials too
    /// (in `b.partials`).
    #[inline(always)]
    fn value(&self, ins: &Instr, b: &mut Buffers, partials: bool) {
        let val = &mut b.values;
        match ins {
            Instr::Affine { target, c, terms } => {
                let t = terms.of(&self.terms);
                // Without a constant the sum starts from its first
                // product (`0 + k a` would cost an addition and turn a
                // product of -0 into +0).
                let (mut s, rest) = match t.split_first() {
                    Some((&(k, j), rest)) if c.to_bits() == 0 => (k * val[j as usize], rest),
                    _ => (*c, t),
                };
                for &(k, j) in rest {
                    s += k * val[j as usize];
                }
                val[*target as usize] = s;
                if partials {
                    for (p, &(k, _)) in b.partials.iter_mut().zip(terms.of(&self.terms)) {
                        *p = k;
                    }
                }
            }
            Instr::Copy { target, source } => {
                val[*target as usize] = val[*source as usize];
                if partials {
                    b.partials[0] = 1.0;
                }
            }
            Instr::Mul { target, a, b: m } => {
                let (x, y) = (val[*a as usize], val[*m as usize]);
                val[*target as usize] = x * y;
                if partials {
                    b.partials[0] = y;
                    b.partials[1] = x;
                }
            }
            Instr::Div { target, a, b: m } => {
                let (x, y) = (val[*a as usize], val[*m as usize]);
                let q = x / y;
                val[*target as usize] = q;
                if partials {
                    b.partials[0] = 1.0 / y;
                    b.partials[1] = -q / y;
                }
            }
            Instr::Law { target, law, args } => {
                let slots = args.of(&self.arg_slots);
                let a = &mut b.args[..slots.len()];
                for (a, &s) in a.iter_mut().zip(slots) {
                    *a = val[s as usize];
                }
                let p = &mut b.partials[..slots.len()];
                val[*target as usize] = law.eval(a, p);
            }
            Instr::Vector { law, args, outputs } => {
                let slots = args.of(&self.arg_slots);
                let a = &mut b.args[..slots.len()];
                for (a, &s) in a.iter_mut().zip(slots) {
                    *a = val[s as usize];
                }
                let outs = outputs.of(&self.out_slots);
                let np = outs.len() * slots.len();
                let first = outs[0] as usize;
                let (v, p) = (&mut val[first..first + outs.len()], &mut b.partials[..np]);
                if partials {
                    law.eval(a, v, p);
                } else {
                    law.values(a, v, p);
                }
            }
        }
    }

    /// Values and the sparse gradients of every slot at `(x, u)`.
    pub(super) fn differentiate(&self, x: &[f64], u: &[f64], b: &mut Buffers) {
        self.prepare_gradients(x, u, b);
        for i in 0..self.instrs.len() {
            self.chain_rule(i, b);
        }
    }

    /// Values and gradients of the rates only at `(x, u)` (the
    /// instructions of [`Tape::rates`]; the other slots are stale).
    pub(super) fn differentiate_rates(&self, x: &[f64], u: &[f64], b: &mut Buffers) {
        self.prepare_gradients(x, u, b);
        if let Some(run) = &self.compiled {
            if compiled_trms::differentiate_rates(&self.terms, run, &mut b.values, &mut b.grads) {
                return;
            }
        }
        for &i in &self.rates_program {
            self.chain_rule(i as usize, b);
        }
    }

    /// The slots a rate is read from (see [`Tape::gradient`]).
    pub(super) fn rate_slots(&self) -> impl Iterator<Item = usize> + '_ {
        self.rate_slots.iter().map(|&s| s as usize)
    }

    fn prepare_gradients(&self, x: &[f64], u: &[f64], b: &mut Buffers) {
        self.prepare(x, u, b);
        if b.grads.len() != self.index.len() {
            b.grads = vec![0.0; self.index.len()];
        }
        b.grads[..self.states + self.inputs].fill(1.0);
    }

    /// Instruction `i`'s value(s), partials and gradients.
    #[inline(always)]
    fn chain_rule(&self, i: usize, b: &mut Buffers) {
        let (ins, span) = (&self.instrs[i], &self.grad[i]);
        self.value(ins, b, true);
        for spec in span.of(&self.specs) {
            let (below, above) = b.grads.split_at_mut(spec.target as usize);
            let tg = &mut above[..spec.len as usize];
            let ops = spec.ops.of(&self.ops);
            // The first operand assigns when its support is the
            // target's (most often), so the target need not be zeroed.
            let rest = match ops.first() {
                Some(op) if op.map == IDENTITY => {
                    let p = b.partials[op.partial as usize];
                    let src = &below[op.src as usize..(op.src + op.len) as usize];
                    for (t, s) in tg.iter_mut().zip(src) {
                        *t = p * s;
                    }
                    &ops[1..]
                }
                _ => {
                    for t in tg.iter_mut() {
                        *t = 0.0;
                    }
                    ops
                }
            };
            for op in rest {
                let p = b.partials[op.partial as usize];
                let src = &below[op.src as usize..(op.src + op.len) as usize];
                if op.map == IDENTITY {
                    for (t, s) in tg.iter_mut().zip(src) {
                        *t += p * s;
                    }
                } else {
                    let map = &self.maps[op.map as usize..(op.map + op.len) as usize];
                    for (s, &k) in src.iter().zip(map) {
                        tg[k as usize] += p * s;
                    }
                }
            }
        }
    }

    /// The gradient of `slot` after [`Tape::differentiate`], as
    /// (independent index, partial) pairs: states `< n`, inputs `n + k`.
    pub(super) fn gradient<'a>(
        &'a self,
        slot: usize,
        b: &'a Buffers,
    ) -> impl Iterator<Item = (usize, f64)> + 'a {
        let (off, len) = self.storage[slot];
        let r = off as usize..(off + len) as usize;
        self.index[r.clone()]
            .iter()
            .zip(&b.grads[r])
            .map(|(&i, &g)| (i as usize, g))
    }

    /// Number of stored partials (the structural nonzeros of all slots'
    /// gradients, aliases counted once).
    pub(super) fn stored_partials(&self) -> usize {
        self.index.len()
    }
}
