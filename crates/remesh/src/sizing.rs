//! The target edge length over Φ (the size field).

use crate::{Grading, RemeshError, Target};
use cpmesh_mesh::TriMesh;
use cpmesh_surface::MeshSurface;
use glam::DVec3;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::Polyline;

/// The edge length of an equilateral triangle whose incircle has diameter `d`
/// (d = L/√3), the size a CP mesh's circles have on a near-equilateral mesh.
pub fn edge_for_diameter(d: f64) -> f64 {
    d * 3f64.sqrt()
}

/// Faces of edge length `edge` covering `area` (rounded up), the inverse of
/// [`edge_for_faces`].
pub(crate) fn faces_for_edge(area: f64, edge: f64) -> usize {
    (4.0 * area / (3f64.sqrt() * edge * edge)).ceil() as usize
}

/// Edge length of `faces` equilateral triangles covering `area` (area per face √3/4·L²).
pub(crate) fn edge_for_faces(area: f64, faces: usize) -> f64 {
    (4.0 * area / (3f64.sqrt() * faces as f64)).sqrt()
}

/// The target edge length over Φ: the one asked for, capped next to boundary loops too
/// short for it.
#[derive(Clone)]
pub(crate) struct SizeField {
    base: Base,
    /// Per short boundary loop: the loop and the edge length it takes (a third of its
    /// length, the triangle a loop needs at least). Next to it the target is at most
    /// that, growing by [`LOOP_GRADING`] times the distance: a small hole of a scan
    /// among edges several times its size would otherwise leave an interior vertex
    /// facing a hole edge at a few degrees, as no flip or collapse can remove (the loop
    /// cannot lose a vertex below three).
    loops: Vec<(Polyline, f64)>,
}

/// How fast the target grows away from a short boundary loop (per unit distance): from
/// one ring of near-equilateral faces to the next the edge length grows by some 70 %.
/// Slower grading puts more faces into the graded zone, which the CP solver pays for
/// (a cylinder scan's two tiny holes: 86 iterations to an exact mesh on Φ at 0.8, the
/// 100-iteration budget not enough at 0.4).
const LOOP_GRADING: f64 = 0.8;

#[derive(Clone)]
enum Base {
    Uniform(f64),
    /// Values at the input's vertices, interpolated on the located face.
    PerVertex {
        values: Vec<f64>,
        triangles: Vec<[u32; 3]>,
    },
    /// Values at the vertices of another mesh on Φ, interpolated on its face nearest
    /// to the point (clamped to [min, max] already).
    Sampled {
        surface: std::sync::Arc<MeshSurface>,
        values: Vec<f64>,
        triangles: Vec<[u32; 3]>,
    },
    Boundary {
        boundary: Option<Polyline>,
        min: f64,
        max: f64,
        rate: f64,
    },
}

fn check_length(what: &'static str, value: f64) -> Result<f64, RemeshError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(RemeshError::BadLength { what, value })
    }
}

/// Checks the target's numbers before any work is done.
pub(crate) fn validate(target: &Target, n_input_vertices: usize) -> Result<(), RemeshError> {
    match target {
        Target::InputFaces => Ok(()),
        Target::Faces(0) => Err(RemeshError::ZeroFaces),
        Target::Faces(_) => Ok(()),
        Target::EdgeLength(l) => check_length("target edge length", *l).map(|_| ()),
        Target::Graded { min, max, by } => {
            check_length("smallest edge length", *min)?;
            check_length("largest edge length", *max)?;
            if min > max {
                return Err(RemeshError::BadOption(format!(
                    "smallest edge length {min} is larger than the largest {max}"
                )));
            }
            match by {
                Grading::Curvature { angle } => {
                    check_length("curvature grading angle", *angle).map(|_| ())
                }
                Grading::BoundaryDistance { rate } => {
                    check_length("boundary grading rate", *rate).map(|_| ())
                }
                Grading::PerVertex(v) => {
                    if v.len() != n_input_vertices {
                        return Err(RemeshError::BadOption(format!(
                            "the size field has {} values for {} vertices",
                            v.len(),
                            n_input_vertices
                        )));
                    }
                    for (i, &x) in v.iter().enumerate() {
                        if !(x.is_finite() && x > 0.0) {
                            return Err(RemeshError::BadOption(format!(
                                "size field value {x} at vertex {i} must be a finite number > 0"
                            )));
                        }
                    }
                    Ok(())
                }
                Grading::Sampled(f) => {
                    if f.values.len() != f.positions.len() {
                        return Err(RemeshError::BadOption(format!(
                            "the sampled size field has {} values for {} vertices",
                            f.values.len(),
                            f.positions.len()
                        )));
                    }
                    if let Some(t) = f
                        .triangles
                        .iter()
                        .find(|t| t.iter().any(|&v| v as usize >= f.positions.len()))
                    {
                        return Err(RemeshError::BadOption(format!(
                            "the sampled size field's face {t:?} names a vertex beyond its {}",
                            f.positions.len()
                        )));
                    }
                    if let Some((i, x)) = f
                        .values
                        .iter()
                        .enumerate()
                        .find(|(_, x)| !(x.is_finite() && **x > 0.0))
                    {
                        return Err(RemeshError::BadOption(format!(
                            "sampled size field value {x} at vertex {i} must be a finite number > 0"
                        )));
                    }
                    MeshSurface::new(&f.positions, &f.triangles).map(|_| ())?;
                    Ok(())
                }
            }
        }
    }
}

/// Area-weighted vertex normals.
pub(crate) fn vertex_normals(mesh: &TriMesh) -> Vec<DVec3> {
    let mut n = vec![DVec3::ZERO; mesh.positions.len()];
    for f in 0..mesh.triangles.len() {
        let fnrm = mesh.face_normal_scaled(f);
        for &v in &mesh.triangles[f] {
            n[v as usize] += fnrm;
        }
    }
    n.iter().map(|x| x.normalize_or_zero()).collect()
}

/// Largest normal curvature at each vertex, estimated as the largest normal change per
/// unit length along its edges.
fn curvature(mesh: &TriMesh) -> Vec<f64> {
    let n = vertex_normals(mesh);
    let mut k = vec![0.0f64; mesh.positions.len()];
    for t in &mesh.triangles {
        for i in 0..3 {
            let (a, b) = (t[i] as usize, t[(i + 1) % 3] as usize);
            let len = (mesh.positions[a] - mesh.positions[b]).length();
            if len > 0.0 {
                let c = (n[a] - n[b]).length() / len;
                k[a] = k[a].max(c);
                k[b] = k[b].max(c);
            }
        }
    }
    k
}

impl SizeField {
    /// The field asked for by `target` on the input `mesh` (of total `area`), with
    /// boundary `loops` (vertex indices in order).
    pub(crate) fn new(target: &Target, mesh: &TriMesh, area: f64, loops: &[Vec<u32>]) -> SizeField {
        let base = Base::new(target, mesh, area);
        // The largest target the base field can ask for (the uniform one is rescaled
        // by some 10 % later to meet a face count).
        let largest = 1.5
            * match &base {
                Base::Uniform(l) => *l,
                Base::PerVertex { values, .. } | Base::Sampled { values, .. } => {
                    values.iter().copied().fold(0.0, f64::max)
                }
                Base::Boundary { max, .. } => *max,
            };
        let loops = loops
            .iter()
            .filter_map(|lp| {
                let pts: Vec<DVec3> = lp.iter().map(|&v| mesh.positions[v as usize]).collect();
                let n = pts.len();
                let cap = cpmesh_mesh::loop_length(&mesh.positions, lp) / 3.0;
                (n >= 3 && cap < largest && cap > 0.0).then(|| {
                    let segments = (0..n as u32).map(|i| [i, (i + 1) % n as u32]).collect();
                    (Polyline::new(pts, Some(segments)), cap)
                })
            })
            .collect();
        SizeField { base, loops }
    }

    /// Target edge length at a point of Φ.
    pub(crate) fn at(&self, p: DVec3, surface: &MeshSurface) -> f64 {
        let mut l = self.base.at(p, surface);
        for (polyline, cap) in &self.loops {
            if *cap < l {
                let d = polyline.distance_to_local_point(p, false);
                l = l.min(cap + LOOP_GRADING * d);
            }
        }
        l
    }

    /// Whether the field asked for is uniform (the caps of short loops aside).
    pub(crate) fn is_uniform(&self) -> bool {
        matches!(self.base, Base::Uniform(_))
    }

    /// The uniform length asked for (`None` for a graded one).
    pub(crate) fn uniform(&self) -> Option<f64> {
        match self.base {
            Base::Uniform(l) => Some(l),
            _ => None,
        }
    }

    /// The smallest cap of a short boundary loop, if any.
    pub(crate) fn smallest_cap(&self) -> Option<f64> {
        self.loops.iter().map(|x| x.1).reduce(f64::min)
    }

    pub(crate) fn scale(&mut self, s: f64) {
        if let Base::Uniform(l) = &mut self.base {
            *l *= s;
        }
    }
}

impl Base {
    fn new(target: &Target, mesh: &TriMesh, area: f64) -> Base {
        match target {
            Target::InputFaces => Base::Uniform(edge_for_faces(area, mesh.triangles.len())),
            Target::Faces(f) => Base::Uniform(edge_for_faces(area, *f)),
            Target::EdgeLength(l) => Base::Uniform(*l),
            Target::Graded { min, max, by } => match by {
                Grading::Curvature { angle } => Base::PerVertex {
                    values: curvature(mesh)
                        .iter()
                        .map(|&k| (angle / k.max(1e-300)).clamp(*min, *max))
                        .collect(),
                    triangles: mesh.triangles.clone(),
                },
                Grading::PerVertex(v) => Base::PerVertex {
                    values: v.iter().map(|x| x.clamp(*min, *max)).collect(),
                    triangles: mesh.triangles.clone(),
                },
                // Checked by `validate` before any work: the surface builds.
                Grading::Sampled(f) => match MeshSurface::new(&f.positions, &f.triangles) {
                    Ok(surface) => Base::Sampled {
                        surface: std::sync::Arc::new(surface),
                        values: f.values.iter().map(|x| x.clamp(*min, *max)).collect(),
                        triangles: f.triangles.clone(),
                    },
                    Err(_) => Base::Uniform(*max),
                },
                Grading::BoundaryDistance { rate } => {
                    let topo = mesh.topology().ok();
                    let segments: Vec<[u32; 2]> = topo
                        .map(|t| {
                            t.edges()
                                .iter()
                                .filter(|e| e.faces[1].is_none())
                                .map(|e| e.v)
                                .collect()
                        })
                        .unwrap_or_default();
                    let boundary = (!segments.is_empty())
                        .then(|| Polyline::new(mesh.positions.clone(), Some(segments)));
                    Base::Boundary {
                        boundary,
                        min: *min,
                        max: *max,
                        rate: *rate,
                    }
                }
            },
        }
    }

    fn at(&self, p: DVec3, surface: &MeshSurface) -> f64 {
        match self {
            Base::Uniform(l) => *l,
            Base::PerVertex { values, triangles } => {
                let (f, w) = surface.locate(p);
                let t = triangles[f as usize];
                (0..3).map(|i| w[i] * values[t[i] as usize]).sum()
            }
            Base::Sampled {
                surface: on,
                values,
                triangles,
            } => {
                let (f, w) = on.locate(p);
                let t = triangles[f as usize];
                (0..3).map(|i| w[i] * values[t[i] as usize]).sum()
            }
            Base::Boundary {
                boundary,
                min,
                max,
                rate,
            } => match boundary {
                Some(b) => (min + rate * b.distance_to_local_point(p, false)).clamp(*min, *max),
                None => *max,
            },
        }
    }
}
