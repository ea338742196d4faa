//! "Jump" (1.2 s, one-shot): crouch, take off, fly, land, recover.
//!
//! The hips height is a `CUBICSPLINE` channel whose tangents are real
//! velocities: ease into the crouch, accelerate to 5 m/s at take-off, a
//! ballistic parabola to the 0.5 m apex and back, -4 m/s at touch-down, then
//! an eased landing crouch. The upper arms are `CUBICSPLINE` rotation
//! channels through key poses. The legs are solved analytically each
//! 0.05 s (`LINEAR`) from the same spline so the feet stay planted while the
//! hips are below their rest height, and tuck up while airborne.

use super::{
    cubic_rotation, cubic_vec3, hermite, key_times, sample_rotation, towards, Clip, Interpolation,
    Path,
};
use crate::math::{deg, sin, Vec3};
use crate::skeleton::{self as sk, Skeleton, SHIN_LEN, THIGH_LEN};
use std::f64::consts::PI;

const DURATION: f64 = 1.2;
/// Spline key times: start, crouched, take-off, apex, touch-down, landed, end.
const KEY_TIMES: [f64; 7] = [0.0, 0.35, 0.45, 0.65, 0.9, 1.0, DURATION];
/// Hips height offset from rest at each key (metres).
const HEIGHT: [f64; 7] = [0.0, -0.25, 0.0, 0.5, 0.0, -0.2, 0.0];
/// Vertical velocity at each key (m/s); CUBICSPLINE tangents.
const VELOCITY: [f64; 7] = [0.0, 0.0, 5.0, 0.0, -4.0, 0.0, 0.0];
const TAKE_OFF: f64 = 0.45;
const TOUCH_DOWN: f64 = 0.9;
/// Maximum extra knee bend while airborne (degrees).
const TUCK: f64 = 35.0;
/// Upper-arm key poses: (lowered from rest, forward swing), degrees.
const ARM_KEYS: [(f64, f64); 7] = [
    (32.0, 0.0),
    (38.0, -45.0),
    (10.0, 70.0),
    (-25.0, 30.0),
    (5.0, 20.0),
    (25.0, 10.0),
    (32.0, 0.0),
];

fn height(t: f64) -> f64 {
    hermite(&KEY_TIMES, &HEIGHT, &VELOCITY, t)
}

/// How deep the crouch is at `t` (0 standing, 1 at the take-off crouch).
fn crouch(t: f64) -> f64 {
    (-height(t) / 0.25).max(0.0)
}

/// Airborne tuck factor in `[0, 1]`.
fn tuck(t: f64) -> f64 {
    if t <= TAKE_OFF || t >= TOUCH_DOWN {
        0.0
    } else {
        sin(PI * (t - TAKE_OFF) / (TOUCH_DOWN - TAKE_OFF))
    }
}

/// The "Jump" clip.
pub fn jump(s: &Skeleton) -> Clip {
    let times = key_times(DURATION, 24);
    let lin = Interpolation::Linear;
    let mut channels = Vec::new();

    let rest = s.rest_translation(sk::HIPS);
    let values: Vec<Vec3> = HEIGHT
        .iter()
        .map(|&h| rest + Vec3::new(0.0, h, 0.0))
        .collect();
    let tangents: Vec<Vec3> = VELOCITY.iter().map(|&v| Vec3::new(0.0, v, 0.0)).collect();
    channels.push(cubic_vec3(
        sk::HIPS,
        Path::Translation,
        &KEY_TIMES,
        &values,
        &tangents,
    ));

    channels.push(sample_rotation(sk::SPINE, lin, &times, false, |t| {
        s.pose(
            sk::SPINE,
            &[(Vec3::X, deg(22.0 * crouch(t) - 6.0 * tuck(t)))],
        )
    }));
    channels.push(sample_rotation(sk::CHEST, lin, &times, false, |t| {
        s.pose(
            sk::CHEST,
            &[(Vec3::X, deg(10.0 * crouch(t) - 4.0 * tuck(t)))],
        )
    }));
    channels.push(sample_rotation(sk::NECK, lin, &times, false, |t| {
        s.pose(sk::NECK, &[(Vec3::X, -deg(18.0 * crouch(t)))])
    }));

    let legs = [
        (sk::THIGH_L, sk::SHIN_L, sk::FOOT_L),
        (sk::THIGH_R, sk::SHIN_R, sk::FOOT_R),
    ];
    let reach = THIGH_LEN + SHIN_LEN;
    for (thigh, shin, foot) in legs {
        // Planted: thigh forward by a, shin back by 2a, foot forward by a
        // (net pitch 0), with cos(a) = hip-to-ankle height / leg length.
        let cos_a = move |t: f64| ((reach + height(t).min(0.0)) / reach).min(1.0);
        let air = |t: f64| deg(TUCK) * tuck(t);
        channels.push(sample_rotation(thigh, lin, &times, false, |t| {
            if tuck(t) > 0.0 {
                s.pose(thigh, &[(Vec3::X, -0.5 * air(t))])
            } else {
                s.pose_cos(thigh, -Vec3::X, cos_a(t))
            }
        }));
        channels.push(sample_rotation(shin, lin, &times, false, |t| {
            if tuck(t) > 0.0 {
                s.pose(shin, &[(Vec3::X, air(t))])
            } else {
                let c = cos_a(t);
                s.pose_cos(shin, Vec3::X, 2.0 * c * c - 1.0)
            }
        }));
        channels.push(sample_rotation(foot, lin, &times, false, |t| {
            if tuck(t) > 0.0 {
                // Point the toes a little while airborne.
                s.pose(foot, &[(Vec3::X, -0.5 * air(t) + deg(25.0) * tuck(t))])
            } else {
                s.pose_cos(foot, -Vec3::X, cos_a(t))
            }
        }));
    }

    for (upper, fore) in [
        (sk::UPPER_ARM_L, sk::FOREARM_L),
        (sk::UPPER_ARM_R, sk::FOREARM_R),
    ] {
        let down = towards(s, upper, -Vec3::Y);
        let fwd = towards(s, upper, Vec3::Z);
        let quats: Vec<_> = ARM_KEYS
            .iter()
            .map(|&(d, f)| s.pose(upper, &[(down, deg(d)), (fwd, deg(f))]))
            .collect();
        channels.push(cubic_rotation(upper, &KEY_TIMES, &quats));
        let bend = towards(s, fore, Vec3::Z);
        channels.push(sample_rotation(fore, lin, &times, false, |t| {
            s.pose(
                fore,
                &[(bend, deg(12.0 + 25.0 * crouch(t) + 15.0 * tuck(t)))],
            )
        }));
    }

    Clip {
        name: "Jump",
        channels,
    }
}
