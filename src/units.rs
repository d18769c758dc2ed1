//! Units: the one place where mm, kPa, mL and friends become SI and back.
//!
//! Inside the library every quantity is SI (s, m, N, Pa, m^3). Files, flags and reports
//! use s, mm, N, kPa and mL; the conversions live here.

/// mm -> m
pub const MM: f64 = 1e-3;
/// kPa -> Pa
pub const KPA: f64 = 1e3;
/// mL -> m^3
pub const ML: f64 = 1e-6;
/// ms -> s
pub const MS: f64 = 1e-3;
/// N*s/mm -> N*s/m
pub const NS_PER_MM: f64 = 1e3;

/// A physical dimension a channel can have.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dimension {
    /// seconds
    Time,
    /// metres
    Length,
    /// newtons
    Force,
    /// pascals
    Pressure,
    /// no unit (valve command, counts)
    None,
}

/// The factor that turns a value in `unit` into SI for `dim`, or None if the unit is unknown.
///
/// Accepts the spellings tensile testers write: `s`, `sec`, `ms`, `min`; `mm`, `m`, `in`, `cm`, `µm`;
/// `N`, `kN`, `lbf`; `kPa`, `Pa`, `MPa`, `bar`, `mbar`, `psi`. Matching ignores case and
/// surrounding brackets.
pub fn to_si(dim: Dimension, unit: &str) -> Option<f64> {
    let u = unit
        .trim()
        .trim_matches(|c| matches!(c, '(' | ')' | '[' | ']'))
        .trim();
    let l = u.to_lowercase();
    match dim {
        Dimension::Time => match l.as_str() {
            "s" | "sec" | "secs" | "second" | "seconds" | "" => Some(1.0),
            "ms" | "msec" => Some(1e-3),
            "min" => Some(60.0),
            "h" | "hr" => Some(3600.0),
            _ => None,
        },
        Dimension::Length => match l.as_str() {
            "mm" | "" => Some(1e-3),
            "m" => Some(1.0),
            "cm" => Some(1e-2),
            "µm" | "um" | "μm" => Some(1e-6),
            "in" | "inch" | "inches" => Some(0.0254),
            _ => None,
        },
        Dimension::Force => match l.as_str() {
            "n" | "newtons" | "newton" | "" => Some(1.0),
            "kn" => Some(1e3),
            "mn" if u == "mN" => Some(1e-3),
            "lbf" | "lb" => Some(4.448_221_615_260_5),
            "kgf" => Some(9.806_65),
            _ => None,
        },
        Dimension::Pressure => match l.as_str() {
            "kpa" | "" => Some(1e3),
            "pa" => Some(1.0),
            "mpa" => Some(1e6),
            "bar" => Some(1e5),
            "mbar" => Some(1e2),
            "psi" => Some(6_894.757_293_168),
            _ => None,
        },
        Dimension::None => Some(1.0),
    }
}

/// The unit that files and reports use for `dim` (the inverse of SI is `1 / factor`).
pub fn display_unit(dim: Dimension) -> (&'static str, f64) {
    match dim {
        Dimension::Time => ("s", 1.0),
        Dimension::Length => ("mm", 1e-3),
        Dimension::Force => ("N", 1.0),
        Dimension::Pressure => ("kPa", 1e3),
        Dimension::None => ("", 1.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn known_units_convert() {
        assert_eq!(to_si(Dimension::Force, "(kN)"), Some(1e3));
        assert_eq!(to_si(Dimension::Time, "(sec)"), Some(1.0));
        assert_eq!(to_si(Dimension::Length, "[mm]"), Some(1e-3));
        assert_eq!(to_si(Dimension::Pressure, "bar"), Some(1e5));
        assert_eq!(to_si(Dimension::Pressure, "furlong"), None);
    }
}
