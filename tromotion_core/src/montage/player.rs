//! The per-character montage instance.

use super::Montage;
use crate::clip::Clip;
use crate::compress::{CompressedClip, CompressedSamplingJob};
use crate::events::{EventBuffer, EventKind, FiredEvent};
use crate::math::{GlamBackend, MathBackend};
use crate::root_motion::{RootMotion, RootMotionMode};
use crate::sampling::{JobError, LoopMode, SamplingContext, SamplingJob};
use crate::skeleton::Skeleton;
use crate::transform::JointTransform;
use serde::{Deserialize, Serialize};

/// Playback state of a [`MontagePlayer`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PlaybackState {
    /// Not playing; the playhead is at the start.
    #[default]
    Stopped,
    /// Advancing with `update`.
    Playing,
    /// Holding the current time; `update` does nothing.
    Paused,
}

/// Per-character playback state of a [`Montage`]: a few dozen bytes, no heap.
///
/// The playhead is an unbounded `f64` time (it keeps counting across loops),
/// so frame rate does not change where playback ends up, and loop wraps,
/// reverse play and huge time steps fall out of one mapping.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct MontagePlayer<M: MathBackend = GlamBackend> {
    state: PlaybackState,
    playhead: f64,
    speed: f32,
    /// Fire events at exactly the playhead on the next update (after play/seek).
    include_start: bool,
    /// Fire `started` on the next update.
    started_pending: bool,
    /// `ended` fired and the playhead sits at the end (play-once).
    finished: bool,
    /// Root motion at the playhead (`None` after a seek: recomputed lazily).
    #[serde(skip)]
    motion: Option<(i64, RootMotion<M>)>,
}

impl<M: MathBackend> Default for MontagePlayer<M> {
    fn default() -> Self {
        Self::new()
    }
}

impl<M: MathBackend> MontagePlayer<M> {
    /// A stopped player at time 0, speed 1.
    pub fn new() -> Self {
        Self { state: PlaybackState::Stopped, playhead: 0.0, speed: 1.0, include_start: false, started_pending: false, finished: false, motion: None }
    }
    /// Starts (from stopped: at the start, or at the end when the speed is
    /// negative) or resumes (from paused).
    pub fn play(&mut self, montage: &Montage<M>) {
        if self.state == PlaybackState::Stopped {
            self.playhead = if self.speed < 0.0 { montage.duration } else { 0.0 };
            self.include_start = true;
            self.started_pending = true;
            self.finished = false;
            self.motion = None;
        }
        self.state = PlaybackState::Playing;
    }
    /// Holds the current time.
    pub fn pause(&mut self) {
        if self.state == PlaybackState::Playing {
            self.state = PlaybackState::Paused;
        }
    }
    /// Stops and rewinds to the start.
    pub fn stop(&mut self) {
        *self = Self { speed: self.speed, ..Self::new() };
    }
    /// Jumps to `time_seconds` on the montage (clamped to its length); events
    /// exactly at the target fire on the next update, none in between.
    pub fn seek(&mut self, montage: &Montage<M>, time_seconds: f64) {
        if time_seconds.is_finite() {
            self.playhead = time_seconds.clamp(0.0, montage.duration);
            self.include_start = true;
            self.finished = false;
            self.motion = None;
        }
    }
    /// State machines (sync groups): moves a looping montage's playhead by
    /// `step_seconds` (a small correction: no events fire for the part
    /// skipped, and the root motion of the step is not reported).
    pub(crate) fn shift(&mut self, montage: &Montage<M>, step_seconds: f64) {
        if step_seconds.is_finite() && montage.loop_mode == LoopMode::Repeat {
            self.playhead += step_seconds;
            if self.playhead < 0.0 {
                self.playhead += montage.duration;
            }
            self.motion = None;
        }
    }
    /// Playback speed multiplier: 1 normal, 0 frozen, negative reverse.
    /// Non-finite values are ignored.
    pub fn set_speed(&mut self, speed: f32) {
        if speed.is_finite() {
            self.speed = speed;
        }
    }
    /// Bytes this value occupies: the player is heap-free, so this is
    /// `size_of::<MontagePlayer<M>>()` (for the API's symmetry with
    /// [`SamplingContext::memory_bytes`] and the state machine types).
    pub fn memory_bytes(&self) -> usize {
        core::mem::size_of::<Self>()
    }
    /// State machines: makes the next update report `started` as if played
    /// (blend-space states, which have no montage).
    pub(crate) fn set_started_pending(&mut self) {
        self.started_pending = true;
    }
    /// Takes the pending `started` (see [`Self::set_started_pending`]).
    pub(crate) fn take_started_pending(&mut self) -> bool {
        core::mem::take(&mut self.started_pending)
    }
    /// The speed multiplier.
    pub fn speed(&self) -> f32 {
        self.speed
    }
    /// The playback state.
    pub fn state(&self) -> PlaybackState {
        self.state
    }
    /// True once a play-once montage has reached its end (its start in reverse).
    pub fn is_finished(&self) -> bool {
        self.finished
    }
    /// The unbounded playhead in seconds (keeps counting across loops).
    pub fn playhead_seconds(&self) -> f64 {
        self.playhead
    }
    /// Montage-local time in `0..=duration`.
    pub fn time_seconds(&self, montage: &Montage<M>) -> f64 {
        montage.local_time(self.playhead)
    }
    /// Montage-local time as a ratio of the duration (`0..=1`).
    pub fn ratio(&self, montage: &Montage<M>) -> f64 {
        if montage.duration > 0.0 { montage.local_time(self.playhead) / montage.duration } else { 0.0 }
    }

    /// Advances by `dt_seconds × speed`, appends the events crossed to
    /// `events` and returns the root motion since the last update (identity
    /// unless the montage extracts root motion). Does nothing unless playing.
    pub fn update(&mut self, montage: &Montage<M>, skeleton: &Skeleton<M>, clips: &[Clip<M>], dt_seconds: f32, events: &mut EventBuffer) -> RootMotion<M> {
        if self.state != PlaybackState::Playing || !dt_seconds.is_finite() {
            return RootMotion::identity();
        }
        if self.started_pending {
            let (section, clip_time) = montage.section_at(montage.local_time(self.playhead));
            events.push(FiredEvent::new(EventKind::Started, clip_time, section as u16));
            self.started_pending = false;
        }
        let extract = montage.definition.root_motion == RootMotionMode::Extract;
        let before = if extract { Some(self.motion.unwrap_or_else(|| montage.motion_at(skeleton, clips, self.playhead))) } else { None };
        let p0 = self.playhead;
        let mut p1 = p0 + dt_seconds as f64 * self.speed as f64;
        let d = montage.duration;
        let mut ended = false;
        if montage.loop_mode == LoopMode::Once {
            let clamped = p1.clamp(0.0, d);
            // Ended: reached the end going forward, or the start in reverse.
            ended = !self.finished && p1 != p0 && ((self.speed > 0.0 && p1 >= d) || (self.speed < 0.0 && p1 <= 0.0));
            p1 = clamped;
            self.finished = self.finished && p1 == p0 || ended;
        }
        montage.fire_crossed(p0, p1, self.include_start, events);
        if ended {
            let (section, clip_time) = montage.section_at(montage.local_time(p1));
            events.push(FiredEvent::new(EventKind::Ended, clip_time, section as u16));
        }
        self.include_start = false;
        self.playhead = p1;
        match before {
            Some(before) => {
                let after = montage.motion_at(skeleton, clips, p1);
                self.motion = Some(after);
                montage.motion_between(&before, &after)
            }
            None => RootMotion::identity(),
        }
    }

    /// The clip (index into the montage's clip list) and the clip-local time
    /// at the playhead.
    pub fn clip_at_playhead(&self, montage: &Montage<M>) -> (usize, f32) {
        let (section, clip_time) = montage.section_at(montage.local_time(self.playhead));
        (montage.sections[section].clip, clip_time)
    }

    /// Samples the montage at the playhead into a local pose; with root motion
    /// `Off` or `Extract` the root's horizontal motion is removed from it.
    pub fn evaluate(&self, montage: &Montage<M>, skeleton: &Skeleton<M>, clips: &[Clip<M>], context: &mut SamplingContext, output: &mut [JointTransform<M>]) -> Result<(), JobError> {
        let (clip, clip_time) = self.playhead_clip(montage, skeleton, clips.len())?;
        SamplingJob { skeleton, clip: &clips[clip], time_seconds: clip_time, loop_mode: LoopMode::Once, context, output: &mut *output }.run()?;
        self.strip_root(montage, output);
        Ok(())
    }

    /// [`MontagePlayer::evaluate`] from compressed clips (`clips[i]`
    /// compressed from the montage's clip `i`, e.g. by
    /// [`crate::compress::compress_clip`]): no sampling context. The
    /// playhead, events and root motion ([`MontagePlayer::update`]) still
    /// come from the exact clips.
    pub fn evaluate_compressed(&self, montage: &Montage<M>, skeleton: &Skeleton<M>, clips: &[CompressedClip], output: &mut [JointTransform<M>]) -> Result<(), JobError> {
        let (clip, clip_time) = self.playhead_clip(montage, skeleton, clips.len())?;
        CompressedSamplingJob { skeleton, clip: &clips[clip], time_seconds: clip_time, loop_mode: LoopMode::Once, output: &mut *output }.run()?;
        self.strip_root(montage, output);
        Ok(())
    }

    /// [`MontagePlayer::evaluate`] sampling clip `i` from `compressed[i]`
    /// where it is `Some` (compressed from the montage's clip `i`) and from
    /// `clips[i]` where it is `None` (a clip kept exact). `compressed` may be
    /// shorter than `clips` (the rest are exact).
    pub fn evaluate_with_compressed(
        &self,
        montage: &Montage<M>,
        skeleton: &Skeleton<M>,
        clips: &[Clip<M>],
        compressed: &[Option<CompressedClip>],
        context: &mut SamplingContext,
        output: &mut [JointTransform<M>],
    ) -> Result<(), JobError> {
        let (clip, clip_time) = self.playhead_clip(montage, skeleton, clips.len())?;
        match compressed.get(clip) {
            Some(Some(c)) => CompressedSamplingJob { skeleton, clip: c, time_seconds: clip_time, loop_mode: LoopMode::Once, output: &mut *output }.run()?,
            _ => SamplingJob { skeleton, clip: &clips[clip], time_seconds: clip_time, loop_mode: LoopMode::Once, context, output: &mut *output }.run()?,
        }
        self.strip_root(montage, output);
        Ok(())
    }

    /// The clip index (checked against `clip_count`) and clip time at the playhead.
    fn playhead_clip(&self, montage: &Montage<M>, skeleton: &Skeleton<M>, clip_count: usize) -> Result<(usize, f32), JobError> {
        if montage.joint_count != skeleton.joint_count() {
            return Err(JobError::LengthMismatch { what: "montage skeleton joints", actual: skeleton.joint_count(), expected: montage.joint_count });
        }
        let (section, clip_time) = montage.section_at(montage.local_time(self.playhead));
        let clip = montage.sections[section].clip;
        if clip >= clip_count {
            return Err(JobError::LengthMismatch { what: "montage clip list", actual: clip_count, expected: clip + 1 });
        }
        Ok((clip, clip_time))
    }

    /// With root motion `Off` or `Extract`, removes the root's horizontal motion from `output`.
    fn strip_root(&self, montage: &Montage<M>, output: &mut [JointTransform<M>]) {
        if montage.definition.root_motion != RootMotionMode::KeepInPose {
            if let Some(j) = montage.root_joint.filter(|&j| j < output.len()) {
                montage.root_frame.strip(&montage.anchor, &mut output[j]);
            }
        }
    }
}
