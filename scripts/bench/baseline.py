"""The TRMS equations of /work/shared/docs/model.md (sections 2-4), written again
in Python for scipy's solve_ivp: the baseline a user would write instead of
loading the FMU. Independent of the Rust code (only docs/model.md was read), so
its agreement with the FMU's reference run is also a check of both.

Default effects only (reaction torque, cable, damping, drag, thrust
asymmetry, interface nonlinearity, armature inductance on; Coulomb
friction off). The right-hand side uses `math` on Python floats (for an
8-state system that is several times faster than numpy array arithmetic);
the Jacobian is left to the solvers' finite differences, as most users do
(see `jacobian_share` in run.py for what an analytic one could save).
"""

import math

import numpy as np
from scipy.integrate import solve_ivp

# Section 2: parameters (SI).
lm, lt, lcb, lb = 0.246, 0.282, 0.2182, 0.018
mm, mmr, mt, mtr, mcb, mb = 0.4199, 0.0385, 0.3358, 0.01426, 0.0686, 0.01782
Jbx, Jby, Jbz = 1.42e-6, 7.066e-4, 7.066e-4
Jcx, Jcy, Jcz = 3.22e-4, 3.22e-4, 3.51e-6
Jmx, Jmy, Jmz = 2.679e-3, 2.679e-3, 5.226e-3
Jtx, Jty, Jtz = 6.457e-4, 1.209e-4, 6.457e-4
Jmrx, Jmry, Jmrz = 2.02e-6, 2.52e-4, 2.54e-4
Jtrx, Jtry, Jtrz = 3.9e-7, 3.39e-5, 3.37e-5
Cmtp, Cmtn, Cttp, Cttn = 1.2e-5, 6.8e-6, 4e-6, 2.48e-6
Cdm, Cdt, Cmv, Ctv = 2.4e-7, 1.08e-8, 3.8e-5, 2e-5
Ra, La, Ka = 8.0, 0.86e-3, 0.0202
r_theta, r_psi = 0.0048, 0.022
K3, K2, K1, K0 = 0.0046, -0.0016, -0.021, 0.032
a = (6.5, 0.3928, -0.072, 0.0)
b = (5.3, 0.0344, -0.0483, 0.0)
g = 9.81
m_beam = 12 * Jby / (lm + lt) ** 2

# Section 3: composite inertias and gravity.
Jmr_perp = (Jmrx + Jmry) / 2
Jtr_perp = (Jtrx + Jtrz) / 2
Ix = Jmx + Jmr_perp + Jtx + Jtr_perp + Jbx + mb * lcb**2 / 3 + mcb * lcb**2 + Jcx
Iy = ((mm + mmr) * lm**2 + Jmy + Jmr_perp + (mt + mtr) * lt**2 + Jty + m_beam * lb**2
      + Jby + mb * lcb**2 / 3 + mcb * lcb**2 + Jcy)
Iz = ((mm + mmr) * lm**2 + Jmz + (mt + mtr) * lt**2 + Jtz + Jtr_perp + m_beam * lb**2
      + Jbz + Jcz)
Jm, Jt = Jmrz, Jtry
G1 = g * ((mm + mmr) * lm - (mt + mtr) * lt - m_beam * lb)
G2 = g * (mcb * lcb + mb * lcb / 2)
THETA0 = math.atan2(-G1, G2)

# The FMU's absolute tolerances: rtol times each state's natural size
# (1 rad, the momentum of 1 rad/s for the beam, of 10 rad/s for the rotors, 1 A).
SCALE = np.array([1.0, 1.0, Iy, Iz, 10 * Jm, 10 * Jt, 1.0, 1.0])


def rest_state():
    return np.array([THETA0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])


def gain(c, u):
    u = min(2.5, max(-2.5, u))
    return u * (c[0] + u * (c[1] + u * (c[2] + u * c[3])))


def make_rhs(inputs):
    """f(t, x) with inputs(t) -> (Um, Ut), section 4."""
    sin, cos = math.sin, math.cos

    def rhs(t, x):
        th, ps, pth, pps, hm, ht, im, it = x
        um, ut = inputs(t)
        s, c = sin(th), cos(th)
        jpsi = Ix * s * s + Iz * c * c
        dth = (pth + ht) / Iy
        dps = (pps - hm * c) / jpsi
        wm, wt = hm / Jm, ht / Jt
        Wm, Wt = wm - dps * c, wt + dth
        Fm = (Cmtp if wm >= 0 else Cmtn) * wm * abs(wm)
        Ft = (Cttp if wt >= 0 else Cttn) * wt * abs(wt)
        Dm, Dt = Cdm * wm * abs(wm), Cdt * wt * abs(wt)
        aps = abs(ps)
        cable = math.copysign(aps * (K0 + aps * (K1 / 2 + aps * (K2 / 3 + aps * K3 / 4))), ps)
        return [
            dth,
            dps,
            (Ix - Iz) * dps * dps * s * c - hm * dps * s - G1 * c - G2 * s + lm * Fm + Dt
            - r_theta * dth,
            lt * Ft * c - Dm * c - r_psi * dps - cable,
            Ka * im - Cmv * Wm - Dm,
            Ka * it - Ctv * Wt - Dt,
            (gain(a, um) - Ra * im - Ka * Wm) / La,
            (gain(b, ut) - Ra * it - Ka * Wt) / La,
        ]

    return rhs


def signal(name):
    if name == "step":
        return lambda t: (1.2, 0.0)
    w = 2 * math.pi

    def sine(t):
        u = 2.5 * math.sin(w * t)
        return (u, u)

    return sine


def solve(name, method, rtol, horizon=100.0, grid=0.01):
    """One solve_ivp call over the whole horizon, the input a function of
    time, output at every grid point. Returns (pitch, yaw at the grid
    points from `grid` on, the solver's result object)."""
    n = int(round(horizon / grid))
    t_eval = np.arange(1, n + 1) * grid
    t_eval[-1] = horizon
    sol = solve_ivp(make_rhs(signal(name)), (0.0, horizon), rest_state(), method=method,
                    rtol=rtol, atol=SCALE * rtol, t_eval=t_eval)
    if not sol.success:
        raise RuntimeError(f"{name} {method} rtol={rtol}: {sol.message}")
    return sol.y[:2].T, sol
