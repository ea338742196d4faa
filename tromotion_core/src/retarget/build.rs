//! Computing a [`RetargetMap`] from the resolved joint pairs: rest frames,
//! corrections, source paths, the root-to-hips chain and the hip scale.

use super::error::RetargetError;
use super::humanoid::{classify_humanoid, HumanoidBone};
use super::runtime::{relative_position, Displacement, JointRule, PathRange, RetargetMap, RotationRule, ScaleRule, TranslationRule, NO_SOURCE};
use crate::math::MathBackend;
use crate::skeleton::Skeleton;
use std::collections::HashMap;

/// A correction whose rotation angle is below this (2·|xyz| of the quaternion)
/// becomes the exact identity, so identical rest frames retarget exactly.
const SNAP_TO_IDENTITY: f32 = 2e-7;

/// Rest-pose model-space frames of a skeleton.
pub(crate) struct RestFrames<M: MathBackend> {
    /// Model rotations: products of the local rest rotations (no scale).
    pub rotation: Vec<M::Quat>,
    /// Model matrices.
    pub matrix: Vec<M::Mat4>,
    /// Depth below a root (roots: 0).
    pub depth: Vec<u16>,
}

impl<M: MathBackend> RestFrames<M> {
    pub fn new(skeleton: &Skeleton<M>) -> Self {
        let n = skeleton.joint_count();
        let mut frames = Self { rotation: Vec::with_capacity(n), matrix: Vec::with_capacity(n), depth: Vec::with_capacity(n) };
        for (j, rest) in skeleton.rest_pose().iter().enumerate() {
            let (rotation, matrix, depth) = match skeleton.parent(j) {
                None => (M::quat_normalize(rest.rotation), rest.to_matrix(), 0),
                Some(p) => (
                    M::quat_normalize(M::quat_mul(frames.rotation[p], rest.rotation)),
                    M::mat4_mul_trs(&frames.matrix[p], rest.translation, rest.rotation, rest.scale),
                    frames.depth[p] + 1,
                ),
            };
            frames.rotation.push(rotation);
            frames.matrix.push(matrix);
            frames.depth.push(depth);
        }
        frames
    }
    /// Model rotation of `joint`, the identity for the model root (`None`).
    pub fn rotation_of(&self, joint: Option<usize>) -> M::Quat {
        joint.map_or_else(M::quat_identity, |j| self.rotation[j])
    }
    /// Uniform model scale of `joint` (cube root of the determinant), 1 for `None`.
    pub fn scale_of(&self, joint: Option<usize>) -> f32 {
        joint.map_or(1.0, |j| M::mat4_determinant(&self.matrix[j]).abs().cbrt())
    }
    /// Model-space height (+Y) of `joint`.
    pub fn height(&self, joint: usize) -> f32 {
        M::mat4_to_cols_array(&self.matrix[joint])[13]
    }
    /// Model-space position of `joint`.
    pub fn position(&self, joint: usize) -> M::Vec3 {
        let c = M::mat4_to_cols_array(&self.matrix[joint]);
        M::vec3(c[12], c[13], c[14])
    }
}

/// The shortest-arc rotation taking unit vector `a` onto unit vector `b`.
fn shortest_arc<M: MathBackend>(a: M::Vec3, b: M::Vec3) -> M::Quat {
    let d = M::vec3_dot(a, b);
    if d < -0.999_999 {
        // Opposite: half a turn about any axis perpendicular to `a`.
        let [x, y, z] = M::vec3_to_array(a);
        let axis = M::vec3_normalize_or_zero(if x.abs() < 0.9 { M::vec3(0.0, z, -y) } else { M::vec3(-z, 0.0, x) });
        let [ax, ay, az] = M::vec3_to_array(axis);
        return M::quat(ax, ay, az, 0.0);
    }
    let [x, y, z] = M::vec3_to_array(M::vec3_cross(a, b));
    M::quat_normalize(M::quat(x, y, z, 1.0 + d))
}

/// The target's reference model rotations `E` (see [`RetargetMap::reference_rotation`]):
/// the rest rotations, or with `align` each mapped joint with exactly one
/// mapped child (through unmapped joints) turned by the shortest arc that
/// points it at that child like the source's rest bone, parents first.
fn reference_rotations<M: MathBackend>(
    target: &Skeleton<M>,
    fa: &RestFrames<M>,
    fb: &RestFrames<M>,
    sources: &[Option<u16>],
    mapped_parent: &[Option<usize>],
    align: bool,
) -> Vec<M::Quat> {
    let n = target.joint_count();
    // Per joint: its mapped child and that child's source joint.
    let mut aim: Vec<Option<(usize, usize)>> = vec![None; n];
    let mut children = vec![0u32; n];
    for c in 0..n {
        if let (Some(sc), Some(j)) = (sources[c], mapped_parent[c]) {
            children[j] += 1;
            aim[j] = Some((c, sc as usize));
        }
    }
    let mut reference: Vec<M::Quat> = Vec::with_capacity(n);
    for j in 0..n {
        let mut e = match target.parent(j) {
            None => M::quat_normalize(target.rest_pose()[j].rotation),
            Some(p) => M::quat_normalize(M::quat_mul(reference[p], target.rest_pose()[j].rotation)),
        };
        if let (true, Some(s), Some((c, sc)), 1) = (align, sources[j], aim[j], children[j]) {
            let local = M::quat_rotate_vec3(M::quat_conjugate(fb.rotation[j]), M::vec3_sub(fb.position(c), fb.position(j)));
            let from = M::vec3_normalize_or_zero(M::quat_rotate_vec3(e, local));
            let to = M::vec3_normalize_or_zero(M::vec3_sub(fa.position(sc), fa.position(s as usize)));
            let nonzero = |v: M::Vec3| M::vec3_dot(v, v) > 0.5;
            // Bones already within 1e-6 rad keep their rest rotation exactly.
            let cross = M::vec3_cross(from, to);
            let aligned = M::vec3_dot(from, to) > 0.0 && M::vec3_dot(cross, cross) <= 1e-12;
            if nonzero(from) && nonzero(to) && !aligned {
                e = M::quat_normalize(M::quat_mul(shortest_arc::<M>(from, to), e));
            }
        }
        reference.push(e);
    }
    reference
}

fn is_identity<M: MathBackend>(q: M::Quat) -> bool {
    M::quat_to_array(q) == [0.0, 0.0, 0.0, 1.0]
}

/// `q` normalised, or the exact identity when within [`SNAP_TO_IDENTITY`] of it.
fn snap<M: MathBackend>(q: M::Quat) -> M::Quat {
    let [x, y, z, _] = M::quat_to_array(q);
    if 2.0 * (x * x + y * y + z * z).sqrt() <= SNAP_TO_IDENTITY {
        M::quat_identity()
    } else {
        M::quat_normalize(q)
    }
}

/// Lowest common ancestor of `a` and `b` (`None`: different roots).
fn common_ancestor<M: MathBackend>(skeleton: &Skeleton<M>, depth: &[u16], mut a: usize, mut b: usize) -> Option<usize> {
    while depth[a] > depth[b] {
        a = skeleton.parent(a)?;
    }
    while depth[b] > depth[a] {
        b = skeleton.parent(b)?;
    }
    while a != b {
        a = skeleton.parent(a)?;
        b = skeleton.parent(b)?;
    }
    Some(a)
}

/// Appends the joints strictly below `top` down to `joint` (top first; the
/// whole chain from a root when `top` is `None`) to `paths`.
fn push_path<M: MathBackend>(skeleton: &Skeleton<M>, top: Option<usize>, joint: usize, paths: &mut Vec<u16>) -> PathRange {
    let start = paths.len();
    let mut j = Some(joint);
    while let Some(k) = j {
        if Some(k) == top {
            break;
        }
        paths.push(k as u16);
        j = skeleton.parent(k);
    }
    paths[start..].reverse();
    PathRange { start: start as u32, len: (paths.len() - start) as u32 }
}

/// The source paths of target joint `joint` (see the module docs): the up
/// path from the common ancestor to `a`, the down path to `source`.
struct SourcePaths {
    a: Option<usize>,
    up: PathRange,
    down: PathRange,
    direct: bool,
}

fn source_paths<M: MathBackend>(source: &Skeleton<M>, frames: &RestFrames<M>, a: Option<usize>, s: usize, paths: &mut Vec<u16>) -> SourcePaths {
    let top = a.and_then(|a| common_ancestor(source, &frames.depth, a, s));
    // Different source roots: go up to the model root from `a` as well.
    let up = match a {
        Some(a) => push_path(source, top, a, paths),
        None => PathRange::default(),
    };
    let down = push_path(source, top, s, paths);
    let direct = up.len == 0 && down.len == 1 && (a.is_none() || top == a);
    SourcePaths { a, up, down, direct }
}

pub(crate) fn build_map<M: MathBackend>(
    source: &Skeleton<M>,
    target: &Skeleton<M>,
    sources: Vec<Option<u16>>,
    root: Option<usize>,
    hips: Option<usize>,
    hip_scale: Option<f32>,
    align: bool,
) -> Result<RetargetMap<M>, RetargetError> {
    let n = target.joint_count();
    let (fa, fb) = (RestFrames::new(source), RestFrames::new(target));
    let mapped = |j: usize| sources[j].is_some();
    let mapped_parent: Vec<Option<usize>> = (0..n)
        .map(|j| {
            let mut k = target.parent(j);
            while let Some(x) = k {
                if mapped(x) {
                    return Some(x);
                }
                k = target.parent(x);
            }
            None
        })
        .collect();
    let reference = reference_rotations(target, &fa, &fb, &sources, &mapped_parent, align);
    // The reference pose's frames (the rest pose unless aligned), for heights.
    let fe = if align {
        let mut raw = target.to_raw();
        for (j, joint) in raw.joints.iter_mut().enumerate() {
            joint.rest.rotation = target.parent(j).map_or(reference[j], |p| M::quat_mul(M::quat_conjugate(reference[p]), reference[j]));
        }
        // Only rotations changed, so this builds; should it not (non-finite
        // reference rotations from degenerate bones), measure on the rest pose.
        match raw.build() {
            Ok(aligned) => RestFrames::new(&aligned),
            Err(_) => RestFrames::new(target),
        }
    } else {
        RestFrames::new(target)
    };
    let name = |j: usize| target.joint_names()[j].clone();
    let rig = classify_humanoid(target);
    let humanoid_hips = rig.get(HumanoidBone::Hips).filter(|&h| mapped(h));
    // The highest mapped joint at or above `j`.
    let highest_mapped_above = |j: usize| {
        let mut best = j;
        let mut k = Some(j);
        while let Some(x) = k {
            if mapped(x) {
                best = x;
            }
            k = target.parent(x);
        }
        best
    };
    let (root, hips) = match (root, hips) {
        (Some(r), Some(h)) => (r, h),
        (None, Some(h)) => (highest_mapped_above(h), h),
        (Some(r), None) => (r, humanoid_hips.filter(|&h| target.is_descendant_of(h, r)).unwrap_or(r)),
        (None, None) => match humanoid_hips {
            Some(h) => (highest_mapped_above(h), h),
            // No hips: the highest mapped joint is root and hips (`resolve`
            // rejects maps without any mapped joint).
            None => {
                let top = (0..n).filter(|&j| mapped(j)).min_by_key(|&j| (fb.depth[j], j)).ok_or(RetargetError::EmptyMap { source_joints: source.joint_count(), target_joints: n })?;
                (top, top)
            }
        },
    };
    if !target.is_descendant_of(hips, root) {
        return Err(RetargetError::HipsNotBelowRoot { hips: name(hips), root: name(root) });
    }

    let k = match hip_scale {
        Some(k) => k,
        None => measure_hip_scale(&rig, &sources, hips, &fa, &fe)?,
    };

    let mut paths = Vec::new();
    let mut joints = Vec::with_capacity(n);
    let mut chain_paths = HashMap::new();
    let reference_of = |j: Option<usize>| j.map_or_else(M::quat_identity, |j| reference[j]);
    for j in 0..n {
        let Some(s) = sources[j].map(usize::from) else {
            let (pre, post, scale_ratio) = (M::quat_identity(), M::quat_identity(), M::vec3(1.0, 1.0, 1.0));
            joints.push(JointRule { rule: RotationRule::Rest, scale_rule: ScaleRule::Rest, pre, post, scale_ratio, up: PathRange::default(), down: PathRange::default() });
            continue;
        };
        // The source joint of the nearest mapped ancestor (mapped, so `Some`).
        let a = mapped_parent[j].and_then(|m| sources[m]).map(usize::from);
        let sp = source_paths(source, &fa, a, s, &mut paths);
        let pre = snap::<M>(M::quat_mul(M::quat_conjugate(reference_of(target.parent(j))), fa.rotation_of(a)));
        let post = snap::<M>(M::quat_mul(M::quat_conjugate(fa.rotation[s]), reference[j]));
        let rule = match sp.direct {
            true if is_identity::<M>(pre) && is_identity::<M>(post) => RotationRule::Copy,
            true => RotationRule::Direct,
            false => RotationRule::Path,
        };
        let (scale_rule, scale_ratio) = scale_rule::<M>(source.rest_pose()[s].scale, target.rest_pose()[j].scale, is_identity::<M>(post));
        joints.push(JointRule { rule, scale_rule, pre, post, scale_ratio, up: sp.up, down: sp.down });
        chain_paths.insert(j, sp);
    }

    // The translated chain: mapped joints from the root down to the hips.
    let mut chain = Vec::new();
    let mut j = Some(hips);
    while let Some(x) = j {
        if let Some(s) = sources[x] {
            chain.push((x, s as usize));
        }
        if x == root {
            break;
        }
        j = target.parent(x);
    }
    chain.reverse();
    let source_rest = source.rest_pose();
    let displacements = chain
        .into_iter()
        .map(|(j, s)| {
            let sp = &chain_paths[&j];
            let p = target.parent(j);
            let mut scale = k * fa.scale_of(sp.a) / fb.scale_of(p);
            if (scale - 1.0).abs() <= 1e-7 {
                scale = 1.0;
            }
            let rotation = joints[j].pre;
            let rest_x = if sp.direct { source_rest[s].translation } else { relative_position::<M>(source_rest, &paths, sp.up, sp.down) };
            let mut moved = rest_x;
            if !is_identity::<M>(rotation) {
                moved = M::quat_rotate_vec3(rotation, moved);
            }
            if scale != 1.0 {
                moved = M::vec3_scale(moved, scale);
            }
            let offset = M::vec3_sub(target.rest_pose()[j].translation, moved);
            let rule = match sp.direct {
                true if scale == 1.0 && is_identity::<M>(rotation) && M::vec3_to_array(offset) == [0.0; 3] => TranslationRule::Copy,
                true => TranslationRule::Affine,
                false => TranslationRule::Path,
            };
            Displacement { joint: j as u16, source: s as u16, rule, scale, rotation, offset, up: sp.up, down: sp.down }
        })
        .collect();

    let mut by_source = HashMap::new();
    for (t, s) in sources.iter().enumerate() {
        if let Some(s) = s {
            by_source.entry(source.joint_names()[*s as usize].clone()).or_insert(t as u16);
        }
    }
    Ok(RetargetMap {
        source_names: source.joint_names().to_vec(),
        target_names: target.joint_names().to_vec(),
        sources: sources.iter().map(|s| s.unwrap_or(NO_SOURCE)).collect(),
        joints,
        target_rest: target.rest_pose().to_vec(),
        reference,
        displacements,
        paths,
        root: root as u16,
        hips: hips as u16,
        hip_scale: k,
        by_source,
        morph_meshes: Vec::new(),
    })
}

/// The scale rule of a joint with source rest scale `a` and target rest scale `b`.
fn scale_rule<M: MathBackend>(a: M::Vec3, b: M::Vec3, same_frame: bool) -> (ScaleRule, M::Vec3) {
    let (a3, b3) = (M::vec3_to_array(a), M::vec3_to_array(b));
    if a3.contains(&0.0) {
        return (ScaleRule::Rest, M::vec3(1.0, 1.0, 1.0));
    }
    if !same_frame {
        let volume = (a3[0] * a3[1] * a3[2]).abs().cbrt();
        return (ScaleRule::Uniform, M::vec3_scale(b, 1.0 / volume));
    }
    if a3 == b3 {
        return (ScaleRule::Copy, M::vec3(1.0, 1.0, 1.0));
    }
    (ScaleRule::PerAxis, M::vec3(b3[0] / a3[0], b3[1] / a3[1], b3[2] / a3[2]))
}

/// Target leg height over source leg height: the upper legs' (else the hips')
/// mean rest height above the lowest foot or toe (else the lowest mapped joint).
fn measure_hip_scale<M: MathBackend>(
    rig: &super::HumanoidRig,
    sources: &[Option<u16>],
    hips: usize,
    fa: &RestFrames<M>,
    fb: &RestFrames<M>,
) -> Result<f32, RetargetError> {
    use HumanoidBone::*;
    let mapped_roles = |bones: &[HumanoidBone]| -> Vec<usize> { bones.iter().filter_map(|&b| rig.get(b)).filter(|&j| sources[j].is_some()).collect() };
    let mut legs = mapped_roles(&[LeftUpperLeg, RightUpperLeg]);
    if legs.is_empty() {
        legs.push(hips);
    }
    let mut feet = mapped_roles(&[LeftFoot, RightFoot, LeftToes, RightToes]);
    if feet.is_empty() {
        feet = (0..sources.len()).filter(|&j| sources[j].is_some()).collect();
    }
    let height = |frames: &RestFrames<M>, legs: &[usize], feet: &[usize]| {
        let top = legs.iter().map(|&j| frames.height(j)).sum::<f32>() / legs.len() as f32;
        let bottom = feet.iter().map(|&j| frames.height(j)).fold(f32::INFINITY, f32::min);
        top - bottom
    };
    // The same joints' sources (all mapped; an empty list gives a NaN
    // height, reported below rather than a panic).
    let of_source = |joints: &[usize]| -> Vec<usize> { joints.iter().filter_map(|&j| sources[j]).map(usize::from).collect() };
    let target_height = height(fb, &legs, &feet);
    let source_height = height(fa, &of_source(&legs), &of_source(&feet));
    if !(source_height > 1e-6 && target_height > 1e-6 && source_height.is_finite() && target_height.is_finite()) {
        return Err(RetargetError::DegenerateHipHeight { source_height, target_height });
    }
    Ok(target_height / source_height)
}
