//! Fabrication: flat parts, labels, sheet nesting.
