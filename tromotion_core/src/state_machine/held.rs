//! Held poses of interrupted cross-fades, stored compactly: only the
//! (joint, property) pairs that some clip of the layer animates (within the
//! layer's mask, for upper layers). Everywhere else a blend of the layer's
//! poses holds the layer's default value (the rest pose; the identity in an
//! additive layer, whose clips are deltas), so nothing else needs storing:
//! 464 B for both layers of the demo machine instead of two 1104 B poses.

use crate::accumulate::{Acc, JointWeight, WRITE};
use crate::clip::Clip;
use crate::math::MathBackend;
use crate::transform::JointTransform;

/// Which values of a layer's held pose are stored, and where.
#[derive(Clone, Debug, Default)]
pub(crate) struct HeldLayout {
    /// Joints (ascending) whose translation is stored.
    pub translations: Vec<u16>,
    /// Joints (ascending) whose rotation is stored.
    pub rotations: Vec<u16>,
    /// Joints (ascending) whose scale is stored.
    pub scales: Vec<u16>,
    /// First slot in the context's vector array (translations, then scales).
    pub vec3_start: usize,
    /// First slot in the context's quaternion array.
    pub quat_start: usize,
    /// Values not stored are the identity (additive layer), else the rest pose.
    pub additive: bool,
}

impl HeldLayout {
    /// The layout of a layer playing `clips`, whose root-motion joints
    /// (`roots`, all three properties: stripping may touch them) are adjusted
    /// after sampling, restricted to joints with `mask` weight > 0 when given.
    pub fn new<'c, M: MathBackend + 'c>(joint_count: usize, clips: impl Iterator<Item = &'c Clip<M>>, roots: &[usize], mask: Option<&[f32]>, additive: bool) -> Self {
        let mut used = vec![0u8; joint_count];
        let mut mark = |joint: usize, bit: u8| {
            if let Some(u) = used.get_mut(joint) {
                *u |= bit;
            }
        };
        for clip in clips {
            clip.translations.iter().for_each(|h| mark(h.joint as usize, 1));
            clip.rotations.iter().for_each(|h| mark(h.joint as usize, 2));
            clip.scales.iter().for_each(|h| mark(h.joint as usize, 4));
        }
        for &r in roots {
            mark(r, 7);
        }
        let visible = |j: usize| mask.is_none_or(|m| m.get(j).is_some_and(|&w| w > 0.0));
        let joints = |bit: u8| (0..joint_count).filter(|&j| used[j] & bit != 0 && visible(j)).map(|j| j as u16).collect::<Vec<u16>>();
        Self { translations: joints(1), rotations: joints(2), scales: joints(4), vec3_start: 0, quat_start: 0, additive }
    }
    /// Vector slots used (translations and scales).
    pub fn vec3_len(&self) -> usize {
        self.translations.len() + self.scales.len()
    }
    /// Quaternion slots used.
    pub fn quat_len(&self) -> usize {
        self.rotations.len()
    }

    #[inline]
    fn default_at<M: MathBackend>(&self, rest: &JointTransform<M>) -> JointTransform<M> {
        if self.additive { JointTransform::identity() } else { *rest }
    }

    /// Stores the layout's values of `pose` (a full pose) into the slots.
    pub fn gather<M: MathBackend>(&self, pose: &[JointTransform<M>], vec3: &mut [M::Vec3], quat: &mut [M::Quat]) {
        let nt = self.translations.len();
        for (i, &j) in self.translations.iter().enumerate() {
            if let (Some(p), Some(slot)) = (pose.get(j as usize), vec3.get_mut(self.vec3_start + i)) {
                *slot = p.translation;
            }
        }
        for (i, &j) in self.scales.iter().enumerate() {
            if let (Some(p), Some(slot)) = (pose.get(j as usize), vec3.get_mut(self.vec3_start + nt + i)) {
                *slot = p.scale;
            }
        }
        for (i, &j) in self.rotations.iter().enumerate() {
            if let (Some(p), Some(slot)) = (pose.get(j as usize), quat.get_mut(self.quat_start + i)) {
                *slot = p.rotation;
            }
        }
    }

    /// Calls `f` for every joint with its held transform.
    #[inline]
    fn for_each<M: MathBackend>(&self, rest: &[JointTransform<M>], vec3: &[M::Vec3], quat: &[M::Quat], mut active: impl FnMut(usize) -> bool, mut f: impl FnMut(usize, &JointTransform<M>)) {
        let nt = self.translations.len();
        let (mut it, mut is, mut ir) = (0usize, 0usize, 0usize);
        for (j, r) in rest.iter().enumerate() {
            let th = self.translations.get(it).is_some_and(|&x| x as usize == j);
            let sh = self.scales.get(is).is_some_and(|&x| x as usize == j);
            let rh = self.rotations.get(ir).is_some_and(|&x| x as usize == j);
            if active(j) {
                let mut x = self.default_at(r);
                if let Some(&v) = vec3.get(self.vec3_start + it).filter(|_| th) {
                    x.translation = v;
                }
                if let Some(&v) = vec3.get(self.vec3_start + nt + is).filter(|_| sh) {
                    x.scale = v;
                }
                if let Some(&q) = quat.get(self.quat_start + ir).filter(|_| rh) {
                    x.rotation = q;
                }
                f(j, &x);
            }
            it += th as usize;
            is += sh as usize;
            ir += rh as usize;
        }
    }

    /// The held pose as a full pose (for snapshots).
    pub fn expand<M: MathBackend>(&self, rest: &[JointTransform<M>], vec3: &[M::Vec3], quat: &[M::Quat]) -> Vec<JointTransform<M>> {
        let mut out = rest.to_vec();
        self.for_each(rest, vec3, quat, |_| true, |j, x| out[j] = *x);
        out
    }

    /// Puts the held pose into `target`, joint `j` with weight
    /// `weight × joints.at(j)`.
    pub fn accumulate<M: MathBackend, W: JointWeight, const MODE: u8>(&self, rest: &[JointTransform<M>], vec3: &[M::Vec3], quat: &[M::Quat], weight: f32, joints: W, target: &mut Acc<'_, M, MODE>) {
        let w = |j: usize| weight * joints.at(j);
        self.for_each(rest, vec3, quat, |j| MODE == WRITE || w(j) > 0.0, |j, x| {
            target.begin_joint(j, joints.at(j));
            let wj = w(j);
            if wj > 0.0 {
                target.put(j, wj, x);
            } else {
                target.clear(j);
            }
        });
    }
}
