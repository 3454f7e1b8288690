//! Reports: angle histogram and node types (in progress).

pub fn register(_r: &mut cpmesh_pipeline::Registry) {}
