//! The `circles.gaps` stage: approximate circle packings from a CP mesh (paper Fig. 13a,
//! b), one circle per vertex gap, built by [`cpmesh_circles::gaps`] with the method
//! chosen by option `method`:
//!
//! * `"tangent"` (Fig. 13a): per interior vertex the circle fitted tangent to the
//!   incircles around it (6-unknown least squares per circle);
//! * `"contacts"` (Fig. 13b): per vertex the least-squares circle through the contact
//!   points of its sphere with its neighbours (an approximate Schramm pattern with the
//!   incircles);
//! * `"sphere_plane"`: the fast variant, the sphere cut by the regression plane of its
//!   contact points.
//!
//! Files: `gap_circles.csv` (one row per circle: vertex, centre, normal, radius, error,
//! largest gap and overlap, largest angle deviation), `gap_circles_3d.dxf` (true 3D
//! CIRCLEs: gap circles on GAP_CIRCLES, incircles on INCIRCLES), `gaps_histogram.csv`
//! (signed gap / radius: `> 0` gap, `< 0` overlap), `error_map.svg` (top view, each gap
//! circle coloured by its error from blue = 0 to red = the largest error).
//!
//! Output `report` (Tables, [`cpmesh_fab::Report`]): a summary table, the histogram and
//! the error map (three colour bins: ENGRAVE blue ≤ median error, DRILL magenta ≤ 90th
//! percentile, CUT red above) for a PDF page of `fab.sheets`.
//!
//! Metrics: `circles`, `error_max`, `error_mean` (relative to each circle's radius;
//! for `tangent` the distance of the touching points from the circle, with
//! `tangent_angle_max_deg` the largest angle between an incircle's tangent there and
//! the circle's plane: nonzero wherever the faces around a vertex are not coplanar),
//! `gap_mean` (mean |signed gap| / R), `gap_max`, `overlap_max`, `gaps_histogram`
//! (bins), and for `contacts` / `sphere_plane` `angle_deviation_max_deg` and
//! `angle_deviation_mean_deg` (|90° − circle/incircle intersection angle|).
//!
//! A `sphere_plane` circle lies on its vertex sphere, which is orthogonal to the
//! incircles, so it crosses them at 90° wherever it meets them (its angle deviation is
//! round-off); its error is in missing the contact points. `contacts` circles miss them
//! less in the plane but leave the sphere, hence small angle deviations.
//!
//! Input: an exact CP mesh (refused otherwise unless `allow_inexact = true`).
//!
//! ```
//! use cpmesh_pipeline::Registry;
//! let mut r = Registry::new();
//! cpmesh_plugin_gaps::register(&mut r);
//! assert!(r.get("circles.gaps").is_some());
//! ```

use std::fmt::Write as _;

use cpmesh_circles::circle::plane_frame;
use cpmesh_circles::gaps::{GapCircle, GapMethod, gap_circles};
use cpmesh_circles::gate::check_exact;
use cpmesh_cp::CpMesh;
use cpmesh_export::{DrawingSink, Dxf3dWriter, Layer, Point2, RecordingSink, Units, format_number};
use cpmesh_fab::{CsvTable, Report, ReportFigure, ReportTable};
use cpmesh_mesh::Topology;
use cpmesh_pipeline::{
    CsvRow, Metrics, Registry, Stage, StageContext, StageError, StageOptions, stage,
};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Registers `circles.gaps`.
pub fn register(r: &mut Registry) {
    r.add(Box::new(CirclesGaps));
}

/// `circles.gaps`.
#[derive(Debug)]
pub struct CirclesGaps;

#[derive(Deserialize, StageOptions)]
#[serde(deny_unknown_fields)]
struct Options {
    /// tangent: fit tangent to the incircles around each interior vertex (Fig. 13a); contacts: least-squares circle through the sphere's contact points (Fig. 13b); sphere_plane: sphere ∩ regression plane of its contact points (fast)
    #[option(values = ["tangent", "contacts", "sphere_plane"], default = "tangent")]
    method: String,
    /// Bins of the signed-gap histogram
    #[option(default = 20, min = 1, max = 1000)]
    histogram_bins: u32,
    /// Build from a CP mesh with δ_bp > 1e-12 instead of refusing it
    #[option(default = false)]
    allow_inexact: bool,
}

/// Summary numbers of a set of gap circles (all relative to each circle's radius
/// except the angles).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GapStats {
    pub circles: usize,
    pub error_max: f64,
    pub error_mean: f64,
    pub gap_mean: f64,
    pub gap_max: f64,
    pub overlap_max: f64,
    pub angle_deviation_max_deg: Option<f64>,
    pub angle_deviation_mean_deg: Option<f64>,
    pub gaps_histogram: Vec<HistogramBin>,
}

/// One bin of the signed-gap histogram: [lo, hi) (the last bin includes hi).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HistogramBin {
    pub lo: f64,
    pub hi: f64,
    pub count: usize,
}

/// The statistics of `circles`, with `bins` equal histogram bins over the signed gaps.
pub fn stats(circles: &[GapCircle], bins: usize) -> GapStats {
    let gaps: Vec<f64> = circles
        .iter()
        .flat_map(|c| c.gaps.iter().copied())
        .collect();
    let angles: Vec<f64> = circles
        .iter()
        .flat_map(|c| c.angle_deviation_deg.iter().copied())
        .collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let (lo, hi) = gaps
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &g| {
            (a.min(g), b.max(g))
        });
    let mut hist = Vec::new();
    if !gaps.is_empty() {
        let bins = bins.max(1);
        let width = if hi > lo {
            (hi - lo) / bins as f64
        } else {
            1.0
        };
        let mut counts = vec![0usize; bins];
        for &g in &gaps {
            let k = (((g - lo) / width) as usize).min(bins - 1);
            counts[k] += 1;
        }
        hist = counts
            .into_iter()
            .enumerate()
            .map(|(k, count)| HistogramBin {
                lo: lo + k as f64 * width,
                hi: lo + (k + 1) as f64 * width,
                count,
            })
            .collect();
    }
    let errors: Vec<f64> = circles.iter().map(|c| c.error).collect();
    GapStats {
        circles: circles.len(),
        error_max: errors.iter().copied().fold(0.0, f64::max),
        error_mean: mean(&errors),
        gap_mean: gaps.iter().map(|g| g.abs()).sum::<f64>() / gaps.len().max(1) as f64,
        gap_max: gaps.iter().copied().fold(0.0, f64::max),
        overlap_max: gaps.iter().map(|g| -g).fold(0.0, f64::max),
        angle_deviation_max_deg: (!angles.is_empty())
            .then(|| angles.iter().copied().fold(0.0, f64::max)),
        angle_deviation_mean_deg: (!angles.is_empty()).then(|| mean(&angles)),
        gaps_histogram: hist,
    }
}

fn num(x: f64) -> String {
    format_number(x, 6)
}

/// A row of `gap_circles.csv`.
#[derive(CsvRow)]
struct CircleRow {
    /// the mesh vertex (0-based) whose gap the circle fills
    vertex: u32,
    /// circle centre {axis}
    #[column(xyz, name = "c{axis}_{units}", with = num)]
    centre: DVec3,
    /// unit normal of the circle's plane, x
    #[column(with = num)]
    nx: f64,
    /// unit normal y
    #[column(with = num)]
    ny: f64,
    /// unit normal z
    #[column(with = num)]
    nz: f64,
    /// circle radius R
    #[column(name = "radius_{units}", with = num)]
    radius: f64,
    /// tangent: largest distance of a touching point from the circle / R; contacts, sphere_plane: largest distance of a contact point from the circle / R
    #[column(fmt = "{:.3e}")]
    error_rel: f64,
    /// largest signed gap / R (0 if none)
    #[column(fmt = "{:.3e}")]
    gap_max_rel: f64,
    /// largest overlap (negative gap) / R (0 if none)
    #[column(fmt = "{:.3e}")]
    overlap_max_rel: f64,
    /// contacts, sphere_plane: largest |90 - angle| between the circle and an incircle at a contact point; empty for tangent
    #[column(fmt = "{:.4}")]
    angle_deviation_max_deg: Option<f64>,
}

fn write_csv(
    ctx: &mut StageContext<'_>,
    circles: &[GapCircle],
    units: &str,
) -> Result<(), StageError> {
    let rows = circles.iter().map(|c| {
        let k = &c.circle;
        let angle = c
            .angle_deviation_deg
            .iter()
            .copied()
            .fold(f64::NAN, f64::max);
        CircleRow {
            vertex: c.vertex,
            centre: k.centre,
            nx: k.normal.x,
            ny: k.normal.y,
            nz: k.normal.z,
            radius: k.radius,
            error_rel: c.error,
            gap_max_rel: c.gaps.iter().copied().fold(0.0, f64::max),
            overlap_max_rel: c.gaps.iter().map(|g| -g).fold(0.0, f64::max),
            angle_deviation_max_deg: (!angle.is_nan()).then_some(angle),
        }
    });
    CsvTable::new("gap_circles.csv", "gap circles: one row per mesh vertex with a gap circle")
        .note(format!("Lengths in {units}; R is the circle's radius. With method tangent, gaps are per incircle (|q_f - c| - R, > 0 a gap, < 0 an overlap); with contacts and sphere_plane, per contact point (in-plane distance of the contact point from c minus R)."))
        .columns_of::<CircleRow>(units)
        .write(ctx, rows)
}

/// A row of `gaps_histogram.csv`.
#[derive(CsvRow)]
struct BinRow {
    /// start of the bin (signed gap / R; > 0 a gap, < 0 an overlap)
    #[column(fmt = "{:.6e}")]
    gap_rel_lo: f64,
    /// end of the bin
    #[column(fmt = "{:.6e}")]
    gap_rel_hi: f64,
    /// number of gaps in the bin
    count: usize,
}

fn write_histogram(ctx: &mut StageContext<'_>, s: &GapStats) -> Result<(), StageError> {
    CsvTable::new(
        "gaps_histogram.csv",
        "histogram of the signed gaps / R of all gap circles: one row per bin",
    )
    .columns_of::<BinRow>(ctx.units())
    .write(
        ctx,
        s.gaps_histogram.iter().map(|b| BinRow {
            gap_rel_lo: b.lo,
            gap_rel_hi: b.hi,
            count: b.count,
        }),
    )
}

/// The stage's manifest metrics; the labelled ones are the rows of its summary table.
#[derive(Metrics)]
struct GapsMetrics<'a> {
    #[metric(label = "method")]
    method: &'static str,
    #[metric(label = "circles")]
    circles: usize,
    #[metric(label = "largest error (rel. radius)", fmt = "{:.3e}")]
    error_max: f64,
    #[metric(label = "mean error (rel. radius)", fmt = "{:.3e}")]
    error_mean: f64,
    #[metric(label = "mean |gap| (rel.)", fmt = "{:.3e}")]
    gap_mean: f64,
    #[metric(label = "largest gap (rel.)", fmt = "{:.3e}")]
    gap_max: f64,
    #[metric(label = "largest overlap (rel.)", fmt = "{:.3e}")]
    overlap_max: f64,
    /// Method `tangent` only.
    tangent_angle_max_deg: Option<f64>,
    #[metric(label = "|90° − angle| max (deg)", fmt = "{:.3}")]
    angle_deviation_max_deg: Option<f64>,
    #[metric(label = "|90° − angle| mean (deg)", fmt = "{:.3}")]
    angle_deviation_mean_deg: Option<f64>,
    gaps_histogram: &'a [HistogramBin],
    notes: Vec<String>,
}

fn dxf_bytes(
    cp: &CpMesh,
    circles: &[GapCircle],
    units: Units,
    export: Units,
) -> Result<Vec<u8>, cpmesh_export::ExportError> {
    let a = |p: DVec3| [p.x, p.y, p.z];
    let mut d = Dxf3dWriter::converting(units, export);
    d.set_layer_colour("INCIRCLES", 1);
    d.set_layer_colour("GAP_CIRCLES", 5);
    for c in &cp.geometry.incircles {
        d.circle3d("INCIRCLES", a(c.centre), a(c.axis), c.radius);
    }
    for c in circles {
        d.circle3d(
            "GAP_CIRCLES",
            a(c.circle.centre),
            a(c.circle.normal),
            c.circle.radius,
        );
    }
    d.to_bytes()
}

/// Points of a 3D circle seen from above (x, y).
fn top_view(centre: DVec3, normal: DVec3, radius: f64, n: usize) -> Vec<[f64; 2]> {
    let (e1, e2) = plane_frame(normal, DVec3::X);
    (0..n)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / n as f64;
            let p = centre + (e1 * t.cos() + e2 * t.sin()) * radius;
            [p.x, p.y]
        })
        .collect()
}

struct View {
    lo: [f64; 2],
    width: f64,
    height: f64,
}

fn view(cp: &CpMesh) -> View {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &cp.positions {
        lo = [lo[0].min(p.x), lo[1].min(p.y)];
        hi = [hi[0].max(p.x), hi[1].max(p.y)];
    }
    let m = 0.03 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
    View {
        lo: [lo[0] - m, lo[1] - m],
        width: hi[0] - lo[0] + 2.0 * m,
        height: hi[1] - lo[1] + 2.0 * m,
    }
}

/// The error map as SVG: incircles grey, gap circles coloured blue → red by
/// error / largest error.
pub fn error_map_svg(cp: &CpMesh, circles: &[GapCircle]) -> String {
    let v = view(cp);
    let max = circles.iter().map(|c| c.error).fold(0.0, f64::max);
    let stroke = 0.002 * v.width.max(v.height);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 {} {}\" width=\"{}mm\" height=\"{}mm\">",
        num(v.width),
        num(v.height),
        num(v.width),
        num(v.height)
    );
    let _ = writeln!(
        s,
        "<title>gap circles coloured by error (blue 0, red {max:.3e} relative)</title>"
    );
    let pts = |p: &[[f64; 2]]| {
        p.iter()
            .map(|q| {
                format!(
                    "{},{}",
                    num(q[0] - v.lo[0]),
                    num(v.height - (q[1] - v.lo[1]))
                )
            })
            .collect::<Vec<_>>()
            .join(" ")
    };
    let _ = writeln!(
        s,
        "<g id=\"INCIRCLES\" fill=\"none\" stroke=\"#999999\" stroke-width=\"{}\">",
        num(stroke)
    );
    for c in &cp.geometry.incircles {
        let _ = writeln!(
            s,
            "<polygon points=\"{}\"/>",
            pts(&top_view(c.centre, c.axis, c.radius, 32))
        );
    }
    let _ = writeln!(
        s,
        "</g>\n<g id=\"GAP_CIRCLES\" fill=\"none\" stroke-width=\"{}\">",
        num(2.0 * stroke)
    );
    for c in circles {
        let t = if max > 0.0 { c.error / max } else { 0.0 };
        let (r, b) = ((255.0 * t).round() as u8, (255.0 * (1.0 - t)).round() as u8);
        let _ = writeln!(
            s,
            "<polygon stroke=\"#{r:02x}00{b:02x}\" points=\"{}\"/>",
            pts(&top_view(
                c.circle.centre,
                c.circle.normal,
                c.circle.radius,
                32
            ))
        );
    }
    s.push_str("</g>\n</svg>\n");
    s
}

/// The report for the PDF: summary table, histogram table, error map.
fn report(
    cp: &CpMesh,
    circles: &[GapCircle],
    m: &GapsMetrics<'_>,
) -> Result<Report, cpmesh_export::ExportError> {
    let v = view(cp);
    let mut errors: Vec<f64> = circles.iter().map(|c| c.error).collect();
    errors.sort_by(f64::total_cmp);
    let pct = |q: f64| {
        errors
            .get(((errors.len() as f64 - 1.0) * q).round() as usize)
            .copied()
            .unwrap_or(0.0)
    };
    let (median, p90) = (pct(0.5), pct(0.9));
    let mut fig = RecordingSink::new();
    fig.begin_sheet("gap_error_map", v.width, v.height);
    let to = |p: [f64; 2]| Point2::new(p[0] - v.lo[0], p[1] - v.lo[1]);
    for c in &cp.geometry.incircles {
        let p: Vec<Point2> = top_view(c.centre, c.axis, c.radius, 32)
            .into_iter()
            .map(to)
            .collect();
        fig.polyline(Layer::Reference, &p, true);
    }
    for c in circles {
        let layer = if c.error <= median {
            Layer::Engrave
        } else if c.error <= p90 {
            Layer::Drill
        } else {
            Layer::Cut
        };
        let p: Vec<Point2> = top_view(c.circle.centre, c.circle.normal, c.circle.radius, 32)
            .into_iter()
            .map(to)
            .collect();
        fig.polyline(layer, &p, true);
    }
    fig.end_sheet();
    let hist_rows = m
        .gaps_histogram
        .iter()
        .map(|b| {
            vec![
                format!("{:.2e}", b.lo),
                format!("{:.2e}", b.hi),
                b.count.to_string(),
            ]
        })
        .collect();
    Ok(Report {
        tables: vec![
            ReportTable::quantities("Gap circles", m),
            ReportTable {
                title: "Signed gap / radius (> 0 gap, < 0 overlap)".into(),
                header: vec!["from".into(), "to".into(), "count".into()],
                rows: hist_rows,
            },
        ],
        figures: vec![ReportFigure {
            title: format!(
                "Gap circles by error (blue ≤ median {median:.1e}, magenta ≤ 90th pct {p90:.1e}, red above)"
            ),
            drawing: fig.finish()?.remove(0),
            role: cpmesh_fab::FigureRole::Chart,
        }],
        lines: vec![format!(
            "gap circles ({}): largest error {:.3e} of the radius",
            m.method, m.error_max
        )],
    })
}

#[stage(
    name = "circles.gaps",
    summary = "Approximate circle packing: one circle per vertex gap (tangent fit, contact-point fit, sphere ∩ plane) with error map",
    options = Options,
    input(cp, CpMesh, "the CP mesh (exact)"),
    output(report, Tables, "summary, histogram and error map for a PDF page (cpmesh_fab::Report)"),
    files = [
        "error_map.svg",
        "gap_circles.csv",
        "gap_circles_3d.dxf",
        "gaps_histogram.csv",
    ],
)]
impl Stage for CirclesGaps {
    fn run(&self, ctx: &mut StageContext<'_>) -> Result<(), StageError> {
        let o: Options = ctx.options()?;
        let method = GapMethod::from_name(&o.method)
            .ok_or_else(|| StageError::msg(format!("unknown method `{}`", o.method)))?;
        let cp = ctx.input::<CpMesh>("cp")?;
        cpmesh_cp::report_input_exactness(ctx, &cp, "the gap circles' tangency to the incircles");
        let note = check_exact(&cp, o.allow_inexact).map_err(StageError::other)?;
        let topo = Topology::new(cp.positions.len(), &cp.triangles).map_err(StageError::other)?;
        let circles = gap_circles(&cp, &topo, method).map_err(StageError::other)?;
        let s = stats(&circles, o.histogram_bins as usize);
        let units = ctx.units().to_string();
        let dxf = dxf_bytes(
            &cp,
            &circles,
            Units::from_name(&units).unwrap_or(Units::Millimetres),
            ctx.export_unit(),
        )
        .map_err(StageError::other)?;
        let svg = error_map_svg(&cp, &circles);
        let m = GapsMetrics {
            method: method.name(),
            circles: s.circles,
            error_max: s.error_max,
            error_mean: s.error_mean,
            gap_mean: s.gap_mean,
            gap_max: s.gap_max,
            overlap_max: s.overlap_max,
            tangent_angle_max_deg: (method == GapMethod::Tangent).then(|| {
                circles
                    .iter()
                    .map(|c| c.tangent_angle_deg)
                    .fold(0.0, f64::max)
            }),
            angle_deviation_max_deg: s.angle_deviation_max_deg,
            angle_deviation_mean_deg: s.angle_deviation_mean_deg,
            gaps_histogram: &s.gaps_histogram,
            notes: note.into_iter().collect(),
        };
        let rep = report(&cp, &circles, &m).map_err(StageError::other)?;
        // Everything is computed before the first file is written.
        write_csv(ctx, &circles, &units)?;
        ctx.write_bytes("gap_circles_3d.dxf", &dxf)?;
        write_histogram(ctx, &s)?;
        ctx.write_bytes("error_map.svg", svg.as_bytes())?;
        m.record(ctx);
        ctx.output("report", rep)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_defaults_and_values_deserialize() {
        cpmesh_pipeline::check_stage_options::<Options>().unwrap();
    }
}
