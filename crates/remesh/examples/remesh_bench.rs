//! Remeshing speed and quality, time split by phase.
//!
//! `cargo run --release -p cpmesh-remesh --example remesh_bench` remeshes generated
//! tori (a perturbed irregular grid of the given face counts, default 10 000 and 100 000)
//! to their own face count (numbers as arguments choose other face counts); with file
//! arguments it remeshes those meshes instead
//! (`.obj .off .ply .stl`, optionally `.gz`; polygons are fan-split).

use cpmesh_remesh::{RemeshOptions, remesh};
use glam::DVec3;

fn torus(faces: usize) -> cpmesh_mesh::TriMesh {
    // nu·nv·2 faces with nu = 3 nv (R = 3 r keeps the cells near square).
    let nv = ((faces as f64 / 6.0).sqrt()).round().max(3.0) as usize;
    let mut m = cpmesh_mesh::generate::torus_grid(3 * nv, nv, 3.0, 1.0);
    // Irregular start: move every vertex by up to a fifth of a cell along its surface.
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut rnd = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let h = 2.0 * std::f64::consts::PI / nv as f64;
    for p in m.positions.iter_mut() {
        *p += DVec3::new(rnd(), rnd(), rnd()) * 0.2 * h;
    }
    m
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let sizes: Vec<usize> = args.iter().filter_map(|a| a.parse().ok()).collect();
    let cases: Vec<(String, cpmesh_mesh::TriMesh)> = if args.is_empty() || !sizes.is_empty() {
        let sizes = if sizes.is_empty() {
            vec![10_000, 100_000]
        } else {
            sizes
        };
        sizes
            .iter()
            .map(|&f| {
                let m = torus(f);
                (format!("torus {}", m.triangles.len()), m)
            })
            .collect()
    } else {
        args.iter()
            .map(|a| {
                let l = cpmesh_mesh::read_mesh(std::path::Path::new(a)).expect("readable mesh");
                let name = std::path::Path::new(a)
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                (name, l.mesh.triangulate_fan())
            })
            .collect()
    };
    println!(
        "| mesh | faces in | faces out | min angle | ≥30° | <15° | val 6 | setup | split | collapse | flip | relax | improve | finish | total s |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (name, mesh) in cases {
        match remesh(&mesh, &RemeshOptions::default()) {
            Ok(out) => {
                if let Ok(dir) = std::env::var("REMESH_OUT") {
                    let path = std::path::Path::new(&dir).join(format!("{name}.obj"));
                    cpmesh_mesh::write_mesh(&path, &out.mesh.clone().into()).expect("writable");
                }
                let r = &out.report;
                let s = &r.seconds;
                let q = &r.quality;
                println!(
                    "| {name} | {} | {} | {:.1} | {:.2} % | {} | {:.0} % | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |",
                    r.input.faces,
                    r.output.faces,
                    q.min_angle_deg,
                    100.0 * q.share_min_angle_30,
                    q.faces_below_15,
                    100.0 * q.share_valence_6,
                    s.setup,
                    s.split,
                    s.collapse,
                    s.flip,
                    s.relax,
                    s.improve,
                    s.finish,
                    s.total
                );
            }
            Err(e) => println!("| {name} | error: {e} |"),
        }
    }
}
