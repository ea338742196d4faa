//! Montages: the playback controller (the thesis's montage). A montage plays
//! one or more clip sections in sequence with a loop mode (once, repeat,
//! ping-pong), a speed (0 freezes, negative plays in reverse), events and root
//! motion.
//!
//! [`MontageDefinition`] is serialisable data; [`Montage`] is its validated,
//! immutable form bound to a skeleton and a clip list (shared by every
//! character); [`MontagePlayer`] is the small per-character instance.

mod clip_events;
mod player;
pub(crate) mod timeline;

pub(crate) use clip_events::fire_clip_events_repeating;

pub use player::{MontagePlayer, PlaybackState};

use crate::clip::Clip;
use crate::math::{GlamBackend, MathBackend};
use crate::root_motion::{sample_joint, RootMotion, RootMotionMode};
use crate::sampling::LoopMode;
use crate::skeleton::Skeleton;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// One section of a montage: a clip, or a time range of it (a sub-clip).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MontageSection {
    /// Index into the clip list the montage is bound to.
    pub clip: usize,
    /// Start of the range within the clip, seconds (default 0).
    #[serde(default)]
    pub start_seconds: f32,
    /// End of the range within the clip, seconds (default: the clip's end).
    #[serde(default)]
    pub end_seconds: Option<f32>,
}

impl MontageSection {
    /// The whole of clip `clip`.
    pub fn clip(clip: usize) -> Self {
        Self { clip, start_seconds: 0.0, end_seconds: None }
    }
}

/// Serialisable description of a montage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MontageDefinition {
    /// Sections played in order.
    pub sections: Vec<MontageSection>,
    /// Overrides the first clip's own loop setting when set.
    #[serde(default)]
    pub loop_mode: Option<LoopMode>,
    /// Root-motion handling.
    #[serde(default)]
    pub root_motion: RootMotionMode,
    /// The root-motion joint by name (default: the highest joint that any
    /// section's clip translates).
    #[serde(default)]
    pub root_joint: Option<String>,
}

impl MontageDefinition {
    /// A montage playing one whole clip.
    pub fn single(clip: usize) -> Self {
        Self { sections: vec![MontageSection::clip(clip)], loop_mode: None, root_motion: RootMotionMode::KeepInPose, root_joint: None }
    }
}

/// Why a montage definition cannot be bound.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MontageError {
    /// A montage needs at least one section.
    #[error("the montage has no sections; add at least one clip section")]
    NoSections,
    /// A section refers to a clip index past the clip list.
    #[error("section {section} uses clip {clip}, but only {clip_count} clips are bound (valid: 0..{clip_count})")]
    ClipOutOfRange {
        /// The section.
        section: usize,
        /// The clip index.
        clip: usize,
        /// Clips available.
        clip_count: usize,
    },
    /// A section's range is empty, reversed or outside its clip.
    #[error("section {section}: range {start}..{end} s is invalid for clip '{clip}' ({duration} s); use 0 <= start < end <= duration")]
    BadRange {
        /// The section.
        section: usize,
        /// The clip's name.
        clip: String,
        /// Range start.
        start: f32,
        /// Range end.
        end: f32,
        /// The clip's duration.
        duration: f32,
    },
    /// A clip was built for a different skeleton.
    #[error("clip '{clip}' has {clip_joints} joints but the skeleton has {skeleton_joints}")]
    SkeletonMismatch {
        /// The clip's name.
        clip: String,
        /// Joints the clip expects.
        clip_joints: usize,
        /// Joints of the skeleton.
        skeleton_joints: usize,
    },
    /// The root joint name is not in the skeleton.
    #[error("root joint '{name}' is not in the skeleton; valid joints: {}", valid.join(", "))]
    UnknownRootJoint {
        /// The unknown name.
        name: String,
        /// The skeleton's joint names.
        valid: Vec<String>,
    },
}

/// A section resolved against its clip.
#[derive(Clone, Debug)]
pub(crate) struct BoundSection<M: MathBackend> {
    pub clip: usize,
    pub start: f32,
    pub end: f32,
    /// Montage time at which the section starts.
    pub timeline_start: f64,
    /// Root motion accumulated by the sections before this one.
    pub offset: RootMotion<M>,
    /// Root motion at the section's start within its clip.
    pub start_motion: RootMotion<M>,
}

/// A clip event placed on the montage timeline.
#[derive(Clone, Debug)]
pub(crate) struct TimelineEvent {
    pub time: f64,
    pub clip_time: f32,
    pub section: u16,
    pub name: Arc<str>,
}

/// A validated montage bound to a skeleton and clip list; immutable and
/// shareable between any number of [`MontagePlayer`]s.
#[derive(Clone, Debug)]
pub struct Montage<M: MathBackend = GlamBackend> {
    pub(crate) definition: MontageDefinition,
    pub(crate) sections: Vec<BoundSection<M>>,
    pub(crate) duration: f64,
    pub(crate) loop_mode: LoopMode,
    pub(crate) root_joint: Option<usize>,
    pub(crate) events: Vec<TimelineEvent>,
    /// Root motion over one whole pass.
    pub(crate) lap: RootMotion<M>,
    /// Where the root is held when root motion is stripped from the pose.
    pub(crate) anchor: RootMotion<M>,
    /// Model frame of the root joint's parent (root motion in model space).
    pub(crate) root_frame: crate::root_motion::RootFrame<M>,
    pub(crate) joint_count: usize,
}

impl<M: MathBackend> Montage<M> {
    /// Validates `definition` against `skeleton` and `clips` and precomputes
    /// section timing, the event timeline and root-motion offsets.
    pub fn new(definition: MontageDefinition, skeleton: &Skeleton<M>, clips: &[Clip<M>]) -> Result<Self, MontageError> {
        if definition.sections.is_empty() {
            return Err(MontageError::NoSections);
        }
        for (section, s) in definition.sections.iter().enumerate() {
            let clip = clips.get(s.clip).ok_or(MontageError::ClipOutOfRange { section, clip: s.clip, clip_count: clips.len() })?;
            if clip.joint_count() != skeleton.joint_count() {
                return Err(MontageError::SkeletonMismatch { clip: clip.name().into(), clip_joints: clip.joint_count(), skeleton_joints: skeleton.joint_count() });
            }
            let end = s.end_seconds.unwrap_or(clip.duration_seconds());
            let ok = s.start_seconds.is_finite() && end.is_finite() && s.start_seconds >= 0.0 && end <= clip.duration_seconds() && s.start_seconds < end;
            // A single-pose clip (duration 0) is a valid zero-length section.
            if !ok && !(clip.duration_seconds() == 0.0 && s.start_seconds == 0.0 && end == 0.0) {
                return Err(MontageError::BadRange { section, clip: clip.name().into(), start: s.start_seconds, end, duration: clip.duration_seconds() });
            }
        }
        let root_joint = match &definition.root_joint {
            Some(name) => Some(skeleton.joint_index(name).ok_or_else(|| MontageError::UnknownRootJoint { name: name.clone(), valid: skeleton.joint_names().to_vec() })?),
            None => default_root_joint(skeleton, clips, &definition),
        };
        let root_frame = root_joint.map_or_else(Default::default, |j| crate::root_motion::RootFrame::of(skeleton, j));
        let motion_at = |clip: &Clip<M>, t: f32| match root_joint {
            Some(j) => root_frame.motion_of(&sample_joint(skeleton, clip, j, t)),
            None => RootMotion::identity(),
        };
        let mut sections = Vec::with_capacity(definition.sections.len());
        let mut events = Vec::new();
        let mut timeline = 0.0f64;
        let mut offset = RootMotion::identity();
        for (i, s) in definition.sections.iter().enumerate() {
            let clip = &clips[s.clip];
            let end = s.end_seconds.unwrap_or(clip.duration_seconds());
            let start_motion = motion_at(clip, s.start_seconds);
            for e in clip.events() {
                if e.time_seconds >= s.start_seconds && e.time_seconds <= end {
                    events.push(TimelineEvent { time: timeline + (e.time_seconds - s.start_seconds) as f64, clip_time: e.time_seconds, section: i as u16, name: e.name.clone() });
                }
            }
            sections.push(BoundSection { clip: s.clip, start: s.start_seconds, end, timeline_start: timeline, offset, start_motion });
            offset = offset.then(&start_motion.delta_to(&motion_at(clip, end)));
            timeline += (end - s.start_seconds) as f64;
        }
        events.sort_by(|a, b| a.time.total_cmp(&b.time));
        let loop_mode = definition.loop_mode.unwrap_or(clips[definition.sections[0].clip].loop_mode());
        let anchor = sections[0].start_motion;
        Ok(Self { definition, sections, duration: timeline, loop_mode, root_joint, events, lap: offset, anchor, root_frame, joint_count: skeleton.joint_count() })
    }
    /// Total length in seconds (sum of the sections).
    pub fn duration_seconds(&self) -> f64 {
        self.duration
    }
    /// The effective loop mode (override or the first clip's).
    pub fn loop_mode(&self) -> LoopMode {
        self.loop_mode
    }
    /// The root-motion joint, if any.
    pub fn root_joint(&self) -> Option<usize> {
        self.root_joint
    }
    /// The definition it was built from.
    pub fn definition(&self) -> &MontageDefinition {
        &self.definition
    }
    /// Root motion over one whole pass of the montage.
    pub fn lap_motion(&self) -> RootMotion<M> {
        self.lap
    }
}

/// The highest (fewest ancestors) joint translated by any section's clip.
fn default_root_joint<M: MathBackend>(skeleton: &Skeleton<M>, clips: &[Clip<M>], def: &MontageDefinition) -> Option<usize> {
    let depth = |mut j: usize| {
        let mut d = 0;
        while let Some(p) = skeleton.parent(j) {
            j = p;
            d += 1;
        }
        d
    };
    def.sections
        .iter()
        .flat_map(|s| clips[s.clip].translation_tracks().iter().map(|h| h.joint as usize))
        .min_by_key(|&j| (depth(j), j))
}
