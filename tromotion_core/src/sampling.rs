//! Sampling a clip into a local pose: [`SamplingJob`] with its per-instance
//! [`SamplingContext`] cursor cache.

use crate::clip::{sample_quat, sample_vec3, Clip};
use crate::math::{GlamBackend, MathBackend};
use crate::skeleton::Skeleton;
use crate::transform::JointTransform;

pub use crate::job_error::JobError;
pub use crate::loop_mode::LoopMode;

/// Per-instance sampling state: one key cursor per track, so forward playback
/// finds each track's key in O(1) on average.
///
/// A context belongs to one playing clip instance; binding it to another clip
/// resets it automatically. It allocates only in [`SamplingContext::new`] /
/// [`SamplingContext::reserve`], never while sampling a clip with at most the
/// reserved number of tracks.
#[derive(Clone, Debug, Default)]
pub struct SamplingContext {
    clip_id: u64,
    cursors: Vec<u32>,
}

impl SamplingContext {
    /// A context with room for clips of up to `max_tracks` tracks.
    pub fn new(max_tracks: usize) -> Self {
        Self { clip_id: 0, cursors: Vec::with_capacity(max_tracks) }
    }
    /// A context sized for `clip`.
    pub fn for_clip<M: MathBackend>(clip: &Clip<M>) -> Self {
        Self::new(clip.track_count())
    }
    /// Makes room for clips of up to `max_tracks` tracks.
    pub fn reserve(&mut self, max_tracks: usize) {
        self.cursors.reserve(max_tracks.saturating_sub(self.cursors.len()));
    }
    /// Bytes this value occupies, counting `Vec` capacities (the inline
    /// struct plus one `u32` cursor per reserved track).
    pub fn memory_bytes(&self) -> usize {
        core::mem::size_of::<Self>() + self.heap_bytes()
    }
    /// Heap bytes only (for owners that count the inline part themselves).
    pub(crate) fn heap_bytes(&self) -> usize {
        self.cursors.capacity() * core::mem::size_of::<u32>()
    }
    /// Forgets the cached cursors (the next sample searches from the start).
    pub fn invalidate(&mut self) {
        self.clip_id = 0;
    }
    /// Binds the context to `clip` and returns its cursors, one per track in
    /// the order translations, scales, rotations (for the accumulate jobs).
    pub(crate) fn cursors_for<M: MathBackend>(&mut self, clip: &Clip<M>) -> &mut [u32] {
        self.bind(clip);
        &mut self.cursors
    }
    fn bind<M: MathBackend>(&mut self, clip: &Clip<M>) {
        if self.clip_id != clip.id || self.cursors.len() != clip.track_count() {
            self.clip_id = clip.id;
            self.cursors.clear();
            self.cursors.resize(clip.track_count(), 0);
        }
    }
}

/// Samples `clip` at a time into a local pose.
///
/// Joints the clip does not animate get the skeleton's rest transform (the
/// identity for an additive clip); a joint with only some properties animated
/// keeps those values for the others.
pub struct SamplingJob<'a, M: MathBackend = GlamBackend> {
    /// The skeleton the clip animates.
    pub skeleton: &'a Skeleton<M>,
    /// The clip to sample.
    pub clip: &'a Clip<M>,
    /// Playback time in seconds, mapped onto the clip by `loop_mode`.
    pub time_seconds: f32,
    /// How times outside the clip map onto it.
    pub loop_mode: LoopMode,
    /// Cursor cache of this clip instance.
    pub context: &'a mut SamplingContext,
    /// Output local pose, one transform per joint.
    pub output: &'a mut [JointTransform<M>],
}

/// The rules every sampling job checks: the clip (`clip`, built for
/// `clip_joints` joints) fits the skeleton's `joints`, the output has one
/// transform per joint, the time is finite.
pub(crate) fn check_sampling(clip: &str, clip_joints: usize, joints: usize, output_len: usize, time_seconds: f32) -> Result<(), JobError> {
    if clip_joints != joints {
        return Err(JobError::SkeletonMismatch { clip: clip.to_owned(), clip_joints, skeleton_joints: joints });
    }
    if output_len != joints {
        return Err(JobError::LengthMismatch { what: "sampling output", actual: output_len, expected: joints });
    }
    if !time_seconds.is_finite() {
        return Err(JobError::NonFinite { what: "sampling time", value: time_seconds });
    }
    Ok(())
}

impl<M: MathBackend> SamplingJob<'_, M> {
    /// Checks the inputs: the clip was built for the skeleton's joint count,
    /// `output` has the joint count, `time_seconds` is finite.
    pub fn validate(&self) -> Result<(), JobError> {
        check_sampling(self.clip.name(), self.clip.joint_count(), self.skeleton.joint_count(), self.output.len(), self.time_seconds)
    }

    /// Validates, then samples. Allocation-free once the context has room for
    /// the clip's tracks.
    pub fn run(self) -> Result<(), JobError> {
        self.validate()?;
        let clip = self.clip;
        let t = self.loop_mode.clip_time(self.time_seconds, clip.duration_seconds);
        self.context.bind(clip);
        if clip.additive {
            self.output.fill(JointTransform::identity());
        } else {
            self.output.copy_from_slice(self.skeleton.rest_pose());
        }
        let (cursors_t, rest) = self.context.cursors.split_at_mut(clip.translations.len());
        let (cursors_s, cursors_r) = rest.split_at_mut(clip.scales.len());
        for (h, cursor) in clip.translations.iter().zip(cursors_t) {
            self.output[h.joint as usize].translation =
                sample_vec3::<M>(h.interpolation, h.times(&clip.times), h.values(&clip.vec3_values), t, cursor);
        }
        for (h, cursor) in clip.scales.iter().zip(cursors_s) {
            self.output[h.joint as usize].scale =
                sample_vec3::<M>(h.interpolation, h.times(&clip.times), h.values(&clip.vec3_values), t, cursor);
        }
        for (h, cursor) in clip.rotations.iter().zip(cursors_r) {
            self.output[h.joint as usize].rotation =
                sample_quat::<M>(h.interpolation, h.times(&clip.times), h.values(&clip.quat_values), t, cursor);
        }
        Ok(())
    }
}
