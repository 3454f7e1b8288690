//! Dummy stages shared by the integration tests.
#![allow(dead_code)]

use cpmesh_pipeline::{
    ArtifactKind, OptionIssue, OptionSpec, Registry, SlotSpec, Stage, StageContext, StageError,
};
use serde::Deserialize;

/// Stand-in for a mesh: a list of numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct Numbers(pub Vec<f64>);

/// Produces `count` numbers `scale * i`.
pub struct Source;
impl Stage for Source {
    fn name(&self) -> &'static str {
        "test.source"
    }
    fn summary(&self) -> &'static str {
        "Make a list of numbers"
    }
    fn options(&self) -> &'static [OptionSpec] {
        const O: &[OptionSpec] = &[
            OptionSpec::int("count", "How many numbers")
                .default("3")
                .min(1.0),
            OptionSpec::float("scale", "Multiplier").default("1.0"),
            OptionSpec::string("label", "Label written to the file").optional(),
        ];
        O
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        &[]
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[SlotSpec::required(
            "mesh",
            ArtifactKind::Mesh,
            "the numbers",
        )];
        S
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Opts {
            count: u32,
            scale: f64,
            label: Option<String>,
        }
        let o: Opts = ctx.options()?;
        let v: Vec<f64> = (0..o.count).map(|i| o.scale * f64::from(i)).collect();
        let file = format!("{}.txt", ctx.id());
        ctx.write_file(&file, |w| {
            writeln!(w, "# {}", o.label.as_deref().unwrap_or("numbers"))?;
            for x in &v {
                writeln!(w, "{x}")?;
            }
            Ok(())
        })?;
        ctx.metric("count", v.len());
        ctx.output("mesh", Numbers(v))
    }
}

/// Reads numbers from an input file, one per line.
pub struct Load;
impl Stage for Load {
    fn name(&self) -> &'static str {
        "test.load"
    }
    fn summary(&self) -> &'static str {
        "Read numbers from a file"
    }
    fn options(&self) -> &'static [OptionSpec] {
        const O: &[OptionSpec] = &[OptionSpec::input_file(
            "file",
            "Text file, one number per line",
        )];
        O
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        &[]
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[SlotSpec::required(
            "mesh",
            ArtifactKind::Mesh,
            "the numbers",
        )];
        S
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Opts {
            file: std::path::PathBuf,
        }
        let o: Opts = ctx.options()?;
        let text = std::fs::read_to_string(&o.file).map_err(StageError::other)?;
        let v = text
            .lines()
            .map(|l| l.trim().parse::<f64>().map_err(StageError::other))
            .collect::<Result<Vec<_>, _>>()?;
        ctx.output("mesh", Numbers(v))
    }
}

/// Multiplies by `factor`; the "CP optimizer" of these tests.
pub struct Double;
impl Stage for Double {
    fn name(&self) -> &'static str {
        "test.double"
    }
    fn summary(&self) -> &'static str {
        "Multiply every number"
    }
    fn options(&self) -> &'static [OptionSpec] {
        const O: &[OptionSpec] = &[
            OptionSpec::float("factor", "Multiplier").default("2.0"),
            OptionSpec::one_of("mode", &["fast", "exact"], "Algorithm").default("\"exact\""),
            OptionSpec::float("tolerance", "Stop threshold")
                .default("1e-12")
                .min(0.0),
            OptionSpec::float_array("weights", "Per-term weights").default("[1.0, 0.5]"),
        ];
        O
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[SlotSpec::required(
            "mesh",
            ArtifactKind::Mesh,
            "numbers to scale",
        )];
        S
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[SlotSpec::required(
            "cp",
            ArtifactKind::CpMesh,
            "scaled numbers",
        )];
        S
    }
    fn validate(&self, options: &toml::Table) -> Vec<OptionIssue> {
        if options.get("factor").and_then(|v| v.as_float()) == Some(0.0) {
            vec![OptionIssue::new("factor", "must not be zero")]
        } else {
            Vec::new()
        }
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Opts {
            factor: f64,
            mode: String,
            tolerance: f64,
            weights: Vec<f64>,
        }
        let o: Opts = ctx.options()?;
        let input = ctx.input::<Numbers>("mesh")?;
        let v: Vec<f64> = input.0.iter().map(|x| x * o.factor).collect();
        let total = v.len() as u64;
        for i in 0..total {
            ctx.progress(i + 1, total, "numbers");
        }
        let units = ctx.units().to_string();
        ctx.write_file("double.csv", |w| {
            writeln!(w, "i,value_{units}")?;
            for (i, x) in v.iter().enumerate() {
                writeln!(w, "{i},{x}")?;
            }
            Ok(())
        })?;
        ctx.metric("sum", v.iter().sum::<f64>());
        ctx.metric("mode", &o.mode);
        ctx.metric("tolerance", o.tolerance);
        ctx.metric("weights", &o.weights);
        ctx.metric("units", ctx.units().to_string());
        ctx.output("cp", Numbers(v))
    }
}

/// Consumes a CP mesh, makes beams.
pub struct Beams;
impl Stage for Beams {
    fn name(&self) -> &'static str {
        "test.beams"
    }
    fn summary(&self) -> &'static str {
        "Beams from a CP mesh"
    }
    fn options(&self) -> &'static [OptionSpec] {
        &[]
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[
            SlotSpec::required("cp", ArtifactKind::CpMesh, "the CP mesh"),
            SlotSpec::optional("extra", ArtifactKind::Mesh, "unused mesh"),
        ];
        S
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[SlotSpec::required(
            "beams",
            ArtifactKind::Beams,
            "beam list",
        )];
        S
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let cp = ctx.input::<Numbers>("cp")?;
        let n = cp.0.len();
        ctx.write_documented(
            "sub/beams.csv",
            "## beams.csv\n\nthe beam count\n\n| column | meaning |\n| --- | --- |\n| `n` | beams |\n".into(),
            |w| write!(w, "n\n{n}\n"),
        )?;
        ctx.output("beams", cp.0.len())
    }
}

/// Writes one whole file, then fails half-way through a second.
pub struct Fail;
impl Stage for Fail {
    fn name(&self) -> &'static str {
        "test.fail"
    }
    fn summary(&self) -> &'static str {
        "Always fails"
    }
    fn options(&self) -> &'static [OptionSpec] {
        const O: &[OptionSpec] =
            &[OptionSpec::bool("panic", "Panic instead of returning an error").default("false")];
        O
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        &[]
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        &[]
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        ctx.write_bytes("complete_of_failed.txt", b"whole\n")?;
        let panic = ctx.option("panic").and_then(|v| v.as_bool()) == Some(true);
        ctx.write_file("partial.txt", |w| {
            w.write_all(&[b'x'; 100_000])?;
            if panic {
                panic!("boom in the middle of a file");
            }
            Err(std::io::Error::other("disk on fire"))
        })
    }
}

/// Needs a required option and reads its input as the wrong Rust type.
pub struct Picky;
impl Stage for Picky {
    fn name(&self) -> &'static str {
        "test.picky"
    }
    fn summary(&self) -> &'static str {
        "Requires `height`; reads its mesh as a String"
    }
    fn options(&self) -> &'static [OptionSpec] {
        const O: &[OptionSpec] = &[OptionSpec::float("height", "Plate height")];
        O
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[SlotSpec::required("mesh", ArtifactKind::Mesh, "any mesh")];
        S
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        &[]
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        ctx.input::<String>("mesh").map(|_| ())
    }
}

/// Declares an output it never sets.
pub struct Lazy;
impl Stage for Lazy {
    fn name(&self) -> &'static str {
        "test.lazy"
    }
    fn summary(&self) -> &'static str {
        "Forgets its output"
    }
    fn options(&self) -> &'static [OptionSpec] {
        &[]
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        &[]
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[SlotSpec::required(
            "sheets",
            ArtifactKind::Sheets,
            "never set",
        )];
        S
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        ctx.write_bytes("lazy.txt", b"lazy\n")
    }
}

/// Joins any number of number lists (a list input).
pub struct Concat;
impl Stage for Concat {
    fn name(&self) -> &'static str {
        "test.concat"
    }
    fn summary(&self) -> &'static str {
        "Join number lists"
    }
    fn options(&self) -> &'static [OptionSpec] {
        &[]
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[
            SlotSpec::required("lists", ArtifactKind::Mesh, "lists to join").many(),
            SlotSpec::optional("extra", ArtifactKind::Mesh, "one more list").many(),
        ];
        S
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[SlotSpec::required(
            "joined",
            ArtifactKind::Tables,
            "all numbers",
        )];
        S
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let mut all = Vec::new();
        for slot in ["lists", "extra"] {
            for l in ctx.inputs::<Numbers>(slot)? {
                all.extend_from_slice(&l.0);
            }
        }
        ctx.metric("joined", &all);
        ctx.output("joined", Numbers(all))
    }
}

pub fn register(r: &mut Registry) {
    r.add(Box::new(Source));
    r.add(Box::new(Load));
    r.add(Box::new(Double));
    r.add(Box::new(Beams));
    r.add(Box::new(Fail));
    r.add(Box::new(Picky));
    r.add(Box::new(Lazy));
}

pub fn registry() -> Registry {
    let mut r = Registry::new();
    register(&mut r);
    r
}

/// [`registry`] plus the list-input stage [`Concat`].
pub fn registry_with_lists() -> Registry {
    let mut r = registry();
    r.add(Box::new(Concat));
    r
}

pub fn quiet() -> cpmesh_pipeline::RunOptions {
    cpmesh_pipeline::RunOptions {
        quiet: true,
        program_version: "9.9.9-test".into(),
        ..Default::default()
    }
}

/// Every file under `dir`, relative path -> bytes, sorted.
pub fn snapshot(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    fn walk(base: &std::path::Path, dir: &std::path::Path, out: &mut Vec<(String, Vec<u8>)>) {
        let Ok(rd) = std::fs::read_dir(dir) else {
            return;
        };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                let rel = p
                    .strip_prefix(base)
                    .unwrap()
                    .to_string_lossy()
                    .replace('\\', "/");
                out.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}
