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
    let mut out = Vec::new();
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
        // Skeleton order: skin order, each node preceded by its (not yet
        // emitted) ancestors, so parents come first and joints keep skin order
        // whenever the skin already lists parents first.
        let mut order: Vec<usize> = Vec::with_capacity(joints.len());
        let mut index_of: HashMap<usize, usize> = HashMap::new();
        for &joint in &joints {
            let mut chain = Vec::new();
            let mut j = Some(joint);
            while let Some(node) = j {
                if index_of.contains_key(&node) || chain.contains(&node) {
                    break;
                }
                chain.push(node);
                j = nodes.parents[node];
            }
            for &node in chain.iter().rev() {
                index_of.insert(node, order.len());
                order.push(node);
            }
        }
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

const IDENTITY: [f32; 16] = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
