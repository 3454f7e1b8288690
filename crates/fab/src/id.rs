//! The one id convention of every file a user sees (sheet labels, CSV tables, OBJ
//! groups, DXF 3D models, error messages about outputs).
//!
//! An id is a prefix naming the kind ([`IdKind`]) and a **1-based** number,
//! zero-padded to the width of the largest number of that kind in the run, so that
//! ids sort as they number and the same element has the same id in every file:
//! 600 panels are `P001` … `P600`, 1 200 beams `B0001` … `B1200`. Sheet file names
//! use the same rule without a prefix letter (`sheet_001.dxf` … `sheet_120.dxf`).
//!
//! ```
//! use cpmesh_fab::id::{IdFormat, IdKind};
//!
//! let panels = IdFormat::new(IdKind::Panel, 600);
//! assert_eq!(panels.id(0), "P001"); // index 0 is the first panel
//! assert_eq!(panels.id(599), "P600");
//! assert_eq!(panels.index("P042"), Some(41));
//! assert_eq!(IdFormat::new(IdKind::Beam, 9).id(8), "B9");
//! assert_eq!(IdFormat::number(119, 120), "120");
//! assert_eq!(IdFormat::number(0, 120), "001");
//! ```

use std::fmt;

/// What an id names; each kind has its own prefix letter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum IdKind {
    /// `P`: a triangle panel (one per face of the CP mesh; also its incircle).
    Panel,
    /// `B`: a beam of the hex dual and its plate (one per interior edge).
    Beam,
    /// `N`: a hex-dual node (one per face, on the incircle axis).
    Node,
    /// `V`: a vertex node (one per mesh vertex, members along the mesh edges).
    VertexNode,
    /// `S`: a sphere of the packing (one per mesh vertex).
    Sphere,
    /// `T`: a node type of the node catalogue.
    NodeType,
    /// `C`: a contact point of two incircles (one per interior edge).
    Contact,
    /// `Q`: a circular quad of the Fig. 5 contact pattern (`pattern.contacts`).
    PatternQuad,
    /// `D`: a triangle of the Fig. 5 contact pattern (`pattern.contacts`).
    PatternTriangle,
    /// `R`: a circular quad of the almost-rhombic hybrid mesh (`cp.almost_rhombic`).
    HybridQuad,
    /// `H`: a triangle of the almost-rhombic hybrid mesh (`cp.almost_rhombic`).
    HybridTriangle,
}

impl IdKind {
    /// Every kind, for documentation tables.
    pub const ALL: [IdKind; 11] = [
        IdKind::Panel,
        IdKind::Beam,
        IdKind::Node,
        IdKind::VertexNode,
        IdKind::Sphere,
        IdKind::NodeType,
        IdKind::Contact,
        IdKind::PatternQuad,
        IdKind::PatternTriangle,
        IdKind::HybridQuad,
        IdKind::HybridTriangle,
    ];

    /// The prefix letter.
    pub const fn prefix(self) -> &'static str {
        match self {
            IdKind::Panel => "P",
            IdKind::Beam => "B",
            IdKind::Node => "N",
            IdKind::VertexNode => "V",
            IdKind::Sphere => "S",
            IdKind::NodeType => "T",
            IdKind::Contact => "C",
            IdKind::PatternQuad => "Q",
            IdKind::PatternTriangle => "D",
            IdKind::HybridQuad => "R",
            IdKind::HybridTriangle => "H",
        }
    }

    /// What the kind names, in words.
    pub const fn describe(self) -> &'static str {
        match self {
            IdKind::Panel => "triangle panel (face of the CP mesh) and its incircle",
            IdKind::Beam => "hex-dual beam and its plate (interior edge)",
            IdKind::Node => "hex-dual node (face)",
            IdKind::VertexNode => "vertex node (mesh vertex)",
            IdKind::Sphere => "sphere of the packing (mesh vertex)",
            IdKind::NodeType => "node type of the node catalogue",
            IdKind::Contact => "contact point of two incircles (interior edge)",
            IdKind::PatternQuad => "circular quad of the Fig. 5 contact pattern",
            IdKind::PatternTriangle => "triangle of the Fig. 5 contact pattern",
            IdKind::HybridQuad => "circular quad of the almost-rhombic hybrid mesh (one per quad)",
            IdKind::HybridTriangle => {
                "triangle of the almost-rhombic hybrid mesh (at a mesh vertex)"
            }
        }
    }
}

/// Formats the ids of one kind in one run: prefix and 1-based number, zero-padded
/// to the digits of `count` (the largest number).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct IdFormat {
    prefix: String,
    width: usize,
}

impl IdFormat {
    /// Ids of `kind` when the run has `count` of them.
    pub fn new(kind: IdKind, count: usize) -> Self {
        Self::with_prefix(kind.prefix(), count)
    }

    /// Ids with a caller-chosen prefix (a stage option may rename a kind's prefix).
    pub fn with_prefix(prefix: &str, count: usize) -> Self {
        IdFormat {
            prefix: prefix.to_string(),
            width: digits(count),
        }
    }

    /// The id of the element at 0-based `index`.
    pub fn id(&self, index: usize) -> String {
        format!("{}{:0w$}", self.prefix, index + 1, w = self.width)
    }

    /// [`IdFormat::id`] for an optional index (`""` for none: a missing neighbour).
    pub fn opt_id(&self, index: Option<usize>) -> String {
        index.map(|i| self.id(i)).unwrap_or_default()
    }

    /// The 0-based index an id of this format names (`None` if it is not one).
    pub fn index(&self, id: &str) -> Option<usize> {
        let n: usize = id.strip_prefix(&self.prefix)?.parse().ok()?;
        n.checked_sub(1)
    }

    /// The prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// Just the 1-based number of `index` padded to the digits of `count` (sheet file
    /// names: `sheet_007.dxf` of 120).
    pub fn number(index: usize, count: usize) -> String {
        format!("{:0w$}", index + 1, w = digits(count))
    }
}

impl fmt::Display for IdFormat {
    /// `P001…P600`-style: the form of the ids, for documentation and messages.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{:0w$}", self.prefix, 1, w = self.width)
    }
}

/// Decimal digits of `n` (at least 1).
fn digits(n: usize) -> usize {
    n.max(1).to_string().len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn padded_to_the_largest_number_and_sorted_as_numbered() {
        for count in [1usize, 9, 10, 99, 100, 101, 1000, 123_456] {
            let f = IdFormat::new(IdKind::Node, count);
            let ids: Vec<String> = (0..count.min(2000)).map(|i| f.id(i)).collect();
            // One width for all ids of the kind, the width of the largest.
            let last = f.id(count - 1);
            assert_eq!(last, format!("N{count}"));
            assert!(ids.iter().all(|s| s.len() == last.len()), "{count}");
            // Text order is number order.
            assert!(ids.windows(2).all(|w| w[0] < w[1]), "{count}");
            // Every id parses back to its index.
            assert!(ids.iter().enumerate().all(|(i, s)| f.index(s) == Some(i)));
        }
        assert_eq!(IdFormat::new(IdKind::Panel, 1).index("P0"), None);
        assert_eq!(IdFormat::new(IdKind::Panel, 1).index("B1"), None);
    }

    #[test]
    fn prefixes_are_distinct() {
        let mut p: Vec<&str> = IdKind::ALL.iter().map(|k| k.prefix()).collect();
        p.sort();
        p.dedup();
        assert_eq!(p.len(), IdKind::ALL.len());
    }
}
