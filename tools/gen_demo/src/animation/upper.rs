//! "Idle" (breathing, 2 s loop) and "Wave" (upper-body layer, 2 s loop).
//!
//! Idle is the only clip with a scale channel (uniform chest "breathing"
//! scale, 1.0 -> 1.02 -> 1.0). Wave animates `chest` and the joints above
//! it only, so it can be used as an upper-body layer over locomotion; its
//! `hand.R` rotation uses `STEP` interpolation, flipping every 0.25 s.

use super::{key_times, sample_rotation, sample_vec3, towards, Channel, Clip, Interpolation, Path};
use crate::math::{cos, deg, sin, Vec3};
use crate::skeleton::{self as sk, Skeleton};
use std::f64::consts::TAU;

/// Arms are lowered this much (degrees) from the 45-degree rest pose in Idle.
const IDLE_ARM_DOWN: f64 = 32.0;

/// The "Idle" clip: 2.0 s, 17 linear keys per channel.
pub fn idle(s: &Skeleton) -> Clip {
    let duration = 2.0;
    let times = key_times(duration, 16);
    let phase = |t: f64| TAU * t / duration;
    // Breath: 0 (exhaled) -> 1 (inhaled) -> 0.
    let breath = move |t: f64| 0.5 * (1.0 - cos(phase(t)));
    let lin = Interpolation::Linear;
    let mut channels = Vec::new();

    let hips_rest = s.rest_translation(sk::HIPS);
    channels.push(sample_vec3(
        sk::HIPS,
        Path::Translation,
        &times,
        true,
        |t| hips_rest + Vec3::new(0.0, -0.006 * breath(t), 0.0),
    ));
    channels.push(sample_rotation(sk::SPINE, lin, &times, true, |t| {
        s.pose(sk::SPINE, &[(Vec3::X, -deg(0.8) * breath(t))])
    }));
    channels.push(sample_rotation(sk::CHEST, lin, &times, true, |t| {
        s.pose(sk::CHEST, &[(Vec3::X, -deg(1.5) * breath(t))])
    }));
    channels.push(sample_vec3(sk::CHEST, Path::Scale, &times, true, |t| {
        let k = 1.0 + 0.02 * breath(t);
        Vec3::new(k, k, k)
    }));
    channels.push(sample_rotation(sk::NECK, lin, &times, true, |t| {
        s.pose(sk::NECK, &[(Vec3::X, deg(2.0) * breath(t))])
    }));
    channels.push(sample_rotation(sk::HEAD, lin, &times, true, |t| {
        s.pose(sk::HEAD, &[(Vec3::Y, deg(3.0) * sin(phase(t)))])
    }));

    let sides = [
        (sk::SHOULDER_L, sk::UPPER_ARM_L, sk::FOREARM_L, 1.0),
        (sk::SHOULDER_R, sk::UPPER_ARM_R, sk::FOREARM_R, -1.0),
    ];
    for (shoulder, upper, fore, sign) in sides {
        let lift = towards(s, shoulder, Vec3::Y);
        channels.push(sample_rotation(shoulder, lin, &times, true, |t| {
            s.pose(shoulder, &[(lift, deg(2.0) * breath(t))])
        }));
        let down = towards(s, upper, -Vec3::Y);
        let fwd = towards(s, upper, Vec3::Z);
        channels.push(sample_rotation(upper, lin, &times, true, |t| {
            let sway = 2.5 * sin(phase(t)) * sign;
            s.pose(
                upper,
                &[
                    (down, deg(IDLE_ARM_DOWN - 2.0 * breath(t))),
                    (fwd, deg(sway)),
                ],
            )
        }));
        let bend = towards(s, fore, Vec3::Z);
        channels.push(sample_rotation(fore, lin, &times, true, |t| {
            s.pose(fore, &[(bend, deg(10.0 + 3.0 * breath(t)))])
        }));
    }

    Clip {
        name: "Idle",
        channels,
    }
}

/// The "Wave" clip: 2.0 s; right arm raised, forearm waving four times.
pub fn wave(s: &Skeleton) -> Clip {
    let duration = 2.0;
    let times = key_times(duration, 32);
    let phase = |t: f64| TAU * t / duration;
    let lin = Interpolation::Linear;
    let mut channels = Vec::new();

    // Lean the chest slightly away from the raised arm (towards +X).
    let lean = towards(s, sk::CHEST, Vec3::X);
    channels.push(sample_rotation(sk::CHEST, lin, &times, true, |t| {
        s.pose(sk::CHEST, &[(lean, deg(2.0 + 1.0 * sin(phase(t))))])
    }));
    // Head tilts towards the waving hand and nods gently.
    let tilt = towards(s, sk::HEAD, -Vec3::X);
    channels.push(sample_rotation(sk::HEAD, lin, &times, true, |t| {
        let p = phase(t);
        s.pose(
            sk::HEAD,
            &[
                (tilt, deg(6.0 + 3.0 * sin(p))),
                (Vec3::X, deg(2.0) * sin(2.0 * p)),
            ],
        )
    }));
    let shrug = towards(s, sk::SHOULDER_R, Vec3::Y);
    channels.push(sample_rotation(sk::SHOULDER_R, lin, &times, true, |t| {
        s.pose(sk::SHOULDER_R, &[(shrug, deg(12.0 + 1.0 * sin(phase(t))))])
    }));
    let raise = towards(s, sk::UPPER_ARM_R, Vec3::Y);
    let fwd = towards(s, sk::UPPER_ARM_R, Vec3::Z);
    channels.push(sample_rotation(sk::UPPER_ARM_R, lin, &times, true, |t| {
        let a = 100.0 + 3.0 * sin(phase(t));
        s.pose(sk::UPPER_ARM_R, &[(raise, deg(a)), (fwd, deg(15.0))])
    }));
    // Forearm sweeps side to side in the frontal plane, 4 times per loop.
    let sweep = towards(s, sk::FOREARM_R, Vec3::Y);
    channels.push(sample_rotation(sk::FOREARM_R, lin, &times, true, |t| {
        let a = 20.0 + 25.0 * sin(4.0 * phase(t));
        s.pose(sk::FOREARM_R, &[(sweep, deg(a))])
    }));
    channels.push(hand_flap(s));

    Clip {
        name: "Wave",
        channels,
    }
}

/// `hand.R`: STEP keys every 0.25 s alternating +/-15 degrees of flap
/// (9 keys; the first and last are equal).
fn hand_flap(s: &Skeleton) -> Channel {
    let times = key_times(2.0, 8);
    let flap = towards(s, sk::HAND_R, Vec3::Y);
    sample_rotation(sk::HAND_R, Interpolation::Step, &times, true, |t| {
        let i = (t / 0.25).round() as i64;
        let a = if i % 2 == 0 { 15.0 } else { -15.0 };
        s.pose(sk::HAND_R, &[(flap, deg(a))])
    })
}
