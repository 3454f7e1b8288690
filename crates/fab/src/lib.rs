//! cpmesh-fab: flat parts, labels and sheet nesting.
//!
//! Generators describe what is to be cut as [`FlatPart`]s (2D outlines with engraving
//! and drill marks, each with a unique id); this crate lays them out on sheets and
//! draws the sheets into a `cpmesh_export::DrawingSink`.
//!
//! * [`flatten_triangle`] / [`panels_from_cp`]: the panels of a CP mesh, flattened by
//!   an exact isometry, incircle engraved, node axis (incircle centre) as drill mark;
//!   [`panels_obj`] is the 3D model with one OBJ group per part id, [`panels_dxf3d`]
//!   the 3D DXF with every part id as a TEXT in its panel.
//! * [`nest`] / [`nest_stock`]: deterministic true-shape row nesting tailored to
//!   near-congruent triangles, on one sheet size or a stock list of mixed sizes with
//!   quantities (see [`nest`](mod@nest) for the method and why no nesting crate is
//!   used), with [`Layout::stats`] (sheet count, material use, the area lower bound)
//!   and [`Layout::sheet_use`] per sheet.
//! * [`planar`]: polygon panels (quads, hexagons) — non-planarity, the coplanarity
//!   residual, exact flattening and the 3D OBJ with one group per part id.
//! * [`draw_sheets`]: every sheet with layers CUT, ENGRAVE, DRILL, LABEL, REFERENCE.
//!
//! * [`id`]: the one id convention of every user-visible file (`P001`, `B0042`, ...).
//!
//! All lengths are model units (the pipeline's project units).
//!
//! ```
//! use cpmesh_fab::{FlatPart, Rotation, SheetSpec, draw_sheets, nest};
//! use cpmesh_export::RecordingSink;
//!
//! let tri = |id: &str| FlatPart {
//!     id: id.into(),
//!     kind: "panel".into(),
//!     outline: vec![[0.0, 0.0], [2.0, 0.0], [1.0, 1.7]],
//!     engrave_circles: vec![([1.0, 0.577], 0.577)],
//!     engrave_lines: vec![],
//!     drill_marks: vec![[1.0, 0.577]],
//!     flatness_error: 0.0,
//!     arcs: vec![],
//! };
//! let parts: Vec<FlatPart> = (1..=30).map(|i| tri(&format!("P{i:04}"))).collect();
//! let spec = SheetSpec { width: 12.0, height: 6.0, margin: 0.1, spacing: 0.05, rotation: Rotation::Any };
//! let layout = nest(&parts, &spec)?;
//! let stats = layout.stats(&parts);
//! assert_eq!(stats.sheets, 1);
//! assert!(stats.material_use > 0.7, "{stats:?}"); // 30 × 1.7 of 11.8 × 5.8
//!
//! let mut rec = RecordingSink::new();
//! draw_sheets(&layout, &parts, &mut rec);
//! assert_eq!(rec.sheets.len(), 1);
//! assert_eq!(rec.sheets[0].notes, vec![("parts".to_string(), "30".to_string())]);
//! # Ok::<(), cpmesh_fab::FabError>(())
//! ```

pub mod draw;
pub mod flatten;
pub mod geom;
pub mod id;
pub mod nest;
pub mod panel_table;
pub mod part;
pub mod planar;
pub mod report;

pub use draw::{DrawOptions, draw_sheets, draw_sheets_with, sheet_name};
pub use flatten::{
    PanelOptions, flatten_triangle, flattening_error, panel_id, panels_dxf3d, panels_from_cp,
    panels_obj,
};
pub use id::{IdFormat, IdKind};
pub use nest::{
    DEFAULT_TIME_LIMIT, Layout, LayoutStats, NestOptions, NestProgress, Placement, Rotation,
    RowDirection, SheetSpec, SheetUse, StockSheet, kerf_lower_bound, nest, nest_stock,
    nest_stock_with,
};
pub use panel_table::{PanelEdge, panel_edges, panels_csv, panels_table};
pub use part::{ArcOperation, FlatPart, PartArc, PartSet};
pub use planar::{
    coplanarity, flatten_polygon, flattening_error_polygon, polygon_nonplanarity, polygon_part,
    polygons_obj,
};
pub use report::{
    CsvColumn, CsvTable, FigureRole, Report, ReportFigure, ReportTable, TableWriter,
    documented_headers,
};

/// Errors of flattening and nesting.
#[derive(Debug, thiserror::Error)]
pub enum FabError {
    #[error("invalid option: {0}")]
    InvalidOption(String),
    #[error("invalid input: {0}")]
    InvalidInput(String),
    #[error(
        "part {id} ({width:.4} x {height:.4} in its best orientation) does not fit inside the sheet margins of any stock size; use a smaller edge length or a larger stock format"
    )]
    PartTooLarge { id: String, width: f64, height: f64 },
    #[error(
        "the stock list runs out: its {sheets} sheets leave {left} parts unplaced; add sheets or sizes"
    )]
    StockExhausted { sheets: usize, left: usize },
    #[error(transparent)]
    Export(#[from] cpmesh_export::ExportError),
}
