#![no_main]
// Entry point and its bounds: cpmesh::fuzz_entry::solve.
libfuzzer_sys::fuzz_target!(|data: &[u8]| cpmesh::fuzz_entry::solve(data));
