//! The plant split into its stiff linear part and the rest, for the
//! exponential split integrator ([`crate::solver::ExponentialSplit`]).
//!
//! Each armature obeys `La di/dt = V - Ra i - Ka W` (docs/model.md section 4):
//! linear in `i` with the time constant `tau = La/Ra` (0.11 ms), driven by
//! the quasi-static current `F = (V - Ka W)/Ra`. The current enters the
//! rest of the plant only as the torque `Ka i` on its rotor
//! (`h' = Ka i - ...`), so the rotor's momentum plus the motor's share
//! `p = h + Ka tau i` obeys `p' = (h' with i replaced by F)`: the rates of
//! the quasi-static plant, with no current in them. That is what this
//! module gives the integrator.

use super::trig::sin_cos;
use super::{index::*, Inputs, Plant, State};
use crate::solver::{FastMode, FastSlot};

/// Where the armature currents sit in the state, as fast modes: the main
/// motor's current drives the main rotor's momentum, the tail's the
/// tail's.
pub const ARMATURE_SLOTS: [FastSlot; 2] = [
    FastSlot {
        index: I_M,
        slow: H_M,
    },
    FastSlot {
        index: I_T,
        slow: H_T,
    },
];

impl Plant {
    /// The armature currents of [`ARMATURE_SLOTS`] as fast linear modes
    /// (`None` for a motor whose current is quasi-static,
    /// `armature_inductance` off): the coupling `Ka` and the time
    /// constant `La/Ra`.
    pub fn armature_modes(&self) -> [Option<FastMode>; 2] {
        self.motor.map(|motor| {
            motor.inductance.map(|la| FastMode {
                coupling: motor.torque_constant,
                tau: la / motor.resistance,
            })
        })
    }

    /// The rates of the quasi-static plant at `x` (every armature current
    /// replaced by its quasi-static value `F = (V - Ka W)/Ra`; the current
    /// entries of `x` are not read) with zero in the current rows, and the
    /// quasi-static currents `F` of both motors, A. One evaluation of the
    /// junction structure, as [`Plant::derivatives`].
    pub fn quasi_static_rates(&self, x: &State, u: &Inputs) -> (State, [f64; 2]) {
        self.quasi_static_rates_at(x, self.motor_voltages(u))
    }

    /// [`Plant::quasi_static_rates`] for the motor voltages `voltage`
    /// ([`Plant::motor_voltages`] of the commands), V: a caller that holds
    /// the commands over several evaluations computes the interface
    /// polynomial once.
    #[inline(always)]
    pub fn quasi_static_rates_at(&self, x: &State, voltage: [f64; 2]) -> (State, [f64; 2]) {
        let trig = sin_cos(x[THETA]);
        let mut v = self.port_variables_with(x, voltage, trig);
        let quasi_static = [0, 1].map(|k| {
            let m = &self.motor[k];
            (v.voltage[k] - m.torque_constant * v.relative_speed[k]) / m.resistance
        });
        v.current = quasi_static;
        let mut dx = self.rates_at(x, &v, trig);
        dx[I_M] = 0.0;
        dx[I_T] = 0.0;
        (dx, quasi_static)
    }

    /// [`Plant::quasi_static_rates`] at the same state after the commands
    /// change from `before` to `after`, from their values before: only the
    /// motor voltages move, and with them `F` by `dV/Ra` and the rotor
    /// rates by `Ka dV/Ra` (the rates depend on the commands through the
    /// currents alone). Lets the integrator start a step after an input
    /// change from the last stage of the step before (first same as last)
    /// instead of a new evaluation.
    ///
    /// `after_voltage`: [`Plant::motor_voltages`] of `after` (the caller
    /// has them: the commands are held over the step that follows).
    pub fn shift_quasi_static(
        &self,
        (rates, currents): (State, [f64; 2]),
        before: &Inputs,
        after: &Inputs,
        after_voltage: [f64; 2],
    ) -> (State, [f64; 2]) {
        let (mut rates, mut currents) = (rates, currents);
        let change = [(before.um, after.um, H_M, 0), (before.ut, after.ut, H_T, 1)];
        for (b, a, h, k) in change {
            if a != b {
                let m = &self.motor[k];
                let di = (after_voltage[k] - self.gain[k].voltage(b)) / m.resistance;
                currents[k] += di;
                rates[h] += m.torque_constant * di;
            }
        }
        (rates, currents)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::{Effect, Effects, Parameters};

    /// With the currents set to their quasi-static values, the full
    /// rates' mechanical rows are the quasi-static rates, and the current
    /// rates vanish (the definition of F, independently: V - Ra F - Ka W = 0).
    #[test]
    fn quasi_static_rates_are_the_rates_at_the_quasi_static_currents() {
        let plant = Plant::new(Parameters::default(), Effects::default()).unwrap();
        let mut x = plant.state_at_rest(-0.3, 0.2);
        x[P_THETA] = 0.01;
        x[P_PSI] = -0.02;
        x[H_M] = 0.03;
        x[H_T] = -0.004;
        let u = Inputs { um: 1.3, ut: -0.7 };
        let (g, f) = plant.quasi_static_rates(&x, &u);
        let mut xq = x;
        xq[I_M] = f[0];
        xq[I_T] = f[1];
        let full = plant.derivatives(&xq, &u);
        for k in 0..6 {
            assert!(
                (g[k] - full[k]).abs() <= 1e-15 * full[k].abs().max(1e-3),
                "{k}"
            );
        }
        assert!(full[I_M].abs() < 1e-9 && full[I_T].abs() < 1e-9);
        assert_eq!((g[I_M], g[I_T]), (0.0, 0.0));
        let modes = plant.armature_modes();
        let p = Parameters::default();
        let main = modes[0].unwrap();
        assert_eq!(
            (ARMATURE_SLOTS[0].index, ARMATURE_SLOTS[0].slow),
            (I_M, H_M)
        );
        assert_eq!(
            (ARMATURE_SLOTS[1].index, ARMATURE_SLOTS[1].slow),
            (I_T, H_T)
        );
        assert!((main.tau - p.Lam / p.Ram).abs() < 1e-18 && main.coupling == p.Kam);
        // Inductance off: no fast modes.
        let off = Plant::new(
            Parameters::default(),
            Effects::default().with(Effect::ArmatureInductance, false),
        )
        .unwrap();
        assert_eq!(off.armature_modes(), [None, None]);
        // The shifted values are those evaluated at the new commands.
        let v = Inputs { um: -0.4, ut: 2.5 };
        let (gs, fs) = plant.shift_quasi_static((g, f), &u, &v, plant.motor_voltages(&v));
        let (ge, fe) = plant.quasi_static_rates(&x, &v);
        for k in 0..8 {
            assert!(
                (gs[k] - ge[k]).abs() <= 1e-15 * ge[k].abs().max(1e-3),
                "{k}"
            );
        }
        for k in 0..2 {
            assert!((fs[k] - fe[k]).abs() < 1e-14 * fe[k].abs().max(1.0));
            assert!((fs[k] - f[k]).abs() > 0.1);
        }
    }
}
