//! The trajectory model of motion matching: where the player wants the
//! character to go, as a simulated root on the ground that follows the
//! input through critically damped springs (Holden, "Spring-It-On: The
//! Game Developer's Spring-Roll-Call", 2021), so the future it predicts is
//! smooth and reachable; and the correction that keeps the simulated root
//! and the animated character together.
//!
//! Conventions (stated once for the motion-matching runtime): Y up; the
//! ground is the XZ plane; a position on it is `[x, z]` in metres; a facing
//! is a yaw in radians about `+Y`, yaw 0 facing `+Z` (the direction
//! `[sin yaw, cos yaw]`); a point "in the character's root frame" has `+Z`
//! forward and `+X` to the character's left-hand side as seen from above
//! looking down `+Z` (the model's own axes).

use serde::{Deserialize, Serialize};

/// A point of a trajectory: a position on the ground and a facing direction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryPoint {
    /// `[x, z]`, metres.
    pub position_xz: [f32; 2],
    /// Unit `[x, z]` facing direction.
    pub direction_xz: [f32; 2],
}

/// How the simulated root follows the input and meets the animated root.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrajectorySettings {
    /// Seconds for the velocity to close half of its gap to the desired
    /// velocity (larger: heavier, slower to start and stop).
    pub velocity_halflife_seconds: f32,
    /// Seconds for the facing to close half of its gap to the desired facing.
    pub facing_halflife_seconds: f32,
    /// Seconds for the simulated and the animated root to close half of
    /// the gap between them ([`Trajectory::correct`]).
    pub correction_halflife_seconds: f32,
    /// Who gives way when they disagree: 0 = the animation follows the
    /// simulation (gameplay position is exact, feet may slide), 1 = the
    /// simulation follows the animation (no sliding, the path drifts),
    /// between: they meet in between.
    pub simulation_follows_animation: f32,
    /// The largest distance (metres) the two roots may drift apart: past
    /// it the animated root is moved onto the circle at once.
    pub max_gap_m: f32,
}

impl Default for TrajectorySettings {
    fn default() -> Self {
        Self {
            velocity_halflife_seconds: 0.27,
            facing_halflife_seconds: 0.27,
            correction_halflife_seconds: 0.2,
            simulation_follows_animation: 0.5,
            max_gap_m: 0.5,
        }
    }
}

impl TrajectorySettings {
    /// Whether every value is in range (halflives > 0 and finite, the
    /// follow fraction in `[0, 1]`, the gap > 0).
    pub fn is_valid(&self) -> bool {
        let halflife = |h: f32| h.is_finite() && h > 0.0;
        halflife(self.velocity_halflife_seconds)
            && halflife(self.facing_halflife_seconds)
            && halflife(self.correction_halflife_seconds)
            && (0.0..=1.0).contains(&self.simulation_follows_animation)
            && self.max_gap_m.is_finite()
            && self.max_gap_m > 0.0
    }
}

/// The damping of a critically damped spring whose gap halves every `halflife` seconds, halved.
fn half_damping(halflife: f32) -> f32 {
    (2.0 * core::f32::consts::LN_2) / halflife.max(1e-5)
}

/// `a - b` wrapped into `[-π, π]`.
pub(crate) fn wrap_angle(a: f32) -> f32 {
    use core::f32::consts::{PI, TAU};
    let r = (a + PI).rem_euclid(TAU) - PI;
    if r.is_finite() {
        r
    } else {
        0.0
    }
}

/// The unit direction of a yaw.
pub fn direction_of_yaw(yaw_radians: f32) -> [f32; 2] {
    [yaw_radians.sin(), yaw_radians.cos()]
}

/// The yaw of a direction (`[0, 1]` when it has no length).
pub fn yaw_of_direction(direction_xz: [f32; 2]) -> f32 {
    if direction_xz[0] == 0.0 && direction_xz[1] == 0.0 {
        0.0
    } else {
        direction_xz[0].atan2(direction_xz[1])
    }
}

/// `world` (a point on the ground) in the root frame at `origin` facing `yaw`.
pub fn to_root_frame(world_xz: [f32; 2], origin_xz: [f32; 2], yaw_radians: f32) -> [f32; 2] {
    let (s, c) = yaw_radians.sin_cos();
    let (x, z) = (world_xz[0] - origin_xz[0], world_xz[1] - origin_xz[1]);
    [x * c - z * s, x * s + z * c]
}

/// The simulated root: position, velocity and acceleration on the ground,
/// facing and its angular velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// `[x, z]`, metres.
    pub position_xz: [f32; 2],
    /// Metres per second.
    pub velocity_xz: [f32; 2],
    /// Metres per second².
    pub acceleration_xz: [f32; 2],
    /// Radians about `+Y`.
    pub yaw_radians: f32,
    /// Radians per second.
    pub yaw_velocity: f32,
}

impl Trajectory {
    /// A root standing at `position_xz` facing `yaw_radians`.
    pub fn at(position_xz: [f32; 2], yaw_radians: f32) -> Self {
        Self { position_xz, yaw_radians, ..Self::default() }
    }

    /// The state `dt` seconds from now when the desired velocity and facing
    /// stay as given (the spring's closed form: exact for any `dt`).
    pub fn advanced(&self, desired_velocity_xz: [f32; 2], desired_yaw_radians: f32, dt: f32, settings: &TrajectorySettings) -> Self {
        let mut out = *self;
        let y = half_damping(settings.velocity_halflife_seconds);
        let eydt = (-y * dt).exp();
        for k in 0..2 {
            let (x, v, a, goal) = (self.position_xz[k], self.velocity_xz[k], self.acceleration_xz[k], desired_velocity_xz[k]);
            let j0 = v - goal;
            let j1 = a + j0 * y;
            out.position_xz[k] = eydt * ((-j1) / (y * y) + (-j0 - j1 * dt) / y) + j1 / (y * y) + j0 / y + goal * dt + x;
            out.velocity_xz[k] = eydt * (j0 + j1 * dt) + goal;
            out.acceleration_xz[k] = eydt * (a - j1 * y * dt);
        }
        let y = half_damping(settings.facing_halflife_seconds);
        let eydt = (-y * dt).exp();
        let j0 = wrap_angle(self.yaw_radians - desired_yaw_radians);
        let j1 = self.yaw_velocity + j0 * y;
        out.yaw_radians = wrap_angle(desired_yaw_radians + eydt * (j0 + j1 * dt));
        out.yaw_velocity = eydt * (self.yaw_velocity - j1 * y * dt);
        if out.position_xz.iter().chain(&out.velocity_xz).chain(&out.acceleration_xz).chain([&out.yaw_radians, &out.yaw_velocity]).all(|v| v.is_finite()) {
            out
        } else {
            *self
        }
    }

    /// Moves the simulation `dt` seconds towards the desired velocity and facing.
    pub fn update(&mut self, desired_velocity_xz: [f32; 2], desired_yaw_radians: f32, dt: f32, settings: &TrajectorySettings) {
        *self = self.advanced(desired_velocity_xz, desired_yaw_radians, dt, settings);
    }

    /// The predicted future, in the root frame at `origin_xz` facing
    /// `origin_yaw` (usually this simulation's own position and facing): one
    /// point per entry of `seconds_ahead`, written to `out` (the shorter
    /// of the two lengths).
    pub fn predict(
        &self,
        desired_velocity_xz: [f32; 2],
        desired_yaw_radians: f32,
        seconds_ahead: impl Iterator<Item = f32>,
        settings: &TrajectorySettings,
        out: &mut [TrajectoryPoint],
    ) {
        let (origin, yaw) = (self.position_xz, self.yaw_radians);
        for (point, t) in out.iter_mut().zip(seconds_ahead) {
            let future = self.advanced(desired_velocity_xz, desired_yaw_radians, t, settings);
            *point = TrajectoryPoint { position_xz: to_root_frame(future.position_xz, origin, yaw), direction_xz: direction_of_yaw(future.yaw_radians - yaw) };
        }
    }

    /// Brings the simulation and the animated character root (`animated_xz`,
    /// `animated_yaw`, moved by root motion this frame) together over `dt`
    /// seconds, as [`TrajectorySettings::simulation_follows_animation`] shares
    /// the way; returns the corrected animated root (position, yaw).
    pub fn correct(&mut self, animated_xz: [f32; 2], animated_yaw: f32, dt: f32, settings: &TrajectorySettings) -> ([f32; 2], f32) {
        let k = 1.0 - (-core::f32::consts::LN_2 * dt.max(0.0) / settings.correction_halflife_seconds.max(1e-5)).exp();
        let share = settings.simulation_follows_animation.clamp(0.0, 1.0);
        let gap = [animated_xz[0] - self.position_xz[0], animated_xz[1] - self.position_xz[1]];
        let gap_yaw = wrap_angle(animated_yaw - self.yaw_radians);
        for i in 0..2 {
            self.position_xz[i] += k * share * gap[i];
        }
        self.yaw_radians = wrap_angle(self.yaw_radians + k * share * gap_yaw);
        let mut animated = [animated_xz[0] - k * (1.0 - share) * gap[0], animated_xz[1] - k * (1.0 - share) * gap[1]];
        let yaw = wrap_angle(animated_yaw - k * (1.0 - share) * gap_yaw);
        // Never farther apart than the largest gap.
        let d = [animated[0] - self.position_xz[0], animated[1] - self.position_xz[1]];
        let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
        if len > settings.max_gap_m && len.is_finite() {
            let s = settings.max_gap_m / len;
            animated = [self.position_xz[0] + d[0] * s, self.position_xz[1] + d[1] * s];
        }
        (animated, yaw)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spring_reaches_the_desired_velocity_smoothly_and_its_prediction_is_its_future() {
        let settings = TrajectorySettings::default();
        let mut t = Trajectory::default();
        let dt = 1.0 / 60.0;
        let mut last_speed = 0.0;
        for _ in 0..120 {
            t.update([0.0, 2.0], 0.0, dt, &settings);
            // Monotone approach, no overshoot: critically damped.
            assert!(t.velocity_xz[1] >= last_speed - 1e-5 && t.velocity_xz[1] <= 2.0 + 1e-4, "{}", t.velocity_xz[1]);
            last_speed = t.velocity_xz[1];
        }
        assert!((t.velocity_xz[1] - 2.0).abs() < 0.02, "{}", t.velocity_xz[1]);
        // Stepping 60 frames equals the closed form 1 s ahead.
        let mut stepped = Trajectory::default();
        for _ in 0..60 {
            stepped.update([1.0, 0.0], 1.0, dt, &settings);
        }
        let jumped = Trajectory::default().advanced([1.0, 0.0], 1.0, 1.0, &settings);
        assert!((stepped.position_xz[0] - jumped.position_xz[0]).abs() < 1e-4);
        assert!((stepped.yaw_radians - jumped.yaw_radians).abs() < 1e-4);
        // The prediction, in the simulation's frame: turning right from +Z.
        let mut out = [TrajectoryPoint::default(); 3];
        let now = Trajectory::at([5.0, 5.0], 0.0);
        now.predict([1.0, 0.0], core::f32::consts::FRAC_PI_2, [0.33f32, 0.67, 1.0].into_iter(), &settings, &mut out);
        assert!(out[2].position_xz[0] > out[1].position_xz[0] && out[1].position_xz[0] > out[0].position_xz[0] && out[0].position_xz[0] > 0.0);
        assert!(out[2].direction_xz[0] > 0.9, "{:?}", out[2]);
    }

    #[test]
    fn yaw_takes_the_short_way_round() {
        let settings = TrajectorySettings::default();
        let mut t = Trajectory::at([0.0, 0.0], 3.0);
        t.update([0.0, 0.0], -3.0, 0.1, &settings);
        // From 3 rad to -3 rad the short way passes π.
        assert!(t.yaw_radians > 3.0 || t.yaw_radians < -3.0, "{}", t.yaw_radians);
    }

    #[test]
    fn correction_meets_in_between_and_bounds_the_gap() {
        let mut settings = TrajectorySettings::default();
        let mut sim = Trajectory::at([0.0, 0.0], 0.0);
        let (a, _) = sim.correct([0.2, 0.0], 0.0, 10.0, &settings);
        assert!((a[0] - 0.1).abs() < 1e-3 && (sim.position_xz[0] - 0.1).abs() < 1e-3, "{a:?} {:?}", sim.position_xz);
        settings.simulation_follows_animation = 0.0;
        let mut sim = Trajectory::at([0.0, 0.0], 0.0);
        let (a, _) = sim.correct([3.0, 0.0], 0.0, 0.0, &settings);
        assert_eq!(sim.position_xz, [0.0, 0.0]);
        assert!((a[0] - settings.max_gap_m).abs() < 1e-5, "{a:?}");
        assert!(TrajectorySettings::default().is_valid());
        assert!(!TrajectorySettings { simulation_follows_animation: 2.0, ..Default::default() }.is_valid());
    }
}
