//! Baking source clips onto the target skeleton, and translating the joint
//! names of masks (so state machines authored for the source run on the target).

use super::error::RetargetError;
use super::runtime::{affine, map_scale, relative_position, relative_rotation, RetargetJob, RetargetMap, RotationRule, ScaleRule, TranslationRule};
use crate::clip::{Clip, Interpolation, RawClip, RawTrack};
use crate::mask::RawMask;
use crate::math::MathBackend;
use crate::sampling::{LoopMode, SamplingContext, SamplingJob};
use crate::skeleton::Skeleton;
use crate::state_machine::StateMachineDefinition;
use crate::transform::JointTransform;

/// How [`retarget_clip_with`] bakes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BakeOptions {
    /// `None` (default): keep the source key times. A target track fed by a
    /// single source track keeps that track's keys and interpolation (the
    /// retargeting map is linear in a rotation and affine in a translation,
    /// which commutes with STEP, LINEAR and CUBICSPLINE interpolation, so
    /// the baked track equals the retargeted source at every time); a track
    /// fed by several (folded source joints, the top of the translated chain)
    /// is sampled at the union of their key times, LINEAR. `Some(fps)`: every
    /// animated target track is sampled at `fps` frames per second (and at
    /// the clip's end), LINEAR.
    pub fps: Option<f32>,
}

/// Bakes `clip` (of `source`) onto `target` with the default [`BakeOptions`]:
/// a [`RawClip`] with the same name, duration, events, float curves and loop
/// mode. Build it with `target.joint_count()`.
pub fn retarget_clip<M: MathBackend>(map: &RetargetMap<M>, source: &Skeleton<M>, target: &Skeleton<M>, clip: &Clip<M>) -> Result<RawClip<M>, RetargetError> {
    retarget_clip_with(map, source, target, clip, &BakeOptions::default())
}

/// How one target track is produced.
enum Plan {
    /// Map the key values of this source track (an index into the raw clip's tracks).
    JointTransform(usize),
    /// Sample the retargeted pose at these times.
    Resample(Vec<f32>),
}

fn union_times<'a>(tracks: impl Iterator<Item = &'a [f32]>) -> Vec<f32> {
    let mut times: Vec<f32> = tracks.flatten().copied().collect();
    times.sort_by(f32::total_cmp);
    times.dedup();
    times
}

/// [`retarget_clip`] with explicit options.
pub fn retarget_clip_with<M: MathBackend>(
    map: &RetargetMap<M>,
    source: &Skeleton<M>,
    target: &Skeleton<M>,
    clip: &Clip<M>,
    options: &BakeOptions,
) -> Result<RawClip<M>, RetargetError> {
    for (what, expected, actual) in [("source", map.source_joint_count(), source.joint_count()), ("target", map.target_joint_count(), target.joint_count())] {
        if expected != actual {
            return Err(RetargetError::SkeletonMismatch { what, expected, actual });
        }
    }
    if clip.joint_count() != source.joint_count() {
        return Err(RetargetError::ClipMismatch { clip: clip.name().to_owned(), clip_joints: clip.joint_count(), skeleton_joints: source.joint_count() });
    }
    if clip.is_additive() {
        return Err(RetargetError::AdditiveClip { clip: clip.name().to_owned() });
    }
    if let Some(fps) = options.fps {
        // Capped: a huge rate would allocate fps × duration keys per track.
        if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) {
            return Err(RetargetError::BadFrameRate { fps });
        }
    }
    let raw = clip.to_raw();
    let n = source.joint_count();
    let index = |tracks: &[usize]| {
        let mut by_joint = vec![None; n];
        for (i, &j) in tracks.iter().enumerate() {
            by_joint[j] = Some(i);
        }
        by_joint
    };
    let t_of = index(&raw.translations.iter().map(|t| t.joint).collect::<Vec<_>>());
    let r_of = index(&raw.rotations.iter().map(|t| t.joint).collect::<Vec<_>>());
    let s_of = index(&raw.scales.iter().map(|t| t.joint).collect::<Vec<_>>());
    let grid = options.fps.map(|fps| {
        let d = raw.duration_seconds;
        let mut times: Vec<f32> = (0..).map(|k| k as f32 / fps).take_while(|&t| t < d).collect();
        if times.last().is_none_or(|&t| t < d) {
            times.push(d);
        }
        times
    });
    let paths = &map.paths[..];

    // Rotation plans: tracks of every source joint on the joint's paths.
    let mut rotation_plans = Vec::new();
    for (j, rule) in map.joints.iter().enumerate() {
        if rule.rule == RotationRule::Rest {
            continue;
        }
        let feeding: Vec<usize> = rule.up.of(paths).iter().chain(rule.down.of(paths)).filter_map(|&k| r_of[k as usize]).collect();
        let plan = match (&grid, feeding.as_slice()) {
            (_, []) => continue,
            (None, &[track]) => Plan::JointTransform(track),
            (None, _) => Plan::Resample(union_times(feeding.iter().map(|&i| raw.rotations[i].times.as_slice()))),
            (Some(grid), _) => Plan::Resample(grid.clone()),
        };
        rotation_plans.push((j, plan));
    }
    // Scale plans: the source joint's own scale track.
    let mut scale_plans = Vec::new();
    for (j, rule) in map.joints.iter().enumerate() {
        let Some(track) = map.source_joint(j).and_then(|s| s_of[s]) else { continue };
        let plan = match (&grid, rule.scale_rule) {
            (_, ScaleRule::Rest) => continue,
            (None, ScaleRule::Uniform) => Plan::Resample(raw.scales[track].times.clone()),
            (None, _) => Plan::JointTransform(track),
            (Some(grid), _) => Plan::Resample(grid.clone()),
        };
        scale_plans.push((j, plan));
    }
    // Translation plans: the translated chain.
    let mut translation_plans = Vec::new();
    for (d_index, d) in map.displacements.iter().enumerate() {
        // The position depends on every translation on the paths and on the
        // rotations and scales of all but the source joint itself.
        let (up, down) = (d.up.of(paths), d.down.of(paths));
        let feeding_t: Vec<usize> = up.iter().chain(down).filter_map(|&k| t_of[k as usize]).collect();
        let frames = || up.iter().chain(&down[..down.len().saturating_sub(1)]).map(|&k| k as usize);
        let feeding_rs: Vec<&[f32]> = frames()
            .filter_map(|k| r_of[k].map(|i| raw.rotations[i].times.as_slice()))
            .chain(frames().filter_map(|k| s_of[k].map(|i| raw.scales[i].times.as_slice())))
            .collect();
        let plan = match (&grid, feeding_t.as_slice(), feeding_rs.is_empty()) {
            (_, [], true) => continue,
            (None, &[track], true) => Plan::JointTransform(track),
            (None, _, _) => Plan::Resample(union_times(feeding_t.iter().map(|&i| raw.translations[i].times.as_slice()).chain(feeding_rs))),
            (Some(grid), _, _) => Plan::Resample(grid.clone()),
        };
        translation_plans.push((d_index, plan));
    }

    // Sample the retargeted pose once per distinct resample time.
    let resample_times = union_times(rotation_plans.iter().chain(&translation_plans).chain(&scale_plans).filter_map(|(_, p)| match p {
        Plan::Resample(times) => Some(times.as_slice()),
        Plan::JointTransform(_) => None,
    }));
    let mut poses: Vec<Vec<JointTransform<M>>> = Vec::with_capacity(resample_times.len());
    let mut context = SamplingContext::for_clip(clip);
    let mut source_pose = source.rest_pose().to_vec();
    for &t in &resample_times {
        SamplingJob { skeleton: source, clip, time_seconds: t, loop_mode: LoopMode::Once, context: &mut context, output: &mut source_pose }.run()?;
        let mut pose = target.rest_pose().to_vec();
        RetargetJob { map, source_pose: &source_pose, output: &mut pose }.run()?;
        poses.push(pose);
    }
    let pose_at = |t: f32| &poses[resample_times.partition_point(|&x| x < t)];
    let resampled = |joint: usize, times: Vec<f32>, value: &dyn Fn(&JointTransform<M>) -> M::Quat| RawTrack { joint, interpolation: Interpolation::Linear, values: times.iter().map(|&t| value(&pose_at(t)[joint])).collect(), times };

    let mut out = RawClip::new(raw.name.clone(), raw.duration_seconds);
    out.events = raw.events.clone();
    out.curves = raw.curves.clone();
    // Morph curves of a source mesh take the target mesh's name.
    for curve in &mut out.curves {
        for (from, to) in &map.morph_meshes {
            if let Some(target) = curve.name.strip_prefix(&format!("morph:{from}/")) {
                curve.name = crate::morph_curve_name(to, target);
                break;
            }
        }
    }
    out.loop_mode = raw.loop_mode;
    let mut scratch = source.rest_pose().to_vec();
    for (j, plan) in rotation_plans {
        let rule = &map.joints[j];
        out.rotations.push(match plan {
            Plan::Resample(times) => resampled(j, times, &|t| t.rotation),
            Plan::JointTransform(i) => {
                let track = &raw.rotations[i];
                let k = track.joint;
                // Linear in the key value, so tangents map the same way.
                let mut map_value = |v: M::Quat| match rule.rule {
                    RotationRule::Copy => v,
                    RotationRule::Direct => M::quat_mul(M::quat_mul(rule.pre, v), rule.post),
                    _ => {
                        scratch[k].rotation = v;
                        let q = relative_rotation::<M>(&scratch, paths, rule.up, rule.down);
                        scratch[k] = source.rest_pose()[k];
                        M::quat_mul(M::quat_mul(rule.pre, q), rule.post)
                    }
                };
                RawTrack { joint: j, interpolation: track.interpolation, times: track.times.clone(), values: track.values.iter().map(|&v| map_value(v)).collect() }
            }
        });
    }
    for (j, plan) in scale_plans {
        let rule = &map.joints[j];
        out.scales.push(match plan {
            Plan::Resample(times) => {
                let values = times.iter().map(|&t| pose_at(t)[j].scale).collect();
                RawTrack { joint: j, interpolation: Interpolation::Linear, times, values }
            }
            // Copy or per-axis: linear, tangents included.
            Plan::JointTransform(i) => {
                let track = &raw.scales[i];
                RawTrack { joint: j, interpolation: track.interpolation, times: track.times.clone(), values: track.values.iter().map(|&v| map_scale::<M>(rule, v)).collect() }
            }
        });
    }
    for (d_index, plan) in translation_plans {
        let d = &map.displacements[d_index];
        let joint = d.joint as usize;
        out.translations.push(match plan {
            Plan::Resample(times) => {
                let values = times.iter().map(|&t| pose_at(t)[joint].translation).collect();
                RawTrack { joint, interpolation: Interpolation::Linear, times, values }
            }
            Plan::JointTransform(i) => {
                let track = &raw.translations[i];
                let k = track.joint;
                // Affine in the key value: tangents take the linear part only.
                let mut map_value = |v: M::Vec3| match d.rule {
                    TranslationRule::Copy => v,
                    TranslationRule::Affine => affine::<M>(d, v),
                    TranslationRule::Path => {
                        scratch[k].translation = v;
                        let x = relative_position::<M>(&scratch, paths, d.up, d.down);
                        scratch[k] = source.rest_pose()[k];
                        affine::<M>(d, x)
                    }
                };
                let origin = map_value(M::vec3(0.0, 0.0, 0.0));
                let cubic = track.interpolation == Interpolation::CubicSpline;
                let values = track
                    .values
                    .iter()
                    .enumerate()
                    .map(|(vi, &v)| match d.rule {
                        TranslationRule::Copy => v,
                        _ if cubic && vi % 3 != 1 => M::vec3_sub(map_value(v), origin),
                        _ => map_value(v),
                    })
                    .collect();
                RawTrack { joint, interpolation: track.interpolation, times: track.times.clone(), values }
            }
        });
    }
    Ok(out)
}

/// `mask` with its joint names (source joints) replaced by the target joints
/// that follow them ([`RetargetMap::map_joint_name`]). `mask_name` names the
/// mask in errors.
pub fn translate_mask<M: MathBackend>(mask: &RawMask, map: &RetargetMap<M>, mask_name: &str) -> Result<RawMask, RetargetError> {
    let mut out = mask.clone();
    for entry in &mut out.entries {
        entry.joint = map
            .map_joint_name(&entry.joint)
            .ok_or_else(|| RetargetError::UnmappedMaskJoint { mask: mask_name.to_owned(), joint: entry.joint.clone(), mapped: map.mapped_source_names() })?
            .to_owned();
    }
    Ok(out)
}

/// `definition` with every mask's joint names translated to the target (the
/// only joint names a state machine definition holds; clips are matched by
/// name, so bake them with [`retarget_clip`], keeping their names). Compile
/// the result against the target skeleton and the baked clips.
pub fn translate_masks<M: MathBackend>(definition: &StateMachineDefinition, map: &RetargetMap<M>) -> Result<StateMachineDefinition, RetargetError> {
    let mut out = definition.clone();
    for (name, mask) in &mut out.masks {
        *mask = translate_mask(mask, map, name)?;
    }
    Ok(out)
}
