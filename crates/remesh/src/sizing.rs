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

/// Edge length of `faces` equilateral triangles covering `area` (area per face √3/4·L²).
pub(crate) fn edge_for_faces(area: f64, faces: usize) -> f64 {
    (4.0 * area / (3f64.sqrt() * faces as f64)).sqrt()
}

pub(crate) enum SizeField {
    Uniform(f64),
    /// Values at the input's vertices, interpolated on the located face.
    PerVertex {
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
    pub(crate) fn new(target: &Target, mesh: &TriMesh, area: f64) -> SizeField {
        match target {
            Target::InputFaces => SizeField::Uniform(edge_for_faces(area, mesh.triangles.len())),
            Target::Faces(f) => SizeField::Uniform(edge_for_faces(area, *f)),
            Target::EdgeLength(l) => SizeField::Uniform(*l),
            Target::Graded { min, max, by } => match by {
                Grading::Curvature { angle } => SizeField::PerVertex {
                    values: curvature(mesh)
                        .iter()
                        .map(|&k| (angle / k.max(1e-300)).clamp(*min, *max))
                        .collect(),
                    triangles: mesh.triangles.clone(),
                },
                Grading::PerVertex(v) => SizeField::PerVertex {
                    values: v.iter().map(|x| x.clamp(*min, *max)).collect(),
                    triangles: mesh.triangles.clone(),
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
                    SizeField::Boundary {
                        boundary,
                        min: *min,
                        max: *max,
                        rate: *rate,
                    }
                }
            },
        }
    }

    /// Target edge length at a point of Φ.
    pub(crate) fn at(&self, p: DVec3, surface: &MeshSurface) -> f64 {
        match self {
            SizeField::Uniform(l) => *l,
            SizeField::PerVertex { values, triangles } => {
                let (f, w) = surface.locate(p);
                let t = triangles[f as usize];
                (0..3).map(|i| w[i] * values[t[i] as usize]).sum()
            }
            SizeField::Boundary {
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

    pub(crate) fn is_uniform(&self) -> bool {
        matches!(self, SizeField::Uniform(_))
    }

    pub(crate) fn scale(&mut self, s: f64) {
        if let SizeField::Uniform(l) = self {
            *l *= s;
        }
    }
}
