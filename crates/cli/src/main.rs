//! The `cpmesh` command line; everything lives in the library (src/lib.rs).

mod huge_pages;

#[global_allocator]
static ALLOCATOR: huge_pages::HugePageHint = huge_pages::HugePageHint;

fn main() -> std::process::ExitCode {
    cpmesh::main()
}
