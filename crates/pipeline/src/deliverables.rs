//! The files every run with a 3D output (an OBJ file) writes for people beside the
//! stages' own: `model.glb` (every 3D output as one glTF model) and `report.html` (the
//! 3D report), made by `cpmesh-report` from the files the stages wrote.

use std::path::Path;

use crate::context::{FileRecord, StageError, write_atomic};
use crate::resolve::ResolvedPipeline;
use crate::stage_report::{SUMMARY_METRICS, StageReport, warnings_of};

/// Write the model and the report into `dir` (the staging folder) and return their
/// records for the manifest.
pub(crate) fn write(
    p: &ResolvedPipeline,
    reports: &[StageReport],
    dir: &Path,
    program_version: &str,
) -> Result<Vec<FileRecord>, StageError> {
    let files: Vec<String> = reports
        .iter()
        .flat_map(|r| r.files.iter().map(|f| f.path.clone()))
        .collect();
    // A run without any 3D output (only tables or drawings) has nothing to show in 3D.
    if !files.iter().any(|f| f.ends_with(".obj")) {
        return Ok(Vec::new());
    }
    let summary = cpmesh_report::JobSummary {
        project: p.project.name.clone(),
        description: p.project.description.clone(),
        units: p.project.units.clone(),
        stages: reports
            .iter()
            .map(|s| cpmesh_report::StageSummary {
                id: s.id.0.clone(),
                run: s.name.to_string(),
                items: SUMMARY_METRICS
                    .iter()
                    .filter_map(|m| {
                        let v = s.metrics.iter().find(|(k, _)| k == m.key)?;
                        Some((m.label.to_string(), m.format.show(&v.1)))
                    })
                    .collect(),
            })
            .collect(),
        warnings: warnings_of(reports)
            .into_iter()
            .map(|(id, w)| (id.0.clone(), w))
            .collect(),
    };
    let metres_per_unit = p.project.unit().mm_per_unit() / 1000.0;
    let made = cpmesh_report::build(
        dir,
        &files,
        metres_per_unit,
        &summary,
        &format!("cpmesh {program_version}"),
    )
    .map_err(|e| StageError::msg(e.to_string()))?;
    Ok(vec![
        write_atomic(dir, cpmesh_report::MODEL_GLB, |w| {
            w.write_all(&made.model_glb)
        })?,
        write_atomic(dir, cpmesh_report::REPORT_HTML, |w| {
            w.write_all(made.report_html.as_bytes())
        })?,
    ])
}
