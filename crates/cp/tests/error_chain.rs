//! An error printed with its whole chain (as the CLI does) says each cause once.

#[test]
fn solver_input_errors_print_their_cause_once() {
    let errors = [
        cpmesh_cp::CpError::from(cpmesh_lsq::LsqError::NonFiniteStart { index: 2 }),
        cpmesh_cp::CpError::from(cpmesh_mesh::MeshError::TooFewVertices { face: 4, n: 2 }),
    ];
    for e in errors {
        let mut chain = e.to_string();
        let mut source = std::error::Error::source(&e);
        while let Some(s) = source {
            chain += &format!(": {s}");
            source = s.source();
        }
        let inner = match &e {
            cpmesh_cp::CpError::Lsq(i) => i.to_string(),
            cpmesh_cp::CpError::Mesh(i) => i.to_string(),
            _ => unreachable!(),
        };
        assert_eq!(chain.matches(&inner).count(), 1, "{chain}");
    }
}
