//! Reference surfaces: closest-point projection with normals, boundary projection with tangents.
