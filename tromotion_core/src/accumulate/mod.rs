//! Blending by accumulation: clips sampled straight into one weighted
//! accumulator pose, the way ozz-animation's `BlendingJob` sums its layers,
//! so blending N clips needs no pose buffer per clip.
//!
//! 1. [`reset_accumulator`] clears the accumulator and its per-joint weight sums.
//! 2. [`SamplingAccumulateJob`] in [`AccumulateMode::Blend`] adds a clip's
//!    sampled transforms × weight (× optional per-joint weights, e.g. a
//!    mask): translations and scales summed, rotations summed on the
//!    accumulator's hemisphere (shortest arc), the weight added to the
//!    joint's sum.
//! 3. [`NormalizeAccumulatorJob`] divides by the sums (where a joint's sum is
//!    below the threshold the rest pose makes up the difference, as in
//!    [`crate::BlendingJob`]) and normalises the rotations: a local pose.
//! 4. Optionally, [`SamplingAccumulateJob`]s in [`AccumulateMode::Additive`]
//!    apply additive clips on top of the finished pose.
//!
//! The result equals sampling every clip with [`crate::SamplingJob`] and
//! blending the poses with [`crate::BlendingJob`] (as its normalised layers,
//! then its additive layers) up to float rounding. Allocation-free.
//!
//! ```
//! use tromotion_core::*;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mut raw = RawSkeleton::<GlamBackend>::new();
//! raw.add_joint("root", None, JointTransform::identity());
//! let skeleton = raw.build()?;
//! let slide = |name: &str, x: f32| {
//!     let mut clip = RawClip::<GlamBackend>::new(name, 1.0);
//!     let values = vec![glam::Vec3::ZERO, glam::Vec3::new(x, 0.0, 0.0)];
//!     clip.translations.push(RawTrack { joint: 0, interpolation: Interpolation::Linear, times: vec![0.0, 1.0], values });
//!     clip.build(1)
//! };
//! let (walk, run) = (slide("walk", 1.0)?, slide("run", 3.0)?);
//! let (mut walk_context, mut run_context) = (SamplingContext::for_clip(&walk), SamplingContext::for_clip(&run));
//! let mut pose = skeleton.rest_pose().to_vec();
//! let mut sums = vec![0.0; skeleton.joint_count()];
//! // every frame (allocation-free):
//! reset_accumulator(&mut pose, &mut sums);
//! for (clip, context, weight) in [(&walk, &mut walk_context, 0.25), (&run, &mut run_context, 0.75)] {
//!     SamplingAccumulateJob { skeleton: &skeleton, clip, time_seconds: 0.5, loop_mode: LoopMode::Once, weight, joint_weights: None,
//!                             mode: AccumulateMode::Blend, context, accumulator: &mut pose, weight_sums: &mut sums }.run()?;
//! }
//! NormalizeAccumulatorJob { skeleton: &skeleton, weight_sums: &sums, threshold: DEFAULT_BLEND_THRESHOLD, accumulator: &mut pose }.run()?;
//! assert!((pose[0].translation.x - (0.25 * 0.5 + 0.75 * 1.5)).abs() < 1e-6);
//! # Ok(())
//! # }
//! ```

mod compressed;
mod kernel;

pub(crate) use compressed::{accumulate_compressed, compressed_track_bits};
pub(crate) use kernel::*;

use crate::clip::Clip;
use crate::math::{GlamBackend, MathBackend};
use crate::sampling::{JobError, LoopMode, SamplingContext};
use crate::skeleton::Skeleton;
use crate::transform::JointTransform;

/// How a [`SamplingAccumulateJob`] combines its clip with the accumulator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum AccumulateMode {
    /// Weighted sum (a normalised blend layer of [`crate::BlendingJob`]):
    /// each joint's transform × its weight is added to the accumulator and
    /// the weight to the joint's sum. Finish with [`NormalizeAccumulatorJob`].
    #[default]
    Blend,
    /// An additive layer (an additive layer of [`crate::BlendingJob`]) on a
    /// finished pose: `out = out ∘ delta^weight` per joint (translation
    /// added, rotation post-multiplied, scale multiplied). The weight sums
    /// are left untouched.
    Additive,
}

/// Clears an accumulator and its per-joint weight sums (to zeros) before the
/// first [`SamplingAccumulateJob`] of a blend.
pub fn reset_accumulator<M: MathBackend>(accumulator: &mut [JointTransform<M>], weight_sums: &mut [f32]) {
    accumulator.fill(zero());
    weight_sums.fill(0.0);
}

/// Samples `clip` at a time and adds it, weighted, into an accumulator pose
/// (see the [module docs](self)): the sibling of [`crate::SamplingJob`] for
/// blends that need no pose buffer per clip.
///
/// The clip's transforms are those [`crate::SamplingJob`] would write (rest
/// pose for joints it does not animate, identity for an additive clip), and
/// the `context` is the same per-instance cursor cache (bound to the clip,
/// reset automatically when bound to another clip). Joints whose weight
/// (`weight × joint_weights[j]`) is 0 are neither sampled nor touched.
///
/// Validation ([`SamplingAccumulateJob::validate`]): the clip is built for the
/// skeleton's joint count; `accumulator` and `weight_sums` have the joint
/// count; `time_seconds` is finite; `weight` and every `joint_weights` entry
/// are finite and >= 0, and `joint_weights` has the joint count.
/// Allocation-free once the context has room for the clip's tracks.
pub struct SamplingAccumulateJob<'a, M: MathBackend = GlamBackend> {
    /// The skeleton the clip animates (rest pose, joint count).
    pub skeleton: &'a Skeleton<M>,
    /// The clip to sample.
    pub clip: &'a Clip<M>,
    /// Playback time in seconds, mapped onto the clip by `loop_mode`.
    pub time_seconds: f32,
    /// How times outside the clip map onto it.
    pub loop_mode: LoopMode,
    /// The clip's weight (finite, >= 0; 0 adds nothing).
    pub weight: f32,
    /// Optional per-joint weights multiplied with `weight` (e.g.
    /// [`crate::JointMask::weights`]).
    pub joint_weights: Option<&'a [f32]>,
    /// Weighted sum or additive layer.
    pub mode: AccumulateMode,
    /// Cursor cache of this clip instance.
    pub context: &'a mut SamplingContext,
    /// The accumulator: weighted sums in [`AccumulateMode::Blend`] (start
    /// from [`reset_accumulator`]), a finished pose in
    /// [`AccumulateMode::Additive`].
    pub accumulator: &'a mut [JointTransform<M>],
    /// Per-joint weight sums (one per joint; untouched in
    /// [`AccumulateMode::Additive`]).
    pub weight_sums: &'a mut [f32],
}

impl<M: MathBackend> SamplingAccumulateJob<'_, M> {
    /// Checks the inputs (the rules are listed on the type).
    pub fn validate(&self) -> Result<(), JobError> {
        let joints = self.skeleton.joint_count();
        if self.clip.joint_count() != joints {
            return Err(JobError::SkeletonMismatch { clip: self.clip.name().to_owned(), clip_joints: self.clip.joint_count(), skeleton_joints: joints });
        }
        if self.accumulator.len() != joints {
            return Err(JobError::LengthMismatch { what: "accumulator", actual: self.accumulator.len(), expected: joints });
        }
        if self.weight_sums.len() != joints {
            return Err(JobError::LengthMismatch { what: "accumulator weight sums", actual: self.weight_sums.len(), expected: joints });
        }
        if !self.time_seconds.is_finite() {
            return Err(JobError::NonFinite { what: "sampling time", value: self.time_seconds });
        }
        if !self.weight.is_finite() || self.weight < 0.0 {
            return Err(JobError::BadWeight { what: "accumulated clip", value: self.weight });
        }
        if let Some(w) = self.joint_weights {
            if w.len() != joints {
                return Err(JobError::LengthMismatch { what: "accumulate joint weights", actual: w.len(), expected: joints });
            }
            if let Some(&bad) = w.iter().find(|w| !w.is_finite() || **w < 0.0) {
                return Err(JobError::BadWeight { what: "accumulate joint weights", value: bad });
            }
        }
        Ok(())
    }

    /// Validates, then samples and accumulates.
    pub fn run(self) -> Result<(), JobError> {
        self.validate()?;
        let clip = self.clip;
        let time = self.loop_mode.clip_time(self.time_seconds, clip.duration_seconds);
        let cursors = self.context.cursors_for(clip);
        let joints = self.joint_weights.map_or(JointWeights::All, JointWeights::Mask);
        let rest = self.skeleton.rest_pose();
        let (pose, sums) = (self.accumulator, self.weight_sums);
        with_joint_weight!(joints, |w| match self.mode {
            AccumulateMode::Blend => accumulate_clip(rest, clip, MergedBits::new(clip), time, cursors, self.weight, w, None, &mut Acc::<M, BLEND> { pose, sums, lerp: 0.0 }),
            AccumulateMode::Additive => accumulate_clip(rest, clip, MergedBits::new(clip), time, cursors, self.weight, w, None, &mut Acc::<M, ADDITIVE> { pose, sums, lerp: 0.0 }),
        })?;
        Ok(())
    }
}

/// Turns an accumulator of [`AccumulateMode::Blend`] sums into a local pose:
/// per joint, where the weight sum is below `threshold` the rest pose makes
/// up the difference (all-zero weights give exactly the rest pose), then
/// translation and scale are divided by the sum and the rotation normalised.
///
/// Validation: `accumulator` and `weight_sums` have the skeleton's joint
/// count, every sum and the threshold are finite and >= 0.
pub struct NormalizeAccumulatorJob<'a, M: MathBackend = GlamBackend> {
    /// Supplies the rest pose and joint count.
    pub skeleton: &'a Skeleton<M>,
    /// Per-joint weight sums of the accumulation.
    pub weight_sums: &'a [f32],
    /// See [`crate::DEFAULT_BLEND_THRESHOLD`].
    pub threshold: f32,
    /// The accumulated sums in, the pose out.
    pub accumulator: &'a mut [JointTransform<M>],
}

impl<M: MathBackend> NormalizeAccumulatorJob<'_, M> {
    /// Checks the inputs.
    pub fn validate(&self) -> Result<(), JobError> {
        let joints = self.skeleton.joint_count();
        if self.accumulator.len() != joints {
            return Err(JobError::LengthMismatch { what: "accumulator", actual: self.accumulator.len(), expected: joints });
        }
        if self.weight_sums.len() != joints {
            return Err(JobError::LengthMismatch { what: "accumulator weight sums", actual: self.weight_sums.len(), expected: joints });
        }
        if !self.threshold.is_finite() || self.threshold < 0.0 {
            return Err(JobError::BadWeight { what: "blend threshold", value: self.threshold });
        }
        if let Some(&bad) = self.weight_sums.iter().find(|w| !w.is_finite() || **w < 0.0) {
            return Err(JobError::BadWeight { what: "accumulator weight sums", value: bad });
        }
        Ok(())
    }

    /// Validates, then normalises in place.
    pub fn run(self) -> Result<(), JobError> {
        self.validate()?;
        normalize_accumulated(self.skeleton.rest_pose(), self.weight_sums, self.threshold, self.accumulator);
        Ok(())
    }
}
