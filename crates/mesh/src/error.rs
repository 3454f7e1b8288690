//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong while building, validating, reading or writing a mesh.
///
/// Element errors name the element (face id, vertex id, edge as its two vertex ids), in
/// element order: 0-based for a mesh in memory; an error about a file counts as the
/// file does ([`MeshError::numbered_from`]: OBJ from 1, OFF and PLY from 0). Errors that
/// come from a file are wrapped in [`MeshError::File`], whose
/// `Display` starts with `path:line:` so editors and terminals can jump to the spot.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// An error tied to a file; `line` is 1-based and absent for binary data. The
    /// message already carries the inner error's, so it is not also the `source()`
    /// (an error chain printed whole, as the CLI does, would repeat it).
    #[error("{}{}: {error}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    File {
        path: PathBuf,
        line: Option<usize>,
        error: Box<MeshError>,
    },
    /// The OS refused a read or write.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// A file's contents are not what its format requires.
    #[error("expected {expected}, found {found}")]
    Parse { expected: String, found: String },
    /// The file name does not tell which format to use.
    #[error(
        "cannot tell the mesh format from the file name {name:?}: expected an extension \
         .obj, .off, .ply or .stl (each optionally followed by .gz)"
    )]
    UnknownFormat { name: String },
    /// A face refers to a vertex that does not exist.
    #[error("face {face} refers to vertex {vertex} but there are {n_vertices} vertices")]
    IndexOutOfRange {
        face: usize,
        vertex: i64,
        n_vertices: usize,
    },
    /// A vertex coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate ({x}, {y}, {z}); expected finite numbers")]
    NonFinite {
        vertex: usize,
        x: f64,
        y: f64,
        z: f64,
    },
    /// A face has fewer than 3 vertices.
    #[error("face {face} has {n} vertices; expected at least 3")]
    TooFewVertices { face: usize, n: usize },
    /// A face lists the same vertex twice, so it has a zero-length edge.
    #[error("face {face} uses vertex {vertex} more than once; expected distinct vertices")]
    RepeatedVertex { face: usize, vertex: u32 },
    /// A face has (numerically) zero area.
    #[error(
        "face {face} is degenerate: area {area:e} <= 1e-14 * (longest edge {longest_edge:e})^2; \
         expected a face with non-zero area"
    )]
    DegenerateFace {
        face: usize,
        area: f64,
        longest_edge: f64,
    },
    /// More than two faces share an edge.
    #[error(
        "non-manifold edge ({}, {}): shared by {} faces ({}); expected at most 2",
        v[0], v[1], faces.len(), join(faces)
    )]
    NonManifoldEdge { v: [u32; 2], faces: Vec<u32> },
    /// The faces around a vertex form more than one fan (e.g. two cones touching at a tip).
    #[error(
        "non-manifold vertex {vertex}: its {n_faces} faces form {fans} separate fans; expected one"
    )]
    NonManifoldVertex {
        vertex: u32,
        n_faces: usize,
        fans: usize,
    },
    /// Two faces traverse their shared edge in the same direction.
    #[error(
        "inconsistent orientation: faces {} and {} both traverse edge {} -> {}; expected \
         opposite directions (flip one of the faces)",
        faces[0], faces[1], v[0], v[1]
    )]
    InconsistentOrientation { v: [u32; 2], faces: [u32; 2] },
    /// A triangle mesh was required but a face is a polygon with more sides.
    #[error(
        "face {face} has {n} vertices; expected a triangle (polygons must be split into \
         triangles first)"
    )]
    NotTriangle { face: usize, n: usize },
    /// A file beyond a [`crate::ReadLimits`] cap: reading stops there, before the
    /// memory is spent. `option` is the cap's name as a `mesh.load` option (and, with
    /// dashes, the command-line flag).
    #[error(
        "{found} {what}, above the cap of {limit} {what}; raise `{option}` (the mesh.load \
         option, or --{} on the command line) if the machine has the memory for it",
        option.replace('_', "-")
    )]
    TooLarge {
        what: &'static str,
        found: String,
        limit: u64,
        option: &'static str,
    },
    /// The path is not a regular file (a device such as /dev/urandom, a FIFO, a folder),
    /// possibly through a symlink: reading it could take any time and memory.
    #[error("not a regular file ({kind}); expected a mesh file")]
    NotARegularFile { kind: &'static str },
    /// Coordinates so large that a face's area (a product of two coordinate
    /// differences) overflows to infinity or NaN, so no geometric test means anything.
    #[error(
        "face {face}: coordinates too large (area overflows f64, longest edge {longest_edge:e}); \
         rescale the mesh (e.g. mesh.load `scale`, or a unit conversion) to coordinates \
         below about 1e150"
    )]
    CoordinatesTooLarge { face: usize, longest_edge: f64 },
    /// Two faces with the same vertices (in any rotation or direction).
    #[error(
        "duplicate face {} and {}: both use vertices {}; expected each face once (delete one)",
        faces[0], faces[1], join(vertices)
    )]
    DuplicateFace { faces: [u32; 2], vertices: Vec<u32> },
    /// A mesh with more vertices than a `u32` index can address.
    #[error("mesh has {n} vertices; at most {} are supported", u32::MAX)]
    TooManyVertices { n: usize },
}

fn join(ids: &[u32]) -> String {
    ids.iter()
        .map(|i| i.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

impl MeshError {
    /// The same error with every vertex and face number shifted to count from `first`
    /// (1 for OBJ, whose files count from 1), so that a message about a file names the
    /// elements as the file does.
    pub fn numbered_from(self, first: u32) -> MeshError {
        let (f, u) = (first as usize, first);
        match self {
            MeshError::File { path, line, error } => MeshError::File {
                path,
                line,
                error: Box::new(error.numbered_from(first)),
            },
            MeshError::IndexOutOfRange {
                face,
                vertex,
                n_vertices,
            } => MeshError::IndexOutOfRange {
                face: face + f,
                vertex: vertex + i64::from(u),
                n_vertices,
            },
            MeshError::NonFinite { vertex, x, y, z } => MeshError::NonFinite {
                vertex: vertex + f,
                x,
                y,
                z,
            },
            MeshError::TooFewVertices { face, n } => {
                MeshError::TooFewVertices { face: face + f, n }
            }
            MeshError::RepeatedVertex { face, vertex } => MeshError::RepeatedVertex {
                face: face + f,
                vertex: vertex + u,
            },
            MeshError::DegenerateFace {
                face,
                area,
                longest_edge,
            } => MeshError::DegenerateFace {
                face: face + f,
                area,
                longest_edge,
            },
            MeshError::NonManifoldEdge { v, faces } => MeshError::NonManifoldEdge {
                v: v.map(|x| x + u),
                faces: faces.into_iter().map(|x| x + u).collect(),
            },
            MeshError::NonManifoldVertex {
                vertex,
                n_faces,
                fans,
            } => MeshError::NonManifoldVertex {
                vertex: vertex + u,
                n_faces,
                fans,
            },
            MeshError::InconsistentOrientation { v, faces } => MeshError::InconsistentOrientation {
                v: v.map(|x| x + u),
                faces: faces.map(|x| x + u),
            },
            MeshError::NotTriangle { face, n } => MeshError::NotTriangle { face: face + f, n },
            MeshError::CoordinatesTooLarge { face, longest_edge } => {
                MeshError::CoordinatesTooLarge {
                    face: face + f,
                    longest_edge,
                }
            }
            MeshError::DuplicateFace { faces, vertices } => MeshError::DuplicateFace {
                faces: faces.map(|x| x + u),
                vertices: vertices.into_iter().map(|x| x + u).collect(),
            },
            other => other,
        }
    }

    pub(crate) fn parse(expected: impl Into<String>, found: impl Into<String>) -> MeshError {
        MeshError::Parse {
            expected: expected.into(),
            found: found.into(),
        }
    }

    /// Wraps `self` with a file path and optional line.
    pub(crate) fn in_file(self, path: impl Into<PathBuf>, line: Option<usize>) -> MeshError {
        MeshError::File {
            path: path.into(),
            line,
            error: Box::new(self),
        }
    }

    /// The innermost error, looking through [`MeshError::File`] wrappers.
    pub fn kind(&self) -> &MeshError {
        match self {
            MeshError::File { error, .. } => error.kind(),
            e => e,
        }
    }

    /// The 1-based line in the file, if the error came from a text file.
    pub fn line(&self) -> Option<usize> {
        match self {
            MeshError::File { line, .. } => *line,
            _ => None,
        }
    }
}
