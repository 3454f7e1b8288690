//! The console summary after a run: the summary metrics of every stage by name, and
//! every warning a stage recorded with `StageContext::warn`.

use cpmesh_pipeline::{
    ArtifactKind, OptionSpec, Pipeline, Registry, RunOptions, SlotSpec, Stage, StageContext,
    StageError,
};

/// Reports two summary metrics, one other metric and two warnings.
struct Noisy;
impl Stage for Noisy {
    fn name(&self) -> &'static str {
        "test.noisy"
    }
    fn summary(&self) -> &'static str {
        "Warns"
    }
    fn options(&self) -> &'static [OptionSpec] {
        &[]
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        &[]
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[SlotSpec::required("t", ArtifactKind::Tables, "nothing")];
        S
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        ctx.metric("material_use", 0.787);
        ctx.metric("sheets", 8);
        ctx.metric("rows", "not in the summary");
        ctx.warn("first warning");
        ctx.warn("second warning");
        ctx.output("t", ())
    }
}

#[test]
fn summary_shows_summary_metrics_and_every_warning() {
    let mut r = Registry::new();
    r.add(Box::new(Noisy));
    let src = "[[stage]]\nrun = \"test.noisy\"\nid = \"a\"\n[[stage]]\nrun = \"test.noisy\"\nid = \"b\"\n";
    let p = Pipeline::parse(src, "s.toml").unwrap().resolve(&r).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let report = p
        .run(&RunOptions {
            out_dir: Some(tmp.path().join("o")),
            quiet: true,
            ..Default::default()
        })
        .unwrap();
    let text = report.summary_text();
    assert_eq!(
        text,
        "summary:\n  a (test.noisy): sheets 8, usable area used 78.7 %\n  b (test.noisy): sheets 8, usable area used 78.7 %\n  \
         warning: a: first warning\n  warning: a: second warning\n  warning: b: first warning\n  warning: b: second warning\n"
    );
    // The warnings are in the manifest's metrics too, as a list.
    assert_eq!(
        report.metric("a", "warnings"),
        Some(&serde_json::json!(["first warning", "second warning"]))
    );
}
