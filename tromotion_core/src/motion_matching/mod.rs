//! Motion matching: a database of every frame of a set of clips, described
//! by a feature vector of the character's local motion, and an exact
//! nearest-neighbour search over it.
//!
//! # Features (per database frame, in the character's root frame)
//! The root frame is the hips joint projected onto the ground (`y = 0`),
//! facing along the hips' forward axis (`+Z`) projected onto the ground and
//! averaged over [`DatabaseSettings::facing_smoothing_seconds`] either side
//! (the database keeps, per frame, that facing minus the hips' own, so the
//! runtime's root motion uses the same root).
//! For each frame, in order:
//! - left and right foot positions (3 + 3),
//! - left and right foot velocities (3 + 3, per second),
//! - hips velocity (3, per second),
//! - the future root positions `x, z` at each of
//!   [`DatabaseSettings::trajectory_frames`] (2 per sample),
//! - the future facing directions `x, z` there (2 per sample).
//!
//! Each group is normalised by its standard deviation over the database
//! (one scale per group, so a group's dimensions keep their relative sizes;
//! at least 5 cm for foot positions, 0.1 m/s for velocities, 0.1 m for
//! trajectory positions and 0.2 for facing directions)
//! and weighted ([`FeatureWeights`]); the cost of a frame is the squared
//! distance between its vector and the query's.
//!
//! # Frames that are not searched
//! The last `max(trajectory_frames)` frames of a play-once clip have no
//! future to describe and are left out; so are frames whose clip is tagged
//! with a tag the search excludes ([`MotionDatabase::search`]), and frames
//! marked unusable ([`MotionDatabase::exclude_range`], `mm-build --exclude`).

mod controller;
mod file;
mod matcher;
mod search;
mod trajectory;

pub use controller::{LocomotionInput, MotionMatchingController};
pub use file::{DatabaseFileError, DATABASE_FORMAT_VERSION, MAX_DATABASE_FILE_BYTES};

pub use matcher::{MatchOutcome, MatcherSettings, MatcherStats, MotionMatcher, MotionMatchingJob, MotionMatchingJobError};
pub use search::{LARGE_BOX, SMALL_BOX};
use trajectory::wrap_angle;
pub use trajectory::{direction_of_yaw, to_root_frame, yaw_of_direction, Trajectory, TrajectoryPoint, TrajectorySettings};

use crate::clip::Clip;
use crate::local_to_model::LocalToModelJob;
use crate::loop_mode::LoopMode;
use crate::math::MathBackend;
use crate::sampling::{SamplingContext, SamplingJob};
use crate::skeleton::Skeleton;
use serde::{Deserialize, Serialize};

/// Weights of the feature groups (each group normalised first).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FeatureWeights {
    /// Foot positions.
    pub foot_position: f32,
    /// Foot velocities.
    pub foot_velocity: f32,
    /// Hips velocity.
    pub hip_velocity: f32,
    /// Future root positions (default 2, twice a pose group: the
    /// trajectory the player asks for must outweigh carrying on with the
    /// gait playing, or a walk never turns into a run).
    pub trajectory_position: f32,
    /// Future facing directions.
    pub trajectory_direction: f32,
}

impl Default for FeatureWeights {
    fn default() -> Self {
        Self { foot_position: 0.75, foot_velocity: 1.0, hip_velocity: 1.0, trajectory_position: 2.0, trajectory_direction: 1.5 }
    }
}

/// How a database is built.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DatabaseSettings {
    /// The joints the features describe.
    pub left_foot: String,
    /// See `left_foot`.
    pub right_foot: String,
    /// The hips (root of the trajectory).
    pub hips: String,
    /// Frames per second of the database.
    pub sample_rate_hz: f32,
    /// Future trajectory samples, in database frames ahead (default 20, 40, 60).
    pub trajectory_frames: Vec<u32>,
    /// Group weights.
    pub weights: FeatureWeights,
    /// The root's facing is the hips' forward axis averaged over this many
    /// seconds either side of each frame (0: the hips' own, swaying with
    /// every stride; default 0.5, a whole walk cycle's window).
    pub facing_smoothing_seconds: f32,
}

impl Default for DatabaseSettings {
    fn default() -> Self {
        Self {
            left_foot: "foot.L".into(),
            right_foot: "foot.R".into(),
            hips: "hips".into(),
            sample_rate_hz: 60.0,
            trajectory_frames: vec![20, 40, 60],
            weights: FeatureWeights::default(),
            facing_smoothing_seconds: 0.5,
        }
    }
}

/// Why a database could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MotionMatchingError {
    /// A joint named in the settings is not in the skeleton.
    #[error("joint '{name}' ({role}) is not in the skeleton; valid joints: {valid}")]
    UnknownJoint {
        /// The name.
        name: String,
        /// `left_foot`, `right_foot` or `hips`.
        role: &'static str,
        /// The skeleton's joint names.
        valid: String,
    },
    /// A setting is out of range.
    #[error("{what} is out of range ({rule})")]
    BadSetting {
        /// Which setting.
        what: &'static str,
        /// The rule.
        rule: &'static str,
    },
    /// A clip is for another skeleton, or sampling failed.
    #[error("clip '{clip}': {reason}")]
    Clip {
        /// The clip.
        clip: String,
        /// Why.
        reason: String,
    },
    /// The clips give no searchable frame (all shorter than the trajectory).
    #[error("no frame can be searched: every clip is shorter than the trajectory ({frames} frames ahead)")]
    Empty {
        /// The longest trajectory sample.
        frames: u32,
    },
}

/// One clip of a database.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DatabaseClip {
    /// The clip's name.
    pub name: String,
    /// Tags (`locomotion`, `crouch`, …) for restricting searches.
    pub tags: Vec<String>,
    /// Its first frame in the database.
    pub first_frame: u32,
    /// Frames it holds (all searchable but the excluded end of a play-once clip).
    pub frame_count: u32,
    /// Frames at its end that are not searched.
    pub excluded_end: u32,
}

/// Every frame of a set of clips, as normalised, weighted feature vectors,
/// searchable for the frame that best matches a query.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionDatabase {
    pub(crate) dims: usize,
    pub(crate) sample_rate_hz: f32,
    pub(crate) clips: Vec<DatabaseClip>,
    /// `frames × dims`, normalised and weighted.
    pub(crate) features: Vec<f32>,
    /// Per dimension: the mean subtracted and the scale applied (normalisation × weight).
    pub(crate) mean: Vec<f32>,
    pub(crate) scale: Vec<f32>,
    pub(crate) large: search::Boxes,
    pub(crate) small: search::Boxes,
    /// The future trajectory samples, in frames ahead (empty for a database
    /// of features computed elsewhere: it cannot drive a [`MotionMatcher`]).
    pub(crate) trajectory_frames: Vec<u32>,
    /// The joints the features describe: left foot, right foot, hips.
    pub(crate) joints: [String; 3],
    /// Per frame: the root's facing minus the hips' own (radians; see
    /// [`DatabaseSettings::facing_smoothing_seconds`]); empty without a trajectory.
    pub(crate) root_yaw_offsets: Vec<f32>,
    /// Frames never searched (marked unusable), one bit per frame; empty
    /// when none is.
    pub(crate) excluded: Vec<u64>,
}

/// The smallest standard deviation each group is normalised by (metres,
/// metres per second, unit directions), in group order.
const GROUP_SCALE_FLOORS: [f32; 5] = [0.05, 0.1, 0.1, 0.1, 0.2];

/// The feature groups' sizes, in order.
fn groups(trajectory: usize) -> [usize; 5] {
    [6, 6, 3, 2 * trajectory, 2 * trajectory]
}

/// The horizontal root frame of a model-space hips matrix: position on the
/// ground, forward direction (unit, `x, z`).
fn root_frame<M: MathBackend>(hips: &M::Mat4) -> ([f32; 3], [f32; 2]) {
    let p = M::vec3_to_array(M::mat4_transform_point(hips, M::vec3(0.0, 0.0, 0.0)));
    let f = M::vec3_to_array(M::mat4_transform_vector(hips, M::vec3(0.0, 0.0, 1.0)));
    let len = (f[0] * f[0] + f[2] * f[2]).sqrt();
    let dir = if len > 1e-6 { [f[0] / len, f[2] / len] } else { [0.0, 1.0] };
    ([p[0], 0.0, p[2]], dir)
}

/// The ground frame of a model-space hips matrix as a matrix (translation
/// on the ground, yaw).
fn ground_matrix<M: MathBackend>(hips: &M::Mat4) -> M::Mat4 {
    let (p, dir) = root_frame::<M>(hips);
    let yaw = dir[0].atan2(dir[1]);
    let (s, c) = (0.5 * yaw).sin_cos();
    M::mat4_from_trs(M::vec3(p[0], 0.0, p[2]), M::quat(0.0, s, 0.0, c), M::vec3(1.0, 1.0, 1.0))
}

/// `v` (a model-space vector) in a root frame facing `dir`.
fn to_root(v: [f32; 3], dir: [f32; 2]) -> [f32; 3] {
    // Root axes: forward = (dir.x, 0, dir.z), right = (dir.z, 0, -dir.x).
    [v[0] * dir[1] - v[2] * dir[0], v[1], v[0] * dir[0] + v[2] * dir[1]]
}

impl MotionDatabase {
    /// Builds a database of `clips` (with their tags) on `skeleton`.
    pub fn build<M: MathBackend>(skeleton: &Skeleton<M>, clips: &[(&Clip<M>, &[&str])], settings: &DatabaseSettings) -> Result<Self, MotionMatchingError> {
        let joint = |name: &str, role| {
            skeleton.joint_index(name).ok_or_else(|| MotionMatchingError::UnknownJoint {
                name: name.to_owned(),
                role,
                valid: skeleton.joint_names().join(", "),
            })
        };
        let (lf, rf, hips) = (joint(&settings.left_foot, "left_foot")?, joint(&settings.right_foot, "right_foot")?, joint(&settings.hips, "hips")?);
        if !(settings.sample_rate_hz.is_finite() && settings.sample_rate_hz > 0.0 && settings.sample_rate_hz <= 1000.0) {
            return Err(MotionMatchingError::BadSetting { what: "sample_rate_hz", rule: "0 < rate <= 1000" });
        }
        if !(settings.facing_smoothing_seconds.is_finite() && (0.0..=2.0).contains(&settings.facing_smoothing_seconds)) {
            return Err(MotionMatchingError::BadSetting { what: "facing_smoothing_seconds", rule: "0 <= seconds <= 2" });
        }
        if settings.trajectory_frames.is_empty() || settings.trajectory_frames.len() > 8 || settings.trajectory_frames.iter().any(|&f| f == 0 || f > 10_000) {
            return Err(MotionMatchingError::BadSetting { what: "trajectory_frames", rule: "1 to 8 samples, each 1..=10000 frames ahead" });
        }
        let w = settings.weights;
        if [w.foot_position, w.foot_velocity, w.hip_velocity, w.trajectory_position, w.trajectory_direction].iter().any(|x| !x.is_finite() || *x < 0.0) {
            return Err(MotionMatchingError::BadSetting { what: "weights", rule: "finite and >= 0" });
        }
        let traj = settings.trajectory_frames.clone();
        let ahead = traj.iter().copied().max().unwrap_or(0) as usize;
        let dims: usize = groups(traj.len()).iter().sum();
        let dt = 1.0 / settings.sample_rate_hz;
        let mut raw: Vec<f32> = Vec::new();
        let mut out_clips = Vec::new();
        let mut yaw_offsets: Vec<f32> = Vec::new();
        let settings_smooth = (settings.facing_smoothing_seconds * settings.sample_rate_hz).round() as usize;
        let mut pose = skeleton.rest_pose().to_vec();
        let mut model = vec![M::mat4_identity(); skeleton.joint_count()];
        for (clip, tags) in clips {
            if clip.joint_count() != skeleton.joint_count() {
                return Err(MotionMatchingError::Clip {
                    clip: clip.name().to_owned(),
                    reason: format!("built for {} joints, the skeleton has {}", clip.joint_count(), skeleton.joint_count()),
                });
            }
            let looping = clip.loop_mode() != LoopMode::Once;
            let frames = ((clip.duration_seconds() * settings.sample_rate_hz).floor() as usize + 1).min(10_000_000);
            // Model-space hips and feet of every frame (and, looping, the frames ahead).
            let total = if looping { frames + ahead + 1 } else { frames };
            let mut context = SamplingContext::for_clip(clip);
            let mut track: Vec<(M::Mat4, [f32; 3], [f32; 3])> = Vec::with_capacity(total + settings_smooth);
            let duration = clip.duration_seconds();
            let mut sample_at = |t: f32, model: &mut Vec<M::Mat4>| {
                SamplingJob { skeleton, clip, time_seconds: t, loop_mode: LoopMode::Once, context: &mut context, output: &mut pose }
                    .run()
                    .and_then(|_| LocalToModelJob { skeleton, input: &pose, output: model }.run())
                    .map_err(|e| MotionMatchingError::Clip { clip: clip.name().to_owned(), reason: e.to_string() })
            };
            // Looping clips keep moving: past the end, the hips of the next
            // lap are this lap's moved by one lap's ground motion (start → end).
            let lap = if looping && duration > 0.0 {
                sample_at(0.0, &mut model)?;
                let start = ground_matrix::<M>(&model[hips]);
                sample_at(duration, &mut model)?;
                M::mat4_mul(&ground_matrix::<M>(&model[hips]), &M::mat4_inverse(&start))
            } else {
                M::mat4_identity()
            };
            // Frames from `-smooth` (the window's reach before the start) to `total`.
            let smooth = settings_smooth;
            let inverse_lap = M::mat4_inverse(&lap);
            for k in -(smooth as i64)..total as i64 {
                let t = k as f32 * dt;
                let laps = if looping && duration > 0.0 { (t / duration).floor() as i64 } else { 0 };
                let local = if looping && duration > 0.0 { (t - laps as f32 * duration).clamp(0.0, duration) } else { t.clamp(0.0, duration) };
                sample_at(local, &mut model)?;
                let mut hips_model = model[hips];
                for _ in 0..laps.unsigned_abs().min(1000) {
                    hips_model = M::mat4_mul(if laps > 0 { &lap } else { &inverse_lap }, &hips_model);
                }
                let at = |j: usize| M::vec3_to_array(M::mat4_transform_point(&model[j], M::vec3(0.0, 0.0, 0.0)));
                track.push((hips_model, at(lf), at(rf)));
            }
            // The root frame of each frame: the hips on the ground, facing the
            // hips' forward axis averaged over the smoothing window (the hips
            // sway within each step; a root that sways with them would make
            // the trajectory features sway too).
            let raw_dirs: Vec<[f32; 2]> = track.iter().map(|h| root_frame::<M>(&h.0).1).collect();
            let roots: Vec<([f32; 3], [f32; 2])> = (0..track.len())
                .map(|k| {
                    let (lo, hi) = (k.saturating_sub(smooth), (k + smooth).min(track.len() - 1));
                    let (mut x, mut z) = (0.0f32, 0.0f32);
                    for d in &raw_dirs[lo..=hi] {
                        x += d[0];
                        z += d[1];
                    }
                    let len = (x * x + z * z).sqrt();
                    let dir = if len > 1e-6 { [x / len, z / len] } else { raw_dirs[k] };
                    (root_frame::<M>(&track[k].0).0, dir)
                })
                .collect();
            let searchable = if looping { frames } else { frames.saturating_sub(ahead) };
            let first = raw.len() / dims;
            for i in 0..frames {
                let here = i + smooth;
                let (root, dir) = roots[here];
                let d = raw_dirs[here];
                yaw_offsets.push(wrap_angle(dir[0].atan2(dir[1]) - d[0].atan2(d[1])));
                let rel = |p: [f32; 3]| to_root([p[0] - root[0], p[1] - root[1], p[2] - root[2]], dir);
                // Velocities by the backward difference (forward at the first frame of a play-once clip).
                let (i0, i1) = if here == 0 { (0, 1.min(track.len() - 1)) } else { (here - 1, here) };
                let span = (i1 - i0).max(1) as f32 * dt;
                let vel = |a: [f32; 3], b: [f32; 3]| to_root([(b[0] - a[0]) / span, (b[1] - a[1]) / span, (b[2] - a[2]) / span], dir);
                raw.extend(rel(track[here].1));
                raw.extend(rel(track[here].2));
                raw.extend(vel(track[i0].1, track[i1].1));
                raw.extend(vel(track[i0].2, track[i1].2));
                let hips_at = |k: usize| M::vec3_to_array(M::mat4_transform_point(&track[k].0, M::vec3(0.0, 0.0, 0.0)));
                raw.extend(vel(hips_at(i0), hips_at(i1)));
                for &f in &traj {
                    let k = (here + f as usize).min(track.len() - 1);
                    let r = rel(roots[k].0);
                    raw.extend([r[0], r[2]]);
                }
                for &f in &traj {
                    let k = (here + f as usize).min(track.len() - 1);
                    let d = roots[k].1;
                    let r = to_root([d[0], 0.0, d[1]], dir);
                    raw.extend([r[0], r[2]]);
                }
            }
            out_clips.push(DatabaseClip {
                name: clip.name().to_owned(),
                tags: tags.iter().map(|t| t.to_string()).collect(),
                first_frame: first as u32,
                frame_count: frames as u32,
                excluded_end: (frames - searchable) as u32,
            });
        }
        if out_clips.iter().all(|c| c.frame_count == c.excluded_end) {
            return Err(MotionMatchingError::Empty { frames: ahead as u32 });
        }
        // Normalise: per dimension mean, per group one standard deviation.
        let frames = raw.len() / dims;
        let mut mean = vec![0.0f64; dims];
        for row in raw.chunks_exact(dims) {
            for (m, &v) in mean.iter_mut().zip(row) {
                *m += v as f64;
            }
        }
        mean.iter_mut().for_each(|m| *m /= frames.max(1) as f64);
        let weights = [w.foot_position, w.foot_velocity, w.hip_velocity, w.trajectory_position, w.trajectory_direction];
        let mut scale = vec![0.0f32; dims];
        let mut start = 0;
        for ((size, weight), floor) in groups(traj.len()).into_iter().zip(weights).zip(GROUP_SCALE_FLOORS) {
            let mut var = 0.0f64;
            for row in raw.chunks_exact(dims) {
                for d in start..start + size {
                    var += (row[d] as f64 - mean[d]).powi(2);
                }
            }
            // At least the group's floor: a database that never turns must
            // not magnify the little sway its facings have into big costs.
            let std = (var / (frames.max(1) * size) as f64).sqrt().max(floor as f64);
            let s = weight as f64 / std;
            scale[start..start + size].iter_mut().for_each(|x| *x = s as f32);
            start += size;
        }
        let mean: Vec<f32> = mean.into_iter().map(|m| m as f32).collect();
        let features: Vec<f32> =
            raw.chunks_exact(dims).flat_map(|row| row.iter().zip(&mean).zip(&scale).map(|((v, m), s)| (v - m) * s).collect::<Vec<_>>()).collect();
        let joints = [settings.left_foot.clone(), settings.right_foot.clone(), settings.hips.clone()];
        let mut db = Self::from_parts(dims, settings.sample_rate_hz, out_clips, features, mean, scale).with_trajectory(traj, joints);
        db.root_yaw_offsets = yaw_offsets;
        Ok(db)
    }

    /// A database of already normalised, weighted features (`frames × dims`,
    /// frame-major) and its clip table, e.g. computed by another tool or
    /// synthesised for benchmarks; queries are used as given (no
    /// normalisation). `None` when the lengths do not fit.
    pub fn from_normalized_features(dims: usize, sample_rate_hz: f32, clips: Vec<DatabaseClip>, features: Vec<f32>) -> Option<Self> {
        let frames = features.len().checked_div(dims)?;
        let fits = features.len() == frames * dims
            && clips.iter().all(|c| (c.first_frame as usize + c.frame_count as usize) <= frames && c.excluded_end <= c.frame_count);
        (fits && features.iter().all(|v| v.is_finite())).then(|| Self::from_parts(dims, sample_rate_hz, clips, features, vec![0.0; dims], vec![1.0; dims]))
    }

    pub(crate) fn from_parts(dims: usize, sample_rate_hz: f32, clips: Vec<DatabaseClip>, mut features: Vec<f32>, mean: Vec<f32>, scale: Vec<f32>) -> Self {
        features.shrink_to_fit();
        let large = search::Boxes::new(&features, dims, LARGE_BOX);
        let small = search::Boxes::new(&features, dims, SMALL_BOX);
        Self { dims, sample_rate_hz, clips, features, mean, scale, large, small, trajectory_frames: Vec::new(), joints: Default::default(), root_yaw_offsets: Vec::new(), excluded: Vec::new() }
    }

    /// Records the trajectory samples and joint names the features were built with.
    pub(crate) fn with_trajectory(mut self, trajectory_frames: Vec<u32>, joints: [String; 3]) -> Self {
        self.trajectory_frames = trajectory_frames;
        self.joints = joints;
        self
    }

    /// The future trajectory samples, in database frames ahead (empty when
    /// the features were computed elsewhere, see
    /// [`MotionDatabase::from_normalized_features`]).
    pub fn trajectory_frames(&self) -> &[u32] {
        &self.trajectory_frames
    }
    /// The time ahead of trajectory sample `i`, in seconds.
    pub fn trajectory_seconds(&self, i: usize) -> f32 {
        self.trajectory_frames.get(i).map_or(0.0, |&f| f as f32 / self.sample_rate_hz)
    }
    /// The hips joint's name (the root of the trajectory); empty for a
    /// database of features computed elsewhere.
    pub fn hips_joint_name(&self) -> &str {
        &self.joints[2]
    }
    /// The foot joints' names (left, right).
    pub fn foot_joint_names(&self) -> [&str; 2] {
        [&self.joints[0], &self.joints[1]]
    }
    /// Index of the first trajectory feature (positions, then directions),
    /// after the feet and the hips.
    pub const TRAJECTORY_FEATURE_OFFSET: usize = 15;

    /// Whether this database can drive a [`MotionMatcher`]: it was built
    /// from clips, so its layout is the module's.
    pub fn has_trajectory(&self) -> bool {
        !self.trajectory_frames.is_empty()
            && self.dims == Self::TRAJECTORY_FEATURE_OFFSET + 4 * self.trajectory_frames.len()
            && self.root_yaw_offsets.len() == self.frame_count()
    }

    /// The root's facing minus the hips' own at `time_seconds` of clip
    /// `clip` (radians, interpolated between frames; a looping clip's last
    /// frame blends into its first).
    pub fn root_yaw_offset(&self, clip: usize, time_seconds: f32, looping: bool) -> f32 {
        let Some(c) = self.clips.get(clip) else { return 0.0 };
        let n = c.frame_count as usize;
        if n == 0 || self.root_yaw_offsets.len() < c.first_frame as usize + n {
            return 0.0;
        }
        let x = (time_seconds * self.sample_rate_hz).max(0.0);
        let i = (x.floor() as usize).min(n - 1);
        let j = if i + 1 < n { i + 1 } else if looping { 0 } else { i };
        let w = (x - i as f32).clamp(0.0, 1.0);
        let (a, b) = (self.root_yaw_offsets[c.first_frame as usize + i], self.root_yaw_offsets[c.first_frame as usize + j]);
        a + w * wrap_angle(b - a)
    }

    /// The database frame nearest to `time_seconds` in clip `clip` (clamped
    /// to the clip's frames).
    pub fn frame_at(&self, clip: usize, time_seconds: f32) -> usize {
        let c = &self.clips[clip.min(self.clips.len().saturating_sub(1))];
        let local = (time_seconds * self.sample_rate_hz).round().max(0.0) as usize;
        c.first_frame as usize + local.min(c.frame_count.saturating_sub(1) as usize)
    }

    /// Whether frame `f` may be chosen by a search: not in the excluded end
    /// of its clip, and its clip allowed by `clip_allowed` (one flag per clip).
    pub fn is_searchable(&self, f: usize, clip_allowed: &[bool]) -> bool {
        match self.frame_clip(f) {
            Some((c, _)) => {
                let clip = &self.clips[c];
                let local = (f - clip.first_frame as usize) as u32;
                local + clip.excluded_end < clip.frame_count && clip_allowed.get(c).copied().unwrap_or(false) && !self.is_excluded(f)
            }
            None => false,
        }
    }

    /// Builds a runtime query into `out` (`feature_count` values, normalised):
    /// the pose features of frame `frame` (what is playing) and the desired
    /// trajectory `desired` (one point per trajectory sample, in the
    /// character's root frame: `+Z` forward, metres), normalised like the
    /// database's. Needs [`MotionDatabase::has_trajectory`]; `false` (and
    /// `out` untouched) when the lengths do not fit.
    pub fn fill_query(&self, frame: usize, desired: &[TrajectoryPoint], out: &mut [f32]) -> bool {
        let n = self.trajectory_frames.len();
        if !self.has_trajectory() || desired.len() != n || out.len() != self.dims || frame >= self.frame_count() {
            return false;
        }
        out.copy_from_slice(self.frame_features(frame));
        let base = Self::TRAJECTORY_FEATURE_OFFSET;
        for (i, p) in desired.iter().enumerate() {
            let raw = [p.position_xz[0], p.position_xz[1], p.direction_xz[0], p.direction_xz[1]];
            let dims = [base + 2 * i, base + 2 * i + 1, base + 2 * n + 2 * i, base + 2 * n + 2 * i + 1];
            for (d, v) in dims.into_iter().zip(raw) {
                out[d] = (v - self.mean[d]) * self.scale[d];
            }
        }
        true
    }

    /// Whether frame `f` was marked unusable ([`MotionDatabase::exclude_range`]).
    #[inline]
    pub fn is_excluded(&self, f: usize) -> bool {
        self.excluded.get(f / 64).is_some_and(|w| w >> (f % 64) & 1 == 1)
    }

    /// Marks the frames of clip `clip` (by name) from `from_seconds` to
    /// `to_seconds` (inclusive, clip time) unusable: no search returns them
    /// (a stumble, a bad take, a transition one must not land in). Returns
    /// how many frames it marked.
    pub fn exclude_range(&mut self, clip: &str, from_seconds: f32, to_seconds: f32) -> Result<usize, MotionMatchingError> {
        let c = self.clips.iter().position(|c| c.name == clip).ok_or_else(|| MotionMatchingError::Clip {
            clip: clip.to_owned(),
            reason: format!("not in the database; its clips: {}", self.clips.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", ")),
        })?;
        if !(from_seconds.is_finite() && to_seconds.is_finite() && from_seconds <= to_seconds) {
            return Err(MotionMatchingError::BadSetting { what: "excluded range", rule: "finite seconds, from <= to" });
        }
        let info = &self.clips[c];
        let n = info.frame_count as usize;
        let first = ((from_seconds * self.sample_rate_hz).ceil().max(0.0) as usize).min(n);
        let last = ((to_seconds * self.sample_rate_hz).floor().max(-1.0) as i64 + 1).clamp(0, n as i64) as usize;
        let frames = self.frame_count();
        if self.excluded.is_empty() {
            self.excluded = vec![0; frames.div_ceil(64)];
        }
        let mut marked = 0;
        for local in first..last.max(first) {
            let f = info.first_frame as usize + local;
            if !self.is_excluded(f) {
                self.excluded[f / 64] |= 1 << (f % 64);
                marked += 1;
            }
        }
        Ok(marked)
    }

    /// Frames marked unusable.
    pub fn excluded_frame_count(&self) -> usize {
        self.excluded.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// The cost of frame `f` against `query` (squared weighted distance).
    pub fn frame_cost(&self, f: usize, query: &[f32]) -> f32 {
        search::frame_cost(self.frame_features(f), query, f32::INFINITY)
    }

    /// [`MotionDatabase::search_with`] restricted by one flag per clip
    /// (`clip_allowed`, e.g. from [`MotionDatabase::clip_mask`]) instead of
    /// tags: allocation-free once `scratch` has grown, no lookup by name.
    pub fn search_masked(&self, query: &[f32], clip_allowed: &[bool], start: Option<usize>, scratch: &mut Vec<(f32, u32)>) -> Option<(usize, f32)> {
        if query.len() != self.dims || query.iter().any(|q| !q.is_finite()) {
            return None;
        }
        search::accelerated(&self.features, self.dims, &self.large, &self.small, query, &|f| self.is_searchable(f, clip_allowed), start, scratch)
    }

    /// One flag per clip: allowed when it has every tag of `require_tags`
    /// and none of `exclude_tags`.
    pub fn clip_mask(&self, require_tags: &[String], exclude_tags: &[String]) -> Vec<bool> {
        self.clips.iter().map(|c| require_tags.iter().all(|t| c.tags.contains(t)) && !c.tags.iter().any(|t| exclude_tags.contains(t))).collect()
    }

    /// Features per frame.
    pub fn feature_count(&self) -> usize {
        self.dims
    }
    /// Frames in the database (searchable or not).
    pub fn frame_count(&self) -> usize {
        if self.dims == 0 {
            0
        } else {
            self.features.len() / self.dims
        }
    }
    /// Frames per second.
    pub fn sample_rate_hz(&self) -> f32 {
        self.sample_rate_hz
    }
    /// The clips, in database order.
    pub fn clips(&self) -> &[DatabaseClip] {
        &self.clips
    }
    /// The normalised, weighted features of frame `f`.
    pub fn frame_features(&self, f: usize) -> &[f32] {
        &self.features[f * self.dims..(f + 1) * self.dims]
    }
    /// The features of frame `f` before normalisation (metres, metres per
    /// second, unit directions: the layout in the module docs); a feature
    /// whose group has no spread reads as its mean.
    pub fn raw_frame_features(&self, f: usize) -> Vec<f32> {
        self.frame_features(f).iter().zip(&self.mean).zip(&self.scale).map(|((v, m), s)| if *s != 0.0 { v / s + m } else { *m }).collect()
    }
    /// The clip index and clip time (seconds) of frame `f`.
    pub fn frame_clip(&self, f: usize) -> Option<(usize, f32)> {
        let c = self.clips.partition_point(|c| c.first_frame as usize <= f).checked_sub(1)?;
        let clip = &self.clips[c];
        let local = f - clip.first_frame as usize;
        (local < clip.frame_count as usize).then(|| (c, local as f32 / self.sample_rate_hz))
    }
    /// Normalises and weights a raw feature vector (the layout in the module
    /// docs) into `out`, ready for [`MotionDatabase::search`].
    pub fn normalize_query(&self, raw: &[f32], out: &mut [f32]) {
        for (((o, v), m), s) in out.iter_mut().zip(raw).zip(&self.mean).zip(&self.scale) {
            *o = (v - m) * s;
        }
    }
    /// Bytes this value occupies (features, bounds, tables).
    pub fn memory_bytes(&self) -> usize {
        use core::mem::size_of;
        size_of::<Self>()
            + 4 * (self.features.capacity()
                + self.mean.capacity()
                + self.scale.capacity()
                + self.large.min.capacity()
                + self.large.max.capacity()
                + self.small.min.capacity()
                + self.small.max.capacity()
                + self.root_yaw_offsets.capacity()
                + 2 * self.excluded.capacity())
            + self
                .clips
                .iter()
                .map(|c| size_of::<DatabaseClip>() + c.name.len() + c.tags.iter().map(|t| t.len() + size_of::<String>()).sum::<usize>())
                .sum::<usize>()
    }

    fn allowed<'a>(&'a self, exclude_tags: &'a [&'a str]) -> impl Fn(usize) -> bool + 'a {
        move |f: usize| match self.frame_clip(f) {
            Some((c, _)) => {
                let clip = &self.clips[c];
                let local = (f - clip.first_frame as usize) as u32;
                local + clip.excluded_end < clip.frame_count && !clip.tags.iter().any(|t| exclude_tags.contains(&t.as_str())) && !self.is_excluded(f)
            }
            None => false,
        }
    }

    /// The frame whose features best match `query` (normalised, see
    /// [`MotionDatabase::normalize_query`]) and its cost, skipping frames
    /// of clips with any of `exclude_tags` and the unsearchable clip ends;
    /// accelerated by the bounding-box hierarchy. `None` when nothing is
    /// searchable or `query` has the wrong length.
    pub fn search(&self, query: &[f32], exclude_tags: &[&str]) -> Option<(usize, f32)> {
        if query.len() != self.dims || query.iter().any(|q| !q.is_finite()) {
            return None;
        }
        let mut order = Vec::new();
        self.search_with(query, exclude_tags, None, &mut order)
    }

    /// [`MotionDatabase::search`] with caller-owned scratch (one entry per
    /// 64 frames, reused across calls: allocation-free once grown) and an
    /// optional frame to cost first (at run time, the frame after the one
    /// playing: its cost is a tight starting bound). The result does not
    /// depend on `start`.
    pub fn search_with(&self, query: &[f32], exclude_tags: &[&str], start: Option<usize>, scratch: &mut Vec<(f32, u32)>) -> Option<(usize, f32)> {
        if query.len() != self.dims || query.iter().any(|q| !q.is_finite()) {
            return None;
        }
        search::accelerated(&self.features, self.dims, &self.large, &self.small, query, &self.allowed(exclude_tags), start, scratch)
    }

    /// [`MotionDatabase::search`] by visiting every frame (for tests and
    /// comparisons): the same result on every query.
    pub fn search_brute_force(&self, query: &[f32], exclude_tags: &[&str]) -> Option<(usize, f32)> {
        if query.len() != self.dims || query.iter().any(|q| !q.is_finite()) {
            return None;
        }
        search::brute_force(&self.features, self.dims, query, &self.allowed(exclude_tags))
    }
}

#[cfg(test)]
mod tests;
