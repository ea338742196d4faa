//! Root motion: the horizontal translation and yaw of a clip's root joint,
//! extracted from the pose and returned as a delta the game applies to the
//! character (Y up: horizontal is the XZ plane, yaw is rotation about +Y).

use crate::clip::{sample_quat, sample_vec3, Clip};
use crate::math::{GlamBackend, MathBackend};
use crate::skeleton::Skeleton;
use crate::transform::JointTransform;
use serde::{Deserialize, Serialize};

/// What a player does with its root joint's motion.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum RootMotionMode {
    /// Removed from the pose and discarded: the animation plays in place.
    Off,
    /// Left in the pose: the root walks away from the character's origin.
    #[default]
    KeepInPose,
    /// Removed from the pose and returned as a per-update delta, for the game
    /// to move the character (transform or physics controller).
    Extract,
}

/// A horizontal rigid motion: translation in the XZ plane and a yaw rotation.
/// Composes like a transform: `a.then(b)` is `b` expressed in `a`'s frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct RootMotion<M: MathBackend = GlamBackend> {
    /// Translation (y = 0), in the frame of the motion's start.
    pub translation: M::Vec3,
    /// Rotation about +Y.
    pub rotation: M::Quat,
}

impl<M: MathBackend> Default for RootMotion<M> {
    fn default() -> Self {
        Self::identity()
    }
}

impl<M: MathBackend> RootMotion<M> {
    /// No motion.
    #[inline]
    pub fn identity() -> Self {
        Self { translation: M::vec3(0.0, 0.0, 0.0), rotation: M::quat_identity() }
    }
    /// The horizontal part of a root transform: XZ translation and the twist of
    /// its rotation about +Y.
    pub fn from_root(root: &JointTransform<M>) -> Self {
        let t = M::vec3_to_array(root.translation);
        Self { translation: M::vec3(t[0], 0.0, t[2]), rotation: yaw_of::<M>(root.rotation) }
    }
    /// Moves `local` (a character's transform relative to its parent) by
    /// this motion, given in the character's own frame: the translation is
    /// rotated and scaled into the parent's frame, the yaw is appended. The one
    /// place root motion is applied (engines and the IK stage use it).
    pub fn apply_to(&self, local: &mut JointTransform<M>) {
        let moved = M::quat_rotate_vec3(local.rotation, M::vec3_mul(local.scale, self.translation));
        local.translation = M::vec3_add(local.translation, moved);
        local.rotation = M::quat_normalize(M::quat_mul(local.rotation, self.rotation));
    }
    /// `self` followed by `next` (next expressed in self's end frame).
    #[inline]
    pub fn then(&self, next: &Self) -> Self {
        let product = self.then_unnormalized(next);
        Self { rotation: M::quat_normalize(product.rotation), ..product }
    }
    /// [`RootMotion::then`] without normalising the rotation, for a product
    /// that is normalised later anyway ([`RootMotion::blend`] normalises its
    /// sum): one square root and division fewer on the per-frame path.
    #[inline]
    pub(crate) fn then_unnormalized(&self, next: &Self) -> Self {
        Self {
            translation: M::vec3_add(self.translation, M::quat_rotate_vec3(self.rotation, next.translation)),
            rotation: M::quat_mul(self.rotation, next.rotation),
        }
    }
    /// The inverse motion.
    #[inline]
    pub fn inverse(&self) -> Self {
        let inv = M::quat_conjugate(self.rotation);
        Self { translation: M::vec3_scale(M::quat_rotate_vec3(inv, self.translation), -1.0), rotation: inv }
    }
    /// The motion from `self` to `other`: `self⁻¹ · other`.
    #[inline]
    pub fn delta_to(&self, other: &Self) -> Self {
        self.inverse().then(other)
    }
    /// `self` repeated `times` times (negative: the inverse repeated).
    pub fn repeated(&self, times: i64) -> Self {
        let step = if times < 0 { self.inverse() } else { *self };
        // Square-and-multiply: O(log |times|) for huge time steps.
        let (mut result, mut base, mut n) = (Self::identity(), step, times.unsigned_abs());
        while n > 0 {
            if n & 1 == 1 {
                result = result.then(&base);
            }
            base = base.then(&base);
            n >>= 1;
        }
        result
    }
    /// Weighted blend of motions (weights need not sum to 1).
    pub fn blend(motions: impl Iterator<Item = (Self, f32)>) -> Self {
        let mut t = M::vec3(0.0, 0.0, 0.0);
        let mut q = M::quat(0.0, 0.0, 0.0, 0.0);
        let mut sum = 0.0;
        for (m, w) in motions {
            if w <= 0.0 {
                continue;
            }
            t = M::vec3_add(t, M::vec3_scale(m.translation, w));
            let sign = if sum > 0.0 && M::quat_dot(q, m.rotation) < 0.0 { -w } else { w };
            q = M::quat_add(q, M::quat_scale(m.rotation, sign));
            sum += w;
        }
        if sum <= 0.0 {
            return Self::identity();
        }
        Self { translation: M::vec3_scale(t, 1.0 / sum), rotation: M::quat_normalize(q) }
    }
    /// Yaw angle in radians (about +Y).
    pub fn yaw_radians(&self) -> f32 {
        let q = M::quat_to_array(self.rotation);
        2.0 * q[1].atan2(q[3])
    }
}

/// The twist of `q` about +Y (swing-twist decomposition).
#[inline]
pub(crate) fn yaw_of<M: MathBackend>(q: M::Quat) -> M::Quat {
    let a = M::quat_to_array(q);
    if a[1] == 0.0 && a[3] == 0.0 {
        return M::quat_identity();
    }
    M::quat_normalize(M::quat(0.0, a[1], 0.0, a[3]))
}

/// The model-space frame of a root joint's parent in the rest pose, so root
/// motion is measured in model space (Y up) even when the nodes above the
/// root joint are rotated or scaled (a Z-up armature exported ×100, as in
/// RobotExpressive). Identity for the usual rig, and then every conversion
/// is skipped (results are bit-identical to working on the local transform).
/// Assumes those ancestors are not animated and uniformly scaled.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct RootFrame<M: MathBackend = GlamBackend> {
    translation: M::Vec3,
    rotation: M::Quat,
    scale: f32,
    identity: bool,
}

impl<M: MathBackend> Default for RootFrame<M> {
    fn default() -> Self {
        Self { translation: M::vec3(0.0, 0.0, 0.0), rotation: M::quat_identity(), scale: 1.0, identity: true }
    }
}

impl<M: MathBackend> RootFrame<M> {
    /// The rest-pose model frame of `joint`'s parent.
    pub fn of(skeleton: &Skeleton<M>, joint: usize) -> Self {
        let mut chain = Vec::new();
        let mut j = skeleton.parent(joint);
        while let Some(a) = j {
            chain.push(a);
            j = skeleton.parent(a);
        }
        let rest = skeleton.rest_pose();
        let is_identity = |t: &JointTransform<M>| {
            M::vec3_to_array(t.translation) == [0.0; 3] && M::quat_to_array(t.rotation) == [0.0, 0.0, 0.0, 1.0] && M::vec3_to_array(t.scale) == [1.0; 3]
        };
        if chain.iter().all(|&a| is_identity(&rest[a])) {
            return Self::default();
        }
        let mut frame = Self { identity: false, ..Self::default() };
        for &a in chain.iter().rev() {
            let r = &rest[a];
            let s = M::vec3_to_array(r.scale);
            frame.translation = M::vec3_add(frame.translation, M::quat_rotate_vec3(frame.rotation, M::vec3_scale(r.translation, frame.scale)));
            frame.rotation = M::quat_normalize(M::quat_mul(frame.rotation, r.rotation));
            frame.scale *= (s[0] + s[1] + s[2]) / 3.0;
        }
        frame
    }
    /// True when the frame is the identity (conversions are skipped).
    pub fn is_identity(&self) -> bool {
        self.identity
    }
    /// A local transform of the root joint in model space.
    #[inline]
    pub fn to_model(&self, local: &JointTransform<M>) -> JointTransform<M> {
        if self.identity {
            return *local;
        }
        JointTransform {
            translation: M::vec3_add(self.translation, M::quat_rotate_vec3(self.rotation, M::vec3_scale(local.translation, self.scale))),
            rotation: M::quat_mul(self.rotation, local.rotation),
            scale: M::vec3_scale(local.scale, self.scale),
        }
    }
    /// The inverse of [`RootFrame::to_model`].
    #[inline]
    pub fn to_local(&self, model: &JointTransform<M>) -> JointTransform<M> {
        if self.identity {
            return *model;
        }
        let inv = M::quat_conjugate(self.rotation);
        let k = if self.scale != 0.0 { 1.0 / self.scale } else { 0.0 };
        JointTransform {
            translation: M::vec3_scale(M::quat_rotate_vec3(inv, M::vec3_sub(model.translation, self.translation)), k),
            rotation: M::quat_mul(inv, model.rotation),
            scale: M::vec3_scale(model.scale, k),
        }
    }
    /// Root motion of a local root transform, measured in model space.
    #[inline]
    pub fn motion_of(&self, local: &JointTransform<M>) -> RootMotion<M> {
        RootMotion::from_root(&self.to_model(local))
    }
    /// [`strip_horizontal`] in model space, on a local root transform.
    #[inline]
    pub fn strip(&self, anchor: &RootMotion<M>, local: &mut JointTransform<M>) {
        if self.identity {
            strip_horizontal(anchor, local);
        } else {
            let mut model = self.to_model(local);
            strip_horizontal(anchor, &mut model);
            *local = self.to_local(&model);
        }
    }
}

/// A clip's root motion, precomputed once per (clip, root joint) at bind time.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct ClipRootMotion<M: MathBackend = GlamBackend> {
    /// The root joint.
    pub joint: usize,
    /// The clip's translation / rotation track of the joint, resolved once.
    #[serde(default)]
    tracks: (Option<u32>, Option<u32>),
    /// Horizontal motion of the root at clip time 0.
    pub start: RootMotion<M>,
    /// Horizontal motion of the root at the clip's end.
    pub end: RootMotion<M>,
    /// Model frame of the root's parent (root motion is measured in model space).
    #[serde(default)]
    pub frame: RootFrame<M>,
    /// The root never moves horizontally nor turns: at every key and halfway
    /// between keys its horizontal motion from the start is below
    /// [`STATIONARY_TOLERANCE`] (an idle), so the motion is taken as the
    /// identity and nothing is sampled per frame.
    #[serde(default)]
    stationary: bool,
}

/// Largest horizontal offset (model units) and yaw (radians) from the
/// clip's start that still counts as a stationary root ([`ClipRootMotion`]).
pub const STATIONARY_TOLERANCE: f32 = 1e-5;

impl<M: MathBackend> ClipRootMotion<M> {
    /// Precomputes `clip`'s root motion for `joint` of `skeleton`.
    pub fn new(skeleton: &Skeleton<M>, clip: &Clip<M>, joint: usize) -> Self {
        let frame = RootFrame::of(skeleton, joint);
        let start = frame.motion_of(&sample_joint(skeleton, clip, joint, 0.0));
        let end = frame.motion_of(&sample_joint(skeleton, clip, joint, clip.duration_seconds()));
        let find = |h: &[crate::clip::TrackHeader]| h.iter().position(|h| h.joint as usize == joint).map(|i| i as u32);
        let tracks = (find(&clip.translations), find(&clip.rotations));
        let mut motion = Self { joint, tracks, start, end, frame, stationary: false };
        motion.stationary = motion.find_stationary(skeleton, clip);
        motion
    }
    /// Whether the root stays within [`STATIONARY_TOLERANCE`] of its start
    /// at every key time and halfway between keys (cubic tracks never count:
    /// their tangents may move between keys).
    fn find_stationary(&self, skeleton: &Skeleton<M>, clip: &Clip<M>) -> bool {
        let headers = [self.tracks.0.and_then(|i| clip.translations.get(i as usize)), self.tracks.1.and_then(|i| clip.rotations.get(i as usize))];
        let mut times = Vec::new();
        for h in headers.into_iter().flatten() {
            if h.interpolation == crate::clip::Interpolation::CubicSpline {
                return false;
            }
            let keys = h.times(&clip.times);
            times.extend_from_slice(keys);
            times.extend(keys.windows(2).map(|w| 0.5 * (w[0] + w[1])));
        }
        times.iter().all(|&t| {
            let d = self.from_start(&self.sample_root(skeleton, clip, t));
            let [x, _, z] = M::vec3_to_array(d.translation);
            let [_, y, _, _] = M::quat_to_array(d.rotation);
            let tol = STATIONARY_TOLERANCE;
            x.abs() <= tol && z.abs() <= tol && (2.0 * y).abs() <= tol
        })
    }
    /// True when the root's motion is the identity throughout the clip (see
    /// the `stationary` field).
    #[inline]
    pub fn is_stationary(&self) -> bool {
        self.stationary
    }
    /// The root joint's transform at clip time `t` (`clip` must be the clip this
    /// was built for): only the joint's own two tracks are read.
    pub fn sample_root(&self, skeleton: &Skeleton<M>, clip: &Clip<M>, t: f32) -> JointTransform<M> {
        let mut out = if clip.is_additive() { JointTransform::identity() } else { skeleton.rest_pose()[self.joint] };
        if let Some(h) = self.tracks.0.and_then(|i| clip.translations.get(i as usize)) {
            let mut cursor = h.times(&clip.times).partition_point(|&x| x <= t).saturating_sub(1) as u32;
            out.translation = sample_vec3::<M>(h.interpolation, h.times(&clip.times), h.values(&clip.vec3_values), t, &mut cursor);
        }
        if let Some(h) = self.tracks.1.and_then(|i| clip.rotations.get(i as usize)) {
            let mut cursor = h.times(&clip.times).partition_point(|&x| x <= t).saturating_sub(1) as u32;
            out.rotation = sample_quat::<M>(h.interpolation, h.times(&clip.times), h.values(&clip.quat_values), t, &mut cursor);
        }
        out
    }
    /// The motion over one whole pass of the clip.
    pub fn lap(&self) -> RootMotion<M> {
        self.start.delta_to(&self.end)
    }
    /// The motion from the clip start to clip-local time `t` given the root's
    /// transform at `t` (from the sampled pose).
    #[inline]
    pub fn from_start(&self, root_at_t: &JointTransform<M>) -> RootMotion<M> {
        self.start.delta_to(&self.frame.motion_of(root_at_t))
    }
    /// Strips the horizontal motion from the root's transform, keeping it at
    /// the clip start's horizontal position and yaw.
    pub fn strip(&self, root: &mut JointTransform<M>) {
        self.frame.strip(&self.start, root);
    }
}

/// Replaces the horizontal position and yaw of a root transform by `anchor`'s
/// (the vertical position, pitch and roll stay): the root stays in place.
pub fn strip_horizontal<M: MathBackend>(anchor: &RootMotion<M>, root: &mut JointTransform<M>) {
    let t = M::vec3_to_array(root.translation);
    let s = M::vec3_to_array(anchor.translation);
    root.translation = M::vec3(s[0], t[1], s[2]);
    // q' = yaw_anchor · yaw(q)⁻¹ · q. The result is normalised, so the yaw
    // need not be: its `(0, y, 0, w)` part of `q` is used as it is (a positive
    // multiple of the unit yaw), unless it is too short to keep its precision.
    let q = M::quat_to_array(root.rotation);
    let yaw = if q[1] * q[1] + q[3] * q[3] >= 1e-6 { M::quat(0.0, q[1], 0.0, q[3]) } else { yaw_of::<M>(root.rotation) };
    let correction = M::quat_mul(anchor.rotation, M::quat_conjugate(yaw));
    root.rotation = M::quat_normalize(M::quat_mul(correction, root.rotation));
}

/// Samples one joint of `clip` at clip-local time `t` (binary search; used at
/// bind time and for single-joint queries, not per joint per frame).
pub fn sample_joint<M: MathBackend>(skeleton: &Skeleton<M>, clip: &Clip<M>, joint: usize, t: f32) -> JointTransform<M> {
    let mut out = if clip.is_additive() { JointTransform::identity() } else { skeleton.rest_pose()[joint] };
    let find = |h: &[crate::clip::TrackHeader]| h.iter().find(|h| h.joint as usize == joint).copied();
    if let Some(h) = find(&clip.translations) {
        out.translation = sample_vec3::<M>(h.interpolation, h.times(&clip.times), h.values(&clip.vec3_values), t, &mut 0);
    }
    if let Some(h) = find(&clip.rotations) {
        out.rotation = sample_quat::<M>(h.interpolation, h.times(&clip.times), h.values(&clip.quat_values), t, &mut 0);
    }
    if let Some(h) = find(&clip.scales) {
        out.scale = sample_vec3::<M>(h.interpolation, h.times(&clip.times), h.values(&clip.vec3_values), t, &mut 0);
    }
    out
}
