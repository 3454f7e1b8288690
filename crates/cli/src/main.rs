//! The `cpmesh` command line; everything lives in the library (src/lib.rs), which a
//! program with stages of its own calls the same way (`cpmesh::main_with`).

#[global_allocator]
static ALLOCATOR: cpmesh::HugePageHint = cpmesh::HugePageHint;

fn main() -> std::process::ExitCode {
    cpmesh::main_with(|_| {})
}
