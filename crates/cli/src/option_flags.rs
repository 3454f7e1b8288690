//! Command-line flags made from a stage's option list, so a flag and the config
//! option it stands for have one definition (name, type, bounds, default, doc).
//!
//! Option `max_iterations` becomes `--max-iterations <VALUE>`; the value is checked
//! by [`OptionSpec::parse_text`] exactly like a config value (type, bounds, enum
//! values with a suggestion), arrays are written `1,2,3`, booleans `true`/`false`.

use clap::{Arg, ArgMatches, Command};
use cpmesh_pipeline::{OptionDefault, OptionSpec, OptionType, toml};

/// The caps on reading an input mesh ([`cpmesh_mesh::ReadLimits`]), as the flags of
/// the commands that read one; the defaults are the library's.
#[derive(clap::Args, Clone, Debug)]
pub struct InputLimits {
    /// Refuse input meshes of more bytes than this after decompression.
    #[arg(long, default_value_t = cpmesh_mesh::ReadLimits::DEFAULT_MAX_BYTES)]
    pub max_input_bytes: u64,
    /// Refuse input meshes with more vertices than this.
    #[arg(long, default_value_t = cpmesh_mesh::ReadLimits::DEFAULT_MAX_VERTICES)]
    pub max_input_vertices: u64,
    /// Refuse input meshes with more faces than this.
    #[arg(long, default_value_t = cpmesh_mesh::ReadLimits::DEFAULT_MAX_FACES)]
    pub max_input_faces: u64,
}

impl InputLimits {
    pub fn limits(&self) -> cpmesh_mesh::ReadLimits {
        cpmesh_mesh::ReadLimits {
            max_bytes: self.max_input_bytes,
            max_vertices: self.max_input_vertices,
            max_faces: self.max_input_faces,
        }
    }
}

/// A clap value parser for a number flag that is not generated from an option list:
/// a finite `f64` (NaN and infinities refused with the same words as an option's).
pub fn finite_number(text: &str) -> Result<f64, String> {
    let x: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("expected a number, found `{text}`"))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(format!(
            "value {x} is not a finite number; expected a finite number"
        ))
    }
}

/// `max_iterations` → `max-iterations`.
pub fn flag_name(option: &str) -> String {
    option.replace('_', "-")
}

/// Adds one flag per option (except those in `skip`). No clap defaults: only what
/// the user typed is in the matches, so callers can tell set from unset.
pub fn augment(mut cmd: Command, specs: &'static [OptionSpec], skip: &[&str]) -> Command {
    for spec in specs.iter().filter(|s| !skip.contains(&s.name)) {
        let default = match spec.default {
            OptionDefault::Value(t) => format!(" [default: {}]", t.trim_matches('"')),
            OptionDefault::Optional => String::new(),
            OptionDefault::Required => " [required]".into(),
        };
        let bounds = match (spec.min, spec.max) {
            (Some(a), Some(b)) => format!(" [in {a}..{b}]"),
            (Some(a), None) => format!(" [>= {a}]"),
            (None, Some(b)) => format!(" [<= {b}]"),
            (None, None) => String::new(),
        };
        let mut arg = Arg::new(spec.name)
            .long(flag_name(spec.name))
            .value_name(value_name(spec.ty))
            .help(format!("{}{bounds}{default}", spec.doc))
            .value_parser(move |text: &str| spec.parse_text(text));
        if matches!(spec.ty, OptionType::Bool) {
            // A bare switch means true (`--allow-inexact`); `--on-surface false` still works.
            arg = arg.num_args(0..=1).default_missing_value("true");
        }
        cmd = cmd.arg(arg);
    }
    cmd
}

fn value_name(ty: OptionType) -> String {
    match ty {
        OptionType::Bool => "true|false".into(),
        OptionType::Int => "INT".into(),
        OptionType::Float => "NUMBER".into(),
        OptionType::Length => "LENGTH".into(),
        OptionType::String => "TEXT".into(),
        OptionType::Path => "PATH".into(),
        OptionType::Enum(values) => values.join("|"),
        OptionType::FloatArray => "NUMBER,...".into(),
        OptionType::LengthArray => "LENGTH,...".into(),
        OptionType::IntArray => "INT,...".into(),
        OptionType::StringArray => "TEXT,...".into(),
        OptionType::Table => "TOML-TABLE".into(),
    }
}

/// The options the user set on the command line, as config values.
pub fn collect(m: &ArgMatches, specs: &'static [OptionSpec], skip: &[&str]) -> toml::Table {
    let mut set = toml::Table::new();
    for spec in specs.iter().filter(|s| !skip.contains(&s.name)) {
        if let Some(v) = m.get_one::<toml::Value>(spec.name) {
            set.insert(spec.name.to_string(), v.clone());
        }
    }
    set
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpmesh_pipeline::StageOptions;

    /// Every `cp.optimize` option becomes a flag whose value arrives as the config
    /// value would (floats widened, arrays split, enums checked).
    #[test]
    fn flags_carry_config_values() {
        let specs = cpmesh_cp::CpOptions::SPECS;
        let cmd = augment(Command::new("t"), specs, &["prescribed_radii"]);
        let m = cmd
            .try_get_matches_from([
                "t",
                "--weight-prox",
                "2",
                "--fixed-vertices",
                "3,5",
                "--corners",
                "slide",
                "--relax-boundary",
                "false",
            ])
            .unwrap();
        let set = collect(&m, specs, &["prescribed_radii"]);
        let expected: toml::Table = toml::from_str(
            "weight_prox = 2.0\nfixed_vertices = [3, 5]\ncorners = \"slide\"\nrelax_boundary = false",
        )
        .unwrap();
        assert_eq!(set, expected);
        let flags = augment(Command::new("t"), specs, &["prescribed_radii"])
            .get_arguments()
            .count();
        assert_eq!(flags, specs.len() - 1);
    }
}
