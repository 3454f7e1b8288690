//! Mesh input and initialization stages.
