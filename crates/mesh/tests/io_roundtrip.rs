//! Every format and encoding, plain and gzip: write, read back, compare bit for bit.

use cpmesh_mesh::generate::{GridPattern, grid};
use cpmesh_mesh::{
    Encoding, MeshFormat, PolyMesh, read_mesh, write_mesh, write_mesh_with_encoding,
};
use glam::DVec3;
use std::path::Path;

/// A small polygon mesh (a quad and two triangles) with values that stress number formatting:
/// thirds, pi, tiny and huge magnitudes, negative zero, a subnormal-adjacent value.
fn tricky_mesh() -> PolyMesh {
    let s = 1.0 / 3.0;
    PolyMesh::new(
        vec![
            DVec3::new(0.0, 0.0, -0.0),
            DVec3::new(1.0 + f64::EPSILON, 0.1, 1e-300),
            DVec3::new(1.0, 1.0, std::f64::consts::PI),
            DVec3::new(s, 1.0, 1e7 / 3.0),
            DVec3::new(-2.5, 0.5, -7.0e-7),
            DVec3::new(0.5, -1.0, 123_456_789.123_456_78),
        ],
        vec![vec![0, 1, 2, 3], vec![4, 0, 3], vec![5, 1, 0]],
    )
}

/// Same connectivity, every coordinate exactly representable as f32 (binary STL).
fn f32_exact_mesh() -> PolyMesh {
    let mut m = tricky_mesh();
    for p in &mut m.positions {
        *p = p.as_vec3().as_dvec3();
    }
    m
}

/// A 8x4 grid on a smooth height field; `f32_exact` keeps z = u*v (dyadic, exact in f32).
fn grid_mesh(f32_exact: bool) -> PolyMesh {
    let (uv, tris) = grid(8, 4, GridPattern::AlternatingDiagonals);
    let positions = uv
        .iter()
        .map(|p| {
            let z = if f32_exact {
                p.x * p.y
            } else {
                (3.0 * p.x).sin() * (2.0 * p.y).cos()
            };
            DVec3::new(p.x, p.y, z)
        })
        .collect();
    PolyMesh::new(positions, tris.iter().map(|t| t.to_vec()).collect())
}

fn bits(p: DVec3) -> [u64; 3] {
    p.to_array().map(f64::to_bits)
}

/// Faces as lists of corner coordinates (bit patterns): what must survive any format,
/// including STL, which renumbers vertices when it welds corners.
fn face_geometry(m: &PolyMesh) -> Vec<Vec<[u64; 3]>> {
    m.faces
        .iter()
        .map(|f| f.iter().map(|&v| bits(m.positions[v as usize])).collect())
        .collect()
}

fn check_roundtrip(dir: &Path, mesh: &PolyMesh, name: &str, encoding: Encoding) {
    let path = dir.join(name);
    let (format, _) = MeshFormat::from_path(&path).unwrap();
    write_mesh_with_encoding(&path, mesh, format, encoding).unwrap();
    let loaded = read_mesh(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert!(loaded.dropped_vertices.is_empty(), "{name}");
    let got = loaded.mesh;
    if format == MeshFormat::Stl {
        // STL is triangles only and welds corners in first-seen order.
        let expected = PolyMesh::from(mesh.triangulate_fan());
        assert_eq!(face_geometry(&got), face_geometry(&expected), "{name}");
        assert_eq!(
            got.positions.len(),
            mesh.positions.len(),
            "{name}: welding lost or split vertices"
        );
    } else {
        assert_eq!(got.faces, mesh.faces, "{name}");
        let a: Vec<_> = got.positions.iter().map(|&p| bits(p)).collect();
        let b: Vec<_> = mesh.positions.iter().map(|&p| bits(p)).collect();
        assert_eq!(a, b, "{name}: positions not bit-exact");
    }
}

#[test]
fn every_format_roundtrips_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&str, Encoding)] = &[
        ("obj", Encoding::Ascii),
        ("off", Encoding::Ascii),
        ("ply", Encoding::Ascii),
        ("ply", Encoding::BinaryLittleEndian),
        ("ply", Encoding::BinaryBigEndian),
        ("stl", Encoding::Ascii),
        ("stl", Encoding::BinaryLittleEndian),
    ];
    for &(ext, enc) in cases {
        let binary_stl = ext == "stl" && enc != Encoding::Ascii;
        let meshes = [
            (
                "small",
                if binary_stl {
                    f32_exact_mesh()
                } else {
                    tricky_mesh()
                },
            ),
            ("grid", grid_mesh(binary_stl)),
        ];
        for (label, mesh) in &meshes {
            for gz in ["", ".gz"] {
                let name = format!("{label}-{enc:?}.{ext}{gz}");
                check_roundtrip(dir.path(), mesh, &name, enc);
            }
        }
    }
}

#[test]
fn gz_output_is_really_compressed_and_default_encodings_apply() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = grid_mesh(false);
    let plain = dir.path().join("g.obj");
    let gz = dir.path().join("g.obj.gz");
    write_mesh(&plain, &mesh).unwrap();
    write_mesh(&gz, &mesh).unwrap();
    let gz_bytes = std::fs::read(&gz).unwrap();
    assert_eq!(&gz_bytes[..2], &[0x1f, 0x8b]);
    assert!(gz_bytes.len() < std::fs::read(&plain).unwrap().len());
    // PLY defaults to little-endian binary doubles: the header says so.
    let ply = dir.path().join("g.ply");
    write_mesh(&ply, &mesh).unwrap();
    let bytes = std::fs::read(&ply).unwrap();
    assert!(bytes.starts_with(b"ply\nformat binary_little_endian 1.0\n"));
    // No temporary files are left next to the outputs.
    let n = std::fs::read_dir(dir.path()).unwrap().count();
    assert_eq!(n, 3);
}

#[test]
fn stl_welds_exactly_equal_corners_only() {
    let dir = tempfile::tempdir().unwrap();
    // A 3x3-cell grid: 16 distinct vertices, each repeated in up to 6 STL facets.
    let (uv, tris) = grid(3, 3, GridPattern::Regular);
    let mesh = PolyMesh::new(
        uv.iter().map(|p| DVec3::new(p.x, p.y, 0.0)).collect(),
        tris.iter().map(|t| t.to_vec()).collect(),
    );
    for enc in [Encoding::Ascii, Encoding::BinaryLittleEndian] {
        let path = dir.path().join(format!("w-{enc:?}.stl"));
        write_mesh_with_encoding(&path, &mesh, MeshFormat::Stl, enc).unwrap();
        let loaded = read_mesh(&path).unwrap();
        assert_eq!(loaded.mesh.positions.len(), 16, "{enc:?}");
        assert_eq!(loaded.mesh.faces.len(), 18, "{enc:?}");
    }
    // -0.0 and 0.0 are the same point; a one-ulp difference is not.
    let text = "solid t\nfacet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n  vertex 0 1 0\n endloop\nendfacet\n\
                facet normal 0 0 1\n outer loop\n  vertex 1 0 0\n  vertex 1 1 0\n  vertex -0 1 0\n endloop\nendfacet\n\
                facet normal 0 0 1\n outer loop\n  vertex 1 1 0\n  vertex 1.0000000000000002 2 0\n  vertex 0 1 0\n endloop\nendfacet\nendsolid t\n";
    let path = dir.path().join("zeros.stl");
    std::fs::write(&path, text).unwrap();
    let loaded = read_mesh(&path).unwrap();
    assert_eq!(loaded.mesh.positions.len(), 5);
}

#[test]
fn binary_stl_whose_header_starts_with_solid_reads_as_binary() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("solidworks.stl");
    let mesh = f32_exact_mesh();
    write_mesh_with_encoding(&path, &mesh, MeshFormat::Stl, Encoding::BinaryLittleEndian).unwrap();
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[..12].copy_from_slice(b"solid part 1");
    std::fs::write(&path, &bytes).unwrap();
    let loaded = read_mesh(&path).unwrap();
    assert_eq!(loaded.mesh.faces.len(), 4);
}

#[test]
fn readers_accept_common_variants() {
    let dir = tempfile::tempdir().unwrap();
    // OBJ with slashes, negative indices, normals, comments, groups.
    let obj = "# c\nmtllib x.mtl\nv 0 0 0\nv 1 0 0 1.0\nv 0 1 0\nvn 0 0 1\nvt 0 0\ng a\nusemtl m\ns off\nf 1/1/1 2/1/1 -1//1\n";
    let p = dir.path().join("v.obj");
    std::fs::write(&p, obj).unwrap();
    let m = read_mesh(&p).unwrap();
    assert_eq!(m.mesh.faces, vec![vec![0, 1, 2]]);
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
    // OFF with counts on the header line, comments and per-face colours.
    let off = "OFF 4 2 0 # counts\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2 255 0 0\n3 0 2 3 0 255 0\n";
    let p = dir.path().join("v.off");
    std::fs::write(&p, off).unwrap();
    assert_eq!(read_mesh(&p).unwrap().mesh.faces.len(), 2);
    // PLY with float coordinates, extra properties, an extra element and CRLF lines.
    let ply = "ply\r\nformat ascii 1.0\r\ncomment hi\r\nelement vertex 3\r\nproperty float x\r\nproperty float y\r\n\
               property float z\r\nproperty uchar red\r\nelement face 1\r\nproperty list uchar uint vertex_index\r\n\
               element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\nend_header\r\n\
               0 0 0 1\r\n1 0 0 2\r\n0 1 0 3\r\n3 0 1 2\r\n0 1\r\n";
    let p = dir.path().join("v.ply");
    std::fs::write(&p, ply).unwrap();
    let m = read_mesh(&p).unwrap();
    assert_eq!(m.mesh.faces, vec![vec![0, 1, 2]]);
    assert_eq!(m.warnings.len(), 2, "{:?}", m.warnings); // red ignored, edge ignored
    assert!(
        m.warnings
            .iter()
            .all(|w| w.starts_with(&p.display().to_string()))
    );
}
