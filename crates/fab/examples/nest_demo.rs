//! Nests the panels of the demo CP mesh and writes the sheets as one PDF.
//!
//! `cargo run --release -p cpmesh-fab --example nest_demo -- [RINGS] [OUT.pdf]`

use std::sync::Arc;

use cpmesh_cp::{CpMesh, CpOptions, optimize};
use cpmesh_export::{PdfOptions, PdfWriter};
use cpmesh_fab::{PanelOptions, SheetSpec, draw_sheets, nest, panels_from_cp};
use cpmesh_surface::demo::{Connectivity, demo_surface, disk_patch};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let rings: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(10);
    let out = args.next().unwrap_or_else(|| "nest_demo.pdf".into());
    let surface = demo_surface();
    let (p, t) = disk_patch(&surface, rings, Connectivity::Regular, 0.02, 1);
    let r = optimize(&p, &t, Arc::new(surface), &CpOptions::default(), None)?;
    let cp = CpMesh::from_result(&r, &t);
    let set = panels_from_cp(&cp, &PanelOptions::default())?;
    let t0 = std::time::Instant::now();
    let layout = nest(&set.parts, &SheetSpec::default())?;
    let secs = t0.elapsed().as_secs_f64();
    println!(
        "{} panels, {:?}, rows {:?}, {secs:.3} s",
        set.parts.len(),
        layout.stats(&set.parts),
        layout.rows
    );
    let mut pdf = PdfWriter::new(PdfOptions::default());
    draw_sheets(&layout, &set.parts, &mut pdf);
    pdf.finish_to_file(std::path::Path::new(&out))?;
    Ok(())
}
