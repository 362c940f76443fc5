//! Reusable multibody sub-models of the bond-graph paper (sections 3.1-3.5,
//! Figs. 10-18), each a function that adds its elements to a
//! [`BondGraph`] under a name prefix and returns the junctions to connect
//! to. The same fragments assemble into the TRMS ([`super::trms`]) and into
//! other vehicles (a one-rotor pendulum in `tests/full_trms.rs`).
//!
//! Frames: body axes at each body's centre of mass; the inertial frame has
//! Z up; orientation by Z-Y-X Euler angles (yaw psi, pitch theta, roll phi),
//! `R = Rz(psi) Ry(theta) Rx(phi)` maps body to inertial components (seed
//! eq. 13).

use std::sync::Arc;

use super::graph::{Arg, BondGraph, Expr, Kind, Resistance};
use super::law::{Entry, FnLaw, Linear, LinearField, SignedSquare, VectorLaw, Weighted};
use super::BondGraphError;
// The rotation and Euler-angle laws take sin and cos of every body's
// angles at each right-hand side (20 pairs for the full TRMS): by the
// plant's kernel, about 60 instructions a pair within 2 ulps of the
// standard library, where glibc's `sincos` takes about 190.
use crate::plant::trig::sin_cos;

type Result<T> = std::result::Result<T, BondGraphError>;

/// A 3x3 matrix, row-major.
pub type Mat3 = [[f64; 3]; 3];

fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut c = [[0.0; 3]; 3];
    for (i, row) in c.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

/// `R = Rz(psi) Ry(theta) Rx(phi)` (bond-graph paper eq. 13) and its partials
/// `[dR/dpsi, dR/dtheta, dR/dphi]`.
pub fn rotation(psi: f64, theta: f64, phi: f64) -> (Mat3, [Mat3; 3]) {
    let (sp, cp) = sin_cos(psi);
    let (st, ct) = sin_cos(theta);
    let (sf, cf) = sin_cos(phi);
    let rz = [[cp, -sp, 0.0], [sp, cp, 0.0], [0.0, 0.0, 1.0]];
    let drz = [[-sp, -cp, 0.0], [cp, -sp, 0.0], [0.0, 0.0, 0.0]];
    let ry = [[ct, 0.0, st], [0.0, 1.0, 0.0], [-st, 0.0, ct]];
    let dry = [[-st, 0.0, ct], [0.0, 0.0, 0.0], [-ct, 0.0, -st]];
    let rx = [[1.0, 0.0, 0.0], [0.0, cf, -sf], [0.0, sf, cf]];
    let drx = [[0.0, 0.0, 0.0], [0.0, -sf, -cf], [0.0, cf, -sf]];
    let r = mul(&rz, &mul(&ry, &rx));
    (
        r,
        [
            mul(&drz, &mul(&ry, &rx)),
            mul(&rz, &mul(&dry, &rx)),
            mul(&rz, &mul(&ry, &drx)),
        ],
    )
}

/// The rotation matrix `R(psi, theta, phi)` of [`rotation`] as a vector
/// law of the three angles: outputs `R[a][b]` at `3 a + b`. One instance
/// for the whole program, so that every CTF entry of the same body's
/// angles shares one evaluation in the compiled tape.
struct Rotation;

impl VectorLaw for Rotation {
    fn outputs(&self) -> usize {
        9
    }
    fn arity(&self) -> usize {
        3
    }
    fn eval(&self, args: &[f64], values: &mut [f64], partials: &mut [f64]) {
        let (r, dr) = rotation(args[0], args[1], args[2]);
        for a in 0..3 {
            for b in 0..3 {
                let k = 3 * a + b;
                values[k] = r[a][b];
                for (j, d) in dr.iter().enumerate() {
                    partials[3 * k + j] = d[a][b];
                }
            }
        }
    }
    /// `R` alone (the right-hand side): one product of the three
    /// factors written out, without the 81 multiply-adds of the partials.
    fn values(&self, args: &[f64], values: &mut [f64], _partials: &mut [f64]) {
        let (sp, cp) = sin_cos(args[0]);
        let (st, ct) = sin_cos(args[1]);
        let (sf, cf) = sin_cos(args[2]);
        // Rz(psi) Ry(theta) Rx(phi), entry by entry.
        let r = [
            cp * ct,
            cp * st * sf - sp * cf,
            cp * st * cf + sp * sf,
            sp * ct,
            sp * st * sf + cp * cf,
            sp * st * cf - cp * sf,
            -st,
            ct * sf,
            ct * cf,
        ];
        values[..9].copy_from_slice(&r);
    }
    fn describe(&self, k: usize) -> String {
        format!("R{}{}", k / 3, k % 3)
    }
}

/// The rotation matrix's law, one per graph ([`BondGraph::shared_law`]).
fn rotation_law(g: &mut BondGraph) -> Arc<dyn VectorLaw> {
    g.shared_law("rotation", || Arc::new(Rotation))
}

/// The (row, column) of the entries of the Euler-angle transform
/// `E(theta, phi)` (angle rates `= E w`, bond-graph paper sect. 3.3, Fig. 12) that are neither
/// 0 nor 1, in the output order of [`Eatf`].
const EATF_ENTRIES: [(usize, usize); 6] = [(0, 1), (0, 2), (1, 1), (1, 2), (2, 1), (2, 2)];

/// The entries [`EATF_ENTRIES`] of the Euler-angle transform as a vector
/// law of (theta, phi): `sin phi / cos theta`, `cos phi / cos theta`,
/// `cos phi`, `-sin phi`, `sin phi tan theta`, `cos phi tan theta`.
struct Eatf;

impl VectorLaw for Eatf {
    fn outputs(&self) -> usize {
        6
    }
    fn arity(&self) -> usize {
        2
    }
    fn eval(&self, args: &[f64], v: &mut [f64], d: &mut [f64]) {
        let (st, ct) = sin_cos(args[0]);
        let (sf, cf) = sin_cos(args[1]);
        let (sec, tan) = (1.0 / ct, st / ct);
        let sec2 = sec * sec;
        // (value, d/dtheta, d/dphi) per entry.
        let e = [
            (sf * sec, sf * tan * sec, cf * sec),
            (cf * sec, cf * tan * sec, -sf * sec),
            (cf, 0.0, -sf),
            (-sf, 0.0, -cf),
            (sf * tan, sf * sec2, cf * tan),
            (cf * tan, cf * sec2, -sf * tan),
        ];
        for (k, (val, dt, df)) in e.into_iter().enumerate() {
            v[k] = val;
            d[2 * k] = dt;
            d[2 * k + 1] = df;
        }
    }
    /// The six entries alone (the right-hand side), without their twelve
    /// partials.
    fn values(&self, args: &[f64], v: &mut [f64], _partials: &mut [f64]) {
        let (st, ct) = sin_cos(args[0]);
        let (sf, cf) = sin_cos(args[1]);
        let (sec, tan) = (1.0 / ct, st / ct);
        v[..6].copy_from_slice(&[sf * sec, cf * sec, cf, -sf, sf * tan, cf * tan]);
    }
    fn describe(&self, k: usize) -> String {
        let (r, c) = EATF_ENTRIES[k];
        format!("E{r}{c}")
    }
}

/// The Euler-angle transform's law, one per graph.
fn eatf_law(g: &mut BondGraph) -> Arc<dyn VectorLaw> {
    g.shared_law("eatf", || Arc::new(Eatf))
}

/// An energy-free displacement observer: a C element with zero effort
/// whose state integrates its flow (Mukherjee, Karmakar and Samantaray's bond-graph book (ch. 5), sect. 5.3: "flow activated
/// C elements ... are observers").
pub fn observer() -> Expr {
    Expr::linear(0.0)
}

/// The junctions and states of a rigid body.
#[derive(Clone, Debug)]
pub struct RigidBody {
    /// Name prefix.
    pub name: String,
    /// 1-junctions of the centre-of-mass velocity, body axes.
    pub v: [String; 3],
    /// 1-junctions of the angular velocity, body axes.
    pub w: [String; 3],
    /// 1-junctions of the Euler-angle rates (psi', theta', phi'), where
    /// dampers, springs and pads on the angles attach.
    pub rate: [String; 3],
    /// The C elements storing the Euler angles (psi, theta, phi).
    pub angle: [String; 3],
    /// The translational momentum field (3 ports).
    pub momentum: String,
    /// The angular momentum field (3 ports).
    pub angular_momentum: String,
}

impl RigidBody {
    /// The Euler angles as law arguments, in (psi, theta, phi) order.
    pub fn angle_args(&self) -> [Arg; 3] {
        self.angle.clone().map(Arg::state)
    }
}

fn invert3(m: &Mat3) -> Option<Mat3> {
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    if !(det.is_finite() && det > 0.0) {
        return None;
    }
    let c = |i: usize, j: usize| {
        let (a, b) = ((i + 1) % 3, (i + 2) % 3);
        let (p, q) = ((j + 1) % 3, (j + 2) % 3);
        m[a][p] * m[b][q] - m[a][q] * m[b][p]
    };
    let mut inv = [[0.0; 3]; 3];
    for (i, row) in inv.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = c(j, i) / det;
        }
    }
    Some(inv)
}

/// A six-degree-of-freedom rigid body (bond-graph paper sect. 3.3, eqs. 15-20;
/// Mukherjee, Karmakar and Samantaray's bond-graph book, sect. 5.5): Newton-Euler in body axes, the momenta `p = m v` and
/// `L = J w` in two 3-port I fields, and the Euler junction structure,
/// i.e. the gyrators of `p' = F - w x p` (moduli `m w_i` between the
/// velocity junctions) and `L' = T - w x L` (moduli `L_i` between the
/// angular-velocity junctions). The Euler-angle transform (EATF) maps
/// `w` to the angle rates through modulated TFs, and the angles are stored
/// in C elements with the laws `angle_laws` (psi, theta, phi; an
/// [`observer`] for a free angle, a stiffness for a locked one).
pub fn rigid_body(
    g: &mut BondGraph,
    name: &str,
    mass: f64,
    inertia: Mat3,
    angle_laws: [Expr; 3],
) -> Result<RigidBody> {
    let n = |s: &str| format!("{name}.{s}");
    let bad = |rule: &str| BondGraphError::Structure {
        element: name.to_string(),
        bond: None,
        rule: rule.to_string(),
    };
    if !(mass.is_finite() && mass > 0.0) {
        return Err(bad("a rigid body's mass is finite and > 0"));
    }
    let jinv =
        invert3(&inertia).ok_or_else(|| bad("a rigid body's inertia is positive definite"))?;
    let v = ["vx", "vy", "vz"].map(n);
    let w = ["wx", "wy", "wz"].map(n);
    let rate = ["dpsi", "dtheta", "dphi"].map(n);
    let angle = ["psi", "theta", "phi"].map(n);
    let (pm, lm) = (n("p"), n("L"));
    for j in v.iter().chain(&w).chain(&rate) {
        g.add(j.clone(), Kind::One)?;
    }
    let diag = |d: f64| {
        let mut m = vec![0.0; 9];
        for i in 0..3 {
            m[i * 4] = d;
        }
        m
    };
    let field = |m: Vec<f64>| {
        LinearField::new(3, m).ok_or_else(|| bad("a rigid body's inertia is symmetric"))
    };
    g.add(pm.clone(), Kind::IField(Arc::new(field(diag(1.0 / mass))?)))?;
    let flat: Vec<f64> = jinv.iter().flatten().copied().collect();
    g.add(lm.clone(), Kind::IField(Arc::new(field(flat)?)))?;
    // The fields' ports follow the bonds' order: x, y, z.
    for vi in &v {
        g.connect(vi, &pm)?;
    }
    for wi in &w {
        g.connect(wi, &lm)?;
    }
    // Euler junction structure.
    let l_args: Vec<Arg> = (0..3)
        .map(|k| Arg::State {
            element: lm.clone(),
            port: k,
        })
        .collect();
    for i in 0..3 {
        let (a, b) = ((i + 1) % 3, (i + 2) % 3);
        // L' = T - w x L: GY of modulus L_i from w_{i+1} to w_{i+2}.
        let gy = n(&format!("ejs_w{i}"));
        g.add(
            gy.clone(),
            Kind::Gy(Expr::new(Linear(1.0), vec![l_args[i].clone()])),
        )?;
        g.connect(&w[a], &gy)?;
        g.connect(&gy, &w[b])?;
        // p' = F - w x p: GY of modulus m w_i from v_{i+2} to v_{i+1},
        // with w_i = (J^-1 L)_i.
        let row = jinv[i].map(|c| mass * c).to_vec();
        let gy = n(&format!("ejs_v{i}"));
        g.add(
            gy.clone(),
            Kind::Gy(Expr::new(Weighted(row), l_args.clone())),
        )?;
        g.connect(&v[b], &gy)?;
        g.connect(&gy, &v[a])?;
    }
    // Euler angles and the EATF: angle rates = E(theta, phi) w.
    let [law_psi, law_theta, law_phi] = angle_laws;
    for (a, law) in angle.iter().zip([law_psi, law_theta, law_phi]) {
        g.add(a.clone(), Kind::C(law))?;
    }
    let tp = [Arg::state(&angle[1]), Arg::state(&angle[2])];
    let eatf = eatf_law(g);
    let sums = ["s_psi", "s_theta", "s_phi"].map(n);
    for k in 0..3 {
        g.add(sums[k].clone(), Kind::Zero)?;
        g.connect(&sums[k], &rate[k])?;
        g.connect(&rate[k], &angle[k])?;
    }
    // phi' = w_x + ...: a plain bond.
    g.connect(&w[0], &sums[2])?;
    for (k, (row, col)) in EATF_ENTRIES.into_iter().enumerate() {
        let tf = n(&format!("eatf{row}{col}"));
        let law = Entry::new(eatf.clone(), k).expect("six entries");
        g.add(tf.clone(), Kind::Tf(Expr::new(law, tp.to_vec())))?;
        g.connect(&w[col], &tf)?;
        g.connect(&tf, &sums[row])?;
    }
    Ok(RigidBody {
        name: name.to_string(),
        v,
        w,
        rate,
        angle,
        momentum: pm,
        angular_momentum: lm,
    })
}

/// The velocity of a point at `r` (body axes, from the centre of mass)
/// of `body`, `v_P = v_G + w x r` (bond-graph paper eqs. 21-23), as three 1-junctions
/// in body axes; forces applied there reach the body as the force and
/// the moment `r x F`.
pub fn point(g: &mut BondGraph, body: &RigidBody, name: &str, r: [f64; 3]) -> Result<[String; 3]> {
    if r == [0.0; 3] {
        return Ok(body.v.clone());
    }
    let n = |s: &str| format!("{}.{name}.{s}", body.name);
    let out = ["vx", "vy", "vz"].map(n);
    for (i, o) in out.iter().enumerate() {
        let s = n(&format!("s{i}"));
        g.add(s.clone(), Kind::Zero)?;
        g.add(o.clone(), Kind::One)?;
        g.connect(&body.v[i], &s)?;
        g.connect(&s, o)?;
        // (w x r)_i = w_{i+1} r_{i+2} - w_{i+2} r_{i+1}.
        let (a, b) = ((i + 1) % 3, (i + 2) % 3);
        for (j, m) in [(a, r[b]), (b, -r[a])] {
            if m != 0.0 {
                let tf = n(&format!("r{i}{j}"));
                g.add(tf.clone(), Kind::Tf(Expr::constant(m)))?;
                g.connect(&body.w[j], &tf)?;
                g.connect(&tf, &s)?;
            }
        }
    }
    Ok(out)
}

/// The coordinate transformation sub-model (bond-graph paper Figs. 10-11): from the
/// three 1-junctions `from`, through nine TFs with the moduli of eq. 13
/// (`inverse = false`: body to inertial, `v_I = R v_B`) or eq. 14
/// (`inverse = true`: inertial to body, `v_B = R^T v_I`), to three new
/// 1-junctions (returned). Power conserving: the efforts go back as
/// `F_B = R^T F_I` (or `F_I = R F_B`). `angles` are (psi, theta, phi).
pub fn ctf(
    g: &mut BondGraph,
    name: &str,
    from: &[String; 3],
    angles: &[Arg; 3],
    inverse: bool,
) -> Result<[String; 3]> {
    let out = ctf_rows(g, name, from, angles, inverse, &[0, 1, 2])?;
    Ok([out[0].clone(), out[1].clone(), out[2].clone()])
}

/// The rows `rows` only of [`ctf`] (e.g. the vertical one, where gravity
/// acts): the 1-junctions of those output components.
pub fn ctf_rows(
    g: &mut BondGraph,
    name: &str,
    from: &[String; 3],
    angles: &[Arg; 3],
    inverse: bool,
    rows: &[usize],
) -> Result<Vec<String>> {
    let n = |s: &str| format!("{name}.{s}");
    let mut out = Vec::new();
    for &i in rows {
        let o = n(["x", "y", "z"][i]);
        let s = n(&format!("s{i}"));
        g.add(s.clone(), Kind::Zero)?;
        g.add(o.clone(), Kind::One)?;
        for (j, f) in from.iter().enumerate() {
            let (a, b) = if inverse { (j, i) } else { (i, j) };
            let law = Entry::new(rotation_law(g), 3 * a + b).expect("nine entries");
            let tf = n(&format!("T{i}{j}"));
            g.add(tf.clone(), Kind::Tf(Expr::new(law, angles.to_vec())))?;
            g.connect(f, &tf)?;
            g.connect(&tf, &s)?;
        }
        g.connect(&s, &o)?;
        out.push(o);
    }
    Ok(out)
}

/// A pad (bond-graph paper Fig. 13 and sect. 3.5): the R-1-C joint flexibility on the
/// relative flow `f_a - f_b` of two 1-junctions (`b = None`: against the
/// ground, an `Sf: 0`). Stiffness `k` (effort per unit deflection) and
/// damping `r`; returns the C element, whose state is the deflection.
pub fn pad(
    g: &mut BondGraph,
    name: &str,
    a: &str,
    b: Option<&str>,
    k: f64,
    r: f64,
) -> Result<String> {
    let n = |s: &str| format!("{name}.{s}");
    let (zero, one, c, rr) = (name.to_string(), n("d"), n("C"), n("R"));
    g.add(zero.clone(), Kind::Zero)?;
    g.add(one.clone(), Kind::One)?;
    g.add(c.clone(), Kind::C(Expr::linear(k)))?;
    g.add(rr.clone(), Kind::R(Resistance::Linear(r)))?;
    g.connect(a, &zero)?;
    match b {
        Some(b) => {
            g.connect(&zero, b)?;
        }
        None => {
            let sf = n("ground");
            g.add(sf.clone(), Kind::Sf(Expr::constant(0.0)))?;
            g.connect(&sf, &zero)?;
        }
    }
    g.connect(&zero, &one)?;
    g.connect(&one, &c)?;
    g.connect(&one, &rr)?;
    Ok(c)
}

/// Gravity on a body: an effort source `-weight` on the inertial vertical
/// velocity junction of its centre of mass (bond-graph paper Fig. 12, "m g").
pub fn gravity(g: &mut BondGraph, name: &str, vertical: &str, weight: f64) -> Result<()> {
    g.add(name, Kind::Se(Expr::constant(-weight)))?;
    g.connect(name, vertical)?;
    Ok(())
}

/// The junctions and elements of a DC motor.
#[derive(Clone, Debug)]
pub struct DcMotor {
    /// The armature 1-junction (flow: the current).
    pub current: String,
    /// The armature's storage element: the inductance (state: flux
    /// linkage `La i`) or, when quasi-static, an [`observer`] of the
    /// charge.
    pub storage: String,
}

/// A DC motor (bond-graph paper Figs. 17-18): the voltage source `voltage` (an
/// [`Expr`] of the inputs: the interface gain), the armature resistance
/// `ra` and inductance `la` on the current's 1-junction, and the GY of
/// torque constant `ka` to the shaft junction `shaft`. `la = None` is the
/// quasi-static armature (`i = (V - ka W)/ra`); an observer C on the
/// current's junction then keeps the state count (its state is the
/// charge).
pub fn dc_motor(
    g: &mut BondGraph,
    name: &str,
    voltage: Expr,
    ra: f64,
    la: Option<f64>,
    ka: f64,
    shaft: &str,
) -> Result<DcMotor> {
    let n = |s: &str| format!("{name}.{s}");
    let (v, i, r, k) = (n("V"), n("i"), n("Ra"), n("K"));
    g.add(v.clone(), Kind::Se(voltage))?;
    g.add(i.clone(), Kind::One)?;
    g.add(r.clone(), Kind::R(Resistance::Linear(ra)))?;
    let storage = match la {
        Some(la) => {
            let s = n("La");
            g.add(s.clone(), Kind::I(Expr::linear(1.0 / la)))?;
            s
        }
        None => {
            let s = n("charge");
            g.add(s.clone(), Kind::C(observer()))?;
            s
        }
    };
    g.add(k.clone(), Kind::Gy(Expr::constant(ka)))?;
    g.connect(&v, &i)?;
    g.connect(&i, &r)?;
    g.connect(&i, &storage)?;
    g.connect(&i, &k)?;
    g.connect(&k, shaft)?;
    Ok(DcMotor {
        current: i,
        storage,
    })
}

/// Parameters of a rotor.
#[derive(Clone, Copy, Debug)]
pub struct RotorSpec {
    /// The carrier body's axis the rotor spins about (0 x, 1 y, 2 z).
    pub axis: usize,
    /// Spin inertia, kg m^2.
    pub spin_inertia: f64,
    /// Thrust `F = C(w) w|w|`, applied as `thrust_sign * F` on the
    /// velocity junction given to [`rotor`] (`thrust_at`).
    pub thrust: SignedSquare,
    /// +1 or -1.
    pub thrust_sign: f64,
    /// Aerodynamic drag torque `D = Cd w|w|` (`None`: no drag).
    pub drag: Option<f64>,
    /// Bearing viscous friction on the speed relative to the carrier.
    pub bearing: f64,
    /// Whether the rotor is coupled to its carrier's rotation (the
    /// rotor-beam 0-junction and the gyroscopic GY; docs/model.md's
    /// `reaction_torque`).
    pub coupled: bool,
}

/// The junctions and elements of a rotor.
#[derive(Clone, Debug)]
pub struct Rotor {
    /// 1-junction of the speed relative to the carrier (the shaft, where
    /// a motor attaches).
    pub shaft: String,
    /// The bond whose flow is the relative speed (the bearing's).
    pub shaft_bond: String,
    /// The spin inertia (state: the absolute angular momentum `h`).
    pub spin: String,
}

/// A rotor on a revolute joint of `carrier` (bond-graph paper Figs. 17-18): its spin
/// inertia on the absolute spin junction `w = W + w_axis` (a 0-junction
/// summing the shaft speed and the carrier's rate), aerodynamic drag on
/// `w`, bearing friction on `W`, the thrust as an effort source modulated
/// by the spin state on the carrier's velocity junction `thrust_at`
/// (the component along the thrust axis at the rotor's point), and the
/// gyroscopic moment `-w x (h e_axis)` on the carrier as a GY of modulus
/// `h` (the Euler junction structure of the spin momentum).
pub fn rotor(
    g: &mut BondGraph,
    name: &str,
    carrier: &RigidBody,
    thrust_at: &str,
    spec: RotorSpec,
) -> Result<Rotor> {
    let n = |s: &str| format!("{name}.{s}");
    let (shaft, z, w, j) = (n("W"), n("z"), n("w"), n("J"));
    g.add(shaft.clone(), Kind::One)?;
    g.add(z.clone(), Kind::Zero)?;
    g.add(w.clone(), Kind::One)?;
    g.add(j.clone(), Kind::I(Expr::linear(1.0 / spec.spin_inertia)))?;
    let bearing = n("bearing");
    g.add(bearing.clone(), Kind::R(Resistance::Linear(spec.bearing)))?;
    let shaft_bond = g.connect(&shaft, &bearing)?;
    g.connect(&shaft, &z)?;
    g.connect(&z, &w)?;
    g.connect(&w, &j)?;
    if let Some(cd) = spec.drag {
        let d = n("drag");
        let law = SignedSquare {
            positive: cd,
            negative: cd,
        };
        g.add(
            d.clone(),
            Kind::R(Resistance::Effort(Expr::new(law, vec![Arg::Own]))),
        )?;
        g.connect(&w, &d)?;
    }
    let (jr, c, sign) = (spec.spin_inertia, spec.thrust, spec.thrust_sign);
    let thrust = n("thrust");
    let law = FnLaw::new("thrust", move |h: &[f64], d: &mut [f64]| {
        let mut dw = [0.0];
        let f = sign * super::law::Law::eval(&c, &[h[0] / jr], &mut dw);
        d[0] = sign * dw[0] / jr;
        f
    });
    g.add(
        thrust.clone(),
        Kind::Se(Expr::new(law, vec![Arg::state(&j)])),
    )?;
    g.connect(&thrust, thrust_at)?;
    if spec.coupled {
        let a = spec.axis;
        g.connect(&carrier.w[a], &z)?;
        let gy = n("gyro");
        g.add(
            gy.clone(),
            Kind::Gy(Expr::new(Linear(1.0), vec![Arg::state(&j)])),
        )?;
        g.connect(&carrier.w[(a + 1) % 3], &gy)?;
        g.connect(&gy, &carrier.w[(a + 2) % 3])?;
    }
    let shaft_bond = g.bonds()[shaft_bond].name.clone();
    Ok(Rotor {
        shaft,
        shaft_bond,
        spin: j,
    })
}

/// The flat cable's law (bond-graph paper eq. 10, docs/model.md section 2) for the C on
/// the yaw angle: `M(psi) = sign(psi) integral_0^|psi| K(s) ds` with
/// `K = K3|psi|^3 + K2|psi|^2 + K1|psi| + K0`, energy `integral M`.
pub fn flat_cable(k: [f64; 4]) -> Expr {
    let [k3, k2, k1, k0] = k;
    let law = FnLaw::new("flat cable", move |a: &[f64], d: &mut [f64]| {
        let (psi, x) = (a[0], a[0].abs());
        d[0] = ((k3 * x + k2) * x + k1) * x + k0;
        psi * (((k3 / 4.0 * x + k2 / 3.0) * x + k1 / 2.0) * x + k0)
    })
    .with_energy(move |psi| {
        let x = psi.abs();
        x * x * (((k3 / 20.0 * x + k2 / 12.0) * x + k1 / 6.0) * x + k0 / 2.0)
    });
    Expr::new(law, vec![Arg::Own])
}

/// Dry friction as a resistance `e = Fc tanh(f / wc)` (the smooth
/// Coulomb law of docs/model.md section 6).
pub fn coulomb(fc: f64, wc: f64) -> Resistance {
    let law = FnLaw::new("Coulomb", move |a: &[f64], d: &mut [f64]| {
        let t = (a[0] / wc).tanh();
        d[0] = fc * (1.0 - t * t) / wc;
        fc * t
    });
    Resistance::Effort(Expr::new(law, vec![Arg::Own]))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Euler-angle transform's value-only path (the right-hand side's)
    /// gives the same bits as its full evaluation, and both equal the
    /// entries of `E(theta, phi)` written with `tan` and `1/cos` (psi' =
    /// (sin phi q + cos phi r) / cos theta, theta' = cos phi q - sin phi r,
    /// phi' = p + tan theta (sin phi q + cos phi r)), at angles in every
    /// quadrant.
    #[test]
    fn eatf_values_equal_its_full_evaluation_and_the_transform() {
        let mut partials = [0.0; 12];
        for &(theta, phi) in &[(0.3, -0.7), (-1.2, 1.9), (1.4, -2.8), (-0.05, 3.0)] {
            let (t, c, s) = (f64::tan(theta), f64::cos(theta), f64::sin(phi));
            let expected = [s / c, phi.cos() / c, phi.cos(), -s, s * t, phi.cos() * t];
            let mut values = [0.0; 6];
            Eatf.values(&[theta, phi], &mut values, &mut partials);
            let mut full = [0.0; 6];
            Eatf.eval(&[theta, phi], &mut full, &mut partials);
            for k in 0..6 {
                assert_eq!(values[k].to_bits(), full[k].to_bits(), "E entry {k}");
                assert!(
                    (values[k] - expected[k]).abs() < 1e-13 * (1.0 + expected[k].abs()),
                    "E entry {k}: {} vs {}",
                    values[k],
                    expected[k]
                );
            }
        }
    }

    /// The rotation matrix by the plant's `sin`/`cos` kernel agrees with
    /// `Rz(psi) Ry(theta) Rx(phi)` built from the standard library's
    /// `sin_cos` (each factor within 2 ulps, so a product of three within
    /// a few 1e-16), and its partial in psi with `dR/dpsi`'s formula.
    #[test]
    fn rotation_agrees_with_the_standard_library_trigonometry() {
        for &(psi, theta, phi) in &[(0.3, -0.7, 1.9), (-2.5, 1.2, -0.4), (3.0, 0.1, 2.8)] {
            let (sp, cp) = f64::sin_cos(psi);
            let (st, ct) = f64::sin_cos(theta);
            let (sf, cf) = f64::sin_cos(phi);
            let expected = [
                [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
                [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
                [-st, ct * sf, ct * cf],
            ];
            let (r, dr) = rotation(psi, theta, phi);
            for a in 0..3 {
                for b in 0..3 {
                    assert!((r[a][b] - expected[a][b]).abs() < 2e-15, "R{a}{b}");
                }
                // dR/dpsi = dRz/dpsi Ry Rx: rows 0 and 1 are (-row 1, row 0)
                // of R, row 2 zero.
                let d_expected = match a {
                    0 => expected[1].map(|v| -v),
                    1 => expected[0],
                    _ => [0.0; 3],
                };
                for b in 0..3 {
                    assert!((dr[0][a][b] - d_expected[b]).abs() < 2e-15, "dR{a}{b}/dpsi");
                }
            }
        }
    }

    /// The rotation law's value-only path (written out entry by entry)
    /// equals the product `Rz Ry Rx` of [`rotation`] and the values of
    /// its full evaluation, at angles in every quadrant.
    #[test]
    fn rotation_values_equal_the_product_of_the_factors() {
        let mut partials = [0.0; 27];
        for &(psi, theta, phi) in &[(0.3, -0.7, 1.9), (-2.5, 1.2, -0.4), (3.0, 0.1, 2.8)] {
            let (r, _) = rotation(psi, theta, phi);
            let mut values = [0.0; 9];
            Rotation.values(&[psi, theta, phi], &mut values, &mut partials);
            let mut full = [0.0; 9];
            Rotation.eval(&[psi, theta, phi], &mut full, &mut partials);
            for k in 0..9 {
                assert!((values[k] - r[k / 3][k % 3]).abs() < 1e-15, "R{k}");
                assert!((values[k] - full[k]).abs() < 1e-15, "R{k}");
            }
        }
    }
}
