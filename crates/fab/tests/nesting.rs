//! Flattening, nesting and drawing, checked against exact geometry and real readers
//! (ezdxf strict read + audit, qpdf --check).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;

use cpmesh_export::{DxfSheetWriter, Layer, PdfOptions, PdfWriter, RecordingSink, Shape, Units};
use cpmesh_fab::geom::{P2, bounds, polygon_distance};
use cpmesh_fab::{
    FlatPart, Layout, PanelOptions, SheetSpec, draw_sheets, flatten_triangle, nest, panels_from_cp,
    panels_obj,
};
use glam::DVec3;

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn part(id: String, outline: Vec<P2>) -> FlatPart {
    FlatPart {
        id,
        kind: "test".into(),
        outline,
        engrave_circles: vec![],
        engrave_lines: vec![],
        drill_marks: vec![],
        flatness_error: 0.0,
        arcs: Vec::new(),
    }
}

/// Near-equilateral triangles (edge ≈ 2.4, ±15 %), randomly turned, like CP panels.
fn triangles(n: usize, seed: u64) -> Vec<FlatPart> {
    let mut r = Lcg(seed);
    (0..n)
        .map(|i| {
            let l = 2.4 * (0.85 + 0.3 * r.next());
            let apex = [l * (0.35 + 0.3 * r.next()), l * (0.75 + 0.2 * r.next())];
            let (a, t) = (r.next() * 6.3, [r.next() * 50.0 - 25.0, r.next() * 50.0]);
            let tri = [[0.0, 0.0], [l, 0.0], apex];
            part(
                format!("P{:04}", i + 1),
                tri.iter()
                    .map(|&p| cpmesh_fab::geom::transform(p, a, t))
                    .collect(),
            )
        })
        .collect()
}

/// Beam-plate-like parts: long thin trapezoids and rectangles.
fn plates(n: usize, seed: u64) -> Vec<FlatPart> {
    let mut r = Lcg(seed);
    (0..n)
        .map(|i| {
            let l = 1.5 + 2.0 * r.next();
            let h = 0.2 + 0.3 * r.next();
            let (c0, c1) = (0.3 * h * r.next(), 0.3 * h * r.next());
            let a = r.next() * 6.3;
            let quad = [[0.0, 0.0], [l, 0.0], [l - c1, h], [c0, h]];
            part(
                format!("B{:04}", i + 1),
                quad.iter()
                    .map(|&p| cpmesh_fab::geom::transform(p, a, [3.0, -1.0]))
                    .collect(),
            )
        })
        .collect()
}

/// Every part placed once, on an existing sheet, inside the margins, and every two
/// parts on one sheet at least `spacing` apart by exact polygon distance.
fn check_layout(parts: &[FlatPart], layout: &Layout) {
    let spec = &layout.spec;
    assert_eq!(layout.placements.len(), parts.len());
    // Tolerance: placements are re-applied with cos/sin, about 1e-15 relative; 1e-9 of
    // the sheet size is far above that and far below any real violation.
    assert_eq!(layout.sheet_sizes.len(), layout.sheets);
    let size = layout
        .sheet_sizes
        .iter()
        .fold(spec.width.max(spec.height), |m, s| m.max(s[0]).max(s[1]));
    let tol = 1e-9 * size;
    let placed: Vec<Vec<P2>> = (0..parts.len())
        .map(|i| layout.placed_outline(&parts[i], i))
        .collect();
    let mut counts = vec![0usize; layout.sheets];
    for (i, poly) in placed.iter().enumerate() {
        let s = layout.placements[i].sheet;
        assert!(s < layout.sheets);
        counts[s] += 1;
        let (lo, hi) = bounds(poly);
        let [w, h] = layout.sheet_sizes[s];
        assert!(
            lo[0] >= spec.margin - tol
                && lo[1] >= spec.margin - tol
                && hi[0] <= w - spec.margin + tol
                && hi[1] <= h - spec.margin + tol,
            "{} outside the margins: {lo:?} {hi:?}",
            parts[i].id
        );
        // Placement is a rigid motion: the area is kept (no mirroring: sign kept too).
        let a0 = cpmesh_fab::geom::signed_area(&parts[i].outline);
        let a1 = cpmesh_fab::geom::signed_area(poly);
        assert!((a0 - a1).abs() <= 1e-12 * a0.abs().max(1.0));
    }
    assert!(counts.iter().all(|&c| c > 0), "empty sheet: {counts:?}");
    let bb: Vec<(P2, P2)> = placed.iter().map(|p| bounds(p)).collect();
    for i in 0..parts.len() {
        for j in i + 1..parts.len() {
            if layout.placements[i].sheet != layout.placements[j].sheet {
                continue;
            }
            let (a, b) = (bb[i], bb[j]);
            if a.1[0] + spec.spacing < b.0[0]
                || b.1[0] + spec.spacing < a.0[0]
                || a.1[1] + spec.spacing < b.0[1]
                || b.1[1] + spec.spacing < a.0[1]
            {
                continue;
            }
            let d = polygon_distance(&placed[i], &placed[j]);
            assert!(
                d >= spec.spacing - tol,
                "{} and {} are {d} apart (spacing {})",
                parts[i].id,
                parts[j].id,
                spec.spacing
            );
        }
    }
}

#[test]
fn flattening_is_an_isometry() {
    let mut r = Lcg(7);
    for _ in 0..1000 {
        let mut v = || DVec3::new(r.next() * 100.0 - 50.0, r.next() * 100.0, r.next() * 10.0);
        let (a, b, c) = (v(), v(), v());
        let f = flatten_triangle(a, b, c);
        let d2 = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]);
        // A few ulps of rounding in each coordinate: 1e-12 relative is the brief's bound
        // and leaves three orders of magnitude of room.
        for (l3, l2) in [
            ((b - a).length(), d2(f[0], f[1])),
            ((c - b).length(), d2(f[1], f[2])),
            ((a - c).length(), d2(f[2], f[0])),
        ] {
            assert!((l3 - l2).abs() <= 1e-12 * l3, "{l3} vs {l2}");
        }
        assert!(f[2][1] > 0.0, "counter-clockwise");
    }
}

#[test]
fn random_triangles_never_overlap_and_fill_sheets_well() {
    for (n, seed) in [(7, 1), (150, 2), (600, 3)] {
        let parts = triangles(n, seed);
        let spec = SheetSpec::default();
        let layout = nest(&parts, &spec).unwrap();
        check_layout(&parts, &layout);
        let st = layout.stats(&parts);
        eprintln!("{n} triangles: {st:?}");
        if n >= 150 {
            // These triangles vary ±15 % in edge and apex, more than CP panels do, so
            // pairs fit less well; paired strips still fill ≥ 80 % of the used area
            // (measured 0.82-0.83; a row packer of bounding boxes gets about 0.5).
            assert!(st.used_area_material_use >= 0.8, "{st:?}");
        }
        // Determinism: the same input gives the same layout.
        assert_eq!(nest(&parts, &spec).unwrap(), layout);
    }
}

#[test]
fn tight_spacing_and_small_sheets_still_respect_every_constraint() {
    let mut parts = triangles(120, 11);
    parts.extend(plates(60, 12));
    for spec in [
        SheetSpec {
            width: 8.0,
            height: 5.0,
            margin: 0.3,
            spacing: 0.2,
            rotation: cpmesh_fab::Rotation::Any,
        },
        SheetSpec {
            width: 5.0,
            height: 9.0,
            margin: 0.0,
            spacing: 0.0,
            rotation: cpmesh_fab::Rotation::Any,
        },
        SheetSpec {
            width: 10.0,
            height: 10.0,
            margin: 0.1,
            spacing: 0.05,
            rotation: cpmesh_fab::Rotation::Off,
        },
    ] {
        let layout = nest(&parts, &spec).unwrap();
        check_layout(&parts, &layout);
    }
}

#[test]
fn plates_nest_without_overlap() {
    let parts = plates(200, 5);
    let layout = nest(&parts, &SheetSpec::default()).unwrap();
    check_layout(&parts, &layout);
}

#[test]
fn too_large_part_is_an_error() {
    let parts = vec![part(
        "BIG".into(),
        vec![[0.0, 0.0], [30.0, 0.0], [30.0, 30.0]],
    )];
    let err = nest(&parts, &SheetSpec::default()).unwrap_err();
    assert!(err.to_string().contains("BIG"), "{err}");
}

#[test]
fn material_use_on_a_hand_checked_case() {
    // Two unit squares on a 4 × 3 sheet, margin 0.5 (usable 3 × 2 = 6), spacing 0.25:
    // they sit side by side at x = 0.5 and x = 1.75, so the used rectangle is
    // (2.75 − 0.5) × (1.5 − 0.5) = 2.25.
    let sq = |id: &str| {
        part(
            id.into(),
            vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
        )
    };
    let parts = vec![sq("A"), sq("B")];
    let spec = SheetSpec {
        width: 4.0,
        height: 3.0,
        margin: 0.5,
        spacing: 0.25,
        rotation: cpmesh_fab::Rotation::Any,
    };
    let layout = nest(&parts, &spec).unwrap();
    check_layout(&parts, &layout);
    let st = layout.stats(&parts);
    assert_eq!(st.sheets, 1);
    assert!((st.part_area - 2.0).abs() < 1e-12);
    assert!((st.usable_sheet_area - 6.0).abs() < 1e-12);
    assert!((st.material_use - 2.0 / 6.0).abs() < 1e-12);
    // The packer pads the spacing by 1e-9 relative (rounding guard), hence 1e-8.
    assert!((st.used_area - 2.25).abs() < 1e-8, "{st:?}");
    assert!((st.used_area_material_use - 2.0 / 2.25).abs() < 1e-8);
}

fn require(tool: &str, probe: &mut Command) -> bool {
    let ok = probe.output().map(|o| o.status.success()).unwrap_or(false);
    if !ok {
        if std::env::var_os("CI").is_some() {
            panic!("{tool} is required under CI but not available");
        }
        eprintln!("SKIPPED: {tool} not available (set CI=1 to make this a failure)");
    }
    ok
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cpmesh-fab-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn check_dxf_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../export/tests/check_dxf.py")
}

#[test]
fn small_layout_draws_valid_dxf_and_pdf() {
    let mut parts = triangles(30, 21);
    for p in &mut parts {
        // Incircle and node axis as a real panel would carry them.
        let o = &p.outline;
        let len = |i: usize, j: usize| (o[i][0] - o[j][0]).hypot(o[i][1] - o[j][1]);
        let (la, lb, lc) = (len(1, 2), len(2, 0), len(0, 1));
        let per = la + lb + lc;
        let c = [
            (la * o[0][0] + lb * o[1][0] + lc * o[2][0]) / per,
            (la * o[0][1] + lb * o[1][1] + lc * o[2][1]) / per,
        ];
        let r = 2.0 * cpmesh_fab::geom::signed_area(o).abs() / per;
        p.engrave_circles.push((c, r));
        p.drill_marks.push(c);
    }
    parts.extend(plates(5, 22));
    let spec = SheetSpec {
        width: 12.0,
        height: 6.0,
        margin: 0.1,
        spacing: 0.03,
        rotation: cpmesh_fab::Rotation::Any,
    };
    let layout = nest(&parts, &spec).unwrap();
    check_layout(&parts, &layout);
    assert!(layout.sheets >= 2, "want several sheets to exercise naming");

    let mut rec = RecordingSink::new();
    draw_sheets(&layout, &parts, &mut rec);
    let sheets = rec.finish().unwrap();
    assert_eq!(sheets.len(), layout.sheets);
    for (s, sheet) in sheets.iter().enumerate() {
        let n = layout.parts_on_sheet(s).count();
        assert_eq!(sheet.notes, vec![("parts".to_string(), n.to_string())]);
        let count = |layer: Layer, f: &dyn Fn(&Shape) -> bool| {
            sheet
                .shapes
                .iter()
                .filter(|x| x.layer() == layer && f(x))
                .count()
        };
        assert_eq!(
            count(Layer::Cut, &|x| matches!(
                x,
                Shape::Polyline { closed: true, .. }
            )),
            n
        );
        assert_eq!(count(Layer::Label, &|_| true), n);
        assert_eq!(count(Layer::Reference, &|_| true), 1);
        let panels = layout
            .parts_on_sheet(s)
            .filter(|&i| parts[i].id.starts_with('P'))
            .count();
        assert_eq!(count(Layer::Engrave, &|_| true), panels);
        assert_eq!(count(Layer::Drill, &|_| true), panels);
        // Each label's insertion point lies inside its part.
        let mut labels = sheet.shapes.iter().filter_map(|x| match x {
            Shape::Text {
                at, height, text, ..
            } => Some((*at, *height, text.clone())),
            _ => None,
        });
        for i in layout.parts_on_sheet(s) {
            let (at, h, text) = labels.next().unwrap();
            assert_eq!(text, parts[i].id);
            assert!(h > 0.0 && h <= 0.25 + 1e-12);
            let poly = layout.placed_outline(&parts[i], i);
            assert!(
                cpmesh_fab::geom::point_in_polygon([at.x, at.y], &poly),
                "{text}"
            );
        }
    }

    let dir = tmpdir("dxf");
    let mut dxf = DxfSheetWriter::new(Units::Millimetres);
    draw_sheets(&layout, &parts, &mut dxf);
    let files = dxf.write_sheets(&dir, "sheet").unwrap();
    // Numbered 1.., padded to the sheet count (cpmesh_fab::id).
    let first = format!(
        "sheet_{}.dxf",
        cpmesh_fab::IdFormat::number(0, layout.sheets)
    );
    assert_eq!(files[0].file_name().unwrap().to_string_lossy(), first);
    if require(
        "python3 with ezdxf",
        Command::new("python3").args(["-c", "import ezdxf"]),
    ) {
        for (s, f) in files.iter().enumerate() {
            let out = Command::new("python3")
                .arg(check_dxf_script())
                .arg(f)
                .output()
                .unwrap();
            let text = String::from_utf8_lossy(&out.stdout);
            assert!(
                out.status.success(),
                "ezdxf: {text}{}",
                String::from_utf8_lossy(&out.stderr)
            );
            let n = layout.parts_on_sheet(s).count();
            assert!(text.contains(&format!("closed CUT {n}\n")), "{text}");
            assert!(text.contains("errors 0\nfixes 0\n"), "{text}");
        }
    }

    let mut pdf = PdfWriter::new(PdfOptions {
        project: "fab test".into(),
        ..Default::default()
    });
    draw_sheets(&layout, &parts, &mut pdf);
    pdf.add_text_page("Summary", &["sheets: 2".to_string()]);
    let path = dir.join("cut_sheets.pdf");
    pdf.finish_to_file(&path).unwrap();
    if require("qpdf", Command::new("qpdf").arg("--version")) {
        let out = Command::new("qpdf")
            .arg("--check")
            .arg(&path)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "qpdf: {}",
            String::from_utf8_lossy(&out.stdout)
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn cp_mesh_panels_nest_at_high_material_use() {
    use cpmesh_cp::{CpMesh, CpOptions, optimize};
    use cpmesh_surface::demo::{Connectivity, demo_surface, disk_patch};
    let surface = demo_surface();
    let (positions, triangles) = disk_patch(&surface, 10, Connectivity::Regular, 0.02, 1);
    let result = optimize(
        &positions,
        &triangles,
        Arc::new(surface),
        &CpOptions::default(),
        None,
    )
    .unwrap();
    let cp = CpMesh::from_result(&result, &triangles);
    let set = panels_from_cp(&cp, &PanelOptions::default()).unwrap();
    assert_eq!(set.parts.len(), triangles.len());
    // 600 faces: P001 … P600.
    assert_eq!(set.parts[0].id, "P001");
    for (f, p) in set.parts.iter().enumerate() {
        // Exact flattening: 1e-12 relative, as for flattening_is_an_isometry.
        assert!(p.flatness_error <= 1e-12, "{} {}", p.id, p.flatness_error);
        // The incircle's flattened centre is the 2D incentre: it is r from every edge.
        let (c, r) = p.engrave_circles[0];
        let inc = &cp.geometry.incircles[f];
        assert_eq!(r, inc.radius);
        for i in 0..3 {
            let d =
                cpmesh_fab::geom::point_segment_distance(c, p.outline[i], p.outline[(i + 1) % 3]);
            // Incircle from the CP geometry vs. our 2D frame: both are rounding-exact, so
            // 1e-9 relative catches a wrong frame while allowing the solver's own rounding.
            assert!((d - r).abs() <= 1e-9 * r, "{} edge {i}: {d} vs {r}", p.id);
        }
    }
    let obj = panels_obj(&cp, &set).unwrap();
    assert_eq!(obj.matches("\ng P").count(), triangles.len());
    assert!(obj.contains("\ng P001\nf "));

    let t = std::time::Instant::now();
    let layout = nest(&set.parts, &SheetSpec::default()).unwrap();
    let secs = t.elapsed().as_secs_f64();
    check_layout(&set.parts, &layout);
    let st = layout.stats(&set.parts);
    eprintln!(
        "CP panels (10 rings, {} faces): {st:?} in {secs:.3} s ({:?})",
        set.parts.len(),
        layout.rows
    );
    assert!(st.material_use >= 0.75, "{st:?}");
}

/// Mixed stock: quantities are respected, every part is placed once, and the last
/// sheet is the smallest size that takes what is left (here 40 triangles fill less
/// than one small sheet, so the small size is chosen).
#[test]
fn stock_list_with_quantities_and_mixed_sizes() {
    use cpmesh_fab::{StockSheet, nest_stock};
    let parts = triangles(300, 21);
    let spec = SheetSpec::default();
    let stock = [
        StockSheet {
            width: 25.0,
            height: 12.5,
            count: Some(2),
        },
        StockSheet {
            width: 12.5,
            height: 12.5,
            count: None,
        },
    ];
    let layout = nest_stock(&parts, &spec, &stock).unwrap();
    check_layout(&parts, &layout);
    let big = layout.sheet_sizes.iter().filter(|s| s[0] == 25.0).count();
    assert!(big <= 2, "{:?}", layout.sheet_sizes);
    let st = layout.stats(&parts);
    let uses = layout.sheet_use(&parts);
    assert_eq!(uses.iter().map(|u| u.parts).sum::<usize>(), parts.len());
    let bought: f64 = uses.iter().map(|u| u.width * u.height).sum();
    assert!((bought - st.bought_area).abs() <= 1e-9 * bought);
    assert!(st.sheets >= st.sheets_lower_bound);

    let few = triangles(40, 22);
    let l = nest_stock(&few, &spec, &stock).unwrap();
    check_layout(&few, &l);
    assert_eq!(
        l.sheet_sizes,
        vec![[12.5, 12.5]],
        "the small sheet suffices"
    );

    // Too few sheets: a clear error, not a partial layout.
    let short = [StockSheet {
        width: 25.0,
        height: 12.5,
        count: Some(1),
    }];
    let err = nest_stock(&parts, &spec, &short).unwrap_err();
    assert!(err.to_string().contains("stock list runs out"), "{err}");
}

/// With a big and a small unlimited size, a last sheet that is only partly filled is
/// bought small: the layout stays valid, keeps the big-only sheet count, buys no more
/// area than the big-only layout, and its last sheet is the small size whenever the
/// big-only layout's last sheet holds less than one small sheet's usable area.
#[test]
fn a_partial_last_sheet_is_bought_in_the_smaller_size() {
    use cpmesh_fab::{StockSheet, nest_stock};
    let spec = SheetSpec::default();
    let big = StockSheet {
        width: 25.0,
        height: 12.5,
        count: None,
    };
    let small = StockSheet {
        width: 12.5,
        height: 12.5,
        count: None,
    };
    let mut shrunk = 0;
    for (n, seed) in [(110, 31), (125, 32), (215, 33), (260, 34)] {
        let parts = triangles(n, seed);
        let big_only = nest_stock(&parts, &spec, &[big]).unwrap();
        let mixed = nest_stock(&parts, &spec, &[big, small]).unwrap();
        check_layout(&parts, &mixed);
        let (a, b) = (mixed.stats(&parts), big_only.stats(&parts));
        assert!(
            a.sheets <= b.sheets,
            "{n}: {} > {} sheets",
            a.sheets,
            b.sheets
        );
        assert!(a.bought_area <= b.bought_area * (1.0 + 1e-12), "{n}");
        let last_area = big_only.sheet_use(&parts).last().unwrap().part_area;
        // Half the small sheet's usable area: the packer fills near-equilateral
        // triangles far above 50 %, so such a remainder always fits one small sheet.
        if last_area < 0.5 * spec.usable_area_of([small.width, small.height]) {
            assert_eq!(
                *mixed.sheet_sizes.last().unwrap(),
                [small.width, small.height],
                "{n} parts: last sheet holds {last_area:.1} but was bought big"
            );
            assert!(a.bought_area < b.bought_area, "{n}");
            shrunk += 1;
        }
    }
    assert!(
        shrunk > 0,
        "no case had a partial last sheet: the test checks nothing"
    );
}

/// True shape: L-shaped parts nest into each other's notch, which their convex hulls
/// (or bounding boxes) could not: more of them fit on a sheet than hulls allow.
#[test]
fn non_convex_parts_use_their_notches() {
    let l_shape = |i: usize| {
        part(
            format!("L{i:03}"),
            vec![
                [0.0, 0.0],
                [3.0, 0.0],
                [3.0, 1.0],
                [1.0, 1.0],
                [1.0, 3.0],
                [0.0, 3.0],
            ],
        )
    };
    // Three rows of nine fill one sheet (the last sheet of a longer run would be partly
    // empty, which says nothing about the shapes).
    let parts: Vec<FlatPart> = (0..27).map(l_shape).collect();
    let spec = SheetSpec {
        width: 20.0,
        height: 10.0,
        margin: 0.1,
        spacing: 0.05,
        rotation: cpmesh_fab::Rotation::Any,
    };
    let layout = nest(&parts, &spec).unwrap();
    check_layout(&parts, &layout);
    let st = layout.stats(&parts);
    // Hull area 7 (the triangle over the notch included) against part area 5: parts
    // whose hulls do not overlap cover at most 5/7 = 71.4 % of any region. Interlocked
    // pairs (4.05 x 3 for two) reach about 74 % of the used area.
    assert_eq!(st.sheets, 1, "{st:?}");
    assert!(st.used_area_material_use > 5.0 / 7.0, "{st:?}");
}

/// Drill holes lie wholly inside their part, also for marks given on the cut line
/// (the node-axis points at a plate's ends).
#[test]
fn drill_marks_lie_inside_their_part() {
    let mut p = part(
        "B1".into(),
        vec![[0.0, 0.0], [4.0, 0.0], [3.8, 0.6], [0.2, 0.6]],
    );
    // On the end edges' midpoints (the cut line) and one well inside.
    p.drill_marks = vec![[0.1, 0.3], [3.9, 0.3], [2.0, 0.3]];
    for r in [0.01, 0.05, 0.1] {
        let holes = p.drill_positions(r);
        assert_eq!(holes.len(), 3);
        for (k, c) in holes.iter().enumerate() {
            assert!(
                cpmesh_fab::geom::point_in_polygon(*c, &p.outline),
                "{k} {c:?}"
            );
            let d = (0..4)
                .map(|i| {
                    cpmesh_fab::geom::point_segment_distance(
                        *c,
                        p.outline[i],
                        p.outline[(i + 1) % 4],
                    )
                })
                .fold(f64::INFINITY, f64::min);
            // At least the radius from the cut line (1e-12 for rounding): the hole is inside.
            assert!(
                d >= r - 1e-12,
                "hole {k} at {c:?}: {d} from the outline, radius {r}"
            );
        }
        // A mark already well inside stays where it is.
        assert_eq!(holes[2], [2.0, 0.3]);
    }
}

/// Arcs turn and move with their part: on the sheet, every arc of a nested part keeps
/// its radius, sweeps as much as before, and runs through the placed images of its
/// original points (1e-12 of the part size: one rotation and shift of each point).
#[test]
fn arcs_move_with_their_part() {
    use cpmesh_fab::{ArcOperation, PartArc};
    let mut parts = triangles(40, 5);
    for p in &mut parts {
        // A corner arc at the first vertex, between its two edges, inside the part.
        let o = p.outline.clone();
        let ang = |q: P2| (q[1] - o[0][1]).atan2(q[0] - o[0][0]);
        let (a1, a2) = (ang(o[1]), ang(o[2]));
        p.arcs.push(PartArc {
            centre: o[0],
            radius: 0.3,
            start: a1,
            end: a2,
            operation: ArcOperation::Cut,
        });
    }
    let layout = nest(&parts, &SheetSpec::default()).unwrap();
    check_layout(&parts, &layout);
    let mut turned = 0;
    for (i, p) in parts.iter().enumerate() {
        let pl = &layout.placements[i];
        let a = &p.arcs[0];
        let b = pl.apply_arc(a);
        assert_eq!(b.radius, a.radius);
        assert!((b.sweep() - a.sweep()).abs() <= 1e-12, "{}", p.id);
        for k in 0..=4 {
            let t = k as f64 / 4.0;
            let want = pl.apply(a.point_at(a.start + t * a.sweep()));
            let got = b.point_at(b.start + t * b.sweep());
            let d = (want[0] - got[0]).hypot(want[1] - got[1]);
            assert!(d <= 1e-12 * 3.0, "{}: {d}", p.id);
        }
        // And the placed arc lies inside the placed outline (its points are inside
        // the corner's wedge at 0.3 of edges ≥ 2).
        let outline = layout.placed_outline(p, i);
        let mid = b.point_at(b.start + 0.5 * b.sweep());
        assert!(
            cpmesh_fab::geom::point_in_polygon(mid, &outline),
            "{}",
            p.id
        );
        if pl.rotation.abs() > 1e-9 {
            turned += 1;
        }
    }
    assert!(turned > 0, "no part was turned: the test checks nothing");
}

/// The improvement phase keeps every constraint, never needs more sheets or more
/// bought area than the constructive start, and repeats itself exactly for the same
/// seed and budget (the budget is counted in place searches, so the wall clock plays
/// no part: the time limit here is far above what the budget takes).
#[test]
fn improvement_never_adds_sheets_and_repeats_exactly() {
    use cpmesh_fab::{NestOptions, StockSheet, nest_stock, nest_stock_with};
    let parts = triangles(160, 11);
    let spec = SheetSpec {
        width: 12.0,
        height: 6.0,
        margin: 0.1,
        spacing: 0.05,
        rotation: cpmesh_fab::Rotation::Any,
    };
    let stock = [
        StockSheet {
            width: 12.0,
            height: 6.0,
            count: None,
        },
        StockSheet {
            width: 8.0,
            height: 4.0,
            count: Some(3),
        },
    ];
    let start = nest_stock(&parts, &spec, &stock).unwrap();
    let options = NestOptions {
        time_limit: 1e6,
        seed: 5,
        evaluations: Some(30_000),
    };
    let mut improved_events = 0;
    let a = nest_stock_with(&parts, &spec, &stock, &options, &mut |p| {
        if matches!(p, cpmesh_fab::NestProgress::Improved { .. }) {
            improved_events += 1;
        }
    })
    .unwrap();
    let b = nest_stock_with(&parts, &spec, &stock, &options, &mut |_| {}).unwrap();
    assert_eq!(a, b, "same input, seed and budget: the same layout");
    check_layout(&parts, &a);
    let (sa, s0) = (a.stats(&parts), start.stats(&parts));
    assert!(a.sheets <= start.sheets, "{} > {}", a.sheets, start.sheets);
    assert!(sa.bought_area <= s0.bought_area * (1.0 + 1e-12));
    // At most three of the small size were in stock.
    let small = a.sheet_sizes.iter().filter(|s| **s == [8.0, 4.0]).count();
    assert!(small <= 3, "{small} small sheets");
    println!(
        "start {} sheets / {:.2} bought, improved {} / {:.2} ({improved_events} improvements)",
        start.sheets, s0.bought_area, a.sheets, sa.bought_area
    );
}

/// Bad parts are refused before any nesting, naming the part and what is wrong.
#[test]
fn bad_parts_are_named_before_nesting() {
    let spec = SheetSpec::default();
    let ok = triangles(5, 3);
    // A bow tie: edges 0 (0,0)-(1,1) and 2 (1,0)-(0,1) cross.
    let mut parts = ok.clone();
    parts.push(part(
        "BOWTIE".into(),
        vec![[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]],
    ));
    let err = nest(&parts, &spec).unwrap_err().to_string();
    assert!(
        err.contains("BOWTIE") && err.contains("self-intersecting"),
        "{err}"
    );
    assert!(err.contains("edges 0 and 2"), "{err}");

    let mut parts = ok.clone();
    parts.push(part(
        "FLAT".into(),
        vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]],
    ));
    let err = nest(&parts, &spec).unwrap_err().to_string();
    assert!(err.contains("FLAT") && err.contains("zero area"), "{err}");

    // Larger than the only sheet (25 x 12.5 less 0.1 margins) in every orientation,
    // placed last so that it is the pre-check, not the packer, that finds it.
    let mut parts = ok;
    parts.push(part(
        "HUGE".into(),
        vec![[0.0, 0.0], [30.0, 0.0], [30.0, 14.0], [0.0, 14.0]],
    ));
    let err = nest(&parts, &spec).unwrap_err().to_string();
    assert!(
        err.contains("HUGE") && err.contains("does not fit"),
        "{err}"
    );
    assert!(
        err.contains("smaller edge length") && err.contains("larger stock"),
        "{err}"
    );
}

/// Half turns only: every part lies at 0° or 180°, and the layout keeps every kerf and
/// margin.
#[test]
fn half_turns_only_turn_parts_by_zero_or_half_a_turn() {
    use cpmesh_fab::{Rotation, nest_stock};
    let parts = plates(40, 5);
    let spec = SheetSpec {
        width: 12.0,
        height: 6.0,
        margin: 0.1,
        spacing: 0.05,
        rotation: Rotation::HalfTurns,
    };
    let layout = nest_stock(&parts, &spec, &[]).unwrap();
    check_layout(&parts, &layout);
    for p in &layout.placements {
        let d = p.rotation_deg();
        // 1e-9°: the angles are 0 and π exactly, up to normalising.
        assert!(
            d.abs() < 1e-9 || (d - 180.0).abs() < 1e-9,
            "a part turned by {d}°"
        );
    }
}

/// The kerf bound by hand: four unit squares 0.2 apart cannot share a 2.1 × 2.1 usable
/// area (they need 2.2 × 2.2), though their area (4) is below its 4.41. Each square's
/// 0.1-neighbourhood has 1 + 4 · 0.1 + π 0.01 = 1.4314, four of them 5.7257, more than
/// the grown usable area 4.41 + 0.2 · 4.2 + π 0.01 = 5.2814: 2 sheets, where the area
/// bound says 1. Without spacing both bounds agree.
#[test]
fn kerf_bound_counts_the_spacing_exactly() {
    use cpmesh_fab::{Rotation, kerf_lower_bound};
    let square: Vec<P2> = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let parts: Vec<FlatPart> = (0..4)
        .map(|i| part(format!("S{i}"), square.clone()))
        .collect();
    let mut spec = SheetSpec {
        width: 2.3,
        height: 2.3,
        margin: 0.1,
        spacing: 0.2,
        rotation: Rotation::Any,
    };
    assert_eq!(kerf_lower_bound(&parts, &spec, &[[2.3, 2.3]]), 2);
    // A 2.4 × 2.4 sheet (usable 2.2 × 2.2) holds them: the bound must allow 1.
    assert_eq!(kerf_lower_bound(&parts, &spec, &[[2.4, 2.4]]), 1);
    spec.spacing = 0.0;
    assert_eq!(kerf_lower_bound(&parts, &spec, &[[2.3, 2.3]]), 1);
    // An L-shaped (non-convex) part counts with its area alone.
    let l_shape = vec![
        [0.0, 0.0],
        [2.0, 0.0],
        [2.0, 1.0],
        [1.0, 1.0],
        [1.0, 2.0],
        [0.0, 2.0],
    ];
    let spec = SheetSpec {
        spacing: 0.2,
        ..spec
    };
    let parts = vec![part("L".into(), l_shape)];
    assert_eq!(kerf_lower_bound(&parts, &spec, &[[1.9, 1.9]]), 1);
}
