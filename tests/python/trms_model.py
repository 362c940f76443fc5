"""An independent numpy/scipy transcription of docs/model.md (sections 2-4, 6).

Nothing here is read from the FMU: the parameter values are those of
docs/model.md section 2 and the equations those of section 4, so the tests can
compare the FMU against physics rather than against itself.
"""

import math

import numpy as np
from scipy.optimize import brentq

# docs/model.md section 2, SI units, by the names used there (and by the FMU).
PARAMETERS = {
    # lengths, m
    "lm": 0.246, "lt": 0.282, "lcb": 0.2182, "lb": 0.018,
    # masses, kg
    "mm": 0.4199, "mmr": 0.0385, "mt": 0.3358, "mtr": 0.01426,
    "mcb": 0.0686, "mb": 0.01782,
    # inertias, kg m^2
    "Jbx": 1.42e-6, "Jby": 7.066e-4, "Jbz": 7.066e-4,
    "Jcx": 3.22e-4, "Jcy": 3.22e-4, "Jcz": 3.51e-6,
    "Jmx": 2.679e-3, "Jmy": 2.679e-3, "Jmz": 5.226e-3,
    "Jtx": 6.457e-4, "Jty": 1.209e-4, "Jtz": 6.457e-4,
    "Jmrx": 2.02e-6, "Jmry": 2.52e-4, "Jmrz": 2.54e-4,
    "Jtrx": 3.9e-7, "Jtry": 3.39e-5, "Jtrz": 3.37e-5,
    # rotors
    "Cmtp": 1.2e-5, "Cmtn": 6.8e-6, "Cttp": 4e-6, "Cttn": 2.48e-6,
    "Cdm": 2.4e-7, "Cdt": 1.08e-8, "Cmv": 3.8e-5, "Ctv": 2e-5,
    # DC motors
    "Ram": 8.0, "Rat": 8.0, "Lam": 0.86e-3, "Lat": 0.86e-3,
    "Kam": 0.0202, "Kat": 0.0202,
    # beam damping
    "r_theta": 0.0048, "r_psi": 0.022,
    # flat cable
    "K3": 0.0046, "K2": -0.0016, "K1": -0.021, "K0": 0.032,
    # interface gain
    "a1": 6.5, "a2": 0.3928, "a3": -0.072, "a4": 0.0,
    "b1": 5.3, "b2": 0.0344, "b3": -0.0483, "b4": 0.0,
    # Coulomb friction (section 6)
    "Fc_yaw": 0.004, "Fc_pitch": 0.002, "w_c": 0.01,
    # gravity
    "g": 9.81,
}

# Units of each parameter as docs/model.md states them (section 2).
def parameter_unit(name):
    if name in ("lm", "lt", "lcb", "lb"):
        return "m"
    if name in ("mm", "mmr", "mt", "mtr", "mcb", "mb"):
        return "kg"
    if name.startswith("J"):
        return "kg.m2"
    return None  # checked only for the names above (unit spelling varies)

# docs/model.md section 6: the effect switches and their defaults.
EFFECTS = {
    "reaction_torque": True,
    "cable_stiffness": True,
    "pitch_damping": True,
    "yaw_damping": True,
    "rotor_drag": True,
    "thrust_asymmetry": True,
    "interface_nonlinearity": True,
    "armature_inductance": True,
    "yaw_coulomb_friction": False,
    "pitch_coulomb_friction": False,
}

U_MAX = 2.5  # V, the amplifier's range (section 2)


class Model:
    """docs/model.md section 3 (derived constants) and section 4 (equations)."""

    def __init__(self, **overrides):
        p = dict(PARAMETERS)
        p.update(overrides)
        self.p = p
        P = type("P", (), p)
        self.m_beam = 12 * P.Jby / (P.lm + P.lt) ** 2
        Jmr_perp = (P.Jmrx + P.Jmry) / 2
        Jtr_perp = (P.Jtrx + P.Jtrz) / 2
        mb_rod = P.mb * P.lcb ** 2 / 3
        self.I_x = (P.Jmx + Jmr_perp + P.Jtx + Jtr_perp + P.Jbx + mb_rod
                    + P.mcb * P.lcb ** 2 + P.Jcx)
        self.I_y = ((P.mm + P.mmr) * P.lm ** 2 + P.Jmy + Jmr_perp
                    + (P.mt + P.mtr) * P.lt ** 2 + P.Jty
                    + self.m_beam * P.lb ** 2 + P.Jby + mb_rod
                    + P.mcb * P.lcb ** 2 + P.Jcy)
        self.I_z = ((P.mm + P.mmr) * P.lm ** 2 + P.Jmz
                    + (P.mt + P.mtr) * P.lt ** 2 + P.Jtz + Jtr_perp
                    + self.m_beam * P.lb ** 2 + P.Jbz + P.Jcz)
        self.J_m = P.Jmrz
        self.J_t = P.Jtry
        self.G1 = P.g * ((P.mm + P.mmr) * P.lm - (P.mt + P.mtr) * P.lt
                         - self.m_beam * P.lb)
        self.G2 = P.g * (P.mcb * P.lcb + P.mb * P.lcb / 2)
        self.theta0 = math.atan2(-self.G1, self.G2)

    # --- constitutive laws -------------------------------------------------
    def Vm(self, U):
        p = self.p
        U = float(np.clip(U, -U_MAX, U_MAX))
        return p["a1"] * U + p["a2"] * U**2 + p["a3"] * U**3 + p["a4"] * U**4

    def Vt(self, U):
        p = self.p
        U = float(np.clip(U, -U_MAX, U_MAX))
        return p["b1"] * U + p["b2"] * U**2 + p["b3"] * U**3 + p["b4"] * U**4

    def thrust_main(self, w):
        c = self.p["Cmtp"] if w >= 0 else self.p["Cmtn"]
        return c * w * abs(w)

    def thrust_tail(self, w):
        c = self.p["Cttp"] if w >= 0 else self.p["Cttn"]
        return c * w * abs(w)

    def M_cable(self, psi):
        p, a = self.p, abs(psi)
        return math.copysign(
            p["K3"] * a**4 / 4 + p["K2"] * a**3 / 3 + p["K1"] * a**2 / 2 + p["K0"] * a,
            psi)

    # --- the algebraic steady state for constant inputs ---------------------
    def rotor_speed(self, V, Ra, Ka, Cv, Cd):
        """Speed w with Ka i = Cv w + Cd w|w| and i = (V - Ka w)/Ra
        (h' = 0 and L i' = 0; at rest the beam rates vanish, so W = w)."""
        f = lambda w: Ka * (V - Ka * w) / Ra - Cv * w - Cd * w * abs(w)
        if V == 0:
            return 0.0
        bound = abs(V) / Ka * 1.01  # |w| < |V|/Ka: the current would reverse
        return brentq(f, -bound, bound, xtol=1e-14, rtol=1e-15)

    def steady_state(self, Um, Ut, reaction_torque=True):
        """Outputs at rest under constant inputs. reaction_torque=False drops
        the +D_t (pitch) and -D_m cos(theta) (yaw) terms (docs/model.md sec. 6)."""
        p = self.p
        Vm, Vt = self.Vm(Um), self.Vt(Ut)
        w_m = self.rotor_speed(Vm, p["Ram"], p["Kam"], p["Cmv"], p["Cdm"])
        w_t = self.rotor_speed(Vt, p["Rat"], p["Kat"], p["Ctv"], p["Cdt"])
        i_m = (Vm - p["Kam"] * w_m) / p["Ram"]
        i_t = (Vt - p["Kat"] * w_t) / p["Rat"]
        F_m, F_t = self.thrust_main(w_m), self.thrust_tail(w_t)
        D_m = p["Cdm"] * w_m * abs(w_m)
        D_t = p["Cdt"] * w_t * abs(w_t)
        r = 1.0 if reaction_torque else 0.0
        # pitch balance: G1 cos + G2 sin = lm F_m + D_t, i.e.
        # R sin(theta - theta0) = lm F_m + D_t with R = hypot(G1, G2)
        R = math.hypot(self.G1, self.G2)
        theta = self.theta0 + math.asin((p["lm"] * F_m + r * D_t) / R)
        # yaw balance: M_cable(psi) = (lt F_t - D_m) cos(theta); M_cable is
        # monotone (K(psi) > 0 for the defaults), so brentq finds the root.
        rhs = (p["lt"] * F_t - r * D_m) * math.cos(theta)
        psi = brentq(lambda s: self.M_cable(s) - rhs, -6.0, 6.0, xtol=1e-14, rtol=1e-15)
        return dict(pitch=theta, yaw=psi, omega_main=w_m, omega_tail=w_t,
                    i_main=i_m, i_tail=i_t, thrust_main=F_m, thrust_tail=F_t,
                    pitch_rate=0.0, yaw_rate=0.0, D_m=D_m, D_t=D_t)

    def pitch_frequency(self):
        """Small-oscillation angular frequency about the rest (rad/s):
        stiffness d/dtheta (G1 cos + G2 sin) at theta0 = R, inertia I_y."""
        return math.sqrt(math.hypot(self.G1, self.G2) / self.I_y)

    # --- energy (docs/model.md section 4, power balance) --------------------------
    def potential(self, theta):
        return self.G1 * math.sin(theta) - self.G2 * math.cos(theta)

    def cable_energy(self, psi):
        p, a = self.p, abs(psi)
        return p["K3"] * a**5 / 20 + p["K2"] * a**4 / 12 + p["K1"] * a**3 / 6 + p["K0"] * a**2 / 2

    def stored_energy_at_rest(self, ss):
        """H for a beam at rest (theta' = psi' = 0) with spinning rotors."""
        p = self.p
        kinetic = 0.5 * self.J_m * ss["omega_main"] ** 2 + 0.5 * self.J_t * ss["omega_tail"] ** 2
        magnetic = 0.5 * p["Lam"] * ss["i_main"] ** 2 + 0.5 * p["Lat"] * ss["i_tail"] ** 2
        return kinetic + self.potential(ss["pitch"]) + self.cable_energy(ss["yaw"]) + magnetic

    # --- the state equations (section 4), for scipy's stiff integrators ----
    def rhs(self, t, x, Um, Ut, reaction_torque=True):
        """dx/dt for x = [theta, psi, p_theta, p_psi, h_m, h_t, i_m, i_t] with
        constant inputs; effects on (docs/model.md section 6 defaults), except
        reaction_torque if switched off."""
        p = self.p
        theta, psi, p_th, p_ps, h_m, h_t, i_m, i_t = x
        s, c = math.sin(theta), math.cos(theta)
        w_m, w_t = h_m / self.J_m, h_t / self.J_t
        th_d, ps_d, W_m, W_t = self.flows(x, reaction_torque)
        F_m, F_t = self.thrust_main(w_m), self.thrust_tail(w_t)
        D_m = p["Cdm"] * w_m * abs(w_m)
        D_t = p["Cdt"] * w_t * abs(w_t)
        gyro = -h_m * ps_d * s if reaction_torque else 0.0
        dp_th = ((self.I_x - self.I_z) * ps_d**2 * s * c + gyro
                 - self.G1 * c - self.G2 * s + p["lm"] * F_m
                 + (D_t if reaction_torque else 0.0) - p["r_theta"] * th_d)
        dp_ps = (p["lt"] * F_t * c - (D_m * c if reaction_torque else 0.0)
                 - p["r_psi"] * ps_d - self.M_cable(psi))
        dh_m = p["Kam"] * i_m - p["Cmv"] * W_m - D_m
        dh_t = p["Kat"] * i_t - p["Ctv"] * W_t - D_t
        di_m = (self.Vm(Um) - p["Ram"] * i_m - p["Kam"] * W_m) / p["Lam"]
        di_t = (self.Vt(Ut) - p["Rat"] * i_t - p["Kat"] * W_t) / p["Lat"]
        return [th_d, ps_d, dp_th, dp_ps, dh_m, dh_t, di_m, di_t]

    def flows(self, x, reaction_torque=True):
        """(pitch_rate, yaw_rate, omega_main, omega_tail) of a state."""
        theta, psi, p_th, p_ps, h_m, h_t, i_m, i_t = x
        s, c = math.sin(theta), math.cos(theta)
        J_psi = self.I_x * s * s + self.I_z * c * c
        w_m, w_t = h_m / self.J_m, h_t / self.J_t
        if reaction_torque:
            th_d = (p_th + h_t) / self.I_y
            ps_d = (p_ps - h_m * c) / J_psi
            return th_d, ps_d, w_m - ps_d * c, w_t + th_d
        return p_th / self.I_y, p_ps / J_psi, w_m, w_t

    def rest_state(self, theta=None, psi=0.0):
        """Everything at rest at (theta, psi) (default: the rest pitch)."""
        return [self.theta0 if theta is None else theta, psi, 0, 0, 0, 0, 0, 0]

    def integrate(self, t_eval, Um, Ut, x0=None, reaction_torque=True, rtol=1e-10, atol=1e-12):
        """The state equations integrated by scipy's Radau (stiff, implicit)
        from x0 (default: the rest state) with constant inputs."""
        from scipy.integrate import solve_ivp
        x0 = self.rest_state() if x0 is None else x0
        sol = solve_ivp(self.rhs, (t_eval[0], t_eval[-1]), x0, method="Radau",
                        t_eval=t_eval, rtol=rtol, atol=atol,
                        args=(Um, Ut, reaction_torque))
        assert sol.success, sol.message
        return sol
