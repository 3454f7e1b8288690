//! Command-line flags made from a stage's option list, so a flag and the config
//! option it stands for have one definition (name, type, bounds, default, doc).
//!
//! Option `max_iterations` becomes `--max-iterations <VALUE>`; the value is checked
//! by [`OptionSpec::parse_text`] exactly like a config value (type, bounds, enum
//! values with a suggestion), arrays are written `1,2,3`, booleans `true`/`false`.

use clap::{Arg, ArgMatches, Command};
use cpmesh_pipeline::{OptionDefault, OptionSpec, OptionType, toml};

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
