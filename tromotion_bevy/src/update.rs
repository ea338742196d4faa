//! The per-frame update of every character, in parallel across entities:
//! state machine, sampling, blending, local-to-model and the IK post-process
//! ([`crate::ik`]) with the core's allocation-free jobs.

use crate::animator::{RootMotionDelta, TroMotionAnimator, WritebackMode};
use bevy::math::Mat4;
use crate::lod::AnimationLod;
use bevy::ecs::prelude::*;
use bevy::time::Time;
use tromotion_core::{LocalToModelJob, RootMotion, SkinningMatricesJob};

/// Advances and evaluates every bound character (in parallel).
pub(crate) fn update_characters(time: Res<Time>, ground: Option<Res<crate::ik::TroMotionGround>>, mut animators: Query<(&mut TroMotionAnimator, Option<&AnimationLod>, Option<&mut crate::ik::TroMotionIk>)>) {
    let dt = time.delta_secs();
    let ground = ground.as_deref();
    animators.par_iter_mut().for_each(|(mut animator, lod, ik)| {
        let root_motion = animator.root_motion;
        let scale = animator.time_scale;
        let paused = animator.paused;
        let writeback = animator.writeback;
        let Some(b) = animator.bound.as_mut() else { return };
        b.updated = false;
        b.root_delta = RootMotion::identity();
        if paused || !scale.is_finite() {
            return;
        }
        // Level of detail: accumulate time and update every `interval` frames.
        b.pending_dt += dt * scale.max(0.0);
        let interval = lod.map_or(1, |l| l.interval.max(1));
        if lod.is_some_and(|l| l.paused) {
            b.pending_dt = 0.0;
            return;
        }
        if b.countdown > 0 {
            b.countdown -= 1;
            return;
        }
        b.countdown = interval - 1;
        let step = std::mem::take(&mut b.pending_dt);
        b.events.clear();
        b.root_delta = b.instance.update(&b.machine, &b.skeleton, step, &mut b.events);
        if let Err(e) = b.instance.evaluate(&b.machine, &b.skeleton, &mut b.context, &mut b.pose) {
            bevy::log::error!("state machine evaluation failed: {e}");
            return;
        }
        let _ = LocalToModelJob { skeleton: &b.skeleton, input: &b.pose, output: &mut b.model }.run();
        // IK post-process: corrects the pose and the model matrices in place.
        if let Some(mut ik) = ik {
            crate::ik::post_process(&mut ik, b, root_motion, ground);
        }
        if writeback == WritebackMode::SkinMatrices {
            let n = b.skeleton.joint_count();
            b.skinning.resize(n, Mat4::IDENTITY);
            let _ = SkinningMatricesJob { skeleton: &b.skeleton, local_to_model: &b.model, output: &mut b.skinning }.run();
        }
        b.updated = true;
    });
}

/// Moves characters by their root motion (or only reports it).
pub(crate) fn apply_root_motion(mut animators: Query<(&TroMotionAnimator, &mut bevy::prelude::Transform, Option<&mut RootMotionDelta>)>) {
    for (animator, mut transform, report) in &mut animators {
        let Some(b) = animator.bound.as_ref() else { continue };
        if !b.updated {
            continue;
        }
        let delta = b.root_delta;
        if let Some(mut r) = report {
            r.0 = delta;
        }
        if delta == RootMotion::identity() || animator.root_motion != crate::animator::RootMotionTarget::Transform {
            continue;
        }
        // The delta is in the character's frame: rotate it into the parent's.
        let moved = transform.rotation * (transform.scale * delta.translation);
        transform.translation += moved;
        transform.rotation = (transform.rotation * delta.rotation).normalize();
    }
}
