//! The node tree and skins → skeletons.

use super::accessor::{read_checked, Buffers};
use super::{ImportError, ImportWarning, ImportedSkeleton};
use crate::math::MathBackend;
use crate::{RawJoint, RawSkeleton, JointTransform};
use ::gltf::accessor::{DataType, Dimensions};
use ::gltf::Document;
use std::collections::HashMap;

/// Parent and local rest transform of every node.
pub(crate) struct NodeTree {
    pub parents: Vec<Option<usize>>,
    pub names: Vec<String>,
    /// Local (translation, rotation xyzw, scale).
    pub locals: Vec<([f32; 3], [f32; 4], [f32; 3])>,
}

impl NodeTree {
    pub fn new(document: &Document) -> Result<Self, ImportError> {
        let n = document.nodes().len();
        let mut parents = vec![None; n];
        for node in document.nodes() {
            for child in node.children() {
                let c = child.index();
                // Checked first: a self-child that also has a parent is a cycle.
                if c == node.index() {
                    return Err(ImportError::CyclicHierarchy { node: c });
                }
                if let Some(first) = parents[c] {
                    return Err(ImportError::NodeHasTwoParents { node: c, first_parent: first, second_parent: node.index() });
                }
                parents[c] = Some(node.index());
            }
        }
        // With one parent per node, a cycle means walking up never ends.
        for start in 0..n {
            let mut j = start;
            let mut steps = 0;
            while let Some(p) = parents[j] {
                j = p;
                steps += 1;
                if steps > n {
                    return Err(ImportError::CyclicHierarchy { node: start });
                }
            }
        }
        let names = document.nodes().map(|node| node.name().map_or_else(|| format!("node_{}", node.index()), str::to_owned)).collect();
        let locals = document.nodes().map(|node| node.transform().decomposed()).collect();
        Ok(Self { parents, names, locals })
    }
}

pub(crate) fn import_skeletons<M: MathBackend>(
    document: &Document,
    buffers: Buffers,
    nodes: &NodeTree,
    warnings: &mut Vec<ImportWarning>,
) -> Result<Vec<ImportedSkeleton<M>>, ImportError> {
    // Pass 1, per skin: its joints and inverse binds, and the skeleton order
    // (skin order, each node preceded by its not yet emitted ancestors, so
    // parents come first and joints keep skin order whenever the skin lists
    // parents first).
    let mut skins = Vec::new();
    for skin in document.skins() {
        let s = skin.index();
        let joints: Vec<usize> = skin.joints().map(|j| j.index()).collect();
        if joints.is_empty() {
            return Err(ImportError::EmptySkin { skin: s });
        }
        let ibms: Vec<[f32; 16]> = match skin.inverse_bind_matrices() {
            Some(acc) => {
                let flat = read_checked(&acc, buffers, "inverse bind matrices", Dimensions::Mat4, &[DataType::F32])?;
                flat.chunks_exact(16).map(|c| c.try_into().unwrap_or([0.0; 16])).collect()
            }
            None => vec![IDENTITY; joints.len()],
        };
        if ibms.len() != joints.len() {
            return Err(ImportError::InverseBindCount { skin: s, matrices: ibms.len(), joints: joints.len() });
        }
        let mut order: Vec<usize> = Vec::with_capacity(joints.len());
        let mut index_of: HashMap<usize, usize> = HashMap::new();
        for &joint in &joints {
            push_with_ancestors(joint, nodes, &mut order, &mut index_of);
        }
        skins.push((skin, joints, ibms, order, index_of));
    }
    // Animated nodes that are no joint (props, cameras, lights, nodes of a
    // rigid hierarchy) join the skeletons as joints of their own, with their
    // ancestors: those of the skeletons holding their nearest ancestor, else
    // the first skeleton. Their inverse binds are the identity; skinning
    // ignores them, sampling, blending and writeback treat them as joints.
    let mut animated: Vec<usize> = Vec::new();
    for animation in document.as_json().animations.iter() {
        for channel in &animation.channels {
            let node = channel.target.node.value();
            let moves = matches!(channel.target.path, ::gltf::json::validation::Checked::Valid(p) if p != ::gltf::json::animation::Property::MorphTargetWeights);
            if moves && node < nodes.parents.len() && !animated.contains(&node) {
                animated.push(node);
            }
        }
    }
    animated.sort_unstable();
    for node in animated {
        if skins.iter().any(|k| k.4.contains_key(&node)) {
            continue;
        }
        let mut holders: Vec<usize> = Vec::new();
        let mut at = nodes.parents[node];
        while let Some(a) = at {
            holders = skins.iter().enumerate().filter(|(_, k)| k.4.contains_key(&a)).map(|(i, _)| i).collect();
            if !holders.is_empty() {
                break;
            }
            at = nodes.parents[a];
        }
        if holders.is_empty() && !skins.is_empty() {
            holders.push(0);
        }
        for h in holders {
            let (_, _, _, order, index_of) = &mut skins[h];
            push_with_ancestors(node, nodes, order, index_of);
        }
    }
    // Pass 2: the skeletons.
    let mut out = Vec::new();
    for (skin, joints, ibms, order, index_of) in skins {
        let s = skin.index();
        let mut ibm_of: HashMap<usize, [f32; 16]> = HashMap::new();
        for (j, &node) in joints.iter().enumerate() {
            ibm_of.entry(node).or_insert(ibms[j]);
        }
        let mut used_names: HashMap<String, usize> = HashMap::new();
        let mut raw = RawSkeleton::<M>::new();
        for &node in &order {
            let (t, r, sc) = nodes.locals[node];
            let mut name = nodes.names[node].clone();
            if name.is_empty() {
                name = format!("node_{node}");
            }
            if used_names.contains_key(&name) {
                let renamed = format!("{name}#{node}");
                warnings.push(ImportWarning::DuplicateNodeName { node, name: name.clone(), renamed: renamed.clone() });
                name = renamed;
            }
            used_names.insert(name.clone(), node);
            raw.joints.push(RawJoint {
                name,
                parent: nodes.parents[node].and_then(|p| index_of.get(&p).copied()),
                rest: JointTransform::from_arrays(t, r, sc),
                inverse_bind: Some(M::mat4_from_cols_array(ibm_of.get(&node).unwrap_or(&IDENTITY))),
            });
        }
        let skeleton = raw.build().map_err(|source| ImportError::Skeleton { skin: s, source })?;
        // A node listed twice in a skin maps both entries to the same joint.
        let skin_joints = joints.iter().map(|node| index_of[node] as u16).collect();
        out.push(ImportedSkeleton {
            skin_index: s,
            name: skin.name().map_or_else(|| format!("skin_{s}"), str::to_owned),
            skeleton,
            skin_joints,
            joint_nodes: order,
        });
    }
    Ok(out)
}

/// Appends `node` and its ancestors not yet in `order`, parents first.
fn push_with_ancestors(node: usize, nodes: &NodeTree, order: &mut Vec<usize>, index_of: &mut HashMap<usize, usize>) {
    let mut chain = Vec::new();
    let mut j = Some(node);
    while let Some(n) = j {
        if index_of.contains_key(&n) || chain.contains(&n) {
            break;
        }
        chain.push(n);
        j = nodes.parents[n];
    }
    for &n in chain.iter().rev() {
        index_of.insert(n, order.len());
        order.push(n);
    }
}

const IDENTITY: [f32; 16] = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
