//! [`CompressedSoaSamplingJob`]: a compressed clip sampled into a
//! structure-of-arrays pose.

use super::{soa_block_count, soa_index, SoaTransform};
use crate::clip::TrackProperty;
use crate::compress::{CompressedClip, CompressedSamplingContext, FramePair};
use crate::job_error::JobError;
use crate::loop_mode::LoopMode;
use crate::math::{GlamBackend, MathBackend};
use crate::skeleton::Skeleton;

/// [`crate::CompressedSamplingJob`] writing blocks of four joints: the same
/// pose (rest transforms, or the identity for an additive clip, where the
/// clip stores nothing), each animated group of four tracks interpolated
/// four tracks per instruction and its lanes stored into their joints'
/// blocks. The `context` keeps the two frames last decoded
/// ([`CompressedSamplingContext`]): a sample between the same frames only
/// interpolates, forward or reverse playback decodes one frame when it
/// crosses into the next, and a seek decodes two. Every case is O(1).
///
/// Validation ([`CompressedSoaSamplingJob::validate`]): the clip was built
/// for the skeleton's joint count, `output` has its block count
/// ([`super::soa_block_count`]), `time_seconds` is finite. Allocation-free
/// once the context has room for the clip
/// ([`CompressedSamplingContext::for_clip`]).
pub struct CompressedSoaSamplingJob<'a, M: MathBackend = GlamBackend> {
    /// The skeleton the clip animates.
    pub skeleton: &'a Skeleton<M>,
    /// The clip to sample.
    pub clip: &'a CompressedClip,
    /// Playback time in seconds, mapped onto the clip by `loop_mode`.
    pub time_seconds: f32,
    /// How times outside the clip map onto it.
    pub loop_mode: LoopMode,
    /// Decoded frames of this clip instance.
    pub context: &'a mut CompressedSamplingContext,
    /// Output local pose, in blocks.
    pub output: &'a mut [SoaTransform],
}

impl<M: MathBackend> CompressedSoaSamplingJob<'_, M> {
    /// Checks the inputs (the rules are listed on the type).
    pub fn validate(&self) -> Result<(), JobError> {
        let joints = self.skeleton.joint_count();
        super::check_blocks("SoA sampling output", self.output, joints)?;
        // The clip and time rules of the array-of-structures job (its output
        // length rule is the block count above).
        crate::sampling::check_sampling(self.clip.name(), self.clip.joint_count(), joints, joints, self.time_seconds)
    }

    /// Validates, then samples.
    pub fn run(self) -> Result<(), JobError> {
        self.validate()?;
        let clip = self.clip;
        let out = self.output;
        if clip.additive {
            out.fill(SoaTransform::IDENTITY);
        } else {
            out.copy_from_slice(self.skeleton.rest_pose_soa());
        }
        debug_assert_eq!(out.len(), soa_block_count(self.skeleton.joint_count()));
        let t = self.loop_mode.clip_time(self.time_seconds, clip.duration_seconds);
        clip.put_stored_values::<M>(
            t,
            |_| true,
            |joint, property, value| {
                let (b, l) = soa_index(joint as usize);
                let Some(block) = out.get_mut(b) else { return };
                let components: &mut [glam::Vec4] = match property {
                    TrackProperty::Rotation => &mut block.rotation,
                    TrackProperty::Translation => &mut block.translation,
                    TrackProperty::Scale => &mut block.scale,
                };
                for (component, v) in components.iter_mut().zip(value) {
                    component[l] = v;
                }
            },
        );
        if clip.groups.is_empty() {
            return Ok(());
        }
        let frames = FramePair::new(clip, t);
        let [s0, s1] = self.context.decode(&frames);
        let context = &*self.context;
        let [rotation_groups, translation_groups, _] = clip.group_counts();
        for (g, group) in clip.groups.iter().enumerate() {
            let lanes = &group.joints[..group.lanes as usize];
            if g < rotation_groups {
                let q = frames.interpolate_rotations::<M>(g, context.frame(g, s0), context.frame(g, s1));
                for (l, &joint) in lanes.iter().enumerate() {
                    let (b, jl) = soa_index(joint as usize);
                    if let Some(block) = out.get_mut(b) {
                        for (component, v) in block.rotation.iter_mut().zip(&q) {
                            component[jl] = v[l];
                        }
                    }
                }
            } else {
                let v = frames.interpolate_vectors(g, context.frame(g, s0), context.frame(g, s1));
                let translation = g < rotation_groups + translation_groups;
                for (l, &joint) in lanes.iter().enumerate() {
                    let (b, jl) = soa_index(joint as usize);
                    if let Some(block) = out.get_mut(b) {
                        let target = if translation { &mut block.translation } else { &mut block.scale };
                        for (component, value) in target.iter_mut().zip(&v) {
                            component[jl] = value[l];
                        }
                    }
                }
            }
        }
        Ok(())
    }
}
