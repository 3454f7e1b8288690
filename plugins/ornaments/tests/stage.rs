//! `ornaments.arcs` in a pipeline: the issue's exactness bars on exact bump and saddle
//! CP meshes, true ARC entities that ezdxf reads without fixes, the panel layer option,
//! and the refusal of an inexact mesh.

use std::path::Path;
use std::process::Command;
use std::sync::Arc;

use cpmesh_circles::fixtures::{TestSurface, cp_mesh};
use cpmesh_pipeline::{ArtifactKind, Pipeline, Registry, RunOptions, SlotSpec, Source, run};

const CP_SLOT: &[SlotSpec] = &[SlotSpec::required("cp", ArtifactKind::CpMesh, "cp")];

fn registry() -> Registry {
    let mut r = Registry::new();
    let bump = cp_mesh(TestSurface::Bump, 8, 2).unwrap();
    let saddle = cp_mesh(TestSurface::Saddle, 8, 3).unwrap();
    let mut bad = bump.clone();
    bad.quality.delta_bp = 3e-5;
    r.add(Box::new(Source::new("test.bump", CP_SLOT, Arc::new(bump))));
    r.add(Box::new(Source::new(
        "test.saddle",
        CP_SLOT,
        Arc::new(saddle),
    )));
    r.add(Box::new(Source::new(
        "test.inexact",
        CP_SLOT,
        Arc::new(bad),
    )));
    cpmesh_plugin_ornaments::register(&mut r);
    r
}

fn run_in(
    dir: &Path,
    r: &Registry,
    source: &str,
    options: &str,
) -> Result<cpmesh_pipeline::RunReport, String> {
    let text = format!(
        "[project]\nname = \"o\"\nunits = \"mm\"\n\n[[stage]]\nrun = \"{source}\"\n\n\
         [[stage]]\nrun = \"ornaments.arcs\"\nid = \"orn\"\ndir = \"orn\"\n[stage.options]\n{options}\n"
    );
    let cfg = dir.join("o.toml");
    std::fs::write(&cfg, text).unwrap();
    let resolved = Pipeline::parse_file(&cfg).unwrap().resolve(r).unwrap();
    let opts = RunOptions {
        quiet: true,
        program_version: "0".into(),
        ..Default::default()
    };
    run(&resolved, &opts).map_err(|e| e.to_string())
}

/// ezdxf's strict read + audit of `file`: its fact lines, or None without ezdxf.
fn ezdxf(file: &Path) -> Option<String> {
    if !Command::new("python3")
        .args(["-c", "import ezdxf"])
        .status()
        .is_ok_and(|s| s.success())
    {
        assert!(
            std::env::var_os("CI").is_none(),
            "ezdxf is required under CI"
        );
        return None;
    }
    let script =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../crates/export/tests/check_dxf.py");
    let o = Command::new("python3")
        .arg(script)
        .arg(file)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success() && text.contains("errors 0") && text.contains("fixes 0"),
        "{}: {text}",
        file.display()
    );
    Some(text)
}

/// Prints the largest distance between ezdxf's start, middle and end point of each ARC
/// and the first, middle and last vertex of the matching OBJ polyline.
const ARC_VS_OBJ: &str = r#"
import sys, math, ezdxf
doc = ezdxf.readfile(sys.argv[1])
arcs = [e for e in doc.modelspace() if e.dxftype() == "ARC"]
vs, ls = [], []
for line in open(sys.argv[2]):
    if line.startswith("v "):
        vs.append(tuple(map(float, line.split()[1:])))
    if line.startswith("l "):
        ids = list(map(int, line.split()[1:]))
        ls.append((vs[ids[0] - 1], vs[ids[len(ids) // 2] - 1], vs[ids[-1] - 1]))
assert len(arcs) == len(ls)
worst = 0.0
for a, (s, m, e) in zip(arcs, ls):
    sweep = (a.dxf.end_angle - a.dxf.start_angle) % 360
    t = math.radians(a.dxf.start_angle + sweep / 2)
    c, r = a.dxf.center, a.dxf.radius
    mid = a.ocs().to_wcs((c[0] + r * math.cos(t), c[1] + r * math.sin(t), c[2]))
    worst = max(worst, math.dist(a.start_point, s), math.dist(mid, m), math.dist(a.end_point, e))
print(worst)
"#;

#[test]
fn exact_meshes_meet_the_bars_and_the_files_hold_true_arcs() {
    let r = registry();
    for (source, layer) in [("test.bump", "engrave"), ("test.saddle", "cut")] {
        let dir = tempfile::tempdir().unwrap();
        let report = run_in(
            dir.path(),
            &r,
            source,
            &format!("panel_layer = \"{layer}\""),
        )
        .unwrap();
        let m = |k: &str| report.metric("orn", k).and_then(|v| v.as_f64()).unwrap();
        // The issue's bars (the construction is exact on an exact CP mesh; what is left
        // is round-off of a few operations on coordinates of size ~30).
        assert!(
            m("junction_angle_max_deg") <= 1e-9,
            "{source}: {}",
            m("junction_angle_max_deg")
        );
        assert!(m("junction_gap_max_rel") <= 1e-12, "{source}");
        assert!(m("incircle_tangent_angle_max_deg") <= 1e-9, "{source}");
        assert!(m("incircle_distance_max_rel") <= 1e-12, "{source}");
        assert!(m("panel_seam_gap_max_rel") <= 1e-12, "{source}");
        let arcs = m("arcs") as usize;
        let out = dir.path().join("out/o/orn");
        let d3 = std::fs::read_to_string(out.join("ornaments_3d.dxf")).unwrap();
        assert_eq!(d3.matches("\nARC\n").count(), arcs);
        assert_eq!(d3.matches("\nCIRCLE\n").count(), 384);
        let obj = std::fs::read_to_string(out.join("ornaments.obj")).unwrap();
        assert_eq!(obj.lines().filter(|l| l.starts_with("l ")).count(), arcs);
        assert_eq!(
            obj.lines().filter(|l| l.starts_with("g S")).count() as f64,
            m("splines")
        );
        // Every spline's id (its OBJ group name) is a text of the 3D model.
        for g in obj.lines().filter_map(|l| l.strip_prefix("g ")) {
            assert!(
                d3.contains(&format!("\n{g}\n")),
                "{source}: id {g} not in the 3D DXF"
            );
        }
        let pieces = m("panel_pieces") as usize;
        if let Some(t3) = ezdxf(&out.join("ornaments_3d.dxf")) {
            assert!(
                t3.contains(&format!("count ID TEXT {}", m("splines"))),
                "{source}: {t3}"
            );
            // ezdxf's reading of every ARC (OCS → WCS) runs where the OBJ polyline of the
            // same arc runs: start, middle and end agree to the OBJ's 6 decimals.
            let o = Command::new("python3")
                .arg("-c")
                .arg(ARC_VS_OBJ)
                .arg(out.join("ornaments_3d.dxf"))
                .arg(out.join("ornaments.obj"))
                .output()
                .unwrap();
            let text = String::from_utf8_lossy(&o.stdout);
            let worst: f64 = text
                .trim()
                .parse()
                .unwrap_or_else(|_| panic!("{text} {}", String::from_utf8_lossy(&o.stderr)));
            assert!(
                worst < 2e-6,
                "{source}: DXF arcs {worst} away from the OBJ polylines"
            );
            let t = ezdxf(&out.join("ornament_panels.dxf")).unwrap();
            let upper = layer.to_uppercase();
            assert!(t.contains(&format!("count {upper} ARC {pieces}")), "{t}");
            assert!(t.contains(&format!("count {upper} CIRCLE 384")), "{t}");
        }
    }
}

#[test]
fn an_inexact_mesh_is_refused_and_nothing_is_written() {
    let r = registry();
    let dir = tempfile::tempdir().unwrap();
    let e = run_in(dir.path(), &r, "test.inexact", "").unwrap_err();
    assert!(
        e.contains("not exact") && e.contains("allow_inexact"),
        "{e}"
    );
    assert!(!dir.path().join("out/o/orn/ornaments_3d.dxf").exists());
}

/// Keeps the part set it is given, so the test can look at what `fab.sheets` nests.
struct Capture(std::sync::Mutex<Option<Arc<cpmesh_fab::PartSet>>>);

struct CaptureStage(Arc<Capture>);

impl cpmesh_pipeline::Stage for CaptureStage {
    fn name(&self) -> &'static str {
        "test.capture"
    }
    fn summary(&self) -> &'static str {
        "keeps its part set"
    }
    fn options(&self) -> &'static [cpmesh_pipeline::OptionSpec] {
        &[]
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[SlotSpec::required("parts", ArtifactKind::Parts, "parts")];
        S
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        &[]
    }
    fn run(
        &self,
        ctx: &mut cpmesh_pipeline::StageContext<'_>,
    ) -> Result<(), cpmesh_pipeline::StageError> {
        *self.0.0.lock().unwrap() = Some(ctx.input("parts")?);
        Ok(())
    }
}

/// Issue 11, ornaments on the cut sheets: every panel carries its incircle and the
/// spline pieces that fall on it as true arcs on the chosen layer, each arc lies on
/// its panel, the nested sheets draw them as ARC entities that ezdxf reads without
/// fixes, and the PDF passes `qpdf --check`.
#[test]
fn ornament_panels_are_nested_with_their_arcs() {
    use cpmesh_fab::ArcOperation;
    use cpmesh_fab::geom::{point_in_polygon, point_segment_distance};
    for (surface, seed, layer) in [
        (TestSurface::Bump, 2, "engrave"),
        (TestSurface::Saddle, 3, "cut"),
    ] {
        let cp = cp_mesh(surface, 8, seed).unwrap();
        let topo = cpmesh_mesh::Topology::new(cp.positions.len(), &cp.triangles).unwrap();
        let capture = Arc::new(Capture(std::sync::Mutex::new(None)));
        let mut r = Registry::new();
        r.add(Box::new(Source::new(
            "test.cp",
            CP_SLOT,
            Arc::new(cp.clone()),
        )));
        r.add(Box::new(CaptureStage(capture.clone())));
        cpmesh_plugin_ornaments::register(&mut r);
        cpmesh_plugin_sheets::register(&mut r);
        let dir = tempfile::tempdir().unwrap();
        let text = format!(
            "[project]\nname = \"o\"\nunits = \"mm\"\n\n[[stage]]\nrun = \"test.cp\"\n\n\
             [[stage]]\nrun = \"ornaments.arcs\"\nid = \"orn\"\ndir = \"orn\"\n[stage.options]\npanel_layer = \"{layer}\"\n\n\
             [[stage]]\nrun = \"test.capture\"\ninputs = {{ parts = \"orn.panels\" }}\n\n\
             [[stage]]\nrun = \"fab.sheets\"\nid = \"sheets\"\ndir = \"sheets\"\ninputs = {{ parts = \"orn.panels\" }}\n\
             [stage.options]\nsheet_width = 250.0\nsheet_height = 125.0\nmargin = 1.0\nspacing = 0.3\nlabel_height = 2.0\n"
        );
        let cfg = dir.path().join("o.toml");
        std::fs::write(&cfg, text).unwrap();
        let resolved = Pipeline::parse_file(&cfg).unwrap().resolve(&r).unwrap();
        let report = run(
            &resolved,
            &RunOptions {
                quiet: true,
                program_version: "0".into(),
                ..Default::default()
            },
        )
        .unwrap();
        let set = capture.0.lock().unwrap().clone().unwrap();
        let op = if layer == "cut" {
            ArcOperation::Cut
        } else {
            ArcOperation::Engrave
        };
        assert_eq!(set.parts.len(), cp.triangles.len());
        let mut pieces_total = 0;
        for (f, part) in set.parts.iter().enumerate() {
            let pieces = cpmesh_circles::arcs::panel_pieces(&cp, &topo, f);
            pieces_total += pieces.len();
            // The ornament of the panel: its incircle plus every piece on it.
            assert_eq!(part.arcs.len(), pieces.len() + 1, "{}", part.id);
            assert!(
                part.engrave_circles.is_empty(),
                "{}: incircle drawn twice",
                part.id
            );
            assert!(part.arcs.iter().all(|a| a.operation == op), "{}", part.id);
            let circles: Vec<_> = part.arcs.iter().filter(|a| a.is_circle()).collect();
            assert_eq!(circles.len(), 1, "{}", part.id);
            assert_eq!(circles[0].radius, cp.geometry.incircles[f].radius);
            // Every arc lies on its panel: its end points and 7 points between them are
            // inside the outline or on it, to 1e-9 of the panel size (the seam ends are
            // computed on the edges, so they are off only by round-off ~1e-15).
            let o = &part.outline;
            let size = part.perimeter();
            let dist_out = |p: [f64; 2]| {
                if point_in_polygon(p, o) {
                    0.0
                } else {
                    (0..o.len())
                        .map(|i| point_segment_distance(p, o[i], o[(i + 1) % o.len()]))
                        .fold(f64::INFINITY, f64::min)
                }
            };
            for a in &part.arcs {
                assert!(a.sweep() > 0.0, "{}: empty arc {a:?}", part.id);
                for k in 0..=8 {
                    let p = a.point_at(a.start + a.sweep() * k as f64 / 8.0);
                    let d = dist_out(p);
                    assert!(d <= 1e-9 * size, "{}: arc point {p:?} {d} outside", part.id);
                }
            }
        }
        let m = |k: &str| report.metric("orn", k).and_then(|v| v.as_f64()).unwrap();
        assert_eq!(m("panel_pieces") as usize, pieces_total);
        assert_eq!(m("panel_arcs") as usize, pieces_total + set.parts.len());
        let sheets = report
            .metric("sheets", "sheets")
            .and_then(|v| v.as_u64())
            .unwrap();
        let out = dir.path().join("out/o/sheets");
        let upper = layer.to_uppercase();
        let (mut arcs, mut circles) = (0, 0);
        let mut checked = false;
        for entry in std::fs::read_dir(out.join("sheets")).unwrap() {
            let path = entry.unwrap().path();
            let Some(t) = ezdxf(&path) else { break };
            checked = true;
            let count = |kind: &str| {
                t.lines()
                    .find_map(|l| l.strip_prefix(&format!("count {upper} {kind} ")))
                    .map_or(0, |n| n.parse::<usize>().unwrap())
            };
            arcs += count("ARC");
            circles += count("CIRCLE");
        }
        if checked {
            assert_eq!(arcs, pieces_total, "{layer}: ARCs on the {sheets} sheets");
            assert_eq!(circles, set.parts.len(), "{layer}: incircles on the sheets");
        }
        if Command::new("qpdf")
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
        {
            let o = Command::new("qpdf")
                .arg("--check")
                .arg(out.join("cut_sheets.pdf"))
                .output()
                .unwrap();
            assert!(
                o.status.success(),
                "qpdf: {}",
                String::from_utf8_lossy(&o.stdout)
            );
        } else {
            assert!(
                std::env::var_os("CI").is_none(),
                "qpdf is required under CI"
            );
        }
    }
}
