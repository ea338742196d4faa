//! Blend spaces: clips placed at points of a 1D or 2D parameter space (speed;
//! direction × speed), blended by where the parameter is, phase-synchronised
//! so feet do not slide.
//!
//! Every clip is sampled at the same normalised time (`ratio`); the blended
//! cycle length is the weighted sum of the clip durations, so the playback
//! rate changes smoothly between a 1.0 s walk and a 0.7 s run.

use crate::blend::DEFAULT_BLEND_THRESHOLD;
use crate::clip::Clip;
use crate::math::{GlamBackend, MathBackend};
use crate::root_motion::{ClipRootMotion, RootMotion};
use crate::sampling::{JobError, LoopMode, SamplingContext, SamplingJob};
use crate::skeleton::Skeleton;
use crate::transform::JointTransform;
use serde::{Deserialize, Serialize};

/// Most samples a blend space may hold.
pub const MAX_BLEND_SPACE_SAMPLES: usize = 64;

/// Why a blend space definition is invalid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BlendSpaceError {
    /// A blend space needs at least one sample.
    #[error("the blend space has no samples; add at least one clip")]
    Empty,
    /// Too many samples.
    #[error("the blend space has {count} samples; at most {MAX_BLEND_SPACE_SAMPLES} are supported")]
    TooManySamples {
        /// Samples given.
        count: usize,
    },
    /// A sample position is NaN or infinite.
    #[error("sample {sample} has a non-finite position")]
    NonFinitePosition {
        /// The sample.
        sample: usize,
    },
    /// Two samples share a position; move one or remove it.
    #[error("samples {first} and {second} are at the same position")]
    DuplicatePosition {
        /// One sample.
        first: usize,
        /// The other.
        second: usize,
    },
    /// A sample refers to a clip index past the clip list.
    #[error("sample {sample} uses clip {clip}, but only {clip_count} clips are bound")]
    ClipOutOfRange {
        /// The sample.
        sample: usize,
        /// The clip index.
        clip: usize,
        /// Clips available.
        clip_count: usize,
    },
}

/// A clip at a point of the parameter space.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BlendSample {
    /// Index into the clip list.
    pub clip: usize,
    /// Position: `[x, 0]` in 1D, `[x, y]` in 2D.
    pub position: [f32; 2],
}

/// How weights are computed from the parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BlendSpaceKind {
    /// Samples on a line (`position[0]`): linear between the two neighbours,
    /// clamped to the ends.
    OneD,
    /// Freeform 2D, gradient-band interpolation (Johansen 2009): exact at every
    /// sample, smooth in between, any layout.
    TwoD,
}

/// A validated blend space (shared, immutable).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawBlendSpace", into = "RawBlendSpace")]
pub struct BlendSpace {
    kind: BlendSpaceKind,
    samples: Vec<BlendSample>,
}

/// Serialised form of a [`BlendSpace`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RawBlendSpace {
    /// 1D or 2D.
    pub kind: BlendSpaceKind,
    /// The samples.
    pub samples: Vec<BlendSample>,
}

impl From<BlendSpace> for RawBlendSpace {
    fn from(b: BlendSpace) -> Self {
        Self { kind: b.kind, samples: b.samples }
    }
}
impl TryFrom<RawBlendSpace> for BlendSpace {
    type Error = BlendSpaceError;
    fn try_from(r: RawBlendSpace) -> Result<Self, BlendSpaceError> {
        BlendSpace::new(r.kind, r.samples)
    }
}

impl BlendSpace {
    /// Validates the samples (1D samples are sorted by position).
    pub fn new(kind: BlendSpaceKind, mut samples: Vec<BlendSample>) -> Result<Self, BlendSpaceError> {
        if samples.is_empty() {
            return Err(BlendSpaceError::Empty);
        }
        if samples.len() > MAX_BLEND_SPACE_SAMPLES {
            return Err(BlendSpaceError::TooManySamples { count: samples.len() });
        }
        if kind == BlendSpaceKind::OneD {
            for s in &mut samples {
                s.position[1] = 0.0;
            }
        }
        for (i, s) in samples.iter().enumerate() {
            if !s.position.iter().all(|c| c.is_finite()) {
                return Err(BlendSpaceError::NonFinitePosition { sample: i });
            }
            if let Some(first) = samples[..i].iter().position(|o| o.position == s.position) {
                return Err(BlendSpaceError::DuplicatePosition { first, second: i });
            }
        }
        if kind == BlendSpaceKind::OneD {
            samples.sort_by(|a, b| a.position[0].total_cmp(&b.position[0]));
        }
        Ok(Self { kind, samples })
    }
    /// A 1D blend space from `(clip, position)` pairs.
    pub fn one_d(samples: &[(usize, f32)]) -> Result<Self, BlendSpaceError> {
        Self::new(BlendSpaceKind::OneD, samples.iter().map(|&(clip, x)| BlendSample { clip, position: [x, 0.0] }).collect())
    }
    /// A 2D blend space from `(clip, [x, y])` pairs.
    pub fn two_d(samples: &[(usize, [f32; 2])]) -> Result<Self, BlendSpaceError> {
        Self::new(BlendSpaceKind::TwoD, samples.iter().map(|&(clip, p)| BlendSample { clip, position: p }).collect())
    }
    /// The samples (1D: sorted by position).
    pub fn samples(&self) -> &[BlendSample] {
        &self.samples
    }
    /// 1D or 2D.
    pub fn kind(&self) -> BlendSpaceKind {
        self.kind
    }
    /// Checks clip indices against a clip list of `clip_count` clips.
    pub fn check_clips(&self, clip_count: usize) -> Result<(), BlendSpaceError> {
        match self.samples.iter().enumerate().find(|(_, s)| s.clip >= clip_count) {
            Some((sample, s)) => Err(BlendSpaceError::ClipOutOfRange { sample, clip: s.clip, clip_count }),
            None => Ok(()),
        }
    }

    /// Writes one weight per sample (summing to 1) for `parameter` into
    /// `weights` (length = sample count). Non-finite parameters count as 0.
    pub fn weights(&self, parameter: [f32; 2], weights: &mut [f32]) {
        debug_assert_eq!(weights.len(), self.samples.len());
        let p = parameter.map(|c| if c.is_finite() { c } else { 0.0 });
        weights.fill(0.0);
        let s = &self.samples;
        match self.kind {
            BlendSpaceKind::OneD => {
                let x = p[0];
                let last = s.len() - 1;
                if x <= s[0].position[0] {
                    weights[0] = 1.0;
                } else if x >= s[last].position[0] {
                    weights[last] = 1.0;
                } else {
                    let i = s.partition_point(|e| e.position[0] <= x) - 1;
                    let (a, b) = (s[i].position[0], s[i + 1].position[0]);
                    let t = (x - a) / (b - a);
                    weights[i] = 1.0 - t;
                    weights[i + 1] = t;
                }
            }
            BlendSpaceKind::TwoD => {
                let mut sum = 0.0;
                for i in 0..s.len() {
                    let pi = s[i].position;
                    let mut w = 1.0f32;
                    for (j, sj) in s.iter().enumerate() {
                        if i == j {
                            continue;
                        }
                        let (dx, dy) = (sj.position[0] - pi[0], sj.position[1] - pi[1]);
                        let h = 1.0 - ((p[0] - pi[0]) * dx + (p[1] - pi[1]) * dy) / (dx * dx + dy * dy);
                        w = w.min(h);
                    }
                    weights[i] = w.max(0.0);
                    sum += weights[i];
                }
                if sum > 0.0 {
                    weights.iter_mut().for_each(|w| *w /= sum);
                } else {
                    // Unreachable for valid layouts; fall back to the nearest sample.
                    let nearest = (0..s.len())
                        .min_by(|&a, &b| dist2(s[a].position, p).total_cmp(&dist2(s[b].position, p)))
                        .unwrap_or(0);
                    weights[nearest] = 1.0;
                }
            }
        }
    }
}

fn dist2(a: [f32; 2], b: [f32; 2]) -> f32 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

/// Caller-owned scratch for evaluating a blend space: per-sample poses,
/// weights and sampling contexts. Allocate once per character.
#[derive(Clone, Debug)]
pub struct BlendSpaceContext<M: MathBackend = GlamBackend> {
    weights: Vec<f32>,
    poses: Vec<Vec<JointTransform<M>>>,
    sampling: Vec<SamplingContext>,
}

impl<M: MathBackend> BlendSpaceContext<M> {
    /// Scratch for `space` on `skeleton` with clips of up to `max_tracks` tracks.
    pub fn new(space: &BlendSpace, skeleton: &Skeleton<M>, max_tracks: usize) -> Self {
        let n = space.samples.len();
        Self {
            weights: vec![0.0; n],
            poses: vec![skeleton.rest_pose().to_vec(); n],
            sampling: (0..n).map(|_| SamplingContext::new(max_tracks)).collect(),
        }
    }
    /// The weights of the last evaluation, per sample.
    pub fn weights(&self) -> &[f32] {
        &self.weights
    }
    /// Bytes this value occupies, counting `Vec` capacities: the inline
    /// struct, the weights, one pose buffer and one [`SamplingContext`] per
    /// sample.
    pub fn memory_bytes(&self) -> usize {
        core::mem::size_of::<Self>() + self.heap_bytes()
    }
    /// Heap bytes only (for owners that count the inline part themselves).
    pub(crate) fn heap_bytes(&self) -> usize {
        use core::mem::size_of;
        self.weights.capacity() * size_of::<f32>()
            + self.poses.capacity() * size_of::<Vec<JointTransform<M>>>()
            + self.poses.iter().map(|p| p.capacity() * size_of::<JointTransform<M>>()).sum::<usize>()
            + self.sampling.capacity() * size_of::<SamplingContext>()
            + self.sampling.iter().map(SamplingContext::heap_bytes).sum::<usize>()
    }
}

/// Blended cycle duration for the given weights: `Σ wᵢ · durationᵢ`.
pub fn blended_duration<M: MathBackend>(space: &BlendSpace, clips: &[Clip<M>], weights: &[f32]) -> f32 {
    space.samples.iter().zip(weights).map(|(s, w)| w * clips[s.clip].duration_seconds()).sum()
}

/// Samples every weighted clip of a blend space at the shared `ratio` and
/// blends them into `output`.
pub struct BlendSpaceJob<'a, M: MathBackend = GlamBackend> {
    /// The skeleton.
    pub skeleton: &'a Skeleton<M>,
    /// The clip list the samples index into.
    pub clips: &'a [Clip<M>],
    /// The blend space.
    pub space: &'a BlendSpace,
    /// Parameter (`[x, 0]` for 1D).
    pub parameter: [f32; 2],
    /// Normalised time shared by all clips (phase), wrapped into `0..1`.
    pub ratio: f32,
    /// Scratch of this instance.
    pub context: &'a mut BlendSpaceContext<M>,
    /// Output local pose.
    pub output: &'a mut [JointTransform<M>],
}

impl<M: MathBackend> BlendSpaceJob<'_, M> {
    /// Checks the inputs.
    pub fn validate(&self) -> Result<(), JobError> {
        let n = self.space.samples.len();
        if self.context.poses.len() != n {
            return Err(JobError::LengthMismatch { what: "blend space context", actual: self.context.poses.len(), expected: n });
        }
        if let Some(s) = self.space.samples.iter().find(|s| s.clip >= self.clips.len()) {
            return Err(JobError::LengthMismatch { what: "blend space clip list", actual: self.clips.len(), expected: s.clip + 1 });
        }
        if !self.ratio.is_finite() {
            return Err(JobError::NonFinite { what: "blend space ratio", value: self.ratio });
        }
        let joints = self.skeleton.joint_count();
        if self.output.len() != joints {
            return Err(JobError::LengthMismatch { what: "blend space output", actual: self.output.len(), expected: joints });
        }
        if let Some(p) = self.context.poses.iter().find(|p| p.len() != joints) {
            return Err(JobError::LengthMismatch { what: "blend space context pose", actual: p.len(), expected: joints });
        }
        Ok(())
    }

    /// Validates, computes the weights, samples and blends. Returns the
    /// blended cycle duration in seconds.
    pub fn run(self) -> Result<f32, JobError> {
        self.validate()?;
        let ctx = self.context;
        self.space.weights(self.parameter, &mut ctx.weights);
        let ratio = self.ratio - self.ratio.floor();
        for (i, s) in self.space.samples.iter().enumerate() {
            if ctx.weights[i] > 0.0 {
                let clip = &self.clips[s.clip];
                SamplingJob {
                    skeleton: self.skeleton,
                    clip,
                    time_seconds: ratio * clip.duration_seconds(),
                    loop_mode: LoopMode::Once,
                    context: &mut ctx.sampling[i],
                    output: &mut ctx.poses[i],
                }
                .run()?;
            }
        }
        let weighted = || ctx.poses.iter().zip(&ctx.weights).filter(|(_, &w)| w > 0.0);
        let total: f32 = weighted().map(|(_, &w)| w).sum();
        if weighted().count() == 1 {
            // A single sample: copy (exact, and cheaper than blending).
            if let Some((pose, _)) = weighted().next() {
                self.output.copy_from_slice(pose);
            }
        } else if total >= DEFAULT_BLEND_THRESHOLD {
            crate::blend::blend_weighted(weighted().map(|(p, &w)| (p.as_slice(), w)), total, self.output);
        } else {
            self.output.copy_from_slice(self.skeleton.rest_pose());
        }
        Ok(blended_duration(self.space, self.clips, &ctx.weights))
    }
}

/// Root motion of a blend space: each weighted clip's motion between two
/// unbounded ratios, blended by weight.
pub fn blend_space_root_motion<M: MathBackend>(
    space: &BlendSpace,
    skeleton: &Skeleton<M>,
    clips: &[Clip<M>],
    motions: &[ClipRootMotion<M>],
    weights: &[f32],
    ratio_from: f64,
    ratio_to: f64,
) -> RootMotion<M> {
    blend_space_root_motion_cached(space, skeleton, clips, motions, weights, ratio_from, ratio_to, &mut RootMotionCache::default())
}

/// Samples kept by a [`RootMotionCache`].
const ROOT_CACHE_SLOTS: usize = 4;

/// The root samples of the last [`blend_space_root_motion_cached`] call at
/// its `ratio_to`: in steady playback the next call starts there, so each
/// weighted clip's root (up to four of them) is sampled once per frame
/// instead of twice. A pure
/// cache (results are bit-identical with or without it); it compares equal
/// to any other cache.
#[derive(Clone, Copy, Debug)]
pub struct RootMotionCache<M: MathBackend = GlamBackend> {
    ratio: f64,
    samples: [u8; ROOT_CACHE_SLOTS],
    count: u8,
    at: [(i64, RootMotion<M>); ROOT_CACHE_SLOTS],
}

impl<M: MathBackend> Default for RootMotionCache<M> {
    fn default() -> Self {
        Self { ratio: f64::NAN, samples: [0; ROOT_CACHE_SLOTS], count: 0, at: [(0, RootMotion::identity()); ROOT_CACHE_SLOTS] }
    }
}

impl<M: MathBackend> PartialEq for RootMotionCache<M> {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl<M: MathBackend> RootMotionCache<M> {
    fn get(&self, ratio: f64, sample: usize) -> Option<(i64, RootMotion<M>)> {
        if self.ratio.to_bits() != ratio.to_bits() {
            return None;
        }
        self.samples[..self.count as usize].iter().position(|&s| s as usize == sample).map(|i| self.at[i])
    }
}

/// [`blend_space_root_motion`] with a per-instance [`RootMotionCache`].
#[allow(clippy::too_many_arguments)]
pub fn blend_space_root_motion_cached<M: MathBackend>(
    space: &BlendSpace,
    skeleton: &Skeleton<M>,
    clips: &[Clip<M>],
    motions: &[ClipRootMotion<M>],
    weights: &[f32],
    ratio_from: f64,
    ratio_to: f64,
    cache: &mut RootMotionCache<M>,
) -> RootMotion<M> {
    // (laps, motion within the lap): lap counts stay apart so long-running
    // characters lose no precision.
    let at = |m: &ClipRootMotion<M>, clip: &Clip<M>, ratio: f64| {
        let laps = ratio.floor();
        if m.is_stationary() {
            return (laps as i64, RootMotion::identity());
        }
        let local = ((ratio - laps) as f32 * clip.duration_seconds()).min(clip.duration_seconds());
        (laps as i64, m.from_start(&m.sample_root(skeleton, clip, local)))
    };
    let previous = &*cache;
    let mut next = RootMotionCache { ratio: ratio_to, ..RootMotionCache::default() };
    let blended = RootMotion::blend(space.samples.iter().zip(motions).zip(weights).enumerate().map(|(i, ((s, m), &w))| {
        if w <= 0.0 {
            return (RootMotion::identity(), 0.0);
        }
        let clip = &clips[s.clip];
        let a = previous.get(ratio_from, i).unwrap_or_else(|| at(m, clip, ratio_from));
        let b = at(m, clip, ratio_to);
        if (next.count as usize) < ROOT_CACHE_SLOTS && i <= u8::MAX as usize {
            next.samples[next.count as usize] = i as u8;
            next.at[next.count as usize] = b;
            next.count += 1;
        }
        // Saturating: lap indices saturate at i64::MIN/MAX for huge ratios.
        // Within one lap (the usual frame) the lap motion repeats 0 times:
        // nothing to compose.
        let laps = b.0.saturating_sub(a.0);
        // (`blend` normalises the sum: the last product need not be.)
        let delta = if laps == 0 { a.1.inverse().then_unnormalized(&b.1) } else { a.1.inverse().then(&m.lap().repeated(laps)).then_unnormalized(&b.1) };
        (delta, w)
    }));
    *cache = next;
    blended
}
