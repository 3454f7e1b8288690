//! The hex-dual beam structure of a CP mesh (docs/geometry.md; paper §3, Fig. 3, 10, 18).

use cpmesh_cp::CpMesh;
use cpmesh_fab::{FlatPart, IdFormat, IdKind, PartSet};
use cpmesh_mesh::Topology;
use cpmesh_pipeline::StageOptions;
use glam::{DVec2, DVec3};
use serde::Serialize;

use crate::grouping::{NodeTypes, standardize};
use crate::types::NodeGeometry;

/// Why a beam structure could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BeamsError {
    #[error("mesh: {0}")]
    Mesh(#[from] cpmesh_mesh::MeshError),
    #[error(transparent)]
    Connectivity(#[from] cpmesh_cp::ConnectivityError),
    #[error("the CP mesh has {incircles} incircles for {faces} faces")]
    Inconsistent { faces: usize, incircles: usize },
    #[error("face {0} is degenerate (zero area or non-finite): it has no incircle axis")]
    DegenerateFace(u32),
    #[error("{0}")]
    Option(String),
    #[error(
        "set-back {setback} is at least half the length {length} of beam {beam}; the plate would vanish"
    )]
    SetbackTooLarge {
        beam: u32,
        length: f64,
        setback: f64,
    },
}

/// Options of [`hex_dual`]; they are the `beams.hexdual` stage options (the
/// `StageOptions` derive makes the option list from this struct; a test checks that
/// the declared defaults are `Default`'s).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize, StageOptions)]
#[serde(deny_unknown_fields)]
pub struct HexDualOptions {
    /// Plate height in model units (default: height_fraction x mean beam length)
    #[serde(default)]
    #[option(min = 0.0)]
    pub height: Option<f64>,
    /// Plate height relative to the mean beam length, used when height is not set
    #[option(default = 0.2, min = 0.0)]
    pub height_fraction: f64,
    /// Distance from the node axis along the beam to the plate end, model units
    ///
    /// Room for a node hub; 0 puts the plates' end edges on the node axes.
    #[option(default = 0.0, min = 0.0)]
    pub setback: f64,
    /// Plate thickness in model units, reported in beams.csv (default: not given)
    ///
    /// For the tables only: the plate's mid-plane is the plane of its two node axes.
    #[serde(default)]
    #[option(min = 0.0)]
    pub thickness: Option<f64>,
    /// Node standardization tolerance on member angles and inclinations, degrees
    ///
    /// See [`crate::standardize`].
    #[option(default = 0.5, min = 0.0)]
    pub node_type_tolerance_deg: f64,
}

impl Default for HexDualOptions {
    fn default() -> Self {
        Self {
            height: None,
            height_fraction: 0.2,
            setback: 0.0,
            node_type_tolerance_deg: 0.5,
            thickness: None,
        }
    }
}

/// A node of a beam structure: a point, its axis and the beams meeting there.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Node {
    /// Hex-dual nodes: the face index; vertex nodes: the vertex index.
    pub id: u32,
    pub position: DVec3,
    /// Unit node axis.
    pub axis: DVec3,
    /// Member ids, counter-clockwise around the axis: beam ids for hex-dual nodes; for
    /// vertex nodes the neighbouring vertex (the member is the mesh edge to it).
    pub members: Vec<u32>,
    /// Geometry in the order of `members`.
    pub geometry: NodeGeometry,
    /// Type index (0-based; the file id is `T` and index + 1) from
    /// [`crate::standardize`] at the structure's tolerance.
    pub node_type: u32,
}

/// A beam between two hex-dual nodes, made as a planar plate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Beam {
    /// Index in [`Beams::beams`]; the flat part and OBJ group are [`Beams::beam_ids`].
    pub id: u32,
    /// The interior mesh edge the beam crosses.
    pub edge: u32,
    /// Node ids (= face indices) at end a and end b; `edge`'s faces in order.
    pub nodes: [u32; 2],
    /// |c_b − c_a|.
    pub length: f64,
    /// Angle between the planes with normals d × n_a and d × n_b, d = c_b − c_a.
    pub torsion_deg: f64,
    /// End-cut angle at each end: the angle in the plate between the beam direction
    /// (pointing into the beam) and the node axis, i.e. acos(d̂·n_a) at end a and
    /// acos(−d̂·n_b) at end b. 90° is a square cut; the mitre is 90° minus it.
    pub end_cut_deg: [f64; 2],
    /// Plate corners: [a − h/2·n_a, b − h/2·n_b, b + h/2·n_b, a + h/2·n_a] where a = c_a
    /// + s·d̂ and b = c_b − s·d̂ (s the set-back).
    pub plate: [DVec3; 4],
    /// Distance between the plate's diagonals / its mean edge length.
    pub plate_nonplanarity: f64,
    /// Unit normal of the plate's plane: (c_b − c_a) × n_a normalized, i.e. the
    /// plane of the beam and the node axis at end a (on a CP mesh also of the axis
    /// at end b).
    pub normal: DVec3,
    /// The two ends of the beam's centre line after the set-back s:
    /// c_a + s·d̂ and c_b − s·d̂ (the midpoints of the plate's end edges).
    pub ends: [DVec3; 2],
}

/// A hex-dual beam structure with node axes, and the vertex nodes of the triangle mesh.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Beams {
    /// One per face, indexed by face.
    pub nodes: Vec<Node>,
    /// One per interior edge, in edge order.
    pub beams: Vec<Beam>,
    /// One per vertex of the triangle mesh, members along its edges, axis the
    /// angle-weighted vertex normal (so a beam along each mesh edge, Fig. 19).
    pub vertex_nodes: Vec<Node>,
    /// Plate height and set-back used (model units).
    pub height: f64,
    pub setback: f64,
    pub node_type_tolerance_deg: f64,
    /// Plate thickness (model units) if given; reported in `beams.csv`.
    pub thickness: Option<f64>,
    /// Types of `nodes` / `vertex_nodes` at that tolerance ([`crate::standardize`]).
    pub node_types: NodeTypes,
    pub vertex_node_types: NodeTypes,
}

impl Beams {
    /// Ids of the beams and their plates (`B…`, 1-based: beam index 0 is `B0001` of
    /// 1 200): sheet label, `beams.csv`, OBJ group.
    pub fn beam_ids(&self) -> IdFormat {
        IdFormat::new(IdKind::Beam, self.beams.len())
    }
    /// Ids of the hex-dual nodes (`N…`, one per face, in face order).
    pub fn node_ids(&self) -> IdFormat {
        IdFormat::new(IdKind::Node, self.nodes.len())
    }
    /// Ids of the vertex nodes (`V…`, one per mesh vertex).
    pub fn vertex_node_ids(&self) -> IdFormat {
        IdFormat::new(IdKind::VertexNode, self.vertex_nodes.len())
    }
    /// Ids of the node types of the hex-dual nodes (`T…`).
    pub fn node_type_ids(&self) -> IdFormat {
        IdFormat::new(IdKind::NodeType, self.node_types.len())
    }
    /// Ids of the node types of the vertex nodes (`T…`, numbered on their own).
    pub fn vertex_node_type_ids(&self) -> IdFormat {
        IdFormat::new(IdKind::NodeType, self.vertex_node_types.len())
    }
    pub fn max_torsion_deg(&self) -> f64 {
        self.beams.iter().map(|b| b.torsion_deg).fold(0.0, f64::max)
    }
    pub fn max_plate_nonplanarity(&self) -> f64 {
        self.beams
            .iter()
            .map(|b| b.plate_nonplanarity)
            .fold(0.0, f64::max)
    }
}

/// Torsion of a beam from node (c_f, n_f) to (c_g, n_g), degrees in [0, 90]: the angle
/// between the planes with normals d × n_f and d × n_g, d = c_g − c_f (docs/geometry.md).
/// Zero when both axes lie in one plane with the beam.
pub fn torsion_angle_deg(c_f: DVec3, n_f: DVec3, c_g: DVec3, n_g: DVec3) -> f64 {
    let d = c_g - c_f;
    let (p, q) = (d.cross(n_f), d.cross(n_g));
    // Planes, not oriented normals: the angle between lines, via atan2 for precision
    // near zero (acos of a cosine ≈ 1 would leave only ~1e-8 rad resolution).
    p.cross(q).length().atan2(p.dot(q).abs()).to_degrees()
}

/// Non-planarity of a quad: distance between the lines of its two diagonals divided by
/// its mean edge length (0 for a planar quad).
pub fn quad_nonplanarity(q: &[DVec3; 4]) -> f64 {
    let (u, v) = (q[2] - q[0], q[3] - q[1]);
    let n = u.cross(v);
    let size = (0..4)
        .map(|k| (q[(k + 1) % 4] - q[k]).length())
        .sum::<f64>()
        / 4.0;
    let nl = n.length();
    if nl <= f64::EPSILON * u.length() * v.length() || size == 0.0 {
        return 0.0;
    }
    ((q[1] - q[0]).dot(n) / nl).abs() / size
}

fn mean_or_zero(sum: f64, n: usize) -> f64 {
    if n == 0 { 0.0 } else { sum / n as f64 }
}

/// Build the hex-dual beam structure: a node per face (incircle centre and axis), a
/// beam per interior edge, each beam a plate of height h in the plane of its two node
/// axes, and the node types of the face nodes and of the mesh's vertex nodes.
pub fn hex_dual(mesh: &CpMesh, opts: &HexDualOptions) -> Result<Beams, BeamsError> {
    let faces = mesh.triangles.len();
    let circles = &mesh.geometry.incircles;
    if circles.len() != faces {
        return Err(BeamsError::Inconsistent {
            faces,
            incircles: circles.len(),
        });
    }
    for (f, c) in circles.iter().enumerate() {
        if !(c.centre.is_finite() && c.axis.is_finite() && (c.axis.length() - 1.0).abs() < 1e-6) {
            return Err(BeamsError::DegenerateFace(f as u32));
        }
    }
    if !(opts.height_fraction.is_finite() && opts.height_fraction > 0.0) {
        return Err(BeamsError::Option(format!(
            "height_fraction must be > 0, got {}",
            opts.height_fraction
        )));
    }
    if let Some(h) = opts.height
        && !(h.is_finite() && h > 0.0)
    {
        return Err(BeamsError::Option(format!("height must be > 0, got {h}")));
    }
    if let Some(t) = opts.thickness
        && !(t.is_finite() && t > 0.0)
    {
        return Err(BeamsError::Option(format!(
            "thickness must be > 0, got {t}"
        )));
    }
    if !(opts.setback.is_finite() && opts.setback >= 0.0) {
        return Err(BeamsError::Option(format!(
            "setback must be ≥ 0, got {}",
            opts.setback
        )));
    }
    let derived = mesh.derived()?;
    let topo = &derived.topology;

    // Beams along interior edges (the hex dual's edges), ends in the edge's face order.
    let pairs: Vec<(u32, u32, u32)> = derived
        .dual_edges
        .iter()
        .map(|d| (d.edge, d.nodes[0], d.nodes[1]))
        .collect();
    let mean_length = mean_or_zero(
        pairs
            .iter()
            .map(|&(_, f, g)| (circles[g as usize].centre - circles[f as usize].centre).length())
            .sum(),
        pairs.len(),
    );
    let height = opts.height.unwrap_or(opts.height_fraction * mean_length);
    let s = opts.setback;

    let mut beams = Vec::with_capacity(pairs.len());
    let mut members: Vec<Vec<(u32, DVec3)>> = vec![Vec::new(); faces];
    for (id, &(edge, f, g)) in pairs.iter().enumerate() {
        let id = id as u32;
        let (a, b) = (&circles[f as usize], &circles[g as usize]);
        let d = b.centre - a.centre;
        let length = d.length();
        if 2.0 * s >= length {
            return Err(BeamsError::SetbackTooLarge {
                beam: id,
                length,
                setback: s,
            });
        }
        let dh = d / length;
        let (pa, pb) = (a.centre + s * dh, b.centre - s * dh);
        let plate = [
            pa - 0.5 * height * a.axis,
            pb - 0.5 * height * b.axis,
            pb + 0.5 * height * b.axis,
            pa + 0.5 * height * a.axis,
        ];
        let angle = |x: DVec3, y: DVec3| x.cross(y).length().atan2(x.dot(y)).to_degrees();
        beams.push(Beam {
            id,
            edge,
            nodes: [f, g],
            length,
            torsion_deg: torsion_angle_deg(a.centre, a.axis, b.centre, b.axis),
            end_cut_deg: [angle(d, a.axis), angle(-d, b.axis)],
            plate_nonplanarity: quad_nonplanarity(&plate),
            plate,
            normal: d.cross(a.axis).normalize_or_zero(),
            ends: [pa, pb],
        });
        members[f as usize].push((id, b.centre));
        members[g as usize].push((id, a.centre));
    }

    let mut nodes: Vec<Node> = circles
        .iter()
        .zip(&members)
        .enumerate()
        .map(|(f, (c, m))| {
            let (members, geometry) = NodeGeometry::measure(c.centre, c.axis, m);
            Node {
                id: f as u32,
                position: c.centre,
                axis: c.axis,
                members,
                geometry,
                node_type: 0,
            }
        })
        .collect();

    let mut vertex_nodes = vertex_nodes(mesh, topo);

    let tol = opts.node_type_tolerance_deg;
    let types = assign_types(&mut nodes, tol);
    let vtypes = assign_types(&mut vertex_nodes, tol);
    Ok(Beams {
        nodes,
        beams,
        vertex_nodes,
        height,
        setback: s,
        node_type_tolerance_deg: tol,
        thickness: opts.thickness,
        node_types: types,
        vertex_node_types: vtypes,
    })
}

fn assign_types(nodes: &mut [Node], tol: f64) -> NodeTypes {
    let geoms: Vec<NodeGeometry> = nodes.iter().map(|n| n.geometry.clone()).collect();
    let t = standardize(&geoms, tol);
    for (n, &ty) in nodes.iter_mut().zip(&t.type_of) {
        n.node_type = ty;
    }
    t
}

/// Vertex nodes: a beam along every mesh edge, axis the angle-weighted vertex normal
/// (insensitive to how the one-ring is triangulated).
fn vertex_nodes(mesh: &CpMesh, topo: &Topology) -> Vec<Node> {
    let p = &mesh.positions;
    let mut normal = vec![DVec3::ZERO; p.len()];
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| p[i as usize]);
        let n = (b - a).cross(c - a).normalize_or_zero();
        for (k, &(x, y, z)) in [(a, b, c), (b, c, a), (c, a, b)].iter().enumerate() {
            let (u, v) = (y - x, z - x);
            let angle = u.cross(v).length().atan2(u.dot(v));
            normal[t[k] as usize] += angle * n;
        }
    }
    (0..p.len())
        .map(|v| {
            let axis = normal[v].normalize_or_zero();
            let m: Vec<(u32, DVec3)> = topo.ring(v).iter().map(|&w| (w, p[w as usize])).collect();
            let (members, geometry) = NodeGeometry::measure(p[v], axis, &m);
            Node {
                id: v as u32,
                position: p[v],
                axis,
                members,
                geometry,
                node_type: 0,
            }
        })
        .collect()
}

/// Flat beam plates, one [`FlatPart`] per beam (id from [`Beams::beam_ids`], kind "plate"),
/// each mapped isometrically into its own 2D frame: x along the beam from end a, y in
/// the plate plane; outline counter-clockwise; drill marks at the midpoints of the two
/// end edges (the node-axis points when the set-back is 0); flatness error = the
/// plate's non-planarity.
pub fn flat_plates(beams: &Beams) -> PartSet {
    let ids = beams.beam_ids();
    let parts = beams
        .beams
        .iter()
        .map(|b| {
            let q = &b.plate;
            // Plane normal from the diagonals: for a planar quad, exact; otherwise the
            // plane that splits the diagonals' offset evenly.
            let m = (q[2] - q[0]).cross(q[3] - q[1]).normalize_or_zero();
            let along = q[1] + q[2] - q[0] - q[3];
            let e1 = (along - along.dot(m) * m).normalize_or_zero();
            let e2 = m.cross(e1);
            let o = q[0];
            let flat = |x: DVec3| {
                let r = x - o;
                [r.dot(e1), r.dot(e2)]
            };
            let mut outline: Vec<[f64; 2]> = q.iter().map(|&x| flat(x)).collect();
            let area2: f64 = (0..4)
                .map(|k| {
                    let (p0, p1) = (DVec2::from(outline[k]), DVec2::from(outline[(k + 1) % 4]));
                    p0.perp_dot(p1)
                })
                .sum();
            if area2 < 0.0 {
                outline.reverse();
            }
            FlatPart {
                id: ids.id(b.id as usize),
                kind: "plate".into(),
                outline,
                engrave_circles: Vec::new(),
                engrave_lines: Vec::new(),
                drill_marks: vec![flat(0.5 * (q[0] + q[3])), flat(0.5 * (q[1] + q[2]))],
                flatness_error: b.plate_nonplanarity,
                arcs: Vec::new(),
            }
        })
        .collect();
    PartSet { parts }
}
