//! The circle-packing mesh solver (f_cp, f_bp, proximity terms) and CP geometry.
