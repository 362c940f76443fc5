//! The units of the variable table as FMI 2.0 `UnitDefinitions` (section
//! 2.2.2): each unit string is decomposed into exponents of the SI base
//! units (and rad), so every unit used is defined, exactly.

use thiserror::Error;

/// Exponents of kg, m, s, A, K, mol, cd, rad (the order of `BaseUnit`'s
/// attributes in the XSD).
pub type Exponents = [i32; 8];

/// The attribute names of `BaseUnit`, in XSD order (factor and offset
/// follow; they are 1 and 0 here, all units being coherent SI).
pub const BASE_NAMES: [&str; 8] = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];

/// A unit string this module cannot decompose.
#[derive(Error, Debug, Clone, PartialEq, Eq)]
#[error("unit '{unit}': unknown symbol '{symbol}'")]
pub struct UnknownUnit {
    /// The unit string.
    pub unit: String,
    /// The symbol not understood.
    pub symbol: String,
}

fn symbol(s: &str) -> Option<Exponents> {
    //         kg m   s  A  K mol cd rad
    Some(match s {
        "kg" => [1, 0, 0, 0, 0, 0, 0, 0],
        "m" => [0, 1, 0, 0, 0, 0, 0, 0],
        "s" => [0, 0, 1, 0, 0, 0, 0, 0],
        "A" => [0, 0, 0, 1, 0, 0, 0, 0],
        "rad" => [0, 0, 0, 0, 0, 0, 0, 1],
        "N" => [1, 1, -2, 0, 0, 0, 0, 0],
        "J" => [1, 2, -2, 0, 0, 0, 0, 0],
        "W" => [1, 2, -3, 0, 0, 0, 0, 0],
        "V" => [1, 2, -3, -1, 0, 0, 0, 0],
        "Ohm" => [1, 2, -3, -2, 0, 0, 0, 0],
        "H" => [1, 2, -2, -2, 0, 0, 0, 0],
        "1" => [0; 8],
        _ => return None,
    })
}

/// Decomposes a unit written as `a.b2/c.d3` (symbols joined by `.`, an
/// optional integer power after each, one optional `/`) into exponents.
pub fn exponents(unit: &str) -> Result<Exponents, UnknownUnit> {
    let unknown = |s: &str| UnknownUnit {
        unit: unit.to_string(),
        symbol: s.to_string(),
    };
    let mut total = [0; 8];
    let (numerator, denominator) = match unit.split_once('/') {
        Some((n, d)) => (n, Some(d)),
        None => (unit, None),
    };
    for (part, sign) in [(Some(numerator), 1), (denominator, -1)] {
        let Some(part) = part else { continue };
        for factor in part.split('.') {
            let split = factor
                .find(|c: char| c.is_ascii_digit() || c == '-')
                .filter(|&i| i > 0)
                .unwrap_or(factor.len());
            let (name, power) = factor.split_at(split);
            let power: i32 = if power.is_empty() {
                1
            } else {
                power.parse().map_err(|_| unknown(factor))?
            };
            let e = symbol(name).ok_or_else(|| unknown(name))?;
            for (t, x) in total.iter_mut().zip(e) {
                *t += sign * power * x;
            }
        }
    }
    Ok(total)
}

/// The attributes of a unit's `BaseUnit` element (FMI 2.0 and SSP 1.0
/// alike): each nonzero exponent by its base unit's name.
pub fn base_unit(unit: &str) -> Result<Vec<(&'static str, String)>, UnknownUnit> {
    Ok(BASE_NAMES
        .iter()
        .zip(exponents(unit)?)
        .filter(|(_, p)| *p != 0)
        .map(|(n, p)| (*n, p.to_string()))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decomposes_the_units_of_the_table() {
        assert_eq!(exponents("N.m.s2/rad2").unwrap(), [1, 2, 0, 0, 0, 0, 0, -2]);
        assert_eq!(exponents("1/V2").unwrap(), [-2, -4, 6, 2, 0, 0, 0, 0]);
        assert_eq!(exponents("kg.m2").unwrap(), [1, 2, 0, 0, 0, 0, 0, 0]);
        assert_eq!(exponents("N.m/A").unwrap(), exponents("V.s").unwrap());
        assert_eq!(exponents("1").unwrap(), [0; 8]);
        assert!(exponents("furlong").is_err());
    }
}
