//! The modules of this crate import each other without a circle, and `spec` (what a
//! stage declares) imports none of them: every module can be read after the ones it
//! names (docs/notes/house.md has the graph before and after it was untangled).

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Module → the modules it names as `crate::<module>` outside its `#[cfg(test)]` part.
fn imports() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut texts = BTreeMap::new();
    for e in std::fs::read_dir(&src).expect("src folder") {
        let p = e.expect("entry").path();
        let name = p.file_stem().expect("name").to_string_lossy().into_owned();
        if p.extension().is_some_and(|x| x == "rs") && name != "lib" {
            let text = std::fs::read_to_string(&p).expect("readable");
            let code = text.split("#[cfg(test)]").next().unwrap_or("").to_string();
            texts.insert(name, code);
        }
    }
    let modules: BTreeSet<String> = texts.keys().cloned().collect();
    texts
        .iter()
        .map(|(m, code)| {
            let named = code
                .split("crate::")
                .skip(1)
                .map(|rest| {
                    rest.split(|c: char| !(c.is_alphanumeric() || c == '_'))
                        .next()
                        .unwrap_or("")
                })
                .filter(|t| modules.contains(*t) && *t != m)
                .map(String::from)
                .collect();
            (m.clone(), named)
        })
        .collect()
}

#[test]
fn modules_import_each_other_without_a_circle_and_spec_is_a_leaf() {
    let graph = imports();
    assert!(graph.len() >= 15, "found only {} modules", graph.len());
    assert!(graph["spec"].is_empty(), "spec imports {:?}", graph["spec"]);
    // Kahn's algorithm: modules whose imports are all placed are placed next; what is
    // left at the end sits on a circle or imports one that does.
    let mut placed = BTreeSet::new();
    loop {
        let next: Vec<&String> = graph
            .iter()
            .filter(|(m, deps)| !placed.contains(*m) && deps.iter().all(|d| placed.contains(d)))
            .map(|(m, _)| m)
            .collect();
        if next.is_empty() {
            break;
        }
        placed.extend(next.into_iter().cloned());
    }
    let circle: BTreeMap<_, _> = graph.iter().filter(|(m, _)| !placed.contains(*m)).collect();
    assert!(
        circle.is_empty(),
        "modules on (or importing) an import circle: {circle:?}"
    );
}
