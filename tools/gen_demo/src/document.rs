//! Assembles the glTF JSON document and its single binary buffer.
//!
//! Node layout: node 0 is the scene root (`Character`, identity), nodes
//! `1..=N` are the joints in skin order (`root` first), node `N + 1` is the
//! skinned mesh node (`CharacterMesh`). The demo's mesh node has the
//! translation `(0, 0.01, 0)`, deliberately non-identity: glTF says a
//! skinned mesh node's transform is ignored, and importers are expected to
//! honour that. [`Model`] names these parts and lists the materials, so the
//! same builder writes every generated character.
//!
//! Every accessor gets its own buffer view, 4-byte aligned; animation time
//! arrays are shared between channels when identical.

use crate::animation::{Clip, Interpolation, Path};
use crate::mesh::Primitive;
use crate::skeleton::Skeleton;
use gltf_json as json;
use json::accessor::{ComponentType, GenericComponentType, Type};
use json::animation::{Channel, Property, Sampler, Target};
use json::buffer::Target as ViewTarget;
use json::material::{PbrBaseColorFactor, PbrMetallicRoughness, StrengthFactor};
use json::validation::{Checked, USize64};
use json::{Accessor, Index, Root};
use std::collections::BTreeMap;

/// Node index of the first joint (`root`).
pub const FIRST_JOINT_NODE: u32 = 1;

/// Accumulates the binary chunk alongside the JSON root.
struct Builder {
    root: Root,
    bin: Vec<u8>,
    /// Time arrays already written, for sharing (bit patterns, accessor).
    times: Vec<(Vec<u32>, Index<Accessor>)>,
}

/// Element types this builder writes.
enum Data<'a> {
    F32(&'a [f32]),
    U16(&'a [u16]),
    U8(&'a [u8]),
}

impl Builder {
    fn accessor(
        &mut self,
        data: Data<'_>,
        type_: Type,
        target: Option<ViewTarget>,
        min_max: bool,
    ) -> Index<Accessor> {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        let comps = match type_ {
            Type::Scalar => 1,
            Type::Vec3 => 3,
            Type::Vec4 => 4,
            Type::Mat4 => 16,
            _ => unreachable!("unused accessor type"),
        };
        let (component, len, bounds) = match data {
            Data::F32(v) => {
                v.iter()
                    .for_each(|x| self.bin.extend_from_slice(&x.to_le_bytes()));
                (
                    ComponentType::F32,
                    v.len(),
                    min_max.then(|| bounds(v, comps)),
                )
            }
            Data::U16(v) => {
                v.iter()
                    .for_each(|x| self.bin.extend_from_slice(&x.to_le_bytes()));
                (ComponentType::U16, v.len(), None)
            }
            Data::U8(v) => {
                self.bin.extend_from_slice(v);
                (ComponentType::U8, v.len(), None)
            }
        };
        assert_eq!(len % comps, 0);
        let view = self.root.push(json::buffer::View {
            buffer: Index::new(0),
            byte_length: USize64::from(self.bin.len() - offset),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: target.map(Checked::Valid),
            extensions: None,
            extras: Default::default(),
        });
        let (min, max) = bounds.unzip();
        self.root.push(Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(len / comps),
            component_type: Checked::Valid(GenericComponentType(component)),
            extensions: None,
            extras: Default::default(),
            type_: Checked::Valid(type_),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    fn times(&mut self, times: &[f32]) -> Index<Accessor> {
        let bits: Vec<u32> = times.iter().map(|t| t.to_bits()).collect();
        if let Some((_, index)) = self.times.iter().find(|(b, _)| *b == bits) {
            return *index;
        }
        let index = self.accessor(Data::F32(times), Type::Scalar, None, true);
        self.times.push((bits, index));
        index
    }
}

/// Per-component `(min, max)` as JSON arrays.
fn bounds(v: &[f32], comps: usize) -> (json::Value, json::Value) {
    let mut lo = vec![f32::INFINITY; comps];
    let mut hi = vec![f32::NEG_INFINITY; comps];
    for chunk in v.chunks(comps) {
        for (i, &x) in chunk.iter().enumerate() {
            lo[i] = lo[i].min(x);
            hi[i] = hi[i].max(x);
        }
    }
    (json::Value::from(lo), json::Value::from(hi))
}

/// A PBR material: name, base colour, metallic and roughness factors.
#[derive(Clone, Copy, Debug)]
pub struct Material {
    /// Material name.
    pub name: &'static str,
    /// Linear base colour (opaque).
    pub rgb: [f32; 3],
    /// Metallic factor.
    pub metallic: f32,
    /// Roughness factor.
    pub roughness: f32,
}

/// What distinguishes one generated character's document from another's.
#[derive(Clone, Copy, Debug)]
pub struct Model<'a> {
    /// Name of the scene root node (and of the mesh).
    pub name: &'static str,
    /// Name of the skinned mesh node.
    pub mesh_node: &'static str,
    /// Name of the skin.
    pub skin: &'static str,
    /// The mesh node's (ignored) translation, if any.
    pub mesh_node_translation: Option<[f32; 3]>,
    /// Materials, indexed by [`Primitive::material`].
    pub materials: &'a [Material],
    /// A morph target (blend shape) of the mesh, animated by one clip.
    pub morph: Option<Morph>,
}

#[derive(Clone, Copy, Debug)]
/// A morph target that pushes the vertices bound to one joint out along
/// their normals (in proportion to that joint's weight), and the clip whose
/// `weights` channel takes it 0 → 1 → 0 over the clip.
pub struct Morph {
    /// Target name (`extras.targetNames`).
    pub name: &'static str,
    /// The joint whose vertices move.
    pub joint: usize,
    /// Largest offset, metres.
    pub amplitude_m: f32,
    /// The clip that animates the weight.
    pub clip: &'static str,
}

fn material(m: &Material) -> json::Material {
    json::Material {
        name: Some(m.name.to_owned()),
        pbr_metallic_roughness: PbrMetallicRoughness {
            base_color_factor: PbrBaseColorFactor([m.rgb[0], m.rgb[1], m.rgb[2], 1.0]),
            metallic_factor: StrengthFactor(m.metallic),
            roughness_factor: StrengthFactor(m.roughness),
            ..Default::default()
        },
        ..Default::default()
    }
}

fn node(name: &str) -> json::Node {
    json::Node {
        name: Some(name.to_owned()),
        ..Default::default()
    }
}

fn joint_node(i: u32) -> Index<json::Node> {
    Index::new(FIRST_JOINT_NODE + i)
}

/// Builds the JSON document and the binary buffer contents.
pub fn build(
    model: &Model<'_>,
    skeleton: &Skeleton,
    primitives: &[Primitive],
    clips: &[Clip],
) -> (Root, Vec<u8>) {
    let mut b = Builder {
        root: Root::default(),
        bin: Vec::new(),
        times: Vec::new(),
    };
    b.root.asset = json::Asset {
        generator: Some("tromotion_gen_demo".to_owned()),
        ..Default::default()
    };

    // Nodes: scene root, joints, mesh node.
    let joint_count = skeleton.joints.len() as u32;
    let mesh_node = FIRST_JOINT_NODE + joint_count;
    let mut character = node(model.name);
    character.children = Some(vec![joint_node(0), Index::new(mesh_node)]);
    b.root.push(character);
    for (i, j) in skeleton.joints.iter().enumerate() {
        let mut n = node(j.name);
        let children: Vec<_> = (0..joint_count)
            .filter(|&c| skeleton.joints[c as usize].parent == Some(i))
            .map(joint_node)
            .collect();
        n.children = (!children.is_empty()).then_some(children);
        n.translation = (j.translation != [0.0; 3]).then_some(j.translation);
        n.rotation =
            (j.rotation != [0.0, 0.0, 0.0, 1.0]).then_some(json::scene::UnitQuaternion(j.rotation));
        b.root.push(n);
    }

    // Skin.
    let ibm: Vec<f32> = skeleton.inverse_bind_matrices().concat();
    let ibm = b.accessor(Data::F32(&ibm), Type::Mat4, None, false);
    let skin = b.root.push(json::Skin {
        extensions: None,
        extras: Default::default(),
        inverse_bind_matrices: Some(ibm),
        joints: (0..joint_count).map(joint_node).collect(),
        name: Some(model.skin.to_owned()),
        skeleton: Some(joint_node(0)),
    });

    // Materials and mesh.
    for m in model.materials {
        b.root.push(material(m));
    }
    let mut prims = Vec::new();
    for p in primitives {
        use json::mesh::Semantic;
        let v = &p.vertices;
        let arr = ViewTarget::ArrayBuffer;
        let pos: Vec<f32> = v.iter().flat_map(|v| v.position).collect();
        let nrm: Vec<f32> = v.iter().flat_map(|v| v.normal).collect();
        let jnt: Vec<u8> = v.iter().flat_map(|v| v.joints).collect();
        let wgt: Vec<f32> = v.iter().flat_map(|v| v.weights).collect();
        let mut attributes = BTreeMap::new();
        let pos = b.accessor(Data::F32(&pos), Type::Vec3, Some(arr), true);
        attributes.insert(Checked::Valid(Semantic::Positions), pos);
        let nrm = b.accessor(Data::F32(&nrm), Type::Vec3, Some(arr), false);
        attributes.insert(Checked::Valid(Semantic::Normals), nrm);
        let jnt = b.accessor(Data::U8(&jnt), Type::Vec4, Some(arr), false);
        attributes.insert(Checked::Valid(Semantic::Joints(0)), jnt);
        let wgt = b.accessor(Data::F32(&wgt), Type::Vec4, Some(arr), false);
        attributes.insert(Checked::Valid(Semantic::Weights(0)), wgt);
        let targets = model.morph.as_ref().map(|m| {
            let offsets: Vec<f32> = v
                .iter()
                .flat_map(|v| {
                    let w: f32 = v.joints.iter().zip(&v.weights).filter(|(&j, _)| j as usize == m.joint).map(|(_, &w)| w).sum();
                    v.normal.map(|n| n * w * m.amplitude_m)
                })
                .collect();
            let positions = b.accessor(Data::F32(&offsets), Type::Vec3, Some(arr), true);
            vec![json::mesh::MorphTarget { positions: Some(positions), normals: None, tangents: None }]
        });
        let elem = ViewTarget::ElementArrayBuffer;
        let indices = b.accessor(Data::U16(&p.indices), Type::Scalar, Some(elem), false);
        prims.push(json::mesh::Primitive {
            attributes,
            extensions: None,
            extras: Default::default(),
            indices: Some(indices),
            material: Some(Index::new(p.material as u32)),
            mode: Checked::Valid(json::mesh::Mode::Triangles),
            targets,
        });
    }
    let (weights, extras) = match &model.morph {
        Some(m) => (Some(vec![0.0]), serde_json::value::RawValue::from_string(format!(r#"{{"targetNames":["{}"]}}"#, m.name)).ok()),
        None => (None, None),
    };
    let mesh = b.root.push(json::Mesh {
        extensions: None,
        extras,
        name: Some(model.name.to_owned()),
        primitives: prims,
        weights,
    });
    let mut mesh_n = node(model.mesh_node);
    mesh_n.mesh = Some(mesh);
    mesh_n.skin = Some(skin);
    mesh_n.translation = model.mesh_node_translation;
    assert_eq!(b.root.push(mesh_n).value() as u32, mesh_node);

    // Animations.
    for clip in clips {
        let mut channels = Vec::new();
        let mut samplers = Vec::new();
        for c in &clip.channels {
            let input = b.times(&c.times);
            let type_ = if c.path.components() == 4 {
                Type::Vec4
            } else {
                Type::Vec3
            };
            let output = b.accessor(Data::F32(&c.values), type_, None, false);
            let interpolation = match c.interpolation {
                Interpolation::Linear => json::animation::Interpolation::Linear,
                Interpolation::Step => json::animation::Interpolation::Step,
                Interpolation::CubicSpline => json::animation::Interpolation::CubicSpline,
            };
            let path = match c.path {
                Path::Translation => Property::Translation,
                Path::Rotation => Property::Rotation,
                Path::Scale => Property::Scale,
            };
            channels.push(Channel {
                sampler: Index::new(samplers.len() as u32),
                target: Target {
                    extensions: None,
                    extras: Default::default(),
                    node: joint_node(c.joint as u32),
                    path: Checked::Valid(path),
                },
                extensions: None,
                extras: Default::default(),
            });
            samplers.push(Sampler {
                extensions: None,
                extras: Default::default(),
                input,
                interpolation: Checked::Valid(interpolation),
                output,
            });
        }
        // The morph target's weight: 0 → 1 → 0 over the clip.
        if model.morph.as_ref().is_some_and(|m| m.clip == clip.name) {
            let d = clip.duration();
            let input = b.times(&[0.0, d / 2.0, d]);
            let output = b.accessor(Data::F32(&[0.0, 1.0, 0.0]), Type::Scalar, None, false);
            channels.push(Channel {
                sampler: Index::new(samplers.len() as u32),
                target: Target { extensions: None, extras: Default::default(), node: Index::new(mesh_node), path: Checked::Valid(Property::MorphTargetWeights) },
                extensions: None,
                extras: Default::default(),
            });
            samplers.push(Sampler { extensions: None, extras: Default::default(), input, interpolation: Checked::Valid(json::animation::Interpolation::Linear), output });
        }
        b.root.push(json::Animation {
            extensions: None,
            extras: Default::default(),
            channels,
            name: Some(clip.name.to_owned()),
            samplers,
        });
    }

    while b.bin.len() % 4 != 0 {
        b.bin.push(0);
    }
    b.root.push(json::Buffer {
        byte_length: USize64::from(b.bin.len()),
        name: None,
        uri: None,
        extensions: None,
        extras: Default::default(),
    });
    let scene = b.root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        name: Some("Scene".to_owned()),
        nodes: vec![Index::new(0)],
    });
    b.root.scene = Some(scene);
    (b.root, b.bin)
}
