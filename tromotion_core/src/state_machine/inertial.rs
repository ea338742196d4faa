//! Inertialised transitions (Bollo, "Inertialization: High-Performance
//! Animation Transitions in Gears of War", GDC 2018; Unreal's
//! "Inertialization"): the layer switches to the destination at once and
//! only the destination is evaluated; the difference between the pose the
//! layer would have shown (the source, extrapolated one frame) and the
//! destination's pose decays to zero over the transition's duration along a
//! quintic that starts with the difference's velocity and ends with zero
//! value, velocity and acceleration. So nothing jumps, joint velocities are
//! continuous at the switch, and the cost per frame is one state plus a few
//! multiply-adds per animated value (a cross-fade samples both states).
//!
//! Offsets are kept per value the layer's clips animate (the layer's
//! [`HeldLayout`]): translations and scales as vectors, rotations as
//! rotation vectors (axis × angle, applied as `exp(offset) · q`), each with
//! its initial velocity. Supported on the base layer, whose pose is the
//! accumulator itself before the other layers are added.

use super::held::HeldLayout;
use crate::math::rotation_vector::{from_rotation_vector, rotation_vector};
use crate::math::MathBackend;
use crate::transform::JointTransform;

/// Decays shorter than this (seconds) are over at once: no frame could show
/// them, and the quintic's coefficients divide by `t1²`.
pub(crate) const MIN_DECAY_SECONDS: f32 = 1e-4;

/// `x(t)` of Bollo's quintic from `x0` with velocity `v0`, reaching 0 with
/// zero velocity and acceleration at `t1` (0 from then on).
#[inline]
pub(crate) fn quintic(x0: f32, v0: f32, t1: f32, t: f32) -> f32 {
    if t >= t1 || !(t1 >= MIN_DECAY_SECONDS) {
        return 0.0;
    }
    // In f64, the decay capped at MAX_DECAY_SECONDS: `t1⁵` overflows f32
    // past ~4·10⁷ s.
    let (x0, v0, t1, t) = (x0 as f64, v0 as f64, (t1 as f64).min(MAX_DECAY_SECONDS), t as f64);
    if t >= t1 {
        return 0.0;
    }
    let (t1_2, t1_3) = (t1 * t1, t1 * t1 * t1);
    let a0 = (-8.0 * v0 * t1 - 20.0 * x0) / t1_2;
    let a = -(a0 * t1_2 + 6.0 * v0 * t1 + 12.0 * x0) / (2.0 * t1_3 * t1_2);
    let b = (3.0 * a0 * t1_2 + 16.0 * v0 * t1 + 30.0 * x0) / (2.0 * t1_3 * t1);
    let c = -(3.0 * a0 * t1_2 + 12.0 * v0 * t1 + 20.0 * x0) / (2.0 * t1_3);
    let x = (((((a * t + b) * t + c) * t + 0.5 * a0) * t + v0) * t + x0) as f32;
    if x.is_finite() {
        x
    } else {
        0.0
    }
}

/// Decays longer than this (seconds, 11.6 days) are computed as this long.
const MAX_DECAY_SECONDS: f64 = 1e6;

fn add3(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn sub3(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// One inertialisation in progress: per animated value of the layer, the
/// offset at the switch and its velocity (per second).
#[derive(Clone, Debug, Default)]
pub(crate) struct Inertial<M: MathBackend> {
    /// Offsets: translations, scales (vectors), then rotations (rotation
    /// vectors), in the layer's [`HeldLayout`] order.
    pub x: Vec<M::Vec3>,
    /// Their velocities.
    pub v: Vec<M::Vec3>,
    /// Seconds over which the offsets decay (from the first evaluate).
    pub t1: f32,
    /// The instance's inertialisation this holds (see `LayerState`).
    pub generation: u32,
}

/// A value of a pose as 3 floats: a translation or scale, or a rotation's
/// rotation vector.
#[derive(Clone, Copy)]
enum Slot {
    Translation(usize),
    Scale(usize),
    Rotation(usize),
}

impl<M: MathBackend> Inertial<M> {
    /// Room for a layer with `layout`.
    pub fn new(layout: &HeldLayout) -> Self {
        let n = layout.vec3_len() + layout.quat_len();
        Self { x: vec![M::vec3(0.0, 0.0, 0.0); n], v: vec![M::vec3(0.0, 0.0, 0.0); n], t1: 0.0, generation: 0 }
    }

    /// The values of the layout in slot order: `(slot index, what)`.
    fn slots(layout: &HeldLayout) -> impl Iterator<Item = (usize, Slot)> + '_ {
        let t = layout.translations.iter().map(|&j| Slot::Translation(j as usize));
        let s = layout.scales.iter().map(|&j| Slot::Scale(j as usize));
        let r = layout.rotations.iter().map(|&j| Slot::Rotation(j as usize));
        t.chain(s).chain(r).enumerate()
    }

    /// The offset of slot `i` at `t` seconds after the switch.
    #[inline]
    fn offset(&self, i: usize, t: f32) -> [f32; 3] {
        let (x, v) = (M::vec3_to_array(self.x[i]), M::vec3_to_array(self.v[i]));
        [quintic(x[0], v[0], self.t1, t), quintic(x[1], v[1], self.t1, t), quintic(x[2], v[2], self.t1, t)]
    }

    /// Adds the offsets at `t` to `pose`, each joint scaled by its weight
    /// sum (`sums`: the accumulator's; `None`: a finished pose, weight 1).
    pub fn apply(&self, layout: &HeldLayout, t: f32, pose: &mut [JointTransform<M>], sums: Option<&[f32]>) {
        if t >= self.t1 {
            return;
        }
        for (i, slot) in Self::slots(layout) {
            if i >= self.x.len() {
                break;
            }
            let o = self.offset(i, t);
            let (Slot::Translation(j) | Slot::Scale(j) | Slot::Rotation(j)) = slot;
            let w = sums.map_or(1.0, |s| s.get(j).copied().unwrap_or(0.0));
            let Some(p) = pose.get_mut(j) else { continue };
            if w == 0.0 {
                continue;
            }
            match slot {
                Slot::Translation(_) => p.translation = M::vec3_add(p.translation, M::vec3_scale(M::vec3(o[0], o[1], o[2]), w)),
                Slot::Scale(_) => p.scale = M::vec3_add(p.scale, M::vec3_scale(M::vec3(o[0], o[1], o[2]), w)),
                // Linear in the (possibly weighted) quaternion: exp(o) · q.
                Slot::Rotation(_) => p.rotation = M::quat_mul(from_rotation_vector::<M>(o), p.rotation),
            }
        }
    }

    fn value(slot: Slot, pose: &[JointTransform<M>]) -> [f32; 3] {
        match slot {
            Slot::Translation(j) => pose.get(j).map_or([0.0; 3], |p| M::vec3_to_array(p.translation)),
            Slot::Scale(j) => pose.get(j).map_or([1.0; 3], |p| M::vec3_to_array(p.scale)),
            Slot::Rotation(j) => pose.get(j).map_or([0.0; 3], |p| rotation_vector::<M>(p.rotation)),
        }
    }

    /// `value ⊕ offset`: added, or for rotations `exp(offset) · q`.
    fn plus(slot: Slot, value: [f32; 3], offset: [f32; 3]) -> [f32; 3] {
        match slot {
            Slot::Rotation(_) => rotation_vector::<M>(M::quat_mul(from_rotation_vector::<M>(offset), from_rotation_vector::<M>(value))),
            _ => add3(value, offset),
        }
    }

    /// Step 1 of a switch, with `older` the layer's pose two frames ago (as
    /// built from its description). `previous`: the times into a running
    /// inertialisation those two frames showed, whose offsets are added.
    /// Leaves `x ← older`, `v ← the offset the last frame showed`.
    pub fn capture_older(&mut self, layout: &HeldLayout, older: &[JointTransform<M>], previous: Option<(f32, f32)>) {
        for (i, slot) in Self::slots(layout) {
            if i >= self.x.len() {
                break;
            }
            let (o_older, o_last) = previous.map_or(([0.0; 3], [0.0; 3]), |(tb, tl)| (self.offset(i, tb), self.offset(i, tl)));
            let x = Self::plus(slot, Self::value(slot, older), o_older);
            self.x[i] = M::vec3(x[0], x[1], x[2]);
            self.v[i] = M::vec3(o_last[0], o_last[1], o_last[2]);
        }
    }

    /// Step 2, with `last` the pose the layer showed last frame (as built;
    /// step 1 kept its offset): `v ← last − older` (one frame's motion) and
    /// `x ← last + that` (the source extrapolated to this frame).
    pub fn capture_last(&mut self, layout: &HeldLayout, last: &[JointTransform<M>]) {
        for (i, slot) in Self::slots(layout) {
            let (Some(x), Some(v)) = (self.x.get(i).copied(), self.v.get_mut(i)) else { break };
            let (older, now) = (M::vec3_to_array(x), Self::plus(slot, Self::value(slot, last), M::vec3_to_array(*v)));
            let (step, ahead) = match slot {
                Slot::Rotation(_) => {
                    let (q_old, q_now) = (from_rotation_vector::<M>(older), from_rotation_vector::<M>(now));
                    let step = rotation_vector::<M>(M::quat_mul(q_now, M::quat_conjugate(q_old)));
                    (step, rotation_vector::<M>(M::quat_mul(from_rotation_vector::<M>(step), q_now)))
                }
                _ => {
                    let step = sub3(now, older);
                    (step, add3(now, step))
                }
            };
            *v = M::vec3(step[0], step[1], step[2]);
            self.x[i] = M::vec3(ahead[0], ahead[1], ahead[2]);
        }
    }

    /// Step 3, with the destination's pose this frame (`now`) and one frame
    /// earlier (`before_vec3` / `before_quat`: gathered in `layout`'s held
    /// slots), the frame's `dt` and the transition's duration left (`t1`):
    /// `x ← source − now` and `v ← (source step − destination step) / dt`.
    pub fn finish(&mut self, layout: &HeldLayout, before_vec3: &[M::Vec3], before_quat: &[M::Quat], now: &[JointTransform<M>], dt: f32, t1: f32) {
        // A switch at a (near) zero step has no velocity to go by.
        let inv_dt = if dt >= MIN_DECAY_SECONDS { 1.0 / dt } else { 0.0 };
        let nv = layout.vec3_len();
        for (i, slot) in Self::slots(layout) {
            let (Some(x), Some(v)) = (self.x.get(i).copied(), self.v.get(i).copied()) else { break };
            let (source, source_step) = (M::vec3_to_array(x), M::vec3_to_array(v));
            let d_before = match slot {
                Slot::Rotation(_) => before_quat.get(layout.quat_start + i - nv).map_or([0.0; 3], |&q| rotation_vector::<M>(q)),
                _ => before_vec3.get(layout.vec3_start + i).map_or([0.0; 3], |&v| M::vec3_to_array(v)),
            };
            let d_now = Self::value(slot, now);
            let (offset, dest_step) = match slot {
                Slot::Rotation(_) => {
                    let (q_s, q_b, q_n) = (from_rotation_vector::<M>(source), from_rotation_vector::<M>(d_before), from_rotation_vector::<M>(d_now));
                    (rotation_vector::<M>(M::quat_mul(q_s, M::quat_conjugate(q_n))), rotation_vector::<M>(M::quat_mul(q_n, M::quat_conjugate(q_b))))
                }
                _ => (sub3(source, d_now), sub3(d_now, d_before)),
            };
            let vel = sub3(source_step, dest_step);
            self.x[i] = M::vec3(offset[0], offset[1], offset[2]);
            self.v[i] = M::vec3(vel[0] * inv_dt, vel[1] * inv_dt, vel[2] * inv_dt);
        }
        self.t1 = t1;
    }

    /// Bytes held (capacities).
    pub fn memory_bytes(&self) -> usize {
        (self.x.capacity() + self.v.capacity()) * core::mem::size_of::<M::Vec3>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::GlamBackend;

    #[test]
    fn the_quintic_starts_at_its_value_and_velocity_and_ends_at_rest() {
        let (x0, v0, t1) = (2.0f32, -3.0f32, 0.5f32);
        let h = 1e-3;
        assert!((quintic(x0, v0, t1, 0.0) - x0).abs() < 1e-6);
        // Forward difference: v0 + a0 h / 2 (a0 = -112 here).
        assert!(((quintic(x0, v0, t1, h) - x0) / h - v0).abs() < 0.1);
        assert!(quintic(x0, v0, t1, t1 - 1e-4).abs() < 1e-6);
        assert_eq!(quintic(x0, v0, t1, t1), 0.0);
        let slope_end = (quintic(x0, v0, t1, t1 - h) - quintic(x0, v0, t1, t1 - 2.0 * h)) / h;
        assert!(slope_end.abs() < 1e-2, "{slope_end}");
    }

    #[test]
    fn rotation_vectors_round_trip() {
        for r in [[0.0, 0.0, 0.0], [0.3, -0.2, 0.1], [0.0, 3.0, 0.0], [1e-9, 0.0, 0.0]] {
            let q = from_rotation_vector::<GlamBackend>(r);
            let back = rotation_vector::<GlamBackend>(q);
            for k in 0..3 {
                assert!((back[k] - r[k]).abs() < 1e-5, "{r:?} -> {back:?}");
            }
        }
    }
}
