//! Every pipeline in `configs/` runs end to end and reports the numbers it promises.

use cpmesh_e2e::{config_files, run_config};
use serde_json::Value;

/// The bar for a converged CP mesh: spheres touch and are orthogonal to the
/// incircles to 1e-12 relative; δ_bp reaches the configs' cp_tolerance (1e-12).
const EXACT: f64 = 1e-12;

fn num(m: &Value, key: &str, ctx: &str) -> f64 {
    m[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{ctx}: metric `{key}` missing or not a number in {m}"))
}

#[test]
fn every_config_runs_and_reports_its_metrics() {
    let configs = config_files();
    assert!(
        configs.len() >= 3,
        "expected at least default, quad-octagon, from-file: {configs:?}"
    );
    for config in configs {
        let name = config.file_name().unwrap().to_string_lossy().into_owned();
        let dir = tempfile::tempdir().unwrap();
        let report = run_config(Some(&config), dir.path());
        let manifest: Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("manifest.json")).unwrap())
                .unwrap();
        let stages = manifest["stages"].as_array().unwrap();
        assert_eq!(stages.len(), report.stages.len());
        for s in stages {
            let run = s["run"].as_str().unwrap();
            let ctx = format!("{name} stage {} ({run})", s["id"]);
            let m = &s["metrics"];
            match run {
                "mesh.patch" | "mesh.load" => {
                    assert!(num(m, "faces", &ctx) > 0.0, "{ctx}");
                    assert!(num(m, "vertices", &ctx) > 0.0, "{ctx}");
                    assert!(m["warnings"].is_array(), "{ctx}");
                }
                "cp.optimize" => {
                    assert_eq!(m["converged"], true, "{ctx}: not converged: {}", m["notes"]);
                    for k in ["delta_bp", "contact_mismatch", "sphere_orthogonality"] {
                        assert!(num(m, k, &ctx) <= EXACT, "{ctx}: {k} = {}", m[k]);
                    }
                    for k in [
                        "delta_prox",
                        "delta_prox_boundary",
                        "n_variables",
                        "iterations",
                    ] {
                        assert!(num(m, k, &ctx).is_finite(), "{ctx}: {k}");
                    }
                    // The round-off floor of δ_bp: positive, and on these small meshes
                    // well below the tolerance (it only matters at ~1M unknowns).
                    let floor = num(m, "delta_bp_floor", &ctx);
                    assert!(
                        floor > 0.0 && floor < 1e-12,
                        "{ctx}: delta_bp_floor = {floor}"
                    );
                    assert!(m["notes"].is_array(), "{ctx}");
                    assert!(m["timing"]["solver_total_seconds"].is_number(), "{ctx}");
                }
                "spheres.export" => {
                    for k in [
                        "sphere_touching",
                        "sphere_incircle_orthogonality",
                        "contact_mismatch",
                    ] {
                        assert!(num(m, k, &ctx) <= EXACT, "{ctx}: {k} = {}", m[k]);
                    }
                    assert!(num(m, "spheres", &ctx) > 0.0);
                }
                // The bars on a converged CP mesh: torsion ≤ 1e-6 degrees and
                // plate non-planarity ≤ 1e-9 relative to the plate size.
                "beams.hexdual" => {
                    assert!(num(m, "max_torsion_angle_deg", &ctx) <= 1e-6, "{ctx}");
                    assert!(num(m, "max_plate_nonplanarity", &ctx) <= 1e-9, "{ctx}");
                    assert!(num(m, "beams", &ctx) > 0.0, "{ctx}");
                }
                "report.node_types" => {
                    // More tolerance never needs more types.
                    let t: Vec<u64> = m["node_types"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|v| v.as_u64().unwrap())
                        .collect();
                    assert!(t.windows(2).all(|w| w[0] >= w[1]), "{ctx}: {t:?}");
                }
                // The Fig. 5 quads are circular on an exact CP mesh (issue 11: ≤ 1e-12).
                "pattern.contacts" => {
                    for k in [
                        "quad_concyclicity_max",
                        "quad_nonplanarity_max",
                        "part_flatness_max",
                    ] {
                        assert!(num(m, k, &ctx) <= EXACT, "{ctx}: {k} = {}", m[k]);
                    }
                    assert!(num(m, "edge_quads", &ctx) > 0.0, "{ctx}");
                }
                "fab.sheets" => {
                    let mu = num(m, "material_use", &ctx);
                    assert!(mu > 0.0 && mu <= 1.0, "{ctx}: material use {mu}");
                    assert!(num(m, "sheets", &ctx) >= 1.0, "{ctx}");
                }
                // Stages of other plugins check their own numbers; here they must at
                // least have run and reported something.
                _ => assert!(m.is_object(), "{ctx}: no metrics"),
            }
            // Every file the stage claims is there, with the recorded size.
            for f in s["files"].as_array().unwrap() {
                let p = dir.path().join(f["path"].as_str().unwrap());
                let len = std::fs::metadata(&p)
                    .unwrap_or_else(|e| panic!("{ctx}: {}: {e}", p.display()))
                    .len();
                assert_eq!(Some(len), f["bytes"].as_u64(), "{ctx}: {}", p.display());
            }
        }
    }
}

/// The spheres stage writes what it documents, and the 3D DXF has true circles.
#[test]
fn default_pipeline_writes_the_packing_files() {
    let dir = tempfile::tempdir().unwrap();
    let report = run_config(None, dir.path());
    let faces = report
        .metric("patch", "faces")
        .and_then(Value::as_u64)
        .unwrap();
    // The default must stay small enough to run in about a second.
    assert!((400..=1000).contains(&faces), "default has {faces} faces");
    let sp = dir.path().join("spheres");
    let dxf = std::fs::read_to_string(sp.join("packing_3d.dxf")).unwrap();
    let vertices = report
        .metric("spheres", "spheres")
        .and_then(Value::as_u64)
        .unwrap();
    // One CIRCLE per incircle and one per sphere; the layers are named.
    assert_eq!(dxf.matches("\nCIRCLE\n").count() as u64, faces + vertices);
    for layer in ["INCIRCLES", "SPHERES", "CONTACTS"] {
        assert!(dxf.contains(&format!("\n{layer}\n")), "no layer {layer}");
    }
    let obj = std::fs::read_to_string(sp.join("spheres.obj")).unwrap();
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("g S")).count() as u64,
        vertices
    );
    let inc = std::fs::read_to_string(sp.join("incircles.obj")).unwrap();
    assert_eq!(
        inc.lines().filter(|l| l.starts_with("g F")).count() as u64,
        faces
    );
    let csv = std::fs::read_to_string(sp.join("contacts.csv")).unwrap();
    // The default job is in metres.
    assert!(csv.starts_with("id,vertex_a,vertex_b,face_a,face_b,x_m,y_m,z_m,mismatch_rel\n"));
    assert!(dir.path().join("cp_mesh.obj").is_file());
    // The bar: the default's triangular panels use ≥ 75 % of the sheets.
    let mu = report
        .metric("sheets", "material_use")
        .and_then(Value::as_f64)
        .unwrap();
    assert!(mu >= 0.75, "panel material use {mu}");
    assert!(dir.path().join("fab/panels/cut_sheets.pdf").is_file());
}

/// Every DXF the default pipeline writes (3D packing, cut sheets) opens in ezdxf's strict
/// reader with an audit that reports no error and applies no fix.
#[test]
fn every_dxf_of_the_default_pipeline_passes_ezdxf() {
    let have_ezdxf = std::process::Command::new("python3")
        .args(["-c", "import ezdxf"])
        .status()
        .is_ok_and(|s| s.success());
    if !have_ezdxf {
        assert!(
            std::env::var_os("CI").is_none(),
            "ezdxf is required under CI"
        );
        eprintln!("skipping: python3 with ezdxf not installed");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    run_config(None, dir.path());
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../crates/export/tests/check_dxf.py");
    let mut stack = vec![dir.path().to_path_buf()];
    let mut checked = 0;
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "dxf") {
                let out = std::process::Command::new("python3")
                    .arg(&script)
                    .arg(&p)
                    .output()
                    .unwrap();
                assert!(
                    out.status.success(),
                    "{}: {}",
                    p.display(),
                    String::from_utf8_lossy(&out.stdout)
                );
                let text = String::from_utf8_lossy(&out.stdout);
                assert!(
                    text.contains("errors 0") && text.contains("fixes 0"),
                    "{}: {text}",
                    p.display()
                );
                checked += 1;
            }
        }
    }
    assert!(
        checked >= 2,
        "expected the 3D packing and at least one cut sheet, checked {checked}"
    );
}
