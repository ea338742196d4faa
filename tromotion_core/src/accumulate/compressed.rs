//! [`accumulate_compressed`]: the compressed sibling of
//! [`super::accumulate_clip`], putting a [`CompressedClip`] straight into an
//! accumulator four tracks at a time (the state machine's evaluation of
//! compressed clips).

use super::kernel::{Acc, JointWeight, TrackBits};
use crate::clip::TrackProperty;
use crate::compress::{CompressedClip, FramePair};
use crate::math::MathBackend;
use crate::transform::JointTransform;

/// Which properties of each joint a compressed clip stores (bit 1
/// translation, 2 rotation, 4 scale), animated or constant, for
/// `joint_count` joints; the others are the rest pose (the identity for an
/// additive clip).
pub(crate) fn compressed_track_bits(clip: &CompressedClip, joint_count: usize) -> Vec<u8> {
    let mut bits = vec![0u8; joint_count];
    let bit = |p: TrackProperty| match p {
        TrackProperty::Translation => 1u8,
        TrackProperty::Rotation => 2,
        TrackProperty::Scale => 4,
    };
    for c in &clip.constants {
        if let Some(b) = bits.get_mut(c.joint as usize) {
            *b |= bit(c.property);
        }
    }
    for k in 0..clip.animated_track_count() {
        let t = clip.track(k);
        if let Some(b) = bits.get_mut(t.joint as usize) {
            *b |= bit(t.property);
        }
    }
    for t in clip.splines.iter().flat_map(|s| s.tracks.iter()) {
        if let Some(b) = bits.get_mut(t.joint as usize) {
            *b |= bit(t.property);
        }
    }
    bits
}

/// Puts `clip` at clip-local time `time` into `target` with the rules of
/// [`super::accumulate_clip`] (joint `j` with weight `weight ×
/// joints.at(j)`, joints of weight 0 not sampled, rest-pose defaults for
/// what the clip does not store, the joint `capture` returned instead of
/// put). `bits` must come from [`compressed_track_bits`]. A group of four
/// tracks none of whose joints is wanted (a masked-out limb) is not decoded.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn accumulate_compressed<M: MathBackend, W: JointWeight, B: TrackBits, const MODE: u8>(
    rest: &[JointTransform<M>],
    clip: &CompressedClip,
    bits: B,
    time: f32,
    weight: f32,
    joints: W,
    capture: Option<usize>,
    target: &mut Acc<'_, M, MODE>,
) -> Option<JointTransform<M>> {
    super::kernel::put_untracked_joints(rest, clip.additive, bits, weight, joints, capture, target);
    let default = |r: &JointTransform<M>| if clip.additive { JointTransform::identity() } else { *r };
    let mut captured = capture.and_then(|j| rest.get(j)).map(default);
    let wanted = |joint: usize| capture == Some(joint) || weight * joints.at(joint) > 0.0;
    // Each stored value of joint `j`: into the captured joint, or weighted into the target.
    clip.put_stored_values::<M>(time, wanted, |joint, property, [x, y, z, w]| {
        let j = joint as usize;
        match (capture == Some(j), captured.as_mut()) {
            (true, Some(t)) => match property {
                TrackProperty::Translation => t.translation = M::vec3(x, y, z),
                TrackProperty::Rotation => t.rotation = M::quat(x, y, z, w),
                TrackProperty::Scale => t.scale = M::vec3(x, y, z),
            },
            _ => {
                let jw = weight * joints.at(j);
                if jw > 0.0 {
                    match property {
                        TrackProperty::Translation => target.put_translation(j, jw, M::vec3(x, y, z)),
                        TrackProperty::Rotation => target.put_rotation(j, jw, M::quat(x, y, z, w)),
                        TrackProperty::Scale => target.put_scale(j, jw, M::vec3(x, y, z)),
                    }
                }
            }
        }
    });
    if clip.groups.is_empty() {
        return captured;
    }
    let frames = FramePair::new(clip, time);
    let [rotation_groups, translation_groups, _] = clip.group_counts();
    for (g, group) in clip.groups.iter().enumerate() {
        let lanes = &group.joints[..group.lanes as usize];
        if !lanes.iter().any(|&j| wanted(j as usize)) {
            continue;
        }
        if g < rotation_groups {
            let [x, y, z, w] = frames.rotations::<M>(g).map(|c| c.to_array());
            for (l, &joint) in lanes.iter().enumerate() {
                let (j, q) = (joint as usize, M::quat(x[l], y[l], z[l], w[l]));
                match (capture == Some(j), captured.as_mut()) {
                    (true, Some(t)) => t.rotation = q,
                    _ => {
                        let jw = weight * joints.at(j);
                        if jw > 0.0 {
                            target.put_rotation(j, jw, q);
                        }
                    }
                }
            }
        } else {
            let translation = g < rotation_groups + translation_groups;
            let [x, y, z] = frames.vectors(g).map(|c| c.to_array());
            for (l, &joint) in lanes.iter().enumerate() {
                let (j, v) = (joint as usize, M::vec3(x[l], y[l], z[l]));
                match (capture == Some(j), captured.as_mut()) {
                    (true, Some(t)) if translation => t.translation = v,
                    (true, Some(t)) => t.scale = v,
                    _ => {
                        let jw = weight * joints.at(j);
                        if jw > 0.0 {
                            if translation {
                                target.put_translation(j, jw, v);
                            } else {
                                target.put_scale(j, jw, v);
                            }
                        }
                    }
                }
            }
        }
    }
    captured
}
