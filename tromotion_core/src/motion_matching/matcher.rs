//! The runtime motion of motion matching: plays a database frame, searches
//! every few frames (or at once when the desired trajectory moves) for the
//! frame that best continues the current pose towards the desired future,
//! and switches to it with inertialisation, so the pose never jumps.
//!
//! Per frame ([`MotionMatchingJob::run`]):
//! 1. the playhead advances in the clip playing; the clip is sampled there
//!    and its hips' horizontal motion (position on the ground and facing,
//!    as the database's root frame defines them) is taken out of the pose
//!    and returned as the root motion of the frame;
//! 2. the inertialisation offsets (what the pose was, minus what the new
//!    clip shows, at the last switch) decay along a critically damped
//!    spring and are added to the pose;
//! 3. when a search is due, the query is the playing frame's pose features
//!    and the desired trajectory; the best frame replaces the playing one
//!    only when it is not just the playhead itself and its cost is lower
//!    by at least [`MatcherSettings::switch_threshold`] (a play-once clip
//!    reaching its unsearchable end always switches). At a switch the new
//!    offsets are the old pose minus the new one, with their velocities, so
//!    the frame shows exactly what it would have shown and velocities carry
//!    on.
//!
//! The root motion is taken from the highest joint at or above the hips that
//! a clip animates (the "anchor", e.g. a `root` joint that carries the
//! walk), in model space: the joints above the anchor are at rest.

use super::trajectory::{to_root_frame, wrap_angle, TrajectoryPoint};
use super::MotionDatabase;
use crate::clip::Clip;
use crate::job_error::JobError;
use crate::loop_mode::LoopMode;
use crate::math::rotation_vector::{from_rotation_vector, rotation_vector};
use crate::math::{GlamBackend, MathBackend};
use crate::root_motion::{RootFrame, RootMotion};
use crate::sampling::{SamplingContext, SamplingJob};
use crate::skeleton::Skeleton;
use crate::transform::JointTransform;
use serde::{Deserialize, Serialize};

/// How the runtime motion searches and switches.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MatcherSettings {
    /// Seconds between searches while the desired trajectory holds still.
    pub search_interval_seconds: f32,
    /// How much lower (in the database's normalised, weighted cost) the best
    /// frame's cost must be than the playing frame's for a switch.
    pub switch_threshold: f32,
    /// A best frame in the playing clip within this many seconds of the
    /// playhead is the playhead itself: no switch.
    pub same_clip_window_seconds: f32,
    /// Seconds for the inertialisation offsets to halve.
    pub inertialization_halflife_seconds: f32,
    /// Search at once when a point of the desired trajectory has moved more
    /// than this (metres, in the root frame) since the last search.
    pub resample_distance_m: f32,
    /// Search only clips with every one of these tags.
    pub require_tags: Vec<String>,
    /// Never search clips with any of these tags.
    pub exclude_tags: Vec<String>,
}

impl Default for MatcherSettings {
    fn default() -> Self {
        Self {
            search_interval_seconds: 0.1,
            switch_threshold: 0.05,
            same_clip_window_seconds: 0.2,
            inertialization_halflife_seconds: 0.1,
            resample_distance_m: 0.3,
            require_tags: Vec::new(),
            exclude_tags: Vec::new(),
        }
    }
}

/// Why a motion matcher could not be made or run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionMatchingJobError {
    /// The database has no trajectory layout (its features were computed
    /// elsewhere): build it with `MotionDatabase::build` or `tromotion mm-build`.
    #[error("the motion database has no trajectory features (it was not built from clips); build it with MotionDatabase::build or `tromotion mm-build`")]
    NoTrajectory,
    /// The database's hips joint is not in the skeleton.
    #[error("the database's hips joint '{name}' is not in the skeleton; valid joints: {valid}")]
    UnknownHips {
        /// The name.
        name: String,
        /// The skeleton's joints.
        valid: String,
    },
    /// The clips given are not the database's clips, in its order.
    #[error("clip {index} of the database is '{expected}', but '{found}' was given; pass the database's clips in its order: {valid}")]
    WrongClip {
        /// Index in the database.
        index: usize,
        /// The database's clip there.
        expected: String,
        /// The clip given (empty when missing).
        found: String,
        /// The database's clips, in order.
        valid: String,
    },
    /// No clip passes the tag filters.
    #[error("no clip of the database has the tags {require:?} without {exclude:?}; the clips' tags: {valid}")]
    NothingSearchable {
        /// Required tags.
        require: Vec<String>,
        /// Excluded tags.
        exclude: Vec<String>,
        /// Every clip's tags.
        valid: String,
    },
    /// A setting is out of range.
    #[error("motion matcher setting {what} is out of range ({rule})")]
    BadSetting {
        /// Which setting.
        what: &'static str,
        /// The rule.
        rule: &'static str,
    },
    /// The desired trajectory has the wrong number of points.
    #[error("the desired trajectory has {found} points, the database {expected}: predict one per `MotionDatabase::trajectory_seconds`")]
    TrajectoryLength {
        /// Points given.
        found: usize,
        /// Points the database describes.
        expected: usize,
    },
    /// This matcher was made for another database or skeleton.
    #[error(
        "the motion matcher was made for {expected_clips} clips on {expected_joints} joints, not {clips} clips on {joints}: make one per database and skeleton"
    )]
    StaleMatcher {
        /// Clips it was made for.
        expected_clips: usize,
        /// Joints it was made for.
        expected_joints: usize,
        /// Clips given.
        clips: usize,
        /// Joints given.
        joints: usize,
    },
    /// A sampling rule failed (output length, non-finite time or delta, clip of another skeleton).
    #[error(transparent)]
    Job(#[from] JobError),
}

/// The hips' horizontal frame: position on the ground and facing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Ground {
    position_xz: [f32; 2],
    yaw: f32,
}

impl Ground {
    /// `other` seen from `self`: a root-motion delta.
    fn to(self, other: Ground) -> Ground {
        Ground { position_xz: to_root_frame(other.position_xz, self.position_xz, self.yaw), yaw: wrap_angle(other.yaw - self.yaw) }
    }
    /// `self` followed by `next` (expressed in `self`'s frame).
    fn then(self, next: Ground) -> Ground {
        let (s, c) = self.yaw.sin_cos();
        let [x, z] = next.position_xz;
        Ground { position_xz: [self.position_xz[0] + x * c + z * s, self.position_xz[1] - x * s + z * c], yaw: wrap_angle(self.yaw + next.yaw) }
    }
}

/// Per joint: the inertialisation offsets and their velocities (per second).
#[derive(Clone, Copy, Debug, Default)]
struct Offset {
    translation: [f32; 3],
    translation_velocity: [f32; 3],
    rotation: [f32; 3],
    rotation_velocity: [f32; 3],
}

/// Decays `x` (velocity `v`) along a critically damped spring towards 0.
/// `y` is the spring's half damping and `eydt` = `exp(-y dt)`, the same for every joint.
#[inline]
fn decay(x: &mut [f32; 3], v: &mut [f32; 3], y: f32, eydt: f32, dt: f32) {
    for k in 0..3 {
        let j1 = v[k] + x[k] * y;
        x[k] = eydt * (x[k] + j1 * dt);
        v[k] = eydt * (v[k] - j1 * y * dt);
    }
}

fn sub3(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Offsets (and their velocities) below this are dropped (metres, radians).
const OFFSET_EPSILON: f32 = 1e-6;

/// Counters since the matcher was made.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MatcherStats {
    /// Searches run.
    pub searches: u64,
    /// Switches to another frame.
    pub switches: u64,
    /// Frames played.
    pub frames: u64,
}

/// What one frame of motion matching did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MatchOutcome<M: MathBackend = GlamBackend> {
    /// The hips' horizontal motion this frame, in the character's frame at
    /// the frame's start: apply it to the character (`character.then(root_motion)`).
    pub root_motion: RootMotion<M>,
    /// Whether a search ran.
    pub searched: bool,
    /// Whether the playing frame changed.
    pub switched: bool,
    /// The database frame playing now.
    pub frame: usize,
    /// The cost of the best frame of the last search (0 before any).
    pub best_cost: f32,
}

/// The per-character state of motion matching (the job's context): the
/// clip and time playing, the inertialisation offsets, the search scratch.
/// Made once per character and database; the per-frame path allocates
/// nothing and looks nothing up by name (a clone keeps the scratch's room).
#[derive(Debug)]
pub struct MotionMatcher<M: MathBackend = GlamBackend> {
    settings: MatcherSettings,
    clip_allowed: Vec<bool>,
    root: Root<M>,
    /// Per clip: looping, and the hips' ground frame at its start and end.
    clip_ends: Vec<(bool, Ground, Ground)>,
    clip: usize,
    time_seconds: f32,
    hips_now: Ground,
    since_search: f32,
    last_desired: Vec<TrajectoryPoint>,
    offsets: Vec<Offset>,
    previous: Vec<JointTransform<M>>,
    scratch: Vec<JointTransform<M>>,
    context: SamplingContext,
    query: Vec<f32>,
    order: Vec<(f32, u32)>,
    started: bool,
    /// Whether any inertialisation offset is still decaying.
    offsets_active: bool,
    best_cost: f32,
    stats: MatcherStats,
    /// The most tracks of any clip (the sampling context's room).
    max_tracks: usize,
}

impl<M: MathBackend> Clone for MotionMatcher<M> {
    /// A copy with the same room in its scratch (a derived clone would give
    /// `Vec`s only their length, and the first frames would allocate).
    fn clone(&self) -> Self {
        let mut context = self.context.clone();
        context.reserve(self.max_tracks);
        let mut order = Vec::with_capacity(self.order.capacity());
        order.extend_from_slice(&self.order);
        Self {
            settings: self.settings.clone(),
            clip_allowed: self.clip_allowed.clone(),
            root: self.root.clone(),
            clip_ends: self.clip_ends.clone(),
            clip: self.clip,
            time_seconds: self.time_seconds,
            hips_now: self.hips_now,
            since_search: self.since_search,
            last_desired: self.last_desired.clone(),
            offsets: self.offsets.clone(),
            previous: self.previous.clone(),
            scratch: self.scratch.clone(),
            context,
            query: self.query.clone(),
            order,
            started: self.started,
            offsets_active: self.offsets_active,
            best_cost: self.best_cost,
            stats: self.stats,
            max_tracks: self.max_tracks,
        }
    }
}

impl<M: MathBackend> MotionMatcher<M> {
    /// A matcher for `database`, whose clips are `clips` (the same names, in
    /// the database's order) on `skeleton`. It starts at the first
    /// searchable frame; the first run searches and starts from the best.
    pub fn new(skeleton: &Skeleton<M>, database: &MotionDatabase, clips: &[Clip<M>], settings: MatcherSettings) -> Result<Self, MotionMatchingJobError> {
        if !database.has_trajectory() {
            return Err(MotionMatchingJobError::NoTrajectory);
        }
        let hips = skeleton
            .joint_index(database.hips_joint_name())
            .ok_or_else(|| MotionMatchingJobError::UnknownHips { name: database.hips_joint_name().to_owned(), valid: skeleton.joint_names().join(", ") })?;
        let valid = || database.clips().iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", ");
        for (index, expected) in database.clips().iter().enumerate() {
            let found = clips.get(index).map_or("", |c| c.name());
            if found != expected.name {
                return Err(MotionMatchingJobError::WrongClip { index, expected: expected.name.clone(), found: found.to_owned(), valid: valid() });
            }
        }
        if clips.len() != database.clips().len() {
            let index = database.clips().len();
            return Err(MotionMatchingJobError::WrongClip { index, expected: String::new(), found: clips[index].name().to_owned(), valid: valid() });
        }
        let positive = |v: f32| v.is_finite() && v > 0.0;
        if !positive(settings.search_interval_seconds) {
            return Err(MotionMatchingJobError::BadSetting { what: "search_interval_seconds", rule: "finite and > 0" });
        }
        if !positive(settings.inertialization_halflife_seconds) {
            return Err(MotionMatchingJobError::BadSetting { what: "inertialization_halflife_seconds", rule: "finite and > 0" });
        }
        for (what, v) in [
            ("switch_threshold", settings.switch_threshold),
            ("same_clip_window_seconds", settings.same_clip_window_seconds),
            ("resample_distance_m", settings.resample_distance_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(MotionMatchingJobError::BadSetting { what, rule: "finite and >= 0" });
            }
        }
        let clip_allowed = database.clip_mask(&settings.require_tags, &settings.exclude_tags);
        let first =
            (0..database.frame_count()).find(|&f| database.is_searchable(f, &clip_allowed)).ok_or_else(|| MotionMatchingJobError::NothingSearchable {
                require: settings.require_tags.clone(),
                exclude: settings.exclude_tags.clone(),
                valid: database.clips().iter().map(|c| format!("'{}': {:?}", c.name, c.tags)).collect::<Vec<_>>().join(", "),
            })?;
        // The anchor: the highest joint at or above the hips any clip animates.
        let mut anchor = hips;
        let mut above = skeleton.parent(hips);
        while let Some(a) = above {
            let animated = |h: &[crate::clip::TrackHeader]| h.iter().any(|h| h.joint as usize == a);
            if clips.iter().any(|c| animated(c.translation_tracks()) || animated(c.rotation_tracks()) || animated(c.scale_tracks())) {
                anchor = a;
            }
            above = skeleton.parent(a);
        }
        let mut chain = Vec::new();
        let mut j = hips;
        while j != anchor {
            chain.push(j);
            j = skeleton.parent(j).unwrap_or(anchor);
        }
        chain.reverse();
        let root = Root { anchor, chain, frame: RootFrame::of(skeleton, anchor) };
        let mut context = SamplingContext::new(0);
        let mut pose = skeleton.rest_pose().to_vec();
        let mut clip_ends = Vec::with_capacity(clips.len());
        for clip in clips {
            if clip.joint_count() != skeleton.joint_count() {
                return Err(JobError::SkeletonMismatch {
                    clip: clip.name().to_owned(),
                    clip_joints: clip.joint_count(),
                    skeleton_joints: skeleton.joint_count(),
                }
                .into());
            }
            context.reserve(clip.track_count());
            let looping = clip.loop_mode() != LoopMode::Once;
            let index = clip_ends.len();
            let mut at = |t: f32| -> Result<Ground, MotionMatchingJobError> {
                context.invalidate();
                SamplingJob { skeleton, clip, time_seconds: t, loop_mode: LoopMode::Once, context: &mut context, output: &mut pose }.run()?;
                Ok(root.ground(&pose, database.root_yaw_offset(index, t, looping)))
            };
            let (start, end) = (at(0.0)?, at(clip.duration_seconds())?);
            clip_ends.push((looping, start, end));
        }
        context.invalidate();
        let (clip, time_seconds) = database.frame_clip(first).unwrap_or((0, 0.0));
        let joints = skeleton.joint_count();
        Ok(Self {
            settings,
            clip_allowed,
            root,
            hips_now: clip_ends.get(clip).map_or(Ground::default(), |e| e.1),
            clip_ends,
            clip,
            time_seconds,
            since_search: 0.0,
            last_desired: vec![TrajectoryPoint::default(); database.trajectory_frames().len()],
            offsets: vec![Offset::default(); joints],
            previous: skeleton.rest_pose().to_vec(),
            scratch: skeleton.rest_pose().to_vec(),
            context,
            query: vec![0.0; database.feature_count()],
            order: Vec::with_capacity(database.frame_count().div_ceil(super::LARGE_BOX)),
            started: false,
            offsets_active: false,
            best_cost: 0.0,
            stats: MatcherStats::default(),
            max_tracks: clips.iter().map(|c| c.track_count()).max().unwrap_or(0),
        })
    }

    /// The database clip playing and its time (seconds).
    pub fn playing(&self) -> (usize, f32) {
        (self.clip, self.time_seconds)
    }
    /// Counters: frames, searches, switches.
    pub fn stats(&self) -> MatcherStats {
        self.stats
    }
    /// The settings.
    pub fn settings(&self) -> &MatcherSettings {
        &self.settings
    }
    /// Starts playing `clip` at `time_seconds` on the next run, without a
    /// search nor inertialisation (a teleport, e.g. at spawn).
    pub fn play(&mut self, clip: usize, time_seconds: f32) {
        if let Some(&(_, start, _)) = self.clip_ends.get(clip) {
            self.clip = clip;
            self.time_seconds = time_seconds.max(0.0);
            self.hips_now = start;
            self.started = false;
            self.context.invalidate();
            self.offsets.iter_mut().for_each(|o| *o = Offset::default());
            self.offsets_active = false;
        }
    }
    /// Bytes this matcher holds (buffers included).
    pub fn memory_bytes(&self) -> usize {
        use core::mem::size_of;
        size_of::<Self>()
            + self.clip_allowed.capacity()
            + self.clip_ends.capacity() * size_of::<(bool, Ground, Ground)>()
            + self.last_desired.capacity() * size_of::<TrajectoryPoint>()
            + self.offsets.capacity() * size_of::<Offset>()
            + (self.previous.capacity() + self.scratch.capacity()) * size_of::<JointTransform<M>>()
            + self.context.memory_bytes()
            + self.query.capacity() * 4
            + self.order.capacity() * 8
    }
}

/// Where the root motion is read and taken out: the anchor joint (the
/// highest joint at or above the hips any clip animates), the joints from
/// below it down to the hips, and the anchor's rest-pose parent frame.
#[derive(Clone, Debug)]
struct Root<M: MathBackend> {
    anchor: usize,
    chain: Vec<usize>,
    frame: RootFrame<M>,
}

impl<M: MathBackend> Root<M> {
    /// The model-space hips of a local pose.
    fn hips_model(&self, pose: &[JointTransform<M>]) -> JointTransform<M> {
        let mut m = self.frame.to_model(&pose[self.anchor]);
        for &j in &self.chain {
            let c = &pose[j];
            let s = M::vec3_to_array(m.scale);
            m = JointTransform {
                translation: M::vec3_add(m.translation, M::quat_rotate_vec3(m.rotation, M::vec3_mul(m.scale, c.translation))),
                rotation: M::quat_mul(m.rotation, c.rotation),
                scale: M::vec3_scale(c.scale, (s[0] + s[1] + s[2]) / 3.0),
            };
        }
        m
    }
    /// The root's ground frame in a local pose: the hips on the ground,
    /// their facing turned by `yaw_offset` (the database's smoothing).
    fn ground(&self, pose: &[JointTransform<M>], yaw_offset: f32) -> Ground {
        let model = self.hips_model(pose);
        let [x, _, z] = M::vec3_to_array(model.translation);
        let [fx, _, fz] = M::vec3_to_array(M::quat_rotate_vec3(model.rotation, M::vec3(0.0, 0.0, 1.0)));
        let yaw = if fx * fx + fz * fz > 1e-12 { fx.atan2(fz) } else { 0.0 };
        Ground { position_xz: [x, z], yaw: wrap_angle(yaw + yaw_offset) }
    }
    /// Moves the anchor so the hips' ground frame (`ground`) is the origin facing `+Z`.
    fn strip(&self, ground: Ground, pose: &mut [JointTransform<M>]) {
        let mut model = self.frame.to_model(&pose[self.anchor]);
        let (s, c) = (-0.5 * ground.yaw).sin_cos();
        let turn = M::quat(0.0, s, 0.0, c);
        let [x, y, z] = M::vec3_to_array(model.translation);
        model.translation = M::quat_rotate_vec3(turn, M::vec3(x - ground.position_xz[0], y, z - ground.position_xz[1]));
        model.rotation = M::quat_normalize(M::quat_mul(turn, model.rotation));
        pose[self.anchor] = self.frame.to_local(&model);
    }
}

/// One frame of motion matching for one character: see the module docs.
///
/// Validation ([`MotionMatchingJob::validate`]): `clips` are as many as
/// the database's and on the skeleton's joint count, as when `state` was
/// made (the names were checked then); `desired` has one point per
/// trajectory sample; `output` has one transform per joint;
/// `delta_seconds` is finite and `>= 0`.
pub struct MotionMatchingJob<'a, M: MathBackend = GlamBackend> {
    /// The character's skeleton.
    pub skeleton: &'a Skeleton<M>,
    /// The database searched.
    pub database: &'a MotionDatabase,
    /// Its clips, in its order (as given to [`MotionMatcher::new`]).
    pub clips: &'a [Clip<M>],
    /// The desired future: one point per [`MotionDatabase::trajectory_seconds`],
    /// in the character's root frame (e.g. from [`super::Trajectory::predict`]).
    pub desired: &'a [TrajectoryPoint],
    /// Seconds since the last frame.
    pub delta_seconds: f32,
    /// The character's matcher.
    pub state: &'a mut MotionMatcher<M>,
    /// The local pose, hips at the origin facing `+Z` (the root motion is returned).
    pub output: &'a mut [JointTransform<M>],
}

impl<M: MathBackend> MotionMatchingJob<'_, M> {
    /// Checks the rules in the type's docs.
    pub fn validate(&self) -> Result<(), MotionMatchingJobError> {
        let joints = self.skeleton.joint_count();
        let state = &*self.state;
        if self.clips.len() != state.clip_ends.len() || self.clips.iter().any(|c| c.joint_count() != joints) || state.offsets.len() != joints {
            return Err(MotionMatchingJobError::StaleMatcher {
                expected_clips: state.clip_ends.len(),
                expected_joints: state.offsets.len(),
                clips: self.clips.len(),
                joints,
            });
        }
        if self.desired.len() != self.database.trajectory_frames().len() || state.last_desired.len() != self.desired.len() {
            return Err(MotionMatchingJobError::TrajectoryLength { found: self.desired.len(), expected: self.database.trajectory_frames().len() });
        }
        if self.output.len() != joints {
            return Err(JobError::LengthMismatch { what: "motion matching output", actual: self.output.len(), expected: joints }.into());
        }
        if !(self.delta_seconds.is_finite() && self.delta_seconds >= 0.0) {
            return Err(JobError::NonFinite { what: "motion matching delta_seconds", value: self.delta_seconds }.into());
        }
        if self.desired.iter().any(|p| p.position_xz.iter().chain(&p.direction_xz).any(|v| !v.is_finite())) {
            return Err(JobError::NonFinite { what: "desired trajectory", value: f32::NAN }.into());
        }
        Ok(())
    }

    /// Validates, then plays one frame (see the module docs).
    pub fn run(self) -> Result<MatchOutcome<M>, MotionMatchingJobError> {
        self.validate()?;
        let Self { skeleton, database, clips, desired, delta_seconds: dt, state, output } = self;
        let halflife = state.settings.inertialization_halflife_seconds;

        // 1. Advance the playhead; sample; take the root motion out.
        let (looping, start, end) = state.clip_ends[state.clip];
        let duration = clips[state.clip].duration_seconds();
        let mut t = state.time_seconds + dt;
        let mut laps = 0u32;
        if looping && duration > 0.0 {
            while t > duration && laps < 8 {
                t -= duration;
                laps += 1;
            }
            t = t.min(duration);
        } else {
            t = t.min(duration);
        }
        SamplingJob { skeleton, clip: &clips[state.clip], time_seconds: t, loop_mode: LoopMode::Once, context: &mut state.context, output }.run()?;
        let now = state.root.ground(output, database.root_yaw_offset(state.clip, t, looping));
        let mut delta = if laps == 0 { state.hips_now.to(now) } else { state.hips_now.to(end) };
        for _ in 1..laps {
            delta = delta.then(start.to(end));
        }
        if laps > 0 {
            delta = delta.then(start.to(now));
        }
        if !state.started {
            delta = Ground::default();
        }
        state.root.strip(now, output);
        state.time_seconds = t;
        state.hips_now = now;

        // 2. Decay the offsets and add them (none left a second or so after a
        // switch: then nothing is done).
        if state.offsets_active {
            let y = 2.0 * core::f32::consts::LN_2 / halflife.max(1e-5);
            let eydt = (-y * dt).exp();
            let mut largest = 0.0f32;
            for (pose, offset) in output.iter_mut().zip(state.offsets.iter_mut()) {
                decay(&mut offset.translation, &mut offset.translation_velocity, y, eydt, dt);
                decay(&mut offset.rotation, &mut offset.rotation_velocity, y, eydt, dt);
                let o = offset.translation;
                for v in o.iter().chain(&offset.rotation).chain(&offset.translation_velocity).chain(&offset.rotation_velocity) {
                    largest = largest.max(v.abs());
                }
                let p = M::vec3_to_array(pose.translation);
                pose.translation = M::vec3(p[0] + o[0], p[1] + o[1], p[2] + o[2]);
                pose.rotation = M::quat_normalize(M::quat_mul(from_rotation_vector::<M>(offset.rotation), pose.rotation));
            }
            // Below a micrometre / microradian (and per second) they are gone.
            if largest < OFFSET_EPSILON {
                state.offsets.iter_mut().for_each(|o| *o = Offset::default());
                state.offsets_active = false;
            }
        }

        // 3. Search when due; switch when clearly better.
        state.since_search += dt;
        let mut current = database.frame_at(state.clip, t);
        let current_searchable = database.is_searchable(current, &state.clip_allowed);
        let moved = state.last_desired.iter().zip(desired).any(|(a, b)| {
            let (dx, dz) = (a.position_xz[0] - b.position_xz[0], a.position_xz[1] - b.position_xz[1]);
            dx * dx + dz * dz > state.settings.resample_distance_m * state.settings.resample_distance_m
        });
        let due = !state.started || !current_searchable || moved || state.since_search >= state.settings.search_interval_seconds;
        let mut switched = false;
        if due && database.fill_query(current, desired, &mut state.query) {
            state.since_search = 0.0;
            state.last_desired.copy_from_slice(desired);
            state.stats.searches += 1;
            let current_cost = if current_searchable { database.frame_cost(current, &state.query) } else { f32::INFINITY };
            let start_at = current_searchable.then_some(current);
            if let Some((best, cost)) = database.search_masked(&state.query, &state.clip_allowed, start_at, &mut state.order) {
                state.best_cost = cost;
                let (best_clip, best_time) = database.frame_clip(best).unwrap_or((state.clip, t));
                // How far the best frame is from the playhead (around the lap for a looping clip).
                let mut apart = (best_time - t).abs();
                if looping && duration > 0.0 {
                    apart = apart.min(duration - apart);
                }
                let same = best_clip == state.clip && apart <= state.settings.same_clip_window_seconds;
                if !same && (cost + state.settings.switch_threshold < current_cost || !current_searchable) {
                    switch_to(skeleton, database, clips, state, output, best_clip, best_time, dt)?;
                    current = best;
                    switched = true;
                }
            }
        }
        state.previous.copy_from_slice(output);
        state.started = true;
        state.stats.frames += 1;
        state.stats.switches += switched as u64;
        let (s, c) = (0.5 * delta.yaw).sin_cos();
        let root_motion = RootMotion { translation: M::vec3(delta.position_xz[0], 0.0, delta.position_xz[1]), rotation: M::quat(0.0, s, 0.0, c) };
        Ok(MatchOutcome { root_motion, searched: due, switched, frame: current, best_cost: state.best_cost })
    }
}

/// Switches `state` to `clip` at `time`: `output` holds the pose this frame
/// would have shown (the source); the new offsets make it show exactly that
/// and carry its velocity (when the matcher was already playing).
#[allow(clippy::too_many_arguments)]
fn switch_to<M: MathBackend>(
    skeleton: &Skeleton<M>,
    database: &MotionDatabase,
    clips: &[Clip<M>],
    state: &mut MotionMatcher<M>,
    output: &mut [JointTransform<M>],
    clip: usize,
    time: f32,
    dt: f32,
) -> Result<(), MotionMatchingJobError> {
    // The destination one frame earlier, for its velocity.
    let before = (time - dt).max(0.0);
    state.context.invalidate();
    SamplingJob { skeleton, clip: &clips[clip], time_seconds: before, loop_mode: LoopMode::Once, context: &mut state.context, output: &mut state.scratch }
        .run()?;
    let looping = state.clip_ends[clip].0;
    let ground_before = state.root.ground(&state.scratch, database.root_yaw_offset(clip, before, looping));
    state.root.strip(ground_before, &mut state.scratch);
    // Destination velocities, kept in the offsets' velocity slots for now.
    let with_velocity = state.started && dt > 0.0 && time - before > 0.0;
    if with_velocity {
        // The destination's earlier pose waits in the offsets until they are set below.
        for (o, q) in state.offsets.iter_mut().zip(state.scratch.iter()) {
            o.translation = M::vec3_to_array(q.translation);
            o.rotation = rotation_vector::<M>(q.rotation);
        }
    }
    state.context.invalidate();
    SamplingJob { skeleton, clip: &clips[clip], time_seconds: time, loop_mode: LoopMode::Once, context: &mut state.context, output: &mut state.scratch }
        .run()?;
    let ground = state.root.ground(&state.scratch, database.root_yaw_offset(clip, time, looping));
    state.root.strip(ground, &mut state.scratch);
    let inv_dt = if with_velocity { 1.0 / dt } else { 0.0 };
    for j in 0..output.len() {
        let (src, dst, prev) = (output[j], state.scratch[j], state.previous[j]);
        let o = &mut state.offsets[j];
        let (dst_before_t, dst_before_r) = (o.translation, from_rotation_vector::<M>(o.rotation));
        let (src_t, dst_t) = (M::vec3_to_array(src.translation), M::vec3_to_array(dst.translation));
        o.translation = sub3(src_t, dst_t);
        o.rotation = rotation_vector::<M>(M::quat_mul(src.rotation, M::quat_conjugate(dst.rotation)));
        if with_velocity {
            let src_v = sub3(src_t, M::vec3_to_array(prev.translation));
            let dst_v = sub3(dst_t, dst_before_t);
            o.translation_velocity = [(src_v[0] - dst_v[0]) * inv_dt, (src_v[1] - dst_v[1]) * inv_dt, (src_v[2] - dst_v[2]) * inv_dt];
            let src_w = rotation_vector::<M>(M::quat_mul(src.rotation, M::quat_conjugate(prev.rotation)));
            let dst_w = rotation_vector::<M>(M::quat_mul(dst.rotation, M::quat_conjugate(dst_before_r)));
            o.rotation_velocity = [(src_w[0] - dst_w[0]) * inv_dt, (src_w[1] - dst_w[1]) * inv_dt, (src_w[2] - dst_w[2]) * inv_dt];
        } else {
            o.translation_velocity = [0.0; 3];
            o.rotation_velocity = [0.0; 3];
        }
        if !state.started {
            // The first frame starts cleanly on the best frame.
            *o = Offset::default();
            output[j] = dst;
        } else {
            output[j].scale = dst.scale;
        }
    }
    state.clip = clip;
    state.time_seconds = time;
    state.hips_now = ground;
    state.offsets_active = state.started;
    Ok(())
}
