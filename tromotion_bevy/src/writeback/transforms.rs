//! [`WritebackMode::Transforms`](crate::WritebackMode::Transforms): every
//! joint's local `Transform` before propagation, as bevy_animation does
//! (Bevy recomputes the hierarchy); in `GlobalTransforms` mode the same for
//! sockets, so what hangs on them follows.

use super::{must_write, WriteJointTransform};
use crate::animator::{JointOf, TroMotionAnimator};
use crate::runtime::TroMotionRuntime;
use bevy::ecs::prelude::*;
use bevy::prelude::Transform;

/// Joint `Transform`s from the local pose, in parallel over the marked
/// joints; only changed values are written.
pub fn write_joint_transforms(characters: Query<(Ref<TroMotionAnimator>, Ref<TroMotionRuntime>)>, mut joints: Query<(&JointOf, &mut Transform), With<WriteJointTransform>>) {
    joints.par_iter_mut().for_each(|(of, mut transform)| {
        let Ok((animator, runtime)) = characters.get(of.character) else { return };
        if !must_write(&animator, &runtime, false) {
            return;
        }
        let Some(pose) = runtime.local_pose().get(of.joint as usize) else { return };
        transform.set_if_neq(Transform { translation: pose.translation, rotation: pose.rotation, scale: pose.scale });
    });
}
