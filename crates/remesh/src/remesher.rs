//! The remeshing passes and their driver.

use crate::curves::{self, Curves};
use crate::halfedge::{HalfEdgeMesh, NONE, angles, min_angle, next, prev};
use crate::quality::{FOLDED_COS, MeshQuality, TopologySummary, folded_faces, mesh_quality};
use crate::sizing::{self, SizeField, edge_for_faces};
use crate::{RemeshError, RemeshOptions, Target};
use cpmesh_mesh::{DEGENERATE_ANGLE_DEG, Topology, TriMesh, loop_length};
use cpmesh_surface::{MeshSurface, ReferenceSurface};
use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// Seconds per phase.
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct PhaseSeconds {
    /// Validation, reference surface (BVH), curves and size field.
    pub setup: f64,
    pub split: f64,
    pub collapse: f64,
    pub flip: f64,
    /// Tangential (Lloyd) relaxation with projection onto Φ.
    pub relax: f64,
    /// Final angle improvement (flips, relaxation, needle collapses).
    pub improve: f64,
    /// Compaction, topology check and quality measures.
    pub finish: f64,
    pub total: f64,
}

/// What [`remesh`] did and how well its promises hold.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RemeshReport {
    pub input: TopologySummary,
    pub output: TopologySummary,
    /// Target edge length range used (equal ends for a uniform target, but for a
    /// boundary loop too short for it: then the low end is the length next to it).
    pub target_edge_length: [f64; 2],
    /// The incircle diameters those lengths give on equilateral triangles (L/√3).
    pub target_circle_diameter: [f64; 2],
    pub quality: MeshQuality,
    /// Curves (boundary pieces and creases) and corners kept.
    pub curves: usize,
    pub corners: usize,
    /// Tips of Φ kept as vertices (cone-like points: horns, spikes; see the `tips`
    /// module), besides the corners.
    pub tips: usize,
    /// With the default target: the face count asked for instead of the input's, because
    /// the boundary has corners (edges at most [`CORNER_EDGE_FRACTION`] of the diagonal, so that the corners
    /// the CP solve slides past are cut by little); `None` when the input's count was used.
    pub faces_for_corners: Option<usize>,
    /// With the default target: the face count asked for instead of the input's, because
    /// Φ is closed and coarse (edges at most [`COARSE_CLOSED_EDGE_FRACTION`] of the
    /// diagonal, at most [`COARSE_CLOSED_MAX_FACTOR`] times the input's faces); `None`
    /// when the input's count (or the corners' one) was used.
    pub faces_for_coarse: Option<usize>,
    pub iterations: usize,
    pub lloyd_iterations: usize,
    pub seconds: PhaseSeconds,
    /// Where Φ is an annulus: its modulus, the isotropic remesh's and the lattice's, and
    /// which of the two is the output (see [`crate::annulus`]); `None` otherwise.
    pub annulus: Option<crate::AnnulusReport>,
}

/// The remeshed mesh and its report.
#[derive(Debug, Clone)]
pub struct Remeshed {
    pub mesh: TriMesh,
    pub report: RemeshReport,
}

struct Context<'a> {
    surface: &'a MeshSurface,
    curves: &'a Curves,
    field: SizeField,
    /// Splitting stops at this many faces (see [`SPLIT_BUDGET_FACTOR`]).
    split_budget: usize,
}

/// Splitting stops once the mesh has this many times the estimated output's faces
/// (plus the input's): a last-resort bound for inputs whose edges are all far longer
/// than their target at once, where each of split's 8 sweeps quadruples the faces
/// (4⁸ = 65 536 per input face) before the collapses take nearly all of them back: a
/// 3 × 3 grid with its centre raised to a spike 1e5 high grew to 146 530 vertices in
/// the first split alone and never finished; within the budget it ends in a second.
/// A remesh that meets its target never comes near 64 times it.
const SPLIT_BUDGET_FACTOR: f64 = 64.0;

impl Context<'_> {
    /// Whether the mesh may still grow by a split (faces dead or alive: an upper bound,
    /// and what memory holds). The angle improvement splits needles' sides and caps'
    /// long edges once per face and round, so without this bound its dozen rounds could
    /// triple the faces each time (a fuzzed needle fan grew to 1.7 million faces and
    /// ran for minutes); at the budget it only flips, collapses and moves.
    fn may_split(&self, m: &HalfEdgeMesh) -> bool {
        m.tri.len() < self.split_budget
    }

    /// Where a vertex of the kind (`curve`, `corner`) at `p` belongs.
    fn project(&self, curve: u32, p: DVec3) -> DVec3 {
        if curve != NONE {
            self.curves.project(curve, p)
        } else {
            self.surface.project(p).point
        }
    }
}

/// Remeshes `mesh` isotropically on the surface it describes; see the crate docs.
///
/// A mesh whose size is far from 1 (beyond [`UNSCALED_EXTENT`]) is remeshed scaled by a
/// power of two to a size near 1 and scaled back: such scalings are exact in floating
/// point, so the result is the same mesh, and the passes never meet coordinates whose
/// squares overflow or underflow (a flat 3 × 3 grid at 1e78 never finished). A mesh
/// within the range is remeshed as it is, bit for bit as before.
///
/// Where Φ is an annulus the isotropic remesh is the chart for the lattice of
/// [`crate::annulus`] (`options.strategy`), which replaces it where it fits.
pub fn remesh(mesh: &TriMesh, options: &RemeshOptions) -> Result<Remeshed, RemeshError> {
    let isotropic = remesh_isotropic(mesh, options)?;
    let uniform = !matches!(options.target, Target::Graded { .. });
    crate::annulus::apply(mesh, options.strategy, uniform, isotropic)
}

fn remesh_isotropic(mesh: &TriMesh, options: &RemeshOptions) -> Result<Remeshed, RemeshError> {
    let Some(s) = normalizing_scale(mesh)? else {
        return remesh_as_given(mesh, options);
    };
    let scaled = TriMesh::new(
        mesh.positions.iter().map(|&p| p * s).collect(),
        mesh.triangles.clone(),
    );
    let mut o = options.clone();
    o.target = scale_target(&options.target, s);
    let back = 1.0 / s;
    let mut out = remesh_as_given(&scaled, &o).map_err(|e| match e {
        RemeshError::TopologyChanged {
            input_chi,
            input_loops,
            input_components,
            output_chi,
            output_loops,
            output_components,
            target,
        } => RemeshError::TopologyChanged {
            input_chi,
            input_loops,
            input_components,
            output_chi,
            output_loops,
            output_components,
            target: target * back,
        },
        e => e,
    })?;
    for p in &mut out.mesh.positions {
        *p *= back;
    }
    let r = &mut out.report;
    r.target_edge_length = r.target_edge_length.map(|x| x * back);
    r.target_circle_diameter = r.target_circle_diameter.map(|x| x * back);
    r.quality.edge_length = r.quality.edge_length.map(|x| x * back);
    r.quality.incircle_diameter = r.quality.incircle_diameter.map(|x| x * back);
    Ok(out)
}

/// The face count a target asks for directly, if it does.
fn face_goal_of(target: &Target, input_faces: usize) -> Option<usize> {
    match target {
        Target::InputFaces => Some(input_faces),
        Target::Faces(f) => Some(*f),
        _ => None,
    }
}

/// About how many faces the output will have, before anything is allocated for it: the
/// face count asked for, or else each input face's area over that of an equilateral
/// triangle of the smallest target at its corners (√3/4·L²), summed. An upper estimate
/// for a graded field, exact to rounding for a uniform one (the passes meet it within
/// a few percent). A float: an edge length of 1e-9 on a unit square asks for 4.6e17.
fn estimated_faces(m: &HalfEdgeMesh, face_goal: Option<usize>) -> f64 {
    if let Some(f) = face_goal {
        return f as f64;
    }
    m.tri
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| m.pos[v as usize]);
            let area = 0.5 * (b - a).cross(c - a).length();
            let l = t
                .map(|v| m.size[v as usize])
                .into_iter()
                .fold(f64::INFINITY, f64::min);
            4.0 * area / (3f64.sqrt() * l * l)
        })
        .sum()
}

/// Meshes whose largest bounding-box extent lies in `[1/UNSCALED_EXTENT, UNSCALED_EXTENT]`
/// are remeshed as given: every model in millimetres up to a kilometre, in metres or
/// in inches. Beyond it the remesher works on a copy scaled by a power of two.
pub const UNSCALED_EXTENT: f64 = (1u64 << 20) as f64;

/// The power of two that brings the mesh's largest extent near 1, or `None` when it
/// is within [`UNSCALED_EXTENT`] already. Coordinates so large that the extent
/// overflows are refused: no scale makes their differences meaningful.
fn normalizing_scale(mesh: &TriMesh) -> Result<Option<f64>, RemeshError> {
    let Some((lo, hi)) = mesh.bounding_box() else {
        return Ok(None);
    };
    let extent = (hi - lo).max_element();
    if !extent.is_finite() {
        return Err(RemeshError::BadOption(format!(
            "coordinates too large: the bounding box spans {extent} (from {lo} to {hi}); \
             rescale the mesh"
        )));
    }
    if extent == 0.0 || (1.0 / UNSCALED_EXTENT..=UNSCALED_EXTENT).contains(&extent) {
        return Ok(None);
    }
    // 2^-e with e = round(log2 extent), kept where both 2^-e and 2^e are normal
    // numbers, so that scaling there and back is exact.
    let e = (extent.log2().round() as i32).clamp(-1021, 1021);
    Ok(Some(2f64.powi(-e)))
}

/// The target for a mesh scaled by `s`: lengths scale, face counts and the grading's
/// angle (radians) and rate (length per length) do not.
fn scale_target(target: &Target, s: f64) -> Target {
    match target {
        Target::InputFaces | Target::Faces(_) => target.clone(),
        Target::EdgeLength(l) => Target::EdgeLength(l * s),
        Target::Graded { min, max, by } => Target::Graded {
            min: min * s,
            max: max * s,
            by: match by {
                crate::Grading::PerVertex(v) => {
                    crate::Grading::PerVertex(v.iter().map(|x| x * s).collect())
                }
                crate::Grading::Sampled(f) => crate::Grading::Sampled(crate::SizeSamples {
                    positions: f.positions.iter().map(|&p| p * s).collect(),
                    triangles: f.triangles.clone(),
                    values: f.values.iter().map(|x| x * s).collect(),
                }),
                other => other.clone(),
            },
        },
    }
}

fn remesh_as_given(mesh: &TriMesh, options: &RemeshOptions) -> Result<Remeshed, RemeshError> {
    let t0 = Instant::now();
    let mut secs = PhaseSeconds::default();
    if mesh.triangles.is_empty() {
        return Err(RemeshError::Empty);
    }
    sizing::validate(&options.target, mesh.positions.len())?;
    for (what, v) in [("corner angle", options.corner_angle_deg)]
        .into_iter()
        .chain(options.feature_angle_deg.map(|a| ("feature angle", a)))
    {
        if !(v.is_finite() && v > 0.0 && v < 180.0) {
            return Err(RemeshError::BadOption(format!(
                "{what} must be between 0 and 180 degrees, got {v}"
            )));
        }
    }
    // Unused vertices are not part of Φ.
    let mut used = vec![false; mesh.positions.len()];
    for t in &mesh.triangles {
        for &v in t {
            if v as usize >= used.len() {
                return Err(RemeshError::NonManifold(
                    cpmesh_mesh::MeshError::IndexOutOfRange {
                        face: 0,
                        vertex: i64::from(v),
                        n_vertices: used.len(),
                    },
                ));
            }
            used[v as usize] = true;
        }
    }
    let mut remap = vec![NONE; mesh.positions.len()];
    let mut phi = TriMesh::default();
    for (v, &u) in used.iter().enumerate() {
        if u {
            remap[v] = phi.positions.len() as u32;
            phi.positions.push(mesh.positions[v]);
        }
    }
    phi.triangles = mesh
        .triangles
        .iter()
        .map(|t| t.map(|v| remap[v as usize]))
        .collect();
    let input_topo = Topology::new(phi.positions.len(), &phi.triangles)?;
    let input = TopologySummary::of(&input_topo);
    let surface = MeshSurface::new(&phi.positions, &phi.triangles)?;
    let area: f64 = (0..phi.triangles.len()).map(|f| phi.face_area(f)).sum();
    let target = match &options.target {
        Target::Graded {
            min,
            max,
            by: crate::Grading::PerVertex(v),
        } => Target::Graded {
            min: *min,
            max: *max,
            by: crate::Grading::PerVertex(
                (0..mesh.positions.len())
                    .filter(|&i| used[i])
                    .map(|i| v[i])
                    .collect(),
            ),
        },
        t => t.clone(),
    };
    let mut field = SizeField::new(&target, &phi, area, input_topo.boundary_loops());
    let mut m = HalfEdgeMesh::new(phi.positions.clone(), phi.triangles.clone());
    let shortest_target = target_range(&target, &field).0;
    let curves = curves::build(
        &mut m,
        options.feature_angle_deg.map(f64::to_radians),
        options.corner_angle_deg.to_radians(),
        shortest_target,
    );
    let tips = crate::tips::mark(&mut m, shortest_target);
    let mut target = target;
    let mut faces_for_corners = None;
    if target == Target::InputFaces
        && let Some(l) = field.uniform()
        && let Some(n) = corner_face_count(&phi, area, l, &input_topo, &m.corner)
    {
        target = Target::Faces(n);
        field = SizeField::new(&target, &phi, area, input_topo.boundary_loops());
        faces_for_corners = Some(n);
    }
    let mut faces_for_coarse = None;
    if target == Target::InputFaces
        && let Some(l) = field.uniform()
        && let Some(n) = coarse_closed_face_count(&phi, area, l, &input_topo)
    {
        target = Target::Faces(n);
        field = SizeField::new(&target, &phi, area, input_topo.boundary_loops());
        faces_for_coarse = Some(n);
    }
    let (lo, hi) = target_range(&target, &field);
    let mut ctx = Context {
        surface: &surface,
        curves: &curves,
        field,
        split_budget: usize::MAX,
    };
    resample_sizes(&mut m, &ctx);
    let estimate = estimated_faces(&m, face_goal_of(&target, phi.triangles.len()));
    if estimate > options.max_faces as f64 {
        return Err(RemeshError::TooManyFaces {
            estimate,
            cap: options.max_faces,
        });
    }
    ctx.split_budget = (SPLIT_BUDGET_FACTOR * estimate) as usize + phi.triangles.len();
    secs.setup = t0.elapsed().as_secs_f64();

    let face_goal = face_goal_of(&target, phi.triangles.len());
    let lloyd = options.lloyd_iterations.unwrap_or(match input.genus {
        Some(0) => 0,
        _ => 10,
    });
    let plan = Passes {
        options,
        face_goal,
        lloyd,
    };
    let stages = coarse_to_fine_scales(&ctx.field, edge_for_faces(area, phi.triangles.len()));
    // The start of the coarse-to-fine fallback, kept only where it can run.
    let fallback = (!stages.is_empty()).then(|| (m.clone(), ctx.field.clone()));
    let mut m = plan.run(m, &mut ctx, &[], &mut secs);
    // Split straight to a target much finer than its edges, an input of long slivers can
    // end degenerate: then coarse to fine, and the better of the two.
    if let Some((start, field_at_start)) = fallback
        && worst_angle(&m) < DEGENERATE_ANGLE_DEG.to_radians()
    {
        let direct_field = std::mem::replace(&mut ctx.field, field_at_start);
        let staged = plan.run(start, &mut ctx, &stages, &mut secs);
        if worst_angle(&staged) > worst_angle(&m) {
            m = staged;
        } else {
            ctx.field = direct_field;
        }
    }

    let t = Instant::now();
    let m = m.compact();
    let out = TriMesh::new(m.pos.clone(), m.tri.clone());
    let topo = Topology::new(out.positions.len(), &out.triangles)?;
    let output = TopologySummary::of(&topo);
    if output.euler_characteristic != input.euler_characteristic
        || output.boundary_loops != input.boundary_loops
        || output.components != input.components
    {
        return Err(RemeshError::TopologyChanged {
            input_chi: input.euler_characteristic,
            input_loops: input.boundary_loops,
            input_components: input.components,
            output_chi: output.euler_characteristic,
            output_loops: output.boundary_loops,
            output_components: output.components,
            target: lo,
        });
    }
    let quality = MeshQuality {
        folded_faces: folded_faces(&out, &surface),
        ..mesh_quality(&out, &topo)
    };
    secs.finish = t.elapsed().as_secs_f64();
    secs.total = t0.elapsed().as_secs_f64();
    let (lo, hi) = if let Some(l) = ctx.field.uniform() {
        (ctx.field.smallest_cap().map_or(l, |c| c.min(l)), l)
    } else {
        (lo, hi)
    };
    Ok(Remeshed {
        mesh: out,
        report: RemeshReport {
            input,
            output,
            target_edge_length: [lo, hi],
            target_circle_diameter: [lo / 3f64.sqrt(), hi / 3f64.sqrt()],
            quality,
            curves: curves.polylines.len(),
            corners: curves.corners.len(),
            tips,
            faces_for_corners,
            faces_for_coarse,
            iterations: options.iterations,
            lloyd_iterations: lloyd,
            seconds: secs,
            annulus: None,
        },
    })
}

/// The longest edge the default target allows when ∂Φ has corners, as a fraction of Φ's
/// bounding-box diagonal. The CP solver pins the corners the remesh keeps a vertex on
/// (`corners = "auto"`), and four pinned corners fix a conformal modulus that the
/// exact mesh matches by leaving Φ a little, less the finer the mesh (a CAD patch at
/// this bound, 1 577 faces: 0.43 % of the diagonal off Φ; at 3 200 faces 0.20 %).
/// Sliding past corners (`corners = "slide"`) a boundary edge cuts each by about 0.6
/// of an edge length (square CAD patches of 230 faces: corners cut by 4.6 model units at
/// edges of 7.5, 4.1–4.3 % of the diagonal; at this bound 1.6–2.1 %). A face count or
/// edge length asked for is kept as it is.
pub const CORNER_EDGE_FRACTION: f64 = 0.025;

/// A boundary loop shorter than this many default edges has too few vertices to slide
/// far past its corners (a scan's tiny holes, which keep three vertices).
const SLIDING_LOOP_EDGES: f64 = 8.0;

/// With the default target (edge length `edge` from the input's face count): the face
/// count that keeps edges within [`CORNER_EDGE_FRACTION`] of the diagonal, when the
/// boundary loop the CP solver keeps on ∂Φ (the longest) has a corner, is at least
/// [`SLIDING_LOOP_EDGES`] edges long, and the input's own face count is coarser.
fn corner_face_count(
    phi: &TriMesh,
    area: f64,
    edge: f64,
    topo: &Topology,
    corner: &[bool],
) -> Option<usize> {
    let longest = &topo.boundary_loops()[topo.outer_boundary_loop(&phi.positions)?];
    if loop_length(&phi.positions, longest) < SLIDING_LOOP_EDGES * edge
        || !longest.iter().any(|&v| corner[v as usize])
    {
        return None;
    }
    faces_for_edge_cap(phi, area, edge, CORNER_EDGE_FRACTION, usize::MAX)
}

/// The face count whose edges are `fraction` of Φ's diagonal, at most `max_factor`
/// times that of the default edge length `edge`; `None` when `edge` is already shorter.
fn faces_for_edge_cap(
    phi: &TriMesh,
    area: f64,
    edge: f64,
    fraction: f64,
    max_factor: usize,
) -> Option<usize> {
    let (lo, hi) = phi.bounding_box()?;
    let cap = fraction * (hi - lo).length();
    let faces = sizing::faces_for_edge(area, cap)
        .min(max_factor.saturating_mul(sizing::faces_for_edge(area, edge)));
    (cap < edge).then_some(faces)
}

/// The longest edge the default target allows on a closed Φ, as a fraction of its
/// bounding-box diagonal. A closed surface has no boundary to hold the CP mesh, and how
/// closely an exact CP mesh can follow Φ is set by its edge length: CGAL's cactus (a
/// closed scan with arms) remeshed at its own 1 236 faces (edges 3.3 % of the diagonal)
/// has no exact CP mesh within 0.4 % of the diagonal from Φ (it ended 0.79 % off), at
/// 1 750 faces (2.9 %) it has one, in 23 iterations. The same cap made the closed
/// coarse meshes of the test sets follow Φ closer (an ellipsoid's Φ→out 2.31 → 1.10 %,
/// tori 3.5–4.9 → 0.7–1.9 % off Φ). Not for meshes with boundary loops: a blob whose
/// two tiny holes keep three vertices each became inexact at twice its faces.
pub const COARSE_CLOSED_EDGE_FRACTION: f64 = 0.025;

/// At most this many times the input's faces from [`COARSE_CLOSED_EDGE_FRACTION`]: a
/// torus of slivers only (CGAL's pipe, 320 faces) remeshed at 20 times its faces
/// degenerates (vertices relaxed onto the same tips), at 2, 4 and 8 times it is exact.
/// CAD parts of a few hundred faces need more than twice theirs: an exact CP mesh on Φ
/// cuts each crease corner by a fraction of an edge, and at twice their faces CGAL's
/// dragknob and part (318 and 346 faces) kept input vertices 3.1 and 4.5 % of the
/// diagonal from the output, at four times 2.0 and 2.6 %.
pub const COARSE_CLOSED_MAX_FACTOR: usize = 4;

/// With the default target (edge length `edge` from the input's face count): the face
/// count that keeps edges within [`COARSE_CLOSED_EDGE_FRACTION`] of the diagonal, up to
/// [`COARSE_CLOSED_MAX_FACTOR`] times the input's, when Φ is closed and coarser.
fn coarse_closed_face_count(phi: &TriMesh, area: f64, edge: f64, topo: &Topology) -> Option<usize> {
    if !topo.boundary_loops().is_empty() {
        return None;
    }
    faces_for_edge_cap(
        phi,
        area,
        edge,
        COARSE_CLOSED_EDGE_FRACTION,
        COARSE_CLOSED_MAX_FACTOR,
    )
}

/// The smallest and largest target edge length asked for.
fn target_range(target: &Target, field: &SizeField) -> (f64, f64) {
    match target {
        Target::Graded { min, max, .. } => (*min, *max),
        _ => {
            let l = field.uniform().unwrap_or(0.0);
            (l, l)
        }
    }
}

#[derive(Default)]
struct Scratch {
    a: Vec<u32>,
    b: Vec<u32>,
    ring: Vec<u32>,
}

fn resample_sizes(m: &mut HalfEdgeMesh, ctx: &Context<'_>) {
    let sizes: Vec<f64> = m
        .pos
        .par_iter()
        .map(|&p| ctx.field.at(p, ctx.surface))
        .collect();
    m.size = sizes;
}

fn edge_target(m: &HalfEdgeMesh, a: u32, b: u32) -> f64 {
    0.5 * (m.size[a as usize] + m.size[b as usize])
}

fn edge_len2(m: &HalfEdgeMesh, h: u32) -> f64 {
    (m.pos[m.from(h) as usize] - m.pos[m.to(h) as usize]).length_squared()
}

/// The places of the live vertices in a hash grid, to find a vertex near a point.
/// Cells are [`NEAR_VERTEX`] of the smallest target edge; a query looks up to 4 cells out.
struct Occupancy {
    cell: f64,
    cells: std::collections::HashMap<[i64; 3], Vec<DVec3>>,
}

impl Occupancy {
    fn new(m: &HalfEdgeMesh, smallest_target: f64) -> Self {
        let mut o = Occupancy {
            cell: (NEAR_VERTEX * smallest_target).max(f64::MIN_POSITIVE),
            cells: Default::default(),
        };
        for v in (0..m.pos.len()).filter(|&v| !m.vert_dead[v]) {
            o.insert(m.pos[v]);
        }
        o
    }
    fn key(&self, p: DVec3) -> [i64; 3] {
        (p / self.cell).floor().to_array().map(|c| c as i64)
    }
    fn insert(&mut self, p: DVec3) {
        let k = self.key(p);
        self.cells.entry(k).or_default().push(p);
    }
    /// Whether a vertex lies within `radius` of `p`.
    fn near(&self, p: DVec3, radius: f64) -> bool {
        let [x, y, z] = self.key(p);
        let reach = ((radius / self.cell).ceil() as i64).clamp(1, 4);
        let r2 = radius * radius;
        (-reach..=reach).any(|i| {
            (-reach..=reach).any(|j| {
                (-reach..=reach).any(|k| {
                    self.cells
                        .get(&[x + i, y + j, z + k])
                        .is_some_and(|ps| ps.iter().any(|q| (*q - p).length_squared() < r2))
                })
            })
        })
    }
}

/// A split point nearer than this fraction of its edge's target to a vertex is refused.
/// Measured on the pipe (a torus of slivers): at 0.005, asked for 3000 faces no face
/// below 15° (359 before) and at 8000 no broken fan (the remesher panicked there); at
/// 0.02 also clean at 5000, but the default remesh of the pipe then changed enough for
/// its solve to leave Φ by 31 % of the diagonal instead of 7 %.
const NEAR_VERTEX: f64 = 0.005;

/// Splits every edge longer than 4/3 of its target, sweeping until none is left.
/// The remesher's passes after the setup, from `m` (the input) to the result, with the
/// coarse-to-fine stages `stages` first (see [`coarse_to_fine_scales`]; none: straight to
/// the target).
struct Passes<'o> {
    options: &'o RemeshOptions,
    /// The face count a uniform target was derived from, met by rescaling it.
    face_goal: Option<usize>,
    lloyd: usize,
}

impl Passes<'_> {
    fn run(
        &self,
        mut m: HalfEdgeMesh,
        ctx: &mut Context<'_>,
        stages: &[f64],
        secs: &mut PhaseSeconds,
    ) -> HalfEdgeMesh {
        let (options, face_goal, lloyd) = (self.options, self.face_goal, self.lloyd);
        let mut scratch = Scratch::default();
        for &scale in stages {
            ctx.field.scale(scale);
            resample_sizes(&mut m, ctx);
            for _ in 0..PRE_STAGE_ITERATIONS {
                botsch_kobbelt_iteration(&mut m, ctx, &mut scratch, secs);
            }
            ctx.field.scale(1.0 / scale);
            resample_sizes(&mut m, ctx);
        }
        for it in 0..options.iterations {
            botsch_kobbelt_iteration(&mut m, ctx, &mut scratch, secs);
            // A uniform target from a face count: the passes leave the count within some
            // 10 % of the estimate; rescale the length twice to meet it.
            if let (Some(goal), true) = (face_goal, it == 2 || it == 5)
                && ctx.field.is_uniform()
            {
                let nf = m.live_triangles().count() as f64;
                ctx.field.scale((nf / goal as f64).sqrt());
                resample_sizes(&mut m, ctx);
            }
        }
        let t = Instant::now();
        for _ in 0..lloyd {
            relax_to(&mut m, ctx, Centroid::Voronoi);
            flip_delaunay(&mut m, &mut scratch);
        }
        secs.relax += t.elapsed().as_secs_f64();

        let t = Instant::now();
        improve_to_the_bar(&mut m, ctx, &mut scratch, options.quality_rounds);
        secs.improve += t.elapsed().as_secs_f64();
        m
    }
}

/// The angle improvement up to the solver's bounds, then the clean-up of what its last
/// round may leave (ears, valence-3 vertices, tips that lost an edge).
fn improve_to_the_bar(
    m: &mut HalfEdgeMesh,
    ctx: &Context<'_>,
    scratch: &mut Scratch,
    quality_rounds: usize,
) {
    improve_rounds(m, ctx, scratch, quality_rounds);
    // Faces still below the solver's bounds (none below 15°, 99 % at least 30°) are
    // pinned by crease curves: corners closer than an edge length to each other, or a
    // crease vertex whose curve leaves no room (a scan's folds and crumples that passed
    // the crease filters). A crease is kept for the looks of the result, the bounds are
    // what the solver needs: release the creases at those faces (the vertices then stay
    // on Φ, not on the curve) and treat them again, a few times outwards.
    for _ in 0..3 {
        let floor = if worst_angle(m) < MIN_ANGLE.to_radians() {
            MIN_ANGLE
        } else if share_below(m, 30.0) > 0.01 {
            30.0
        } else {
            break;
        };
        if !release_creases_at(m, floor) {
            break;
        }
        improve_rounds(m, ctx, scratch, quality_rounds);
    }
    // The last round may have left an ear (its flips are at the start of each round)
    // or a valence-3 vertex (its collapses).
    for _ in 0..2 {
        let ears = flip_ears(m, scratch);
        let threes = remove_valence_three(m, ctx, scratch);
        if ears + threes == 0 {
            break;
        }
        *m = m.compact();
        improve_rounds(m, ctx, scratch, 2);
    }
    flip_ears(m, scratch);
    // The improvement's collapses may have taken an edge from a tip again.
    for v in 0..m.pos.len() as u32 {
        if !m.vert_dead[v as usize] && is_tip(m, v) && m.valence(v) == 3 {
            raise_tip_valence(m, ctx, v, scratch);
        }
    }
}

/// Iterations of each coarser stage before the target's own (see
/// [`coarse_to_fine_scales`]).
const PRE_STAGE_ITERATIONS: usize = 3;

/// The scales (> 1, coarsest first) of the uniform target at which the coarse-to-fine
/// fallback (for a degenerate direct result) runs a few iterations before the target
/// itself, when that asks for edges much shorter than an isotropic mesh of the input's
/// face count has (`input_edge`). Split straight
/// to such a target, an input of long slivers (CAD exports: a flat end cap fanned from
/// its rim, a barrel of axial strips) has each long edge cut into many points in a
/// row, and collapses and flips cannot untangle the rows: CGAL's spool refined to 2 588
/// faces kept 302 faces below 15°, 261 of zero area; at the input's 1 294 faces none.
/// Each stage halves the edge length from the input's down to the target; an empty
/// list for a graded field or a target within 1.1× of the input's edge.
fn coarse_to_fine_scales(field: &SizeField, input_edge: f64) -> Vec<f64> {
    let Some(l) = field.uniform() else {
        return Vec::new();
    };
    let mut scales = Vec::new();
    let mut s = input_edge / l;
    while s > 1.1 {
        scales.push(s);
        s *= 0.5;
    }
    scales
}

/// One iteration of Botsch and Kobbelt's isotropic remeshing: split long edges,
/// collapse short ones, flip towards valence 6, relax tangentially onto Φ.
fn botsch_kobbelt_iteration(
    m: &mut HalfEdgeMesh,
    ctx: &Context<'_>,
    scratch: &mut Scratch,
    secs: &mut PhaseSeconds,
) {
    let t = Instant::now();
    split_long(m, ctx);
    secs.split += t.elapsed().as_secs_f64();
    let t = Instant::now();
    collapse_short(m, ctx, scratch);
    *m = m.compact();
    secs.collapse += t.elapsed().as_secs_f64();
    let t = Instant::now();
    flip_valence(m, scratch);
    secs.flip += t.elapsed().as_secs_f64();
    let t = Instant::now();
    relax(m, ctx);
    secs.relax += t.elapsed().as_secs_f64();
}

fn split_long(m: &mut HalfEdgeMesh, ctx: &Context<'_>) {
    let smallest = (0..m.pos.len())
        .filter(|&v| !m.vert_dead[v] && m.size[v] > 0.0)
        .map(|v| m.size[v])
        .fold(f64::INFINITY, f64::min);
    let mut occupied = Occupancy::new(m, if smallest.is_finite() { smallest } else { 1.0 });
    for _sweep in 0..8 {
        let mut any = false;
        let n = m.n_halfedges();
        for h in 0..n {
            if m.face_dead[(h / 3) as usize] {
                continue;
            }
            let o = m.opp[h as usize];
            if o != NONE && o < h {
                continue;
            }
            let (a, b) = (m.from(h), m.to(h));
            let l = edge_target(m, a, b) * 4.0 / 3.0;
            if edge_len2(m, h) <= l * l {
                continue;
            }
            let mid = 0.5 * (m.pos[a as usize] + m.pos[b as usize]);
            let curve = m.curve[h as usize];
            let p = ctx.project(curve, mid);
            // A midpoint far off Φ means the edge spans a gap or a fold of Φ: splitting
            // it would put the new vertex on another sheet.
            if (p - mid).length_squared() > 0.1 * edge_len2(m, h) || split_folds(m, ctx, h, p) {
                continue;
            }
            // The long edge of a cap: the new vertex would sit next to the apex, with a
            // tiny edge to it. Flip the edge instead where that is allowed.
            let near_apex =
                |x: u32| (m.pos[x as usize] - p).length_squared() < 0.04 * edge_len2(m, h);
            let o = m.opp[h as usize];
            if near_apex(m.to(next(h))) || (o != NONE && near_apex(m.to(next(o)))) {
                if o != NONE {
                    let mut scratch = Vec::new();
                    if m.flip_ok_now(h, &mut scratch) && flip_geometry_ok(m, h).is_some() {
                        m.flip(h);
                        any = true;
                    }
                }
                continue;
            }
            // Φ's closest point to the midpoint can be a vertex of Φ where the mesh has
            // a vertex already (a thin tube of slivers: the midpoint of a long edge lies
            // nearest to the tip of another sliver, anywhere along the tube), and the
            // split would make two vertices coincide: the pipe asked for 3000 faces
            // ended with 359 faces below 15°, at 8000 its fans broke and compaction
            // failed. Such a split is skipped.
            if occupied.near(p, NEAR_VERTEX * edge_target(m, a, b)) {
                continue;
            }
            // Faces dead or alive: an upper bound, and what memory holds.
            if m.tri.len() >= ctx.split_budget {
                return;
            }
            occupied.insert(p);
            let size = ctx.field.at(p, ctx.surface);
            let v = m.split(h, p, size);
            m.vcurve[v as usize] = curve;
            any = true;
        }
        if !any {
            break;
        }
    }
}

/// Whether splitting the edge of `h` at `p` would fold a face over or reach across a
/// thin part of Φ ([`split_turns_over`], [`lands_on_another_sheet`]): every split of the
/// remesher asks.
fn split_folds(m: &HalfEdgeMesh, ctx: &Context<'_>, h: u32, p: DVec3) -> bool {
    split_turns_over(m, h, p) || lands_on_another_sheet(m, ctx, h, p)
}

/// Whether splitting the edge of `h` at `p` (its midpoint moved onto Φ) would turn one
/// of the new faces over against the face it comes from. The move is up to a third of
/// the edge; beside a sliver (a fan of a flat end cap, a barrel's axial strips) that
/// takes `p` past the sliver's apex, and the new face then lies folded over its
/// neighbour. Later passes only undo moves that turn faces further, so the fold stays:
/// CGAL's spool refined to 2 588 faces kept four such faces (one at 6°), and the CP
/// solver's round on Φ could not start from them.
fn split_turns_over(m: &HalfEdgeMesh, h: u32, p: DVec3) -> bool {
    let (a, b) = (m.pos[m.from(h) as usize], m.pos[m.to(h) as usize]);
    let o = m.opp[h as usize];
    let apex = |g: u32| m.pos[m.to(next(g)) as usize];
    // h's face (a, b, c) becomes (a, p, c) and (p, b, c); o's (b, a, d) becomes
    // (b, p, d) and (p, a, d).
    let sides = [Some((a, b, apex(h))), (o != NONE).then(|| (b, a, apex(o)))];
    sides.iter().flatten().any(|&(x, y, c)| {
        let before = (y - x).cross(c - x);
        [(x, p, c), (p, y, c)]
            .iter()
            .any(|&(u, v, w)| (v - u).cross(w - u).dot(before) <= 0.0)
    })
}

/// Whether `p`, the midpoint of the edge of `h` moved onto Φ, lies on another sheet of Φ
/// than the edge: Φ's normal there is turned by more than 120° from the normals of both
/// faces at the edge (one of them, at a crease). Near a thin part (a scan's ear, a CAD
/// part's fin) the move lands on the far side within the third of an edge the distance
/// test allows, and the faces split from it then stand across the part (remeshing CGAL's
/// dino and a bust at their own face counts, the first splits made 1 and 8 such faces).
fn lands_on_another_sheet(m: &HalfEdgeMesh, ctx: &Context<'_>, h: u32, p: DVec3) -> bool {
    let n = ctx.surface.project(p).normal.normalize_or_zero();
    let opposes = |g: u32| m.face_normal((g / 3) as usize).normalize_or_zero().dot(n) < FOLDED_COS;
    let o = m.opp[h as usize];
    opposes(h) && (o == NONE || opposes(o))
}

/// Which end of the edge of `h` may disappear (the first returned is removed, the second
/// kept with its position): a corner never, a curve vertex only along its own curve.
fn removable(m: &HalfEdgeMesh, h: u32, r: u32) -> bool {
    if m.corner[r as usize] {
        return false;
    }
    let c = m.vcurve[r as usize];
    if c == NONE {
        return !m.is_boundary_vertex(r);
    }
    m.curve[h as usize] == c
}

/// Whether moving vertex `v` (with its neighbours unchanged, faces `skip` dropped) to
/// `p` keeps its faces from turning over or degenerating and its edges at most `max_len`.
fn move_ok(
    m: &HalfEdgeMesh,
    v: u32,
    also: u32,
    p: DVec3,
    skip: [u32; 2],
    max_len: f64,
    ring: &mut Vec<u32>,
    min_angle_floor: f64,
) -> bool {
    m.outgoing(v, ring);
    for &h in ring.iter() {
        let f = h / 3;
        if skip.contains(&f) {
            continue;
        }
        let w = m.to(h);
        // An edge may not get longer than max_len, unless it is about as long already
        // (removing a tiny edge must always be possible).
        let pw = m.pos[w as usize];
        let allowed = max_len.max(1.05 * (pw - m.pos[v as usize]).length());
        if w != also && (pw - p).length_squared() > allowed * allowed {
            return false;
        }
        let t = m.tri[f as usize];
        let q = t.map(|x| {
            if x == v || x == also {
                p
            } else {
                m.pos[x as usize]
            }
        });
        let old = m.face_normal(f as usize);
        let new = (q[1] - q[0]).cross(q[2] - q[0]);
        let turned =
            old.length_squared() > 0.0 && new.dot(old) <= 0.2 * new.length() * old.length();
        if turned || new.length_squared() == 0.0 {
            return false;
        }
        if min_angle_floor > 0.0 && min_angle(q[0], q[1], q[2]) < min_angle_floor {
            return false;
        }
    }
    true
}

/// Tries to collapse the edge of `h`, keeping the better end (or the midpoint for two
/// free vertices). `max_factor` bounds the new edges relative to their target.
fn try_collapse(
    m: &mut HalfEdgeMesh,
    ctx: &Context<'_>,
    h: u32,
    max_factor: f64,
    min_angle_floor: f64,
    s: &mut Scratch,
) -> bool {
    let o = m.opp[h as usize];
    let (a, b) = (m.from(h), m.to(h));
    let rem_a = removable(m, h, a);
    let rem_b = removable(m, if o != NONE { o } else { h }, b)
        && (o != NONE || m.curve[h as usize] == m.vcurve[b as usize]);
    if !rem_a && !rem_b {
        return false;
    }
    let mut pair = (Vec::new(), Vec::new());
    std::mem::swap(&mut pair.0, &mut s.a);
    std::mem::swap(&mut pair.1, &mut s.b);
    let ok = m.collapse_ok(h, &mut pair);
    std::mem::swap(&mut pair.0, &mut s.a);
    std::mem::swap(&mut pair.1, &mut s.b);
    if !ok {
        return false;
    }
    let free = |v: u32| m.is_free_vertex(v);
    let max_len = max_factor * edge_target(m, a, b);
    let skip = [h / 3, if o != NONE { o / 3 } else { NONE }];
    // Candidates: (position, attributes taken from).
    let mut cands: Vec<(DVec3, u32)> = Vec::with_capacity(3);
    // Two free ends: the one with the larger valence stays (the removed vertex's fan
    // is spread over it); relaxation then centres it. No midpoint: its projection onto
    // Φ would cost a closest-point query per attempt, most attempts fail.
    if rem_a && rem_b && free(a) && free(b) && m.valence(a) > m.valence(b) {
        cands.push((m.pos[a as usize], a));
    }
    if rem_a {
        cands.push((m.pos[b as usize], b));
    }
    if rem_b {
        cands.push((m.pos[a as usize], a));
    }
    for (p, keep) in cands {
        if m.collapse_keeps_creases(h, keep == a)
            && move_ok(m, a, b, p, skip, max_len, &mut s.ring, min_angle_floor)
            && move_ok(m, b, a, p, skip, max_len, &mut s.ring, min_angle_floor)
        {
            let (vc, cor) = (m.vcurve[keep as usize], m.corner[keep as usize]);
            m.collapse(h, &mut s.ring);
            m.pos[b as usize] = p;
            m.vcurve[b as usize] = vc;
            m.corner[b as usize] = cor;
            m.size[b as usize] = ctx.field.at(p, ctx.surface);
            return true;
        }
    }
    false
}

/// Collapses edges shorter than 4/5 of their target where no new edge gets longer than 4/3.
fn collapse_short(m: &mut HalfEdgeMesh, ctx: &Context<'_>, s: &mut Scratch) {
    for _sweep in 0..4 {
        let mut collapsed = 0usize;
        for h in 0..m.n_halfedges() {
            if m.face_dead[(h / 3) as usize] {
                continue;
            }
            let o = m.opp[h as usize];
            if o != NONE && o < h {
                continue;
            }
            let (a, b) = (m.from(h), m.to(h));
            let l = edge_target(m, a, b) * 0.8;
            if edge_len2(m, h) >= l * l {
                continue;
            }
            if try_collapse(m, ctx, h, 4.0 / 3.0, 0.0, s) {
                collapsed += 1;
            }
        }
        // Later sweeps mostly retry the refused ones; stop once little is left to gain.
        if collapsed * 200 < m.tri.len() {
            break;
        }
    }
}

fn valence_target(m: &HalfEdgeMesh, v: u32) -> i64 {
    if m.is_boundary_vertex(v) { 4 } else { 6 }
}

/// Whether the flip of `h` keeps both new faces facing the way the old ones did and does
/// not cross a sharp bend.
fn flip_geometry_ok(m: &HalfEdgeMesh, h: u32) -> Option<(f64, f64)> {
    let o = m.opp[h as usize];
    let (a, b) = (m.from(h), m.to(h));
    let c = m.to(next(h));
    let d = m.to(next(o));
    let [pa, pb, pc, pd] = [a, b, c, d].map(|v| m.pos[v as usize]);
    let n0 = (pb - pa).cross(pc - pa);
    let n1 = (pa - pb).cross(pd - pb);
    let before = min_angle(pa, pb, pc).min(min_angle(pb, pa, pd));
    // The bend test needs two faces with a direction; a sliver's normal is noise.
    let sliver = before < 5f64.to_radians();
    if !sliver && n0.normalize_or_zero().dot(n1.normalize_or_zero()) < 0.5 {
        return None;
    }
    let nsum = n0.normalize_or_zero() + n1.normalize_or_zero();
    let m0 = (pa - pc).cross(pd - pc);
    let m1 = (pb - pd).cross(pc - pd);
    if m0.dot(nsum) <= 0.0 || m1.dot(nsum) <= 0.0 {
        return None;
    }
    let after = min_angle(pc, pa, pd).min(min_angle(pd, pb, pc));
    Some((before, after))
}

/// Flips the interior edge of every ear: a face with all three vertices on the
/// boundary, two of its edges boundary edges (a corner vertex with a single face). Where
/// ∂Φ has a corner, the CP solver lets boundary vertices slide past it; an ear there
/// cannot follow (its corner vertex slides out along one side, the next vertex of the
/// other side slides in, and the face's three vertices end on one straight side):
/// its no-flip bound then cuts every step of the whole mesh (on AcrossRiver, 2 ears at
/// the corners of the rectangular terrain cut the first steps to 1.6e-2, 9e-3, 1e-3,
/// 1.7e-4, … of their length). After the flip the corner vertex has two faces and each
/// has an interior vertex.
fn flip_ears(m: &mut HalfEdgeMesh, s: &mut Scratch) -> usize {
    let mut flipped = 0;
    for f in 0..m.tri.len() {
        if m.face_dead[f] {
            continue;
        }
        let hs = [3 * f as u32, 3 * f as u32 + 1, 3 * f as u32 + 2];
        let interior: Vec<u32> = hs
            .into_iter()
            .filter(|&h| m.opp[h as usize] != NONE)
            .collect();
        let &[h] = interior.as_slice() else {
            continue;
        };
        let d = m.to(next(m.opp[h as usize]));
        if m.is_boundary_vertex(d) || !m.flip_ok_now(h, &mut s.a) {
            continue;
        }
        if flip_geometry_ok(m, h).is_some() {
            m.flip(h);
            flipped += 1;
        }
    }
    flipped
}

/// Flips `h` and keeps the valence table current.
fn flip_counted(m: &mut HalfEdgeMesh, h: u32, val: &mut [u32]) {
    let o = m.opp[h as usize];
    let (a, b) = (m.from(h), m.to(h));
    let (c, d) = (m.to(next(h)), m.to(next(o)));
    m.flip(h);
    val[a as usize] -= 1;
    val[b as usize] -= 1;
    val[c as usize] += 1;
    val[d as usize] += 1;
}

/// Flips edges that bring the four vertices' valences closer to 6 (4 on the boundary).
fn flip_valence(m: &mut HalfEdgeMesh, s: &mut Scratch) {
    let mut val = m.valences();
    for _sweep in 0..3 {
        let mut any = false;
        for h in 0..m.n_halfedges() {
            if m.face_dead[(h / 3) as usize] {
                continue;
            }
            let o = m.opp[h as usize];
            if o == NONE || o < h {
                continue;
            }
            let (a, b) = (m.from(h), m.to(h));
            let c = m.to(next(h));
            let d = m.to(next(o));
            let dev = |v: u32, delta: i64| {
                let x = i64::from(val[v as usize]) + delta - valence_target(m, v);
                x * x
            };
            let before = dev(a, 0) + dev(b, 0) + dev(c, 0) + dev(d, 0);
            let after = dev(a, -1) + dev(b, -1) + dev(c, 1) + dev(d, 1);
            if after >= before || !m.flip_ok(h, &val, &mut s.a) {
                continue;
            }
            match flip_geometry_ok(m, h) {
                // Never make the pair's smallest angle tiny for a valence gain.
                Some((bef, aft)) if aft >= bef.min(20f64.to_radians()) => {
                    flip_counted(m, h, &mut val);
                    any = true;
                }
                _ => {}
            }
        }
        if !any {
            break;
        }
    }
}

/// Where a free vertex moves in one relaxation step.
#[derive(Clone, Copy, PartialEq)]
enum Centroid {
    /// The area-weighted centroid of its one-ring faces (Botsch–Kobbelt's tangential
    /// smoothing): robust on any mesh, but not the centroid of a Voronoi cell.
    OneRing,
    /// The centroid of its Voronoi cell restricted to the mesh (in each face, the part
    /// nearer to it than to the face's other corners: the quad to the edge midpoints and
    /// the circumcentre; the barycentric third in an obtuse face, where the circumcentre
    /// lies outside), weighted by the density 1/L². With Delaunay flips between steps
    /// this is Lloyd's iteration towards a restricted centroidal Voronoi tessellation.
    Voronoi,
}

/// The part of face (p, a, b) nearer to p, as (area, centroid): see [`Centroid::Voronoi`].
fn voronoi_part(p: DVec3, a: DVec3, b: DVec3) -> (f64, DVec3) {
    let (u, w) = (a - p, b - p);
    let n = u.cross(w);
    let n2 = n.length_squared();
    let (ma, mb) = (0.5 * (p + a), 0.5 * (p + b));
    let obtuse = u.dot(w) < 0.0 || (p - a).dot(b - a) < 0.0 || (p - b).dot(a - b) < 0.0;
    let corner = if obtuse || n2 == 0.0 {
        (p + a + b) / 3.0
    } else {
        p + (u.length_squared() * w.cross(n) + w.length_squared() * n.cross(u)) / (2.0 * n2)
    };
    let tri =
        |x: DVec3, y: DVec3, z: DVec3| (0.5 * (y - x).cross(z - x).length(), (x + y + z) / 3.0);
    let (a1, c1) = tri(p, ma, corner);
    let (a2, c2) = tri(p, corner, mb);
    let area = a1 + a2;
    if area <= 0.0 {
        return (0.0, p);
    }
    (area, (a1 * c1 + a2 * c2) / area)
}

/// Flips every interior edge whose opposite angles sum to more than π (the Delaunay
/// condition, the dual of a Voronoi diagram), where the flip is allowed and keeps the
/// faces' orientation, until none is left (a few sweeps).
fn flip_delaunay(m: &mut HalfEdgeMesh, s: &mut Scratch) {
    let mut val = m.valences();
    for _sweep in 0..4 {
        let mut any = false;
        for h in 0..m.n_halfedges() {
            if m.face_dead[(h / 3) as usize] {
                continue;
            }
            let o = m.opp[h as usize];
            if o == NONE || o < h || m.is_constrained(h) {
                continue;
            }
            let (a, b) = (m.from(h), m.to(h));
            let (c, d) = (m.to(next(h)), m.to(next(o)));
            let [pa, pb, pc, pd] = [a, b, c, d].map(|x| m.pos[x as usize]);
            let gamma = (pa - pc).angle_between(pb - pc);
            let delta = (pa - pd).angle_between(pb - pd);
            if gamma + delta <= std::f64::consts::PI + 1e-9 || !m.flip_ok(h, &val, &mut s.a) {
                continue;
            }
            // Keep interior valences ≥ 4, as the angle improvement does.
            let low = |v: u32| !m.is_boundary_vertex(v) && val[v as usize] <= 4;
            if low(a) || low(b) || flip_geometry_ok(m, h).is_none() {
                continue;
            }
            flip_counted(m, h, &mut val);
            any = true;
        }
        if !any {
            break;
        }
    }
}

/// One Jacobi step of tangential Lloyd relaxation, then projection onto Φ (curve
/// vertices along their curve; corners stay). Moves that would turn a face over are
/// undone vertex by vertex.
fn relax(m: &mut HalfEdgeMesh, ctx: &Context<'_>) {
    relax_to(m, ctx, Centroid::OneRing);
}

fn relax_to(m: &mut HalfEdgeMesh, ctx: &Context<'_>, centroid: Centroid) {
    let nv = m.pos.len();
    let mm = &*m;
    let proposals: Vec<DVec3> = (0..nv as u32)
        .into_par_iter()
        .map_init(Vec::new, |ring, v| {
            let p = mm.pos[v as usize];
            if mm.vert_dead[v as usize] || mm.corner[v as usize] {
                return p;
            }
            let curve = mm.vcurve[v as usize];
            mm.outgoing(v, ring);
            if curve != NONE || mm.is_boundary_vertex(v) {
                // The two neighbours along the curve, weighted so that a graded size
                // field puts the vertex where both edges match their targets.
                let mut nb = [NONE; 2];
                let mut k = 0;
                for &h in ring.iter() {
                    if mm.is_constrained(h) && k < 2 {
                        nb[k] = mm.to(h);
                        k += 1;
                    }
                    let ph = prev(h);
                    if mm.opp[ph as usize] == NONE && k < 2 {
                        nb[k] = mm.from(ph);
                        k += 1;
                    }
                }
                if k != 2 || curve == NONE {
                    return p;
                }
                let (u, w) = (nb[0] as usize, nb[1] as usize);
                let (su, sw) = (mm.size[u], mm.size[w]);
                let q = (mm.pos[u] * sw + mm.pos[w] * su) / (su + sw);
                return ctx.project(curve, q);
            }
            let mut num = DVec3::ZERO;
            let mut den = 0.0;
            let mut normal = DVec3::ZERO;
            for &h in ring.iter() {
                let t = mm.tri[(h / 3) as usize];
                let [a, b, c] = t.map(|x| mm.pos[x as usize]);
                let n = (b - a).cross(c - a);
                let area = 0.5 * n.length();
                let s = (mm.size[t[0] as usize] + mm.size[t[1] as usize] + mm.size[t[2] as usize])
                    / 3.0;
                match centroid {
                    Centroid::OneRing => {
                        let w = area / (s * s);
                        num += w * (a + b + c) / 3.0;
                        den += w;
                    }
                    Centroid::Voronoi => {
                        // Rotate the face so that its first corner is v.
                        let k = t.iter().position(|&x| x == v).unwrap_or(0);
                        let q = [0, 1, 2].map(|d| mm.pos[t[(k + d) % 3] as usize]);
                        let (part, c) = voronoi_part(q[0], q[1], q[2]);
                        let w = part / (s * s);
                        num += w * c;
                        den += w;
                    }
                }
                normal += n;
            }
            if den <= 0.0 {
                return p;
            }
            let q = num / den;
            let n = normal.normalize_or_zero();
            let d = q - p;
            let target = p + d - n * n.dot(d);
            let projected = ctx.project(NONE, target);
            // Far from the tangential target: Φ bends away (a spike or a thin part)
            // within the cell; stay.
            if (projected - target).length_squared()
                > 0.25 * d.length_squared().max(1e-300) + 1e-3 * mm.size[v as usize].powi(2)
            {
                return p;
            }
            projected
        })
        .collect();
    let old = std::mem::replace(&mut m.pos, proposals);
    // Undo moves around faces that turned over (or nearly), until none does.
    for _ in 0..8 {
        let mut bad = Vec::new();
        for f in m.live_triangles() {
            let t = m.tri[f];
            let (o0, o1, o2) = (old[t[0] as usize], old[t[1] as usize], old[t[2] as usize]);
            let before = (o1 - o0).cross(o2 - o0);
            let after = m.face_normal(f);
            let [n0, n1, n2] = t.map(|v| m.pos[v as usize]);
            let (ab, aa) = (min_angle(o0, o1, o2), min_angle(n0, n1, n2));
            // Turned over (a degenerate face may turn any way), or squeezed much flatter.
            let turned = before.length_squared() > 0.0
                && after.dot(before) <= 0.1 * after.length() * before.length();
            let squeezed = aa < 0.5 * ab && aa < 10f64.to_radians();
            if turned || squeezed || after.length_squared() == 0.0 {
                bad.extend_from_slice(&t);
            }
        }
        if bad.is_empty() {
            break;
        }
        for v in bad {
            m.pos[v as usize] = old[v as usize];
        }
    }
    resample_sizes(m, ctx);
}

/// Faces with a smallest angle below this (degrees) are treated by the angle improvement;
/// above it a mesh is left as it is (the solver's bound is 30° on 99 % of the faces and
/// 15° on all).
const NEEDLE_ANGLE: f64 = 25.0;

fn worst_angle(m: &HalfEdgeMesh) -> f64 {
    m.live_triangles()
        .map(|f| {
            let [a, b, c] = m.tri[f].map(|v| m.pos[v as usize]);
            min_angle(a, b, c)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Share of the live faces whose smallest angle is below `deg` degrees.
fn share_below(m: &HalfEdgeMesh, deg: f64) -> f64 {
    let (mut n, mut below) = (0usize, 0usize);
    for f in m.live_triangles() {
        let [a, b, c] = m.tri[f].map(|v| m.pos[v as usize]);
        n += 1;
        if min_angle(a, b, c) < deg.to_radians() {
            below += 1;
        }
    }
    below as f64 / n.max(1) as f64
}

/// The solver's bound on every face's smallest angle (degrees).
const MIN_ANGLE: f64 = 15.0;

/// Rounds of angle improvement, each after flipping away the ears (see [`flip_ears`]:
/// the flip of a flat ear leaves two thin faces at the interior vertex, which the round
/// then treats, typically collapsing the ear's boundary vertex along ∂Φ).
fn improve_rounds(m: &mut HalfEdgeMesh, ctx: &Context<'_>, s: &mut Scratch, rounds: usize) {
    for _ in 0..rounds {
        flip_ears(m, s);
        // Below 25° anywhere: treat those. Otherwise the bar is 30° on 99 % of the faces:
        // treat the faces below 30° while they are more than 0.5 % of them.
        let limit = if worst_angle(m) < NEEDLE_ANGLE.to_radians() {
            NEEDLE_ANGLE
        } else if share_below(m, 30.0) >= 0.005 {
            30.0
        } else {
            break;
        };
        let changed = improve_angles(m, ctx, s, limit);
        *m = m.compact();
        if !changed {
            break;
        }
    }
}

/// Frees the crease vertices and edges of every face whose smallest angle is below
/// `floor_deg` (boundary vertices keep their curve and corners), then every crease
/// vertex left without a crease edge. Returns whether anything was released.
fn release_creases_at(m: &mut HalfEdgeMesh, floor_deg: f64) -> bool {
    let floor = floor_deg.to_radians();
    let mut verts = Vec::new();
    for f in m.live_triangles() {
        let [a, b, c] = m.tri[f].map(|v| m.pos[v as usize]);
        if min_angle(a, b, c) < floor {
            verts.extend_from_slice(&m.tri[f]);
        }
    }
    let mut any = false;
    let mut ring = Vec::new();
    let mut touched = Vec::new();
    for &v in &verts {
        m.outgoing(v, &mut ring);
        for &h in &ring {
            let o = m.opp[h as usize];
            if o != NONE && m.curve[h as usize] != NONE {
                m.curve[h as usize] = NONE;
                m.curve[o as usize] = NONE;
                touched.push(m.to(h));
                any = true;
            }
        }
        touched.push(v);
    }
    for &v in &touched {
        let vu = v as usize;
        if m.is_boundary_vertex(v) || (m.vcurve[vu] == NONE && !m.corner[vu]) {
            continue;
        }
        m.outgoing(v, &mut ring);
        let kept = ring
            .iter()
            .filter(|&&h| m.curve[h as usize] != NONE)
            .count();
        if kept == 0 {
            m.vcurve[vu] = NONE;
            m.corner[vu] = false;
            any = true;
        }
    }
    any
}

/// One round of angle improvement: flips that raise the smallest angle, a relaxation
/// step, then needles (a short edge against a small angle) collapsed and caps (an angle
/// near 180°) split on their long edge. Returns whether anything changed.
fn improve_angles(
    m: &mut HalfEdgeMesh,
    ctx: &Context<'_>,
    s: &mut Scratch,
    limit_deg: f64,
) -> bool {
    let mut changed = false;
    let mut val = m.valences();
    for _sweep in 0..4 {
        let mut any = false;
        for h in 0..m.n_halfedges() {
            if m.face_dead[(h / 3) as usize] {
                continue;
            }
            let o = m.opp[h as usize];
            if o == NONE || o < h || !m.flip_ok(h, &val, &mut s.a) {
                continue;
            }
            if let Some((before, after)) = flip_geometry_ok(m, h)
                && after > before + 1e-3
            {
                // Keep interior valences ≥ 4 (a valence-3 vertex has a 120° fan at best).
                let (a, b) = (m.from(h), m.to(h));
                let low = |v: u32| !m.is_boundary_vertex(v) && val[v as usize] <= 4;
                if low(a) || low(b) {
                    continue;
                }
                flip_counted(m, h, &mut val);
                any = true;
            }
        }
        changed |= any;
        if !any {
            break;
        }
    }
    relax(m, ctx);
    let limit = limit_deg.to_radians();
    let nf = m.tri.len();
    for f in 0..nf {
        if m.face_dead[f] {
            continue;
        }
        let t = m.tri[f];
        let [pa, pb, pc] = t.map(|v| m.pos[v as usize]);
        let ang = angles(pa, pb, pc);
        let k_min = (0..3)
            .min_by(|&i, &j| ang[i].total_cmp(&ang[j]))
            .unwrap_or(0);
        if ang[k_min] >= limit {
            continue;
        }
        // The edge opposite the smallest angle is the shortest: collapse it (a needle).
        let h = (3 * f + (k_min + 1) % 3) as u32;
        if try_collapse(m, ctx, h, 1.6, ang[k_min].min(limit * 0.5), s) {
            changed = true;
            continue;
        }
        // A needle that cannot collapse (its face has a boundary edge, which the
        // collapse keeps out of): move a free end of its short edge to the centroid of
        // its neighbours instead (an interior vertex a hair's breadth from a boundary
        // vertex: cylinder_locally_refined at 17 000 faces, smallest angle 0.9°).
        if [m.from(h), m.to(h)]
            .into_iter()
            .any(|v| m.is_free_vertex(v) && push_cap_apex(m, ctx, v, s))
        {
            changed = true;
            continue;
        }
        // A tall needle on a short curve edge that must stay (a tiny hole's loop keeps
        // three edges): split its longer side at the midpoint when it is longer than its
        // target, so the apex's fan gets a vertex nearer the curve.
        if m.is_constrained(h) {
            let sides = [next(h), prev(h)];
            let long = if edge_len2(m, sides[0]) >= edge_len2(m, sides[1]) {
                sides[0]
            } else {
                sides[1]
            };
            let (a, b) = (m.from(long), m.to(long));
            if ctx.may_split(m)
                && !m.is_constrained(long)
                && edge_len2(m, long) > edge_target(m, a, b).powi(2)
            {
                let p = ctx.project(NONE, 0.5 * (m.pos[a as usize] + m.pos[b as usize]));
                if !split_folds(m, ctx, long, p) {
                    let size = ctx.field.at(p, ctx.surface);
                    m.split(long, p, size);
                    changed = true;
                    continue;
                }
            }
        }
        // A cap: split the edge opposite the largest angle at the apex's foot.
        let k_max = (0..3)
            .max_by(|&i, &j| ang[i].total_cmp(&ang[j]))
            .unwrap_or(0);
        let h = (3 * f + (k_max + 1) % 3) as u32;
        let (a, b) = (m.from(h), m.to(h));
        // Only a long edge: splitting a short one would only make smaller slivers.
        // Not on a curve: the apex would stay a hair's breadth from the new boundary
        // vertex.
        // The apex of a cap is near its long edge: the foot's move onto Φ can take it
        // past the apex (the folded faces a bust's remesh kept).
        let cap_foot = || {
            let (qa, qb) = (m.pos[a as usize], m.pos[b as usize]);
            let apex = m.pos[t[k_max] as usize];
            let u = ((apex - qa).dot(qb - qa) / (qb - qa).length_squared()).clamp(0.3, 0.7);
            ctx.project(m.curve[h as usize], qa + (qb - qa) * u)
        };
        let foot = (ang[k_max] > 120f64.to_radians()
            && ctx.may_split(m)
            && !m.is_constrained(h)
            && edge_len2(m, h) > edge_target(m, a, b).powi(2))
        .then(cap_foot)
        .filter(|&p| !split_folds(m, ctx, h, p));
        if let Some(p) = foot {
            let curve = m.curve[h as usize];
            let size = ctx.field.at(p, ctx.surface);
            let v = m.split(h, p, size);
            m.vcurve[v as usize] = curve;
            changed = true;
        } else if ang[k_max] > 120f64.to_radians()
            && m.is_constrained(h)
            && m.is_free_vertex(t[k_max])
            && push_cap_apex(m, ctx, t[k_max], s)
        {
            changed = true;
        }
    }
    changed
}

/// Removes interior vertices of valence 3 by collapsing one of their edges (the vertex
/// goes, its three neighbours keep their places and span one face). Flips and the angle
/// improvement keep valences at 4 or more, but a collapse next to a valence-4 vertex
/// takes one from it. Such a vertex is a poor start for the CP solver: its edges are
/// fixed by the three around it up to a move along the normal, and a solve that lets the
/// mesh leave Φ shoots it off the surface (a scanned bust: one valence-3 vertex ended
/// 1.2 % of the diagonal off Φ with its edges grown six-fold). A tip of Φ must stay: its
/// valence is raised instead ([`raise_tip_valence`]). Returns how many went or were
/// raised.
fn remove_valence_three(m: &mut HalfEdgeMesh, ctx: &Context<'_>, s: &mut Scratch) -> usize {
    let mut removed = 0;
    let mut out = Vec::new();
    for v in 0..m.pos.len() as u32 {
        if m.vert_dead[v as usize] || m.valence(v) != 3 {
            continue;
        }
        if is_tip(m, v) {
            removed += usize::from(raise_tip_valence(m, ctx, v, s));
            continue;
        }
        if !m.is_free_vertex(v) {
            continue;
        }
        m.outgoing(v, &mut out);
        // The new face's edges are the old outer ones: no length bound is needed.
        if out
            .iter()
            .any(|&h| try_collapse(m, ctx, h, f64::INFINITY, 0.0, s))
        {
            removed += 1;
        }
    }
    removed
}

/// A tip of Φ (see the `tips` module): a corner off every curve and boundary.
fn is_tip(m: &HalfEdgeMesh, v: u32) -> bool {
    m.corner[v as usize] && m.vcurve[v as usize] == NONE && !m.is_boundary_vertex(v)
}

/// A tip must stay, so its valence 3 is raised instead: the outer edge of its fan whose
/// flip leaves the largest smallest angle (at least 15°) is flipped to end at the tip,
/// or else one of them is split. Returns whether it was raised (a tip may stay at
/// valence 3 where neither keeps the angles).
fn raise_tip_valence(m: &mut HalfEdgeMesh, ctx: &Context<'_>, v: u32, s: &mut Scratch) -> bool {
    let mut out = Vec::new();
    m.outgoing(v, &mut out);
    let mut best: Option<(f64, u32)> = None;
    for &h in &out {
        // h: v → a in (v, a, b); its outer edge a → b has the twin (b, a, d).
        let e = next(h);
        if !m.flip_ok_now(e, &mut s.ring) {
            continue;
        }
        let (a, b) = (m.from(e), m.to(e));
        // a and b lose an edge each and must keep four.
        if m.valence(a) < 5 || m.valence(b) < 5 {
            continue;
        }
        let d = m.to(next(m.opp[e as usize]));
        let [pv, pa, pb, pd] = [v, a, b, d].map(|x| m.pos[x as usize]);
        let angle = min_angle(pv, pa, pd).min(min_angle(pv, pd, pb));
        if angle >= MIN_ANGLE.to_radians() && best.is_none_or(|(b, _)| angle > b) {
            best = Some((angle, e));
        }
    }
    if let Some((_, e)) = best {
        m.flip(e);
        return true;
    }
    // No flip is sound: split an outer edge of its fan at its midpoint on Φ instead
    // (the new vertex is the tip's fourth neighbour), the one whose four new faces keep
    // the largest smallest angle, at least 15°.
    let mut best: Option<(f64, u32, DVec3)> = None;
    for &h in &out {
        let e = next(h);
        if m.is_constrained(e) || m.opp[e as usize] == NONE {
            continue;
        }
        let (a, b) = (m.from(e), m.to(e));
        let d = m.to(next(m.opp[e as usize]));
        let [pv, pa, pb, pd] = [v, a, b, d].map(|x| m.pos[x as usize]);
        let p = ctx.project(NONE, 0.5 * (pa + pb));
        if split_folds(m, ctx, e, p) {
            continue;
        }
        let angle = min_angle(pa, p, pv)
            .min(min_angle(p, pb, pv))
            .min(min_angle(pb, p, pd))
            .min(min_angle(p, pa, pd));
        if angle >= MIN_ANGLE.to_radians() && best.is_none_or(|(b, _, _)| angle > b) {
            best = Some((angle, e, p));
        }
    }
    let Some((_, e, p)) = best.filter(|_| ctx.may_split(m)) else {
        return false;
    };
    m.split(e, p, ctx.field.at(p, ctx.surface));
    true
}

/// A cap on a curve edge (a boundary or crease edge) whose apex is a free vertex that
/// sits almost on the curve (projected there from the thin strip of Φ between a
/// boundary chord and the curved ∂Φ): the edge can be neither flipped nor split (the new
/// curve vertex would sit a hair's breadth from the apex). Move the apex to the centroid
/// of its neighbours on Φ when that raises the smallest angle of its faces and turns
/// none. Returns whether it moved.
fn push_cap_apex(m: &mut HalfEdgeMesh, ctx: &Context<'_>, apex: u32, s: &mut Scratch) -> bool {
    let mut ring = std::mem::take(&mut s.ring);
    m.neighbours(apex, &mut ring);
    let centroid =
        ring.iter().map(|&w| m.pos[w as usize]).sum::<DVec3>() / ring.len().max(1) as f64;
    let p = ctx.project(NONE, centroid);
    m.outgoing(apex, &mut ring);
    // A sliver's normal is noise: the cap and its like are checked against the mean
    // normal of the apex's sound faces.
    let sliver = 5f64.to_radians();
    let mut mean = DVec3::ZERO;
    for &g in ring.iter() {
        let f = (g / 3) as usize;
        let [a, b, c] = m.tri[f].map(|x| m.pos[x as usize]);
        if min_angle(a, b, c) >= sliver {
            mean += m.face_normal(f).normalize_or_zero();
        }
    }
    let (mut before, mut after, mut turned) = (f64::INFINITY, f64::INFINITY, false);
    for &g in ring.iter() {
        let f = (g / 3) as usize;
        let tr = m.tri[f];
        let q = tr.map(|x| if x == apex { p } else { m.pos[x as usize] });
        let o = tr.map(|x| m.pos[x as usize]);
        let angle = min_angle(o[0], o[1], o[2]);
        let old = if angle >= sliver {
            m.face_normal(f)
        } else {
            mean
        };
        let new = (q[1] - q[0]).cross(q[2] - q[0]);
        turned |= new.dot(old) <= 0.2 * new.length() * old.length();
        before = before.min(angle);
        after = after.min(min_angle(q[0], q[1], q[2]));
    }
    s.ring = ring;
    if turned || after <= before {
        return false;
    }
    m.pos[apex as usize] = p;
    m.size[apex as usize] = ctx.field.at(p, ctx.surface);
    true
}
