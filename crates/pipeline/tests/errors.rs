//! Bad configs: every kind of mistake is reported with its line and column, all
//! of them before anything runs, and nothing is written.

mod common;

use std::path::Path;

use common::registry;
use cpmesh_pipeline::{Diagnostic, Pipeline};

/// Parse and resolve `src` as `<dir>/bad.toml`; return the diagnostics of the
/// first failing phase. Asserts the pipeline's output folder was not created.
fn diagnose(src: &str) -> Vec<Diagnostic> {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("present.obj"), "v 0 0 0\n").unwrap();
    let file = tmp.path().join("bad.toml");
    std::fs::write(&file, src).unwrap();
    let result = Pipeline::parse_file(&file).and_then(|p| p.resolve(&registry()));
    let diags = match result {
        Ok(_) => panic!("expected errors for:\n{src}"),
        Err(d) => d,
    };
    let rendered = diags.to_string();
    for d in diags.items() {
        // Every diagnostic renders compiler-style with its location first.
        let head = if d.line == 0 {
            format!("{}: error: {}", file.display(), d.message)
        } else {
            format!(
                "{}:{}:{}: error: {}",
                file.display(),
                d.line,
                d.column,
                d.message
            )
        };
        assert!(rendered.contains(&head), "{rendered}\nmissing: {head}");
    }
    assert!(
        !tmp.path().join("out").exists(),
        "output folder must not be created"
    );
    assert_eq!(
        std::fs::read_dir(tmp.path()).unwrap().count(),
        2,
        "no new files"
    );
    diags.into_iter().collect()
}

fn one(src: &str) -> Diagnostic {
    let d = diagnose(src);
    assert_eq!(d.len(), 1, "{d:#?}");
    d.into_iter().next().unwrap()
}

fn loc(d: &Diagnostic) -> (usize, usize) {
    (d.line, d.column)
}

#[test]
fn syntax_error() {
    let d = diagnose("[[stage]]\nrun = \"test.source\"\n[stage.options]\ncount = \n");
    assert_eq!(loc(&d[0]), (4, 9));
    assert!(
        d[0].message.starts_with("TOML syntax: "),
        "{}",
        d[0].message
    );
    assert!(d[0].message.contains("expected"), "{}", d[0].message);
}

#[test]
fn several_syntax_errors_are_all_reported() {
    let d = diagnose("a = \nb = [1,\n");
    assert!(d.len() >= 2, "{d:#?}");
    assert_eq!(loc(&d[0]), (1, 5));
    assert!(
        d.windows(2).all(|w| loc(&w[0]) <= loc(&w[1])),
        "sorted by position"
    );
}

#[test]
fn unknown_stage_with_suggestion() {
    let d = one("[[stage]]\nrun = \"test.sorce\"\n");
    assert_eq!(loc(&d), (2, 7));
    assert_eq!(
        d.message,
        "unknown stage `test.sorce`; did you mean `test.source`?"
    );
    let far = one("[[stage]]\nrun = \"frobnicate\"\n");
    assert_eq!(far.message, "unknown stage `frobnicate`");
}

#[test]
fn unknown_option_with_suggestion() {
    let d = one("[[stage]]\nrun = \"test.source\"\n[stage.options]\ncount = 2\nscael = 1.5\n");
    assert_eq!(loc(&d), (5, 1));
    assert_eq!(
        d.message,
        "unknown option `scael` for stage `test.source`; did you mean `scale`?"
    );
    assert_eq!(
        d.help,
        ["options of `test.source`: `count`, `scale`, `label`"]
    );
}

#[test]
fn wrong_option_type_says_expected_and_found() {
    let d = one("[[stage]]\nrun = \"test.source\"\noptions = { count = \"four\" }\n");
    assert_eq!(loc(&d), (3, 21));
    assert_eq!(
        d.message,
        "option `count` of stage `test.source`: expected int, found string \"four\""
    );

    let src = "[[stage]]\nrun = \"test.source\"\n[[stage]]\nrun = \"test.double\"\n[stage.options]\nmode = \"exakt\"\nweights = [1, \"x\"]\nfactor = true\ntolerance = -1\n";
    let d = diagnose(src);
    let got: Vec<((usize, usize), &str)> = d.iter().map(|d| (loc(d), d.message.as_str())).collect();
    assert_eq!(
        got,
        [
            (
                (6, 8),
                "option `mode` of stage `test.double`: expected one of `fast`, `exact`, found \"exakt\"; did you mean `exact`?"
            ),
            (
                (7, 11),
                "option `weights` of stage `test.double`: expected float-array, found string \"x\" at element 1"
            ),
            (
                (8, 10),
                "option `factor` of stage `test.double`: expected float, found boolean true"
            ),
            (
                (9, 13),
                "option `tolerance` of stage `test.double`: value -1 is below the minimum 0"
            ),
        ]
    );
}

#[test]
fn stage_validate_hook_reports_at_the_option() {
    let d = one(
        "[[stage]]\nrun = \"test.source\"\n[[stage]]\nrun = \"test.double\"\noptions = { factor = 0 }\n",
    );
    assert_eq!(loc(&d), (5, 22));
    assert_eq!(
        d.message,
        "option `factor` of stage `test.double`: must not be zero"
    );
}

#[test]
fn missing_input_file() {
    let d = one("[[stage]]\nrun = \"test.load\"\noptions = { file = \"missing.obj\" }\n");
    assert_eq!(loc(&d), (3, 20));
    assert!(
        d.message
            .starts_with("input file `missing.obj` for option `file` not found (looked for "),
        "{}",
        d.message
    );
    // The same config with a file that exists resolves.
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("present.obj"), "1\n").unwrap();
    let src = "[[stage]]\nrun = \"test.load\"\noptions = { file = \"present.obj\" }\n";
    let p = Pipeline::parse(src, &tmp.path().join("ok.toml").to_string_lossy()).unwrap();
    let r = p.resolve(&registry()).unwrap();
    assert_eq!(r.input_files()[0].name, "present.obj");
    assert!(Path::new(&r.input_files()[0].path).is_file());
}

#[test]
fn input_wired_to_wrong_artifact_kind() {
    let src = "[[stage]]\nrun = \"test.source\"\n[[stage]]\nrun = \"test.beams\"\ninputs = { cp = \"source\" }\n";
    let d = one(src);
    assert_eq!(loc(&d), (5, 17));
    assert_eq!(
        d.message,
        "input `cp` of stage `test.beams` expects cp_mesh, but stage `source` (`test.source`) produces no cp_mesh"
    );
    assert_eq!(d.help, ["its outputs: `mesh` (mesh)"]);
    let d = one(&src.replace("\"source\"", "\"source.mesh\""));
    assert_eq!(
        d.message,
        "input `cp` of stage `test.beams` expects cp_mesh, but `source.mesh` is mesh"
    );
}

#[test]
fn required_input_with_no_producer() {
    let d = one("[[stage]]\nrun = \"test.source\"\n\n[[stage]]\nrun = \"test.beams\"\n");
    assert_eq!(loc(&d), (4, 1));
    assert_eq!(
        d.message,
        "stage `test.beams` needs input `cp` (cp_mesh), but no earlier stage produces cp_mesh"
    );
    assert_eq!(
        d.help,
        ["add a stage producing cp_mesh before it, e.g. `test.double`"]
    );
}

#[test]
fn wiring_to_unknown_or_later_stage() {
    let src = "[[stage]]\nrun = \"test.source\"\nid = \"patch\"\n[[stage]]\nrun = \"test.double\"\ninputs = { mesh = \"pach\" }\n";
    let d = one(src);
    assert_eq!(loc(&d), (6, 19));
    assert_eq!(
        d.message,
        "input `mesh` is wired to unknown stage id `pach`; did you mean `patch`?"
    );

    let src = "[[stage]]\nrun = \"test.double\"\ninputs = { mesh = \"later\" }\n[[stage]]\nrun = \"test.source\"\nid = \"later\"\n";
    let d = one(src);
    assert_eq!(loc(&d), (3, 19));
    assert_eq!(
        d.message,
        "input `mesh` is wired to stage `later`, which comes later; inputs can only come from earlier stages"
    );

    let src = "[[stage]]\nrun = \"test.source\"\n[[stage]]\nrun = \"test.double\"\ninputs = { mesh = \"source.msh\", meshes = \"source\" }\n";
    let d = diagnose(src);
    assert_eq!(loc(&d[0]), (5, 19));
    assert_eq!(
        d[0].message,
        "stage `source` (`test.source`) has no output `msh`; did you mean `mesh`?"
    );
    assert_eq!(loc(&d[1]), (5, 33));
    assert_eq!(
        d[1].message,
        "unknown input `meshes` for stage `test.double`; did you mean `mesh`?"
    );
}

#[test]
fn missing_required_option() {
    let d =
        one("[[stage]]\nrun = \"test.source\"\n\n[[stage]] # needs height\nrun = \"test.picky\"\n");
    assert_eq!(loc(&d), (4, 1));
    assert_eq!(
        d.message,
        "missing required option `height` (float) for stage `test.picky`"
    );
    assert_eq!(
        d.help,
        ["add `height = ...` under [stage.options]: Plate height"]
    );
}

#[test]
fn unknown_key_in_project() {
    let d = one("[project]\nname = \"x\"\nunit = \"mm\"\n[[stage]]\nrun = \"test.source\"\n");
    assert_eq!(loc(&d), (3, 1));
    assert_eq!(
        d.message,
        "unknown key `unit` in [project]; did you mean `units`?"
    );
    let d = one("[project]\nunits = \"mmm\"\n[[stage]]\nrun = \"test.source\"\n");
    assert_eq!(loc(&d), (2, 9));
    assert_eq!(d.message, "unknown units `mmm`; did you mean `mm`?");
}

/// A `[project]` that does not say its unit is refused, pointing at the table and
/// listing every unit; a config without `[project]` (a demo) stays in mm.
#[test]
fn project_without_units_is_an_error_listing_the_units() {
    let d = one("[project]\nname = \"roof\"\n[[stage]]\nrun = \"test.source\"\n");
    assert_eq!(loc(&d), (1, 1));
    assert!(
        d.message.starts_with("[project] has no `units`"),
        "{}",
        d.message
    );
    assert_eq!(
        d.help,
        ["add `units = \"m\"` (or one of `mm`, `cm`, `m`, `in`, `ft`, `unitless`) to [project]"]
    );
    let demo = Pipeline::parse("[[stage]]\nrun = \"test.source\"\n", "demo.toml")
        .unwrap()
        .resolve(&registry())
        .unwrap();
    assert_eq!(demo.project().units, "mm");
}

#[test]
fn structural_mistakes() {
    let d = diagnose("[stage]\nrun = \"test.source\"\n[projekt]\n");
    assert_eq!(loc(&d[0]), (1, 1));
    assert_eq!(
        d[0].message,
        "`stage` must be an array of tables, found table"
    );
    assert_eq!(loc(&d[1]), (3, 2));
    assert_eq!(
        d[1].message,
        "unknown top-level key `projekt`; did you mean `project`?"
    );

    let d = diagnose("[[stage]]\nrun = \"test.source\"\ncount = 3\n[[stage]]\nid = \"x\"\n");
    assert_eq!(loc(&d[0]), (3, 1));
    assert!(
        d[0].message.starts_with("unknown key `count` in [[stage]]"),
        "{}",
        d[0].message
    );
    assert_eq!(loc(&d[1]), (4, 1));
    assert_eq!(
        d[1].message,
        "stage has no `run` key naming the stage to run"
    );

    let d = one("[project]\nname = \"p\"\nunits = \"mm\"\n");
    assert_eq!(loc(&d), (0, 0));
    assert!(d.message.starts_with("the pipeline has no stages"));

    let d = diagnose(
        "[[stage]]\nrun = \"test.source\"\nid = \"a\"\n[[stage]]\nrun = \"test.source\"\nid = \"a\"\n",
    );
    assert_eq!(loc(&d[0]), (6, 6));
    assert_eq!(
        d[0].message,
        "duplicate stage id `a` (also used by stage 1)"
    );
}

#[test]
fn all_resolve_errors_are_collected_in_source_order() {
    let src = r#"[project]
name = "many"
unit = "mm"

[[stage]]
run = "test.sourse"

[[stage]]
run = "test.double"
[stage.options]
factr = 3
mode = 1

[[stage]]
run = "test.picky"
"#;
    let d = diagnose(src);
    let got: Vec<(usize, usize)> = d.iter().map(loc).collect();
    // A structural mistake (found while parsing) merged in order with resolve's:
    // unknown project key, unknown stage, unknown option, wrong type, missing
    // required option. The unknown first stage hides "no mesh producer" errors
    // (its outputs are unknown).
    assert_eq!(got, [(3, 1), (6, 7), (11, 1), (12, 8), (14, 1)], "{d:#?}");
}

#[test]
fn diagnostic_renders_source_line_and_caret() {
    let src = "[[stage]]\nrun = \"test.sorce\"\n";
    let d = Pipeline::parse(src, "cfg/pipe.toml")
        .unwrap()
        .resolve(&registry())
        .unwrap_err();
    let text = d.to_string();
    let expected = "cfg/pipe.toml:2:7: error: unknown stage `test.sorce`; did you mean `test.source`?\n  |\n2 | run = \"test.sorce\"\n  |       ^^^^^^^^^^^^\n  = help: `cpmesh stages` lists the 7 registered stages\n1 error";
    assert_eq!(text, expected);
}

/// A list where one output is expected, and a list element of the wrong kind, are
/// errors at the element's place.
#[test]
fn list_input_errors_point_at_the_element() {
    let text = "[[stage]]\nrun = \"test.source\"\n\n[[stage]]\nrun = \"test.double\"\ninputs = { mesh = [\"source\", \"source\"] }\n\n[[stage]]\nrun = \"test.concat\"\ninputs = { lists = [\"source\", \"double\"] }\n";
    let err = Pipeline::parse(text, "l.toml")
        .unwrap()
        .resolve(&common::registry_with_lists())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains(
            "l.toml:6:30: error: input `mesh` of stage `test.double` takes one output, not a list"
        ),
        "{err}"
    );
    assert!(
        err.contains("l.toml:10:31: error: input `lists` of stage `test.concat` expects mesh, but stage `double` (`test.double`) produces no mesh"),
        "{err}"
    );
}
