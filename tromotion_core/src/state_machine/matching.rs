//! Motion-matching states: the compiled state ([`MatchingRt`]), its
//! per-character playback ([`MatchedState`]: the matcher, the simulated
//! root in the character's frame, the pose it played), and one frame of it
//! ([`advance_matching`]), run by the machine's `update`; `evaluate` puts
//! the pose like any other.
//!
//! The simulated root lives in the character's frame: after each frame it
//! is re-expressed in the character's new frame (moved by the frame's root
//! motion), and the correction between the two ([`Trajectory::correct`])
//! moves the character as part of the returned root motion.

use crate::clip::Clip;
use crate::math::MathBackend;
use crate::motion_matching::{to_root_frame, MotionDatabase, MotionMatcher, MotionMatchingJob, Trajectory, TrajectoryPoint, TrajectorySettings};
use crate::root_motion::RootMotion;
use crate::skeleton::Skeleton;
use crate::transform::JointTransform;
use std::sync::Arc;

impl crate::state_machine::StateMachineDefinition {
    /// The database names its `MotionMatching(...)` states use (sub-machines
    /// included), each once, in order of first use: what a loader must give
    /// [`crate::state_machine::StateMachine::with_databases`].
    pub fn motion_databases(&self) -> Vec<String> {
        fn walk(states: &[crate::state_machine::StateDef], out: &mut Vec<String>) {
            for s in states {
                match &s.motion {
                    crate::state_machine::Motion::MotionMatching(m) if !out.contains(&m.database) => out.push(m.database.clone()),
                    crate::state_machine::Motion::StateMachine(sub) => walk(&sub.states, out),
                    _ => {}
                }
            }
        }
        let mut out = Vec::new();
        for layer in &self.layers {
            walk(&layer.states, &mut out);
        }
        out
    }
}

/// A compiled motion-matching state.
#[derive(Clone, Debug)]
pub(crate) struct MatchingRt<M: MathBackend> {
    /// Its playback's index in the instance's matched states.
    pub slot: u16,
    pub database: Arc<MotionDatabase>,
    /// The database's clips, in its order (copies of the machine's).
    pub clips: Arc<[Clip<M>]>,
    /// The machine clip of each database clip (for events and held layouts).
    pub machine_clips: Vec<usize>,
    pub velocity_x: u16,
    pub velocity_z: u16,
    pub turn: Option<u16>,
    pub trajectory: TrajectorySettings,
    /// A matcher made (and so checked) at compile time, cloned into each instance.
    pub matcher: MotionMatcher<M>,
}

/// One character's playback of a motion-matching state.
#[derive(Clone, Debug)]
pub(crate) struct MatchedState<M: MathBackend> {
    pub matcher: MotionMatcher<M>,
    /// The simulated root, in the character's frame.
    pub simulation: Trajectory,
    pub desired: Vec<TrajectoryPoint>,
    /// The pose of the last frame (hips at the character's origin).
    pub pose: Vec<JointTransform<M>>,
}

impl<M: MathBackend> MatchedState<M> {
    /// Playback of `rt` on a skeleton with `rest` pose (allocated once per instance).
    pub fn new(rt: &MatchingRt<M>, rest: &[JointTransform<M>]) -> Self {
        Self {
            matcher: rt.matcher.clone(),
            simulation: Trajectory::default(),
            desired: vec![TrajectoryPoint::default(); rt.database.trajectory_frames().len()],
            pose: rest.to_vec(),
        }
    }
    /// Starts again (the state was entered): the simulation at the
    /// character, standing; the matcher searches afresh on its next frame.
    pub fn restart(&mut self) {
        self.simulation = Trajectory::default();
        let (clip, time) = self.matcher.playing();
        self.matcher.play(clip, time);
    }
    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.matcher.memory_bytes()
            + self.desired.capacity() * core::mem::size_of::<TrajectoryPoint>()
            + self.pose.capacity() * core::mem::size_of::<JointTransform<M>>()
            + core::mem::size_of::<Self>()
    }
}

/// Turns a `[x, z]` vector by `yaw` (from a frame into its parent).
fn turn(v: [f32; 2], yaw: f32) -> [f32; 2] {
    let (s, c) = yaw.sin_cos();
    [v[0] * c + v[1] * s, -v[0] * s + v[1] * c]
}

/// Re-expresses `simulation` in the frame reached by `moved` (a root motion
/// from the frame it is expressed in).
fn rebase(simulation: &mut Trajectory, moved_xz: [f32; 2], moved_yaw: f32) {
    simulation.position_xz = to_root_frame(simulation.position_xz, moved_xz, moved_yaw);
    simulation.velocity_xz = turn(simulation.velocity_xz, -moved_yaw);
    simulation.acceleration_xz = turn(simulation.acceleration_xz, -moved_yaw);
    simulation.yaw_radians -= moved_yaw;
}

/// One frame of a motion-matching state: the simulation follows the
/// desired velocity and facing (variables, character frame), the matcher
/// plays the best frame into `state.pose`; returns the character's root
/// motion (the animation's, then the correction towards the simulation).
/// A failing frame (a broken database) keeps the last pose and returns no motion.
pub(crate) fn advance_matching<M: MathBackend>(
    rt: &MatchingRt<M>,
    state: &mut MatchedState<M>,
    velocity_xz: [f32; 2],
    turn_radians: Option<f32>,
    skeleton: &Skeleton<M>,
    dt: f32,
) -> RootMotion<M> {
    let velocity_xz = if velocity_xz.iter().all(|v| v.is_finite()) { velocity_xz } else { [0.0, 0.0] };
    let speed = (velocity_xz[0] * velocity_xz[0] + velocity_xz[1] * velocity_xz[1]).sqrt();
    let facing = match turn_radians.filter(|t| t.is_finite()) {
        Some(t) => t,
        None if speed > 0.05 => velocity_xz[0].atan2(velocity_xz[1]),
        None => state.simulation.yaw_radians,
    };
    let settings = rt.trajectory;
    let sim = &mut state.simulation;
    sim.update(velocity_xz, facing, dt, &settings);
    let seconds = (0..state.desired.len()).map(|i| rt.database.trajectory_seconds(i));
    sim.predict(velocity_xz, facing, seconds, &settings, &mut state.desired);
    let job = MotionMatchingJob {
        skeleton,
        database: &rt.database,
        clips: &rt.clips,
        desired: &state.desired,
        delta_seconds: dt,
        state: &mut state.matcher,
        output: &mut state.pose,
    };
    let Ok(outcome) = job.run() else { return RootMotion::identity() };
    // The animation moved the character: the simulation, seen from there.
    let [dx, _, dz] = M::vec3_to_array(outcome.root_motion.translation);
    let animated_yaw = outcome.root_motion.yaw_radians();
    rebase(sim, [dx, dz], animated_yaw);
    // Bring the two together; the character's share moves it further.
    let (extra_xz, extra_yaw) = sim.correct([0.0, 0.0], 0.0, dt, &settings);
    rebase(sim, extra_xz, extra_yaw);
    let extra_in_start = turn(extra_xz, animated_yaw);
    let (s, c) = (0.5 * (animated_yaw + extra_yaw)).sin_cos();
    RootMotion { translation: M::vec3(dx + extra_in_start[0], 0.0, dz + extra_in_start[1]), rotation: M::quat(0.0, s, 0.0, c) }
}

/// What a layer's motion-matching state is doing, for tools and debug
/// drawing ([`crate::state_machine::StateMachineInstance::motion_matching`]).
#[derive(Clone, Copy, Debug)]
pub struct MotionMatchingStatus<'a> {
    /// The database searched (shared: clone the `Arc` to keep it).
    pub database: &'a Arc<MotionDatabase>,
    /// The database frame playing.
    pub frame: usize,
    /// The database clip playing and its time (seconds).
    pub clip: usize,
    /// See `clip`.
    pub time_seconds: f32,
    /// Frames, searches and switches so far.
    pub stats: crate::motion_matching::MatcherStats,
    /// The desired trajectory of the last update, in the character's frame
    /// (one point per [`MotionDatabase::trajectory_seconds`]).
    pub desired: &'a [TrajectoryPoint],
    /// The simulated root, in the character's frame.
    pub simulation: Trajectory,
}

impl<M: MathBackend> crate::state_machine::StateMachineInstance<M> {
    /// The motion-matching state `layer` is in (its current state), if it
    /// is one and has played: database, frame, counters and trajectories.
    pub fn motion_matching<'a>(&'a self, machine: &'a crate::state_machine::StateMachine<M>, layer: usize) -> Option<MotionMatchingStatus<'a>> {
        let state = self.layers.get(layer)?.current.state;
        let crate::state_machine::compile::MotionRt::Matching(rt) = &machine.layers.get(layer)?.states.get(state as usize)?.motion else { return None };
        let playback = self.matched.get(rt.slot as usize)?.as_ref()?;
        let (clip, time_seconds) = playback.matcher.playing();
        Some(MotionMatchingStatus {
            database: &rt.database,
            frame: rt.database.frame_at(clip, time_seconds),
            clip,
            time_seconds,
            stats: playback.matcher.stats(),
            desired: &playback.desired,
            simulation: playback.simulation,
        })
    }
}
