//! cpmesh-units: the one definition of the length units cpmesh knows.
//!
//! A project declares its model unit (`[project] units = "m"`); drawings are written in
//! an export unit (DXF `$INSUNITS`, PDF scale bars); lengths in configs may carry a
//! unit (`sheet_width = "3000 mm"`) and a bare number is in model units. Every place
//! that needs the list of unit names, a conversion factor or a DXF unit code uses
//! [`Units`] from here, so the list exists once.
//!
//! `unitless` has no physical size; for conversions it counts as a millimetre (a
//! unitless model is drawn at 1 unit = 1 mm), so a default written as `"3000 mm"`
//! still means 3000 model units there.
//!
//! ```
//! use cpmesh_units::{Length, Units};
//!
//! let w: Length = "3000 mm".parse()?;
//! assert_eq!(w.in_units(Units::Metres), 3.0);
//! // A bare number is in model units, whatever they are.
//! let bare: Length = "2.5".parse()?;
//! assert_eq!(bare.in_units(Units::Metres), 2.5);
//! assert_eq!(Units::from_name("ft"), Some(Units::Feet));
//! assert!("3 parsecs".parse::<Length>().is_err());
//! # Ok::<(), cpmesh_units::LengthError>(())
//! ```

use std::fmt;
use std::str::FromStr;

/// A length unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Units {
    #[default]
    Millimetres,
    Centimetres,
    Metres,
    Inches,
    Feet,
    /// No physical unit ($INSUNITS 0); converts as a millimetre.
    Unitless,
}

/// Every unit with its config name, in the order the docs list them.
pub const ALL: &[(Units, &str)] = &[
    (Units::Millimetres, "mm"),
    (Units::Centimetres, "cm"),
    (Units::Metres, "m"),
    (Units::Inches, "in"),
    (Units::Feet, "ft"),
    (Units::Unitless, "unitless"),
];

/// The config names of [`ALL`] (`mm`, `cm`, `m`, `in`, `ft`, `unitless`).
pub const NAMES: &[&str] = &["mm", "cm", "m", "in", "ft", "unitless"];

impl Units {
    /// The unit of a config name (`"mm"`, ..., `"unitless"`).
    pub fn from_name(name: &str) -> Option<Units> {
        ALL.iter().find(|(_, n)| *n == name).map(|(u, _)| *u)
    }

    /// The config name: `"mm"`, `"cm"`, `"m"`, `"in"`, `"ft"`, `"unitless"`.
    pub fn name(self) -> &'static str {
        ALL.iter()
            .find(|(u, _)| *u == self)
            .map_or("unitless", |(_, n)| n)
    }

    /// Short name for title blocks and column names: the config name, `units` for unitless.
    pub fn abbrev(self) -> &'static str {
        match self {
            Units::Unitless => "units",
            u => u.name(),
        }
    }

    /// Millimetres per unit (unitless counts as a millimetre).
    pub fn mm_per_unit(self) -> f64 {
        match self {
            Units::Millimetres | Units::Unitless => 1.0,
            Units::Centimetres => 10.0,
            Units::Metres => 1000.0,
            Units::Inches => 25.4,
            Units::Feet => 304.8,
        }
    }

    /// How many `to` make one `self` (`Metres.factor_to(Millimetres)` = 1000).
    pub fn factor_to(self, to: Units) -> f64 {
        if self == to {
            1.0
        } else {
            self.mm_per_unit() / to.mm_per_unit()
        }
    }

    /// DXF `$INSUNITS` code (mm 4, cm 5, m 6, in 1, ft 2, unitless 0).
    pub fn insunits(self) -> i32 {
        match self {
            Units::Millimetres => 4,
            Units::Centimetres => 5,
            Units::Metres => 6,
            Units::Inches => 1,
            Units::Feet => 2,
            Units::Unitless => 0,
        }
    }

    /// DXF `$MEASUREMENT`: 1 metric, 0 imperial.
    pub fn measurement(self) -> i32 {
        match self {
            Units::Inches | Units::Feet => 0,
            _ => 1,
        }
    }
}

impl fmt::Display for Units {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A length as written in a config: a number and, optionally, its unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Length {
    pub value: f64,
    /// `None`: a bare number, in model units.
    pub unit: Option<Units>,
}

/// Why a length text is not a length.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LengthError {
    #[error("`{0}` is not a length: expected a number with an optional unit, e.g. \"3000 mm\"")]
    Syntax(String),
    #[error(
        "unknown unit `{unit}` in `{text}`; a length takes one of {}",
        length_unit_names()
    )]
    UnknownUnit { text: String, unit: String },
    #[error("`{0}` is not a finite length")]
    NotFinite(String),
}

/// The units a length may be written in: every unit but `unitless`.
fn length_unit_names() -> String {
    NAMES
        .iter()
        .filter(|n| **n != "unitless")
        .copied()
        .collect::<Vec<_>>()
        .join(", ")
}

impl Length {
    /// A bare number (model units).
    pub fn model(value: f64) -> Self {
        Length { value, unit: None }
    }

    /// The length in `model` units (a bare number is already in them).
    pub fn in_units(self, model: Units) -> f64 {
        match self.unit {
            None => self.value,
            Some(u) => self.value * u.factor_to(model),
        }
    }
}

impl FromStr for Length {
    type Err = LengthError;

    /// `"3000 mm"`, `"3000mm"`, `"1.5 m"`, `"2.5"` (model units). The unit is one of
    /// [`NAMES`]; `unitless` is not written after a number.
    fn from_str(text: &str) -> Result<Self, LengthError> {
        let s = text.trim();
        let split = s
            .find(|c: char| c.is_ascii_alphabetic() && c != 'e' && c != 'E')
            .unwrap_or(s.len());
        let (num, unit) = (s[..split].trim(), s[split..].trim());
        let value: f64 = num
            .parse()
            .map_err(|_| LengthError::Syntax(text.to_owned()))?;
        if !value.is_finite() {
            return Err(LengthError::NotFinite(text.to_owned()));
        }
        if unit.is_empty() {
            return Ok(Length::model(value));
        }
        match Units::from_name(unit) {
            Some(u) if u != Units::Unitless => Ok(Length {
                value,
                unit: Some(u),
            }),
            _ => Err(LengthError::UnknownUnit {
                text: text.to_owned(),
                unit: unit.to_owned(),
            }),
        }
    }
}

impl fmt::Display for Length {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.unit {
            None => write!(f, "{}", self.value),
            Some(u) => write!(f, "{} {}", self.value, u.name()),
        }
    }
}

/// `x` rounded to `digits` significant digits, for console lines (`10866.2371` → 10870
/// at 4 digits); prints without trailing noise since it is the nearest float.
pub fn significant(x: f64, digits: usize) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{:.*e}", digits.saturating_sub(1), x)
        .parse()
        .unwrap_or(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits_round_for_display() {
        assert_eq!(significant(10866.2371, 4), 10870.0);
        assert_eq!(significant(0.000123456, 3), 0.000123);
        assert_eq!(significant(-2.5, 4), -2.5);
        assert_eq!(format!("{}", significant(0.1 + 0.2, 4)), "0.3");
        assert_eq!(significant(0.0, 4), 0.0);
    }

    #[test]
    fn names_and_units_agree() {
        assert_eq!(ALL.len(), NAMES.len());
        for (&(u, n), &m) in ALL.iter().zip(NAMES) {
            assert_eq!(n, m);
            assert_eq!(Units::from_name(n), Some(u));
            assert_eq!(u.name(), n);
        }
    }

    #[test]
    fn lengths_parse_and_convert() {
        let p = |s: &str| s.parse::<Length>();
        assert_eq!(p("3000 mm").unwrap().in_units(Units::Metres), 3.0);
        assert_eq!(p("3000mm").unwrap().in_units(Units::Millimetres), 3000.0);
        assert_eq!(p(" 1.5e3 mm ").unwrap().in_units(Units::Metres), 1.5);
        assert_eq!(p("12 in").unwrap().in_units(Units::Feet), 1.0);
        assert_eq!(p("-2").unwrap(), Length::model(-2.0));
        assert!(matches!(
            p("3 furlongs"),
            Err(LengthError::UnknownUnit { .. })
        ));
        assert!(matches!(
            p("3 unitless"),
            Err(LengthError::UnknownUnit { .. })
        ));
        assert!(matches!(p("mm"), Err(LengthError::Syntax(_))));
        assert!(matches!(p(""), Err(LengthError::Syntax(_))));
        assert!(matches!(
            p("inf mm"),
            Err(LengthError::Syntax(_) | LengthError::NotFinite(_))
        ));
    }
}
