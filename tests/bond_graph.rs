//! The bond-graph core on textbook graphs: causal strokes, state
//! equations and Jacobians against independent derivations, and the
//! causality problems reported by name.

use trms::bond_graph::law::{FnLaw, LinearField};
use trms::bond_graph::{
    Arg, BondGraph, BondGraphError, CausalIssue, Equations, Expr, Kind, Resistance,
};

fn receives(eq: &Equations, element: &str, bond: &str) -> bool {
    let g = eq.graph();
    eq.causality().receives_effort(
        g.element_index(element).unwrap(),
        g.bond_index(bond).unwrap(),
    )
}

fn rates(eq: &Equations, x: &[f64], u: &[f64]) -> Vec<f64> {
    let mut ws = eq.workspace();
    let mut dx = vec![0.0; x.len()];
    eq.rates(x, u, &mut ws, &mut dx);
    dx
}

/// The Jacobian of the compiled equations equals central differences of
/// their own rates (rel. 1e-6), which checks the chain rule, not physics.
fn check_jacobian(eq: &Equations, x: &[f64], u: &[f64]) {
    let (n, m) = (x.len(), u.len());
    let mut ws = eq.workspace();
    let (mut dx, mut jx, mut ju) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n * m]);
    eq.jacobian(x, u, &mut ws, &mut dx, &mut jx, &mut ju);
    assert_eq!(dx, rates(eq, x, u));
    for j in 0..n + m {
        let (mut xp, mut xm, mut up, mut um) = (x.to_vec(), x.to_vec(), u.to_vec(), u.to_vec());
        let h = 1e-6 * (1.0 + if j < n { x[j].abs() } else { u[j - n].abs() });
        if j < n {
            xp[j] += h;
            xm[j] -= h;
        } else {
            up[j - n] += h;
            um[j - n] -= h;
        }
        let (fp, fm) = (rates(eq, &xp, &up), rates(eq, &xm, &um));
        for i in 0..n {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            let an = if j < n {
                jx[i * n + j]
            } else {
                ju[i * m + j - n]
            };
            assert!(
                (an - fd).abs() <= 1e-6 * (1.0 + fd.abs()),
                "d f{i} / d {j}: analytic {an}, differences {fd}"
            );
        }
    }
}

/// Se:F -> 1 -> {I:m, C:1/k, R:b}, the force an input.
fn mass_spring_damper(m: f64, k: f64, b: f64) -> Equations {
    let mut g = BondGraph::new();
    g.add(
        "F",
        Kind::Se(Expr::new(
            trms::bond_graph::law::Linear(1.0),
            vec![Arg::Input(0)],
        )),
    )
    .unwrap();
    g.add("v", Kind::One).unwrap();
    g.add("m", Kind::I(Expr::linear(1.0 / m))).unwrap();
    g.add("k", Kind::C(Expr::linear(k))).unwrap();
    g.add("b", Kind::R(Resistance::Linear(b))).unwrap();
    g.bond("b_F", "F", "v").unwrap();
    g.bond("b_m", "v", "m").unwrap();
    g.bond("b_k", "v", "k").unwrap();
    g.bond("b_b", "v", "b").unwrap();
    Equations::new(g).unwrap()
}

#[test]
fn mass_spring_damper_strokes_and_state_equations() {
    let (m, k, b) = (2.0, 50.0, 0.7);
    let eq = mass_spring_damper(m, k, b);
    // Se imposes effort on the junction; I receives effort (integral);
    // C and R impose effort on the junction; the junction's flow comes
    // from I.
    assert!(receives(&eq, "v", "b_F"));
    assert!(receives(&eq, "m", "b_m"));
    assert!(receives(&eq, "v", "b_k"));
    assert!(receives(&eq, "v", "b_b"));
    assert_eq!(eq.states().len(), 2);
    let (ip, iq) = (eq.state_index("m").unwrap(), eq.state_index("k").unwrap());
    // p' = F - k q - b p / m, q' = p / m (Newton with Hooke and viscous).
    let (p, q, f) = (0.3, -0.02, 1.5);
    let mut x = [0.0; 2];
    x[ip] = p;
    x[iq] = q;
    let dx = rates(&eq, &x, &[f]);
    assert!((dx[ip] - (f - k * q - b * p / m)).abs() < 1e-14);
    assert!((dx[iq] - p / m).abs() < 1e-15);
    // The Jacobian: [[-b/m, -k], [1/m, 0]] in (p, q) and df/dF = (1, 0).
    let mut ws = eq.workspace();
    let (mut d, mut jx, mut ju) = ([0.0; 2], [0.0; 4], [0.0; 2]);
    eq.jacobian(&x, &[f], &mut ws, &mut d, &mut jx, &mut ju);
    assert_eq!(jx[ip * 2 + ip], -b / m);
    assert_eq!(jx[ip * 2 + iq], -k);
    assert_eq!(jx[iq * 2 + ip], 1.0 / m);
    assert_eq!(jx[iq * 2 + iq], 0.0);
    assert_eq!(ju[ip], 1.0);
    assert_eq!(ju[iq], 0.0);
    // Powers: the source's equals the storage rates plus dissipation.
    eq.evaluate(&x, &[f], &mut ws);
    let g = eq.graph();
    let pw = |n: &str| eq.power(&ws, g.bond_index(n).unwrap());
    assert!((pw("b_F") - pw("b_m") - pw("b_k") - pw("b_b")).abs() < 1e-15);
    assert!((pw("b_b") - b * (p / m).powi(2)).abs() < 1e-15);
    // Stored energy p^2/2m + k q^2/2.
    let h = eq.stored_energy(&x).unwrap();
    assert!((h - (p * p / (2.0 * m) + 0.5 * k * q * q)).abs() < 1e-15);
}

#[test]
fn dc_motor_driving_an_inertia() {
    // Se:V -> 1_e {R:Ra, I:La} -> GY:K -> 1_m {I:J, R:b}.
    let (ra, la, ka, j, b) = (8.0, 0.86e-3, 0.0202, 2.54e-4, 3.8e-5);
    let mut g = BondGraph::new();
    g.add(
        "V",
        Kind::Se(Expr::new(
            trms::bond_graph::law::Linear(1.0),
            vec![Arg::Input(0)],
        )),
    )
    .unwrap();
    g.add("i", Kind::One).unwrap();
    g.add("Ra", Kind::R(Resistance::Linear(ra))).unwrap();
    g.add("La", Kind::I(Expr::linear(1.0 / la))).unwrap();
    g.add("K", Kind::Gy(Expr::constant(ka))).unwrap();
    g.add("w", Kind::One).unwrap();
    g.add("J", Kind::I(Expr::linear(1.0 / j))).unwrap();
    g.add("b", Kind::R(Resistance::Linear(b))).unwrap();
    for (n, a, c) in [
        ("1", "V", "i"),
        ("2", "i", "Ra"),
        ("3", "i", "La"),
        ("4", "i", "K"),
        ("5", "K", "w"),
        ("6", "w", "J"),
        ("7", "w", "b"),
    ] {
        g.bond(n, a, c).unwrap();
    }
    let eq = Equations::new(g).unwrap();
    // Both inertias integral; the GY receives flow on both sides (its
    // junctions receive effort from it).
    assert!(receives(&eq, "La", "3"));
    assert!(receives(&eq, "J", "6"));
    assert!(receives(&eq, "i", "4"));
    assert!(receives(&eq, "w", "5"));
    assert!(eq.causality().arbitrary.is_empty());
    let (il, ij) = (eq.state_index("La").unwrap(), eq.state_index("J").unwrap());
    let (lam, p, v) = (1e-3, 0.01, 6.0);
    let mut x = [0.0; 2];
    x[il] = lam;
    x[ij] = p;
    let dx = rates(&eq, &x, &[v]);
    let (cur, w) = (lam / la, p / j);
    // La di/dt = V - Ra i - K w; J dw/dt = K i - b w.
    assert!((dx[il] - (v - ra * cur - ka * w)).abs() < 1e-12);
    assert!((dx[ij] - (ka * cur - b * w)).abs() < 1e-15);
    check_jacobian(&eq, &x, &[v]);
}

/// The spring pendulum of Mukherjee, Karmakar and Samantaray's bond-graph book (ch. 5), sect. 5.3, example 1, in the
/// Cartesian form of Fig. 5.4(b): the mass's inertias on the inertial
/// velocities, the spring and damper on the length rate L' reached
/// through TFs of moduli x/L and y/L (modulated by the observer states),
/// gravity on y (pointing down, y downwards as in eq. 5.2).
fn spring_pendulum(m: f64, k: f64, rr: f64, r0: f64, grav: f64) -> Equations {
    let mut g = BondGraph::new();
    let obs = || Kind::C(Expr::constant(0.0));
    for (n, kind) in [
        ("Ix", Kind::I(Expr::linear(1.0 / m))),
        ("Iy", Kind::I(Expr::linear(1.0 / m))),
        ("vx", Kind::One),
        ("vy", Kind::One),
        ("mg", Kind::Se(Expr::constant(m * grav))),
        ("Qx", obs()),
        ("Qy", obs()),
        ("QL", obs()),
        ("L", Kind::Zero),
        ("dL", Kind::One),
        (
            "K",
            Kind::C(Expr::new(
                FnLaw::new("k (L - r0)", move |a: &[f64], d: &mut [f64]| {
                    d[0] = k;
                    k * (a[0] - r0)
                }),
                vec![Arg::state("QL")],
            )),
        ),
        ("Rr", Kind::R(Resistance::Linear(rr))),
    ] {
        g.add(n, kind).unwrap();
    }
    let modulus = |c: &'static str| {
        Kind::Tf(Expr::new(
            FnLaw::new(format!("{c}/L"), |a: &[f64], d: &mut [f64]| {
                d[0] = 1.0 / a[1];
                d[1] = -a[0] / (a[1] * a[1]);
                a[0] / a[1]
            }),
            vec![
                Arg::state(if c == "x" { "Qx" } else { "Qy" }),
                Arg::state("QL"),
            ],
        ))
    };
    g.add("TFx", modulus("x")).unwrap();
    g.add("TFy", modulus("y")).unwrap();
    for (a, b) in [
        ("vx", "Ix"),
        ("vy", "Iy"),
        ("mg", "vy"),
        ("vx", "Qx"),
        ("vy", "Qy"),
        ("vx", "TFx"),
        ("vy", "TFy"),
        ("TFx", "L"),
        ("TFy", "L"),
        ("L", "dL"),
        ("dL", "K"),
        ("dL", "Rr"),
        ("dL", "QL"),
    ] {
        g.connect(a, b).unwrap();
    }
    Equations::new(g).unwrap()
}

#[test]
fn spring_pendulum_in_noninertial_coordinates() {
    let (m, k, rr, r0, grav) = (0.5, 40.0, 0.3, 1.0, 9.81);
    let eq = spring_pendulum(m, k, rr, r0, grav);
    assert!(eq.causality().arbitrary.is_empty());
    // Integral causality on both inertias; the TFs take flow from the
    // velocity junctions; the length junction's effort comes from dL.
    assert!(receives(&eq, "Ix", "vx->Ix"));
    assert!(receives(&eq, "Iy", "vy->Iy"));
    assert!(receives(&eq, "TFx", "TFx->L"));
    assert!(receives(&eq, "L", "L->dL"));
    // A state in polar form: r, theta (from the downward vertical), rates.
    let (r, th, rd, thd) = (1.2_f64, 0.4_f64, -0.3, 0.8);
    let (s, c) = th.sin_cos();
    let (xv, yv) = (rd * s + r * c * thd, rd * c - r * s * thd);
    let idx = |n: &str| eq.state_index(n).unwrap();
    let mut x = vec![0.0; eq.states().len()];
    x[idx("Ix")] = m * xv;
    x[idx("Iy")] = m * yv;
    x[idx("Qx")] = r * s;
    x[idx("Qy")] = r * c;
    x[idx("QL")] = r;
    let dx = rates(&eq, &x, &[]);
    // Lagrange in polar coordinates (independent of the graph):
    // r'' = r th'^2 + g cos th - k (r - r0)/m - Rr r'/m,
    // th'' = -(2 r' th' + g sin th) / r.
    let rdd = r * thd * thd + grav * c - k * (r - r0) / m - rr * rd / m;
    let thdd = -(2.0 * rd * thd + grav * s) / r;
    // x = r sin th, y = r cos th, twice differentiated.
    let xdd = rdd * s + 2.0 * rd * thd * c + r * thdd * c - r * thd * thd * s;
    let ydd = rdd * c - 2.0 * rd * thd * s - r * thdd * s - r * thd * thd * c;
    assert!(
        (dx[idx("Ix")] / m - xdd).abs() < 1e-12,
        "{} vs {xdd}",
        dx[idx("Ix")] / m
    );
    assert!((dx[idx("Iy")] / m - ydd).abs() < 1e-12);
    assert!((dx[idx("QL")] - rd).abs() < 1e-14);
    assert!((dx[idx("Qx")] - xv).abs() < 1e-15);
    check_jacobian(&eq, &x, &[]);
}

#[test]
fn polar_pendulum_junction_structure_is_a_causal_loop() {
    // Fig. 5.4(a) of Mukherjee, Karmakar and Samantaray's bond-graph book (ch. 5): inertias on x', y', reached from the
    // noninertial r', theta' junctions through TFs; the book notes that
    // this junction structure is a causal loop.
    let mut g = BondGraph::new();
    for (n, kind) in [
        ("Ix", Kind::I(Expr::linear(2.0))),
        ("Iy", Kind::I(Expr::linear(2.0))),
        ("x", Kind::Zero),
        ("y", Kind::Zero),
        ("r", Kind::One),
        ("th", Kind::One),
        ("K", Kind::C(Expr::linear(40.0))),
        ("TF1", Kind::Tf(Expr::constant(0.4))),
        ("TF2", Kind::Tf(Expr::constant(1.1))),
        ("TF3", Kind::Tf(Expr::constant(0.9))),
        ("TF4", Kind::Tf(Expr::constant(-0.5))),
    ] {
        g.add(n, kind).unwrap();
    }
    for (a, b) in [
        ("x", "Ix"),
        ("y", "Iy"),
        ("r", "K"),
        ("r", "TF1"),
        ("TF1", "x"),
        ("th", "TF2"),
        ("TF2", "x"),
        ("r", "TF3"),
        ("TF3", "y"),
        ("th", "TF4"),
        ("TF4", "y"),
    ] {
        g.connect(a, b).unwrap();
    }
    match Equations::new(g) {
        Err(BondGraphError::Causality(issues)) => {
            assert_eq!(issues.len(), 1, "{issues:?}");
            match &issues[0] {
                CausalIssue::AlgebraicLoop { elements, bonds } => {
                    assert!(elements.iter().any(|e| e.starts_with("TF")), "{elements:?}");
                    assert!(bonds.iter().any(|b| b.contains("TF")), "{bonds:?}");
                }
                other => panic!("expected a causal loop, got {other}"),
            }
        }
        Ok(_) => panic!("a causal loop was compiled"),
        Err(e) => panic!("unexpected error {e}"),
    }
}

#[test]
fn rigidly_coupled_inertias_report_differential_causality_by_name() {
    let mut g = BondGraph::new();
    g.add("F", Kind::Se(Expr::constant(1.0))).unwrap();
    g.add("v", Kind::One).unwrap();
    g.add("m1", Kind::I(Expr::linear(1.0))).unwrap();
    g.add("m2", Kind::I(Expr::linear(0.5))).unwrap();
    g.bond("a", "F", "v").unwrap();
    g.bond("b", "v", "m1").unwrap();
    g.bond("c", "v", "m2").unwrap();
    let err = Equations::new(g).err().expect("must fail");
    assert_eq!(
        err,
        BondGraphError::Causality(vec![CausalIssue::Differential {
            element: "m2".into(),
            bond: "c".into()
        }])
    );
    assert!(err.to_string().contains("'m2'") && err.to_string().contains("'c'"));
}

#[test]
fn two_effort_sources_on_a_zero_junction_are_a_conflict_named_there() {
    let mut g = BondGraph::new();
    g.add("E1", Kind::Se(Expr::constant(1.0))).unwrap();
    g.add("E2", Kind::Se(Expr::constant(2.0))).unwrap();
    g.add("n", Kind::Zero).unwrap();
    g.add("C1", Kind::C(Expr::linear(1.0))).unwrap();
    g.bond("a", "E1", "n").unwrap();
    g.bond("b", "E2", "n").unwrap();
    g.bond("c", "n", "C1").unwrap();
    match Equations::new(g).err().expect("must fail") {
        BondGraphError::Causality(issues) => {
            // E1's causality, propagated through n, leaves E2 no way to
            // impose its effort on its bond b.
            assert!(
                issues.contains(&CausalIssue::Conflict {
                    element: "E2".into(),
                    bond: "b".into()
                }),
                "{issues:?}"
            );
            // C1 is forced to derivative causality by the sources.
            assert!(issues.contains(&CausalIssue::Differential {
                element: "C1".into(),
                bond: "c".into()
            }));
        }
        e => panic!("{e}"),
    }
}

#[test]
fn resistive_loop_is_reported_as_an_algebraic_loop() {
    // Se -> 1 {R1} -> 0 {R2, R3}: no storage fixes the R causalities.
    let mut g = BondGraph::new();
    g.add("E", Kind::Se(Expr::constant(1.0))).unwrap();
    g.add("s", Kind::One).unwrap();
    g.add("p", Kind::Zero).unwrap();
    for r in ["R1", "R2", "R3"] {
        g.add(r, Kind::R(Resistance::Linear(2.0))).unwrap();
    }
    for (a, b) in [
        ("E", "s"),
        ("s", "R1"),
        ("s", "p"),
        ("p", "R2"),
        ("p", "R3"),
    ] {
        g.connect(a, b).unwrap();
    }
    match Equations::new(g).err().expect("must fail") {
        BondGraphError::Causality(issues) => match &issues[..] {
            [CausalIssue::AlgebraicLoop { elements, .. }] => {
                assert!(elements.iter().any(|e| e.starts_with('R')), "{elements:?}")
            }
            other => panic!("{other:?}"),
        },
        e => panic!("{e}"),
    }
}

#[test]
fn two_port_inertia_field_gives_coupled_state_equations() {
    // Se:F1 -> 1a, Se:F2 -> 1b, both into a 2-port I field with
    // inverse mass matrix M^-1 (coupled), and R on each junction.
    let minv = [2.0, 0.5, 0.5, 1.0];
    let mut g = BondGraph::new();
    g.add("F1", Kind::Se(Expr::constant(0.3))).unwrap();
    g.add("F2", Kind::Se(Expr::constant(-0.2))).unwrap();
    g.add("a", Kind::One).unwrap();
    g.add("b", Kind::One).unwrap();
    g.add("Ra", Kind::R(Resistance::Linear(0.1))).unwrap();
    g.add("Rb", Kind::R(Resistance::Linear(0.4))).unwrap();
    g.add(
        "M",
        Kind::IField(std::sync::Arc::new(
            LinearField::new(2, minv.to_vec()).unwrap(),
        )),
    )
    .unwrap();
    for (x, y) in [
        ("F1", "a"),
        ("F2", "b"),
        ("a", "Ra"),
        ("b", "Rb"),
        ("a", "M"),
        ("b", "M"),
    ] {
        g.connect(x, y).unwrap();
    }
    let eq = Equations::new(g).unwrap();
    let p = [0.7, -0.4];
    let v = [
        minv[0] * p[0] + minv[1] * p[1],
        minv[2] * p[0] + minv[3] * p[1],
    ];
    let dx = rates(&eq, &p, &[]);
    assert!((dx[0] - (0.3 - 0.1 * v[0])).abs() < 1e-15);
    assert!((dx[1] - (-0.2 - 0.4 * v[1])).abs() < 1e-15);
    check_jacobian(&eq, &p, &[]);
    let e = eq.stored_energy(&p).unwrap();
    assert!((e - 0.5 * (p[0] * v[0] + p[1] * v[1])).abs() < 1e-15);
}

#[test]
fn bonds_of_storage_must_point_into_it() {
    let mut g = BondGraph::new();
    g.add("m", Kind::I(Expr::linear(1.0))).unwrap();
    g.add("j", Kind::One).unwrap();
    g.add("F", Kind::Se(Expr::constant(1.0))).unwrap();
    g.bond("x", "m", "j").unwrap();
    g.bond("y", "F", "j").unwrap();
    let e = Equations::new(g).err().unwrap();
    assert!(
        matches!(&e, BondGraphError::Structure { element, bond: Some(b), .. } if element == "m" && b == "x"),
        "{e}"
    );
    let mut g = BondGraph::new();
    g.add("m", Kind::I(Expr::linear(1.0))).unwrap();
    assert_eq!(
        g.add("m", Kind::One),
        Err(BondGraphError::DuplicateElement("m".into()))
    );
    assert!(matches!(
        g.bond("z", "m", "nowhere"),
        Err(BondGraphError::UnknownElement { .. })
    ));
}

#[test]
fn dot_export_draws_power_direction_and_strokes() {
    let eq = mass_spring_damper(1.0, 1.0, 1.0);
    let dot = trms::bond_graph::dot::to_dot(eq.graph(), Some(eq.causality()));
    assert!(dot.starts_with("digraph"));
    // I receives effort: stroke at the head (I end) of b_m.
    let line = dot.lines().find(|l| l.contains("\"b_m\"")).unwrap();
    assert!(
        line.contains("\"v\" -> \"m\"") && line.contains("arrowhead=teelnormal"),
        "{line}"
    );
    // C imposes effort on the junction: stroke at the tail of b_k.
    let line = dot.lines().find(|l| l.contains("\"b_k\"")).unwrap();
    assert!(
        line.contains("arrowtail=tee") && line.contains("arrowhead=lnormal"),
        "{line}"
    );
}

const MOTOR_TOML: &str = include_str!("../examples/bond_graphs/dc_motor.toml");

#[test]
fn text_format_loads_the_motor_with_a_shaft_pad() {
    let eq = trms::bond_graph::text::load(MOTOR_TOML).unwrap();
    let idx = |n: &str| eq.state_index(n).unwrap();
    assert_eq!(eq.states().len(), 4);
    let (la, jm, jl, k, r, ka, ra, b) = (0.86e-3, 1e-5, 2.54e-4, 10.0, 0.01, 0.0202, 8.0, 3.8e-5);
    let mut x = vec![0.0; 4];
    x[idx("La")] = la * 0.5;
    x[idx("J_motor")] = jm * 120.0;
    x[idx("J_load")] = jl * 100.0;
    x[idx("shaft.C")] = 0.002;
    let dx = rates(&eq, &x, &[5.0]);
    let (i, wm, wl, d) = (0.5, 120.0, 100.0, 0.002);
    // Shaft torque T = k d + r (wm - wl), d' = wm - wl.
    let t = k * d + r * (wm - wl);
    assert!((dx[idx("La")] - (5.0 - ra * i - ka * wm)).abs() < 1e-12);
    assert!((dx[idx("J_motor")] - (ka * i - t)).abs() < 1e-12);
    assert!((dx[idx("J_load")] - (t - b * wl)).abs() < 1e-12);
    assert!((dx[idx("shaft.C")] - (wm - wl)).abs() < 1e-12);
}

fn text_error(text: &str) -> (usize, String) {
    match trms::bond_graph::text::load(text) {
        Err(BondGraphError::Text { line, message }) => (line, message),
        Err(e) => panic!("not a text error: {e}"),
        Ok(_) => panic!("loaded"),
    }
}

#[test]
fn text_errors_name_the_line_and_the_element() {
    // Unknown kind, on the element's table (line 4).
    let (line, msg) = text_error("# c\n\n[[element]]\nname = \"x\"\nkind = \"Q\"\n");
    assert!(
        (3..=5).contains(&line) && msg.contains("'x'") && msg.contains("'Q'"),
        "{line}: {msg}"
    );
    // A bond to a missing element: the bond's line.
    let text =
        "[[element]]\nname = \"a\"\nkind = \"1\"\n\n[[bond]]\nfrom = \"a\"\nto = \"nowhere\"\n";
    let (line, msg) = text_error(text);
    assert!(
        (5..=7).contains(&line) && msg.contains("nowhere"),
        "{line}: {msg}"
    );
    // Syntax: the offending line.
    let (line, _) = text_error("[[element]]\nname = \"a\"\nkind = 1 2\n");
    assert_eq!(line, 3);
    // Unknown key.
    let (line, msg) = text_error("[[element]]\nname = \"m\"\nkind = \"I\"\nmass = 2.0\n");
    assert!(
        (1..=4).contains(&line) && msg.contains("mass"),
        "{line}: {msg}"
    );
    // A missing or bad parameter names the element.
    let (_, msg) = text_error("[[element]]\nname = \"m\"\nkind = \"I\"\ninertia = -1.0\n");
    assert!(msg.contains("'m'") && msg.contains("inertia"), "{msg}");
    // Differential causality: the line of the inertia forced into it.
    let text = "[[element]]\nname = \"F\"\nkind = \"Se\"\neffort = 1.0\n\n[[element]]\nname = \"v\"\nkind = \"1\"\n\n[[element]]\nname = \"m1\"\nkind = \"I\"\ninertia = 1.0\n\n[[element]]\nname = \"m2\"\nkind = \"I\"\ninertia = 2.0\n\n[[bond]]\nfrom = \"F\"\nto = \"v\"\n\n[[bond]]\nfrom = \"v\"\nto = \"m1\"\n\n[[bond]]\nfrom = \"v\"\nto = \"m2\"\n";
    let (line, msg) = text_error(text);
    assert!((15..=18).contains(&line), "line {line}: {msg}");
    assert!(
        msg.contains("differential") && msg.contains("'m2'") && msg.contains("v->m2"),
        "{msg}"
    );
}
