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
use cpmesh_plugin_beams::{
    Beams, HexDualOptions, NodeGeometry, first_fit, flat_plates, hex_dual, standardize,
};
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
    CpMesh::new(
        p,
        t,
        geometry.vertex_radii.clone(),
        geometry,
        Default::default(),
    )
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

/// The guarantee, checked without the library's matching code: for every node some
/// cyclic shift brings every inclination and every angle to the next member within
/// the tolerance of its type's representative.
fn within_under_some_shift(rep: &NodeGeometry, g: &NodeGeometry, tol: f64) -> bool {
    let m = rep.gaps_deg.len();
    if g.gaps_deg.len() != m {
        return false;
    }
    (0..m.max(1)).any(|s| {
        (0..m).all(|k| {
            let j = (k + s) % m;
            (rep.gaps_deg[k] - g.gaps_deg[j]).abs() <= tol
                && (rep.inclinations_deg[k] - g.inclinations_deg[j]).abs() <= tol
        })
    })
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
            for (nodes, types) in [
                (&b.nodes, &b.node_types),
                (&b.vertex_nodes, &b.vertex_node_types),
            ] {
                let geoms: Vec<_> = nodes.iter().map(|n| n.geometry.clone()).collect();
                assert_eq!(&standardize(&geoms, tol), types, "deterministic");
                for (i, n) in nodes.iter().enumerate() {
                    let t = types.type_of[i] as usize;
                    assert_eq!(n.node_type as usize, t);
                    let rep = &nodes[types.representatives[t]];
                    assert!(
                        within_under_some_shift(&rep.geometry, &n.geometry, tol),
                        "{name}: node {i} is not within {tol} deg of its type"
                    );
                    // The stored shift is one that works.
                    let s = types.shift[i];
                    let m = n.geometry.valence();
                    for k in 0..m {
                        let j = (k + s) % m;
                        assert!((rep.geometry.gaps_deg[k] - n.geometry.gaps_deg[j]).abs() <= tol);
                        assert!(
                            (rep.geometry.inclinations_deg[k] - n.geometry.inclinations_deg[j])
                                .abs()
                                <= tol
                        );
                    }
                }
                // Counts add up, most frequent type first, and the numbers beside
                // the count are in order.
                assert_eq!(types.counts.iter().sum::<usize>(), nodes.len());
                assert!(types.counts.windows(2).all(|w| w[0] >= w[1]));
                assert!(types.lower_bound <= types.len());
                assert!(types.len() <= types.first_fit);
                assert!(types.len() <= types.set_cover.unwrap());
                assert!(types.max_deviation_deg <= tol);
                let ff = first_fit(&geoms, tol);
                assert_eq!(ff.len(), types.first_fit);
            }
        }
        let b = hex_dual(mesh, &HexDualOptions::default()).unwrap();
        eprintln!(
            "{name}: {} nodes -> {} types (bound {}, first-fit {}), {} vertex nodes -> {} types (bound {}, first-fit {}) at 0.5 deg",
            b.nodes.len(),
            b.node_types.len(),
            b.node_types.lower_bound,
            b.node_types.first_fit,
            b.vertex_nodes.len(),
            b.vertex_node_types.len(),
            b.vertex_node_types.lower_bound,
            b.vertex_node_types.first_fit,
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
    assert!(coarse.node_types.len() < fine.node_types.len());
    assert!(coarse.node_types.len() < coarse.nodes.len() / 4);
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
               [[stage]]\nrun = \"beams.hexdual\"\noptions = { setback = 0.1, thickness = 0.6 }\n\n[[stage]]\nrun = \"test.sink\"\n";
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

    let (nh, nodes) = table(&out.join("nodes.csv"));
    assert_eq!(
        nh.join(","),
        "id,x_cm,y_cm,z_cm,axis_x,axis_y,axis_z,members,valence,type,type_first_member,type_deviation_deg"
    );
    assert_eq!(nodes.len(), mesh.triangles.len());
    let (vh, vnodes) = table(&out.join("vertex_nodes.csv"));
    assert_eq!(vh, nh);
    assert_eq!(vnodes.len(), mesh.positions.len());

    let (bh, beams) = table(&out.join("beams.csv"));
    let col = |h: &[String], name: &str| {
        h.iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("no column {name} in {h:?}"))
    };
    let f = |row: &[String], h: &[String], name: &str| -> f64 {
        row[col(h, name)]
            .parse()
            .unwrap_or_else(|_| panic!("{name}: {:?}", row[col(h, name)]))
    };
    let v3 = |row: &[String], h: &[String], names: [&str; 3]| {
        DVec3::new(
            f(row, h, names[0]),
            f(row, h, names[1]),
            f(row, h, names[2]),
        )
    };
    let node_index: std::collections::HashMap<&str, usize> = nodes
        .iter()
        .enumerate()
        .map(|(i, r)| (r[0].as_str(), i))
        .collect();
    let node_point = |i: usize| v3(&nodes[i], &nh, ["x_cm", "y_cm", "z_cm"]);
    let node_axis = |i: usize| v3(&nodes[i], &nh, ["axis_x", "axis_y", "axis_z"]);
    let height = metric("plate_height").as_f64().unwrap();
    let setback = 0.1;
    let mut beam_ends: std::collections::HashMap<&str, (usize, usize)> = Default::default();
    // beams.csv is consistent with the node geometry in nodes.csv: length, plate
    // normal orthogonal to the beam and to both node axes (CP mesh), end points
    // after the set-back, plate height. Tolerance: the CSV prints shortest
    // round-trip decimals, so values agree to round-off (1e-9 leaves margin).
    for row in &beams {
        let (a, b) = (node_index[row[1].as_str()], node_index[row[2].as_str()]);
        beam_ends.insert(row[0].as_str(), (a, b));
        let d = node_point(b) - node_point(a);
        assert!((f(row, &bh, "length_cm") - d.length()).abs() <= 1e-9);
        let n = v3(row, &bh, ["normal_x", "normal_y", "normal_z"]);
        assert!((n.length() - 1.0).abs() <= 1e-9);
        assert!(n.dot(d.normalize()).abs() <= 1e-9);
        assert!(
            n.dot(node_axis(a)).abs() <= 1e-9,
            "axis a off the plate plane"
        );
        assert!(
            n.dot(node_axis(b)).abs() <= 1e-6,
            "axis b off the plate plane"
        );
        let ea = v3(row, &bh, ["end_a_x_cm", "end_a_y_cm", "end_a_z_cm"]);
        let eb = v3(row, &bh, ["end_b_x_cm", "end_b_y_cm", "end_b_z_cm"]);
        assert!((ea - (node_point(a) + setback * d.normalize())).length() <= 1e-9);
        assert!((eb - (node_point(b) - setback * d.normalize())).length() <= 1e-9);
        assert_eq!(f(row, &bh, "height_cm"), height);
        assert_eq!(row[col(&bh, "thickness_cm")], "0.6");
    }
    // Every member listed at a node is a beam that ends at that node.
    for (i, row) in nodes.iter().enumerate() {
        for m in row[7].split(';').filter(|s| !s.is_empty()) {
            let (a, b) = beam_ends[m];
            assert!(a == i || b == i, "node {} lists beam {m}", row[0]);
        }
    }

    // The catalogue: one row per type, counts add up, and every node (geometry
    // measured again from the files) is within the tolerance of its type's row under
    // some cyclic shift.
    let (ch, cat) = table(&out.join("node_catalogue.csv"));
    let text = std::fs::read_to_string(out.join("tables.md")).unwrap();
    let entry = &text[text.find("## node_catalogue.csv").unwrap()..];
    assert!(entry.contains("some cyclic shift brings every one of these angles within"));
    assert_eq!(cat.len() as u64, metric("node_types").as_u64().unwrap());
    assert_eq!(
        cat.iter()
            .map(|r| r[1].parse::<usize>().unwrap())
            .sum::<usize>(),
        nodes.len()
    );
    assert!(
        metric("node_types_lower_bound").as_u64().unwrap() <= cat.len() as u64,
        "lower bound above the count"
    );
    let by_type: std::collections::HashMap<&str, &Vec<String>> =
        cat.iter().map(|r| (r[0].as_str(), r)).collect();
    let tol = 0.5;
    for (i, row) in nodes.iter().enumerate() {
        let members: Vec<(u32, DVec3)> = row[7]
            .split(';')
            .filter(|s| !s.is_empty())
            .enumerate()
            .map(|(k, m)| {
                let (a, b) = beam_ends[m];
                (k as u32, node_point(if a == i { b } else { a }))
            })
            .collect();
        let (_, g) = NodeGeometry::measure(node_point(i), node_axis(i), &members);
        let t = by_type[row[col(&nh, "type")].as_str()];
        let m: usize = t[col(&ch, "valence")].parse().unwrap();
        let rep = NodeGeometry {
            inclinations_deg: (1..=m)
                .map(|k| f(t, &ch, &format!("inclination_{k}_deg")))
                .collect(),
            gaps_deg: (1..=m)
                .map(|k| f(t, &ch, &format!("angle_{k}_deg")))
                .collect(),
        };
        // 1e-9 deg: the CSV round trip of positions moves the angles by round-off.
        assert!(
            within_under_some_shift(&rep, &g, tol + 1e-9),
            "node {} not within {tol} deg of type {}",
            row[0],
            t[0]
        );
    }

    // Node type drawings as a table: one row per member of every type, the
    // representative's inclinations and the running sums of its angles (azimuths)
    // as in the catalogue, deviations within the stated tolerances, and the
    // representative's end cuts as in beams.csv.
    let (mh, members) = table(&out.join("node_type_members.csv"));
    let valence_sum: usize = cat.iter().map(|r| r[2].parse::<usize>().unwrap()).sum();
    assert_eq!(members.len(), valence_sum);
    let bcol = |n: &str| col(&bh, n);
    let beam_by_id: std::collections::HashMap<&str, &Vec<String>> =
        beams.iter().map(|r| (r[0].as_str(), r)).collect();
    let mut azimuth = 0.0;
    for r in &members {
        let t = by_type[r[col(&mh, "type")].as_str()];
        let k: usize = r[col(&mh, "member")].parse().unwrap();
        let m: usize = t[col(&ch, "valence")].parse().unwrap();
        assert_eq!(r[col(&mh, "valence")], m.to_string());
        assert_eq!(r[col(&mh, "nodes")], t[col(&ch, "count")]);
        assert_eq!(r[col(&mh, "representative")], t[col(&ch, "representative")]);
        if k == 1 {
            azimuth = 0.0;
        }
        let g = |name: &str| f(r, &mh, name);
        assert_eq!(
            g("inclination_deg"),
            f(t, &ch, &format!("inclination_{k}_deg"))
        );
        assert!((g("azimuth_deg") - azimuth).abs() <= 1e-9, "{r:?}");
        azimuth += f(t, &ch, &format!("angle_{k}_deg"));
        assert_eq!(g("inclination_tolerance_deg"), tol);
        assert_eq!(
            g("azimuth_tolerance_deg"),
            (k - 1).min(m + 1 - k) as f64 * tol
        );
        assert!(g("inclination_max_deviation_deg") <= g("inclination_tolerance_deg") + 1e-12);
        assert!(
            g("azimuth_max_deviation_deg") <= g("azimuth_tolerance_deg") + 1e-9,
            "{r:?}"
        );
        let cut = g("end_cut_deg");
        assert!(g("end_cut_min_deg") <= cut && cut <= g("end_cut_max_deg"));
        // The representative's beam at this member has this end cut at that node.
        let b = beam_by_id[r[col(&mh, "representative_beam")].as_str()];
        let rep = &r[col(&mh, "representative")];
        let end = if &b[bcol("node_a")] == rep {
            "end_cut_a_deg"
        } else {
            "end_cut_b_deg"
        };
        assert_eq!(cut, f(b, &bh, end), "{r:?}");
    }
    let pdf = out.join("node_types.pdf");
    assert!(std::fs::read(&pdf).unwrap().starts_with(b"%PDF"));
    let dxfs = std::fs::read_dir(out.join("node_types")).unwrap().count();
    assert_eq!(dxfs, cat.len(), "one DXF per node type");

    let obj = std::fs::read_to_string(out.join("hexdual.obj")).unwrap();
    let groups: Vec<&str> = obj.lines().filter_map(|l| l.strip_prefix("g ")).collect();
    let mut ids: Vec<String> = beams.iter().map(|r| r[0].clone()).collect();
    ids.extend(nodes.iter().map(|r| r[0].clone()));
    assert_eq!(groups, ids);
    let unique: BTreeSet<&str> = groups.iter().copied().collect();
    assert_eq!(unique.len(), groups.len(), "ids must be unique");
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("f ")).count(),
        beams.len()
    );
    // One axis line per node.
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("l ")).count(),
        nodes.len()
    );
    let dxf = std::fs::read_to_string(out.join("hexdual_3d.dxf")).unwrap();
    assert_eq!(
        dxf.matches("\nLINE\n").count(),
        beams.len() + nodes.len() + vnodes.len()
    );
    assert_eq!(dxf.matches("\n3DFACE\n").count(), beams.len());
}

/// A CSV file (no quoted fields in these tables): header and rows.
fn table(path: &std::path::Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let split = |l: &str| l.split(',').map(String::from).collect::<Vec<_>>();
    let header = split(lines.next().expect("header row"));
    let rows: Vec<Vec<String>> = lines.map(split).collect();
    for r in &rows {
        assert_eq!(r.len(), header.len(), "{}: {r:?}", path.display());
    }
    (header, rows)
}
