//! "Walk" and "Run": one parametric gait cycle with root motion.
//!
//! The phase `phi = 2 pi t / duration`; the left leg swings with
//! `sin(phi)`, the right leg half a cycle later, the arms counter-swing.
//! `root` translates linearly along +Z at the gait speed (root motion); every
//! other channel is periodic and closes the loop exactly.

use super::{key_times, sample_rotation, sample_vec3, towards, Clip, Interpolation, Path};
use crate::math::{cos, deg, sin, Vec3};
use crate::skeleton::{self as sk, Skeleton};
use std::f64::consts::{PI, TAU};

/// Gait parameters (angles in degrees, distances in metres).
struct Gait {
    name: &'static str,
    duration: f64,
    intervals: usize,
    speed: f64,
    /// Thigh swing: `bias + amp * sin(phase)`, positive = forward.
    thigh_bias: f64,
    thigh_amp: f64,
    /// Knee flexion: `base + swing * max(0, cos(phase))^2`.
    knee_base: f64,
    knee_swing: f64,
    /// Toe-up of the foot during the swing phase.
    foot_lift: f64,
    /// Toe bend at push-off.
    toe_push: f64,
    /// Arms: lowered from the rest pose, forward swing amplitude, elbow bend.
    arm_down: f64,
    arm_swing: f64,
    elbow_base: f64,
    elbow_amp: f64,
    /// Forward lean of spine and chest.
    lean: f64,
    /// Hips vertical bob (twice per cycle) and side sway.
    bob: f64,
    sway: f64,
    /// Pelvis yaw amplitude (the chest counter-rotates).
    yaw: f64,
}

const WALK: Gait = Gait {
    name: "Walk",
    duration: 1.0,
    intervals: 16,
    speed: 1.4,
    thigh_bias: 0.0,
    thigh_amp: 25.0,
    knee_base: 5.0,
    knee_swing: 45.0,
    foot_lift: 10.0,
    toe_push: 20.0,
    arm_down: 32.0,
    arm_swing: 20.0,
    elbow_base: 12.0,
    elbow_amp: 8.0,
    lean: 2.0,
    bob: 0.025,
    sway: 0.015,
    yaw: 5.0,
};

const RUN: Gait = Gait {
    name: "Run",
    duration: 0.7,
    intervals: 14,
    speed: 3.5,
    thigh_bias: 8.0,
    thigh_amp: 40.0,
    knee_base: 15.0,
    knee_swing: 85.0,
    foot_lift: 15.0,
    toe_push: 25.0,
    arm_down: 28.0,
    arm_swing: 35.0,
    elbow_base: 75.0,
    elbow_amp: 15.0,
    lean: 7.0,
    bob: 0.04,
    sway: 0.01,
    yaw: 8.0,
};

/// The "Walk" clip: 1.0 s cycle, 1.4 m/s root motion, 17 keys.
pub fn walk(s: &Skeleton) -> Clip {
    gait(s, &WALK)
}

/// The "Run" clip: 0.7 s cycle, 3.5 m/s root motion, 15 keys.
pub fn run(s: &Skeleton) -> Clip {
    gait(s, &RUN)
}

fn gait(s: &Skeleton, g: &Gait) -> Clip {
    let times = key_times(g.duration, g.intervals);
    let phase = move |t: f64| TAU * t / g.duration;
    let lin = Interpolation::Linear;
    let mut channels = Vec::new();

    // Root motion: straight line along +Z (not periodic, so no loop copy).
    channels.push(sample_vec3(
        sk::ROOT,
        Path::Translation,
        &times,
        false,
        |t| Vec3::new(0.0, 0.0, g.speed * t),
    ));

    let hips_rest = s.rest_translation(sk::HIPS);
    channels.push(sample_vec3(
        sk::HIPS,
        Path::Translation,
        &times,
        true,
        |t| {
            let p = phase(t);
            hips_rest + Vec3::new(-g.sway * cos(p), g.bob * cos(2.0 * p), 0.0)
        },
    ));
    channels.push(sample_rotation(sk::HIPS, lin, &times, true, |t| {
        s.pose(sk::HIPS, &[(Vec3::Y, -deg(g.yaw) * sin(phase(t)))])
    }));
    channels.push(sample_rotation(sk::SPINE, lin, &times, true, |t| {
        // A little extra forward pitch at each foot contact.
        let contact = deg(1.0) * (1.0 - cos(2.0 * phase(t))) * 0.5;
        s.pose(sk::SPINE, &[(Vec3::X, deg(g.lean) * 0.5 + contact)])
    }));
    channels.push(sample_rotation(sk::CHEST, lin, &times, true, |t| {
        let p = phase(t);
        s.pose(
            sk::CHEST,
            &[
                (Vec3::X, deg(g.lean) * 0.5),
                (Vec3::Y, 2.0 * deg(g.yaw) * sin(p)),
            ],
        )
    }));
    channels.push(sample_rotation(sk::NECK, lin, &times, true, |t| {
        let p = phase(t);
        s.pose(
            sk::NECK,
            &[
                (Vec3::X, -deg(g.lean) * 0.7),
                (Vec3::Y, -deg(g.yaw) * sin(p)),
            ],
        )
    }));

    let legs = [
        (sk::THIGH_L, sk::SHIN_L, sk::FOOT_L, sk::TOE_L, 0.0),
        (sk::THIGH_R, sk::SHIN_R, sk::FOOT_R, sk::TOE_R, PI),
    ];
    for (thigh, shin, foot, toe, offset) in legs {
        let p = move |t: f64| phase(t) + offset;
        // Forward swing of a downward bone = rotation about -X; knee flexion
        // (shin tip moving back) = about +X; toe-up of a forward bone = about -X.
        channels.push(sample_rotation(thigh, lin, &times, true, |t| {
            let a = g.thigh_bias + g.thigh_amp * sin(p(t));
            s.pose(thigh, &[(Vec3::X, -deg(a))])
        }));
        channels.push(sample_rotation(shin, lin, &times, true, |t| {
            let c = cos(p(t)).max(0.0);
            s.pose(shin, &[(Vec3::X, deg(g.knee_base + g.knee_swing * c * c))])
        }));
        channels.push(sample_rotation(foot, lin, &times, true, |t| {
            let c = cos(p(t)).max(0.0);
            s.pose(foot, &[(Vec3::X, -deg(g.foot_lift * c + g.knee_base))])
        }));
        channels.push(sample_rotation(toe, lin, &times, true, |t| {
            let push = (-sin(p(t))).max(0.0);
            s.pose(toe, &[(Vec3::X, -deg(g.toe_push * push * push))])
        }));
    }

    let arms = [
        (sk::UPPER_ARM_L, sk::FOREARM_L, PI),
        (sk::UPPER_ARM_R, sk::FOREARM_R, 0.0),
    ];
    for (upper, fore, offset) in arms {
        // Each arm swings with the opposite leg.
        let p = move |t: f64| phase(t) + offset;
        let down = towards(s, upper, -Vec3::Y);
        let fwd = towards(s, upper, Vec3::Z);
        channels.push(sample_rotation(upper, lin, &times, true, |t| {
            let swing = g.arm_swing * sin(p(t));
            s.pose(upper, &[(down, deg(g.arm_down)), (fwd, deg(swing))])
        }));
        let bend = towards(s, fore, Vec3::Z);
        channels.push(sample_rotation(fore, lin, &times, true, |t| {
            let a = g.elbow_base + g.elbow_amp * sin(p(t)).max(0.0);
            s.pose(fore, &[(bend, deg(a))])
        }));
    }

    Clip {
        name: g.name,
        channels,
    }
}
