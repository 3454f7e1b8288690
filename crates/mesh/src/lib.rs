//! Polygon and triangle meshes: half-edge connectivity, validation, OBJ/OFF/PLY/STL IO.
//!
//! * [`PolyMesh`] / [`TriMesh`]: f64 positions and 0-based faces; a polygon mesh becomes a
//!   triangle mesh only by [`TryFrom`] (all faces already triangles) or by the explicit
//!   [`PolyMesh::triangulate_fan`].
//! * [`Topology`]: connectivity of a triangle mesh (edges with both faces, boundary loops
//!   in order, cyclic one-rings, components, Euler characteristic, genus), built from the
//!   face list alone and kept separate from positions.
//! * [`read_mesh`] / [`write_mesh`]: `.obj`, `.off`, `.ply` (ascii and binary), `.stl`
//!   (ascii and binary), each optionally `.gz`. Reading validates ([`validate`]) and
//!   reports errors as `file:line: what is wrong, what was expected`;
//!   [`read_mesh_for_remeshing`] first flips zero-area triangles away
//!   ([`flip_degenerate_triangles`]), which leaves the surface as it is.
//! * [`generate`]: grids, an irregular grid, an icosphere and a torus for tests and demos.
//!
//! ```
//! use cpmesh_mesh::{generate, read_mesh, write_mesh, PolyMesh, Topology, TriMesh};
//!
//! let sphere = generate::icosphere(2);
//! let topo = Topology::new(sphere.positions.len(), &sphere.triangles)?;
//! assert_eq!(topo.euler_characteristic(), 2);
//! assert_eq!(topo.genus(), Some(0));
//!
//! let dir = std::env::temp_dir().join(format!("cpmesh-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let path = dir.join("sphere.obj.gz");
//! write_mesh(&path, &PolyMesh::from(sphere.clone()))?;
//! let loaded = read_mesh(&path)?;
//! let back = TriMesh::try_from(loaded.mesh)?;
//! assert_eq!(back.positions, sphere.positions); // OBJ keeps every bit of an f64
//! std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod atomic;
mod error;
pub mod generate;
mod io;
mod repair;
pub mod test_meshes;
mod topology;
mod validate;

pub use error::MeshError;
pub use io::{
    Encoding, LoadedMesh, MeshFormat, ReadLimits, gunzip_limited, read_mesh, read_mesh_bytes,
    read_mesh_bytes_limited, read_mesh_for_remeshing, read_mesh_for_remeshing_limited,
    read_mesh_limited, write_mesh, write_mesh_to, write_mesh_with, write_mesh_with_encoding,
};
pub use repair::flip_degenerate_triangles;
pub use topology::{Edge, Topology, loop_length};
pub use validate::{DEGENERATE_ANGLE_DEG, DEGENERATE_AREA_TOLERANCE, drop_unreferenced, validate};

use glam::DVec3;

/// A polygon mesh: positions and faces as 0-based vertex index lists, counter-clockwise
/// seen from the outside / the side the normal points to.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PolyMesh {
    pub positions: Vec<DVec3>,
    pub faces: Vec<Vec<u32>>,
}

/// A triangle mesh, the common case.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    pub positions: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
}

impl PolyMesh {
    pub fn new(positions: Vec<DVec3>, faces: Vec<Vec<u32>>) -> PolyMesh {
        PolyMesh { positions, faces }
    }

    pub fn n_vertices(&self) -> usize {
        self.positions.len()
    }

    pub fn n_faces(&self) -> usize {
        self.faces.len()
    }

    /// True if every face has exactly three vertices.
    pub fn is_triangle_mesh(&self) -> bool {
        self.faces.iter().all(|f| f.len() == 3)
    }

    /// Splits every polygon `(v0, v1, ..., vk)` into the fan `(v0, vi, vi+1)`, keeping the
    /// orientation. Exact for convex polygons; for non-convex ones the fan can overlap,
    /// which is why this is an explicit opt-in rather than part of reading. Faces with
    /// fewer than 3 vertices are dropped.
    pub fn triangulate_fan(&self) -> TriMesh {
        let mut triangles = Vec::with_capacity(self.faces.len());
        for f in &self.faces {
            for k in 1..f.len().saturating_sub(1) {
                triangles.push([f[0], f[k], f[k + 1]]);
            }
        }
        TriMesh {
            positions: self.positions.clone(),
            triangles,
        }
    }
}

impl TriMesh {
    pub fn new(positions: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> TriMesh {
        TriMesh {
            positions,
            triangles,
        }
    }

    pub fn n_vertices(&self) -> usize {
        self.positions.len()
    }

    pub fn n_faces(&self) -> usize {
        self.triangles.len()
    }

    /// Connectivity of this mesh; see [`Topology::new`].
    pub fn topology(&self) -> Result<Topology, MeshError> {
        Topology::new(self.positions.len(), &self.triangles)
    }

    /// Corner positions of triangle `f`.
    pub fn triangle(&self, f: usize) -> [DVec3; 3] {
        self.triangles[f].map(|v| self.positions[v as usize])
    }

    /// Unnormalised normal of triangle `f` (length = twice its area).
    pub fn face_normal_scaled(&self, f: usize) -> DVec3 {
        let [a, b, c] = self.triangle(f);
        (b - a).cross(c - a)
    }

    /// Area of triangle `f`.
    pub fn face_area(&self, f: usize) -> f64 {
        0.5 * self.face_normal_scaled(f).length()
    }

    /// Axis-aligned bounding box `(min, max)`; `None` for an empty mesh.
    pub fn bounding_box(&self) -> Option<(DVec3, DVec3)> {
        let first = *self.positions.first()?;
        Some(
            self.positions
                .iter()
                .fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p))),
        )
    }
}

impl TryFrom<PolyMesh> for TriMesh {
    type Error = MeshError;

    /// Succeeds if every face is a triangle; the error names the first face that is not.
    fn try_from(mesh: PolyMesh) -> Result<TriMesh, MeshError> {
        let mut triangles = Vec::with_capacity(mesh.faces.len());
        for (face, f) in mesh.faces.iter().enumerate() {
            match f.as_slice() {
                &[a, b, c] => triangles.push([a, b, c]),
                _ => return Err(MeshError::NotTriangle { face, n: f.len() }),
            }
        }
        Ok(TriMesh {
            positions: mesh.positions,
            triangles,
        })
    }
}

impl From<TriMesh> for PolyMesh {
    fn from(mesh: TriMesh) -> PolyMesh {
        PolyMesh {
            positions: mesh.positions,
            faces: mesh.triangles.iter().map(|t| t.to_vec()).collect(),
        }
    }
}
