//! The object-space error of a compressed clip against its source: virtual
//! points on a shell around every joint, compared through the hierarchy.

use super::{CompressedClip, CompressedSamplingJob};
use crate::clip::Clip;
use crate::job_error::JobError;
use crate::local_to_model::LocalToModelJob;
use crate::loop_mode::LoopMode;
use crate::math::MathBackend;
use crate::sampling::{SamplingContext, SamplingJob};
use crate::skeleton::Skeleton;
use crate::transform::JointTransform;

/// The largest displacement of a virtual point found by [`measure_error`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorMeasurement {
    /// The displacement, model units (metres).
    pub max_error_m: f32,
    /// The joint whose shell point moved most.
    pub joint: usize,
    /// The clip time at which it did.
    pub time_seconds: f32,
}

/// A joint's model-space origin and axes: where its shell points are.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ShellFrame {
    origin: [f32; 3],
    axes: [[f32; 3]; 3],
    inv_length: [f32; 3],
}

impl ShellFrame {
    pub(crate) fn of<M: MathBackend>(model: &M::Mat4) -> Self {
        let m = M::mat4_to_cols_array(model);
        // The joint's axes as the model matrix carries them (scale included,
        // so a scale error moves the points too) and their lengths, so that
        // the points of the exact frame sit at the shell distance.
        let axis = |c: usize| [m[4 * c], m[4 * c + 1], m[4 * c + 2]];
        let inv = |c: usize| {
            let len = (m[4 * c] * m[4 * c] + m[4 * c + 1] * m[4 * c + 1] + m[4 * c + 2] * m[4 * c + 2]).sqrt();
            if len > 0.0 {
                1.0 / len
            } else {
                0.0
            }
        };
        Self { origin: [m[12], m[13], m[14]], axes: [axis(0), axis(1), axis(2)], inv_length: [inv(0), inv(1), inv(2)] }
    }

    /// The largest distance between matching points `origin ± shell × axis /
    /// |axis|` (lengths of `self`, the exact frame).
    #[inline]
    pub(crate) fn distance(&self, other: &Self, shell: f32) -> f32 {
        let o = [other.origin[0] - self.origin[0], other.origin[1] - self.origin[1], other.origin[2] - self.origin[2]];
        let mut worst2 = o[0] * o[0] + o[1] * o[1] + o[2] * o[2];
        for a in 0..3 {
            let k = shell * self.inv_length[a];
            let d = [(other.axes[a][0] - self.axes[a][0]) * k, (other.axes[a][1] - self.axes[a][1]) * k, (other.axes[a][2] - self.axes[a][2]) * k];
            for s in [1.0f32, -1.0] {
                let p = [o[0] + s * d[0], o[1] + s * d[1], o[2] + s * d[2]];
                worst2 = worst2.max(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
            }
        }
        worst2.sqrt()
    }
}

/// The times at which a compressed clip is checked: every frame, every
/// midpoint between frames, every source key and a tenth of a millisecond
/// before it, and the clip's end; sorted, without duplicates.
pub(crate) fn test_times<M: MathBackend>(source: &Clip<M>, frame_times: impl Iterator<Item = f32>) -> Vec<f32> {
    let duration = source.duration_seconds();
    let mut times: Vec<f32> = Vec::new();
    let mut previous: Option<f32> = None;
    for t in frame_times {
        if let Some(p) = previous {
            times.push(0.5 * (p + t));
        }
        times.push(t);
        previous = Some(t);
    }
    for &key in &source.times {
        times.push(key.min(duration));
        if key > 1e-4 {
            times.push((key - 1e-4).min(duration));
        }
    }
    times.push(duration);
    times.sort_by(f32::total_cmp);
    times.dedup();
    times
}

/// Shell frames of every joint of the exact clip at each time.
pub(crate) fn exact_frames<M: MathBackend>(source: &Clip<M>, skeleton: &Skeleton<M>, times: &[f32]) -> Result<Vec<Vec<ShellFrame>>, JobError> {
    let mut context = SamplingContext::for_clip(source);
    let mut pose = skeleton.rest_pose().to_vec();
    let mut model = vec![M::mat4_identity(); skeleton.joint_count()];
    let mut out = Vec::with_capacity(times.len());
    for &t in times {
        SamplingJob { skeleton, clip: source, time_seconds: t, loop_mode: LoopMode::Once, context: &mut context, output: &mut pose }.run()?;
        LocalToModelJob { skeleton, input: &pose, output: &mut model }.run()?;
        out.push(model.iter().map(ShellFrame::of::<M>).collect());
    }
    Ok(out)
}

/// Buffers for measuring a compressed clip against precomputed exact frames.
pub(crate) struct Measurer<M: MathBackend> {
    pose: Vec<JointTransform<M>>,
    model: Vec<M::Mat4>,
}

impl<M: MathBackend> Measurer<M> {
    pub(crate) fn new(skeleton: &Skeleton<M>) -> Self {
        Self { pose: skeleton.rest_pose().to_vec(), model: vec![M::mat4_identity(); skeleton.joint_count()] }
    }

    /// Adds, per joint, the worst shell distance over the listed time
    /// indices into `per_joint` (max); returns the overall worst.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn measure(
        &mut self,
        skeleton: &Skeleton<M>,
        clip: &CompressedClip,
        times: &[f32],
        exact: &[Vec<ShellFrame>],
        which: impl Iterator<Item = usize>,
        shells: &[f32],
        per_joint: &mut [f32],
    ) -> Result<ErrorMeasurement, JobError> {
        let mut worst = ErrorMeasurement::default();
        for i in which {
            CompressedSamplingJob { skeleton, clip, time_seconds: times[i], loop_mode: LoopMode::Once, output: &mut self.pose }.run()?;
            LocalToModelJob { skeleton, input: &self.pose, output: &mut self.model }.run()?;
            for (j, (m, e)) in self.model.iter().zip(&exact[i]).enumerate() {
                let d = e.distance(&ShellFrame::of::<M>(m), shells[j]);
                // NaN counts as the worst possible error.
                let d = if d.is_nan() { f32::INFINITY } else { d };
                if d > per_joint[j] {
                    per_joint[j] = d;
                }
                if d > worst.max_error_m {
                    worst = ErrorMeasurement { max_error_m: d, joint: j, time_seconds: times[i] };
                }
            }
        }
        Ok(worst)
    }
}

/// Measures `compressed` against its `source` clip: the largest displacement
/// of any joint's shell points (six points at `shell_distance_m` along the
/// joint's ±x, ±y, ±z axes, in model space) at every test time (frames,
/// midpoints, source keys and just before them).
pub fn measure_error<M: MathBackend>(
    source: &Clip<M>,
    compressed: &CompressedClip,
    skeleton: &Skeleton<M>,
    shell_distance_m: f32,
) -> Result<ErrorMeasurement, JobError> {
    measure_error_with_shells(source, compressed, skeleton, &vec![shell_distance_m; skeleton.joint_count()])
}

/// [`measure_error`] with a shell distance per joint (`shells[j]`).
pub fn measure_error_with_shells<M: MathBackend>(
    source: &Clip<M>,
    compressed: &CompressedClip,
    skeleton: &Skeleton<M>,
    shells: &[f32],
) -> Result<ErrorMeasurement, JobError> {
    if shells.len() != skeleton.joint_count() {
        return Err(JobError::LengthMismatch { what: "shell distances", actual: shells.len(), expected: skeleton.joint_count() });
    }
    let times = test_times(source, (0..compressed.frame_count()).map(|i| compressed.frame_time(i)));
    let exact = exact_frames(source, skeleton, &times)?;
    let mut per_joint = vec![0.0; skeleton.joint_count()];
    Measurer::new(skeleton).measure(skeleton, compressed, &times, &exact, 0..times.len(), shells, &mut per_joint)
}
