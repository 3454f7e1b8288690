//! `cpmesh` for the end-to-end tests (see Cargo.toml).

fn main() -> std::process::ExitCode {
    cpmesh::main()
}
