//! What a stage declares: its slots, options and their types, the issues validation
//! finds. Plain data, imported by every other module and importing none.

use std::fmt;

/// What kind of artifact flows between stages. Resolve checks kinds of the wiring;
/// the Rust type behind an artifact is checked when a stage reads it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ArtifactKind {
    /// A triangle (or polygon) mesh before optimization.
    Mesh,
    /// A circle-packing mesh: positions, radii, incircles, contact points.
    CpMesh,
    /// Beam layouts with node axes.
    Beams,
    /// Planar panels.
    Panels,
    /// Curves (arc splines, circle patterns).
    Curves,
    /// Sphere packings.
    Spheres,
    /// Tables (node types, histograms, ...).
    Tables,
    /// Plots and figures.
    Figures,
    /// Laid-out cut sheets.
    Sheets,
    /// Flat fabrication parts with ids.
    Parts,
    /// A kind a plugin defines for itself; equal names are the same kind, so two
    /// plugins can agree on one without touching this crate. Use lowercase
    /// `snake_case` names (e.g. `Custom("quad_mesh")`).
    Custom(&'static str),
}

impl ArtifactKind {
    /// The kind's name as written in diagnostics, docs and the manifest.
    pub fn name(&self) -> &'static str {
        match self {
            ArtifactKind::Mesh => "mesh",
            ArtifactKind::CpMesh => "cp_mesh",
            ArtifactKind::Beams => "beams",
            ArtifactKind::Panels => "panels",
            ArtifactKind::Curves => "curves",
            ArtifactKind::Spheres => "spheres",
            ArtifactKind::Tables => "tables",
            ArtifactKind::Figures => "figures",
            ArtifactKind::Sheets => "sheets",
            ArtifactKind::Parts => "parts",
            ArtifactKind::Custom(s) => s,
        }
    }
}

impl fmt::Display for ArtifactKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The type of an option, as checked by resolve and printed by `cpmesh stages`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OptionType {
    Bool,
    /// A 64-bit integer.
    Int,
    /// A float; integer literals are accepted (`height = 2` means 2.0).
    Float,
    /// A length: a bare number in model units, or a string with a unit
    /// (`"3000 mm"`, `"1.5 m"`; the units of `cpmesh_units`). Resolve converts it to
    /// model units, so the stage reads an `f64` and bounds apply to the converted value.
    Length,
    String,
    /// A file path, relative to the config file's folder. With
    /// [`OptionSpec::input_file`] the file must exist at resolve time and is hashed
    /// into the manifest.
    Path,
    /// One of the listed strings.
    Enum(&'static [&'static str]),
    /// An array of floats (integer literals accepted).
    FloatArray,
    /// An array of lengths, each as in [`OptionType::Length`] (`["0.5 m", "700 mm"]`,
    /// or bare numbers in model units); the stage reads model units.
    LengthArray,
    IntArray,
    StringArray,
    /// Any TOML table, passed through unchecked (validate it in
    /// [`Stage::validate`](crate::Stage::validate)).
    Table,
}

impl fmt::Display for OptionType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OptionType::Bool => f.write_str("bool"),
            OptionType::Int => f.write_str("int"),
            OptionType::Float => f.write_str("float"),
            OptionType::Length => f.write_str("length"),
            OptionType::String => f.write_str("string"),
            OptionType::Path => f.write_str("path"),
            OptionType::Enum(values) => write!(f, "enum[{}]", values.join(", ")),
            OptionType::FloatArray => f.write_str("float-array"),
            OptionType::LengthArray => f.write_str("length-array"),
            OptionType::IntArray => f.write_str("int-array"),
            OptionType::StringArray => f.write_str("string-array"),
            OptionType::Table => f.write_str("table"),
        }
    }
}

/// What happens when an option is not written in the config.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OptionDefault {
    /// The config must set it.
    Required,
    /// Left out of the options table (deserialize it as `Option<T>`).
    Optional,
    /// This value, written as TOML text (`"1e-12"`, `"\"bp\""`, `"[0.0, 1.0]"`); checked
    /// against the type when the stage is registered.
    Value(&'static str),
}

/// One option of a stage: the single definition used for validation, defaults and docs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OptionSpec {
    pub name: &'static str,
    pub ty: OptionType,
    pub default: OptionDefault,
    /// One line of documentation.
    pub doc: &'static str,
    /// The option names an input file (type [`OptionType::Path`]) that must exist.
    pub input_file: bool,
    /// Inclusive bounds for `Int`, `Float`, `Length` (in model units) and the arrays.
    pub min: Option<f64>,
    pub max: Option<f64>,
}

impl OptionSpec {
    /// A required option of type `ty`; chain `.default(..)` or `.optional()`.
    pub const fn new(name: &'static str, ty: OptionType, doc: &'static str) -> Self {
        OptionSpec {
            name,
            ty,
            default: OptionDefault::Required,
            doc,
            input_file: false,
            min: None,
            max: None,
        }
    }
    pub const fn bool(name: &'static str, doc: &'static str) -> Self {
        Self::new(name, OptionType::Bool, doc)
    }
    pub const fn int(name: &'static str, doc: &'static str) -> Self {
        Self::new(name, OptionType::Int, doc)
    }
    pub const fn float(name: &'static str, doc: &'static str) -> Self {
        Self::new(name, OptionType::Float, doc)
    }
    /// A length ([`OptionType::Length`]): `2.5` (model units) or `"3000 mm"`.
    pub const fn length(name: &'static str, doc: &'static str) -> Self {
        Self::new(name, OptionType::Length, doc)
    }
    pub const fn string(name: &'static str, doc: &'static str) -> Self {
        Self::new(name, OptionType::String, doc)
    }
    pub const fn path(name: &'static str, doc: &'static str) -> Self {
        Self::new(name, OptionType::Path, doc)
    }
    /// A path to an input file that must exist; hashed into the manifest.
    pub const fn input_file(name: &'static str, doc: &'static str) -> Self {
        let mut s = Self::new(name, OptionType::Path, doc);
        s.input_file = true;
        s
    }
    pub const fn one_of(
        name: &'static str,
        values: &'static [&'static str],
        doc: &'static str,
    ) -> Self {
        Self::new(name, OptionType::Enum(values), doc)
    }
    pub const fn float_array(name: &'static str, doc: &'static str) -> Self {
        Self::new(name, OptionType::FloatArray, doc)
    }
    /// Default value as TOML text, e.g. `"1e-12"` or `"\"bp\""`.
    pub const fn default(mut self, toml: &'static str) -> Self {
        self.default = OptionDefault::Value(toml);
        self
    }
    /// The path (type [`OptionType::Path`]) names an input file that must exist at
    /// resolve time; it is hashed into the manifest.
    pub const fn must_exist(mut self) -> Self {
        self.input_file = true;
        self
    }
    /// Not required and no default: absent from the options table when not set.
    pub const fn optional(mut self) -> Self {
        self.default = OptionDefault::Optional;
        self
    }
    /// Inclusive lower bound (numbers and number arrays).
    pub const fn min(mut self, min: f64) -> Self {
        self.min = Some(min);
        self
    }
    /// Inclusive upper bound (numbers and number arrays).
    pub const fn max(mut self, max: f64) -> Self {
        self.max = Some(max);
        self
    }
}

/// An input or output slot of a stage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlotSpec {
    pub name: &'static str,
    pub kind: ArtifactKind,
    /// Inputs: the pipeline must wire it. Outputs: the stage must set it.
    pub required: bool,
    /// Inputs only: a list slot, wired to any number of outputs of its kind
    /// (`inputs = { parts = ["panels", "beams.plates"] }`); the stage reads them with
    /// [`StageContext::inputs`](crate::StageContext::inputs). Unnamed in the config, a
    /// required list takes the most recent earlier output of its kind, an optional
    /// list stays empty.
    pub many: bool,
    pub doc: &'static str,
}

impl SlotSpec {
    pub const fn required(name: &'static str, kind: ArtifactKind, doc: &'static str) -> Self {
        SlotSpec {
            name,
            kind,
            required: true,
            many: false,
            doc,
        }
    }
    pub const fn optional(name: &'static str, kind: ArtifactKind, doc: &'static str) -> Self {
        SlotSpec {
            name,
            kind,
            required: false,
            many: false,
            doc,
        }
    }
    /// Make an input a list slot (see [`SlotSpec::many`](SlotSpec#structfield.many)).
    pub const fn many(mut self) -> Self {
        self.many = true;
        self
    }
}

/// A problem with a stage's options found by [`Stage::validate`](crate::Stage::validate)
/// at resolve time.
#[derive(Clone, Debug, PartialEq)]
pub struct OptionIssue {
    /// The option it is about (its value is underlined); `None` points at the stage.
    pub option: Option<String>,
    pub message: String,
}

impl OptionIssue {
    pub fn new(option: impl Into<String>, message: impl Into<String>) -> Self {
        OptionIssue {
            option: Some(option.into()),
            message: message.into(),
        }
    }

    /// One issue per option among `names` set to a number ≤ 0 (weights, tolerances:
    /// an [`OptionSpec`]'s `min` is inclusive, so a stage checks "> 0" with this in
    /// [`Stage::validate`](crate::Stage::validate)).
    pub fn not_positive(options: &toml::Table, names: &[&str]) -> Vec<OptionIssue> {
        names
            .iter()
            .filter_map(|&name| {
                let v = number(options, name)?;
                (v <= 0.0).then(|| Self::new(name, format!("`{name}` must be > 0, got {v}")))
            })
            .collect()
    }

    /// An issue when option `name` is set to a number outside the open interval
    /// (`lo`, `hi`) (a factor that must shrink, say).
    pub fn outside_open_interval(
        options: &toml::Table,
        name: &str,
        lo: f64,
        hi: f64,
    ) -> Option<OptionIssue> {
        let v = number(options, name)?;
        (!(v > lo && v < hi))
            .then(|| Self::new(name, format!("`{name}` must lie in ({lo}, {hi}), got {v}")))
    }
}

/// The option's value as a number, if it is one.
fn number(options: &toml::Table, name: &str) -> Option<f64> {
    options
        .get(name)
        .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
}
