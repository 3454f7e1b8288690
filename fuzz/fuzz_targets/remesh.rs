#![no_main]
// Entry point and its bounds: cpmesh::fuzz_entry::remesh.
libfuzzer_sys::fuzz_target!(|data: &[u8]| cpmesh::fuzz_entry::remesh(data));
