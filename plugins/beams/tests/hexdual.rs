//! Hex-dual beams on converged CP meshes (regular, irregular, valence 4/8) and on a
//! mesh that is not CP, through the library and through the pipeline stage.

use std::collections::BTreeSet;
use std::sync::{Arc, OnceLock};

use cpmesh_cp::{CornerMode, CpGeometry, CpMesh, CpOptions, optimize};
use cpmesh_fab::{PartSet, Report};
use cpmesh_mesh::generate::{GridPattern, grid};
use cpmesh_pipeline::{
    ArtifactKind, OptionSpec, Pipeline, Registry, RunOptions, SlotSpec, Source, Stage,
    StageContext, StageError, run,
};
use cpmesh_plugin_beams::{Beams, HexDualOptions, flat_plates, hex_dual, standardize};
use cpmesh_surface::analytic::{Domain, Height, HeightField};
use cpmesh_surface::demo::{Connectivity, demo_surface, disk_patch};
use glam::{DVec2, DVec3};

fn converge(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    surface: HeightField,
    opts: &CpOptions,
) -> CpMesh {
    let result =
        optimize(positions, triangles, Arc::new(surface), opts, None).expect("valid input");
    let mesh = CpMesh::from_result(&result, triangles);
    assert!(
        mesh.quality.delta_bp <= 1e-12,
        "test mesh did not converge: delta_bp = {:e}",
        mesh.quality.delta_bp
    );
    mesh
}

fn regular() -> &'static CpMesh {
    static M: OnceLock<CpMesh> = OnceLock::new();
    M.get_or_init(|| {
        let s = demo_surface();
        let (p, t) = disk_patch(&s, 6, Connectivity::Regular, 0.02, 1);
        converge(&p, &t, s, &CpOptions::default())
    })
}

fn irregular() -> &'static CpMesh {
    static M: OnceLock<CpMesh> = OnceLock::new();
    M.get_or_init(|| {
        let s = demo_surface();
        let (p, t) = disk_patch(&s, 6, Connectivity::Irregular, 0.02, 7);
        converge(&p, &t, s, &CpOptions::default())
    })
}

/// Quads split by alternating diagonals: interior valences 4 and 8 (Fig. 10).
fn valence48() -> &'static CpMesh {
    static M: OnceLock<CpMesh> = OnceLock::new();
    M.get_or_init(|| {
        let s = HeightField::new(
            Height::Bump {
                amplitude: 6.0,
                width: 16.0,
            },
            Domain::Rectangle {
                half_x: 20.0,
                half_y: 20.0,
            },
        );
        let (params, t) = grid(8, 8, GridPattern::AlternatingDiagonals);
        let p: Vec<DVec3> = params
            .iter()
            .map(|&u| s.point((u - DVec2::splat(0.5)) * 40.0))
            .collect();
        let opts = CpOptions {
            corners: CornerMode::Slide,
            ..CpOptions::default()
        };
        converge(&p, &t, s, &opts)
    })
}

/// A perturbed patch that was never optimized: its incircles do not touch.
fn not_cp() -> CpMesh {
    let s = demo_surface();
    let (p, t) = disk_patch(&s, 6, Connectivity::Regular, 0.05, 3);
    let geometry = CpGeometry::new(&p, &t);
    CpMesh {
        radii: geometry.vertex_radii.clone(),
        positions: p,
        triangles: t,
        geometry,
        quality: Default::default(),
    }
}

fn all_converged() -> [(&'static str, &'static CpMesh); 3] {
    [
        ("regular", regular()),
        ("irregular", irregular()),
        ("valence 4/8", valence48()),
    ]
}

#[test]
fn converged_meshes_give_torsion_free_planar_plates() {
    for (name, mesh) in all_converged() {
        let b = hex_dual(mesh, &HexDualOptions::default()).unwrap();
        let (t, np) = (b.max_torsion_deg(), b.max_plate_nonplanarity());
        eprintln!(
            "{name}: {} beams, delta_bp {:.1e}, max torsion {t:.2e} deg, max plate non-planarity {np:.2e}",
            b.beams.len(),
            mesh.quality.delta_bp
        );
        // The bars: δ_bp ≤ 1e-12 makes the two axes coplanar to about that
        // relative accuracy, i.e. ~1e-10 degrees; 1e-6° and 1e-9 leave margin for
        // round-off yet catch any real defect (the non-CP mesh gives ~1°).
        assert!(t <= 1e-6, "{name}: torsion {t}");
        assert!(np <= 1e-9, "{name}: non-planarity {np}");
        assert!(!b.beams.is_empty());
        // A set-back keeps the plates in the plane of the axes.
        let b = hex_dual(
            mesh,
            &HexDualOptions {
                setback: 0.3,
                height: Some(1.5),
                ..Default::default()
            },
        )
        .unwrap();
        assert!(b.max_plate_nonplanarity() <= 1e-9, "{name} with set-back");
    }
}

#[test]
fn non_cp_mesh_has_torsion() {
    let b = hex_dual(&not_cp(), &HexDualOptions::default()).unwrap();
    eprintln!(
        "not CP: max torsion {:.3} deg, max plate non-planarity {:.2e}",
        b.max_torsion_deg(),
        b.max_plate_nonplanarity()
    );
    // 5 % vertex noise tilts neighbouring face normals by degrees out of the common
    // plane; far above the 1e-6° bar, so the converged-mesh test can fail.
    assert!(b.max_torsion_deg() > 0.1);
    assert!(b.max_plate_nonplanarity() > 1e-4);
}

#[test]
fn quad_octagon_structure_from_valence_4_8() {
    let mesh = valence48();
    let b = hex_dual(mesh, &HexDualOptions::default()).unwrap();
    let valences: BTreeSet<usize> = b
        .vertex_nodes
        .iter()
        .filter(|n| n.members.len() == n.geometry.valence() && n.members.len() >= 4)
        .map(|n| n.members.len())
        .collect();
    // Interior vertices of valence 4 and 8 bound the quads and octagons of the dual.
    assert!(
        valences.contains(&4) && valences.contains(&8),
        "{valences:?}"
    );
    // Every interior face of the dual is trivalent.
    assert!(b.nodes.iter().all(|n| n.members.len() <= 3));
}

#[test]
fn every_node_is_within_tolerance_of_its_type() {
    for (name, mesh) in all_converged() {
        for tol in [0.1, 0.5, 2.0] {
            let b = hex_dual(
                mesh,
                &HexDualOptions {
                    node_type_tolerance_deg: tol,
                    ..Default::default()
                },
            )
            .unwrap();
            for nodes in [&b.nodes, &b.vertex_nodes] {
                let geoms: Vec<_> = nodes.iter().map(|n| n.geometry.clone()).collect();
                let types = standardize(&geoms, tol);
                for (n, &t) in nodes.iter().zip(&types.type_of) {
                    assert_eq!(n.node_type, t);
                    let rep = &nodes[types.representatives[t as usize]];
                    let d = rep.geometry.distance(&n.geometry).expect("same valence");
                    assert!(d <= tol, "{name}: node {} is {d}° from its type", n.id);
                }
            }
            assert!(b.node_type_max_deviation_deg <= tol);
            assert!(b.vertex_node_type_max_deviation_deg <= tol);
        }
        let b = hex_dual(mesh, &HexDualOptions::default()).unwrap();
        eprintln!(
            "{name}: {} nodes -> {} types, {} vertex nodes -> {} types at 0.5 deg",
            b.nodes.len(),
            b.node_type_count,
            b.vertex_nodes.len(),
            b.vertex_node_type_count
        );
    }
    // On the regular lattice far fewer types than nodes; a coarse tolerance merges more.
    let r = regular();
    let fine = hex_dual(
        r,
        &HexDualOptions {
            node_type_tolerance_deg: 0.1,
            ..Default::default()
        },
    )
    .unwrap();
    let coarse = hex_dual(
        r,
        &HexDualOptions {
            node_type_tolerance_deg: 5.0,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(coarse.node_type_count < fine.node_type_count);
    assert!(coarse.node_type_count < coarse.nodes.len() / 4);
}

#[test]
fn flattening_is_isometric() {
    for (name, mesh) in all_converged() {
        let b = hex_dual(
            mesh,
            &HexDualOptions {
                setback: 0.2,
                ..Default::default()
            },
        )
        .unwrap();
        let parts = flat_plates(&b);
        assert_eq!(parts.parts.len(), b.beams.len());
        let mut worst = 0.0f64;
        for (beam, part) in b.beams.iter().zip(&parts.parts) {
            assert_eq!(part.id, b.beam_ids().id(beam.id as usize));
            assert_eq!(part.outline.len(), 4);
            let o: Vec<DVec2> = part.outline.iter().map(|&p| DVec2::from(p)).collect();
            let area2: f64 = (0..4).map(|k| o[k].perp_dot(o[(k + 1) % 4])).sum();
            assert!(area2 > 0.0, "outline must be counter-clockwise");
            // All 6 pairwise distances (edges and diagonals) fix a planar quad up to
            // congruence. The outline is the plate's corner order or its reverse.
            let size = beam.length.max(b.height);
            let q = &beam.plate;
            let err = |map: &dyn Fn(usize) -> usize| {
                let mut e = 0.0f64;
                for i in 0..4 {
                    for j in i + 1..4 {
                        let d3 = (q[map(i)] - q[map(j)]).length();
                        e = e.max(((o[i] - o[j]).length() - d3).abs() / size);
                    }
                }
                e
            };
            worst = worst.max(err(&|k| k).min(err(&|k| 3 - k)));
            assert_eq!(part.drill_marks.len(), 2);
            assert_eq!(part.flatness_error, beam.plate_nonplanarity);
        }
        eprintln!("{name}: flattening max relative length error {worst:.1e}");
        // Exact up to round-off of a few operations on O(1) coordinates.
        assert!(worst <= 1e-12, "{name}: {worst}");
    }
}

#[test]
fn bad_options_are_errors() {
    let m = regular();
    assert!(
        hex_dual(
            m,
            &HexDualOptions {
                setback: 1e3,
                ..Default::default()
            }
        )
        .is_err()
    );
    assert!(
        hex_dual(
            m,
            &HexDualOptions {
                height: Some(-1.0),
                ..Default::default()
            }
        )
        .is_err()
    );
    assert!(
        hex_dual(
            m,
            &HexDualOptions {
                height_fraction: 0.0,
                ..Default::default()
            }
        )
        .is_err()
    );
}

const CP_MESH_SLOT: &[SlotSpec] = &[SlotSpec::required("mesh", ArtifactKind::CpMesh, "mesh")];

/// Consumes the outputs so the test can look at the artifacts.
struct Sink;
impl Stage for Sink {
    fn name(&self) -> &'static str {
        "test.sink"
    }
    fn summary(&self) -> &'static str {
        "Check artifacts"
    }
    fn options(&self) -> &'static [OptionSpec] {
        &[]
    }
    fn inputs(&self) -> &'static [SlotSpec] {
        const S: &[SlotSpec] = &[
            SlotSpec::required("beams", ArtifactKind::Beams, ""),
            SlotSpec::required("plates", ArtifactKind::Parts, ""),
            SlotSpec::required("report", ArtifactKind::Tables, ""),
        ];
        S
    }
    fn outputs(&self) -> &'static [SlotSpec] {
        &[]
    }
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let beams = ctx.input::<Beams>("beams")?;
        let plates = ctx.input::<PartSet>("plates")?;
        let report = ctx.input::<Report>("report")?;
        assert_eq!(plates.parts.len(), beams.beams.len());
        assert!(report.tables.len() >= 2 && !report.lines.is_empty());
        ctx.metric("checked", true);
        Ok(())
    }
}

#[test]
fn stage_writes_tables_and_model() {
    let mesh = Arc::new(valence48().clone());
    let mut reg = Registry::new();
    cpmesh_plugin_beams::register(&mut reg);
    reg.add(Box::new(Source::new(
        "test.cpmesh",
        CP_MESH_SLOT,
        Arc::clone(&mesh),
    )));
    reg.add(Box::new(Sink));
    let dir = tempfile::tempdir().unwrap();
    let src = "[project]\nname = \"b\"\nunits = \"cm\"\n\n[[stage]]\nrun = \"test.cpmesh\"\n\n\
               [[stage]]\nrun = \"beams.hexdual\"\noptions = { setback = 0.1 }\n\n[[stage]]\nrun = \"test.sink\"\n";
    let cfg = dir.path().join("b.toml");
    std::fs::write(&cfg, src).unwrap();
    let resolved = Pipeline::parse_file(&cfg).unwrap().resolve(&reg).unwrap();
    let report = run(
        &resolved,
        &RunOptions {
            quiet: true,
            ..Default::default()
        },
    )
    .unwrap();
    let out = dir.path().join("out/b");
    let metric = |k: &str| {
        report
            .metric("hexdual", k)
            .cloned()
            .unwrap_or_else(|| panic!("metric {k}"))
    };
    assert!(metric("max_torsion_angle_deg").as_f64().unwrap() <= 1e-6);
    assert!(metric("max_plate_nonplanarity").as_f64().unwrap() <= 1e-9);
    for k in ["beams", "nodes", "node_types", "vertex_node_types"] {
        assert!(metric(k).as_u64().unwrap() > 0, "{k}");
    }
    assert_eq!(
        report.metric("sink", "checked"),
        Some(&serde_json::json!(true))
    );

    let nodes = std::fs::read_to_string(out.join("nodes.csv")).unwrap();
    let header = nodes.lines().next().unwrap();
    assert!(
        header.starts_with("id,x_cm,y_cm,z_cm,axis_x,axis_y,axis_z,members,node_type"),
        "{header}"
    );
    assert_eq!(nodes.lines().count(), mesh.triangles.len() + 1);
    let vnodes = std::fs::read_to_string(out.join("vertex_nodes.csv")).unwrap();
    assert!(vnodes.starts_with("id,x_cm,y_cm,z_cm,axis_x,axis_y,axis_z,members,node_type"));
    assert_eq!(vnodes.lines().count(), mesh.positions.len() + 1);

    let beams = std::fs::read_to_string(out.join("beams.csv")).unwrap();
    let header = beams.lines().next().unwrap();
    assert!(
        header.starts_with(
            "id,node_a,node_b,length_cm,end_cut_a_deg,end_cut_b_deg,torsion_deg,part_id"
        ),
        "{header}"
    );
    // Every member listed at a node is a beam that ends at that node (the same ids,
    // N… and B…, in both files).
    let ends: std::collections::BTreeMap<String, (String, String)> = beams
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (c[0].to_string(), (c[1].to_string(), c[2].to_string()))
        })
        .collect();
    for l in nodes.lines().skip(1) {
        let c: Vec<&str> = l.split(',').collect();
        let id = c[0];
        assert!(id.starts_with('N'), "{id}");
        for m in c[7].split(';').filter(|s| !s.is_empty()) {
            let (a, b) = &ends[m];
            assert!(a == id || b == id, "node {id} lists beam {m} ({a}, {b})");
        }
    }

    let obj = std::fs::read_to_string(out.join("hexdual.obj")).unwrap();
    let groups: Vec<&str> = obj.lines().filter_map(|l| l.strip_prefix("g ")).collect();
    let part_ids: Vec<String> = beams
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(7).unwrap().to_string())
        .collect();
    assert_eq!(groups, part_ids);
    let unique: BTreeSet<&str> = groups.iter().copied().collect();
    assert_eq!(unique.len(), groups.len(), "part ids must be unique");
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("f ")).count(),
        groups.len()
    );
}
