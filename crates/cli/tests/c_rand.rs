//! The `cpmesh` binary turns on cpmesh-lsq's per-thread C `rand` (the library crates
//! leave it off): without it nested dissection would silently stop running METIS calls
//! in parallel.

#[test]
fn the_binary_replaces_the_c_library_rand_for_parallel_dissection() {
    assert!(
        cpmesh_lsq::REPLACES_C_RAND,
        "crates/cli must enable cpmesh-lsq's feature per-thread-c-rand"
    );
}
