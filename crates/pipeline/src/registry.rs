//! The stage registry: every stage the CLI knows, and the `cpmesh stages` text.

use std::collections::HashSet;
use std::fmt::Write as _;
use std::sync::Arc;

use crate::context::Stage;
use crate::options::check_option_value;
use crate::spec::{OptionDefault, OptionSpec, OptionType, SlotSpec};
use crate::value::parse_value_text;

/// A stage definition that cannot be registered (a programming error in a plugin).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RegistryError {
    #[error("stage `{0}` is registered twice")]
    Duplicate(String),
    #[error("stage name `{0}` is not lowercase `[a-z0-9_.-]+` with no empty segment")]
    BadName(String),
    #[error("stage `{stage}`: {message}")]
    BadDefinition { stage: String, message: String },
}

/// All registered stages, in registration order.
#[derive(Default)]
pub struct Registry {
    stages: Vec<Arc<dyn Stage>>,
}

impl std::fmt::Debug for Registry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.names()).finish()
    }
}

impl Registry {
    pub fn new() -> Self {
        Self::default()
    }

    /// Register a stage.
    ///
    /// # Panics
    /// If the definition is invalid (see [`Registry::try_add`]); stage definitions are
    /// static program text, so this is a bug in the plugin, caught by any test that
    /// builds the registry.
    pub fn add(&mut self, stage: Box<dyn Stage>) {
        if let Err(e) = self.try_add(stage) {
            panic!("invalid stage definition: {e}");
        }
    }

    /// Register a stage, checking its definition: a unique well-formed name, unique
    /// option and slot names, defaults that parse and fit their type, `input_file`
    /// only on path options.
    pub fn try_add(&mut self, stage: Box<dyn Stage>) -> Result<(), RegistryError> {
        let name = stage.name();
        let name_ok = !name.is_empty()
            && name.split('.').all(|seg| {
                !seg.is_empty()
                    && seg.chars().all(|c| {
                        c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_' || c == '-'
                    })
            });
        if !name_ok {
            return Err(RegistryError::BadName(name.to_string()));
        }
        if self.get(name).is_some() {
            return Err(RegistryError::Duplicate(name.to_string()));
        }
        let bad = |message: String| RegistryError::BadDefinition {
            stage: name.to_string(),
            message,
        };
        let mut seen = HashSet::new();
        for o in stage.options() {
            if !seen.insert(o.name) {
                return Err(bad(format!("option `{}` is declared twice", o.name)));
            }
            if o.input_file && o.ty != OptionType::Path {
                return Err(bad(format!(
                    "option `{}` is an input file but not a path",
                    o.name
                )));
            }
            if let OptionDefault::Value(text) = o.default {
                let v = parse_value_text(text).map_err(|e| {
                    bad(format!("default of `{}` is not TOML ({e}): {text}", o.name))
                })?;
                check_option_value(o, &v, cpmesh_units::Units::Millimetres)
                    .map_err(|e| bad(format!("default of `{}`: {e}", o.name)))?;
            }
        }
        for (what, slots) in [("input", stage.inputs()), ("output", stage.outputs())] {
            let mut seen = HashSet::new();
            for s in slots {
                if !seen.insert(s.name) {
                    return Err(bad(format!("{what} `{}` is declared twice", s.name)));
                }
                if what == "output" && s.many {
                    return Err(bad(format!("output `{}` cannot be a list", s.name)));
                }
                if s.name.is_empty() || s.name.contains('.') {
                    return Err(bad(format!(
                        "{what} name `{}` must be non-empty without dots",
                        s.name
                    )));
                }
            }
        }
        self.stages.push(Arc::from(stage));
        Ok(())
    }

    pub fn get(&self, name: &str) -> Option<&dyn Stage> {
        self.get_arc(name).map(|s| &**s)
    }

    pub(crate) fn get_arc(&self, name: &str) -> Option<&Arc<dyn Stage>> {
        self.stages.iter().find(|s| s.name() == name)
    }

    /// Registered names, in registration order.
    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.stages.iter().map(|s| s.name())
    }

    pub fn len(&self) -> usize {
        self.stages.len()
    }

    pub fn is_empty(&self) -> bool {
        self.stages.is_empty()
    }

    /// Plain-text reference of every stage (the `cpmesh stages` output).
    pub fn describe(&self) -> String {
        let mut out = String::new();
        for (i, s) in self.stages.iter().enumerate() {
            if i > 0 {
                out.push('\n');
            }
            let _ = writeln!(out, "{}  {}", s.name(), s.summary());
            describe_slots(&mut out, "inputs", s.inputs(), true);
            describe_slots(&mut out, "outputs", s.outputs(), false);
            if s.options().is_empty() {
                out.push_str("  options: (none)\n");
            } else {
                out.push_str("  options:\n");
                let w_name = s.options().iter().map(|o| o.name.len()).max().unwrap_or(0);
                let types: Vec<String> = s.options().iter().map(type_text).collect();
                let w_ty = types.iter().map(|t| t.len()).max().unwrap_or(0);
                let defaults: Vec<String> = s.options().iter().map(default_text).collect();
                let w_def = defaults
                    .iter()
                    .map(|t| t.chars().count())
                    .max()
                    .unwrap_or(0);
                for ((o, ty), def) in s.options().iter().zip(&types).zip(&defaults) {
                    let _ = writeln!(
                        out,
                        "    {:w_name$}  {:w_ty$}  {def:w_def$}  {}",
                        o.name, ty, o.doc
                    );
                }
            }
        }
        out
    }

    /// Markdown reference of every stage, for the docs.
    pub fn describe_markdown(&self) -> String {
        let mut out = String::from("# Pipeline stages\n");
        for s in &self.stages {
            let _ = write!(out, "\n## `{}`\n\n{}\n\n", s.name(), s.summary());
            for (title, slots) in [("Inputs", s.inputs()), ("Outputs", s.outputs())] {
                if slots.is_empty() {
                    continue;
                }
                let _ = writeln!(out, "{title}:\n");
                for sl in slots {
                    let req = if sl.required { "" } else { ", optional" };
                    let list = if sl.many { " list" } else { "" };
                    let _ = writeln!(out, "- `{}` ({}{list}{req}): {}", sl.name, sl.kind, sl.doc);
                }
                out.push('\n');
            }
            if !s.options().is_empty() {
                out.push_str("| option | type | default | description |\n|---|---|---|---|\n");
                for o in s.options() {
                    let _ = writeln!(
                        out,
                        "| `{}` | {} | {} | {} |",
                        o.name,
                        type_text(o).replace('|', "\\|"),
                        match o.default {
                            OptionDefault::Value(t) => format!("`{t}`"),
                            OptionDefault::Required => "required".into(),
                            OptionDefault::Optional => "unset".into(),
                        },
                        o.doc.replace('|', "\\|")
                    );
                }
            }
        }
        out
    }
}

fn describe_slots(out: &mut String, title: &str, slots: &[SlotSpec], inputs: bool) {
    if slots.is_empty() {
        let _ = writeln!(out, "  {title}: (none)");
        return;
    }
    let parts: Vec<String> = slots
        .iter()
        .map(|s| {
            let opt = if s.required {
                ""
            } else if inputs {
                ", optional"
            } else {
                ", may be absent"
            };
            let list = if s.many { " list" } else { "" };
            format!("{} ({}{list}{opt})", s.name, s.kind)
        })
        .collect();
    let _ = writeln!(out, "  {title}: {}", parts.join(", "));
}

fn type_text(o: &OptionSpec) -> String {
    let mut t = o.ty.to_string();
    if o.input_file {
        t.push_str(" (input file)");
    }
    match (o.min, o.max) {
        (Some(a), Some(b)) => t.push_str(&format!(" in [{a}, {b}]")),
        (Some(a), None) => t.push_str(&format!(" >= {a}")),
        (None, Some(b)) => t.push_str(&format!(" <= {b}")),
        (None, None) => {}
    }
    t
}

fn default_text(o: &OptionSpec) -> String {
    match o.default {
        OptionDefault::Value(t) => format!("= {t}"),
        OptionDefault::Required => "(required)".into(),
        OptionDefault::Optional => "(optional)".into(),
    }
}
