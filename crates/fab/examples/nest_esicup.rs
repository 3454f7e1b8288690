//! ESICUP strip packing with cpmesh's nester: density beside sparrow's.
//!
//!     cargo run --release -p cpmesh-fab --example nest_esicup
//!
//! The instances (tests/data/esicup/, from sparrow's repository, see the README
//! there) are strips of a fixed height to be packed as short as possible, with no
//! spacing. cpmesh's nester fills fixed sheets, so the strip is one sheet of the
//! instance's height, no margin and no spacing, and its length is found by bisection:
//! the shortest length at which every item nests on one sheet (to 0.1 % of the
//! length). Orientations: the instances allow 0° and 180°, which is the nester's
//! `Rotation::HalfTurns`. Density = item area / (strip height × length).
//! Sparrow's figures are its 60 s runs measured on this 2-core machine.

use std::path::PathBuf;
use std::time::Instant;

use cpmesh_fab::{FlatPart, Rotation, SheetSpec, StockSheet, nest_stock};

/// Sparrow's density at 60 s, measured on the same machine.
const SPARROW_60S: [(&str, f64); 4] = [
    ("swim", 74.5),
    ("shirts", 87.9),
    ("trousers", 91.0),
    ("albano", 88.4),
];

fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/esicup")
}

/// The instance's strip height and its items, one part per demanded copy.
fn load(name: &str) -> (f64, Vec<FlatPart>) {
    let path = data_dir().join(format!("{name}.json"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let json: serde_json::Value = serde_json::from_str(&text).expect("instance is JSON");
    let height = json["strip_height"].as_f64().expect("strip_height");
    let mut parts = Vec::new();
    for item in json["items"].as_array().expect("items") {
        let shape = &item["shape"];
        assert_eq!(
            shape["type"], "simple_polygon",
            "{name}: only simple polygons"
        );
        let mut outline: Vec<[f64; 2]> = shape["data"]
            .as_array()
            .expect("shape data")
            .iter()
            .map(|p| [p[0].as_f64().expect("x"), p[1].as_f64().expect("y")])
            .collect();
        if outline.len() > 1 && outline.first() == outline.last() {
            outline.pop();
        }
        if cpmesh_fab::geom::signed_area(&outline) < 0.0 {
            outline.reverse();
        }
        let demand = item["demand"].as_u64().expect("demand");
        for k in 0..demand {
            parts.push(FlatPart {
                id: format!("I{}-{}", item["id"], k + 1),
                kind: "item".into(),
                outline: outline.clone(),
                engrave_circles: vec![],
                engrave_lines: vec![],
                drill_marks: vec![],
                flatness_error: 0.0,
                arcs: Vec::new(),
            });
        }
    }
    (height, parts)
}

/// Whether every part nests on one `length` × `height` sheet.
fn fits(parts: &[FlatPart], spec: &SheetSpec, length: f64, height: f64) -> bool {
    let one = [StockSheet {
        width: length,
        height,
        count: Some(1),
    }];
    nest_stock(parts, spec, &one).is_ok_and(|l| l.sheets == 1)
}

fn main() {
    println!("| instance | items | strip height | length | density | sparrow 60 s | seconds |");
    println!("|---|---|---|---|---|---|---|");
    for (name, sparrow) in SPARROW_60S {
        let t = Instant::now();
        let (height, parts) = load(name);
        let area: f64 = parts.iter().map(FlatPart::area).sum();
        let spec = SheetSpec {
            width: 1.0,
            height,
            margin: 0.0,
            spacing: 0.0,
            rotation: Rotation::HalfTurns,
        };
        // Bracket: the area bound is infeasible (or exact); double until it fits.
        let mut lo = area / height;
        let mut hi = 2.0 * lo;
        while !fits(&parts, &spec, hi, height) {
            lo = hi;
            hi *= 2.0;
        }
        while hi - lo > 1e-3 * hi {
            let mid = 0.5 * (lo + hi);
            if fits(&parts, &spec, mid, height) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        // The sheet length found, or shorter: what the parts reach.
        let one = [StockSheet {
            width: hi,
            height,
            count: Some(1),
        }];
        let layout = nest_stock(&parts, &spec, &one).expect("the bracket fits");
        let reach = (0..parts.len())
            .map(|i| cpmesh_fab::geom::bounds(&layout.placed_outline(&parts[i], i)).1[0])
            .fold(0.0, f64::max);
        println!(
            "| {name} | {} | {height} | {reach:.1} | {:.1} % | {sparrow:.1} % | {:.2} |",
            parts.len(),
            100.0 * area / (height * reach),
            t.elapsed().as_secs_f64()
        );
    }
}
