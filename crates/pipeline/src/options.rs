//! A stage's options as one Rust struct: the [`StageOptions`] derive.
//!
//! The struct is the single definition of the options: the derive turns its fields
//! into the [`OptionSpec`] list that resolve validates configs against, fills
//! defaults from, and `cpmesh stages` / STAGES.md print (and that CLI flags can be
//! generated from); serde deserializes the same struct in
//! [`StageContext::options`](crate::StageContext::options).
//!
//! ```
//! use cpmesh_pipeline::{OptionDefault, OptionEnum, OptionType, StageOptions};
//!
//! #[derive(Debug, PartialEq, serde::Deserialize, OptionEnum)]
//! #[serde(rename_all = "snake_case")]
//! enum Shape { Disk, Rectangle }
//!
//! #[derive(Debug, serde::Deserialize, StageOptions)]
//! #[serde(deny_unknown_fields)]
//! struct Opts {
//!     /// How many lines
//!     ///
//!     /// (Later paragraphs are for rustdoc only.)
//!     #[option(default = 3, min = 1)]
//!     count: u32,
//!     /// Domain of the patch
//!     #[option(default = "disk")]
//!     shape: Shape,
//!     /// Edge lengths to try, model units
//!     #[option(default = [1.0, 2.5], min = 0.0)]
//!     lengths: Vec<f64>,
//!     /// Label on every sheet (unset: none)
//!     label: Option<String>,
//! }
//!
//! let s = Opts::SPECS;
//! assert_eq!((s[0].name, s[0].ty, s[0].default), ("count", OptionType::Int, OptionDefault::Value("3")));
//! assert_eq!((s[0].doc, s[0].min), ("How many lines", Some(1.0)));
//! assert_eq!(s[1].ty, OptionType::Enum(&["disk", "rectangle"]));
//! assert_eq!(s[1].default, OptionDefault::Value("\"disk\""));
//! assert_eq!((s[2].ty, s[2].default), (OptionType::FloatArray, OptionDefault::Value("[1.0, 2.5]")));
//! assert_eq!(s[3].default, OptionDefault::Optional);
//!
//! let o = Opts::from_defaults().unwrap();
//! assert_eq!((o.count, o.shape, o.lengths, o.label), (3, Shape::Disk, vec![1.0, 2.5], None));
//! cpmesh_pipeline::check_stage_options::<Opts>().unwrap();
//! ```
//!
//! A stage then returns the list from [`Stage::options`](crate::Stage::options):
//! `fn options(&self) -> &'static [OptionSpec] { Opts::SPECS }`.
//!
//! What the derive reads (see also the `cpmesh-pipeline-derive` crate doc):
//! - the option name: the field name (or `#[serde(rename = "...")]`);
//! - the doc: the first paragraph of the field's doc comment (required);
//! - the type, from the Rust type: `bool`, integers (unsigned ones get `min = 0`),
//!   `f64`, `String`, `PathBuf`, `Vec`/arrays of numbers or strings, `toml::Table`,
//!   any other type is an enum whose values come from its [`OptionEnum`] derive
//!   (or `#[option(values = ["a", "b"])]`); `Option<T>` is an optional option;
//! - `#[option(default = <literal>, min = .., max = .., input_file)]`, and
//!   `default_toml = "<TOML>"`, `ty = "table"` for what Rust literals cannot say.

use serde::de::DeserializeOwned;

use crate::diag::{did_you_mean, list};
use crate::spec::{OptionDefault, OptionSpec, OptionType};
use crate::value::{Val, parse_value_text};

/// A struct whose fields are a stage's options; derive it with
/// `#[derive(serde::Deserialize, cpmesh_pipeline::StageOptions)]`.
pub trait StageOptions: DeserializeOwned {
    /// The options, in field order.
    const SPECS: &'static [OptionSpec];

    /// The struct as a config that sets nothing gets it: every default filled in.
    /// Fails when an option is required (it has no default).
    fn from_defaults() -> Result<Self, String> {
        let table = defaults_table(Self::SPECS)?;
        toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| e.message().to_string())
    }
}

/// A unit enum used as an option value; derive it with
/// `#[derive(serde::Deserialize, cpmesh_pipeline::OptionEnum)]` (the values follow
/// serde's `rename_all` / `rename`, so they are the strings serde accepts).
pub trait OptionEnum {
    const VALUES: &'static [&'static str];
}

/// Lengths outside a project (defaults tables, command-line flags) are read with
/// millimetres as the model unit.
const MM: cpmesh_units::Units = cpmesh_units::Units::Millimetres;

/// Every option with a default, as resolve fills it in (type-checked, integers
/// widened to floats where a float is expected). Required options are an error.
pub fn defaults_table(specs: &[OptionSpec]) -> Result<toml::Table, String> {
    let mut t = toml::Table::new();
    for s in specs {
        match s.default {
            OptionDefault::Value(text) => {
                let v = parse_value_text(text)
                    .and_then(|v| check_option_value(s, &v, MM))
                    .map_err(|e| format!("default of `{}`: {e}", s.name))?;
                t.insert(s.name.to_string(), v.to_toml());
            }
            OptionDefault::Optional => {}
            OptionDefault::Required => {
                return Err(format!("option `{}` is required (no default)", s.name));
            }
        }
    }
    Ok(t)
}

/// Checks that the spec list and the struct agree, for a plugin's tests: the
/// defaults (with a sample value for each required option) deserialize, and so does
/// every value of every enum option. Returns every disagreement found.
pub fn check_stage_options<T: StageOptions>() -> Result<(), String> {
    let mut base = toml::Table::new();
    let mut errors = Vec::new();
    for s in T::SPECS {
        let v = match s.default {
            OptionDefault::Value(text) => {
                match parse_value_text(text).and_then(|v| check_option_value(s, &v, MM)) {
                    Ok(v) => v.to_toml(),
                    Err(e) => {
                        errors.push(format!("default of `{}`: {e}", s.name));
                        continue;
                    }
                }
            }
            OptionDefault::Optional => continue,
            OptionDefault::Required => sample(s),
        };
        base.insert(s.name.to_string(), v);
    }
    let de = |t: &toml::Table| -> Result<T, String> {
        toml::Value::Table(t.clone())
            .try_into()
            .map_err(|e: toml::de::Error| e.message().to_string())
    };
    if let Err(e) = de(&base) {
        errors.push(format!("the defaults do not deserialize: {e}"));
    }
    for s in T::SPECS {
        if let OptionType::Enum(values) = s.ty {
            for v in values {
                let mut t = base.clone();
                t.insert(s.name.to_string(), toml::Value::String(v.to_string()));
                if let Err(e) = de(&t) {
                    errors.push(format!("`{} = \"{v}\"` does not deserialize: {e}", s.name));
                }
            }
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors.join("\n"))
    }
}

/// The specs with their docs blanked: what a config can write and gets (names, types,
/// defaults, bounds, input files), for tests comparing two definitions of one option
/// list while the docs evolve.
pub fn without_docs(specs: &[OptionSpec]) -> Vec<OptionSpec> {
    specs.iter().map(|s| OptionSpec { doc: "", ..*s }).collect()
}

/// A value of the option's type within its bounds (for required options in checks).
fn sample(s: &OptionSpec) -> toml::Value {
    let x = s.min.or(s.max).unwrap_or(0.0);
    match s.ty {
        OptionType::Bool => toml::Value::Boolean(false),
        OptionType::Int => toml::Value::Integer(x.ceil() as i64),
        OptionType::Float | OptionType::Length => toml::Value::Float(x),
        OptionType::String | OptionType::Path => toml::Value::String("sample".into()),
        OptionType::Enum(v) => toml::Value::String(v.first().copied().unwrap_or("").into()),
        OptionType::FloatArray
        | OptionType::LengthArray
        | OptionType::IntArray
        | OptionType::StringArray => toml::Value::Array(Vec::new()),
        OptionType::Table => toml::Value::Table(toml::Table::new()),
    }
}

impl OptionSpec {
    /// The value of this option written as a command-line argument (`1e-9`, `bp`,
    /// `1,2,3` for arrays, a TOML inline table for tables), checked against its type
    /// and bounds like a config value. Used to generate CLI flags from the same
    /// definition as the config option.
    pub fn parse_text(&self, text: &str) -> Result<toml::Value, String> {
        let quoted = |s: &str| toml::Value::String(s.to_string()).to_string();
        let toml_text = match self.ty {
            OptionType::String | OptionType::Path | OptionType::Enum(_) => quoted(text),
            OptionType::StringArray => {
                let items: Vec<String> = split_list(text).iter().map(|s| quoted(s)).collect();
                format!("[{}]", items.join(", "))
            }
            OptionType::FloatArray | OptionType::IntArray => {
                format!("[{}]", split_list(text).join(", "))
            }
            // Bare numbers stay numbers, lengths with a unit become strings.
            OptionType::LengthArray => {
                let items: Vec<String> = split_list(text)
                    .iter()
                    .map(|s| {
                        if s.parse::<f64>().is_ok() {
                            s.to_string()
                        } else {
                            quoted(s)
                        }
                    })
                    .collect();
                format!("[{}]", items.join(", "))
            }
            OptionType::Bool | OptionType::Int | OptionType::Float | OptionType::Table => {
                text.trim().to_string()
            }
            // A bare number, or a length with its unit as a string.
            OptionType::Length if text.trim().parse::<f64>().is_ok() => text.trim().to_string(),
            OptionType::Length => quoted(text.trim()),
        };
        let v: Val = parse_value_text(&toml_text)
            .map_err(|_| format!("expected {}, found `{text}`", self.ty))?;
        check_option_value(self, &v, MM).map(|v| v.to_toml())
    }
}

fn split_list(text: &str) -> Vec<&str> {
    if text.trim().is_empty() {
        return Vec::new();
    }
    text.split(',').map(str::trim).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cli_text_is_checked_like_a_config_value() {
        let f = OptionSpec::float("x", "x").min(0.0);
        assert_eq!(f.parse_text("2").unwrap(), toml::Value::Float(2.0));
        assert!(
            f.parse_text("-1")
                .unwrap_err()
                .contains("below the minimum")
        );
        assert!(f.parse_text("abc").unwrap_err().contains("expected float"));
        let e = OptionSpec::one_of("e", &["bp", "cp"], "e");
        assert_eq!(
            e.parse_text("cp").unwrap(),
            toml::Value::String("cp".into())
        );
        assert!(e.parse_text("bq").unwrap_err().contains("did you mean"));
        // A length array: bare numbers in model units (mm outside a project), units
        // converted; each element checked against the bounds.
        let l = OptionSpec::new("l", OptionType::LengthArray, "l").min(0.0);
        assert_eq!(
            l.parse_text("0.5 m, 700mm, 2").unwrap(),
            toml::Value::Array(vec![500.0.into(), 700.0.into(), 2.0.into()])
        );
        assert!(
            l.parse_text("1 m, -2 mm")
                .unwrap_err()
                .contains("element 1")
        );
        assert!(
            l.parse_text("1 furlong")
                .unwrap_err()
                .contains("unknown unit")
        );
        let in_metres = |text: &str| {
            let v = parse_value_text(text).unwrap();
            check_option_value(&l, &v, cpmesh_units::Units::Metres).map(|v| v.to_toml())
        };
        assert_eq!(
            in_metres("[\"500 mm\", 0.7]").unwrap(),
            toml::Value::Array(vec![0.5.into(), 0.7.into()])
        );
        assert!(
            in_metres("[true]")
                .unwrap_err()
                .contains("expected length-array")
        );
        let a = OptionSpec::new("a", OptionType::IntArray, "a");
        let v = a.parse_text("1, 2,3").unwrap();
        assert_eq!(v, toml::Value::Array(vec![1.into(), 2.into(), 3.into()]));
        assert_eq!(a.parse_text("").unwrap(), toml::Value::Array(Vec::new()));
    }
}

/// Check one value against an option's type; returns it normalized (integers
/// widened to floats where a float is expected, lengths converted to the model
/// unit `model`). The error says expected vs found.
pub(crate) fn check_option_value(
    spec: &OptionSpec,
    v: &Val,
    model: cpmesh_units::Units,
) -> Result<Val, String> {
    let found = |v: &Val| match v {
        Val::Str(s) => format!("string \"{s}\""),
        Val::Int(i) => format!("integer {i}"),
        Val::Float(x) => format!("float {x}"),
        Val::Bool(b) => format!("boolean {b}"),
        other => other.type_name().to_string(),
    };
    let mismatch = |v: &Val| Err(format!("expected {}, found {}", spec.ty, found(v)));
    let range = |x: f64| -> Result<(), String> {
        // NaN compares false with every bound and infinities are no model quantity: a
        // non-finite value is refused whatever the declared range, for every number
        // option, config and command line alike (both come through here).
        if !x.is_finite() {
            let declared = match (spec.min, spec.max) {
                (Some(a), Some(b)) => format!(" in [{a}, {b}]"),
                (Some(a), None) => format!(" >= {a}"),
                (None, Some(b)) => format!(" <= {b}"),
                (None, None) => String::new(),
            };
            return Err(format!(
                "value {x} is not a finite number; expected a finite number{declared}"
            ));
        }
        if let Some(m) = spec.min
            && x < m
        {
            return Err(format!("value {x} is below the minimum {m}"));
        }
        if let Some(m) = spec.max
            && x > m
        {
            return Err(format!("value {x} is above the maximum {m}"));
        }
        Ok(())
    };
    let number = |v: &Val, float: bool| -> Result<Val, String> {
        match (v, float) {
            (Val::Int(i), false) => range(*i as f64).map(|_| Val::Int(*i)),
            (Val::Int(i), true) => range(*i as f64).map(|_| Val::Float(*i as f64)),
            (Val::Float(x), true) => range(*x).map(|_| Val::Float(*x)),
            _ => Err(String::new()),
        }
    };
    let array = |v: &Val, f: &dyn Fn(&Val) -> Result<Val, String>| -> Result<Val, String> {
        let Val::Array(items) = v else {
            return mismatch(v);
        };
        let mut out = Vec::with_capacity(items.len());
        for (i, it) in items.iter().enumerate() {
            match f(&it.val) {
                Ok(x) => out.push(crate::value::SValue {
                    span: it.span.clone(),
                    val: x,
                }),
                Err(e) if e.is_empty() => {
                    return Err(format!(
                        "expected {}, found {} at element {i}",
                        spec.ty,
                        found(&it.val)
                    ));
                }
                Err(e) => return Err(format!("element {i}: {e}")),
            }
        }
        Ok(Val::Array(out))
    };
    let scalar = |r: Result<Val, String>| match r {
        Err(e) if e.is_empty() => mismatch(v),
        other => other,
    };
    let length = |v: &Val| -> Result<Val, String> {
        match v {
            Val::Str(text) => {
                let len: cpmesh_units::Length = text.parse().map_err(|e| format!("{e}"))?;
                let x = len.in_units(model);
                range(x).map(|_| Val::Float(x))
            }
            _ => number(v, true),
        }
    };
    match spec.ty {
        OptionType::Bool => match v {
            Val::Bool(_) => Ok(v.clone()),
            _ => mismatch(v),
        },
        OptionType::Int => scalar(number(v, false)),
        OptionType::Float => scalar(number(v, true)),
        OptionType::Length => scalar(length(v)),
        OptionType::LengthArray => array(v, &length),
        OptionType::String => match v {
            Val::Str(_) => Ok(v.clone()),
            _ => mismatch(v),
        },
        OptionType::Path => match v {
            Val::Str(s) if s.is_empty() => Err("expected a path, found an empty string".into()),
            Val::Str(_) => Ok(v.clone()),
            _ => mismatch(v),
        },
        OptionType::Enum(values) => match v {
            Val::Str(s) if values.contains(&s.as_str()) => Ok(v.clone()),
            Val::Str(s) => Err(format!(
                "expected one of {}, found \"{s}\"{}",
                list(values.iter().copied()),
                did_you_mean(s, values.iter().copied())
            )),
            _ => mismatch(v),
        },
        OptionType::FloatArray => array(v, &|x| number(x, true)),
        OptionType::IntArray => array(v, &|x| number(x, false)),
        OptionType::StringArray => array(v, &|x| match x {
            Val::Str(_) => Ok(x.clone()),
            _ => Err(String::new()),
        }),
        OptionType::Table => match v {
            Val::Table(_) => Ok(v.clone()),
            _ => mismatch(v),
        },
    }
}
