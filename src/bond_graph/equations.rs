//! State equations from the causal graph.
//!
//! Every bond carries an effort and a flow variable; the causality says
//! which element computes each (the element that imposes the effort
//! computes it, the other computes the flow). The compiler turns every
//! element's constitutive relation into assignments of those variables
//! (plus one variable per TF/GY modulus), orders them by their data
//! dependencies (Kahn's topological sort; a cycle is an *algebraic loop*,
//! reported with its bonds and elements), and reads the state rates off
//! the storage bonds: `p' = e` on an I bond, `q' = f` on a C bond.
//!
//! The same schedule, run with a gradient row beside every value, gives
//! the exact Jacobian `df/dx` and the input Jacobian `df/du`: each law
//! reports its partials ([`super::law::Law::eval`]) and the chain rule is
//! applied assignment by assignment (forward-mode differentiation).

use std::sync::Arc;

use super::causality::Causality;
use super::graph::{Arg, BondGraph, Expr, Kind, Resistance};
use super::law::{FieldLaw, Law, Linear};
use super::tape::{Buffers, Tape};
use super::{BondGraphError, CausalIssue};

/// What an operand of a law refers to once compiled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Operand {
    Var(usize),
    State(usize),
    Input(usize),
}

#[derive(Clone)]
pub(super) enum Op {
    Law {
        law: Arc<dyn Law>,
        args: Vec<Operand>,
    },
    /// `modulus * x` or `x / modulus`, times `sign`.
    Scale {
        modulus: usize,
        x: usize,
        divide: bool,
    },
    Sum(Vec<(f64, usize)>),
    Field {
        law: Arc<dyn FieldLaw>,
        states: Vec<usize>,
        k: usize,
    },
}

#[derive(Clone)]
pub(super) struct Assignment {
    pub(super) target: usize,
    pub(super) op: Op,
}

/// One stored energy variable.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StateInfo {
    /// `element` for a one-port, `element[k]` for port `k` of a field.
    pub name: String,
    /// The storage element's index.
    pub element: usize,
    /// Its bond.
    pub bond: usize,
    /// True for I (momentum-like, `p' = e`), false for C (`q' = f`).
    pub inertial: bool,
}

/// Power supplied by the sources and dissipated in the R elements, W.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PowerAudit {
    /// Sum of `e f` over source bonds (positive out of the source).
    pub supplied: f64,
    /// Sum of `e f` over R bonds (positive into the R).
    pub dissipated: f64,
    /// Sum of the magnitudes of both.
    pub throughput: f64,
}

/// Evaluation buffers, reused between calls (no allocation per call).
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    tape: Buffers,
}

/// The compiled state equations of a bond graph.
#[derive(Clone)]
pub struct Equations {
    graph: BondGraph,
    causality: Causality,
    states: Vec<StateInfo>,
    inputs: usize,
    /// The ordered schedule, flattened (see [`super::tape`]).
    tape: Tape,
    /// Variable index of each state's rate.
    rate_var: Vec<usize>,
}

/// The variable index of a bond's effort or flow.
type VarOf = fn(usize) -> usize;

fn effort(b: usize) -> usize {
    2 * b
}
fn flow(b: usize) -> usize {
    2 * b + 1
}

impl Equations {
    /// Compiles `graph` with the causality of [`super::causality::assign`].
    pub fn new(graph: BondGraph) -> Result<Self, BondGraphError> {
        let causality = super::causality::assign(&graph)?;
        Self::with_causality(graph, causality)
    }

    fn with_causality(graph: BondGraph, causality: Causality) -> Result<Self, BondGraphError> {
        let g = &graph;
        let nb = g.bonds().len();
        // States, in element order then port order.
        let mut states = Vec::new();
        let mut first_state = vec![usize::MAX; g.elements().len()];
        for (e, el) in g.elements().iter().enumerate() {
            let inertial = matches!(el.kind, Kind::I(_) | Kind::IField(_));
            let n = el.kind.states();
            if n > 0 {
                first_state[e] = states.len();
            }
            for (k, b) in g.bonds_at(e).into_iter().enumerate().take(n) {
                let name = if matches!(el.kind, Kind::IField(_) | Kind::CField(_)) {
                    format!("{}[{k}]", el.name)
                } else {
                    el.name.clone()
                };
                states.push(StateInfo {
                    name,
                    element: e,
                    bond: b,
                    inertial,
                });
            }
        }
        let resolve = |a: &Arg, own: Operand, at: &str| -> Result<Operand, BondGraphError> {
            match a {
                Arg::Own => Ok(own),
                Arg::Input(k) => Ok(Operand::Input(*k)),
                Arg::State { element, port } => {
                    let e = g
                        .element_index(element)
                        .filter(|&e| *port < g.elements()[e].kind.states())
                        .ok_or_else(|| BondGraphError::UnknownState {
                            element: at.to_string(),
                            state: format!("{element}[{port}]"),
                        })?;
                    Ok(Operand::State(first_state[e] + port))
                }
            }
        };
        let expr = |x: &Expr, own: Operand, at: &str| -> Result<Op, BondGraphError> {
            Ok(Op::Law {
                law: x.law.clone(),
                args: x
                    .args
                    .iter()
                    .map(|a| resolve(a, own, at))
                    .collect::<Result<_, _>>()?,
            })
        };
        let mut schedule = Vec::new();
        let mut moduli = 0usize;
        let sigma = |b: usize, e: usize| if g.bonds()[b].to == e { 1.0 } else { -1.0 };
        for (e, el) in g.elements().iter().enumerate() {
            let at = g.bonds_at(e);
            let name = el.name.as_str();
            let receives = |b: usize| causality.receives_effort(e, b);
            match &el.kind {
                Kind::Se(x) => schedule.push(Assignment {
                    target: effort(at[0]),
                    op: expr(x, Operand::Var(usize::MAX), name)?,
                }),
                Kind::Sf(x) => schedule.push(Assignment {
                    target: flow(at[0]),
                    op: expr(x, Operand::Var(usize::MAX), name)?,
                }),
                Kind::I(x) => schedule.push(Assignment {
                    target: flow(at[0]),
                    op: expr(x, Operand::State(first_state[e]), name)?,
                }),
                Kind::C(x) => schedule.push(Assignment {
                    target: effort(at[0]),
                    op: expr(x, Operand::State(first_state[e]), name)?,
                }),
                Kind::R(r) => {
                    let b = at[0];
                    let (target, op) = match (r, receives(b)) {
                        (Resistance::Linear(k), false) => (
                            effort(b),
                            Op::Law {
                                law: Arc::new(Linear(*k)),
                                args: vec![Operand::Var(flow(b))],
                            },
                        ),
                        (Resistance::Linear(k), true) => (
                            flow(b),
                            Op::Law {
                                law: Arc::new(Linear(1.0 / *k)),
                                args: vec![Operand::Var(effort(b))],
                            },
                        ),
                        (Resistance::Effort(x), false) => {
                            (effort(b), expr(x, Operand::Var(flow(b)), name)?)
                        }
                        (Resistance::Flow(x), true) => {
                            (flow(b), expr(x, Operand::Var(effort(b)), name)?)
                        }
                        _ => unreachable!("SCAP fixes a one-form R's causality in step 1"),
                    };
                    schedule.push(Assignment { target, op });
                }
                Kind::Tf(x) | Kind::Gy(x) => {
                    let m = 2 * nb + moduli;
                    moduli += 1;
                    schedule.push(Assignment {
                        target: m,
                        op: expr(x, Operand::Var(usize::MAX), name)?,
                    });
                    let (b1, b2) = g.two_port(e);
                    let scale = |target, x, divide| Assignment {
                        target,
                        op: Op::Scale {
                            modulus: m,
                            x,
                            divide,
                        },
                    };
                    let tf = matches!(el.kind, Kind::Tf(_));
                    match (tf, receives(b2), receives(b1)) {
                        // TF, effort in at port 2: e1 = m e2, f2 = m f1.
                        (true, true, _) => {
                            schedule.push(scale(effort(b1), effort(b2), false));
                            schedule.push(scale(flow(b2), flow(b1), false));
                        }
                        // TF, effort in at port 1: e2 = e1 / m, f1 = f2 / m.
                        (true, false, _) => {
                            schedule.push(scale(effort(b2), effort(b1), true));
                            schedule.push(scale(flow(b1), flow(b2), true));
                        }
                        // GY, flows in: e1 = r f2, e2 = r f1.
                        (false, false, false) => {
                            schedule.push(scale(effort(b1), flow(b2), false));
                            schedule.push(scale(effort(b2), flow(b1), false));
                        }
                        // GY, efforts in: f2 = e1 / r, f1 = e2 / r.
                        _ => {
                            schedule.push(scale(flow(b2), effort(b1), true));
                            schedule.push(scale(flow(b1), effort(b2), true));
                        }
                    }
                }
                Kind::Zero | Kind::One => {
                    let zero = matches!(el.kind, Kind::Zero);
                    // The strong bond: gives a 0-junction its effort,
                    // takes a 1-junction's flow as its own.
                    let s = at
                        .iter()
                        .copied()
                        .find(|&b| receives(b) == zero)
                        .expect("SCAP leaves one strong bond per junction");
                    let (common, summed): (VarOf, VarOf) =
                        if zero { (effort, flow) } else { (flow, effort) };
                    let mut terms = Vec::new();
                    for &b in at.iter().filter(|&&b| b != s) {
                        schedule.push(Assignment {
                            target: common(b),
                            op: Op::Sum(vec![(1.0, common(s))]),
                        });
                        terms.push((-sigma(s, e) * sigma(b, e), summed(b)));
                    }
                    schedule.push(Assignment {
                        target: summed(s),
                        op: Op::Sum(terms),
                    });
                }
                Kind::IField(law) | Kind::CField(law) => {
                    let inertial = matches!(el.kind, Kind::IField(_));
                    let st: Vec<usize> = (0..law.ports()).map(|k| first_state[e] + k).collect();
                    for (k, &b) in at.iter().enumerate() {
                        schedule.push(Assignment {
                            target: if inertial { flow(b) } else { effort(b) },
                            op: Op::Field {
                                law: law.clone(),
                                states: st.clone(),
                                k,
                            },
                        });
                    }
                }
            }
        }
        let vars = 2 * nb + moduli;
        let schedule = order(g, schedule, vars)?;
        let rate_var: Vec<usize> = states
            .iter()
            .map(|s| {
                if s.inertial {
                    effort(s.bond)
                } else {
                    flow(s.bond)
                }
            })
            .collect();
        let inputs = graph.inputs();
        let tape = Tape::compile(&schedule, vars, states.len(), inputs, &rate_var);
        Ok(Self {
            graph,
            causality,
            states,
            inputs,
            tape,
            rate_var,
        })
    }

    /// The graph.
    pub fn graph(&self) -> &BondGraph {
        &self.graph
    }

    /// The causality assigned.
    pub fn causality(&self) -> &Causality {
        &self.causality
    }

    /// The states (energy variables), in the order of the state vector.
    pub fn states(&self) -> &[StateInfo] {
        &self.states
    }

    /// Index of the state named `name` (`element` or `element[k]`).
    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.states.iter().position(|s| s.name == name)
    }

    /// Number of external inputs.
    pub fn inputs(&self) -> usize {
        self.inputs
    }

    /// A workspace sized for these equations.
    pub fn workspace(&self) -> Workspace {
        Workspace {
            tape: self.tape.buffers(),
        }
    }

    /// True when the rates and their Jacobian ([`Equations::rates_only`],
    /// [`Equations::jacobian_entries`]) run straight-line code compiled
    /// ahead of time for this graph's structure (the full TRMS with the
    /// default effects, whatever its parameter values; see
    /// [`super::codegen`]), false when they run the tape's interpreter.
    /// Both give bit-identical results.
    pub fn is_compiled(&self) -> bool {
        self.tape.is_compiled()
    }

    /// These equations with the tape's interpreter only, whatever
    /// [`Equations::is_compiled`] says: the reference the compiled code is
    /// checked against.
    pub fn interpreted(&self) -> Self {
        Self {
            tape: self.tape.interpreted(),
            ..self.clone()
        }
    }

    /// The compiled tape (for the code generator).
    pub(super) fn tape(&self) -> &Tape {
        &self.tape
    }

    /// Number of partial derivatives the Jacobian stores: the structural
    /// nonzeros of the gradients of all bond variables (see
    /// [`super::tape`]), against `(n + m)` per variable for dense rows.
    pub fn stored_partials(&self) -> usize {
        self.tape.stored_partials()
    }

    fn check_sizes(&self, x: &[f64], u: &[f64]) {
        assert_eq!(x.len(), self.states.len(), "state vector length");
        assert!(u.len() >= self.inputs, "input vector length");
    }

    /// Evaluates every bond variable at `(x, u)` into `ws`.
    pub fn evaluate(&self, x: &[f64], u: &[f64], ws: &mut Workspace) {
        self.check_sizes(x, u);
        self.tape.evaluate(x, u, &mut ws.tape);
    }

    /// The state rates `x' = f(x, u)`.
    /// Every bond variable is evaluated (as by [`Equations::evaluate`]),
    /// so the efforts, flows and powers of `ws` are those at `(x, u)`.
    pub fn rates(&self, x: &[f64], u: &[f64], ws: &mut Workspace, dx: &mut [f64]) {
        self.evaluate(x, u, ws);
        for (d, &v) in dx.iter_mut().zip(&self.rate_var) {
            *d = ws.tape.values[v];
        }
    }

    /// The state rates alone, as the integrator needs them: only the
    /// instructions they depend on are run, without the copies of
    /// junction variables (about half of the tape of the full TRMS). The
    /// bond variables of `ws` are not all updated: read efforts, flows
    /// and powers after [`Equations::rates`] or [`Equations::evaluate`].
    pub fn rates_only(&self, x: &[f64], u: &[f64], ws: &mut Workspace, dx: &mut [f64]) {
        self.check_sizes(x, u);
        self.tape.rates(x, u, &mut ws.tape, dx);
    }

    /// The rates and their exact Jacobians: `jx[i * n + j] = df_i/dx_j`
    /// (`n` states), `ju[i * m + k] = df_i/du_k` (`m` inputs).
    /// Forward-mode differentiation over the sparse supports of the
    /// compiled tape ([`super::tape`]); the entries outside the structure
    /// are zero.
    pub fn jacobian(
        &self,
        x: &[f64],
        u: &[f64],
        ws: &mut Workspace,
        dx: &mut [f64],
        jx: &mut [f64],
        ju: &mut [f64],
    ) {
        self.check_sizes(x, u);
        let (n, m) = (self.states.len(), self.inputs);
        self.tape.differentiate(x, u, &mut ws.tape);
        jx[..n * n].fill(0.0);
        ju[..n * m].fill(0.0);
        for (i, &v) in self.rate_var.iter().enumerate() {
            dx[i] = ws.tape.values[v];
            for (j, g) in self.tape.gradient(v, &ws.tape) {
                if j < n {
                    jx[i * n + j] = g;
                } else {
                    ju[i * m + j - n] = g;
                }
            }
        }
    }

    /// The structural nonzeros of the Jacobians at `(x, u)`, without a
    /// dense matrix: `entry(i, j, df_i/dx_j)` for `j < n`, and
    /// `entry(i, n + k, df_i/du_k)` for the inputs. Each `(i, j)` comes
    /// once; the entries not reported are zero. As for
    /// [`Equations::rates_only`], only what the rates need is evaluated:
    /// read bond variables and power gradients after
    /// [`Equations::jacobian`].
    pub fn jacobian_entries(
        &self,
        x: &[f64],
        u: &[f64],
        ws: &mut Workspace,
        mut entry: impl FnMut(usize, usize, f64),
    ) {
        self.check_sizes(x, u);
        self.tape.differentiate_rates(x, u, &mut ws.tape);
        for (i, v) in self.tape.rate_slots().enumerate() {
            for (j, g) in self.tape.gradient(v, &ws.tape) {
                entry(i, j, g);
            }
        }
    }

    /// Every bond variable and its exact gradient with respect to the
    /// states and inputs at `(x, u)` (forward mode over the tape, as for
    /// [`Equations::jacobian`]): read them with [`Equations::effort`],
    /// [`Equations::flow`], [`Equations::effort_gradient`] and
    /// [`Equations::flow_gradient`].
    pub fn differentiate(&self, x: &[f64], u: &[f64], ws: &mut Workspace) {
        self.check_sizes(x, u);
        self.tape.differentiate(x, u, &mut ws.tape);
    }

    /// The gradient of bond `b`'s effort after [`Equations::differentiate`]
    /// (or [`Equations::jacobian`]): its structural nonzeros as
    /// `(j, de/dx_j)` for states `j < n` and `(n + k, de/du_k)` for inputs.
    pub fn effort_gradient<'a>(
        &'a self,
        ws: &'a Workspace,
        b: usize,
    ) -> impl Iterator<Item = (usize, f64)> + 'a {
        self.tape.gradient(effort(b), &ws.tape)
    }

    /// The gradient of bond `b`'s flow, as [`Equations::effort_gradient`].
    pub fn flow_gradient<'a>(
        &'a self,
        ws: &'a Workspace,
        b: usize,
    ) -> impl Iterator<Item = (usize, f64)> + 'a {
        self.tape.gradient(flow(b), &ws.tape)
    }

    /// Effort of bond `b` after [`Equations::evaluate`].
    pub fn effort(&self, ws: &Workspace, b: usize) -> f64 {
        ws.tape.values[effort(b)]
    }

    /// Flow of bond `b` after [`Equations::evaluate`].
    pub fn flow(&self, ws: &Workspace, b: usize) -> f64 {
        ws.tape.values[flow(b)]
    }

    /// Power `e f` on bond `b` (positive in its direction) after
    /// [`Equations::evaluate`].
    pub fn power(&self, ws: &Workspace, b: usize) -> f64 {
        ws.tape.values[effort(b)] * ws.tape.values[flow(b)]
    }

    /// The power audit after [`Equations::evaluate`]: what the sources
    /// supply, what the R elements dissipate, and the throughput (the sum
    /// of their magnitudes), so that `dH/dt = supplied - dissipated` can be
    /// checked on any graph.
    pub fn power_audit(&self, ws: &Workspace) -> PowerAudit {
        let mut a = PowerAudit::default();
        for (b, bond) in self.graph.bonds().iter().enumerate() {
            let p = self.power(ws, b);
            match (
                &self.graph.elements()[bond.from].kind,
                &self.graph.elements()[bond.to].kind,
            ) {
                (Kind::Se(_) | Kind::Sf(_), _) => {
                    a.supplied += p;
                    a.throughput += p.abs();
                }
                (_, Kind::R(_)) => {
                    a.dissipated += p;
                    a.throughput += p.abs();
                }
                _ => {}
            }
        }
        a
    }

    /// The gradients with respect to the states of the three sums of
    /// [`Equations::power_audit`] (supplied, dissipated, throughput),
    /// valid after [`Equations::jacobian`] at the same point: each bond's
    /// `d(e f) = e df + f de` from the gradients the Jacobian computed.
    pub fn power_audit_gradient(&self, ws: &Workspace) -> [Vec<f64>; 3] {
        let n = self.states.len();
        let mut out = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        for (b, bond) in self.graph.bonds().iter().enumerate() {
            let which = match (
                &self.graph.elements()[bond.from].kind,
                &self.graph.elements()[bond.to].kind,
            ) {
                (Kind::Se(_) | Kind::Sf(_), _) => 0,
                (_, Kind::R(_)) => 1,
                _ => continue,
            };
            let (e, f) = (ws.tape.values[effort(b)], ws.tape.values[flow(b)]);
            let sign = (e * f).signum();
            // d(e f) = e df + f de, over the two sparse gradients.
            let de = self
                .tape
                .gradient(effort(b), &ws.tape)
                .map(|(j, g)| (j, f * g));
            let df = self
                .tape
                .gradient(flow(b), &ws.tape)
                .map(|(j, g)| (j, e * g));
            for (j, g) in de.chain(df).filter(|&(j, _)| j < n) {
                out[which][j] += g;
                out[2][j] += sign * g;
            }
        }
        out
    }

    /// Energy stored in element `e` at state `x` (`None` if its law gives
    /// none, or `e` stores nothing).
    pub fn element_energy(&self, e: usize, x: &[f64]) -> Option<f64> {
        let first = self.states.iter().position(|s| s.element == e)?;
        match &self.graph.elements()[e].kind {
            Kind::I(l) | Kind::C(l) if l.args.len() == 1 && l.args[0] == Arg::Own => {
                l.law.energy(x[first])
            }
            Kind::IField(l) | Kind::CField(l) => l.energy(&x[first..first + l.ports()]),
            _ => None,
        }
    }

    /// Total stored energy (`None` if one storage law gives none).
    pub fn stored_energy(&self, x: &[f64]) -> Option<f64> {
        let mut total = 0.0;
        let mut e_prev = usize::MAX;
        for s in &self.states {
            if s.element != e_prev {
                total += self.element_energy(s.element, x)?;
                e_prev = s.element;
            }
        }
        Some(total)
    }
}

/// Orders the assignments so that each follows those it reads; a cycle is
/// an algebraic loop, reported with the bonds of its variables and the
/// elements that compute them.
fn order(
    g: &BondGraph,
    schedule: Vec<Assignment>,
    vars: usize,
) -> Result<Vec<Assignment>, BondGraphError> {
    let nb = g.bonds().len();
    let mut producer = vec![usize::MAX; vars];
    for (i, a) in schedule.iter().enumerate() {
        producer[a.target] = i;
    }
    let deps = |a: &Assignment| -> Vec<usize> {
        match &a.op {
            Op::Law { args, .. } => args
                .iter()
                .filter_map(|o| match o {
                    Operand::Var(v) => Some(*v),
                    _ => None,
                })
                .collect(),
            Op::Scale { modulus, x, .. } => vec![*modulus, *x],
            Op::Sum(t) => t.iter().map(|&(_, v)| v).collect(),
            Op::Field { .. } => Vec::new(),
        }
    };
    let n = schedule.len();
    let mut indegree = vec![0usize; n];
    let mut users: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, a) in schedule.iter().enumerate() {
        for v in deps(a) {
            let p = producer[v];
            users[p].push(i);
            indegree[i] += 1;
        }
    }
    let mut ready: Vec<usize> = (0..n).filter(|&i| indegree[i] == 0).collect();
    let mut out = Vec::with_capacity(n);
    while let Some(i) = ready.pop() {
        out.push(i);
        for &u in &users[i] {
            indegree[u] -= 1;
            if indegree[u] == 0 {
                ready.push(u);
            }
        }
    }
    if out.len() < n {
        // Walk back along unresolved dependencies until a node repeats.
        let mut i = (0..n).find(|&i| indegree[i] > 0).unwrap_or(0);
        let mut path = Vec::new();
        while !path.contains(&i) {
            path.push(i);
            i = deps(&schedule[i])
                .into_iter()
                .map(|v| producer[v])
                .find(|&p| indegree[p] > 0)
                .unwrap_or(i);
        }
        let start = path.iter().position(|&p| p == i).unwrap_or(0);
        let mut bonds = Vec::new();
        let mut elements = Vec::new();
        for &p in &path[start..] {
            let t = schedule[p].target;
            if t < 2 * nb {
                let b = &g.bonds()[t / 2];
                let name = format!("{}.{}", b.name, if t.is_multiple_of(2) { "e" } else { "f" });
                bonds.push(name);
                for e in [b.from, b.to] {
                    let en = &g.elements()[e].name;
                    if !elements.contains(en) {
                        elements.push(en.clone());
                    }
                }
            }
        }
        return Err(BondGraphError::Causality(vec![
            CausalIssue::AlgebraicLoop { elements, bonds },
        ]));
    }
    let mut slots: Vec<Option<Assignment>> = schedule.into_iter().map(Some).collect();
    Ok(out.into_iter().filter_map(|i| slots[i].take()).collect())
}
