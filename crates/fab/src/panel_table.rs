//! `panels.csv`: one row per panel with what a fabricator needs at each edge — the
//! neighbouring panel, the dihedral angle between the two panels and the bevel of the
//! edge cut.
//!
//! Edge k (k = 1, 2, 3) of a panel runs from its corner k to corner k+1 (corner 4 =
//! corner 1), corners in the order of the mesh triangle, which is the order of the
//! flat outline (counter-clockwise seen from the side the face normal points to).
//! For an interior edge with this panel's unit normal n and the neighbour's n', and
//! e the edge direction as this panel runs it:
//!
//! * fold θ = atan2((n × n')·ê, n·n'), in (−180°, 180°): positive where the surface
//!   bends away from the normal side (a ridge seen from that side, e.g. the outside
//!   of a dome with outward normals), negative in a valley, 0 when coplanar;
//! * dihedral angle = 180° − θ: the angle between the two panels measured on the
//!   back side (opposite the normals); 180° is flat;
//! * bevel = θ / 2: the tilt of the edge cut from square (perpendicular to the panel)
//!   that makes the two panels meet in the plane bisecting them; positive: the front
//!   (normal side) face of the panel is the larger one.

use cpmesh_cp::CpMesh;
use cpmesh_mesh::Topology;
use glam::DVec3;

use crate::{CsvColumn, CsvTable, FabError, PartSet};

/// The edge data of one panel edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PanelEdge {
    /// Neighbouring face across the edge (`None` on the boundary).
    pub neighbour: Option<u32>,
    /// Fold θ in degrees (0 on the boundary), see the module doc.
    pub fold_deg: f64,
    /// Edge length (model units).
    pub length: f64,
}

impl PanelEdge {
    /// Dihedral angle on the back side, degrees (180 = flat); `None` on the boundary.
    pub fn dihedral_deg(&self) -> Option<f64> {
        self.neighbour.map(|_| 180.0 - self.fold_deg)
    }
    /// Bevel of the edge cut from square, degrees; `None` on the boundary.
    pub fn bevel_deg(&self) -> Option<f64> {
        self.neighbour.map(|_| 0.5 * self.fold_deg)
    }
}

fn unit_normal(p: &[DVec3], t: [u32; 3]) -> DVec3 {
    let [a, b, c] = t.map(|i| p[i as usize]);
    (b - a).cross(c - a).normalize_or_zero()
}

/// The three edges of every face: `[f][k]` is edge k+1, from corner k to k+1.
pub fn panel_edges(cp: &CpMesh) -> Result<Vec<[PanelEdge; 3]>, FabError> {
    let topo = Topology::new(cp.positions.len(), &cp.triangles)
        .map_err(|e| FabError::InvalidInput(format!("CP mesh: {e}")))?;
    let p = &cp.positions;
    Ok(cp
        .triangles
        .iter()
        .enumerate()
        .map(|(f, &t)| {
            let n = unit_normal(p, t);
            let fe = topo.face_edges(f);
            std::array::from_fn(|k| {
                let (i, j) = (t[k], t[(k + 1) % 3]);
                // face_edges[m] is opposite corner m: edge (k, k+1) is opposite k+2.
                let edge = &topo.edges()[fe[(k + 2) % 3] as usize];
                let neighbour = edge
                    .faces
                    .iter()
                    .flatten()
                    .copied()
                    .find(|&g| g as usize != f);
                let e = p[j as usize] - p[i as usize];
                let fold_deg = neighbour.map_or(0.0, |g| {
                    let m = unit_normal(p, cp.triangles[g as usize]);
                    n.cross(m).dot(e.normalize()).atan2(n.dot(m)).to_degrees()
                });
                PanelEdge {
                    neighbour,
                    fold_deg,
                    length: e.length(),
                }
            })
        })
        .collect())
}

fn columns(units: &str) -> Vec<CsvColumn> {
    fn c(name: impl Into<String>, doc: impl Into<String>) -> CsvColumn {
        CsvColumn::new(name, doc)
    }
    let mut cols = vec![
        c(
            "id",
            "panel id, also its part id on the cut sheets and its group in panels.obj",
        ),
        c(
            "face",
            "number of the mesh triangle, 1-based in the order of the f lines of the mesh OBJ",
        ),
        c(format!("area_{units}2"), "area of the cut outline"),
        c(
            format!("incircle_radius_{units}"),
            "radius of the engraved incircle",
        ),
        c(format!("perimeter_{units}"), "length of the cut outline"),
    ];
    for k in 1..=3 {
        let next = k % 3 + 1;
        cols.push(c(
            format!("edge_{k}_neighbour"),
            format!("panel across edge {k} (corner {k} to corner {next}); empty on the boundary"),
        ));
        cols.push(c(
            format!("edge_{k}_length_{units}"),
            format!("length of edge {k} on the mesh (before any gap)"),
        ));
        cols.push(c(
            format!("edge_{k}_dihedral_deg"),
            format!("angle between this panel and the neighbour across edge {k}, on the back side (180 = flat); empty on the boundary"),
        ));
        cols.push(c(
            format!("edge_{k}_bevel_deg"),
            format!("tilt of the cut at edge {k} from square, half the fold (positive: the front face is the larger); empty on the boundary"),
        ));
    }
    cols
}

/// The definition of `panels.csv` (lengths in `units`).
pub fn panels_table(units: &str) -> CsvTable {
    CsvTable::new("panels.csv", "cpmesh panels, one row per mesh triangle")
        .note(format!("Lengths in {units}. Edge k runs from corner k to corner k+1 of the triangle (the order of the flat outline, counter-clockwise seen from the normal side)."))
        .note("fold = atan2((n x n').e, n.n') with n, n' the unit normals of this panel and the neighbour and e the edge direction: positive where the surface bends away from the normal side; dihedral = 180 - fold, bevel = fold / 2.")
        .cols(columns(units))
}

/// `panels.csv` of [`crate::panels_from_cp`]'s parts (in face order), as defined by
/// [`panels_table`].
pub fn panels_csv(cp: &CpMesh, parts: &PartSet, units: &str) -> Result<Vec<u8>, FabError> {
    if parts.parts.len() != cp.triangles.len() {
        return Err(FabError::InvalidInput(format!(
            "{} panels for {} triangles",
            parts.parts.len(),
            cp.triangles.len()
        )));
    }
    let edges = panel_edges(cp)?;
    let opt = |v: Option<f64>| v.map_or_else(String::new, |x| x.to_string());
    let rows = parts
        .parts
        .iter()
        .zip(&edges)
        .enumerate()
        .map(|(f, (p, e))| {
            let r = p.engrave_circles.first().map(|c| c.1).unwrap_or(0.0);
            let mut row = vec![
                p.id.clone(),
                (f + 1).to_string(),
                p.area().to_string(),
                r.to_string(),
                p.perimeter().to_string(),
            ];
            for edge in e {
                row.push(
                    edge.neighbour
                        .map_or_else(String::new, |g| parts.parts[g as usize].id.clone()),
                );
                row.push(edge.length.to_string());
                row.push(opt(edge.dihedral_deg()));
                row.push(opt(edge.bevel_deg()));
            }
            row
        });
    panels_table(units)
        .to_csv(rows)
        .map_err(|e| FabError::InvalidInput(format!("panels.csv: {e}")))
}
