//! Deliverables for the people who receive a job: every 3D output of a run as one glTF
//! 2.0 model (`model.glb`, for the architect's Rhino or Blender model) and a
//! self-contained 3D report (`report.html`, opened from the file system, no network).
//!
//! The inputs are the files the stages wrote: their OBJ files (one group per part,
//! named by its id) are the layers, their CSV tables with an `id` column give each
//! part its properties. [`build`] reads them and returns the two files' contents; the
//! pipeline writes them into the output folder with the rest of the run.

pub mod html;
pub mod model;
pub mod obj;
pub mod tables;

use std::path::Path;

pub use html::{JobSummary, StageSummary};
pub use model::{Layer, Part};

/// The model's file name in the output folder.
pub const MODEL_GLB: &str = "model.glb";
/// The report's file name in the output folder.
pub const REPORT_HTML: &str = "report.html";

/// Why the deliverables could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{file}:{line}: {message}")]
    Obj {
        file: String,
        line: usize,
        message: String,
    },
    #[error("{file}: {source}")]
    Csv {
        file: String,
        #[source]
        source: csv::Error,
    },
    #[error("reading `{file}`: {source}")]
    Read {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("glTF model: {0}")]
    Model(String),
}

/// The contents of `model.glb` and `report.html`.
#[derive(Debug)]
pub struct Deliverables {
    pub model_glb: Vec<u8>,
    pub report_html: String,
}

/// Read the run's files (`files`: paths relative to `dir`, `/`-separated, in the order
/// the stages wrote them) and make the model and the report. Model coordinates are in
/// units of `metres_per_unit` metres, z up.
pub fn build(
    dir: &Path,
    files: &[String],
    metres_per_unit: f64,
    summary: &JobSummary,
    generator: &str,
) -> Result<Deliverables, ReportError> {
    let read = |rel: &str| {
        std::fs::read_to_string(dir.join(rel)).map_err(|source| ReportError::Read {
            file: rel.to_string(),
            source,
        })
    };
    let mut part_tables = tables::PartTables::default();
    for f in files.iter().filter(|f| f.ends_with(".csv")) {
        part_tables.add_csv(f, &read(f)?)?;
    }
    let mut layers = Vec::new();
    for f in files.iter().filter(|f| f.ends_with(".obj")) {
        let obj = obj::parse(f, &read(f)?)?;
        layers.push(layer_of(f, &obj, metres_per_unit, &part_tables));
    }
    let model_glb = model::model_glb(&layers, generator)?;
    let report_html = html::report_html(&model_glb, summary);
    Ok(Deliverables {
        model_glb,
        report_html,
    })
}

/// An OBJ file as a layer: a part per group (geometry before any group is a part named
/// by the file), with the properties the tables give its id.
pub fn layer_of(
    path: &str,
    obj: &obj::ObjFile,
    metres_per_unit: f64,
    part_tables: &tables::PartTables,
) -> Layer {
    let (folder, file) = path.rsplit_once('/').unwrap_or(("", path));
    let stem = file.strip_suffix(".obj").unwrap_or(file);
    let title = if folder.is_empty() {
        stem.to_string()
    } else {
        format!("{stem} ({folder})")
    };
    let parts = obj
        .groups
        .iter()
        .map(|g| {
            let id = if g.name.is_empty() {
                stem.to_string()
            } else {
                g.name.clone()
            };
            Part {
                properties: part_tables.properties(path, &id),
                id,
                triangles: g.triangles.clone(),
                segments: g.segments.clone(),
            }
        })
        .collect();
    Layer {
        path: path.to_string(),
        title,
        positions: obj
            .positions
            .iter()
            .map(|p| model::to_gltf_point(*p, metres_per_unit))
            .collect(),
        parts,
    }
}
