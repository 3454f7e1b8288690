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
    /// True circular arcs (ornaments), each on its own operation layer.
    pub arcs: Vec<PartArc>,
}

/// The operation an arc of a part stands for on the cut sheets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum ArcOperation {
    /// Drawn on the ENGRAVE layer.
    Engrave,
    /// Drawn on the CUT layer (cut through, e.g. a perforated ornament).
    Cut,
}

/// A circular arc in the part's flat frame: counter-clockwise about `centre` from
/// angle `start` to angle `end` (radians, from the frame's +x axis). A sweep of a
/// full turn (`end − start ≥ 2π`) is a whole circle.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PartArc {
    pub centre: [f64; 2],
    pub radius: f64,
    pub start: f64,
    pub end: f64,
    pub operation: ArcOperation,
}

impl PartArc {
    /// A whole circle.
    pub fn circle(centre: [f64; 2], radius: f64, operation: ArcOperation) -> Self {
        Self {
            centre,
            radius,
            start: 0.0,
            end: std::f64::consts::TAU,
            operation,
        }
    }

    /// Whether the arc is a whole circle.
    pub fn is_circle(&self) -> bool {
        self.end - self.start >= std::f64::consts::TAU * (1.0 - 1e-12)
    }

    /// The counter-clockwise sweep in [0, 2π] (a whole circle: 2π).
    pub fn sweep(&self) -> f64 {
        if self.is_circle() {
            std::f64::consts::TAU
        } else {
            (self.end - self.start).rem_euclid(std::f64::consts::TAU)
        }
    }

    /// The point at angle `a` on the arc's circle.
    pub fn point_at(&self, a: f64) -> [f64; 2] {
        let (s, c) = a.sin_cos();
        [
            self.centre[0] + self.radius * c,
            self.centre[1] + self.radius * s,
        ]
    }

    /// Start and end points.
    pub fn end_points(&self) -> [[f64; 2]; 2] {
        [self.point_at(self.start), self.point_at(self.end)]
    }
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

    /// Length of the cutter's path through the part: the outline and every arc on
    /// the CUT operation (engraving and drilling are not cutting).
    pub fn cutting_length(&self) -> f64 {
        self.perimeter()
            + self
                .arcs
                .iter()
                .filter(|a| a.operation == ArcOperation::Cut)
                .map(|a| a.radius * a.sweep())
                .sum::<f64>()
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

impl FlatPart {
    /// Where the drill holes of radius `r` go: each mark as given when it is at least
    /// `2 r` inside the outline; a mark closer to the cut line (e.g. on it, at a node
    /// axis on a plate's end) is moved inwards along the nearest edge's inner normal
    /// until it is `2 r` from that edge, so the hole lies wholly inside the part with
    /// material around it. (Parts too thin for that keep the point moved halfway in.)
    pub fn drill_positions(&self, r: f64) -> Vec<[f64; 2]> {
        use crate::geom::{point_in_polygon, point_segment_distance};
        let o = &self.outline;
        let n = o.len();
        let ccw = crate::geom::signed_area(o) >= 0.0;
        let edge_dist = |p: [f64; 2]| {
            (0..n)
                .map(|i| (point_segment_distance(p, o[i], o[(i + 1) % n]), i))
                .fold((f64::INFINITY, 0), |a, b| if b.0 < a.0 { b } else { a })
        };
        self.drill_marks
            .iter()
            .map(|&p| {
                let (d, i) = edge_dist(p);
                if d >= 2.0 * r && point_in_polygon(p, o) {
                    return p;
                }
                let (a, b) = (o[i], o[(i + 1) % n]);
                let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
                let l = ex.hypot(ey).max(f64::MIN_POSITIVE);
                // Inner normal: left of the edge for a counter-clockwise outline.
                let nrm = if ccw {
                    [-ey / l, ex / l]
                } else {
                    [ey / l, -ex / l]
                };
                // Signed distance of p from the edge's line, positive inside.
                let h = (p[0] - a[0]) * nrm[0] + (p[1] - a[1]) * nrm[1];
                let step = 2.0 * r - h;
                let q = [p[0] + step * nrm[0], p[1] + step * nrm[1]];
                if edge_dist(q).0 >= r && point_in_polygon(q, o) {
                    q
                } else {
                    [p[0] + 0.5 * step * nrm[0], p[1] + 0.5 * step * nrm[1]]
                }
            })
            .collect()
    }
}

impl PartSet {
    /// Total outline area of all parts.
    pub fn area(&self) -> f64 {
        self.parts.iter().map(FlatPart::area).sum()
    }

    /// The largest flatness error of any part (0 for an empty set).
    pub fn max_flatness_error(&self) -> f64 {
        self.parts
            .iter()
            .map(|p| p.flatness_error)
            .fold(0.0, f64::max)
    }
}
