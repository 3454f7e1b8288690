//! The job's 3D outputs as one glTF 2.0 binary (`model.glb`).
//!
//! One top-level node per layer (an OBJ file of the run, named by its title, its path
//! in `extras.layer`), one child node per part named by its id, with the part's
//! properties (see [`crate::tables`]) as `extras`. Coordinates are in metres with +Y up,
//! as glTF requires: a model point (x, y, z), z up, in the project's units `u` is
//! written as `u·(x, z, −y)`.
//!
//! Each layer stores its vertices once (one POSITION accessor); every part's triangles
//! and segments are index accessors into it, so a part costs its indices and a few
//! hundred bytes of JSON.

use gltf::json;
use json::validation::Checked::Valid;
use json::validation::USize64;
use serde_json::{Map, Value};

use crate::ReportError;

/// One part of a layer: its id, geometry (indices into [`Layer::positions`]) and
/// properties.
#[derive(Clone, Debug)]
pub struct Part {
    pub id: String,
    pub triangles: Vec<u32>,
    pub segments: Vec<u32>,
    pub properties: Map<String, Value>,
}

/// One 3D output of the run.
#[derive(Clone, Debug)]
pub struct Layer {
    /// The OBJ file's path in the output folder (`fab/panels.obj`).
    pub path: String,
    /// What the report shows (`panels (fab)`).
    pub title: String,
    /// In metres, +Y up.
    pub positions: Vec<[f32; 3]>,
    pub parts: Vec<Part>,
}

/// A model point, z up, in units of `metres_per_unit`, as a glTF point.
pub fn to_gltf_point(p: [f64; 3], metres_per_unit: f64) -> [f32; 3] {
    let s = metres_per_unit;
    [(s * p[0]) as f32, (s * p[2]) as f32, (-s * p[1]) as f32]
}

/// The colour a layer is drawn in (glTF readers without the report show these).
const LAYER_COLOURS: [[f32; 3]; 6] = [
    [0.31, 0.47, 0.65],
    [0.95, 0.56, 0.17],
    [0.35, 0.63, 0.31],
    [0.88, 0.34, 0.35],
    [0.46, 0.72, 0.70],
    [0.93, 0.79, 0.28],
];

/// The glTF binary of `layers`; `generator` goes into `asset.generator`.
pub fn model_glb(layers: &[Layer], generator: &str) -> Result<Vec<u8>, ReportError> {
    let mut root = json::Root::default();
    root.asset.generator = Some(generator.to_string());
    let mut bin: Vec<u8> = Vec::new();
    let buffer = json::Index::new(0);
    let mut scene_nodes = Vec::new();

    for (li, layer) in layers.iter().enumerate() {
        let [r, g, b] = LAYER_COLOURS[li % LAYER_COLOURS.len()];
        let material = root.push(json::Material {
            name: Some(layer.title.clone()),
            double_sided: true,
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_factor: json::material::PbrBaseColorFactor([r, g, b, 1.0]),
                metallic_factor: json::material::StrengthFactor(0.0),
                roughness_factor: json::material::StrengthFactor(0.8),
                ..Default::default()
            },
            ..Default::default()
        });
        let positions = if layer.positions.is_empty() {
            None
        } else {
            let offset = bin.len();
            let mut min = [f32::INFINITY; 3];
            let mut max = [f32::NEG_INFINITY; 3];
            for p in &layer.positions {
                for k in 0..3 {
                    min[k] = min[k].min(p[k]);
                    max[k] = max[k].max(p[k]);
                    bin.extend_from_slice(&p[k].to_le_bytes());
                }
            }
            let view = root.push(view(
                buffer,
                offset,
                bin.len() - offset,
                json::buffer::Target::ArrayBuffer,
            ));
            Some(root.push(json::Accessor {
                buffer_view: Some(view),
                byte_offset: None,
                count: USize64::from(layer.positions.len()),
                component_type: Valid(json::accessor::GenericComponentType(
                    json::accessor::ComponentType::F32,
                )),
                type_: Valid(json::accessor::Type::Vec3),
                min: Some(Value::from(min.to_vec())),
                max: Some(Value::from(max.to_vec())),
                name: None,
                normalized: false,
                sparse: None,
                extensions: None,
                extras: None,
            }))
        };

        // All index data of the layer in one buffer view; each primitive's accessor
        // points at its slice.
        let index_start = bin.len();
        let mut slices: Vec<(usize, usize, usize)> = Vec::new(); // (part, byte offset, count) per primitive, triangles then segments
        for (pi, part) in layer.parts.iter().enumerate() {
            for list in [&part.triangles, &part.segments] {
                if list.is_empty() {
                    continue;
                }
                slices.push((pi, bin.len() - index_start, list.len()));
                for i in list {
                    if *i as usize >= layer.positions.len() {
                        return Err(ReportError::Model(format!(
                            "{}: part {} uses vertex {} of {}",
                            layer.path,
                            part.id,
                            i + 1,
                            layer.positions.len()
                        )));
                    }
                    bin.extend_from_slice(&i.to_le_bytes());
                }
            }
        }
        let index_view = (bin.len() > index_start).then(|| {
            root.push(view(
                buffer,
                index_start,
                bin.len() - index_start,
                json::buffer::Target::ElementArrayBuffer,
            ))
        });

        let mut children = Vec::new();
        let mut slice = slices.iter().peekable();
        for (pi, part) in layer.parts.iter().enumerate() {
            let mut primitives = Vec::new();
            while let Some(&&(_, byte_offset, count)) = slice.peek().filter(|s| s.0 == pi) {
                slice.next();
                let is_triangles = primitives.is_empty() && !part.triangles.is_empty();
                let indices = root.push(json::Accessor {
                    buffer_view: index_view,
                    byte_offset: Some(USize64::from(byte_offset)),
                    count: USize64::from(count),
                    component_type: Valid(json::accessor::GenericComponentType(
                        json::accessor::ComponentType::U32,
                    )),
                    type_: Valid(json::accessor::Type::Scalar),
                    min: None,
                    max: None,
                    name: None,
                    normalized: false,
                    sparse: None,
                    extensions: None,
                    extras: None,
                });
                let mut attributes = std::collections::BTreeMap::new();
                if let Some(p) = positions {
                    attributes.insert(Valid(json::mesh::Semantic::Positions), p);
                }
                primitives.push(json::mesh::Primitive {
                    attributes,
                    indices: Some(indices),
                    material: Some(material),
                    mode: Valid(if is_triangles {
                        json::mesh::Mode::Triangles
                    } else {
                        json::mesh::Mode::Lines
                    }),
                    targets: None,
                    extensions: None,
                    extras: None,
                });
            }
            let mesh = (!primitives.is_empty()).then(|| {
                root.push(json::Mesh {
                    name: None,
                    primitives,
                    weights: None,
                    extensions: None,
                    extras: None,
                })
            });
            children.push(root.push(json::Node {
                name: Some(part.id.clone()),
                mesh,
                extras: raw(&Value::Object(part.properties.clone()))?,
                ..Default::default()
            }));
        }
        let mut layer_extras = Map::new();
        layer_extras.insert("layer".into(), Value::String(layer.path.clone()));
        layer_extras.insert("title".into(), Value::String(layer.title.clone()));
        scene_nodes.push(root.push(json::Node {
            name: Some(layer.title.clone()),
            children: Some(children),
            extras: raw(&Value::Object(layer_extras))?,
            ..Default::default()
        }));
    }
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    if !bin.is_empty() {
        root.push(json::Buffer {
            byte_length: USize64::from(bin.len()),
            name: None,
            uri: None,
            extensions: None,
            extras: None,
        });
    }
    let scene = root.push(json::Scene {
        name: Some("cpmesh".into()),
        nodes: scene_nodes,
        extensions: None,
        extras: None,
    });
    root.scene = Some(scene);

    let json_text =
        json::serialize::to_vec(&root).map_err(|e| ReportError::Model(e.to_string()))?;
    if json_text.len() + bin.len() + 28 > u32::MAX as usize {
        return Err(ReportError::Model(format!(
            "the model is {} bytes, more than the 4 GiB a glTF binary can hold",
            json_text.len() + bin.len()
        )));
    }
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            // Recomputed by `to_writer`.
            length: 0,
        },
        json: std::borrow::Cow::Owned(json_text),
        bin: (!bin.is_empty()).then_some(std::borrow::Cow::Owned(bin)),
    };
    let mut out = Vec::new();
    glb.to_writer(&mut out)
        .map_err(|e| ReportError::Model(e.to_string()))?;
    Ok(out)
}

fn view(
    buffer: json::Index<json::Buffer>,
    offset: usize,
    length: usize,
    target: json::buffer::Target,
) -> json::buffer::View {
    json::buffer::View {
        buffer,
        byte_length: USize64::from(length),
        byte_offset: Some(USize64::from(offset)),
        byte_stride: None,
        target: Some(Valid(target)),
        name: None,
        extensions: None,
        extras: None,
    }
}

fn raw(v: &Value) -> Result<json::Extras, ReportError> {
    if v.as_object().is_some_and(Map::is_empty) {
        return Ok(None);
    }
    serde_json::value::to_raw_value(v)
        .map(Some)
        .map_err(|e| ReportError::Model(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square_layer() -> Layer {
        let pts = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 2.0],
        ];
        let mut props = Map::new();
        props.insert("sheet".into(), Value::from(3));
        Layer {
            path: "fab/panels.obj".into(),
            title: "panels (fab)".into(),
            positions: pts.iter().map(|p| to_gltf_point(*p, 0.001)).collect(),
            parts: vec![
                Part {
                    id: "P1".into(),
                    triangles: vec![0, 1, 2],
                    segments: vec![],
                    properties: props,
                },
                Part {
                    id: "N1".into(),
                    triangles: vec![0, 2, 3],
                    segments: vec![0, 3],
                    properties: Map::new(),
                },
            ],
        }
    }

    #[test]
    fn millimetres_z_up_become_metres_y_up() {
        // (x, y, z) in mm -> (x, z, -y) in m.
        assert_eq!(
            to_gltf_point([1000.0, 2000.0, 3000.0], 0.001),
            [1.0, 3.0, -2.0]
        );
    }

    #[test]
    fn the_binary_reads_back_with_one_named_node_per_part() {
        let glb = model_glb(&[square_layer()], "test").unwrap();
        let parsed = gltf::binary::Glb::from_slice(&glb).unwrap();
        assert_eq!(parsed.header.length as usize, glb.len());
        let root: json::Root = json::deserialize::from_slice(&parsed.json).unwrap();
        let names: Vec<_> = root.nodes.iter().map(|n| n.name.clone().unwrap()).collect();
        assert_eq!(names, ["P1", "N1", "panels (fab)"]);
        let extras: Value =
            serde_json::from_str(root.nodes[0].extras.as_ref().unwrap().get()).unwrap();
        assert_eq!(extras["sheet"], 3);
        // N1 has a triangle and a line primitive sharing the layer's positions.
        let mesh = &root.meshes[root.nodes[1].mesh.unwrap().value()];
        assert_eq!(mesh.primitives.len(), 2);
        assert_eq!(mesh.primitives[1].mode, Valid(json::mesh::Mode::Lines));
        // 4 vertices of 12 bytes and 3 + 3 + 2 indices of 4 bytes.
        assert_eq!(parsed.bin.unwrap().len(), 4 * 12 + 8 * 4);
    }

    #[test]
    fn an_index_past_the_vertices_is_an_error_naming_the_part() {
        let mut l = square_layer();
        l.parts[0].triangles[2] = 9;
        let e = model_glb(&[l], "test").unwrap_err().to_string();
        assert!(e.contains("fab/panels.obj") && e.contains("P1"), "{e}");
    }
}
