//! `cpmesh` with this crate's stage: the built-in command line, one line.

#[global_allocator]
static ALLOCATOR: cpmesh::HugePageHint = cpmesh::HugePageHint;

fn main() -> std::process::ExitCode {
    cpmesh::main_with(cpmesh_plugin_example::register)
}
