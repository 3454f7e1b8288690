//! `example.face_areas`: the area of every face of the CP mesh, one CSV row per
//! panel id, and the smallest, largest and total area as metrics.

use cpmesh_cp::CpMesh;
use cpmesh_fab::id::{IdFormat, IdKind};
use cpmesh_pipeline::{Recipient, Registry, Stage, StageContext, StageError, stage};

/// Adds this crate's stage (`cpmesh::main_with` calls it).
pub fn register(registry: &mut Registry) {
    registry.add(Box::new(FaceAreas));
}

struct FaceAreas;

#[stage(
    name = "example.face_areas",
    summary = "Area of every face of the CP mesh (face_areas.csv, in model units squared)",
    input(cp, CpMesh, "the CP mesh"),
    files = ["face_areas.csv"],
)]
impl Stage for FaceAreas {
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let cp = ctx.input::<CpMesh>("cp")?;
        let p = &cp.positions;
        let areas: Vec<f64> = (cp.triangles.iter())
            .map(|t| t.map(|v| p[v as usize]))
            .map(|[a, b, c]| 0.5 * (b - a).cross(c - a).length())
            .collect();
        let ids = IdFormat::new(IdKind::Panel, areas.len());
        // Units go into column names, as in every table of a run (`area_m2`).
        let area_column = format!("area_{}2", ctx.units());
        let doc = format!(
            "## face_areas.csv\n\nOne row per face of the CP mesh: `panel` its id, `{area_column}` its area.\n"
        );
        ctx.write_documented("face_areas.csv", doc, |w| {
            let mut csv = csv::Writer::from_writer(w);
            csv.write_record(["panel", &area_column])?;
            for (i, area) in areas.iter().enumerate() {
                csv.write_record([ids.id(i), area.to_string()])?;
            }
            csv.flush()
        })?;
        ctx.deliver(Recipient::Architect, "face_areas.csv");
        ctx.metric("faces", areas.len());
        ctx.metric(
            "area_min",
            areas.iter().copied().fold(f64::INFINITY, f64::min),
        );
        ctx.metric("area_max", areas.iter().copied().fold(0.0, f64::max));
        ctx.metric("area_total", areas.iter().sum::<f64>());
        Ok(())
    }
}
