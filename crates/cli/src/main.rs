//! The `cpmesh` command line; everything lives in the library (src/lib.rs).

fn main() -> std::process::ExitCode {
    cpmesh::main()
}
