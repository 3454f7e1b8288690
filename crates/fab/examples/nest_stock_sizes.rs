//! Experiment: the constructive start on each stock format alone and on all three, on
//! generated triangles or on the triangles of a panels OBJ (as `fab.panels` writes it,
//! in metres: each face flattened by its edge lengths, without the panels' offsets).
//!
//!     cargo run --release -p cpmesh-fab --example nest_stock_sizes -- [PARTS [SIDE_M] | PANELS.obj]
//!
//! With `SVG_DIR` set, the first, middle and last sheet of each layout are drawn there.
use cpmesh_fab::{FlatPart, SheetSpec, StockSheet, nest_stock};
#[path = "nest_mixed.rs"]
#[allow(dead_code)]
mod mixed;
fn main() {
    let mut args = std::env::args().skip(1);
    let first = args.next().unwrap_or_else(|| "1000".into());
    let parts: Vec<FlatPart> = if first.ends_with(".obj") {
        obj_triangles(&std::fs::read_to_string(&first).expect("read the OBJ"))
    } else {
        let n: usize = first.parse().expect("PARTS or a panels OBJ");
        match args.next() {
            Some(side) => mixed::cp_triangles(n, side.parse().unwrap(), 28),
            None => mixed::mixed_triangles(n, 28),
        }
    };
    let spec = SheetSpec {
        width: 3.0,
        height: 1.5,
        margin: 0.01,
        spacing: 0.003,
        rotation: cpmesh_fab::Rotation::Any,
    };
    let all = [[3.0, 1.5], [2.5, 1.25], [2.0, 1.0]];
    let mut sets: Vec<Vec<[f64; 2]>> = all.iter().map(|s| vec![*s]).collect();
    sets.push(all.to_vec());
    for set in sets {
        let stock: Vec<StockSheet> = set
            .iter()
            .map(|s| StockSheet {
                width: s[0],
                height: s[1],
                count: None,
            })
            .collect();
        let t = std::time::Instant::now();
        match nest_stock(&parts, &spec, &stock) {
            Ok(l) => {
                let st = l.stats(&parts);
                let mut per: Vec<([f64; 2], usize)> = Vec::new();
                for s in &l.sheet_sizes {
                    match per.iter_mut().find(|(z, _)| z == s) {
                        Some((_, c)) => *c += 1,
                        None => per.push((*s, 1)),
                    }
                }
                if let Ok(dir) = std::env::var("SVG_DIR") {
                    for sh in [0usize, l.sheets / 2, l.sheets - 1] {
                        let sz = l.sheet_sizes[sh];
                        let mut svg = format!(
                            "<svg xmlns='http://www.w3.org/2000/svg' width='{}' height='{}' viewBox='0 0 {} {}'><rect width='100%' height='100%' fill='white'/>",
                            sz[0] * 300.0,
                            sz[1] * 300.0,
                            sz[0],
                            sz[1]
                        );
                        for i in l.parts_on_sheet(sh) {
                            let o = l.placed_outline(&parts[i], i);
                            let pts: Vec<String> = o
                                .iter()
                                .map(|p| format!("{},{}", p[0], sz[1] - p[1]))
                                .collect();
                            svg += &format!(
                                "<polygon points='{}' fill='#8ac' stroke='black' stroke-width='0.004'/>",
                                pts.join(" ")
                            );
                        }
                        svg += "</svg>";
                        std::fs::write(format!("{dir}/s{}_{sh}.svg", set.len()), svg).unwrap();
                    }
                }
                println!(
                    "{set:?}: {} sheets {per:?} bought {:.2} m2 use {:.1} % {:.1}s",
                    st.sheets,
                    st.bought_area,
                    100.0 * st.bought_material_use,
                    t.elapsed().as_secs_f64()
                );
            }
            Err(e) => println!("{set:?}: {e}"),
        }
    }
}

/// The faces of an OBJ, each laid flat: first edge on +x, third point above it.
fn obj_triangles(text: &str) -> Vec<FlatPart> {
    let mut v: Vec<[f64; 3]> = Vec::new();
    let mut parts = Vec::new();
    for line in text.lines() {
        let mut w = line.split_whitespace();
        match w.next() {
            Some("v") => {
                let c: Vec<f64> = w
                    .take(3)
                    .map(|x| x.parse().expect("a coordinate"))
                    .collect();
                v.push([c[0], c[1], c[2]]);
            }
            Some("f") => {
                let i: Vec<usize> = w
                    .map(|x| {
                        x.split('/')
                            .next()
                            .unwrap()
                            .parse::<usize>()
                            .expect("an index")
                            - 1
                    })
                    .collect();
                let d = |a: usize, b: usize| {
                    let (p, q) = (v[i[a]], v[i[b]]);
                    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
                };
                let (ab, bc, ca) = (d(0, 1), d(1, 2), d(2, 0));
                let x = (ab * ab + ca * ca - bc * bc) / (2.0 * ab);
                let y = (ca * ca - x * x).max(0.0).sqrt();
                parts.push(FlatPart {
                    id: format!("P{}", parts.len() + 1),
                    kind: "panel".into(),
                    outline: vec![[0.0, 0.0], [ab, 0.0], [x, y]],
                    engrave_circles: vec![],
                    engrave_lines: vec![],
                    drill_marks: vec![],
                    flatness_error: 0.0,
                    arcs: Vec::new(),
                });
            }
            _ => {}
        }
    }
    parts
}
