//! The one explicit list of every stage the `cpmesh` binary knows.
//!
//! Adding a generator is one new crate under `plugins/` and one line here (plus its
//! dependency in this crate's Cargo.toml).

use cpmesh_pipeline::Registry;

/// Every registered stage, in the order `cpmesh stages` lists them.
pub fn registry() -> Registry {
    let mut r = Registry::new();
    cpmesh_plugin_init::register(&mut r);
    cpmesh_plugin_remesh::register(&mut r);
    cpmesh_plugin_cp::register(&mut r);
    cpmesh_plugin_spheres::register(&mut r);
    cpmesh_plugin_beams::register(&mut r);
    cpmesh_plugin_angles::register(&mut r);
    cpmesh_plugin_sheets::register(&mut r);
    cpmesh_plugin_pattern::register(&mut r);
    cpmesh_plugin_gaps::register(&mut r);
    cpmesh_plugin_honeycomb::register(&mut r);
    cpmesh_plugin_trihex::register(&mut r);
    cpmesh_plugin_ornaments::register(&mut r);
    cpmesh_plugin_rhombic::register(&mut r);
    r
}
