//! Animations → clips, one per skeleton an animation animates.

use super::accessor::{read_checked, Buffers};
use super::hierarchy::NodeTree;
use super::{ImportError, ImportWarning, ImportedClip, ImportedSkeleton};
use crate::math::MathBackend;
use crate::{Interpolation, RawClip, RawTrack};
use ::gltf::accessor::{DataType, Dimensions};
use ::gltf::animation::{Interpolation as GltfInterpolation, Property};
use ::gltf::Document;

/// A `weights` channel: one float curve per morph target of the node's mesh.
struct MorphChannel {
    /// Curves named by [`crate::morph_curve_name`].
    curves: Vec<crate::RawFloatCurve>,
    /// The skeletons whose clips carry the curves.
    skeletons: Vec<usize>,
    accessors: [(usize, usize); 2],
}

/// The morph target names of `mesh` (`extras.targetNames`, else indices).
pub(crate) fn target_names(mesh: &::gltf::Mesh, count: usize) -> Vec<String> {
    let named: Option<Vec<String>> = mesh
        .extras()
        .as_ref()
        .and_then(|raw| ::gltf::json::deserialize::from_str::<::gltf::json::Value>(raw.get()).ok())
        .and_then(|v| v.get("targetNames").and_then(|n| n.as_array()).map(|a| a.iter().map(|x| x.as_str().unwrap_or_default().to_owned()).collect()));
    (0..count).map(|t| named.as_ref().and_then(|n| n.get(t)).filter(|n| !n.is_empty()).cloned().unwrap_or_else(|| t.to_string())).collect()
}

/// The skeletons a morph channel on `node` belongs to: the one whose skin
/// the node's mesh uses, else every skeleton holding the nearest joint
/// above the node (a rigid mesh on a joint, like a head).
fn morph_skeletons<M: MathBackend>(document: &Document, node: usize, skeletons: &[ImportedSkeleton<M>], nodes: &NodeTree) -> Vec<usize> {
    if let Some(skin) = document.nodes().nth(node).and_then(|n| n.skin()) {
        return skeletons.iter().position(|s| s.skin_index == skin.index()).into_iter().collect();
    }
    let mut at = Some(node);
    while let Some(n) = at {
        let holding: Vec<usize> = skeletons.iter().enumerate().filter(|(_, s)| s.joint_nodes.contains(&n)).map(|(i, _)| i).collect();
        if !holding.is_empty() {
            return holding;
        }
        at = nodes.parents[n];
    }
    Vec::new()
}

struct Channel {
    node: usize,
    property: Property,
    interpolation: Interpolation,
    times: Vec<f32>,
    values: Vec<f32>,
    /// The sampler's input and output accessors: (glTF index, data bytes).
    accessors: [(usize, usize); 2],
}

/// Tightly packed data size of an accessor: count × components × component size.
fn accessor_bytes(accessor: &::gltf::Accessor) -> usize {
    accessor.count().saturating_mul(accessor.size())
}

pub(crate) fn import_clips<M: MathBackend>(
    document: &Document,
    buffers: Buffers,
    skeletons: &[ImportedSkeleton<M>],
    nodes: &NodeTree,
    warnings: &mut Vec<ImportWarning>,
) -> Result<Vec<ImportedClip<M>>, ImportError> {
    let mut out = Vec::new();
    for animation in document.animations() {
        let a = animation.index();
        let name = animation.name().map_or_else(|| format!("animation_{a}"), str::to_owned);
        let channel_err = |channel: usize, reason: String| ImportError::Channel { animation: a, name: name.clone(), channel, reason };
        let mut channels = Vec::new();
        let mut morph_channels: Vec<MorphChannel> = Vec::new();
        let mut duration = 0.0f32;
        for channel in animation.channels() {
            let c = channel.index();
            // gltf-json does not validate channel targets, and `Target::node()` /
            // `Target::property()` panic on a bad node index or path: check them here.
            let target = &document.as_json().animations[a].channels[c].target;
            if target.node.value() >= nodes.parents.len() {
                return Err(channel_err(c, format!("target node {} does not exist ({} nodes)", target.node.value(), nodes.parents.len())));
            }
            if !matches!(target.path, ::gltf::json::validation::Checked::Valid(_)) {
                return Err(channel_err(c, "target path is not translation, rotation, scale or weights".into()));
            }
            let sampler = channel.sampler();
            let times = read_checked(&sampler.input(), buffers, "sampler input", Dimensions::Scalar, &[DataType::F32])?;
            if times.is_empty() {
                return Err(channel_err(c, "sampler input has no keys".into()));
            }
            if let Some(bad) = times.iter().position(|t| !t.is_finite()) {
                return Err(channel_err(c, format!("key time {bad} is not finite")));
            }
            duration = duration.max(times.iter().copied().fold(0.0, f32::max));
            let property = channel.target().property();
            let node = channel.target().node().index();
            if property == Property::MorphTargetWeights {
                let targets = document.nodes().nth(node).and_then(|n| n.mesh()).map(|m| (m.primitives().next().map_or(0, |p| p.morph_targets().len()), m));
                let skeletons_of = morph_skeletons(document, node, skeletons, nodes);
                let reason = match &targets {
                    None => Some("the node has no mesh"),
                    Some((0, _)) => Some("its mesh has no morph targets"),
                    _ if skeletons_of.is_empty() => Some("the node is neither skinned nor below a skeleton joint"),
                    _ => None,
                };
                if let (None, Some((count, mesh))) = (reason, targets) {
                    let interpolation = match sampler.interpolation() {
                        GltfInterpolation::Step => Interpolation::Step,
                        GltfInterpolation::Linear => Interpolation::Linear,
                        GltfInterpolation::CubicSpline => Interpolation::CubicSpline,
                    };
                    let output = sampler.output();
                    let values = read_checked(&output, buffers, "weights output", Dimensions::Scalar, &[DataType::F32, DataType::I8, DataType::U8, DataType::I16, DataType::U16])?;
                    let per_key = interpolation.values_per_key();
                    if values.len() != times.len() * per_key * count {
                        return Err(channel_err(c, format!("{} keys × {count} morph targets need {} weights for {}, found {}", times.len(), times.len() * per_key * count, interpolation.gltf_name(), values.len())));
                    }
                    if let Some(bad) = values.iter().find(|v| !v.is_finite()) {
                        return Err(channel_err(c, format!("morph weight {bad} is not finite")));
                    }
                    let names = target_names(&mesh, count);
                    // glTF stores each key's weights together (cubic: all in-tangents, then values, then out-tangents).
                    let curves = (0..count)
                        .map(|t| crate::RawFloatCurve {
                            name: crate::morph_curve_name(&nodes.names[node], &names[t]),
                            interpolation,
                            times: times.clone(),
                            values: (0..times.len() * per_key).map(|k| values[k * count + t]).collect(),
                        })
                        .collect();
                    morph_channels.push(MorphChannel { curves, skeletons: skeletons_of, accessors: [sampler.input(), output].map(|acc| (acc.index(), accessor_bytes(&acc))) });
                } else if let Some(reason) = reason {
                    warnings.push(ImportWarning::MorphWeightsChannel { animation: a, channel: c, node, reason });
                }
                continue;
            }
            if !skeletons.iter().any(|s| s.joint_nodes.contains(&node)) {
                warnings.push(ImportWarning::ChannelOnNonJointNode { animation: a, channel: c, node, node_name: nodes.names[node].clone() });
                continue;
            }
            let interpolation = match sampler.interpolation() {
                GltfInterpolation::Step => Interpolation::Step,
                GltfInterpolation::Linear => Interpolation::Linear,
                GltfInterpolation::CubicSpline => Interpolation::CubicSpline,
            };
            let output = sampler.output();
            let values = match property {
                Property::Rotation => read_checked(&output, buffers, "rotation output", Dimensions::Vec4, &[DataType::F32, DataType::I8, DataType::U8, DataType::I16, DataType::U16])?,
                _ => read_checked(&output, buffers, "translation/scale output", Dimensions::Vec3, &[DataType::F32])?,
            };
            let dims = if property == Property::Rotation { 4 } else { 3 };
            let expected = times.len() * interpolation.values_per_key();
            if values.len() != expected * dims {
                return Err(channel_err(c, format!("{} input keys need {expected} output values for {}, found {}", times.len(), interpolation.gltf_name(), values.len() / dims)));
            }
            channels.push(Channel { node, property, interpolation, times, values, accessors: [sampler.input(), output].map(|acc| (acc.index(), accessor_bytes(&acc))) });
        }
        for (s, skeleton) in skeletons.iter().enumerate() {
            let mut raw = RawClip::<M>::new(name.clone(), duration);
            let mut interpolations = Vec::new();
            let mut channel_count = 0;
            let mut accessors = Vec::new();
            for ch in &channels {
                let Some(joint) = skeleton.joint_nodes.iter().position(|&n| n == ch.node) else { continue };
                channel_count += 1;
                accessors.extend_from_slice(&ch.accessors);
                if !interpolations.contains(&ch.interpolation) {
                    interpolations.push(ch.interpolation);
                }
                let v3 = || ch.values.chunks_exact(3).map(|v| M::vec3(v[0], v[1], v[2])).collect();
                match ch.property {
                    Property::Translation => raw.translations.push(RawTrack { joint, interpolation: ch.interpolation, times: ch.times.clone(), values: v3() }),
                    Property::Scale => raw.scales.push(RawTrack { joint, interpolation: ch.interpolation, times: ch.times.clone(), values: v3() }),
                    Property::Rotation => raw.rotations.push(RawTrack {
                        joint,
                        interpolation: ch.interpolation,
                        times: ch.times.clone(),
                        values: ch.values.chunks_exact(4).map(|v| M::quat(v[0], v[1], v[2], v[3])).collect(),
                    }),
                    Property::MorphTargetWeights => {}
                }
            }
            for ch in morph_channels.iter().filter(|ch| ch.skeletons.contains(&s)) {
                channel_count += 1;
                accessors.extend_from_slice(&ch.accessors);
                if let Some(first) = ch.curves.first() {
                    if !interpolations.contains(&first.interpolation) {
                        interpolations.push(first.interpolation);
                    }
                }
                raw.curves.extend(ch.curves.iter().cloned());
            }
            if channel_count == 0 {
                continue;
            }
            let clip = raw
                .build(skeleton.skeleton.joint_count())
                .map_err(|source| ImportError::Animation { animation: a, name: name.clone(), source })?;
            // Each distinct accessor once (samplers often share an input accessor).
            accessors.sort_unstable();
            accessors.dedup();
            let source_accessor_bytes = accessors.iter().map(|&(_, bytes)| bytes).sum();
            out.push(ImportedClip { name: name.clone(), animation_index: a, skeleton: s, clip, channel_count, interpolations, source_accessor_bytes });
        }
    }
    Ok(out)
}
