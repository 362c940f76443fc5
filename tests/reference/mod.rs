//! An independent transcription of docs/model.md sections 2-4 for the tests:
//! one flat function with the default parameters and every default effect
//! on, written from the page, not from the library's sub-models. The tests
//! derive their expectations (linearization, steady states) from it.
#![allow(dead_code)]

use nalgebra::SVector;

pub type X = SVector<f64, 8>;

pub const G: f64 = 9.81;
pub const LM: f64 = 0.246;
pub const LT: f64 = 0.282;
pub const LCB: f64 = 0.2182;
pub const LB: f64 = 0.018;
pub const J_M: f64 = 2.54e-4;
pub const J_T: f64 = 3.39e-5;
pub const RA: f64 = 8.0;
pub const LA: f64 = 0.86e-3;
pub const KA: f64 = 0.0202;
pub const CMV: f64 = 3.8e-5;
pub const CTV: f64 = 2e-5;
pub const CDM: f64 = 2.4e-7;
pub const CDT: f64 = 1.08e-8;
pub const R_THETA: f64 = 0.0048;
pub const R_PSI: f64 = 0.022;

/// Composite inertias (I_x, I_y, I_z) and gravity moments (G1, G2),
/// docs/model.md section 3, from the table values.
pub fn composite() -> (f64, f64, f64, f64, f64) {
    let (mm, mmr, mt, mtr, mcb, mb) = (0.4199, 0.0385, 0.3358, 0.01426, 0.0686, 0.01782);
    let m_beam = 12.0 * 7.066e-4 / (LM + LT) * 1.0 / (LM + LT);
    let jmr_perp = (2.02e-6 + 2.52e-4) / 2.0;
    let jtr_perp = (3.9e-7 + 3.37e-5) / 2.0;
    let cw = mb * LCB * LCB / 3.0 + mcb * LCB * LCB;
    let ix = 2.679e-3 + jmr_perp + 6.457e-4 + jtr_perp + 1.42e-6 + cw + 3.22e-4;
    let iy = (mm + mmr) * LM * LM
        + 2.679e-3
        + jmr_perp
        + (mt + mtr) * LT * LT
        + 1.209e-4
        + m_beam * LB * LB
        + 7.066e-4
        + cw
        + 3.22e-4;
    let iz = (mm + mmr) * LM * LM
        + 5.226e-3
        + (mt + mtr) * LT * LT
        + 6.457e-4
        + jtr_perp
        + m_beam * LB * LB
        + 7.066e-4
        + 3.51e-6;
    let g1 = G * ((mm + mmr) * LM - (mt + mtr) * LT - m_beam * LB);
    let g2 = G * (mcb * LCB + mb * LCB / 2.0);
    (ix, iy, iz, g1, g2)
}

pub fn vm(u: f64) -> f64 {
    6.5 * u + 0.3928 * u * u - 0.072 * u * u * u
}

pub fn vt(u: f64) -> f64 {
    5.3 * u + 0.0344 * u * u - 0.0483 * u * u * u
}

pub fn main_thrust(w: f64) -> f64 {
    (if w >= 0.0 { 1.2e-5 } else { 6.8e-6 }) * w * w.abs()
}

pub fn tail_thrust(w: f64) -> f64 {
    (if w >= 0.0 { 4e-6 } else { 2.48e-6 }) * w * w.abs()
}

pub fn cable(psi: f64) -> f64 {
    let a = psi.abs();
    psi.signum()
        * (0.0046 * a.powi(4) / 4.0 - 0.0016 * a.powi(3) / 3.0 - 0.021 * a * a / 2.0 + 0.032 * a)
}

/// docs/model.md section 4, every default effect on, commands um, ut in V.
pub fn rhs(x: &X, um: f64, ut: f64) -> X {
    let (ix, iy, iz, g1, g2) = composite();
    let [th, _psi, pth, pps, hm, ht, im, it] = [x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]];
    let jpsi = ix * th.sin().powi(2) + iz * th.cos().powi(2);
    let thd = (pth + ht) / iy;
    let psd = (pps - hm * th.cos()) / jpsi;
    let wm = hm / J_M;
    let wt = ht / J_T;
    let big_wm = wm - psd * th.cos();
    let big_wt = wt + thd;
    let fm = main_thrust(wm);
    let ft = tail_thrust(wt);
    let dm = CDM * wm * wm.abs();
    let dt = CDT * wt * wt.abs();
    X::from([
        thd,
        psd,
        (ix - iz) * psd * psd * th.sin() * th.cos()
            - hm * psd * th.sin()
            - g1 * th.cos()
            - g2 * th.sin()
            + LM * fm
            + dt
            - R_THETA * thd,
        LT * ft * th.cos() - dm * th.cos() - R_PSI * psd - cable(x[1]),
        KA * im - CMV * big_wm - dm,
        KA * it - CTV * big_wt - dt,
        (vm(um) - RA * im - KA * big_wm) / LA,
        (vt(ut) - RA * it - KA * big_wt) / LA,
    ])
}

/// Forward-difference-free Jacobian by central differences of [`rhs`].
pub fn jacobian(x: &X, um: f64, ut: f64) -> nalgebra::SMatrix<f64, 8, 8> {
    let mut j = nalgebra::SMatrix::<f64, 8, 8>::zeros();
    for k in 0..8 {
        let h = 1e-7 * x[k].abs().max(1e-3);
        let (mut a, mut b) = (*x, *x);
        a[k] += h;
        b[k] -= h;
        j.set_column(k, &((rhs(&a, um, ut) - rhs(&b, um, ut)) / (2.0 * h)));
    }
    j
}

/// Classical RK4 with a fixed step, for comparison with the stiff solver.
pub fn rk4(x0: &X, t0: f64, t1: f64, h: f64, input: impl Fn(f64) -> (f64, f64)) -> X {
    let n = ((t1 - t0) / h).round() as usize;
    let h = (t1 - t0) / n as f64;
    let mut x = *x0;
    for k in 0..n {
        let t = t0 + k as f64 * h;
        let f = |t: f64, x: &X| {
            let (um, ut) = input(t);
            rhs(x, um, ut)
        };
        let k1 = f(t, &x);
        let k2 = f(t + h / 2.0, &(x + k1 * (h / 2.0)));
        let k3 = f(t + h / 2.0, &(x + k2 * (h / 2.0)));
        let k4 = f(t + h, &(x + k3 * h));
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    }
    x
}

/// Bisection for a root of f in [a, b] (f(a), f(b) of opposite signs).
pub fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let fa = f(a);
    assert!(fa * f(b) <= 0.0, "no sign change in [{a}, {b}]");
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if (f(m) > 0.0) == (fa > 0.0) {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// The algebraic steady state of docs/model.md section 4 under constant
/// commands, every rate zero, on the branch nearest the hanging rest:
/// (theta, psi, W_m, W_t, i_m, i_t).
pub fn steady_state(um: f64, ut: f64) -> [f64; 6] {
    let (_, _, _, g1, g2) = composite();
    // At rest the beam rates vanish, so W = w for both rotors. The motor
    // current i = (V - Ka W)/Ra, and the rotor balance
    // Ka i - Cv W - Cd W|W| = 0 fixes W.
    let rotor = |v: f64, cv: f64, cd: f64| {
        let f = |w: f64| KA * (v - KA * w) / RA - cv * w - cd * w * w.abs();
        let bound = v.abs() / KA + 1.0;
        bisect(f, -bound, bound)
    };
    let wm = rotor(vm(um), CMV, CDM);
    let wt = rotor(vt(ut), CTV, CDT);
    let dm = CDM * wm * wm.abs();
    let dt = CDT * wt * wt.abs();
    // Pitch: -G1 cos - G2 sin + lm F_m + D_t = 0. The gravity moment is
    // -R sin(theta - theta0), monotone on theta0 -+ pi/2: the stable root.
    let theta0 = (-g1).atan2(g2);
    let half = std::f64::consts::FRAC_PI_2;
    let pitch = |th: f64| -g1 * th.cos() - g2 * th.sin() + LM * main_thrust(wm) + dt;
    let theta = bisect(pitch, theta0 - half, theta0 + half);
    // Yaw: lt F_t cos(theta) - D_m cos(theta) - M_cable(psi) = 0; M_cable
    // is monotone with the default coefficients (K > 0 everywhere).
    let moment = (LT * tail_thrust(wt) - dm) * theta.cos();
    let psi = bisect(|p| moment - cable(p), -20.0, 20.0);
    [
        theta,
        psi,
        wm,
        wt,
        (vm(um) - KA * wm) / RA,
        (vt(ut) - KA * wt) / RA,
    ]
}
