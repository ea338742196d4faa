//! A state machine playing compressed clips ([`StateMachine::compress_clips`])
//! stays within the compression bound of the same machine on exact clips,
//! through layers, blend spaces, cross-fades, inertialised transitions and
//! sync groups (the demo machine).

mod support;

use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::state_machine::*;
use tromotion_core::*;

fn demo_machine() -> (Skeleton, StateMachine) {
    let import = import_file::<GlamBackend>(support::demo_character(), &ImportOptions::default()).unwrap();
    let skeleton = import.skeletons[0].skeleton.clone();
    let clips: Vec<Clip> = import.clips.iter().map(|c| c.clip.clone()).collect();
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/demo/character.sm.ron");
    let text = std::fs::read_to_string(&path).unwrap();
    let machine = StateMachine::from_ron(&text, "character.sm.ron", &skeleton, &clips).unwrap_or_else(|e| panic!("{e}"));
    (skeleton, machine)
}

fn model_positions(skeleton: &Skeleton, pose: &[JointTransform]) -> Vec<glam::Vec3> {
    let mut models = vec![glam::Mat4::IDENTITY; skeleton.joint_count()];
    LocalToModelJob { skeleton, input: pose, output: &mut models }.run().unwrap();
    models.iter().map(|m| m.w_axis.truncate()).collect()
}

#[test]
fn compressed_machine_follows_the_exact_one_within_the_bound() {
    let (skeleton, exact) = demo_machine();
    let mut compressed = exact.clone();
    let settings = CompressionSettings::default();
    let old_context = StateMachineContext::new(&compressed, &skeleton);
    let reports = compressed.compress_clips(&skeleton, &settings).unwrap();
    // Compressed clips need no key cursors: the context shrinks, and a
    // context made before the change is refused, not misread.
    let (small, large) = (StateMachineContext::new(&compressed, &skeleton).memory_bytes(), old_context.memory_bytes());
    println!("context: {large} bytes on exact clips, {small} on compressed clips");
    assert!(small < large);
    let mut stale = old_context;
    let err = StateMachineInstance::new(&compressed).evaluate(&compressed, &skeleton, &mut stale, &mut skeleton.rest_pose().to_vec()).unwrap_err();
    assert!(matches!(err, JobError::LengthMismatch { .. }), "{err:?}");
    assert_eq!(reports.len(), exact.clips().len());
    assert!(compressed.uses_compressed_clips() && !exact.uses_compressed_clips());
    // Every clip is compressed, the cubic Jump too: its splines keep their
    // Hermite keys (linear frames of it missed the bound at 160 Hz).
    let kept: Vec<&str> = (0..reports.len()).filter(|&i| compressed.compressed_clip(i).is_none()).map(|i| exact.clips()[i].name()).collect();
    assert!(kept.is_empty(), "kept exact: {kept:?} {reports:#?}");
    let jump = exact.clips().iter().position(|c| c.name() == "Jump").unwrap();
    assert_eq!(compressed.compressed_clip(jump).map(|c| c.spline_track_count()), Some(3), "hips height and both upper arms");
    for (i, clip) in exact.clips().iter().enumerate() {
        if let Some(c) = compressed.compressed_clip(i) {
            println!("{}: {} bytes exact, {} compressed", clip.name(), clip.memory_bytes(), c.memory_bytes());
            assert!(c.memory_bytes() < clip.memory_bytes());
        }
    }
    // The clips' compression bound: blending mixes clips, so the machine's
    // error stays near it (2× leaves room for the normalisation of blended
    // rotations).
    let bound = reports.iter().filter(|r| r.precision_met).map(|r| r.error.max_error_m).fold(0.0f32, f32::max).max(settings.precision_m);
    let (mut a, mut b) = (StateMachineInstance::new(&exact), StateMachineInstance::new(&compressed));
    let (mut ca, mut cb) = (StateMachineContext::new(&exact, &skeleton), StateMachineContext::new(&compressed, &skeleton));
    let (mut pa, mut pb) = (skeleton.rest_pose().to_vec(), skeleton.rest_pose().to_vec());
    let mut events = EventBuffer::with_capacity(64);
    let mut worst = 0.0f32;
    let mut moved = 0.0f32;
    let first = model_positions(&skeleton, skeleton.rest_pose());
    for frame in 0..600 {
        let speed = [0.0, 1.4, 2.5, 3.5, 0.7][frame / 120];
        for (inst, machine) in [(&mut a, &exact), (&mut b, &compressed)] {
            inst.set_float(machine, "speed", speed).unwrap();
            inst.set_bool(machine, "waving", (200..420).contains(&frame)).unwrap();
            if frame % 150 == 75 {
                inst.set_trigger(machine, "jump").unwrap();
            }
            events.clear();
            inst.update(machine, &skeleton, 1.0 / 60.0, &mut events);
        }
        a.evaluate(&exact, &skeleton, &mut ca, &mut pa).unwrap();
        b.evaluate(&compressed, &skeleton, &mut cb, &mut pb).unwrap();
        let (xa, xb) = (model_positions(&skeleton, &pa), model_positions(&skeleton, &pb));
        for ((p, q), r) in xa.iter().zip(&xb).zip(&first) {
            worst = worst.max(p.distance(*q));
            moved = moved.max(p.distance(*r));
        }
    }
    println!("worst joint position difference {worst:.2e} m (clip bound {bound:.2e} m); joints moved up to {moved:.3} m");
    assert!(moved > 0.1, "the machine did not animate ({moved} m)");
    assert!(worst <= 2.0 * bound, "compressed machine is {worst} m from the exact one, more than twice the clips' bound {bound}");
    // Back to exact clips (with a new context): the exact machine's pose, bit for bit.
    compressed.use_exact_clips().unwrap();
    assert!(!compressed.uses_compressed_clips());
    let mut cb = StateMachineContext::new(&compressed, &skeleton);
    b.evaluate(&compressed, &skeleton, &mut cb, &mut pb).unwrap();
    a.evaluate(&exact, &skeleton, &mut ca, &mut pa).unwrap();
    assert_eq!(pa, pb);
}

#[test]
fn compressed_clips_from_elsewhere_must_match_the_machine() {
    let (skeleton, mut machine) = demo_machine();
    let clips = machine.clips().to_vec();
    let mut compressed: Vec<CompressedClip> = clips.iter().map(|c| compress_clip(c, &skeleton, &CompressionSettings::default()).unwrap().0).collect();
    compressed.swap(0, 1);
    let err = machine.set_compressed_clips(compressed.clone()).unwrap_err();
    assert!(err.contains(clips[1].name()) && err.contains(clips[0].name()), "{err}");
    assert!(!machine.uses_compressed_clips());
    compressed.swap(0, 1);
    let err = machine.set_compressed_clips(compressed[1..].to_vec()).unwrap_err();
    assert!(err.contains("compressed clips for a machine that plays"), "{err}");
    machine.set_compressed_clips(compressed).unwrap();
    assert!(machine.uses_compressed_clips());
}

/// Total bytes of a machine's exact and compressed clips.
fn clip_bytes(machine: &StateMachine) -> usize {
    machine.clips().iter().map(Clip::memory_bytes).sum::<usize>() + machine.compressed_clips().map(CompressedClip::memory_bytes).sum::<usize>()
}

#[test]
fn dropping_the_exact_tracks_keeps_poses_events_and_root_motion() {
    let (skeleton, exact) = demo_machine();
    let mut kept = exact.clone();
    kept.compress_clips(&skeleton, &CompressionSettings::default()).unwrap();
    let mut dropped = kept.clone();
    let before = clip_bytes(&dropped);
    let freed = dropped.drop_exact_tracks();
    let after = clip_bytes(&dropped);
    println!("clips: {} bytes exact only, {before} exact + compressed, {after} after dropping ({freed} freed)", clip_bytes(&exact));
    assert_eq!(before - after, freed);
    assert!(after < clip_bytes(&exact), "the machine on compressed clips ({after} B) must be smaller than on exact clips ({} B)", clip_bytes(&exact));
    // Durations, events and curves are untouched.
    for (a, b) in kept.clips().iter().zip(dropped.clips()) {
        assert_eq!((a.name(), a.duration_seconds(), a.events(), a.curves()), (b.name(), b.duration_seconds(), b.events(), b.curves()));
    }
    // Exact playback is refused now, and so is compressing again.
    assert_eq!(dropped.use_exact_clips(), Err(ExactTracksDropped));
    assert!(dropped.compress_clips(&skeleton, &CompressionSettings::default()).is_err());
    // Same poses, events and root motion, frame for frame.
    let (mut a, mut b) = (StateMachineInstance::new(&kept), StateMachineInstance::new(&dropped));
    let (mut ca, mut cb) = (StateMachineContext::new(&kept, &skeleton), StateMachineContext::new(&dropped, &skeleton));
    let (mut pa, mut pb) = (skeleton.rest_pose().to_vec(), skeleton.rest_pose().to_vec());
    let (mut ea, mut eb) = (EventBuffer::with_capacity(64), EventBuffer::with_capacity(64));
    let mut travelled = 0.0f32;
    for frame in 0..600 {
        let speed = [0.0, 1.4, 2.5, 3.5, 0.7][frame / 120];
        ea.clear();
        eb.clear();
        let mut motions = Vec::new();
        for (inst, machine, events) in [(&mut a, &kept, &mut ea), (&mut b, &dropped, &mut eb)] {
            inst.set_float(machine, "speed", speed).unwrap();
            inst.set_bool(machine, "waving", (200..420).contains(&frame)).unwrap();
            if frame % 150 == 75 {
                inst.set_trigger(machine, "jump").unwrap();
            }
            motions.push(inst.update(machine, &skeleton, 1.0 / 60.0, events));
        }
        assert_eq!(motions[0], motions[1], "root motion differs at frame {frame}");
        travelled += motions[0].translation.length();
        assert_eq!(ea.events(), eb.events(), "events differ at frame {frame}");
        a.evaluate(&kept, &skeleton, &mut ca, &mut pa).unwrap();
        b.evaluate(&dropped, &skeleton, &mut cb, &mut pb).unwrap();
        assert_eq!(pa, pb, "pose differs at frame {frame}");
    }
    assert!(travelled > 1.0, "the machine did not move ({travelled} m)");
}
