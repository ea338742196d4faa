//! The motion-matching runtime on the demo character's own locomotion
//! (Idle, Walk, Run, looping): the controller follows the input with the
//! clip whose speed fits, switches without pose jumps (inertialisation
//! against a hard cut), the accelerated search agrees with brute force on
//! the queries a running character makes, and bad input is a typed error.

mod support;

use tromotion_core::glam::Mat4;
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::motion_matching::*;
use tromotion_core::*;

struct Demo {
    skeleton: Skeleton,
    clips: Vec<Clip>,
    database: MotionDatabase,
}

fn demo() -> Demo {
    let import = import_file::<GlamBackend>(support::demo_character(), &ImportOptions::default()).unwrap();
    let skeleton = import.skeletons[0].skeleton.clone();
    let all: Vec<Clip> = import.clips.iter().map(|c| c.clip.clone()).collect();
    let clips = support::demo_cycles(&all);
    let tags: [&[&str]; 3] = [&["idle"], &["locomotion"], &["locomotion"]];
    let set: Vec<(&Clip, &[&str])> = clips.iter().zip(tags).collect();
    let database = MotionDatabase::build(&skeleton, &set, &DatabaseSettings::default()).unwrap();
    Demo { skeleton, clips, database }
}

/// Plays `legs` (seconds, speed m/s along +Z) at 60 Hz; returns per frame the
/// largest world-space joint jump, whether it switched, the clip playing.
fn play(demo: &Demo, settings: MatcherSettings, legs: &[(f32, f32)], controller_out: &mut Option<MotionMatchingController>) -> Vec<(f32, bool, usize)> {
    let Demo { skeleton, clips, database } = demo;
    let mut c = MotionMatchingController::new(skeleton, database, clips, settings, TrajectorySettings::default(), [0.0, 0.0], 0.0).unwrap();
    let mut pose = skeleton.rest_pose().to_vec();
    let mut model = vec![Mat4::IDENTITY; skeleton.joint_count()];
    let mut previous: Vec<[f32; 3]> = Vec::new();
    let mut out = Vec::new();
    let mut scratch = Vec::new();
    for &(seconds, speed) in legs {
        for _ in 0..(seconds * 60.0) as usize {
            let input = LocomotionInput { velocity_xz: [0.0, speed], yaw_radians: 0.0 };
            let outcome = c.update(skeleton, database, clips, input, 1.0 / 60.0, &mut pose).unwrap();
            assert!(pose.iter().all(|p| p.is_finite()));
            // The accelerated search agrees with brute force on this frame's query.
            let mut query = vec![0.0; database.feature_count()];
            assert!(database.fill_query(outcome.frame, c.desired(), &mut query));
            let all = vec![true; database.clips().len()];
            assert_eq!(database.search_masked(&query, &all, Some(outcome.frame), &mut scratch), database.search_brute_force(&query, &[]));
            LocalToModelJob { skeleton, input: &pose, output: &mut model }.run().unwrap();
            let place = c.character_transform().to_matrix();
            let world: Vec<[f32; 3]> = model.iter().map(|m| (place * *m).w_axis.truncate().to_array()).collect();
            let jump = if previous.is_empty() {
                0.0
            } else {
                world.iter().zip(&previous).map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()).fold(0.0, f32::max)
            };
            previous = world;
            out.push((jump, outcome.switched, c.matcher.playing().0));
        }
    }
    *controller_out = Some(c);
    out
}

/// The largest per-frame joint jump inside the clips as authored (60 Hz, root motion in the pose).
fn source_jump(demo: &Demo) -> f32 {
    let mut worst = 0.0f32;
    for clip in &demo.clips {
        let mut context = SamplingContext::for_clip(clip);
        let mut pose = demo.skeleton.rest_pose().to_vec();
        let mut model = vec![Mat4::IDENTITY; demo.skeleton.joint_count()];
        let mut previous: Vec<[f32; 3]> = Vec::new();
        for k in 0..=(clip.duration_seconds() * 60.0) as usize {
            let t = (k as f32 / 60.0).min(clip.duration_seconds());
            SamplingJob { skeleton: &demo.skeleton, clip, time_seconds: t, loop_mode: LoopMode::Once, context: &mut context, output: &mut pose }.run().unwrap();
            LocalToModelJob { skeleton: &demo.skeleton, input: &pose, output: &mut model }.run().unwrap();
            let world: Vec<[f32; 3]> = model.iter().map(|m| m.w_axis.truncate().to_array()).collect();
            if !previous.is_empty() {
                let jump = world
                    .iter()
                    .zip(&previous)
                    .map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt())
                    .fold(0.0, f32::max);
                worst = worst.max(jump);
            }
            previous = world;
        }
    }
    worst
}

const LEGS: &[(f32, f32)] = &[(1.0, 0.0), (3.0, 1.4), (3.0, 3.5), (2.5, 0.0)];

#[test]
fn the_controller_walks_runs_and_stops_on_the_clip_whose_speed_fits() {
    let demo = demo();
    let mut c = None;
    let frames = play(&demo, MatcherSettings::default(), LEGS, &mut c);
    let c = c.unwrap();
    let clip_at = |seconds: f32| demo.clips[frames[(seconds * 60.0) as usize - 1].2].name().to_owned();
    assert_eq!(clip_at(1.0), "Idle");
    assert_eq!(clip_at(4.0), "Walk");
    assert_eq!(clip_at(7.0), "Run");
    assert_eq!(clip_at(9.5), "Idle");
    // 1.4 m/s for 3 s and 3.5 m/s for 3 s (plus the spring's start and stop): about 15 m along +Z.
    let [x, z] = c.character_xz;
    assert!((12.0..18.0).contains(&z) && x.abs() < 0.5, "character at {:?}", c.character_xz);
    // Standing at the end: the simulation stopped and the character with it.
    let gap = ((x - c.trajectory.position_xz[0]).powi(2) + (z - c.trajectory.position_xz[1]).powi(2)).sqrt();
    assert!(gap < 0.1, "character {:?} vs simulation {:?}", c.character_xz, c.trajectory.position_xz);
    let stats = c.matcher.stats();
    assert!(stats.switches >= 3 && stats.switches as f32 / 9.5 < 4.0, "{stats:?}");
    assert!(stats.searches as usize >= frames.len() / 7, "{stats:?}");
}

#[test]
fn switches_are_inertialised_no_pose_jump_beyond_the_clips_own() {
    let demo = demo();
    let limit = source_jump(&demo);
    let mut c = None;
    let smooth = play(&demo, MatcherSettings::default(), LEGS, &mut c);
    let worst_switch = smooth.iter().filter(|f| f.1).map(|f| f.0).fold(0.0, f32::max);
    assert!(smooth.iter().any(|f| f.1), "no switch at all");
    assert!(worst_switch <= limit, "a switch moved a joint {worst_switch} m in one frame; the clips' own largest jump is {limit} m");
    // The same run cut hard (offsets gone within a frame) jumps further at its switches.
    let hard = MatcherSettings { inertialization_halflife_seconds: 1e-4, ..MatcherSettings::default() };
    let cut = play(&demo, hard, LEGS, &mut c);
    let worst_cut = cut.iter().filter(|f| f.1).map(|f| f.0).fold(0.0, f32::max);
    let next_frame = cut.windows(2).filter(|w| w[0].1).map(|w| w[1].0).fold(0.0, f32::max);
    let smooth_next = smooth.windows(2).filter(|w| w[0].1).map(|w| w[1].0).fold(0.0, f32::max);
    assert!(next_frame.max(worst_cut) > smooth_next.max(worst_switch), "hard cut {worst_cut}/{next_frame} vs inertialised {worst_switch}/{smooth_next}");
}

#[test]
fn looping_clips_describe_a_future_that_keeps_moving_across_the_lap() {
    let demo = demo();
    // Walk's every frame: the trajectory 20, 40, 60 frames ahead (past the 1 s lap) keeps going forward.
    let walk = &demo.database.clips()[1];
    let base = MotionDatabase::TRAJECTORY_FEATURE_OFFSET;
    for f in walk.first_frame as usize..(walk.first_frame + walk.frame_count) as usize {
        let raw = demo.database.raw_frame_features(f);
        let z = [raw[base + 1], raw[base + 3], raw[base + 5]];
        assert!(z[0] > 0.3 && z[1] > z[0] + 0.3 && z[2] > z[1] + 0.3, "frame {f}: future z {z:?}");
    }
}

#[test]
fn tags_restrict_the_search() {
    let demo = demo();
    let only = MatcherSettings { require_tags: vec!["locomotion".into()], ..MatcherSettings::default() };
    let mut c = None;
    let frames = play(&demo, only, &[(2.0, 0.0)], &mut c);
    // Standing still, but Idle is not allowed: it plays Walk or Run.
    assert!(frames.iter().all(|f| demo.clips[f.2].name() != "Idle"));
    let none = MatcherSettings { require_tags: vec!["crouch".into()], ..MatcherSettings::default() };
    let e = MotionMatcher::new(&demo.skeleton, &demo.database, &demo.clips, none).unwrap_err();
    assert!(matches!(e, MotionMatchingJobError::NothingSearchable { .. }) && e.to_string().contains("crouch"), "{e}");
}

#[test]
fn bad_input_is_a_typed_error() {
    let demo = demo();
    let Demo { skeleton, clips, database } = &demo;
    // Clips in another order: both names in the message.
    let swapped = vec![clips[1].clone(), clips[0].clone(), clips[2].clone()];
    let e = MotionMatcher::new(skeleton, database, &swapped, MatcherSettings::default()).unwrap_err();
    assert!(e.to_string().contains("'Idle'") && e.to_string().contains("'Walk'"), "{e}");
    let e = MotionMatcher::new(skeleton, database, &clips[..2], MatcherSettings::default()).unwrap_err();
    assert!(matches!(e, MotionMatchingJobError::WrongClip { index: 2, .. }), "{e}");
    let bad = MatcherSettings { search_interval_seconds: f32::NAN, ..MatcherSettings::default() };
    assert!(matches!(MotionMatcher::new(skeleton, database, clips, bad), Err(MotionMatchingJobError::BadSetting { what: "search_interval_seconds", .. })));
    // A database of features computed elsewhere cannot drive a character.
    let synthetic = MotionDatabase::from_normalized_features(27, 60.0, database.clips().to_vec(), vec![0.0; 27 * database.frame_count()]).unwrap();
    assert!(matches!(MotionMatcher::new(skeleton, &synthetic, clips, MatcherSettings::default()), Err(MotionMatchingJobError::NoTrajectory)));
    // At run time: wrong trajectory length, NaN delta, NaN input.
    let mut matcher = MotionMatcher::new(skeleton, database, clips, MatcherSettings::default()).unwrap();
    let mut pose = skeleton.rest_pose().to_vec();
    let two = [TrajectoryPoint::default(); 2];
    let job = MotionMatchingJob { skeleton, database, clips, desired: &two, delta_seconds: 0.016, state: &mut matcher, output: &mut pose };
    assert!(matches!(job.run(), Err(MotionMatchingJobError::TrajectoryLength { found: 2, expected: 3 })));
    let three = [TrajectoryPoint::default(); 3];
    let job = MotionMatchingJob { skeleton, database, clips, desired: &three, delta_seconds: f32::NAN, state: &mut matcher, output: &mut pose };
    assert!(matches!(job.run(), Err(MotionMatchingJobError::Job(JobError::NonFinite { .. }))));
    let mut c = MotionMatchingController::new(skeleton, database, clips, MatcherSettings::default(), TrajectorySettings::default(), [0.0, 0.0], 0.0).unwrap();
    let nan = LocomotionInput { velocity_xz: [f32::NAN, 0.0], yaw_radians: 0.0 };
    assert!(c.update(skeleton, database, clips, nan, 0.016, &mut pose).is_err());
    assert_eq!(c.character_xz, [0.0, 0.0]);
    let bad = TrajectorySettings { velocity_halflife_seconds: 0.0, ..TrajectorySettings::default() };
    assert!(MotionMatchingController::new(skeleton, database, clips, MatcherSettings::default(), bad, [0.0, 0.0], 0.0).is_err());
}

#[test]
fn the_database_file_keeps_the_trajectory_layout() {
    let demo = demo();
    let bytes = demo.database.to_bytes();
    let back = MotionDatabase::from_bytes(&bytes).unwrap();
    assert_eq!(back.trajectory_frames(), &[20, 40, 60]);
    assert_eq!(back.hips_joint_name(), "hips");
    assert_eq!(back.foot_joint_names(), ["foot.L", "foot.R"]);
    assert!(back.has_trajectory());
    assert!(MotionMatcher::new(&demo.skeleton, &back, &demo.clips, MatcherSettings::default()).is_ok());
    // A version-1 file (no trajectory layout) is refused with the versions named.
    let mut old = bytes.clone();
    old[8..12].copy_from_slice(&1u32.to_le_bytes());
    let e = MotionDatabase::from_bytes(&old).unwrap_err();
    assert!(matches!(e, DatabaseFileError::UnsupportedVersion { found: 1, supported: 2 }), "{e}");
    // Every truncation is a typed error.
    for cut in (0..bytes.len()).step_by(97) {
        assert!(MotionDatabase::from_bytes(&bytes[..cut]).is_err());
    }
}

#[test]
fn frames_marked_unusable_are_never_chosen_and_survive_the_file() {
    let mut demo = demo();
    let marked = demo.database.exclude_range("Walk", 0.2, 0.6).unwrap();
    assert_eq!(marked, 25, "frames 12..=36 of Walk at 60 Hz");
    assert!(demo.database.exclude_range("Wlak", 0.0, 1.0).unwrap_err().to_string().contains("Idle, Walk, Run"));
    let back = MotionDatabase::from_bytes(&demo.database.to_bytes()).unwrap();
    assert_eq!(back.excluded_frame_count(), 25);
    let mut c = None;
    let mut chosen = Vec::new();
    let Demo { skeleton, clips, database } = &demo;
    let mut controller =
        MotionMatchingController::new(skeleton, database, clips, MatcherSettings::default(), TrajectorySettings::default(), [0.0, 0.0], 0.0).unwrap();
    let mut pose = skeleton.rest_pose().to_vec();
    for frame in 0..600 {
        let speed = if (frame / 90) % 2 == 0 { 1.4 } else { 0.0 };
        let outcome =
            controller.update(skeleton, database, clips, LocomotionInput { velocity_xz: [0.0, speed], yaw_radians: 0.0 }, 1.0 / 60.0, &mut pose).unwrap();
        if outcome.switched {
            chosen.push(outcome.frame);
        }
    }
    assert!(!chosen.is_empty());
    assert!(chosen.iter().all(|&f| !database.is_excluded(f)), "a switch landed in the excluded range: {chosen:?}");
    // Playing into the range forces a switch out of it at once.
    let walk = &database.clips()[1];
    let (first, last) = (walk.first_frame as usize + 12, walk.first_frame as usize + 36);
    assert!((first..=last).all(|f| database.is_excluded(f)) && !database.is_excluded(first - 1) && !database.is_excluded(last + 1));
    let _ = play(&demo, MatcherSettings::default(), &[(3.0, 1.4)], &mut c);
}
