//! One test per validation and parse error: the message names the file, the line, the
//! element and what was expected.

use cpmesh_mesh::{MeshError, PolyMesh, TriMesh, read_mesh, read_mesh_bytes, validate};
use glam::DVec3;
use std::path::PathBuf;

/// Writes `text` to a fresh file `name` and returns the read error's message.
fn read_err(name: &str, text: &[u8]) -> (String, MeshError) {
    let dir = tempfile::tempdir().unwrap();
    let path: PathBuf = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    let err = read_mesh(&path).expect_err("reading should fail");
    let msg = err.to_string();
    let prefix = path.display().to_string();
    assert!(
        msg.starts_with(&prefix),
        "message must start with the path: {msg}"
    );
    (msg[prefix.len()..].to_string(), err)
}

fn contains_all(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "{msg:?} should contain {p:?}");
    }
}

#[test]
fn index_out_of_range_names_face_vertex_count_and_line() {
    let (msg, err) = read_err(
        "mesh.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\n# c\nf 1 2 3\nf 1 3 9\n",
    );
    assert_eq!(
        msg,
        // As the OBJ file counts: its second face names vertex 9.
        ":6: face 2 refers to vertex 9 but there are 3 vertices"
    );
    assert!(matches!(
        err.kind(),
        MeshError::IndexOutOfRange {
            face: 2,
            vertex: 9,
            n_vertices: 3
        }
    ));
    assert_eq!(err.line(), Some(6));
    // The same in OFF (0-based file indices) and PLY ascii.
    let (msg, _) = read_err("m.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
    assert_eq!(
        msg,
        ":6: face 0 refers to vertex 7 but there are 3 vertices"
    );
    let (msg, _) = read_err(
        "m.ply",
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\n\
          element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n",
    );
    assert_eq!(
        msg,
        ":13: face 0 refers to vertex 5 but there are 3 vertices"
    );
}

#[test]
fn obj_relative_and_zero_indices() {
    let (msg, _) = read_err("r.obj", b"v 0 0 0\nf 1 -2 -1\n");
    contains_all(
        &msg,
        &[":2:", "relative index within the 1 vertices", "'-2'"],
    );
    let (msg, _) = read_err("z.obj", b"v 0 0 0\nf 0 1 1\n");
    contains_all(&msg, &[":2:", "non-zero vertex index", "OBJ counts from 1"]);
}

#[test]
fn non_finite_coordinate_names_vertex_and_line() {
    let (msg, _) = read_err("nan.obj", b"v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n");
    assert_eq!(
        msg,
        // The second v line: vertex 2 as the OBJ file counts; OFF counts from 0.
        ":2: vertex 2 has a non-finite coordinate (1, NaN, 0); expected finite numbers"
    );
    let (msg, _) = read_err("inf.off", b"OFF\n3 1 0\n0 0 0\n1 0 inf\n0 1 0\n3 0 1 2\n");
    contains_all(&msg, &[":4:", "vertex 1", "inf"]);
}

#[test]
fn degenerate_face_names_face_and_line() {
    // Collinear corners: zero area.
    let (msg, err) = read_err(
        "flat.obj",
        b"v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 4\nf 2 3 4\nf 1 3 2\n",
    );
    contains_all(
        &msg,
        &[
            ":7:",
            "face 3 is degenerate", // the third f line: OBJ counts from 1
            "expected a face with non-zero area",
        ],
    );
    assert!(matches!(
        err.kind(),
        MeshError::DegenerateFace { face: 3, .. }
    ));
    // In ascii STL the line is that of the facet's "facet normal".
    let stl = b"solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n\
                facet normal 0 0 1\nouter loop\nvertex 1 0 0\nvertex 2 0 0\nvertex 3 0 0\nendloop\nendfacet\nendsolid s\n";
    let (msg, _) = read_err("flat.stl", stl);
    contains_all(&msg, &[":9:", "face 1 is degenerate"]);
    // A genuine thin sliver (height 1e-9 of its length) is not degenerate: the bound is
    // relative, near rounding level, and far below any real mesh's thinnest triangle.
    let m = PolyMesh::new(
        vec![DVec3::ZERO, DVec3::X, DVec3::new(0.5, 1e-9, 0.0)],
        vec![vec![0, 1, 2]],
    );
    assert!(validate(&m).is_ok());
    // ...and the same shape scaled by 1e-12 stays valid (scale invariance).
    let small = PolyMesh::new(
        m.positions.iter().map(|p| *p * 1e-12).collect(),
        m.faces.clone(),
    );
    assert!(validate(&small).is_ok());
}

#[test]
fn repeated_vertex_and_short_face() {
    let (msg, _) = read_err("rep.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 2\n");
    assert_eq!(
        msg,
        ":4: face 1 uses vertex 2 more than once; expected distinct vertices"
    );
    let (msg, _) = read_err("two.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2\n");
    assert_eq!(msg, ":5: face 2 has 2 vertices; expected at least 3");
}

#[test]
fn non_manifold_edge_names_both_vertices_and_all_faces() {
    // Three triangles on edge 0-1 (a "book" with three pages).
    let text = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n";
    let (msg, err) = read_err("book.obj", text);
    assert_eq!(
        msg,
        ":8: non-manifold edge (1, 2): shared by 3 faces (1, 2, 3); expected at most 2"
    );
    assert!(matches!(
        err.kind(),
        MeshError::NonManifoldEdge { v: [1, 2], .. }
    ));
}

#[test]
fn non_manifold_vertex_names_the_vertex() {
    // Two triangles touching only at vertex 0 (a bow tie).
    let text = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv -1 0 0\nv -1 -1 0\nf 1 2 3\nf 1 4 5\n";
    let (msg, err) = read_err("bowtie.obj", text);
    assert_eq!(
        msg,
        ":1: non-manifold vertex 1: its 2 faces form 2 separate fans; expected one"
    );
    assert!(matches!(
        err.kind(),
        MeshError::NonManifoldVertex {
            vertex: 1,
            fans: 2,
            ..
        }
    ));
}

#[test]
fn inconsistent_orientation_names_edge_and_faces() {
    let text = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\nf 1 2 4\n";
    // Faces 0 and 1 agree; face 2 = (0, 1, 3) runs 0 -> 1 like face 0 (edge 0-1 has just
    // two faces, so this is an orientation error, not a non-manifold one).
    let (msg, err) = read_err("flip.obj", text);
    assert_eq!(
        msg,
        ":7: inconsistent orientation: faces 1 and 3 both traverse edge 1 -> 2; expected \
         opposite directions (flip one of the faces)"
    );
    assert!(matches!(
        err.kind(),
        MeshError::InconsistentOrientation {
            v: [1, 2],
            faces: [1, 3]
        }
    ));
}

#[test]
fn unreferenced_vertices_warn_and_are_dropped_with_renumbering() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("extra.obj");
    std::fs::write(
        &path,
        "v 9 9 9\nv 0 0 0\nv 8 8 8\nv 1 0 0\nv 0 1 0\nv 7 7 7\nf 2 4 5\n",
    )
    .unwrap();
    let loaded = read_mesh(&path).unwrap();
    assert_eq!(loaded.dropped_vertices, vec![0, 2, 5]);
    assert_eq!(loaded.mesh.faces, vec![vec![0, 1, 2]]);
    assert_eq!(loaded.mesh.positions, vec![DVec3::ZERO, DVec3::X, DVec3::Y]);
    assert_eq!(loaded.warnings.len(), 1);
    let w = &loaded.warnings[0];
    assert!(w.starts_with(&path.display().to_string()), "{w}");
    // The warning counts as the file does (lines 1, 3, 6); the API stays 0-based.
    contains_all(w, &["3 unreferenced vertices", "dropped", "1, 3, 6"]);
    // validate() only warns.
    let m = PolyMesh::new(
        vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z],
        vec![vec![0, 1, 2]],
    );
    let warnings = validate(&m).unwrap();
    assert_eq!(warnings.len(), 1);
    contains_all(&warnings[0], &["1 unreferenced", ": 3"]);
}

#[test]
fn parse_errors_say_line_and_what_was_expected() {
    let (msg, _) = read_err("short.obj", b"v 0 0 0\nv 1 0\n");
    assert_eq!(
        msg,
        ":2: expected 3 numbers after 'v' (coordinate z of vertex 2), found end of line"
    );
    let (msg, _) = read_err("word.obj", b"v 0 zero 0\n");
    assert_eq!(
        msg,
        ":1: expected 3 numbers after 'v' (coordinate y of vertex 1), found 'zero'"
    );
    let (msg, _) = read_err("face.obj", b"v 0 0 0\nf 1 x 2\n");
    contains_all(
        &msg,
        &[":2:", "expected a vertex index", "in face 1", "found 'x'"],
    );

    let (msg, _) = read_err("trunc.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n");
    contains_all(
        &msg,
        &[
            ":5:",
            "coordinate x of vertex 2 (3 vertices announced)",
            "end of file",
        ],
    );
    let (msg, _) = read_err("hdr.off", b"PLY\n3 1 0\n");
    assert_eq!(msg, ":1: expected an 'OFF' header, found 'PLY'");

    let (msg, _) = read_err("fmt.ply", b"ply\nformat ascii 2.0 x\nformat ebcdic 1.0\n");
    contains_all(
        &msg,
        &[
            ":3:",
            "format ascii|binary_little_endian|binary_big_endian",
            "'format ebcdic 1.0'",
        ],
    );
    let (msg, _) = read_err(
        "noy.ply",
        b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float z\nend_header\n0 0\n",
    );
    contains_all(&msg, &[":3:", "x, y and z", "no scalar property 'y'"]);
    let (msg, _) = read_err(
        "body.ply",
        b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 one 0\n",
    );
    contains_all(
        &msg,
        &[":9:", "property 'y' of vertex 1 (2 announced)", "'one'"],
    );

    let (msg, _) = read_err("quad.stl", b"solid q\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid q\n");
    contains_all(
        &msg,
        &[":7:", "'endloop' after 3 vertices of facet 0", "'vertex'"],
    );
    let (msg, _) = read_err(
        "num.stl",
        b"solid q\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 abc\n",
    );
    contains_all(
        &msg,
        &[":5:", "coordinate z of corner 1 of facet 0", "'abc'"],
    );
}

#[test]
fn binary_errors_name_the_file_and_element_without_a_line() {
    let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty double x\nproperty double y\n\
                      property double z\nend_header\n"
        .to_vec();
    bytes.extend_from_slice(&[0u8; 8 * 4]); // one and a third vertices
    let (msg, err) = read_err("cut.ply", &bytes);
    assert_eq!(err.line(), None);
    contains_all(
        &msg,
        &[
            ": expected property 'y' of vertex 1 (2 announced)",
            "end of the binary data (32 bytes",
        ],
    );

    let mut stl = vec![0u8; 80];
    stl.extend_from_slice(&3u32.to_le_bytes());
    stl.extend_from_slice(&[0u8; 50]);
    let (msg, _) = read_err("cut.stl", &stl);
    contains_all(
        &msg,
        &["binary STL of 84 + 50 * 3 = 234 bytes", "134 bytes"],
    );
}

#[test]
fn file_level_errors() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.obj");
    let msg = read_mesh(&missing).unwrap_err().to_string();
    assert!(msg.starts_with(&missing.display().to_string()), "{msg}");
    let msg = read_mesh(&dir.path().join("mesh.xyz"))
        .unwrap_err()
        .to_string();
    contains_all(&msg, &["mesh.xyz", ".obj, .off, .ply or .stl"]);
    let fake_gz = dir.path().join("a.obj.gz");
    std::fs::write(&fake_gz, "v 0 0 0\n").unwrap();
    let msg = read_mesh(&fake_gz).unwrap_err().to_string();
    contains_all(&msg, &["a.obj.gz", "gzip"]);
    // In-memory reading uses the given name.
    let err = read_mesh_bytes(b"v 0 0\n", cpmesh_mesh::MeshFormat::Obj, "<stdin>").unwrap_err();
    assert!(err.to_string().starts_with("<stdin>:1: "), "{err}");
}

#[test]
fn trimesh_conversion_names_first_polygon() {
    let m = PolyMesh::new(
        vec![DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y],
        vec![vec![0, 1, 2], vec![0, 2, 3], vec![0, 1, 2, 3]],
    );
    let err = TriMesh::try_from(m.clone()).unwrap_err();
    assert!(
        err.to_string()
            .starts_with("face 2 has 4 vertices; expected a triangle"),
        "{err}"
    );
    let fan = m.triangulate_fan();
    assert_eq!(
        fan.triangles,
        vec![[0, 1, 2], [0, 2, 3], [0, 1, 2], [0, 2, 3]]
    );
    let back = PolyMesh::from(TriMesh::new(m.positions.clone(), vec![[0, 1, 2]]));
    assert_eq!(back.faces, vec![vec![0, 1, 2]]);
}

#[test]
fn writing_refuses_meshes_it_could_not_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.obj");
    let bad_index = PolyMesh::new(vec![DVec3::ZERO, DVec3::X, DVec3::Y], vec![vec![0, 1, 3]]);
    let msg = cpmesh_mesh::write_mesh(&path, &bad_index)
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with(&path.display().to_string()), "{msg}");
    assert!(
        msg.ends_with("face 0 refers to vertex 3 but there are 3 vertices"),
        "{msg}"
    );
    let nan = PolyMesh::new(
        vec![DVec3::ZERO, DVec3::X, DVec3::new(0.0, f64::NAN, 0.0)],
        vec![vec![0, 1, 2]],
    );
    let msg = cpmesh_mesh::write_mesh(&path, &nan)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("vertex 2 has a non-finite coordinate"),
        "{msg}"
    );
    // Nothing was created, not even a temporary file.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn ply_element_without_properties_and_huge_count_is_skipped_fast() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("odd.ply");
    std::fs::write(
        &path,
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\n\
         element face 1\nproperty list uchar int vertex_indices\nelement nothing 18446744073709551615\n\
         end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
    )
    .unwrap();
    let loaded = read_mesh(&path).unwrap();
    assert_eq!(loaded.mesh.faces.len(), 1);
}

#[test]
fn faces_in_triangle_strips_are_read() {
    // A scan whose faces are one PLY 'tristrips' element (as common-3d-test-models'
    // igea.ply): strips 0 1 2 3 and 3 2 4 (joined by -1) give three triangles, all
    // facing +z, which every other reader of the format would make of them too.
    let ply = b"ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n\
property float z\nelement tristrips 1\nproperty list int int vertex_indices\nend_header\n\
0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 2 0\n8 0 1 2 3 -1 2 3 4\n";
    let loaded = read_mesh_bytes(ply, cpmesh_mesh::MeshFormat::Ply, "strip.ply").unwrap();
    let m = TriMesh::try_from(loaded.mesh).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2], [2, 1, 3], [2, 3, 4]]);
    for t in &m.triangles {
        let [a, b, c] = t.map(|v| m.positions[v as usize]);
        assert!((b - a).cross(c - a).z > 0.0, "{t:?}");
    }
}

#[test]
fn a_file_without_faces_is_named_not_lost() {
    // Vertices only (a point cloud, or faces in an element the reader skips): an error
    // that says why, not an empty mesh that fails later as "no faces".
    let ply = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
property float z\nelement edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n\
0 0 0\n1 0 0\n0 1 0\n0 1\n";
    let (msg, _) = read_err("edges.ply", ply);
    assert!(msg.contains("expected at least one face"), "{msg}");
    assert!(msg.contains("'face' and 'tristrips'"), "{msg}");
    let (msg, _) = read_err("points.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    assert!(msg.contains("expected at least one face"), "{msg}");
}
