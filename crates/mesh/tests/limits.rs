//! Reading is bounded: caps on decompressed bytes, vertices and faces (checked while
//! reading, before the memory is spent), only regular files, and messages that say
//! what is wrong for coordinates too large and duplicate faces.

use std::io::Write;
use std::path::Path;

use cpmesh_mesh::{MeshError, ReadLimits, read_mesh, read_mesh_bytes, read_mesh_limited};

fn write(dir: &Path, name: &str, data: &[u8]) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, data).unwrap();
    p
}

fn gzip(data: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    e.write_all(data).unwrap();
    e.finish().unwrap()
}

const SQUARE: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n";

#[test]
fn a_gzip_bomb_stops_at_the_byte_cap() {
    let dir = tempfile::tempdir().unwrap();
    // 64 MiB of comment lines compress to about 64 KiB; with a 1 MiB cap decompression
    // stops after 1 MiB + 1 byte, whatever the stream would expand to.
    let mut text = SQUARE.as_bytes().to_vec();
    text.resize(64 << 20, b'#');
    let gz = gzip(&text);
    assert!(gz.len() < 1 << 20, "{} bytes compressed", gz.len());
    let p = write(dir.path(), "bomb.obj.gz", &gz);
    let limits = ReadLimits {
        max_bytes: 1 << 20,
        ..ReadLimits::default()
    };
    let e = read_mesh_limited(&p, &limits).unwrap_err();
    assert!(
        matches!(
            e.kind(),
            MeshError::TooLarge {
                option: "max_input_bytes",
                ..
            }
        ),
        "{e}"
    );
    let msg = e.to_string();
    assert!(msg.contains("above the cap of 1048576 bytes"), "{msg}");
    assert!(msg.contains("--max-input-bytes"), "{msg}");
    // Within the cap it reads.
    assert_eq!(read_mesh(&p).unwrap().mesh.n_faces(), 2);
}

#[test]
fn a_plain_file_above_the_byte_cap_is_refused_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "m.obj", SQUARE.as_bytes());
    let limits = ReadLimits {
        max_bytes: 10,
        ..ReadLimits::default()
    };
    let msg = read_mesh_limited(&p, &limits).unwrap_err().to_string();
    assert!(
        msg.starts_with(&format!("{}: at least {} bytes", p.display(), SQUARE.len())),
        "{msg}"
    );
}

#[test]
fn vertex_and_face_caps_stop_every_parser() {
    let limits = ReadLimits {
        max_vertices: 3,
        max_faces: 1,
        ..ReadLimits::default()
    };
    let read = |data: &[u8], format, name| {
        cpmesh_mesh::read_mesh_bytes_limited(data, format, name, &limits)
            .unwrap_err()
            .to_string()
    };
    use cpmesh_mesh::MeshFormat::*;
    // OBJ stops at the 4th vertex, on its line.
    let m = read(SQUARE.as_bytes(), Obj, "m.obj");
    assert!(
        m.starts_with("m.obj:4: at least 4 vertices, above the cap of 3"),
        "{m}"
    );
    // OFF and PLY refuse the counts announced in the header, before reading on.
    let m = read(b"OFF\n4000000000 1 0\n", Off, "m.off");
    assert!(
        m.contains("at least 4000000000 vertices, above the cap of 3"),
        "{m}"
    );
    let ply = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\nelement face 1000000000000\nproperty list uchar int vertex_indices\nend_header\n";
    let m = read(ply, Ply, "m.ply");
    assert!(
        m.contains("at least 1000000000000 faces, above the cap of 1 faces"),
        "{m}"
    );
    assert!(m.contains("max_input_faces"), "{m}");
    // Binary STL: the triangle count is the file's size.
    let mut stl = vec![0u8; 80];
    stl.extend_from_slice(&2u32.to_le_bytes());
    stl.resize(84 + 2 * 50, 0);
    let m = read(&stl, Stl, "m.stl");
    assert!(m.contains("at least 2 faces"), "{m}");
}

#[test]
fn a_symlink_to_a_device_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("x.stl");
    std::os::unix::fs::symlink("/dev/urandom", &link).unwrap();
    let e = read_mesh(&link).unwrap_err();
    assert!(
        matches!(e.kind(), MeshError::NotARegularFile { kind: "a device" }),
        "{e}"
    );
    assert!(
        e.to_string().contains("not a regular file (a device)"),
        "{e}"
    );
    // A folder named like a mesh, too.
    std::fs::create_dir(dir.path().join("d.obj")).unwrap();
    let e = read_mesh(&dir.path().join("d.obj")).unwrap_err();
    assert!(
        e.to_string().contains("not a regular file (a folder)"),
        "{e}"
    );
    // A symlink to a regular file reads as the file.
    let real = write(dir.path(), "real.obj", SQUARE.as_bytes());
    let link = dir.path().join("link.obj");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    assert_eq!(read_mesh(&link).unwrap().mesh.n_faces(), 2);
}

#[test]
fn coordinates_whose_area_overflows_are_called_too_large_not_degenerate() {
    let big: String = SQUARE
        .lines()
        .map(|l| match l.strip_prefix("v ") {
            Some(c) => {
                let c: Vec<f64> = c
                    .split(' ')
                    .map(|x| x.parse::<f64>().unwrap() * 1e300)
                    .collect();
                format!("v {:e} {:e} {:e}\n", c[0], c[1], c[2])
            }
            None => format!("{l}\n"),
        })
        .collect();
    let msg = read_mesh_bytes(big.as_bytes(), cpmesh_mesh::MeshFormat::Obj, "big.obj")
        .unwrap_err()
        .to_string();
    assert!(
        msg.starts_with("big.obj:5: face 1: coordinates too large (area overflows f64"),
        "{msg}"
    );
    assert!(msg.contains("rescale"), "{msg}");
    // 1e150 still works: its areas (1e300) are finite.
    let ok = big.replace("e300", "e150");
    assert!(read_mesh_bytes(ok.as_bytes(), cpmesh_mesh::MeshFormat::Obj, "ok.obj").is_ok());
}

#[test]
fn an_exact_duplicate_face_is_named_as_one() {
    let dup = format!("{SQUARE}f 1 2 3\n");
    let msg = read_mesh_bytes(dup.as_bytes(), cpmesh_mesh::MeshFormat::Obj, "dup.obj")
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("duplicate face 1 and 3: both use vertices 1, 2, 3"),
        "{msg}"
    );
    assert!(!msg.contains("orientation"), "{msg}");
    // The same face reversed (listed twice, once flipped) is a duplicate too.
    let rev = format!("{SQUARE}f 3 2 1\n");
    let msg = read_mesh_bytes(rev.as_bytes(), cpmesh_mesh::MeshFormat::Obj, "rev.obj")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("duplicate face 1 and 3"), "{msg}");
    // A genuinely flipped neighbour still gets the orientation message.
    let flipped = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 4 3\n";
    let msg = read_mesh_bytes(flipped.as_bytes(), cpmesh_mesh::MeshFormat::Obj, "f.obj")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("inconsistent orientation"), "{msg}");
}
