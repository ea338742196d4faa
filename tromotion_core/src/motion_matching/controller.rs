//! One motion-matched character's frame, top to bottom: the input moves the
//! simulated root ([`Trajectory`]), its predicted future is the desired
//! trajectory, the [`MotionMatchingJob`] plays the frame that best follows
//! it, the frame's root motion moves the character, and the simulation and
//! the character are brought together ([`Trajectory::correct`]).

use super::matcher::{MatchOutcome, MatcherSettings, MotionMatcher, MotionMatchingJob, MotionMatchingJobError};
use super::trajectory::{Trajectory, TrajectoryPoint, TrajectorySettings};
use super::MotionDatabase;
use crate::clip::Clip;
use crate::math::{GlamBackend, MathBackend};
use crate::skeleton::Skeleton;
use crate::transform::JointTransform;

/// The player's input for one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LocomotionInput {
    /// Desired velocity on the ground, world `[x, z]`, metres per second.
    pub velocity_xz: [f32; 2],
    /// Desired facing, radians about `+Y` (yaw 0 faces `+Z`); for walking
    /// forward, the velocity's own direction.
    pub yaw_radians: f32,
}

/// A motion-matched character: its simulated root, its matcher and its
/// place in the world. Made once per character; the per-frame path
/// ([`MotionMatchingController::update`]) allocates nothing.
#[derive(Clone, Debug)]
pub struct MotionMatchingController<M: MathBackend = GlamBackend> {
    /// The simulated root (gameplay position).
    pub trajectory: Trajectory,
    /// How the simulation follows the input and meets the animation.
    pub trajectory_settings: TrajectorySettings,
    /// The character's root in the world: position `[x, z]` (metres) and yaw.
    pub character_xz: [f32; 2],
    /// See `character_xz`.
    pub character_yaw: f32,
    /// The matcher (playing clip, offsets, search scratch).
    pub matcher: MotionMatcher<M>,
    desired: Vec<TrajectoryPoint>,
}

impl<M: MathBackend> MotionMatchingController<M> {
    /// A character standing at `position_xz` facing `yaw_radians`.
    pub fn new(
        skeleton: &Skeleton<M>,
        database: &MotionDatabase,
        clips: &[Clip<M>],
        settings: MatcherSettings,
        trajectory_settings: TrajectorySettings,
        position_xz: [f32; 2],
        yaw_radians: f32,
    ) -> Result<Self, MotionMatchingJobError> {
        if !trajectory_settings.is_valid() {
            return Err(MotionMatchingJobError::BadSetting {
                what: "trajectory settings",
                rule: "halflives finite and > 0, simulation_follows_animation in [0, 1], max_gap_m > 0",
            });
        }
        let matcher = MotionMatcher::new(skeleton, database, clips, settings)?;
        Ok(Self {
            trajectory: Trajectory::at(position_xz, yaw_radians),
            trajectory_settings,
            character_xz: position_xz,
            character_yaw: yaw_radians,
            matcher,
            desired: vec![TrajectoryPoint::default(); database.trajectory_frames().len()],
        })
    }

    /// The desired trajectory of the last update, in the simulated root's
    /// frame (for gizmos: see [`MotionMatchingController::to_world`]).
    pub fn desired(&self) -> &[TrajectoryPoint] {
        &self.desired
    }

    /// A point of the simulated root's frame in the world.
    pub fn to_world(&self, point: TrajectoryPoint) -> TrajectoryPoint {
        let (s, c) = self.trajectory.yaw_radians.sin_cos();
        let [x, z] = point.position_xz;
        let [dx, dz] = point.direction_xz;
        TrajectoryPoint {
            position_xz: [self.trajectory.position_xz[0] + x * c + z * s, self.trajectory.position_xz[1] - x * s + z * c],
            direction_xz: [dx * c + dz * s, -dx * s + dz * c],
        }
    }

    /// The character's root as a world transform (`+Y` up): position on
    /// the ground, rotation about `+Y`.
    pub fn character_transform(&self) -> JointTransform<M> {
        let (s, c) = (0.5 * self.character_yaw).sin_cos();
        JointTransform {
            translation: M::vec3(self.character_xz[0], 0.0, self.character_xz[1]),
            rotation: M::quat(0.0, s, 0.0, c),
            scale: M::vec3(1.0, 1.0, 1.0),
        }
    }

    /// One frame: see the module docs. `output` receives the local pose
    /// (hips at the character's origin); place it with
    /// [`MotionMatchingController::character_transform`].
    pub fn update(
        &mut self,
        skeleton: &Skeleton<M>,
        database: &MotionDatabase,
        clips: &[Clip<M>],
        input: LocomotionInput,
        delta_seconds: f32,
        output: &mut [JointTransform<M>],
    ) -> Result<MatchOutcome<M>, MotionMatchingJobError> {
        let ok = |v: f32| v.is_finite();
        if !(ok(input.velocity_xz[0]) && ok(input.velocity_xz[1]) && ok(input.yaw_radians)) {
            return Err(crate::job_error::JobError::NonFinite { what: "locomotion input", value: f32::NAN }.into());
        }
        let settings = self.trajectory_settings;
        self.trajectory.update(input.velocity_xz, input.yaw_radians, delta_seconds.max(0.0), &settings);
        let seconds = (0..self.desired.len()).map(|i| database.trajectory_seconds(i));
        self.trajectory.predict(input.velocity_xz, input.yaw_radians, seconds, &settings, &mut self.desired);
        let outcome = MotionMatchingJob { skeleton, database, clips, desired: &self.desired, delta_seconds, state: &mut self.matcher, output }.run()?;
        // The frame's root motion moves the character in its own frame.
        let [dx, _, dz] = M::vec3_to_array(outcome.root_motion.translation);
        let (s, c) = self.character_yaw.sin_cos();
        let moved = [self.character_xz[0] + dx * c + dz * s, self.character_xz[1] - dx * s + dz * c];
        let yaw = self.character_yaw + outcome.root_motion.yaw_radians();
        let (xz, yaw) = self.trajectory.correct(moved, yaw, delta_seconds.max(0.0), &settings);
        self.character_xz = xz;
        self.character_yaw = yaw;
        Ok(outcome)
    }
}
