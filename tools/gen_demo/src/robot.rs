//! The retargeting demo's second character, `assets/demo/robot.glb`: a boxy
//! robot built to differ from the demo character in everything retargeting
//! has to bridge, and with no animations of its own (it plays the demo's).
//!
//! - **Names**: Unreal-style (`root`, `pelvis`, `spine_01`, `thigh_l`,
//!   `calf_l`, `ball_l`, …), 23 joints: three spine bones where the demo has
//!   two.
//! - **Proportions** (demo in brackets): thigh 0.55 m (0.42), shin 0.53 m
//!   (0.42), hip socket height 1.17 m (0.92), hips to neck 0.40 m (0.55),
//!   shoulder sockets 0.27 m from the centre (0.19), hip sockets 0.13 m
//!   (0.10), ankle to ball of the foot 0.16 m (0.13), arms hanging 55° below
//!   horizontal (45°); about 1.90 m tall (1.81).
//! - **Rest orientations**: every bone points along its joint's local +X on
//!   the left and in the middle and along local −X on the right (the
//!   Unreal convention, mirrored frames), where the demo uses +Y everywhere;
//!   so even the spine carries 90° rest rotations.
//! - **Root**: `root` (identity, on the ground) is the skeleton's top joint,
//!   under the identity scene root `Robot`, so root motion extracted from its
//!   local translation is in model space.
//! - **Mesh**: rigid plates (each vertex bound 100 % to one joint) in three
//!   materials: orange plating, a dark metal frame and a cyan visor.

use crate::document::{Material, Model};
use crate::math::Vec3;
use crate::mesh::{mirrored, one, ring, Primitive, Ring};
use crate::skeleton::{Design, Skeleton};

/// Index of `root`.
pub const ROOT: usize = 0;
/// Index of `pelvis`.
pub const PELVIS: usize = 1;
/// Index of `spine_01`.
pub const SPINE_01: usize = 2;
/// Index of `spine_02`.
pub const SPINE_02: usize = 3;
/// Index of `spine_03`.
pub const SPINE_03: usize = 4;
/// Index of `neck_01`.
pub const NECK: usize = 5;
/// Index of `head`.
pub const HEAD: usize = 6;
/// Index of `clavicle_l` (the left arm's joints follow; the right arm's are 4 higher).
pub const CLAVICLE_L: usize = 7;
/// Index of `upperarm_l`.
pub const UPPERARM_L: usize = 8;
/// Index of `lowerarm_l`.
pub const LOWERARM_L: usize = 9;
/// Index of `hand_l`.
pub const HAND_L: usize = 10;
/// Index of `thigh_l` (the left leg's joints follow; the right leg's are 4 higher).
pub const THIGH_L: usize = 15;
/// Index of `calf_l`.
pub const CALF_L: usize = 16;
/// Index of `foot_l`.
pub const FOOT_L: usize = 17;
/// Index of `ball_l`.
pub const BALL_L: usize = 18;
/// Offset from a left limb joint to its right counterpart.
const RIGHT: usize = 4;

/// Number of joints.
pub const JOINT_COUNT: usize = 23;

/// Joint names, in skin order (parents before children).
pub const JOINT_NAMES: [&str; JOINT_COUNT] = [
    "root",
    "pelvis",
    "spine_01",
    "spine_02",
    "spine_03",
    "neck_01",
    "head",
    "clavicle_l",
    "upperarm_l",
    "lowerarm_l",
    "hand_l",
    "clavicle_r",
    "upperarm_r",
    "lowerarm_r",
    "hand_r",
    "thigh_l",
    "calf_l",
    "foot_l",
    "ball_l",
    "thigh_r",
    "calf_r",
    "foot_r",
    "ball_r",
];

/// Thigh length in metres.
pub const THIGH_LEN: f64 = 0.55;
/// Shin length in metres.
pub const SHIN_LEN: f64 = 0.53;
/// Upper-arm length in metres.
pub const UPPER_ARM_LEN: f64 = 0.30;
/// Forearm length in metres.
pub const FOREARM_LEN: f64 = 0.28;
/// Height of the ankle joint above the sole, metres.
pub const ANKLE_HEIGHT: f64 = 0.09;

/// World-space rest position of `thigh_l` (the hip socket).
pub fn hip_l() -> Vec3 {
    Vec3::new(0.13, ANKLE_HEIGHT + SHIN_LEN + THIGH_LEN, 0.0)
}

/// World-space rest position of `calf_l` (the knee).
fn knee_l() -> Vec3 {
    hip_l() - Vec3::Y * THIGH_LEN
}

/// World-space rest position of `foot_l` (the ankle).
pub fn ankle_l() -> Vec3 {
    Vec3::new(0.13, ANKLE_HEIGHT, 0.0)
}

/// World-space rest position of `ball_l` (the ball of the foot).
fn ball_l() -> Vec3 {
    Vec3::new(0.13, 0.035, 0.15)
}

/// World-space rest position of `upperarm_l` (the shoulder socket).
pub fn shoulder_l() -> Vec3 {
    Vec3::new(0.27, 1.57, 0.0)
}

/// Rest direction of the left upper arm: about 55° below horizontal.
fn arm_dir_l() -> Vec3 {
    Vec3::new(1.0, -1.4, 0.0).normalize()
}

/// Rest direction of the left forearm and hand (elbow bent ~10° forward).
fn forearm_dir_l() -> Vec3 {
    (arm_dir_l() + Vec3::Z * 0.176).normalize()
}

fn elbow_l() -> Vec3 {
    shoulder_l() + arm_dir_l() * UPPER_ARM_LEN
}

fn wrist_l() -> Vec3 {
    elbow_l() + forearm_dir_l() * FOREARM_LEN
}

fn designs() -> Vec<Design> {
    let centre = |parent: Option<usize>, y: f64| Design {
        parent,
        head: Vec3::new(0.0, y, 0.0),
        dir: Vec3::Y,
        axis: Vec3::X,
    };
    let left = |parent: usize, head: Vec3, dir: Vec3| Design {
        parent: Some(parent),
        head,
        dir,
        axis: Vec3::X,
    };
    let foot = (ball_l() - ankle_l()).normalize();
    let arm = [
        left(SPINE_03, Vec3::new(0.05, 1.57, 0.0), Vec3::X),
        left(CLAVICLE_L, shoulder_l(), arm_dir_l()),
        left(UPPERARM_L, elbow_l(), forearm_dir_l()),
        left(LOWERARM_L, wrist_l(), forearm_dir_l()),
    ];
    let leg = [
        left(PELVIS, hip_l(), -Vec3::Y),
        left(THIGH_L, knee_l(), -Vec3::Y),
        left(CALF_L, ankle_l(), foot),
        left(FOOT_L, ball_l(), Vec3::Z),
    ];
    // The right side mirrors the left, its bones along local -X.
    let right = |d: &Design, first: usize| Design {
        parent: d.parent.map(|p| if p < first { p } else { p + RIGHT }),
        head: d.head.mirror_x(),
        dir: d.dir.mirror_x(),
        axis: -Vec3::X,
    };
    // The root's axis is its direction: an identity rest rotation.
    let mut out = vec![Design {
        parent: None,
        head: Vec3::ZERO,
        dir: Vec3::X,
        axis: Vec3::X,
    }];
    out.push(centre(Some(ROOT), 1.20));
    for (parent, y) in [(PELVIS, 1.27), (SPINE_01, 1.36), (SPINE_02, 1.45)] {
        out.push(centre(Some(parent), y));
    }
    out.push(centre(Some(SPINE_03), 1.60));
    out.push(centre(Some(NECK), 1.68));
    out.extend(arm);
    out.extend(arm.iter().map(|d| right(d, CLAVICLE_L)));
    out.extend(leg);
    out.extend(leg.iter().map(|d| right(d, THIGH_L)));
    assert_eq!(out.len(), JOINT_COUNT);
    out
}

/// The robot's skeleton.
pub fn skeleton() -> Skeleton {
    Skeleton::from_designs(&JOINT_NAMES, &designs())
}

/// The materials: plating, frame, visor.
pub const MATERIALS: [Material; 3] = [
    Material {
        name: "Plating",
        rgb: [0.90, 0.42, 0.08],
        metallic: 0.3,
        roughness: 0.5,
    },
    Material {
        name: "Frame",
        rgb: [0.16, 0.17, 0.19],
        metallic: 0.9,
        roughness: 0.35,
    },
    Material {
        name: "Visor",
        rgb: [0.10, 0.80, 0.90],
        metallic: 0.0,
        roughness: 0.15,
    },
];

/// The robot's document parts.
pub const MODEL: Model<'static> = Model {
    name: "Robot",
    mesh_node: "RobotMesh",
    skin: "RobotSkin",
    mesh_node_translation: None,
    materials: &MATERIALS,
    morph: None,
};

/// Left/right joint pairs, for mirroring the limbs' geometry.
fn left_right() -> Vec<(usize, usize)> {
    (CLAVICLE_L..=HAND_L)
        .chain(THIGH_L..=BALL_L)
        .map(|j| (j, j + RIGHT))
        .collect()
}

/// The two rings of a rigid tube from `a` to `b` bound to `joint` (radii at both ends).
fn rod(a: Vec3, b: Vec3, r: [f64; 2], joint: usize) -> Vec<Ring> {
    vec![
        ring(a, r[0], r[0], one(joint)),
        ring(b, r[1], r[1], one(joint)),
    ]
}

/// A box at `centre` with half extents `half`, bound to `joint`; on the right
/// side too (mirrored) when `joint` is a left joint.
fn plate(p: &mut Primitive, centre: Vec3, half: Vec3, joint: usize, pairs: &[(usize, usize)]) {
    p.cuboid(centre, half, one(joint));
    if let Some(&(_, r)) = pairs.iter().find(|&&(l, _)| l == joint) {
        p.cuboid(centre.mirror_x(), half, one(r));
    }
}

/// Builds the three primitives (plating, frame, visor).
pub fn mesh() -> Vec<Primitive> {
    let [mut plating, mut frame, mut visor] = [0, 1, 2].map(|material| Primitive {
        material,
        ..Primitive::default()
    });
    let pairs = left_right();
    let v = Vec3::new;
    let (p, f) = (&mut plating, &mut frame);
    plate(p, v(0.0, 1.16, 0.0), v(0.17, 0.07, 0.10), PELVIS, &pairs);
    plate(f, v(0.0, 1.29, 0.0), v(0.12, 0.05, 0.08), SPINE_01, &pairs);
    plate(f, v(0.0, 1.37, 0.0), v(0.14, 0.05, 0.09), SPINE_02, &pairs);
    plate(p, v(0.0, 1.49, 0.0), v(0.21, 0.10, 0.13), SPINE_03, &pairs);
    f.tube(
        Vec3::X,
        &rod(v(0.0, 1.57, 0.0), v(0.0, 1.70, 0.0), [0.045; 2], NECK),
    );
    plate(p, v(0.0, 1.79, 0.0), v(0.11, 0.11, 0.12), HEAD, &pairs);
    visor.cuboid(v(0.0, 1.81, 0.12), v(0.085, 0.025, 0.01), one(HEAD));
    // Limbs: plates and tubes on the left, mirrored for the right.
    plate(
        p,
        v(0.27, 1.60, 0.0),
        v(0.07, 0.05, 0.08),
        CLAVICLE_L,
        &pairs,
    );
    plate(f, elbow_l(), v(0.045, 0.045, 0.045), LOWERARM_L, &pairs);
    plate(f, knee_l(), v(0.065, 0.06, 0.065), CALF_L, &pairs);
    plate(
        p,
        v(0.13, 0.045, 0.05),
        v(0.065, 0.045, 0.11),
        FOOT_L,
        &pairs,
    );
    plate(
        p,
        v(0.13, 0.025, 0.20),
        v(0.06, 0.025, 0.05),
        BALL_L,
        &pairs,
    );
    let (arm, fore) = (arm_dir_l(), forearm_dir_l());
    let (s, e, w) = (shoulder_l(), elbow_l(), wrist_l());
    let (hip, knee, ankle) = (hip_l(), knee_l(), ankle_l());
    let up = Vec3::Y;
    let hand = vec![
        ring(w, 0.035, 0.02, one(HAND_L)),
        ring(w + fore * 0.08, 0.05, 0.022, one(HAND_L)),
        ring(w + fore * 0.15, 0.04, 0.018, one(HAND_L)),
    ];
    for (on_frame, rings) in [
        (
            false,
            rod(s + arm * 0.04, e - arm * 0.03, [0.055, 0.05], UPPERARM_L),
        ),
        (
            false,
            rod(e + fore * 0.03, w - fore * 0.02, [0.048, 0.042], LOWERARM_L),
        ),
        (
            false,
            rod(hip + up * 0.03, knee + up * 0.05, [0.08, 0.07], THIGH_L),
        ),
        (
            false,
            rod(knee - up * 0.05, ankle + up * 0.04, [0.065, 0.055], CALF_L),
        ),
        (true, hand),
    ] {
        let prim = if on_frame { &mut frame } else { &mut plating };
        prim.tube(Vec3::Z, &rings);
        prim.tube(Vec3::Z, &mirrored(&rings, &pairs));
    }
    vec![plating, frame, visor]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rest_pose_matches_the_design() {
        let s = skeleton();
        crate::skeleton::tests::assert_matches_design(&s, &designs());
        assert_eq!(s.joints[ROOT].rotation, [0.0, 0.0, 0.0, 1.0]);
        assert_eq!(s.joints[ROOT].translation, [0.0; 3]);
        for j in [
            PELVIS,
            CLAVICLE_L,
            CLAVICLE_L + RIGHT,
            THIGH_L,
            FOOT_L,
            FOOT_L + RIGHT,
        ] {
            assert_ne!(
                s.joints[j].rotation,
                [0.0, 0.0, 0.0, 1.0],
                "{}",
                JOINT_NAMES[j]
            );
        }
    }

    #[test]
    fn mesh_faces_outward_and_stands_on_the_ground() {
        let prims = mesh();
        crate::mesh::tests::assert_outward(&prims);
        let ys = prims
            .iter()
            .flat_map(|p| p.vertices.iter().map(|v| v.position[1]));
        let (lo, hi) = ys.fold((f32::MAX, f32::MIN), |(lo, hi), y| (lo.min(y), hi.max(y)));
        assert!(lo.abs() < 1e-6 && (hi - 1.90).abs() < 1e-5, "{lo}..{hi}");
    }
}
