//! The entry points of the fuzz targets (`fuzz/` in the repository, run with
//! `cargo +nightly fuzz run TARGET`), here in the library so that the corpus replay
//! test (`tests/fuzz_corpus.rs`, part of `cargo test`) feeds every corpus file to
//! exactly the code the fuzzer exercised.
//!
//! Each takes arbitrary bytes and must return without panicking, whatever they are:
//! errors are the expected outcome for most inputs. Sizes are capped (small
//! [`ReadLimits`], small face targets) so one input costs milliseconds, not minutes.

use std::sync::Arc;

use cpmesh_mesh::{Encoding, MeshFormat, PolyMesh, ReadLimits, TriMesh};

/// One fuzz target: its name (the file `fuzz/fuzz_targets/<name>.rs` and the corpus
/// folder `fuzz/corpus/<name>/`) and its entry point.
pub struct Target {
    pub name: &'static str,
    pub run: fn(&[u8]),
}

/// Every fuzz target, in the order `fuzz/run.sh` runs them.
pub const TARGETS: &[Target] = &[
    Target {
        name: "mesh_obj",
        run: mesh_obj,
    },
    Target {
        name: "mesh_off",
        run: mesh_off,
    },
    Target {
        name: "mesh_ply_ascii",
        run: mesh_ply_ascii,
    },
    Target {
        name: "mesh_ply_binary",
        run: mesh_ply_binary,
    },
    Target {
        name: "mesh_stl_ascii",
        run: mesh_stl_ascii,
    },
    Target {
        name: "mesh_stl_binary",
        run: mesh_stl_binary,
    },
    Target {
        name: "mesh_gzip",
        run: mesh_gzip,
    },
    Target {
        name: "config",
        run: config,
    },
    Target {
        name: "remesh",
        run: remesh,
    },
    Target {
        name: "solve",
        run: solve,
    },
];

/// Caps for parsing: a fuzz input is small, and a header announcing a billion faces
/// must be refused by the cap, not allocated.
const PARSE_LIMITS: ReadLimits = ReadLimits {
    max_bytes: 1 << 20,
    max_vertices: 100_000,
    max_faces: 100_000,
};

/// Caps for the remesher and solver targets: meshes of a few hundred faces.
const SMALL_MESH_LIMITS: ReadLimits = ReadLimits {
    max_bytes: 1 << 16,
    max_vertices: 300,
    max_faces: 300,
};

/// Parses `data` as `format`; a mesh that reads is written back in every encoding of
/// the format and read again (the writers see every mesh the readers accept).
fn parse_and_write(data: &[u8], format: MeshFormat) {
    let Ok(loaded) = cpmesh_mesh::read_mesh_bytes_limited(data, format, "fuzz", &PARSE_LIMITS)
    else {
        return;
    };
    for encoding in [
        Encoding::Ascii,
        Encoding::BinaryLittleEndian,
        Encoding::BinaryBigEndian,
    ] {
        let mut out = Vec::new();
        if cpmesh_mesh::write_mesh_to(&mut out, &loaded.mesh, format, encoding).is_ok() {
            let _ = cpmesh_mesh::read_mesh_bytes(&out, format, "fuzz-written");
        }
    }
}

pub fn mesh_obj(data: &[u8]) {
    parse_and_write(data, MeshFormat::Obj);
}

pub fn mesh_off(data: &[u8]) {
    parse_and_write(data, MeshFormat::Off);
}

/// The PLY reader; the seeds are ascii files.
pub fn mesh_ply_ascii(data: &[u8]) {
    parse_and_write(data, MeshFormat::Ply);
}

/// The PLY reader; the seeds are binary (little- and big-endian) files.
pub fn mesh_ply_binary(data: &[u8]) {
    parse_and_write(data, MeshFormat::Ply);
}

/// The STL reader; the seeds are ascii files.
pub fn mesh_stl_ascii(data: &[u8]) {
    parse_and_write(data, MeshFormat::Stl);
}

/// Binary STL: the triangle count in the header is set to match the length (when the
/// data is long enough to have one), so that mutations reach the binary reader instead
/// of mostly failing its size check.
pub fn mesh_stl_binary(data: &[u8]) {
    let mut d = data.to_vec();
    if d.len() >= 84 {
        let n = ((d.len() - 84) / 50) as u32;
        d.truncate(84 + 50 * n as usize);
        d[80..84].copy_from_slice(&n.to_le_bytes());
    }
    parse_and_write(&d, MeshFormat::Stl);
}

/// Gzip data decompressed within the cap, then read as OBJ and as OFF (text formats
/// reach the most parser code from mutated bytes).
pub fn mesh_gzip(data: &[u8]) {
    let Ok(raw) = cpmesh_mesh::gunzip_limited(data, &PARSE_LIMITS) else {
        return;
    };
    for format in [MeshFormat::Obj, MeshFormat::Off] {
        let _ = cpmesh_mesh::read_mesh_bytes_limited(&raw, format, "fuzz.gz", &PARSE_LIMITS);
    }
}

/// A pipeline config, parsed and resolved against every registered stage (what
/// `cpmesh check` does; nothing runs). Input files are looked up under a folder that
/// does not exist, so none is found and nothing is read.
pub fn config(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let registry = crate::registry();
    if let Ok(parsed) =
        cpmesh_pipeline::Pipeline::parse(text, "/nonexistent-cpmesh-fuzz/config.toml")
    {
        let _ = parsed.resolve(&registry);
    }
}

/// A small mesh (OBJ text, at most 300 faces) and a target derived from its first
/// byte (the input's faces, or 1 to 2 000 faces), remeshed.
pub fn remesh(data: &[u8]) {
    let Some((&choice, rest)) = data.split_first() else {
        return;
    };
    let Some(mesh) = small_triangle_mesh(rest) else {
        return;
    };
    let target = match choice {
        0..=63 => cpmesh_remesh::Target::InputFaces,
        c => cpmesh_remesh::Target::Faces(1 + (c as usize - 64) * 10),
    };
    let options = cpmesh_remesh::RemeshOptions {
        target,
        iterations: 3,
        quality_rounds: 2,
        max_faces: 5_000,
        ..Default::default()
    };
    let _ = cpmesh_remesh::remesh(&mesh, &options);
}

/// A small mesh (OBJ text, at most 300 faces) optimized towards a CP mesh on itself,
/// with few iterations.
pub fn solve(data: &[u8]) {
    let Some(mesh) = small_triangle_mesh(data) else {
        return;
    };
    let Ok(surface) = cpmesh_surface::MeshSurface::new(&mesh.positions, &mesh.triangles) else {
        return;
    };
    let options = cpmesh_cp::CpOptions {
        max_iterations: 8,
        ..Default::default()
    };
    let _ = cpmesh_cp::optimize(
        &mesh.positions,
        &mesh.triangles,
        Arc::new(surface),
        &options,
        None,
    );
}

fn small_triangle_mesh(data: &[u8]) -> Option<TriMesh> {
    let loaded =
        cpmesh_mesh::read_mesh_bytes_limited(data, MeshFormat::Obj, "fuzz", &SMALL_MESH_LIMITS)
            .ok()?;
    let PolyMesh { positions, faces } = loaded.mesh;
    let triangles = faces
        .iter()
        .map(|f| <[u32; 3]>::try_from(f.as_slice()).ok())
        .collect::<Option<Vec<_>>>()?;
    Some(TriMesh::new(positions, triangles))
}
