//! The runtime map ([`RetargetMap`]) and the per-frame [`RetargetJob`].

use crate::math::{GlamBackend, MathBackend};
use crate::job_error::JobError;
use crate::transform::JointTransform;
use std::collections::HashMap;

/// Marks an unmapped target joint in [`RetargetMap::source_joints`].
pub(crate) const NO_SOURCE: u16 = u16::MAX;

/// A half-open range into [`RetargetMap`]'s flat path array.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct PathRange {
    pub start: u32,
    pub len: u32,
}

impl PathRange {
    #[inline]
    pub fn of<'a>(&self, paths: &'a [u16]) -> &'a [u16] {
        &paths[self.start as usize..(self.start + self.len) as usize]
    }
}

/// How a target joint's rotation is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum RotationRule {
    /// Unmapped: the target's rest local rotation.
    Rest,
    /// The source local rotation as is (both corrections are the identity and
    /// the source joint's parent is the mapped parent's source).
    Copy,
    /// `pre · q_A(source) · post`.
    Direct,
    /// `pre · up⁻¹ · down · post` with the products of the source local
    /// rotations along the two paths.
    Path,
}

/// How a target joint's scale is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ScaleRule {
    /// The target's rest scale (unmapped joints, zero source rest scale).
    Rest,
    /// The source scale as is (same rest scale, same joint frame).
    Copy,
    /// Per axis: `s_A · ratio` with `ratio = rest_B / rest_A` (same joint frame).
    PerAxis,
    /// Different joint frames: the uniform part, `ratio · cbrt(|s_A.x · s_A.y · s_A.z|)`
    /// with `ratio = rest_B / cbrt(|rest_A volume|)`.
    Uniform,
}

/// Per target joint: the rotation and scale rules.
#[derive(Clone, Copy, Debug)]
pub(crate) struct JointRule<M: MathBackend> {
    pub rule: RotationRule,
    pub scale_rule: ScaleRule,
    pub pre: M::Quat,
    pub post: M::Quat,
    pub scale_ratio: M::Vec3,
    pub up: PathRange,
    pub down: PathRange,
}

/// The target scale of a joint following a source scale `s`.
#[inline]
pub(crate) fn map_scale<M: MathBackend>(rule: &JointRule<M>, s: M::Vec3) -> M::Vec3 {
    match rule.scale_rule {
        ScaleRule::Copy => s,
        ScaleRule::Uniform => {
            let [x, y, z] = M::vec3_to_array(s);
            M::vec3_scale(rule.scale_ratio, (x * y * z).abs().cbrt())
        }
        _ => M::vec3_mul(s, rule.scale_ratio),
    }
}

/// How a translated (root-to-hips chain) joint's translation is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum TranslationRule {
    /// The source local translation as is.
    Copy,
    /// `scale · rotation · t_A(source) + offset`.
    Affine,
    /// As `Affine`, with the source position composed along the paths.
    Path,
}

/// A joint of the root-to-hips chain.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Displacement<M: MathBackend> {
    pub joint: u16,
    pub source: u16,
    pub rule: TranslationRule,
    pub scale: f32,
    pub rotation: M::Quat,
    pub offset: M::Vec3,
    pub up: PathRange,
    pub down: PathRange,
}

/// The immutable runtime joint map from a source skeleton to a target
/// skeleton, in flat arrays indexed by target joint, with every rest-pose
/// correction precomputed (see the [module docs](super) for the math).
/// Built by [`super::RawRetargetMap::build`]; shared by every character.
#[derive(Clone, Debug)]
pub struct RetargetMap<M: MathBackend = GlamBackend> {
    pub(crate) source_names: Vec<String>,
    pub(crate) target_names: Vec<String>,
    pub(crate) sources: Vec<u16>,
    pub(crate) joints: Vec<JointRule<M>>,
    pub(crate) target_rest: Vec<JointTransform<M>>,
    /// Model-space reference rotation per target joint (`E`: the rest
    /// rotation, or the bone-aligned one).
    pub(crate) reference: Vec<M::Quat>,
    pub(crate) displacements: Vec<Displacement<M>>,
    pub(crate) paths: Vec<u16>,
    pub(crate) root: u16,
    pub(crate) hips: u16,
    pub(crate) hip_scale: f32,
    /// Source joint name → the first target joint following it.
    pub(crate) by_source: HashMap<String, u16>,
    /// Morph mesh renames `(source node, target node)` applied when baking.
    pub(crate) morph_meshes: Vec<(String, String)>,
}

impl<M: MathBackend> RetargetMap<M> {
    /// Joints of the source skeleton.
    #[inline]
    pub fn source_joint_count(&self) -> usize {
        self.source_names.len()
    }
    /// Joints of the target skeleton.
    #[inline]
    pub fn target_joint_count(&self) -> usize {
        self.target_names.len()
    }
    /// The source joint target joint `target` follows (`None`: unmapped, or out of range).
    #[inline]
    pub fn source_joint(&self, target: usize) -> Option<usize> {
        self.sources.get(target).filter(|&&s| s != NO_SOURCE).map(|&s| s as usize)
    }
    /// Number of mapped target joints.
    pub fn mapped_count(&self) -> usize {
        self.sources.iter().filter(|&&s| s != NO_SOURCE).count()
    }
    /// The mapped `(source name, target name)` pairs, in target joint order.
    pub fn pairs(&self) -> Vec<(&str, &str)> {
        (0..self.target_joint_count())
            .filter_map(|t| self.source_joint(t).map(|s| (self.source_names[s].as_str(), self.target_names[t].as_str())))
            .collect()
    }
    /// The target joint heading the translated chain.
    #[inline]
    pub fn root_joint(&self) -> usize {
        self.root as usize
    }
    /// The target hips joint (the bottom of the translated chain).
    #[inline]
    pub fn hips_joint(&self) -> usize {
        self.hips as usize
    }
    /// The target joints whose translation follows the source (the mapped
    /// joints from the root down to the hips), top first.
    pub fn translated_joints(&self) -> impl Iterator<Item = usize> + '_ {
        self.displacements.iter().map(|d| d.joint as usize)
    }
    /// The scale of the translated chain's displacement (target / source leg height).
    #[inline]
    pub fn hip_scale(&self) -> f32 {
        self.hip_scale
    }
    /// The rest correction `C(j) = R_A(s(j))⁻¹ · R_B(j)` of a mapped target
    /// joint (`None` for an unmapped one).
    pub fn rest_correction(&self, target: usize) -> Option<M::Quat> {
        self.source_joint(target).map(|_| self.joints[target].post)
    }
    /// The parent correction `pre(j) = R_B(parent)⁻¹ · R_A(s(mapped ancestor))`
    /// of a mapped target joint (`C(parent)⁻¹` when the parent is mapped).
    pub fn parent_correction(&self, target: usize) -> Option<M::Quat> {
        self.source_joint(target).map(|_| self.joints[target].pre)
    }
    /// The model-space rotation of target joint `target` that corresponds to
    /// the source's rest pose: its rest rotation, or with
    /// [`super::RawRetargetMap::align_bone_directions`] the rest rotation
    /// turned so the bone points like the source's. Retargeted rotations
    /// satisfy `Q_B(j) · reference(j)⁻¹ = Q_A(s(j)) · R_A(s(j))⁻¹`.
    pub fn reference_rotation(&self, target: usize) -> Option<M::Quat> {
        self.reference.get(target).copied()
    }
    /// The target joint name that follows the source joint `source_name` (the
    /// first in target order when several do), for translating joint names in
    /// masks, montages and game code. `None` when no target joint follows it.
    pub fn map_joint_name(&self, source_name: &str) -> Option<&str> {
        self.by_source.get(source_name).map(|&t| self.target_names[t as usize].as_str())
    }
    /// Source joint names some target joint follows, in source order.
    pub fn mapped_source_names(&self) -> Vec<String> {
        self.source_names.iter().filter(|n| self.by_source.contains_key(n.as_str())).cloned().collect()
    }
    /// Bytes this value occupies, counting `Vec` capacities and strings (the
    /// name table approximately, as [`crate::Skeleton::memory_bytes`] does).
    pub fn memory_bytes(&self) -> usize {
        use core::mem::size_of;
        let strings = |v: &[String]| v.iter().map(String::capacity).sum::<usize>();
        size_of::<Self>()
            + self.source_names.capacity() * size_of::<String>()
            + strings(&self.source_names)
            + self.target_names.capacity() * size_of::<String>()
            + strings(&self.target_names)
            + self.sources.capacity() * 2
            + self.joints.capacity() * size_of::<JointRule<M>>()
            + self.target_rest.capacity() * size_of::<JointTransform<M>>()
            + self.reference.capacity() * size_of::<M::Quat>()
            + self.displacements.capacity() * size_of::<Displacement<M>>()
            + self.paths.capacity() * 2
            + self.by_source.capacity() * (size_of::<String>() + 2)
            + self.by_source.keys().map(String::capacity).sum::<usize>()
    }
}

/// Product of the source local rotations along a path (top first).
#[inline]
fn chain_rotation<M: MathBackend>(pose: &[JointTransform<M>], path: &[u16]) -> M::Quat {
    let mut q = M::quat_identity();
    for (i, &k) in path.iter().enumerate() {
        let r = pose[k as usize].rotation;
        q = if i == 0 { r } else { M::quat_mul(q, r) };
    }
    q
}

/// The matrix of the source local transforms along a path (top first).
#[inline]
fn chain_matrix<M: MathBackend>(pose: &[JointTransform<M>], path: &[u16]) -> M::Mat4 {
    let mut m = M::mat4_identity();
    for &k in path {
        let t = &pose[k as usize];
        m = M::mat4_mul_trs(&m, t.translation, t.rotation, t.scale);
    }
    m
}

/// The rotation of the path's last joint relative to the up path's last joint.
#[inline]
pub(crate) fn relative_rotation<M: MathBackend>(pose: &[JointTransform<M>], paths: &[u16], up: PathRange, down: PathRange) -> M::Quat {
    let down = chain_rotation::<M>(pose, down.of(paths));
    if up.len == 0 {
        down
    } else {
        M::quat_mul(M::quat_conjugate(chain_rotation::<M>(pose, up.of(paths))), down)
    }
}

/// The position of the down path's last joint in the frame of the up path's
/// last joint (the path's common top when the up path is empty).
#[inline]
pub(crate) fn relative_position<M: MathBackend>(pose: &[JointTransform<M>], paths: &[u16], up: PathRange, down: PathRange) -> M::Vec3 {
    let p = match down.of(paths).split_last() {
        Some((&last, above)) => M::mat4_transform_point(&chain_matrix::<M>(pose, above), pose[last as usize].translation),
        // The source joint is an ancestor of the up path's end: its own origin.
        None => M::vec3(0.0, 0.0, 0.0),
    };
    if up.len == 0 {
        p
    } else {
        M::mat4_transform_point(&M::mat4_inverse(&chain_matrix::<M>(pose, up.of(paths))), p)
    }
}

/// Retargets one source local pose onto the target skeleton: rotations
/// relative to each rest pose, the root-to-hips chain's translation
/// displacement scaled, everything else from the target's rest pose.
///
/// ```
/// use tromotion_core::{retarget::{RawRetargetMap, RetargetJob}, *};
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// let mut a = RawSkeleton::<GlamBackend>::new();
/// let root = a.add_joint("root", None, JointTransform::identity());
/// a.add_joint("tip", Some(root), JointTransform::from_arrays([0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0], [1.0; 3]));
/// let a = a.build()?;
/// let mut b = RawSkeleton::<GlamBackend>::new();
/// let root = b.add_joint("Root", None, JointTransform::identity());
/// b.add_joint("Tip", Some(root), JointTransform::from_arrays([0.0, 2.0, 0.0], [0.0, 0.0, 0.0, 1.0], [1.0; 3]));
/// let b = b.build()?;
/// let map = RawRetargetMap::new().with_pair("root", "Root").with_pair("tip", "Tip").with_hip_scale(2.0).build(&a, &b)?;
///
/// let mut pose = a.rest_pose().to_vec();
/// pose[0].rotation = glam::Quat::from_rotation_z(0.5);
/// let mut out = b.rest_pose().to_vec(); // allocate once
/// RetargetJob { map: &map, source_pose: &pose, output: &mut out }.run()?;
/// assert_eq!(out[0].rotation, pose[0].rotation); // same rest frames: copied exactly
/// assert_eq!(out[1].translation, glam::Vec3::new(0.0, 2.0, 0.0)); // B's own bone length
/// # Ok(())
/// # }
/// ```
pub struct RetargetJob<'a, M: MathBackend = GlamBackend> {
    /// The map (built for the source and target skeletons).
    pub map: &'a RetargetMap<M>,
    /// The source local pose, one transform per source joint.
    pub source_pose: &'a [JointTransform<M>],
    /// The target local pose, one transform per target joint.
    pub output: &'a mut [JointTransform<M>],
}

impl<M: MathBackend> RetargetJob<'_, M> {
    /// Checks the buffer lengths.
    pub fn validate(&self) -> Result<(), JobError> {
        let (s, t) = (self.map.source_joint_count(), self.map.target_joint_count());
        if self.source_pose.len() != s {
            return Err(JobError::LengthMismatch { what: "retarget source pose", actual: self.source_pose.len(), expected: s });
        }
        if self.output.len() != t {
            return Err(JobError::LengthMismatch { what: "retarget output", actual: self.output.len(), expected: t });
        }
        Ok(())
    }

    /// Validates, then retargets. Allocation-free.
    pub fn run(self) -> Result<(), JobError> {
        self.validate()?;
        let map = self.map;
        let src = self.source_pose;
        let paths = &map.paths[..];
        for (j, ((out, rule), rest)) in self.output.iter_mut().zip(&map.joints).zip(&map.target_rest).enumerate() {
            let rotation = match rule.rule {
                RotationRule::Rest => rest.rotation,
                RotationRule::Copy => src[map.sources[j] as usize].rotation,
                RotationRule::Direct => M::quat_mul(M::quat_mul(rule.pre, src[map.sources[j] as usize].rotation), rule.post),
                RotationRule::Path => M::quat_mul(M::quat_mul(rule.pre, relative_rotation::<M>(src, paths, rule.up, rule.down)), rule.post),
            };
            let scale = match rule.scale_rule {
                ScaleRule::Rest => rest.scale,
                _ => map_scale::<M>(rule, src[map.sources[j] as usize].scale),
            };
            *out = JointTransform { translation: rest.translation, rotation, scale };
        }
        for d in &map.displacements {
            let t = match d.rule {
                TranslationRule::Copy => src[d.source as usize].translation,
                TranslationRule::Affine => affine::<M>(d, src[d.source as usize].translation),
                TranslationRule::Path => affine::<M>(d, relative_position::<M>(src, paths, d.up, d.down)),
            };
            self.output[d.joint as usize].translation = t;
        }
        Ok(())
    }
}

#[inline]
pub(crate) fn affine<M: MathBackend>(d: &Displacement<M>, x: M::Vec3) -> M::Vec3 {
    M::vec3_add(M::vec3_scale(M::quat_rotate_vec3(d.rotation, x), d.scale), d.offset)
}
