//! The flat part: what generators hand to fabrication.

/// One part to be cut from sheet material, in its own flat 2D frame (model units).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FlatPart {
    /// Unique part id, also the group name of the part on the 3D model (e.g. "P0012", "B0345").
    pub id: String,
    /// What the part is ("panel", "plate", ...), for reports.
    pub kind: String,
    /// Closed outline, counter-clockwise, first point not repeated.
    pub outline: Vec<[f64; 2]>,
    /// Engraved circles (centre, radius), e.g. the incircle of a panel.
    pub engrave_circles: Vec<([f64; 2], f64)>,
    /// Engraved line segments.
    pub engrave_lines: Vec<[[f64; 2]; 2]>,
    /// Drill marks (centre points), e.g. node axes.
    pub drill_marks: Vec<[f64; 2]>,
    /// How far the 3D part is from flat, relative to its size (0 for a triangle).
    pub flatness_error: f64,
}

/// All parts of one kind from one stage.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct PartSet {
    pub parts: Vec<FlatPart>,
}

impl FlatPart {
    /// Area enclosed by the outline (model units²).
    pub fn area(&self) -> f64 {
        crate::geom::signed_area(&self.outline).abs()
    }

    /// Length of the closed outline.
    pub fn perimeter(&self) -> f64 {
        let n = self.outline.len();
        (0..n)
            .map(|i| {
                let (a, b) = (self.outline[i], self.outline[(i + 1) % n]);
                ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt()
            })
            .sum()
    }
}

impl PartSet {
    /// Total outline area of all parts.
    pub fn area(&self) -> f64 {
        self.parts.iter().map(FlatPart::area).sum()
    }
}
