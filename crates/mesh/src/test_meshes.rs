//! Where the tests and benchmarks find the third-party test meshes (CGAL, OpenFOAM and
//! gmsh data: scans, CAD patches, terrain, closed and holed surfaces), which are not
//! part of this repository.

use std::path::{Path, PathBuf};

/// The folder of third-party test meshes: `CPMESH_MESHES` if set, else `shared/meshes`
/// in the folder that holds the workspace (where CI places them). `None` when neither
/// holds `marker` (a file that must be there), so callers can skip with a message.
pub fn third_party_meshes_dir(marker: &str) -> Option<PathBuf> {
    let root = std::env::var_os("CPMESH_MESHES").map_or_else(
        || {
            // crates/mesh → the workspace → the folder holding it.
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("..")
                .join("..")
                .join("..")
                .join("shared")
                .join("meshes")
        },
        PathBuf::from,
    );
    root.join(marker).is_file().then_some(root)
}

/// [`third_party_meshes_dir`] for a test that skips without the meshes: `None` after a
/// SKIPPED line on stderr saying how to provide them.
pub fn third_party_meshes_or_skip(marker: &str) -> Option<PathBuf> {
    let root = third_party_meshes_dir(marker);
    if root.is_none() {
        eprintln!(
            "SKIPPED: no third-party meshes (set CPMESH_MESHES to their folder; see the README)"
        );
    }
    root
}
