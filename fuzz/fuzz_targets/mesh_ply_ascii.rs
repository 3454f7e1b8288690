#![no_main]
// Entry point and its bounds: cpmesh::fuzz_entry::mesh_ply_ascii.
libfuzzer_sys::fuzz_target!(|data: &[u8]| cpmesh::fuzz_entry::mesh_ply_ascii(data));
