//! Evaluates a whole imported glTF scene at a clip time: every skeleton's pose
//! (sampled where the clip animates it, rest pose otherwise), joint world and
//! skinning matrices in skin order, every node's world matrix and the skinned
//! vertices of every skinned primitive.

use tromotion_core::glam::{Mat4, Vec3};
use tromotion_core::gltf::GltfImport;
use tromotion_core::{CpuSkinningJob, JobError, LocalToModelJob, LoopMode, SamplingContext, SamplingJob, SkinningMatricesJob, Transform};

/// One skin's matrices, in skin joint order.
#[derive(Clone, Debug, Default)]
pub struct SkinMatrices {
    /// World (scene-root space) matrix of each skin joint.
    pub joint_world: Vec<Mat4>,
    /// `joint_world * inverse_bind` of each skin joint.
    pub skinning: Vec<Mat4>,
}

/// The scene at one clip time.
#[derive(Clone, Debug, Default)]
pub struct Evaluation {
    /// Per glTF skin (same order as `GltfImport::skeletons`).
    pub skins: Vec<SkinMatrices>,
    /// World matrix of every glTF node.
    pub node_world: Vec<Mat4>,
    /// Skinned positions of every `GltfImport::meshes` entry, scene-root space.
    pub positions: Vec<Vec<Vec3>>,
    /// Skinned normals of every mesh entry (empty when the mesh has none).
    pub normals: Vec<Vec<Vec3>>,
}

/// Buffers for evaluating one imported scene repeatedly.
pub struct SceneEvaluator<'a> {
    import: &'a GltfImport,
    contexts: Vec<SamplingContext>,
    poses: Vec<Vec<Transform>>,
    models: Vec<Vec<Mat4>>,
    skinning: Vec<Vec<Mat4>>,
}

impl<'a> SceneEvaluator<'a> {
    /// Allocates buffers for every skeleton of `import`.
    pub fn new(import: &'a GltfImport) -> Self {
        let n = |s: &tromotion_core::gltf::ImportedSkeleton| s.skeleton.joint_count();
        Self {
            import,
            contexts: import.skeletons.iter().map(|_| SamplingContext::new(0)).collect(),
            poses: import.skeletons.iter().map(|s| s.skeleton.rest_pose().to_vec()).collect(),
            models: import.skeletons.iter().map(|s| vec![Mat4::IDENTITY; n(s)]).collect(),
            skinning: import.skeletons.iter().map(|s| vec![Mat4::IDENTITY; n(s)]).collect(),
        }
    }

    /// Evaluates the scene with clip `clip` (by name; `None` = rest pose) at
    /// clip-local time `clip_time` seconds.
    pub fn evaluate(&mut self, clip: Option<&str>, clip_time: f32) -> Result<Evaluation, JobError> {
        let import = self.import;
        let mut out = Evaluation::default();
        for (s, imported) in import.skeletons.iter().enumerate() {
            let skeleton = &imported.skeleton;
            match clip.and_then(|name| import.clip(s, name)) {
                Some(c) => SamplingJob {
                    skeleton,
                    clip: &c.clip,
                    time_seconds: clip_time,
                    loop_mode: LoopMode::Once,
                    context: &mut self.contexts[s],
                    output: &mut self.poses[s],
                }
                .run()?,
                None => self.poses[s].copy_from_slice(skeleton.rest_pose()),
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
            let mut positions = vec![Vec3::ZERO; n];
            let mut normals = vec![Vec3::ZERO; if mesh.mesh.normals().is_some() { n } else { 0 }];
            CpuSkinningJob {
                skinning_matrices: &self.skinning[mesh.skeleton],
                mesh: &mesh.mesh,
                out_positions: &mut positions,
                out_normals: Some(&mut normals),
            }
            .run()?;
            out.positions.push(positions);
            out.normals.push(normals);
        }
        Ok(out)
    }

    /// World matrix of every node: animated locals for skeleton joints (the
    /// first skeleton containing the node), rest locals elsewhere.
    fn node_worlds(&self) -> Vec<Mat4> {
        let nodes = &self.import.nodes;
        let mut local: Vec<Mat4> = nodes
            .iter()
            .map(|n| Transform::<tromotion_core::GlamBackend>::from_arrays(n.translation, n.rotation, n.scale).to_matrix())
            .collect();
        for (s, imported) in self.import.skeletons.iter().enumerate().rev() {
            for (j, &node) in imported.joint_nodes.iter().enumerate() {
                local[node] = self.poses[s][j].to_matrix();
            }
        }
        let mut world: Vec<Option<Mat4>> = vec![None; nodes.len()];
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
                let parent = nodes[node].parent.and_then(|p| world[p]).unwrap_or(Mat4::IDENTITY);
                world[node] = Some(parent * local[node]);
            }
        }
        world.into_iter().map(|w| w.unwrap_or(Mat4::IDENTITY)).collect()
    }
}
