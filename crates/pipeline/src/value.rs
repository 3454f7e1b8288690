//! An owned TOML value tree that keeps the byte span of every key and value.
//!
//! `toml::de::DeTable` borrows the source and orders table entries by key; resolve
//! needs owned data (the parsed pipeline outlives the parse call) and source order
//! (so diagnostics and defaults follow the file), hence this small mirror.

use std::ops::Range;

use toml::de::{DeArray, DeTable, DeValue};

/// Byte range into the pipeline source.
pub type Span = Range<usize>;

/// A TOML value with the span of its text.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct SValue {
    pub span: Span,
    pub val: Val,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Val {
    Str(String),
    Int(i64),
    Float(f64),
    Bool(bool),
    Datetime(String),
    Array(Vec<SValue>),
    Table(STable),
}

/// Table entries in source order, each key with its span.
#[derive(Clone, Debug, PartialEq, Default)]
pub(crate) struct STable {
    pub entries: Vec<(SKey, SValue)>,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct SKey {
    pub span: Span,
    pub name: String,
}

impl STable {
    pub fn get(&self, key: &str) -> Option<&SValue> {
        self.entries
            .iter()
            .find(|(k, _)| k.name == key)
            .map(|(_, v)| v)
    }
}

impl Val {
    /// The TOML type name, as the user would call it in a config file.
    pub fn type_name(&self) -> &'static str {
        match self {
            Val::Str(_) => "string",
            Val::Int(_) => "integer",
            Val::Float(_) => "float",
            Val::Bool(_) => "boolean",
            Val::Datetime(_) => "datetime",
            Val::Array(_) => "array",
            Val::Table(_) => "table",
        }
    }

    pub fn to_toml(&self) -> toml::Value {
        match self {
            Val::Str(s) => toml::Value::String(s.clone()),
            Val::Int(i) => toml::Value::Integer(*i),
            Val::Float(f) => toml::Value::Float(*f),
            Val::Bool(b) => toml::Value::Boolean(*b),
            Val::Datetime(d) => match d.parse() {
                Ok(dt) => toml::Value::Datetime(dt),
                Err(_) => toml::Value::String(d.clone()),
            },
            Val::Array(a) => toml::Value::Array(a.iter().map(|v| v.val.to_toml()).collect()),
            Val::Table(t) => {
                let mut m = toml::Table::new();
                for (k, v) in &t.entries {
                    m.insert(k.name.clone(), v.val.to_toml());
                }
                toml::Value::Table(m)
            }
        }
    }
}

/// Why a literal could not be converted (the parser accepted it, but it does not fit).
#[derive(Debug)]
pub(crate) struct ConvertError {
    pub span: Span,
    pub message: String,
}

pub(crate) fn convert_table(t: &DeTable<'_>, errors: &mut Vec<ConvertError>) -> STable {
    let mut entries: Vec<(SKey, SValue)> = t
        .iter()
        .map(|(k, v)| {
            (
                SKey {
                    span: k.span(),
                    name: k.get_ref().to_string(),
                },
                convert_value(v.get_ref(), v.span(), errors),
            )
        })
        .collect();
    // The map orders by key (or by insertion with toml's `preserve_order`, which some
    // other crate could switch on); source order is the same under both.
    entries.sort_by_key(|(k, _)| k.span.start);
    STable { entries }
}

fn convert_array(a: &DeArray<'_>, errors: &mut Vec<ConvertError>) -> Vec<SValue> {
    a.iter()
        .map(|v| convert_value(v.get_ref(), v.span(), errors))
        .collect()
}

pub(crate) fn convert_value(v: &DeValue<'_>, span: Span, errors: &mut Vec<ConvertError>) -> SValue {
    let val = match v {
        DeValue::String(s) => Val::Str(s.to_string()),
        DeValue::Integer(i) => {
            let digits = i.as_str();
            match i64::from_str_radix(digits, i.radix()) {
                Ok(n) => Val::Int(n),
                Err(_) => {
                    errors.push(ConvertError {
                        span: span.clone(),
                        message: "integer does not fit in 64 bits".into(),
                    });
                    Val::Int(0)
                }
            }
        }
        DeValue::Float(f) => match f.as_str().replace('_', "").parse::<f64>() {
            Ok(x) => Val::Float(x),
            Err(_) => {
                errors.push(ConvertError {
                    span: span.clone(),
                    message: format!("invalid float `{}`", f.as_str()),
                });
                Val::Float(0.0)
            }
        },
        DeValue::Boolean(b) => Val::Bool(*b),
        DeValue::Datetime(d) => Val::Datetime(d.to_string()),
        DeValue::Array(a) => Val::Array(convert_array(a, errors)),
        DeValue::Table(t) => Val::Table(convert_table(t, errors)),
    };
    SValue { span, val }
}

/// Parse one TOML value written as text (used for option defaults).
pub(crate) fn parse_value_text(text: &str) -> Result<Val, String> {
    let (v, errs) = DeValue::parse_recoverable(text);
    if let Some(e) = errs.first() {
        return Err(e.message().to_string());
    }
    let mut conv = Vec::new();
    let sv = convert_value(v.get_ref(), v.span(), &mut conv);
    match conv.first() {
        Some(e) => Err(e.message.clone()),
        None => Ok(sv.val),
    }
}
