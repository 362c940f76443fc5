//! The analytic Jacobian d(dx/dt)/dx of the plant, by the chain rule
//! through the same junction structure as [`Plant::rates`]: each port
//! variable's gradient with respect to the eight states, written entry by
//! entry on the partial derivatives that can be non-zero. The stiff
//! integrator needs it at every step; computed so it costs about two
//! right-hand-side evaluations (about 720 instructions) instead of the
//! eight of finite differences, and it is exact. Also the input Jacobian
//! d(dx/dt)/du and the output Jacobians (on dense gradients: they serve
//! linearization and directional derivatives, not the stepping).

use nalgebra::SMatrix;

use super::trig::sin_cos;

use super::{
    index::*, output_index, Effect, Effects, Inputs, Parameters, Plant, PlantError, PortVariables,
    State, OUTPUTS, STATES,
};

/// The Jacobian matrix type, J[i][j] = d(dx_i/dt)/dx_j.
pub type Jacobian = SMatrix<f64, STATES, STATES>;

/// A gradient with respect to the state.
type Gradient = State;

fn unit(k: usize) -> Gradient {
    let mut g = Gradient::zeros();
    g[k] = 1.0;
    g
}

/// d(c w|w|)/dw = 2 c |w|, with the coefficient of the sign of w.
fn quadratic_slope(coefficient: f64, w: f64) -> f64 {
    2.0 * coefficient * w.abs()
}

/// The gradients with respect to the state of the port variables that
/// the outputs are built from (the chain rule through the junction
/// structure, once, for [`Plant::output_jacobian`]).
struct PortGradients {
    pitch_rate: Gradient,
    yaw_rate: Gradient,
    relative: [Gradient; 2],
    current: [Gradient; 2],
    thrust: [Gradient; 2],
}

impl Plant {
    /// The port variables at (x, u) and their state gradients.
    fn port_gradients(&self, x: &State, u: &Inputs) -> (PortVariables, PortGradients) {
        let b = &self.beam;
        let (s, c) = sin_cos(x[THETA]);
        let v = self.port_variables_at(x, u, (s, c));
        let yaw_inertia = b.yaw_inertia_at((s, c));
        let d_yaw_inertia = 2.0 * (b.ix - b.iz) * s * c;
        let coupled = b.rotor_coupling;

        // Beam flows (the I-field law with its 0-junctions).
        let mut g_pitch_rate = unit(P_THETA) / b.iy;
        let mut g_yaw_rate = unit(P_PSI) / yaw_inertia;
        g_yaw_rate[THETA] = -v.yaw_rate * d_yaw_inertia / yaw_inertia;
        if coupled {
            g_pitch_rate[H_T] = 1.0 / b.iy;
            g_yaw_rate[H_M] = -c / yaw_inertia;
            g_yaw_rate[THETA] += x[H_M] * s / yaw_inertia;
        }
        // Rotor spins and speeds relative to the beam.
        let g_spin = [
            unit(H_M) / self.rotor[0].spin_inertia,
            unit(H_T) / self.rotor[1].spin_inertia,
        ];
        let g_relative = if coupled {
            let mut main = g_spin[0] - g_yaw_rate * c;
            main[THETA] += v.yaw_rate * s;
            [main, g_spin[1] + g_pitch_rate]
        } else {
            g_spin
        };
        // Currents: states, or quasi-static (V - Ka W)/Ra.
        let g_current = [(I_M, 0), (I_T, 1)].map(|(i, k)| {
            let motor = &self.motor[k];
            match motor.inductance {
                Some(_) => unit(i),
                None => g_relative[k] * (-motor.torque_constant / motor.resistance),
            }
        });
        // Rotor efforts.
        let g_thrust = [0, 1].map(|k| {
            let r = &self.rotor[k];
            let coefficient = if v.spin[k] >= 0.0 {
                r.thrust_forward
            } else {
                r.thrust_reverse
            };
            g_spin[k] * quadratic_slope(coefficient, v.spin[k])
        });
        let gradients = PortGradients {
            pitch_rate: g_pitch_rate,
            yaw_rate: g_yaw_rate,
            relative: g_relative,
            current: g_current,
            thrust: g_thrust,
        };
        (v, gradients)
    }

    /// The analytic Jacobian of [`Plant::derivatives`] at (x, u): the
    /// chain rule through the junction structure entry by entry, on the
    /// partial derivatives that can be non-zero (the beam's rows are
    /// sparse: a dense 8-vector per port variable cost about four times
    /// as many instructions, and the stiff integrator evaluates it at
    /// every step). Each entry sums the same products in the same order
    /// as the chain rule on dense gradients, less the terms that are
    /// zero.
    pub fn jacobian(&self, x: &State, u: &Inputs) -> Jacobian {
        let b = &self.beam;
        let (s, c) = sin_cos(x[THETA]);
        let v = self.port_variables_at(x, u, (s, c));
        let coupled = b.rotor_coupling;
        let h_m = x[H_M];
        let yaw_inertia = b.yaw_inertia_at((s, c));
        let d_yaw_inertia = 2.0 * (b.ix - b.iz) * s * c;

        // Beam flows: theta' = (p_theta [+ h_t])/I_y,
        // psi' = (p_psi [- h_m cos theta])/J(theta).
        let pitch = 1.0 / b.iy;
        let yaw = 1.0 / yaw_inertia;
        let mut yaw_theta = -v.yaw_rate * d_yaw_inertia / yaw_inertia;
        let mut yaw_h_m = 0.0;
        if coupled {
            yaw_h_m = -c / yaw_inertia;
            yaw_theta += h_m * s / yaw_inertia;
        }
        let mut g_pitch = [0.0; STATES];
        g_pitch[P_THETA] = pitch;
        let mut g_yaw = [0.0; STATES];
        g_yaw[THETA] = yaw_theta;
        g_yaw[P_PSI] = yaw;
        if coupled {
            g_pitch[H_T] = pitch;
            g_yaw[H_M] = yaw_h_m;
        }
        // Rotors: d(spin)/dh = 1/J, thrust and drag slopes 2 C |w|.
        let spin = [0, 1].map(|k| 1.0 / self.rotor[k].spin_inertia);
        let thrust = [0, 1].map(|k| {
            let r = &self.rotor[k];
            let coefficient = if v.spin[k] >= 0.0 {
                r.thrust_forward
            } else {
                r.thrust_reverse
            };
            spin[k] * quadratic_slope(coefficient, v.spin[k])
        });
        let drag = [0, 1].map(|k| {
            spin[k]
                * self.rotor[k]
                    .drag
                    .map_or(0.0, |cd| quadratic_slope(cd, v.spin[k]))
        });
        // Beam losses' slopes d(torque)/d(rate).
        let rates = [v.pitch_rate, v.yaw_rate];
        let loss = [0, 1].map(|k| {
            let viscous = self.damping[k].map_or(0.0, |d| d.coefficient);
            let coulomb = self.friction[k].map_or(0.0, |f| {
                let sech = 1.0 / (rates[k] / f.rate_scale).cosh();
                f.torque_level / f.rate_scale * sech * sech
            });
            viscous + coulomb
        });

        let mut jac = Jacobian::zeros();
        for j in 0..STATES {
            jac[(THETA, j)] = g_pitch[j];
            jac[(PSI, j)] = g_yaw[j];
        }

        // Pitch: centrifugal, gyroscopic, gravity, thrust, tail drag
        // reaction, losses (the pitch rate's gradient: p_theta, h_t).
        let centrifugal = b.ix - b.iz;
        let k1 = 2.0 * centrifugal * v.yaw_rate * s * c;
        let hs = h_m * s;
        let mut theta = yaw_theta * k1;
        theta += centrifugal * v.yaw_rate * v.yaw_rate * (c * c - s * s);
        let mut p_psi = yaw * k1;
        let mut rotor_main = yaw_h_m * k1;
        let mut rotor_tail = 0.0;
        if coupled {
            theta -= yaw_theta * hs;
            p_psi -= yaw * hs;
            rotor_main -= yaw_h_m * hs;
            rotor_main -= v.yaw_rate * s;
            theta -= h_m * v.yaw_rate * c;
            rotor_tail += drag[1];
        }
        theta += b.g1 * s - b.g2 * c;
        rotor_main += thrust[0] * b.lm;
        jac[(P_THETA, THETA)] = theta;
        jac[(P_THETA, P_THETA)] = -(pitch * loss[0]);
        jac[(P_THETA, P_PSI)] = p_psi;
        jac[(P_THETA, H_M)] = rotor_main;
        jac[(P_THETA, H_T)] = rotor_tail - g_pitch[H_T] * loss[0];

        // Yaw: tail thrust, main drag reaction, losses (the yaw rate's
        // gradient: theta, p_psi, h_m), cable.
        let mut theta = -(b.lt * v.thrust[1] * s);
        let mut rotor_main = 0.0;
        if coupled {
            rotor_main -= drag[0] * c;
            theta += v.drag[0] * s;
        }
        jac[(P_PSI, THETA)] = theta - yaw_theta * loss[1];
        jac[(P_PSI, PSI)] = -self.cable.map_or(0.0, |cable| cable.stiffness(x[PSI]));
        jac[(P_PSI, P_PSI)] = -(yaw * loss[1]);
        jac[(P_PSI, H_M)] = rotor_main - yaw_h_m * loss[1];
        jac[(P_PSI, H_T)] = thrust[1] * (b.lt * c);

        // Rotors and armatures: the relative speeds' gradients (the
        // rotor-beam 0-junctions), on all eight states.
        let mut relative = [[0.0; STATES]; 2];
        relative[0][H_M] = spin[0];
        relative[1][H_T] = spin[1];
        if coupled {
            for j in 0..STATES {
                relative[0][j] -= g_yaw[j] * c;
                relative[1][j] += g_pitch[j];
            }
            relative[0][THETA] += v.yaw_rate * s;
        }
        for (k, (h, i)) in [(H_M, I_M), (H_T, I_T)].into_iter().enumerate() {
            let motor = &self.motor[k];
            let bearing = self.rotor[k].bearing_friction;
            let ka = motor.torque_constant;
            let mut current = [0.0; STATES];
            match motor.inductance {
                Some(_) => current[i] = 1.0,
                None => {
                    let slope = -motor.torque_constant / motor.resistance;
                    for j in 0..STATES {
                        current[j] = relative[k][j] * slope;
                    }
                }
            }
            for j in 0..STATES {
                jac[(h, j)] = current[j] * ka - relative[k][j] * bearing;
            }
            jac[(h, h)] -= drag[k];
            if let Some(la) = motor.inductance {
                for j in 0..STATES {
                    jac[(i, j)] = (current[j] * motor.resistance + relative[k][j] * ka) / -la;
                }
            }
        }
        jac
    }
}

impl Plant {
    /// d(dx/dt)/du at (x, u), u = (Um, Ut) the commands after clamping
    /// (an 8 x 2 matrix). The plant depends on time only through its
    /// inputs, so a ramped input's `f_t` is this matrix times the commands'
    /// slopes, exactly (instead of a forward difference and its extra rhs
    /// evaluation). A command acts only through its motor voltage
    /// V = gain(U): with the armature inductance on, on di/dt = (V - ...)/La
    /// (entry gain'(U)/La in the current's row); without it, through the
    /// quasi-static current i = (V - Ka W)/Ra on the rotor torque Ka i
    /// (entry Ka gain'(U)/Ra in the rotor's row). Independent of `x`.
    pub fn input_jacobian(&self, u: &Inputs) -> SMatrix<f64, STATES, 2> {
        let mut b = SMatrix::<f64, STATES, 2>::zeros();
        for (k, (h, i, command)) in [(H_M, I_M, u.um), (H_T, I_T, u.ut)].into_iter().enumerate() {
            let motor = &self.motor[k];
            let dv = self.gain[k].slope(command);
            match motor.inductance {
                Some(la) => b[(i, k)] = dv / la,
                None => b[(h, k)] = motor.torque_constant * dv / motor.resistance,
            }
        }
        b
    }

    /// The output Jacobians at (x, u): C = d(outputs)/dx (12 x 8) and
    /// D = d(outputs)/du (12 x 2), rows in [`output_index`] order, from the
    /// same port gradients as [`Plant::jacobian`] (exact, no differences).
    /// The stored energy's row is dH/dx: the flows for the momenta (the
    /// I-field's law, dH/dp = flow), the spins and the beam rates they
    /// couple to for the rotor momenta, dV/dtheta + dT/dtheta for the
    /// pitch, M_cable for the yaw, La i for an inductive current.
    /// Only the currents (when quasi-static) and the electrical power
    /// depend on u directly.
    pub fn output_jacobian(
        &self,
        x: &State,
        u: &Inputs,
    ) -> (SMatrix<f64, OUTPUTS, STATES>, SMatrix<f64, OUTPUTS, 2>) {
        use output_index as o;
        let b = &self.beam;
        let (s, c) = sin_cos(x[THETA]);
        let (v, g) = self.port_gradients(x, u);
        let mut cm = SMatrix::<f64, OUTPUTS, STATES>::zeros();
        let mut row = |k: usize, grad: &Gradient| cm.set_row(k, &grad.transpose());
        row(o::PITCH, &unit(THETA));
        row(o::YAW, &unit(PSI));
        row(o::PITCH_RATE, &g.pitch_rate);
        row(o::YAW_RATE, &g.yaw_rate);
        row(o::OMEGA_MAIN, &g.relative[0]);
        row(o::OMEGA_TAIL, &g.relative[1]);
        row(o::I_MAIN, &g.current[0]);
        row(o::I_TAIL, &g.current[1]);
        row(o::THRUST_MAIN, &g.thrust[0]);
        row(o::THRUST_TAIL, &g.thrust[1]);
        // dH/dx (docs/model.md section 4's H).
        let mut h = Gradient::zeros();
        h[P_THETA] = v.pitch_rate;
        h[P_PSI] = v.yaw_rate;
        h[H_M] = v.spin[0];
        h[H_T] = v.spin[1];
        h[THETA] = b.g1 * c + b.g2 * s - v.yaw_rate * v.yaw_rate * (b.ix - b.iz) * s * c;
        if b.rotor_coupling {
            h[H_M] -= c * v.yaw_rate;
            h[H_T] += v.pitch_rate;
            h[THETA] += v.yaw_rate * x[H_M] * s;
        }
        h[PSI] = v.cable;
        for (k, i) in [(0, I_M), (1, I_T)] {
            if let Some(la) = self.motor[k].inductance {
                h[i] = la * x[i];
            }
        }
        row(o::STORED_ENERGY, &h);
        let power = g.current[0] * v.voltage[0] + g.current[1] * v.voltage[1];
        row(o::ELECTRICAL_POWER, &power);
        // Direct feedthrough: V = gain(U) enters the quasi-static current
        // and the power V i.
        let mut dm = SMatrix::<f64, OUTPUTS, 2>::zeros();
        for (k, (current, command)) in [(o::I_MAIN, u.um), (o::I_TAIL, u.ut)]
            .into_iter()
            .enumerate()
        {
            let motor = &self.motor[k];
            let dv = self.gain[k].slope(command);
            let di = match motor.inductance {
                Some(_) => 0.0,
                None => dv / motor.resistance,
            };
            dm[(current, k)] = di;
            dm[(o::ELECTRICAL_POWER, k)] = dv * v.current[k] + v.voltage[k] * di;
        }
        (cm, dm)
    }
}

/// Which partial derivatives of the rates (A = df/dx, B = df/du) and of
/// the outputs (C = dy/dx, D = dy/du) can be non-zero: the union of the
/// analytic Jacobians' non-zeros over every effect combination (the
/// switches are tunable, so the structure an importer is told must hold
/// for all of them) at two generic states and commands, where no partial
/// vanishes by accident. This is what ModelStructure's dependencies list.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Sparsity {
    /// `a[i][j]`: d(dx_i/dt)/dx_j can be non-zero.
    pub a: [[bool; STATES]; STATES],
    /// `b[i][k]`: d(dx_i/dt)/du_k can be non-zero.
    pub b: [[bool; 2]; STATES],
    /// `c[i][j]`: d(y_i)/dx_j can be non-zero.
    pub c: [[bool; STATES]; OUTPUTS],
    /// `d[i][k]`: d(y_i)/du_k can be non-zero.
    pub d: [[bool; 2]; OUTPUTS],
}

/// Generic points for [`sparsity`]: no coordinate zero, rotors spinning
/// both ways, commands off the polynomials' stationary points.
const GENERIC_POINTS: [([f64; STATES], [f64; 2]); 2] = [
    (
        [0.31, -0.7, 0.013, -0.021, 0.041, -0.0047, 0.37, -0.22],
        [1.7, -1.1],
    ),
    (
        [-0.9, 1.8, -0.02, 0.05, -0.03, 0.006, -0.5, 0.4],
        [-2.2, 0.4],
    ),
];

/// The structural sparsity of the plant with `parameters` (see [`Sparsity`]).
pub fn sparsity(parameters: &Parameters) -> Result<Sparsity, PlantError> {
    let mut s = Sparsity {
        a: [[false; STATES]; STATES],
        b: [[false; 2]; STATES],
        c: [[false; STATES]; OUTPUTS],
        d: [[false; 2]; OUTPUTS],
    };
    for bits in 0..(1u16 << Effect::ALL.len()) {
        let plant = Plant::new(*parameters, Effects::from_bits(bits)?)?;
        for (x, u) in GENERIC_POINTS {
            let x = State::from(x);
            let u = Inputs { um: u[0], ut: u[1] };
            let (a, b) = (plant.jacobian(&x, &u), plant.input_jacobian(&u));
            let (c, d) = plant.output_jacobian(&x, &u);
            for i in 0..STATES {
                for j in 0..STATES {
                    s.a[i][j] |= a[(i, j)] != 0.0;
                }
                for k in 0..2 {
                    s.b[i][k] |= b[(i, k)] != 0.0;
                }
            }
            for i in 0..OUTPUTS {
                for j in 0..STATES {
                    s.c[i][j] |= c[(i, j)] != 0.0;
                }
                for k in 0..2 {
                    s.d[i][k] |= d[(i, k)] != 0.0;
                }
            }
        }
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{Effect, Effects, Parameters, OUTPUTS};

    /// The Jacobian by the chain rule on the dense state gradients of
    /// [`Plant::port_gradients`] (a row per rate, as the rates are built).
    fn chain_rule_jacobian(p: &Plant, x: &State, u: &Inputs) -> Jacobian {
        let b = &p.beam;
        let (s, c) = sin_cos(x[THETA]);
        let coupled = b.rotor_coupling;
        let (v, pg) = p.port_gradients(x, u);
        let PortGradients {
            pitch_rate: g_pitch_rate,
            yaw_rate: g_yaw_rate,
            relative: g_relative,
            current: g_current,
            thrust: g_thrust,
        } = pg;
        let g_spin = [
            unit(H_M) / p.rotor[0].spin_inertia,
            unit(H_T) / p.rotor[1].spin_inertia,
        ];
        let g_drag = [0, 1].map(|k| {
            g_spin[k]
                * p.rotor[k]
                    .drag
                    .map_or(0.0, |cd| quadratic_slope(cd, v.spin[k]))
        });
        let g_bearing = [0, 1].map(|k| g_relative[k] * p.rotor[k].bearing_friction);
        // Beam losses.
        let rates = [(v.pitch_rate, g_pitch_rate), (v.yaw_rate, g_yaw_rate)];
        let g_loss = [0, 1].map(|k| {
            let (rate, g) = rates[k];
            let viscous = p.damping[k].map_or(0.0, |d| d.coefficient);
            let coulomb = p.friction[k].map_or(0.0, |f| {
                let sech = 1.0 / (rate / f.rate_scale).cosh();
                f.torque_level / f.rate_scale * sech * sech
            });
            g * (viscous + coulomb)
        });

        let mut jac = Jacobian::zeros();
        jac.set_row(THETA, &g_pitch_rate.transpose());
        jac.set_row(PSI, &g_yaw_rate.transpose());

        // Pitch: centrifugal, gyroscopic, gravity, thrust, tail drag reaction, losses.
        let centrifugal = b.ix - b.iz;
        let mut g = g_yaw_rate * (2.0 * centrifugal * v.yaw_rate * s * c);
        g[THETA] += centrifugal * v.yaw_rate * v.yaw_rate * (c * c - s * s);
        if coupled {
            g -= g_yaw_rate * (x[H_M] * s);
            g[H_M] -= v.yaw_rate * s;
            g[THETA] -= x[H_M] * v.yaw_rate * c;
            g += g_drag[1];
        }
        g[THETA] += b.g1 * s - b.g2 * c;
        g += g_thrust[0] * b.lm;
        g -= g_loss[0];
        jac.set_row(P_THETA, &g.transpose());

        // Yaw: tail thrust, main drag reaction, losses, cable.
        let mut g = g_thrust[1] * (b.lt * c);
        g[THETA] -= b.lt * v.thrust[1] * s;
        if coupled {
            g -= g_drag[0] * c;
            g[THETA] += v.drag[0] * s;
        }
        g -= g_loss[1];
        g[PSI] -= p.cable.map_or(0.0, |cable| cable.stiffness(x[PSI]));
        jac.set_row(P_PSI, &g.transpose());

        // Rotors and armatures.
        for (k, (h, i)) in [(H_M, I_M), (H_T, I_T)].into_iter().enumerate() {
            let motor = &p.motor[k];
            let g = g_current[k] * motor.torque_constant - g_bearing[k] - g_drag[k];
            jac.set_row(h, &g.transpose());
            if let Some(la) = motor.inductance {
                let g =
                    (g_current[k] * motor.resistance + g_relative[k] * motor.torque_constant) / -la;
                jac.set_row(i, &g.transpose());
            }
        }
        jac
    }

    /// Central differences of the rates, an independent check.
    fn numeric(p: &Plant, x: &State, u: &Inputs) -> Jacobian {
        let mut j = Jacobian::zeros();
        for k in 0..STATES {
            let h = 1e-6 * x[k].abs().max(1e-3);
            let (mut a, mut b) = (*x, *x);
            a[k] += h;
            b[k] -= h;
            j.set_column(
                k,
                &((p.derivatives(&a, u) - p.derivatives(&b, u)) / (2.0 * h)),
            );
        }
        j
    }

    /// The sparse entry-by-entry Jacobian is the dense chain rule's, to
    /// the last bit, for every effect combination (its terms are the same
    /// products in the same order, less the zero ones).
    #[test]
    fn sparse_entries_equal_the_dense_chain_rule_for_every_effect_combination() {
        for bits in 0..(1u16 << Effect::ALL.len()) {
            let effects = Effects::from_bits(bits).unwrap();
            let p = Plant::new(Parameters::default(), effects).unwrap();
            for (x, u) in GENERIC_POINTS {
                let x = State::from(x);
                let u = Inputs { um: u[0], ut: u[1] };
                assert_eq!(
                    p.jacobian(&x, &u),
                    chain_rule_jacobian(&p, &x, &u),
                    "{effects:?}"
                );
            }
        }
    }

    #[test]
    fn matches_central_differences_for_every_effect_combination() {
        let states = [
            State::from([0.31, -0.7, 0.013, -0.021, 0.041, -0.0047, 0.37, -0.22]),
            State::from([-0.9, 1.8, -0.02, 0.05, -0.03, 0.006, -0.5, 0.4]),
        ];
        let u = Inputs { um: 1.7, ut: -1.1 };
        for bits in 0..(1u16 << Effect::ALL.len()) {
            let effects = Effects::from_bits(bits).unwrap();
            let p = Plant::new(Parameters::default(), effects).unwrap();
            for x in &states {
                let a = p.jacobian(x, &u);
                let n = numeric(&p, x, &u);
                for i in 0..STATES {
                    for j in 0..STATES {
                        let scale = n.row(i).amax().max(1e-9);
                        assert!(
                            (a[(i, j)] - n[(i, j)]).abs() <= 1e-6 * scale,
                            "{effects:?} J[{i}][{j}]: {} vs {}",
                            a[(i, j)],
                            n[(i, j)]
                        );
                    }
                }
            }
        }
    }
    #[test]
    fn output_jacobians_match_central_differences_for_every_effect_combination() {
        let x = State::from([0.31, -0.7, 0.013, -0.021, 0.041, -0.0047, 0.37, -0.22]);
        let y = |p: &Plant, x: &State, u: &Inputs| {
            nalgebra::SVector::<f64, OUTPUTS>::from(p.outputs(x, u).to_array())
        };
        for u in [Inputs { um: 1.7, ut: -1.1 }, Inputs { um: -2.2, ut: 0.4 }] {
            for bits in 0..(1u16 << Effect::ALL.len()) {
                let effects = Effects::from_bits(bits).unwrap();
                let p = Plant::new(Parameters::default(), effects).unwrap();
                let (c, d) = p.output_jacobian(&x, &u);
                let mut nc = SMatrix::<f64, OUTPUTS, STATES>::zeros();
                for k in 0..STATES {
                    let h = 1e-6 * x[k].abs().max(1e-3);
                    let (mut a, mut b) = (x, x);
                    a[k] += h;
                    b[k] -= h;
                    nc.set_column(k, &((y(&p, &a, &u) - y(&p, &b, &u)) / (2.0 * h)));
                }
                let mut nd = SMatrix::<f64, OUTPUTS, 2>::zeros();
                let e = 1e-6;
                let columns = [
                    (Inputs { um: u.um + e, ..u }, Inputs { um: u.um - e, ..u }),
                    (Inputs { ut: u.ut + e, ..u }, Inputs { ut: u.ut - e, ..u }),
                ];
                for (k, (up, dn)) in columns.iter().enumerate() {
                    nd.set_column(k, &((y(&p, &x, up) - y(&p, &x, dn)) / (2.0 * e)));
                }
                for i in 0..OUTPUTS {
                    // Relative to the row's largest partial, as above.
                    let scale = nc.row(i).amax().max(nd.row(i).amax()).max(1e-9);
                    for j in 0..STATES + 2 {
                        let (a, n) = if j < STATES {
                            (c[(i, j)], nc[(i, j)])
                        } else {
                            (d[(i, j - STATES)], nd[(i, j - STATES)])
                        };
                        assert!(
                            (a - n).abs() <= 1e-6 * scale,
                            "{effects:?} output {i}, known {j}: {a} vs {n}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn input_jacobian_matches_central_differences_for_every_effect_combination() {
        let x = State::from([0.31, -0.7, 0.013, -0.021, 0.041, -0.0047, 0.37, -0.22]);
        for u in [Inputs { um: 1.7, ut: -1.1 }, Inputs { um: -2.2, ut: 0.4 }] {
            for bits in 0..(1u16 << Effect::ALL.len()) {
                let effects = Effects::from_bits(bits).unwrap();
                let p = Plant::new(Parameters::default(), effects).unwrap();
                let a = p.input_jacobian(&u);
                let d = 1e-6;
                let columns = [
                    (Inputs { um: u.um + d, ..u }, Inputs { um: u.um - d, ..u }),
                    (Inputs { ut: u.ut + d, ..u }, Inputs { ut: u.ut - d, ..u }),
                ];
                for (k, (up, um)) in columns.iter().enumerate() {
                    let n = (p.derivatives(&x, up) - p.derivatives(&x, um)) / (2.0 * d);
                    let scale = n.amax().max(1e-9);
                    for i in 0..STATES {
                        assert!(
                            (a[(i, k)] - n[i]).abs() <= 1e-6 * scale,
                            "{effects:?} B[{i}][{k}]: {} vs {}",
                            a[(i, k)],
                            n[i]
                        );
                    }
                }
            }
        }
    }
}
