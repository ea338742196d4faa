//! Per-joint shell distances for compression: how far each joint's skinned
//! vertices reach, so a compressed clip's error bound covers the mesh.

use super::GltfImport;
use crate::local_to_model::LocalToModelJob;
use crate::math::MathBackend;
use crate::sampling::JobError;
use crate::skinning::SkinningMatricesJob;

/// For skeleton `skeleton` of `import`: per joint, the largest distance (in
/// rest pose, model space) from the joint to a vertex it influences, or
/// `minimum_m` where that is larger (joints that move no vertex get
/// `minimum_m`). Feed it to [`crate::compress::compress_clip_with_shells`].
pub fn shell_distances<M: MathBackend>(import: &GltfImport<M>, skeleton: usize, minimum_m: f32) -> Result<Vec<f32>, JobError> {
    let Some(imported) = import.skeletons.get(skeleton) else {
        return Err(JobError::LengthMismatch { what: "skeleton index", actual: skeleton, expected: import.skeletons.len() });
    };
    let s = &imported.skeleton;
    let n = s.joint_count();
    let mut model = vec![M::mat4_identity(); n];
    let mut skinning = vec![M::mat4_identity(); n];
    LocalToModelJob { skeleton: s, input: s.rest_pose(), output: &mut model }.run()?;
    SkinningMatricesJob { skeleton: s, local_to_model: &model, output: &mut skinning }.run()?;
    let mut shells = vec![minimum_m; n];
    for mesh in import.meshes.iter().filter(|m| m.skeleton == skeleton) {
        let m = &mesh.mesh;
        for ((p, joints), weights) in m.positions().iter().zip(m.joints()).zip(m.weights()) {
            for (&j, &w) in joints.iter().zip(weights) {
                let j = j as usize;
                if w <= 0.0 || j >= n {
                    continue;
                }
                let bound = M::vec3_to_array(M::mat4_transform_point(&skinning[j], *p));
                let origin = M::mat4_to_cols_array(&model[j]);
                let d = ((bound[0] - origin[12]).powi(2) + (bound[1] - origin[13]).powi(2) + (bound[2] - origin[14]).powi(2)).sqrt();
                if d.is_finite() && d > shells[j] {
                    shells[j] = d;
                }
            }
        }
    }
    Ok(shells)
}
