//! Applying IK corrections to a local pose and refreshing model matrices.

use super::IkError;
use crate::math::MathBackend;
use crate::skeleton::{Skeleton, NO_PARENT};
use crate::transform::JointTransform;

/// Multiplies a local-space correction onto a joint's local rotation:
/// `rotation = normalize(rotation * correction)`. Model matrices of the joint
/// and its descendants are stale afterwards: refresh them with
/// [`update_model_subtree`] (or a [`LocalToModelJob`](crate::LocalToModelJob)).
///
/// Does nothing when `joint` is out of range (the jobs that produce
/// corrections validate their joints).
#[inline]
pub fn apply_correction<M: MathBackend>(pose: &mut [JointTransform<M>], joint: usize, correction: M::Quat) {
    if let Some(local) = pose.get_mut(joint) {
        local.rotation = M::quat_normalize(M::quat_mul(local.rotation, correction));
    }
}

/// Applies a [`TwoBoneIkJob`](super::TwoBoneIkJob)'s corrections to the local
/// pose (`joints` = `[start, mid, end]` indices, as passed to the job via
/// their model matrices) and recomputes the model matrices of the start
/// joint's subtree, so `model` is up to date for the next IK job or for
/// skinning. `model` must hold the model matrices of `pose` (the start
/// joint's parent is read from it).
///
/// Errors when a buffer does not match the skeleton, an index is out of
/// range or the joints are not one chain (mid below start, end below mid).
pub fn apply_two_bone<M: MathBackend>(
    skeleton: &Skeleton<M>,
    pose: &mut [JointTransform<M>],
    model: &mut [M::Mat4],
    joints: [usize; 3],
    start_correction: M::Quat,
    mid_correction: M::Quat,
) -> Result<(), IkError> {
    check_buffers(skeleton, pose.len(), model.len())?;
    let [start, mid, end] = joints;
    for joint in joints {
        if joint >= skeleton.joint_count() {
            return Err(IkError::JointOutOfRange { joint, joint_count: skeleton.joint_count() });
        }
    }
    for (joint, ancestor) in [(mid, start), (end, mid)] {
        if joint == ancestor || !skeleton.is_descendant_of(joint, ancestor) {
            return Err(IkError::NotDescendant { joint, ancestor });
        }
    }
    apply_correction(pose, start, start_correction);
    apply_correction(pose, mid, mid_correction);
    update_subtree_unchecked(skeleton.parents(), pose, model, start);
    Ok(())
}

/// Recomputes the model matrices of `root` and every joint below it from the
/// local pose, leaving the others untouched (`model` must already hold the
/// parent of `root`). Same products as
/// [`LocalToModelJob`](crate::LocalToModelJob), so the results are
/// identical; the cost is the subtree's joints plus an ancestor walk for the
/// joints after `root`, which stops at the first index below `root`.
pub fn update_model_subtree<M: MathBackend>(skeleton: &Skeleton<M>, pose: &[JointTransform<M>], model: &mut [M::Mat4], root: usize) -> Result<(), IkError> {
    check_buffers(skeleton, pose.len(), model.len())?;
    if root >= skeleton.joint_count() {
        return Err(IkError::JointOutOfRange { joint: root, joint_count: skeleton.joint_count() });
    }
    update_subtree_unchecked(skeleton.parents(), pose, model, root);
    Ok(())
}

fn check_buffers<M: MathBackend>(skeleton: &Skeleton<M>, pose: usize, model: usize) -> Result<(), IkError> {
    let n = skeleton.joint_count();
    if pose != n {
        return Err(IkError::LengthMismatch { what: "local pose", actual: pose, expected: n });
    }
    if model != n {
        return Err(IkError::LengthMismatch { what: "model matrices", actual: model, expected: n });
    }
    Ok(())
}

#[inline]
fn local_to_model<M: MathBackend>(parents: &[u16], pose: &[JointTransform<M>], model: &mut [M::Mat4], joint: usize) {
    let local = &pose[joint];
    let parent = parents[joint];
    model[joint] = if parent == NO_PARENT {
        local.to_matrix()
    } else {
        M::mat4_mul_trs(&model[parent as usize], local.translation, local.rotation, local.scale)
    };
}

fn update_subtree_unchecked<M: MathBackend>(parents: &[u16], pose: &[JointTransform<M>], model: &mut [M::Mat4], root: usize) {
    local_to_model(parents, pose, model, root);
    // Parents come first, so descendants of `root` have larger indices and
    // their ancestor lines reach `root` before dropping below it.
    for joint in root + 1..parents.len() {
        let mut p = parents[joint];
        while p != NO_PARENT && p as usize > root {
            p = parents[p as usize];
        }
        if p as usize == root && p != NO_PARENT {
            local_to_model(parents, pose, model, joint);
        }
    }
}
