//! Evaluates a whole imported glTF scene at a clip time: every skeleton's pose
//! (sampled where the clip animates it, rest pose otherwise), joint world and
//! skinning matrices in skin order, every node's world matrix and the skinned
//! vertices of every skinned primitive. The reference test compares this
//! against the independent implementation in `../shared/reference/`.

use super::{GltfImport, ImportedSkeleton};
use crate::compress::{CompressedClip, CompressedSamplingJob};
use crate::local_to_model::LocalToModelJob;
use crate::math::{GlamBackend, MathBackend};
use crate::sampling::{JobError, LoopMode, SamplingContext, SamplingJob};
use crate::skinning::{CpuSkinningJob, SkinningMatricesJob};
use crate::transform::JointTransform;

/// One skin's matrices, in skin joint order.
#[derive(Clone, Debug)]
pub struct SkinMatrices<M: MathBackend = GlamBackend> {
    /// World (scene-root space) matrix of each skin joint.
    pub joint_world: Vec<M::Mat4>,
    /// `joint_world * inverse_bind` of each skin joint.
    pub skinning: Vec<M::Mat4>,
}

/// The scene at one clip time.
#[derive(Clone, Debug)]
pub struct Evaluation<M: MathBackend = GlamBackend> {
    /// Per glTF skin (same order as `GltfImport::skeletons`).
    pub skins: Vec<SkinMatrices<M>>,
    /// World matrix of every glTF node.
    pub node_world: Vec<M::Mat4>,
    /// Skinned positions of every `GltfImport::meshes` entry, scene-root space.
    pub positions: Vec<Vec<M::Vec3>>,
    /// Skinned normals of every mesh entry (empty when the mesh has none).
    pub normals: Vec<Vec<M::Vec3>>,
    /// Morph target weights of every mesh entry at this time (the clip's
    /// morph curves, else the mesh's defaults; empty without targets).
    pub morph_weights: Vec<Vec<f32>>,
}

/// Buffers for evaluating one imported scene repeatedly.
pub struct SceneEvaluator<'a, M: MathBackend = GlamBackend> {
    import: &'a GltfImport<M>,
    contexts: Vec<SamplingContext>,
    poses: Vec<Vec<JointTransform<M>>>,
    models: Vec<Vec<M::Mat4>>,
    skinning: Vec<Vec<M::Mat4>>,
    /// Compressed forms of `import.clips`, index for index (`None`: sample exactly).
    compressed: Option<&'a [Option<CompressedClip>]>,
    /// Skin meshes with their morph targets applied.
    apply_morph_targets: bool,
}

impl<'a, M: MathBackend> SceneEvaluator<'a, M> {
    /// Allocates buffers for every skeleton of `import`.
    pub fn new(import: &'a GltfImport<M>) -> Self {
        let n = |s: &ImportedSkeleton<M>| s.skeleton.joint_count();
        Self {
            import,
            contexts: import.skeletons.iter().map(|_| SamplingContext::new(0)).collect(),
            poses: import.skeletons.iter().map(|s| s.skeleton.rest_pose().to_vec()).collect(),
            models: import.skeletons.iter().map(|s| vec![M::mat4_identity(); n(s)]).collect(),
            skinning: import.skeletons.iter().map(|s| vec![M::mat4_identity(); n(s)]).collect(),
            compressed: None,
            apply_morph_targets: false,
        }
    }

    /// Applies morph targets before skinning (off by default: the reference
    /// files skin base positions only).
    pub fn applying_morph_targets(mut self) -> Self {
        self.apply_morph_targets = true;
        self
    }

    /// Like [`SceneEvaluator::new`], but samples each clip through its
    /// compressed form where `compressed[i]` (for `import.clips[i]`) is
    /// `Some` (what `tromotion sample --compressed` does).
    pub fn with_compressed(import: &'a GltfImport<M>, compressed: &'a [Option<CompressedClip>]) -> Self {
        Self { compressed: Some(compressed), ..Self::new(import) }
    }

    /// Evaluates the scene with clip `clip` (by name; `None` = rest pose) at
    /// clip-local time `clip_time` seconds.
    pub fn evaluate(&mut self, clip: Option<&str>, clip_time: f32) -> Result<Evaluation<M>, JobError> {
        let import = self.import;
        let mut out = Evaluation { skins: Vec::new(), node_world: Vec::new(), positions: Vec::new(), normals: Vec::new(), morph_weights: Vec::new() };
        for (s, imported) in import.skeletons.iter().enumerate() {
            let skeleton = &imported.skeleton;
            let found = clip.and_then(|name| import.clips.iter().position(|c| c.skeleton == s && c.name == name));
            let compressed = found.and_then(|i| self.compressed.and_then(|all| all.get(i)).and_then(Option::as_ref));
            match (found.map(|i| &import.clips[i]), compressed) {
                (Some(_), Some(c)) => CompressedSamplingJob { skeleton, clip: c, time_seconds: clip_time, loop_mode: LoopMode::Once, output: &mut self.poses[s] }.run()?,
                (Some(c), None) => SamplingJob {
                    skeleton,
                    clip: &c.clip,
                    time_seconds: clip_time,
                    loop_mode: LoopMode::Once,
                    context: &mut self.contexts[s],
                    output: &mut self.poses[s],
                }
                .run()?,
                (None, _) => self.poses[s].copy_from_slice(skeleton.rest_pose()),
            }
            LocalToModelJob { skeleton, input: &self.poses[s], output: &mut self.models[s] }.run()?;
            SkinningMatricesJob { skeleton, local_to_model: &self.models[s], output: &mut self.skinning[s] }.run()?;
            out.skins.push(SkinMatrices {
                joint_world: imported.skin_joints.iter().map(|&j| self.models[s][j as usize]).collect(),
                skinning: imported.skin_joints.iter().map(|&j| self.skinning[s][j as usize]).collect(),
            });
        }
        out.node_world = self.node_worlds();
        for mesh in &import.meshes {
            let n = mesh.mesh.vertex_count();
            let zero = M::vec3(0.0, 0.0, 0.0);
            let mut positions = vec![zero; n];
            let mut normals = vec![zero; if mesh.mesh.normals().is_some() { n } else { 0 }];
            // Morph weights: the clip's curves where it has them, else the mesh's defaults.
            let weights: Vec<f32> = match &mesh.morph_targets {
                Some(targets) => {
                    let playing = clip.and_then(|name| import.clips.iter().find(|c| c.skeleton == mesh.skeleton && c.name == name));
                    let t = playing.map_or(0.0, |c| LoopMode::Once.clip_time(clip_time, c.clip.duration_seconds()));
                    targets
                        .names()
                        .iter()
                        .zip(targets.default_weights())
                        .map(|(target, &default)| {
                            let curve = playing.and_then(|c| c.clip.curve_index(&crate::morph_curve_name(&mesh.node_name, target)).map(|i| &c.clip.curves()[i]));
                            curve.map_or(default, |curve| curve.sample(t))
                        })
                        .collect()
                }
                None => Vec::new(),
            };
            match (&mesh.morph_targets, self.apply_morph_targets) {
                (Some(targets), true) => crate::MorphedSkinningJob {
                    skinning_matrices: &self.skinning[mesh.skeleton],
                    mesh: &mesh.mesh,
                    targets,
                    weights: &weights,
                    out_positions: &mut positions,
                    out_normals: Some(&mut normals),
                }
                .run()?,
                _ => CpuSkinningJob {
                    skinning_matrices: &self.skinning[mesh.skeleton],
                    mesh: &mesh.mesh,
                    out_positions: &mut positions,
                    out_normals: Some(&mut normals),
                }
                .run()?,
            }
            out.positions.push(positions);
            out.normals.push(normals);
            out.morph_weights.push(weights);
        }
        Ok(out)
    }

    /// World matrix of every node: animated locals for skeleton joints (the
    /// first skeleton containing the node), rest locals elsewhere.
    fn node_worlds(&self) -> Vec<M::Mat4> {
        let nodes = &self.import.nodes;
        let mut local: Vec<M::Mat4> = nodes.iter().map(|n| JointTransform::<M>::from_arrays(n.translation, n.rotation, n.scale).to_matrix()).collect();
        for (s, imported) in self.import.skeletons.iter().enumerate().rev() {
            for (j, &node) in imported.joint_nodes.iter().enumerate() {
                local[node] = self.poses[s][j].to_matrix();
            }
        }
        let mut world: Vec<Option<M::Mat4>> = vec![None; nodes.len()];
        for start in 0..nodes.len() {
            // Walk up to the first node with a known world matrix, then down.
            let mut chain = vec![start];
            while let Some(p) = nodes[*chain.last().unwrap_or(&start)].parent {
                if world[p].is_some() {
                    break;
                }
                chain.push(p);
            }
            for &node in chain.iter().rev() {
                if world[node].is_some() {
                    continue;
                }
                let parent = nodes[node].parent.and_then(|p| world[p]).unwrap_or_else(M::mat4_identity);
                world[node] = Some(M::mat4_mul(&parent, &local[node]));
            }
        }
        world.into_iter().map(|w| w.unwrap_or_else(M::mat4_identity)).collect()
    }
}
