//! Pipeline engine: TOML configs, stage registry, typed artifacts, manifest.
