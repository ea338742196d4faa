//! Additive clips: a clip minus a reference pose, played on top of another
//! animation with a weight (e.g. a breathing or recoil layer).

use crate::clip::{ClipError, RawClip, RawTrack};
use crate::math::MathBackend;
use crate::sampling::{LoopMode, SamplingContext, SamplingJob};
use crate::skeleton::Skeleton;
use crate::transform::JointTransform;

/// The pose an additive clip is measured against.
pub enum AdditiveReference<'a, M: MathBackend> {
    /// The skeleton's rest pose.
    RestPose,
    /// A frame of a clip (often the source clip's first frame).
    ClipFrame {
        /// The clip to take the frame from.
        clip: &'a RawClip<M>,
        /// Its time in seconds.
        time_seconds: f32,
    },
    /// An explicit local pose, one transform per joint.
    Pose(&'a [JointTransform<M>]),
}

impl<M: MathBackend> RawClip<M> {
    /// The additive version of this clip: every key becomes its difference from
    /// `reference` (translation `v - r`, rotation `r⁻¹ · v`, scale `v / r`), so
    /// that applying it with weight 1 on top of the reference pose gives back the
    /// clip. Joints without tracks whose rest pose differs from the reference get
    /// a constant track. The result has `additive = true`.
    pub fn make_additive(&self, skeleton: &Skeleton<M>, reference: AdditiveReference<'_, M>) -> Result<RawClip<M>, ClipError> {
        let n = skeleton.joint_count();
        self.validate(n)?;
        let owned;
        let reference: &[JointTransform<M>] = match reference {
            AdditiveReference::RestPose => skeleton.rest_pose(),
            AdditiveReference::Pose(p) => p,
            AdditiveReference::ClipFrame { clip, time_seconds } => {
                let built = clip.build(n)?;
                let mut pose = skeleton.rest_pose().to_vec();
                SamplingJob {
                    skeleton,
                    clip: &built,
                    time_seconds,
                    loop_mode: LoopMode::Once,
                    context: &mut SamplingContext::for_clip(&built),
                    output: &mut pose,
                }
                .run()
                .map_err(|_| ClipError::BadRange { clip: clip.name.clone(), start: time_seconds, end: time_seconds, duration: clip.duration_seconds })?;
                owned = pose;
                &owned
            }
        };
        if reference.len() != n {
            return Err(ClipError::JointOutOfRange { clip: self.name.clone(), joint: reference.len(), property: super::TrackProperty::Translation, joint_count: n });
        }
        let mut out = self.clone();
        out.additive = true;
        let rest = skeleton.rest_pose();
        for t in &mut out.translations {
            let r = reference[t.joint].translation;
            let cubic = t.interpolation == super::Interpolation::CubicSpline;
            for (i, v) in t.values.iter_mut().enumerate() {
                // Tangents (cubic in/out values) are derivatives: unchanged by an offset.
                if !cubic || i % 3 == 1 {
                    *v = M::vec3_sub(*v, r);
                }
            }
        }
        for t in &mut out.rotations {
            let inv = M::quat_conjugate(reference[t.joint].rotation);
            for v in &mut t.values {
                *v = M::quat_mul(inv, *v);
            }
        }
        for t in &mut out.scales {
            let r = M::vec3_to_array(reference[t.joint].scale);
            let inv = M::vec3(safe_inv(r[0]), safe_inv(r[1]), safe_inv(r[2]));
            for v in &mut t.values {
                *v = M::vec3_mul(*v, inv);
            }
        }
        // Untracked properties sample as the rest pose in the source clip.
        for j in 0..n {
            let (rs, rf) = (&rest[j], &reference[j]);
            if !self.translations.iter().any(|t| t.joint == j) && rs.translation != rf.translation {
                out.translations.push(RawTrack { joint: j, interpolation: super::Interpolation::Step, times: vec![0.0], values: vec![M::vec3_sub(rs.translation, rf.translation)] });
            }
            if !self.rotations.iter().any(|t| t.joint == j) && rs.rotation != rf.rotation {
                out.rotations.push(RawTrack { joint: j, interpolation: super::Interpolation::Step, times: vec![0.0], values: vec![M::quat_mul(M::quat_conjugate(rf.rotation), rs.rotation)] });
            }
            if !self.scales.iter().any(|t| t.joint == j) && rs.scale != rf.scale {
                let (a, b) = (M::vec3_to_array(rs.scale), M::vec3_to_array(rf.scale));
                out.scales.push(RawTrack { joint: j, interpolation: super::Interpolation::Step, times: vec![0.0], values: vec![M::vec3(a[0] * safe_inv(b[0]), a[1] * safe_inv(b[1]), a[2] * safe_inv(b[2]))] });
            }
        }
        Ok(out)
    }
}

fn safe_inv(x: f32) -> f32 {
    if x != 0.0 { 1.0 / x } else { 0.0 }
}
