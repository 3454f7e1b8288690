//! Examples live in this folder; run them with `cargo run --release -p cpmesh-examples --example NAME`.
