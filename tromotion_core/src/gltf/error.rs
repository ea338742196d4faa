//! Import errors and warnings.

use crate::{ClipError, SkeletonError, SkinnedVerticesError};
use std::path::PathBuf;

/// Why a glTF file could not be imported. Every variant names the offending
/// element by its glTF index so it can be found in the file.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The file could not be read.
    #[error("cannot read '{path}': {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is larger than [`super::ImportOptions::max_file_bytes`]. Raise the
    /// limit if the file is genuine.
    #[error("'{path}' is {size} bytes, larger than the {limit}-byte limit (raise ImportOptions::max_file_bytes if the file is genuine)")]
    TooLarge {
        /// The file (or `<memory>`).
        path: PathBuf,
        /// Its size.
        size: u64,
        /// The limit.
        limit: u64,
    },
    /// The file is not valid glTF 2.0 (truncated or malformed GLB container,
    /// invalid JSON, an index that points nowhere, an unsupported required
    /// extension, a missing or short buffer).
    #[error("cannot parse the glTF: {0}")]
    Gltf(#[from] ::gltf::Error),
    /// An external buffer could not be read by the caller's resolver.
    #[error("cannot read external buffer '{uri}': {reason}")]
    ExternalBuffer {
        /// The URI as written in the file.
        uri: String,
        /// Why.
        reason: String,
    },
    /// A quantised GLB cannot be rewritten with float attributes
    /// ([`super::dequantize_glb`]); re-export it without KHR_mesh_quantization.
    #[error("cannot rewrite the quantised file with float attributes: {reason}")]
    Dequantize {
        /// Why.
        reason: String,
    },
    /// An accessor cannot be read as required (out of its buffer, wrong type, …).
    #[error("accessor {accessor}: {reason}")]
    Accessor {
        /// The accessor index.
        accessor: usize,
        /// What is wrong.
        reason: String,
    },
    /// A node is listed as the child of two nodes; the node tree must be a forest.
    #[error("node {node} is a child of both node {first_parent} and node {second_parent}; a node can have only one parent")]
    NodeHasTwoParents {
        /// The node.
        node: usize,
        /// One parent.
        first_parent: usize,
        /// The other parent.
        second_parent: usize,
    },
    /// The node tree contains a cycle.
    #[error("the node hierarchy has a cycle through node {node}; glTF node trees must be acyclic")]
    CyclicHierarchy {
        /// A node on the cycle.
        node: usize,
    },
    /// A skin lists no joints.
    #[error("skin {skin} has no joints")]
    EmptySkin {
        /// The skin index.
        skin: usize,
    },
    /// A skin's inverse bind matrices do not match its joints.
    #[error("skin {skin} has {matrices} inverse bind matrices for {joints} joints")]
    InverseBindCount {
        /// The skin index.
        skin: usize,
        /// Matrices found.
        matrices: usize,
        /// Joints in the skin.
        joints: usize,
    },
    /// The joints of a skin do not form a valid skeleton.
    #[error("skin {skin}: {source}")]
    Skeleton {
        /// The skin index.
        skin: usize,
        /// The validation error.
        source: SkeletonError,
    },
    /// An animation channel is inconsistent (input/output counts, types).
    #[error("animation {animation} ('{name}') channel {channel}: {reason}")]
    Channel {
        /// The animation index.
        animation: usize,
        /// Its name.
        name: String,
        /// The channel index.
        channel: usize,
        /// What is wrong.
        reason: String,
    },
    /// An animation's keys are invalid (NaN/inf, not increasing, …).
    #[error("animation {animation} ('{name}'): {source}")]
    Animation {
        /// The animation index.
        animation: usize,
        /// Its name.
        name: String,
        /// The validation error.
        source: ClipError,
    },
    /// A skinned vertex refers to a joint the skin does not have.
    #[error("mesh {mesh} primitive {primitive}: vertex {vertex} uses joint {joint}, but skin {skin} has {joint_count} joints (valid: 0..{joint_count})")]
    JointIndexOutOfRange {
        /// The mesh index.
        mesh: usize,
        /// The primitive index.
        primitive: usize,
        /// The vertex.
        vertex: usize,
        /// The joint index found.
        joint: usize,
        /// The skin index.
        skin: usize,
        /// Joints in the skin.
        joint_count: usize,
    },
    /// Skinned vertex data is invalid (lengths, NaN, negative weights).
    #[error("mesh {mesh} primitive {primitive}: {source}")]
    Mesh {
        /// The mesh index.
        mesh: usize,
        /// The primitive index.
        primitive: usize,
        /// The validation error.
        source: SkinnedVerticesError,
    },
}

/// Something the importer skipped or changed, reported instead of silently
/// mis-applied.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ImportWarning {
    /// A channel animates a node that belongs to no skeleton; it is not imported.
    ChannelOnNonJointNode {
        /// The animation index.
        animation: usize,
        /// The channel index.
        channel: usize,
        /// The target node.
        node: usize,
        /// The node's name.
        node_name: String,
    },
    /// A channel animates morph target weights on a node TroMotion cannot
    /// attach them to (see `reason`), so it is not imported. Weights of a
    /// skinned mesh, or of a mesh below a skeleton joint, become the clip's
    /// morph curves.
    MorphWeightsChannel {
        /// The animation index.
        animation: usize,
        /// The channel index.
        channel: usize,
        /// The target node.
        node: usize,
        /// Why it was skipped.
        reason: &'static str,
    },
    /// Two nodes share a name; the later one was renamed for the skeleton.
    DuplicateNodeName {
        /// The node index.
        node: usize,
        /// The original name.
        name: String,
        /// The name used.
        renamed: String,
    },
    /// A skinned primitive lacks POSITION, JOINTS_0 or WEIGHTS_0 and was skipped.
    IncompleteSkinnedPrimitive {
        /// The mesh index.
        mesh: usize,
        /// The primitive index.
        primitive: usize,
        /// The missing attribute.
        missing: &'static str,
    },
    /// Vertices whose weights were all zero got full weight on their first joint
    /// (what three.js does).
    ZeroWeights {
        /// The mesh index.
        mesh: usize,
        /// The primitive index.
        primitive: usize,
        /// How many vertices.
        vertices: usize,
    },
    /// JOINTS_1/WEIGHTS_1 (influences 5-8) are ignored: 4 influences are used.
    ExtraInfluencesIgnored {
        /// The mesh index.
        mesh: usize,
        /// The primitive index.
        primitive: usize,
    },
    /// The primitive's morph targets could not be imported (see `reason`);
    /// it is skinned without them.
    MorphTargetsIgnored {
        /// The mesh index.
        mesh: usize,
        /// The primitive index.
        primitive: usize,
        /// Why.
        reason: String,
    },
}

impl ImportWarning {
    /// The warnings as lines for a log: each as it is, except that the
    /// morph-weight channels and morph-target primitives (one per channel and
    /// primitive: a character with facial animation has dozens) are
    /// summarised in one line each.
    pub fn summarize(warnings: &[ImportWarning]) -> Vec<String> {
        let mut lines = Vec::new();
        let (mut channels, mut animations, mut nodes) = (0usize, Vec::new(), Vec::new());
        let mut primitives = 0usize;
        for w in warnings {
            match w {
                ImportWarning::MorphWeightsChannel { animation, node, .. } => {
                    channels += 1;
                    if !animations.contains(animation) {
                        animations.push(*animation);
                    }
                    if !nodes.contains(node) {
                        nodes.push(*node);
                    }
                }
                ImportWarning::MorphTargetsIgnored { .. } => primitives += 1,
                other => lines.push(other.to_string()),
            }
        }
        let list = |v: &[usize]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", ");
        if channels == 1 {
            lines.extend(warnings.iter().filter(|w| matches!(w, ImportWarning::MorphWeightsChannel { .. })).map(|w| w.to_string()));
        } else if channels > 1 {
            lines.push(format!(
                "{channels} channels animate morph weights that cannot be attached (animations {}; nodes {}): skipped",
                list(&animations),
                list(&nodes)
            ));
        }
        if primitives == 1 {
            lines.extend(warnings.iter().filter(|w| matches!(w, ImportWarning::MorphTargetsIgnored { .. })).map(|w| w.to_string()));
        } else if primitives > 1 {
            lines.push(format!("{primitives} mesh primitives have morph targets that cannot be imported; skinned without them"));
        }
        lines
    }
}

impl core::fmt::Display for ImportWarning {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ImportWarning::ChannelOnNonJointNode { animation, channel, node, node_name } => write!(f, "animation {animation} channel {channel} targets node {node} ('{node_name}'), which is not part of any skin; skipped"),
            ImportWarning::MorphWeightsChannel { animation, channel, node, reason } => write!(f, "animation {animation} channel {channel} animates morph weights of node {node}, but {reason}; skipped"),
            ImportWarning::DuplicateNodeName { node, name, renamed } => write!(f, "node {node} repeats the name '{name}'; renamed to '{renamed}'"),
            ImportWarning::IncompleteSkinnedPrimitive { mesh, primitive, missing } => write!(f, "mesh {mesh} primitive {primitive} is skinned but has no {missing}; skipped"),
            ImportWarning::ZeroWeights { mesh, primitive, vertices } => write!(f, "mesh {mesh} primitive {primitive}: {vertices} vertices had all-zero weights; bound to their first joint"),
            ImportWarning::ExtraInfluencesIgnored { mesh, primitive } => write!(f, "mesh {mesh} primitive {primitive}: JOINTS_1/WEIGHTS_1 ignored (4 influences are used)"),
            ImportWarning::MorphTargetsIgnored { mesh, primitive, reason } => write!(f, "mesh {mesh} primitive {primitive}: morph targets not imported ({reason})"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morph_warnings_are_summarised_in_one_line_each_and_others_kept() {
        let mut w: Vec<ImportWarning> = (0..14).map(|c| ImportWarning::MorphWeightsChannel { animation: c % 3, channel: c, node: 7 + c % 2, reason: "the node has no mesh" }).collect();
        w.push(ImportWarning::ZeroWeights { mesh: 0, primitive: 1, vertices: 3 });
        w.push(ImportWarning::MorphTargetsIgnored { mesh: 0, primitive: 0, reason: "x".into() });
        w.push(ImportWarning::MorphTargetsIgnored { mesh: 1, primitive: 0, reason: "y".into() });
        let lines = ImportWarning::summarize(&w);
        assert_eq!(lines.len(), 3, "{lines:?}");
        assert_eq!(lines[0], "mesh 0 primitive 1: 3 vertices had all-zero weights; bound to their first joint");
        assert_eq!(lines[1], "14 channels animate morph weights that cannot be attached (animations 0, 1, 2; nodes 7, 8): skipped");
        assert_eq!(lines[2], "2 mesh primitives have morph targets that cannot be imported; skinned without them");
        // A single one reads as before.
        let one = [ImportWarning::MorphWeightsChannel { animation: 0, channel: 2, node: 5, reason: "the node has no mesh" }];
        assert_eq!(ImportWarning::summarize(&one), [one[0].to_string()]);
        assert!(ImportWarning::summarize(&[]).is_empty());
    }
}
