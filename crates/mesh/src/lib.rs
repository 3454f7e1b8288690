//! Polygon and triangle meshes: half-edge connectivity, validation, OBJ/OFF/PLY/STL IO.
