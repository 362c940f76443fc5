//! The plant's parameters, by the names of docs/model.md section 2 (Table 1 of
//! the bond-graph paper (Srinivasarao, Samantaray and Ghoshal), plus the values docs/model.md fills in),
//! and one table describing them.
//!
//! The table [`PARAMETERS`] is the single source for every place that
//! names a parameter: the FMI variables, the configuration files, the
//! diagnosis fits. Each entry carries the unit, a description, the
//! physical bounds and the accessors, so a name is validated the same
//! way everywhere.

use super::PlantError;

/// Physical lower bound of a parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    /// Any finite value (polynomial coefficients).
    Free,
    /// Strictly positive (masses, inertias, resistances, inductances).
    Positive,
    /// Zero or positive (lengths, damping and friction coefficients).
    NonNegative,
}

impl Bound {
    /// Whether `value` respects the bound (finite in every case).
    pub fn admits(self, value: f64) -> bool {
        value.is_finite()
            && match self {
                Bound::Free => true,
                Bound::Positive => value > 0.0,
                Bound::NonNegative => value >= 0.0,
            }
    }

    /// The bound in words, for error messages.
    pub fn describe(self) -> &'static str {
        match self {
            Bound::Free => "finite",
            Bound::Positive => "finite and > 0",
            Bound::NonNegative => "finite and >= 0",
        }
    }
}

/// One row of the parameter table.
#[derive(Clone, Copy, Debug)]
pub struct ParameterSpec {
    /// The docs/model.md name (also the FMI variable name and the config key).
    pub name: &'static str,
    /// SI unit, as written in the FMI model description.
    pub unit: &'static str,
    /// What the parameter is, physically.
    pub description: &'static str,
    /// The default value of docs/model.md section 2.
    pub default: f64,
    /// The physical bound.
    pub bound: Bound,
    /// Reads the parameter.
    pub get: fn(&Parameters) -> f64,
    /// Writes the parameter (unchecked; [`Parameters::set`] checks).
    pub set: fn(&mut Parameters, f64),
}

macro_rules! parameter_table {
    ($( $name:ident : $default:expr, $unit:expr, $bound:ident, $desc:expr; )*) => {
        /// Every parameter of the plant, SI units, by its docs/model.md name.
        ///
        /// Derived quantities (composite inertias, gravity moments, the
        /// support beam's mass) are not here: they are computed from these
        /// by [`super::beam::Beam::new`], never stored.
        #[allow(non_snake_case)]
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Parameters {
            $( #[doc = $desc] pub $name: f64, )*
        }

        impl Default for Parameters {
            fn default() -> Self {
                Parameters { $( $name: $default, )* }
            }
        }

        /// The parameter table, in docs/model.md order.
        pub const PARAMETERS: &[ParameterSpec] = &[
            $( ParameterSpec {
                name: stringify!($name),
                unit: $unit,
                description: $desc,
                default: $default,
                bound: Bound::$bound,
                get: |p| p.$name,
                set: |p, v| p.$name = v,
            }, )*
        ];
    };
}

parameter_table! {
    lm: 0.246, "m", NonNegative, "Distance from the pivot to the main rotor";
    lt: 0.282, "m", NonNegative, "Distance from the pivot to the tail rotor";
    lcb: 0.2182, "m", NonNegative, "Distance from the pivot to the counterweight";
    lb: 0.018, "m", Free, "Offset of the support beam's centre of mass from the pivot, towards the tail";
    mm: 0.4199, "kg", Positive, "Mass of the main shield and motor";
    mmr: 0.0385, "kg", Positive, "Mass of the main rotor";
    mt: 0.3358, "kg", Positive, "Mass of the tail shield and motor";
    mtr: 0.01426, "kg", Positive, "Mass of the tail rotor";
    mcb: 0.0686, "kg", Positive, "Mass of the counterweight";
    mb: 0.01782, "kg", Positive, "Mass of the counterweight beam";
    Jbx: 1.42e-6, "kg.m2", Positive, "Support beam inertia about x_b (own centre of mass)";
    Jby: 7.066e-4, "kg.m2", Positive, "Support beam inertia about y_b (own centre of mass; also sets its mass)";
    Jbz: 7.066e-4, "kg.m2", Positive, "Support beam inertia about z_b (own centre of mass)";
    Jcx: 3.22e-4, "kg.m2", Positive, "Counterweight inertia about x_b";
    Jcy: 3.22e-4, "kg.m2", Positive, "Counterweight inertia about y_b";
    Jcz: 3.51e-6, "kg.m2", Positive, "Counterweight inertia about z_b";
    Jmx: 2.679e-3, "kg.m2", Positive, "Main shield and motor inertia about x_b";
    Jmy: 2.679e-3, "kg.m2", Positive, "Main shield and motor inertia about y_b";
    Jmz: 5.226e-3, "kg.m2", Positive, "Main shield and motor inertia about z_b";
    Jtx: 6.457e-4, "kg.m2", Positive, "Tail shield and motor inertia about x_b";
    Jty: 1.209e-4, "kg.m2", Positive, "Tail shield and motor inertia about y_b";
    Jtz: 6.457e-4, "kg.m2", Positive, "Tail shield and motor inertia about z_b";
    Jmrx: 2.02e-6, "kg.m2", Positive, "Main rotor inertia about x_b (transverse)";
    Jmry: 2.52e-4, "kg.m2", Positive, "Main rotor inertia about y_b (transverse)";
    Jmrz: 2.54e-4, "kg.m2", Positive, "Main rotor spin inertia about z_b (the rotor port's J_m)";
    Jtrx: 3.9e-7, "kg.m2", Positive, "Tail rotor inertia about x_b (transverse)";
    Jtry: 3.39e-5, "kg.m2", Positive, "Tail rotor spin inertia about y_b (the rotor port's J_t)";
    Jtrz: 3.37e-5, "kg.m2", Positive, "Tail rotor inertia about z_b (transverse)";
    Cmtp: 1.2e-5, "N.s2/rad2", NonNegative, "Main rotor thrust coefficient, forward rotation";
    Cmtn: 6.8e-6, "N.s2/rad2", NonNegative, "Main rotor thrust coefficient, reverse rotation";
    Cttp: 4e-6, "N.s2/rad2", NonNegative, "Tail rotor thrust coefficient, forward rotation";
    Cttn: 2.48e-6, "N.s2/rad2", NonNegative, "Tail rotor thrust coefficient, reverse rotation";
    Cdm: 2.4e-7, "N.m.s2/rad2", NonNegative, "Main rotor aerodynamic drag coefficient";
    Cdt: 1.08e-8, "N.m.s2/rad2", NonNegative, "Tail rotor aerodynamic drag coefficient";
    Cmv: 3.8e-5, "N.m.s/rad", NonNegative, "Main rotor bearing viscous friction";
    Ctv: 2e-5, "N.m.s/rad", NonNegative, "Tail rotor bearing viscous friction";
    Ram: 8.0, "Ohm", Positive, "Main motor armature resistance";
    Rat: 8.0, "Ohm", Positive, "Tail motor armature resistance";
    Lam: 0.86e-3, "H", Positive, "Main motor armature inductance";
    Lat: 0.86e-3, "H", Positive, "Tail motor armature inductance";
    Kam: 0.0202, "N.m/A", Positive, "Main motor torque (and back-EMF) constant";
    Kat: 0.0202, "N.m/A", Positive, "Tail motor torque (and back-EMF) constant";
    r_theta: 0.0048, "N.m.s/rad", NonNegative, "Viscous damping of the beam in pitch";
    r_psi: 0.022, "N.m.s/rad", NonNegative, "Viscous damping of the beam in yaw";
    K3: 0.0046, "N.m/rad4", Free, "Flat-cable stiffness coefficient of |psi|^3 (bond-graph paper eq. 10)";
    K2: -0.0016, "N.m/rad3", Free, "Flat-cable stiffness coefficient of |psi|^2 (bond-graph paper eq. 10)";
    K1: -0.021, "N.m/rad2", Free, "Flat-cable stiffness coefficient of |psi| (bond-graph paper eq. 10)";
    K0: 0.032, "N.m/rad", Free, "Flat-cable stiffness at psi = 0 (bond-graph paper eq. 10)";
    a1: 6.5, "1", Free, "Main interface gain, coefficient of U";
    a2: 0.3928, "1/V", Free, "Main interface gain, coefficient of U^2";
    a3: -0.072, "1/V2", Free, "Main interface gain, coefficient of U^3";
    a4: 0.0, "1/V3", Free, "Main interface gain, coefficient of U^4";
    b1: 5.3, "1", Free, "Tail interface gain, coefficient of U";
    b2: 0.0344, "1/V", Free, "Tail interface gain, coefficient of U^2";
    b3: -0.0483, "1/V2", Free, "Tail interface gain, coefficient of U^3";
    b4: 0.0, "1/V3", Free, "Tail interface gain, coefficient of U^4";
    Fc_yaw: 0.004, "N.m", NonNegative, "Coulomb (dry) friction torque at the yaw bearing";
    Fc_pitch: 0.002, "N.m", NonNegative, "Coulomb (dry) friction torque at the pitch bearing";
    w_c: 0.01, "rad/s", Positive, "Rate scale of the smoothed Coulomb friction tanh(rate/w_c)";
    g: 9.81, "m/s2", Positive, "Gravitational acceleration";
}

impl Parameters {
    /// The table row of `name`, if it is a parameter.
    pub fn spec(name: &str) -> Option<&'static ParameterSpec> {
        PARAMETERS.iter().find(|s| s.name == name)
    }

    /// Reads a parameter by name.
    pub fn get(&self, name: &str) -> Result<f64, PlantError> {
        Self::spec(name)
            .map(|s| (s.get)(self))
            .ok_or_else(|| PlantError::UnknownParameter(name.to_string()))
    }

    /// Writes a parameter by name, refusing unknown names and values
    /// outside the physical bound; on refusal nothing changes.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), PlantError> {
        let spec =
            Self::spec(name).ok_or_else(|| PlantError::UnknownParameter(name.to_string()))?;
        check(spec, value)?;
        (spec.set)(self, value);
        Ok(())
    }

    /// Checks every parameter against its bound, and the combinations
    /// that the bounds alone cannot see (a beam of zero length).
    pub fn validate(&self) -> Result<(), PlantError> {
        for spec in PARAMETERS {
            check(spec, (spec.get)(self))?;
        }
        if self.lm + self.lt <= 0.0 {
            return Err(PlantError::Unphysical(
                "lm + lt must be > 0: the support beam needs a length for its mass 12 Jby/(lm+lt)^2"
                    .into(),
            ));
        }
        Ok(())
    }
}

fn check(spec: &ParameterSpec, value: f64) -> Result<(), PlantError> {
    if spec.bound.admits(value) {
        Ok(())
    } else {
        Err(PlantError::InvalidParameter {
            name: spec.name,
            value,
            requirement: spec.bound.describe(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_names_are_unique_and_defaults_valid() {
        for (i, a) in PARAMETERS.iter().enumerate() {
            assert!(
                PARAMETERS[i + 1..].iter().all(|b| b.name != a.name),
                "{} twice",
                a.name
            );
            assert!(
                a.bound.admits(a.default),
                "default of {} out of bound",
                a.name
            );
        }
        Parameters::default().validate().unwrap();
    }

    #[test]
    fn accessors_address_their_own_field() {
        let mut p = Parameters::default();
        for (k, spec) in PARAMETERS.iter().enumerate() {
            (spec.set)(&mut p, 1000.0 + k as f64);
        }
        for (k, spec) in PARAMETERS.iter().enumerate() {
            assert_eq!((spec.get)(&p), 1000.0 + k as f64, "{}", spec.name);
        }
        assert_eq!(p.Ram, p.get("Ram").unwrap());
    }

    #[test]
    fn bad_values_are_refused_and_change_nothing() {
        let mut p = Parameters::default();
        for (name, v) in [
            ("mm", 0.0),
            ("Jmy", -1e-3),
            ("Ram", f64::NAN),
            ("K1", f64::INFINITY),
        ] {
            assert!(matches!(
                p.set(name, v),
                Err(PlantError::InvalidParameter { .. })
            ));
        }
        assert!(matches!(
            p.set("nonsense", 1.0),
            Err(PlantError::UnknownParameter(_))
        ));
        assert_eq!(p, Parameters::default());
        p.lm = 0.0;
        p.lt = 0.0;
        assert!(matches!(p.validate(), Err(PlantError::Unphysical(_))));
    }
}
