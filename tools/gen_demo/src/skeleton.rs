//! The demo character's 22-joint skeleton and its rest pose.
//!
//! The rig follows the common "bone points along its local +Y" convention
//! (as exported by Blender): every joint's rest rotation turns local +Y onto
//! the direction of its bone, so arms, legs and feet carry non-identity rest
//! rotations and any animation math that ignores the rest pose shows up
//! immediately. The spine chain points straight up and keeps identity
//! rotations.
//!
//! The skeleton is designed in world space (joint head positions and bone
//! directions); local translations/rotations are derived from that and
//! rounded to `f32`, and the rest world matrices (and therefore the inverse
//! bind matrices) are recomputed from those *stored* `f32` values so they are
//! exactly consistent with what an importer sees.

use crate::math::{Mat4, Quat, Vec3};

/// Index of `root` (on the ground, carries root motion).
pub const ROOT: usize = 0;
/// Index of `hips`.
pub const HIPS: usize = 1;
/// Index of `spine`.
pub const SPINE: usize = 2;
/// Index of `chest`.
pub const CHEST: usize = 3;
/// Index of `neck`.
pub const NECK: usize = 4;
/// Index of `head`.
pub const HEAD: usize = 5;
/// Index of `shoulder.L`.
pub const SHOULDER_L: usize = 6;
/// Index of `upper_arm.L`.
pub const UPPER_ARM_L: usize = 7;
/// Index of `forearm.L`.
pub const FOREARM_L: usize = 8;
/// Index of `hand.L`.
pub const HAND_L: usize = 9;
/// Index of `shoulder.R`.
pub const SHOULDER_R: usize = 10;
/// Index of `upper_arm.R`.
pub const UPPER_ARM_R: usize = 11;
/// Index of `forearm.R`.
pub const FOREARM_R: usize = 12;
/// Index of `hand.R`.
pub const HAND_R: usize = 13;
/// Index of `thigh.L`.
pub const THIGH_L: usize = 14;
/// Index of `shin.L`.
pub const SHIN_L: usize = 15;
/// Index of `foot.L`.
pub const FOOT_L: usize = 16;
/// Index of `toe.L`.
pub const TOE_L: usize = 17;
/// Index of `thigh.R`.
pub const THIGH_R: usize = 18;
/// Index of `shin.R`.
pub const SHIN_R: usize = 19;
/// Index of `foot.R`.
pub const FOOT_R: usize = 20;
/// Index of `toe.R`.
pub const TOE_R: usize = 21;

/// Number of joints.
pub const JOINT_COUNT: usize = 22;

/// Joint names, in skin order (parents before children).
pub const JOINT_NAMES: [&str; JOINT_COUNT] = [
    "root",
    "hips",
    "spine",
    "chest",
    "neck",
    "head",
    "shoulder.L",
    "upper_arm.L",
    "forearm.L",
    "hand.L",
    "shoulder.R",
    "upper_arm.R",
    "forearm.R",
    "hand.R",
    "thigh.L",
    "shin.L",
    "foot.L",
    "toe.L",
    "thigh.R",
    "shin.R",
    "foot.R",
    "toe.R",
];

/// Upper-arm length in metres.
pub const UPPER_ARM_LEN: f64 = 0.28;
/// Forearm length in metres.
pub const FOREARM_LEN: f64 = 0.26;
/// Thigh length in metres.
pub const THIGH_LEN: f64 = 0.42;
/// Shin length in metres.
pub const SHIN_LEN: f64 = 0.42;

/// Rest-pose direction of the left arm: 45 degrees below horizontal.
pub fn arm_dir_l() -> Vec3 {
    Vec3::new(1.0, -1.0, 0.0).normalize()
}

/// Rest-pose direction of the left forearm and hand: the elbow is bent
/// about 10 degrees forward, so the forearms carry rest rotations too.
pub fn forearm_dir_l() -> Vec3 {
    (arm_dir_l() + Vec3::Z * 0.176).normalize()
}

/// World-space rest position of `forearm.L`'s head (the elbow).
pub fn forearm_head_l() -> Vec3 {
    upper_arm_head_l() + arm_dir_l() * UPPER_ARM_LEN
}

/// World-space rest position of `hand.L`'s head (the wrist).
pub fn hand_head_l() -> Vec3 {
    forearm_head_l() + forearm_dir_l() * FOREARM_LEN
}

/// Rest-pose direction of the left foot bone (ankle to ball of the foot).
pub fn foot_dir_l() -> Vec3 {
    (toe_head_l() - foot_head_l()).normalize()
}

/// World-space rest position of `upper_arm.L`'s head (the shoulder socket).
pub fn upper_arm_head_l() -> Vec3 {
    Vec3::new(0.19, 1.45, 0.0)
}

/// World-space rest position of `thigh.L`'s head (the hip socket).
pub fn thigh_head_l() -> Vec3 {
    Vec3::new(0.10, 0.92, 0.0)
}

/// World-space rest position of `foot.L`'s head (the ankle).
pub fn foot_head_l() -> Vec3 {
    Vec3::new(0.10, 0.92 - THIGH_LEN - SHIN_LEN, 0.0)
}

/// World-space rest position of `toe.L`'s head (the ball of the foot).
pub fn toe_head_l() -> Vec3 {
    Vec3::new(0.10, 0.03, 0.12)
}

/// World-space design of one joint: parent, head position, bone direction
/// and the local axis that points along the bone.
#[derive(Clone, Copy, Debug)]
pub struct Design {
    /// Parent joint index (`None` for the root).
    pub parent: Option<usize>,
    /// World-space rest position of the joint (the bone's head).
    pub head: Vec3,
    /// World-space rest direction of the bone.
    pub dir: Vec3,
    /// The joint's local axis that the rest rotation turns onto `dir`.
    pub axis: Vec3,
}

/// The demo's designs: every bone along its local +Y.
fn designs() -> Vec<Design> {
    let d = |parent: Option<usize>, head: Vec3, dir: Vec3| Design {
        parent,
        head,
        dir,
        axis: Vec3::Y,
    };
    let up = Vec3::Y;
    let down = -Vec3::Y;
    let arm = arm_dir_l();
    let fore = forearm_dir_l();
    let ua = upper_arm_head_l();
    let fa = forearm_head_l();
    let hand = hand_head_l();
    let thigh = thigh_head_l();
    let shin = thigh + down * THIGH_LEN;
    let foot = foot_head_l();
    let toe = toe_head_l();
    let shoulder = Vec3::new(0.04, 1.45, 0.0);
    let m = Vec3::mirror_x;
    vec![
        d(None, Vec3::ZERO, up),
        d(Some(ROOT), Vec3::new(0.0, 0.95, 0.0), up),
        d(Some(HIPS), Vec3::new(0.0, 1.05, 0.0), up),
        d(Some(SPINE), Vec3::new(0.0, 1.25, 0.0), up),
        d(Some(CHEST), Vec3::new(0.0, 1.50, 0.0), up),
        d(Some(NECK), Vec3::new(0.0, 1.60, 0.0), up),
        d(Some(CHEST), shoulder, Vec3::X),
        d(Some(SHOULDER_L), ua, arm),
        d(Some(UPPER_ARM_L), fa, fore),
        d(Some(FOREARM_L), hand, fore),
        d(Some(CHEST), m(shoulder), -Vec3::X),
        d(Some(SHOULDER_R), m(ua), m(arm)),
        d(Some(UPPER_ARM_R), m(fa), m(fore)),
        d(Some(FOREARM_R), m(hand), m(fore)),
        d(Some(HIPS), thigh, down),
        d(Some(THIGH_L), shin, down),
        d(Some(SHIN_L), foot, foot_dir_l()),
        d(Some(FOOT_L), toe, Vec3::Z),
        d(Some(HIPS), m(thigh), down),
        d(Some(THIGH_R), m(shin), down),
        d(Some(SHIN_R), m(foot), m(foot_dir_l())),
        d(Some(FOOT_R), m(toe), Vec3::Z),
    ]
}

/// One joint as stored in the file.
#[derive(Clone, Debug)]
pub struct Joint {
    /// Node name.
    pub name: &'static str,
    /// Parent joint index (`None` for `root`).
    pub parent: Option<usize>,
    /// Rest local translation.
    pub translation: [f32; 3],
    /// Rest local rotation (unit quaternion, `x, y, z, w`).
    pub rotation: [f32; 4],
}

/// The skeleton with derived rest-pose data.
#[derive(Clone, Debug)]
pub struct Skeleton {
    /// Joints in skin order.
    pub joints: Vec<Joint>,
    /// Rest world matrix of each joint, from the stored `f32` local transforms.
    pub rest_world: Vec<Mat4>,
    /// Rest world rotation of each joint, from the stored `f32` rotations.
    pub rest_world_rot: Vec<Quat>,
}

impl Skeleton {
    /// Builds the demo skeleton.
    pub fn new() -> Self {
        Skeleton::from_designs(&JOINT_NAMES, &designs())
    }

    /// Builds a skeleton from world-space joint designs (parents before
    /// children): each joint's rest world rotation is the shortest arc from
    /// its `axis` to its bone `dir`.
    pub fn from_designs(names: &[&'static str], designs: &[Design]) -> Self {
        assert_eq!(names.len(), designs.len());
        let world_rot: Vec<Quat> = designs
            .iter()
            .map(|d| Quat::from_rotation_arc(d.axis, d.dir))
            .collect();
        let mut joints = Vec::with_capacity(designs.len());
        for (i, d) in designs.iter().enumerate() {
            let (t, r) = match d.parent {
                None => (d.head, world_rot[i]),
                Some(p) => {
                    let inv = world_rot[p].conjugate();
                    (inv.rotate(d.head - designs[p].head), inv * world_rot[i])
                }
            };
            joints.push(Joint {
                name: names[i],
                parent: d.parent,
                translation: t.to_f32(),
                rotation: r.to_f32(),
            });
        }
        let mut rest_world: Vec<Mat4> = Vec::with_capacity(joints.len());
        let mut rest_world_rot: Vec<Quat> = Vec::with_capacity(joints.len());
        for j in &joints {
            let q = Quat::from_f32(j.rotation);
            let local = Mat4::from_translation_rotation(Vec3::from_f32(j.translation), q);
            let (world, rot) = match j.parent {
                None => (local, q),
                Some(p) => (rest_world[p].mul(&local), rest_world_rot[p] * q),
            };
            rest_world.push(world);
            rest_world_rot.push(rot.normalize());
        }
        Skeleton {
            joints,
            rest_world,
            rest_world_rot,
        }
    }

    /// Inverse bind matrices: exact inverses of the rest world matrices.
    pub fn inverse_bind_matrices(&self) -> Vec<[f32; 16]> {
        self.rest_world
            .iter()
            .map(|m| m.inverse().to_f32())
            .collect()
    }

    /// Rest local translation of joint `j`.
    pub fn rest_translation(&self, j: usize) -> Vec3 {
        Vec3::from_f32(self.joints[j].translation)
    }

    /// Rest local rotation of joint `j`.
    pub fn rest_rotation(&self, j: usize) -> Quat {
        Quat::from_f32(self.joints[j].rotation)
    }

    /// Local rotation of joint `j`: its rest rotation followed by rotations
    /// about axes given in *rest world space* (applied left to right), so a
    /// pose can be written as e.g. "swing the thigh 25 degrees about world X"
    /// regardless of the bone's own rest orientation.
    pub fn pose(&self, j: usize, rotations: &[(Vec3, f64)]) -> Quat {
        let to_local = self.rest_world_rot[j].conjugate();
        let mut q = self.rest_rotation(j);
        for &(axis, angle) in rotations {
            q = q * Quat::from_axis_angle(to_local.rotate(axis).normalize(), angle);
        }
        q.normalize()
    }

    /// Like [`Skeleton::pose`] for a single rotation given by its cosine
    /// (angle in `[0, pi]`, sign carried by `axis`).
    pub fn pose_cos(&self, j: usize, axis: Vec3, cos_angle: f64) -> Quat {
        let local_axis = self.rest_world_rot[j].conjugate().rotate(axis).normalize();
        (self.rest_rotation(j) * Quat::from_axis_cos(local_axis, cos_angle)).normalize()
    }
}

impl Default for Skeleton {
    fn default() -> Self {
        Skeleton::new()
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Every joint sits at its designed head with its axis along its bone.
    pub(crate) fn assert_matches_design(s: &Skeleton, designs: &[Design]) {
        for (j, d) in designs.iter().enumerate() {
            let name = s.joints[j].name;
            let p = s.rest_world[j].translation();
            assert!((p - d.head).length() < 1e-6, "{name}");
            let along = s.rest_world_rot[j].rotate(d.axis);
            assert!((along - d.dir).length() < 1e-6, "{name}");
        }
    }

    #[test]
    fn rest_world_matches_design() {
        assert_matches_design(&Skeleton::new(), &designs());
    }
}
