//! The per-frame path (sample -> local-to-model -> skinning matrices, plus CPU
//! skinning) allocates nothing: counted with a global allocator.

mod support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use tromotion_core::glam::{Mat4, Vec3};
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::*;

struct Counting;
/// Allocations of every thread (tests run in parallel threads, so each test
/// reads its own thread's count below).
static ALLOCATIONS_ALL: AtomicUsize = AtomicUsize::new(0);
thread_local! {
    static THREAD_ALLOCATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn count() {
    ALLOCATIONS_ALL.fetch_add(1, Ordering::Relaxed);
    let _ = THREAD_ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

/// This thread's allocation count.
struct ThreadCount;
impl ThreadCount {
    fn load(&self, _: Ordering) -> usize {
        THREAD_ALLOCATIONS.with(|c| c.get())
    }
}
static ALLOCATIONS: ThreadCount = ThreadCount;

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn per_frame_path_allocates_nothing() {
    let import = import_file::<GlamBackend>(support::demo_character(), &ImportOptions::default()).unwrap();
    let skeleton = &import.skeletons[0].skeleton;
    let n = skeleton.joint_count();
    let mesh = &import.meshes[0].mesh;
    let mut ctx = SamplingContext::new(import.clips.iter().map(|c| c.clip.track_count()).max().unwrap());
    let mut pose = skeleton.rest_pose().to_vec();
    let mut model = vec![Mat4::IDENTITY; n];
    let mut skinning = vec![Mat4::IDENTITY; n];
    let mut positions = vec![Vec3::ZERO; mesh.vertex_count()];
    let mut normals = vec![Vec3::ZERO; mesh.vertex_count()];

    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut frames = 0;
    // Every clip (switching clips rebinds the context), forward, reverse and seeking.
    for clip in &import.clips {
        for i in (0..240).chain((0..240).rev()).chain([7, 3, 200, 1]) {
            let time = i as f32 / 60.0;
            SamplingJob { skeleton, clip: &clip.clip, time_seconds: time, loop_mode: LoopMode::Repeat, context: &mut ctx, output: &mut pose }.run().unwrap();
            LocalToModelJob { skeleton, input: &pose, output: &mut model }.run().unwrap();
            SkinningMatricesJob { skeleton, local_to_model: &model, output: &mut skinning }.run().unwrap();
            CpuSkinningJob { skinning_matrices: &skinning, mesh, out_positions: &mut positions, out_normals: Some(&mut normals) }.run().unwrap();
            frames += 1;
        }
    }
    let allocations = ALLOCATIONS.load(Ordering::SeqCst) - before;
    assert_eq!(allocations, 0, "{allocations} allocations over {frames} frames");
    assert!(frames > 2000);
    // The loop really computed something.
    assert!(positions.iter().any(|p| *p != Vec3::ZERO));
}

#[test]
fn playback_blending_and_blend_spaces_allocate_nothing_per_frame() {
    let import = import_file::<GlamBackend>(support::demo_character(), &ImportOptions::default()).unwrap();
    let skeleton = &import.skeletons[0].skeleton;
    let clips: Vec<Clip> = import.clips.iter().map(|c| c.clip.clone()).collect();
    let index = |name: &str| import.clips.iter().position(|c| c.name == name).unwrap();
    let mut definition = MontageDefinition::single(index("Walk"));
    definition.loop_mode = Some(LoopMode::Repeat);
    definition.root_motion = RootMotionMode::Extract;
    let montage = Montage::new(definition, skeleton, &clips).unwrap();
    let space = BlendSpace::two_d(&[(index("Idle"), [0.0, 0.0]), (index("Walk"), [0.0, 1.4]), (index("Run"), [0.0, 3.5]), (index("Wave"), [1.0, 0.0])]).unwrap();
    let upper = JointMask::from_subtree(skeleton, "spine").unwrap();
    let max_tracks = clips.iter().map(|c| c.track_count()).max().unwrap();
    let mut player = MontagePlayer::new();
    let mut events = EventBuffer::with_capacity(16);
    let mut ctx = SamplingContext::new(max_tracks);
    let mut space_ctx = BlendSpaceContext::new(&space, skeleton, max_tracks);
    let mut a = skeleton.rest_pose().to_vec();
    let mut b = skeleton.rest_pose().to_vec();
    let mut out = skeleton.rest_pose().to_vec();
    let mut total = RootMotion::identity();
    let (mut acc, mut sums, mut acc_ctx) = (skeleton.rest_pose().to_vec(), vec![0.0; skeleton.joint_count()], SamplingContext::new(max_tracks));
    player.play(&montage);

    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for frame in 0..600 {
        events.clear();
        let delta = player.update(&montage, skeleton, &clips, 1.0 / 60.0, &mut events);
        total = total.then(&delta);
        player.evaluate(&montage, skeleton, &clips, &mut ctx, &mut a).unwrap();
        let parameter = [(frame as f32 * 0.01).sin(), 1.7 + (frame as f32 * 0.02).cos()];
        BlendSpaceJob { skeleton, clips: &clips, space: &space, parameter, ratio: frame as f32 / 97.0, context: &mut space_ctx, output: &mut b }.run().unwrap();
        let layers = [BlendLayer::new(&a, 0.6), BlendLayer::new(&b, 0.4)];
        let overrides = [BlendLayer::masked(&b, 0.5, upper.weights())];
        let additives = [BlendLayer::new(&a, 0.1)];
        BlendingJob { skeleton, layers: &layers, overrides: &overrides, additives: &additives, threshold: DEFAULT_BLEND_THRESHOLD, output: &mut out }.run().unwrap();
        // The same kind of blend by accumulation.
        reset_accumulator(&mut acc, &mut sums);
        for (clip, weight, mode) in [(&clips[index("Walk")], 0.6, AccumulateMode::Blend), (&clips[index("Run")], 0.4, AccumulateMode::Blend)] {
            SamplingAccumulateJob { skeleton, clip, time_seconds: frame as f32 / 60.0, loop_mode: LoopMode::Repeat, weight, joint_weights: Some(upper.weights()), mode, context: &mut acc_ctx, accumulator: &mut acc, weight_sums: &mut sums }.run().unwrap();
        }
        NormalizeAccumulatorJob { skeleton, weight_sums: &sums, threshold: DEFAULT_BLEND_THRESHOLD, accumulator: &mut acc }.run().unwrap();
        SamplingAccumulateJob { skeleton, clip: &clips[index("Wave")], time_seconds: 0.5, loop_mode: LoopMode::Repeat, weight: 0.3, joint_weights: None, mode: AccumulateMode::Additive, context: &mut acc_ctx, accumulator: &mut acc, weight_sums: &mut sums }.run().unwrap();
    }
    let allocations = ALLOCATIONS.load(Ordering::SeqCst) - before;
    assert_eq!(allocations, 0, "{allocations} allocations over 600 frames");
    assert!(total.translation.z > 5.0, "10 s of walking moved the root: {:?}", total.translation);
}

#[test]
fn state_machine_update_and_evaluate_allocate_nothing() {
    use tromotion_core::state_machine::*;
    let import = import_file::<GlamBackend>(support::demo_character(), &ImportOptions::default()).unwrap();
    let skeleton = &import.skeletons[0].skeleton;
    let clips: Vec<Clip> = import.clips.iter().map(|c| c.clip.clone()).collect();
    let text = std::fs::read_to_string(std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/demo/character.sm.ron")).unwrap();
    let exact = StateMachine::from_ron(&text, "character.sm.ron", skeleton, &clips).unwrap();
    // On compressed clips too (the plugin's default), the cubic Jump's
    // spline keys included, with the exact pose keys dropped.
    let mut compressed = exact.clone();
    compressed.compress_clips(skeleton, &CompressionSettings::default()).unwrap();
    compressed.drop_exact_tracks();
    assert!((0..compressed.clips().len()).all(|i| compressed.compressed_clip(i).is_some()), "every demo clip compresses");
    for (name, machine) in [("exact", &exact), ("compressed", &compressed)] {
        let mut instance = StateMachineInstance::new(machine);
        let mut context = StateMachineContext::new(machine, skeleton);
        let mut pose = skeleton.rest_pose().to_vec();
        let mut events = EventBuffer::with_capacity(64);
        let (speed, jump, waving) = (machine.variable_id("speed").unwrap(), machine.variable_id("jump").unwrap(), machine.variable_id("waving").unwrap());
        let mut transitions = 0;
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        for frame in 0..900 {
            events.clear();
            instance.set_by_id(speed, Value::Float(1.75 + 1.75 * (frame as f32 * 0.013).sin())).unwrap();
            if frame % 97 == 0 {
                instance.set_by_id(jump, Value::Trigger(true)).unwrap();
            }
            // Toggle quickly to interrupt cross-fades (frozen-pose path) as well.
            instance.set_by_id(waving, Value::Bool((frame / 7) % 2 == 0)).unwrap();
            instance.update(machine, skeleton, 1.0 / 60.0, &mut events);
            instance.evaluate(machine, skeleton, &mut context, &mut pose).unwrap();
            transitions += events.events().iter().filter(|e| matches!(e.kind, EventKind::TransitionStarted(_))).count();
        }
        let allocations = ALLOCATIONS.load(Ordering::SeqCst) - before;
        assert_eq!(allocations, 0, "{name}: {allocations} allocations over 900 frames");
        assert!(transitions > 50, "{name}: the run exercised transitions: {transitions}");
    }
}

#[test]
fn motion_matching_allocates_nothing_per_frame() {
    use std::sync::Arc;
    use tromotion_core::motion_matching::*;
    use tromotion_core::state_machine::*;
    let import = import_file::<GlamBackend>(support::demo_character(), &ImportOptions::default()).unwrap();
    let skeleton = &import.skeletons[0].skeleton;
    let clips: Vec<Clip> = import.clips.iter().map(|c| c.clip.clone()).collect();
    let (looped, database) = support::demo_locomotion(skeleton, &clips);
    let database = Arc::new(database);
    let mut controller = MotionMatchingController::new(skeleton, &database, &looped, MatcherSettings::default(), TrajectorySettings::default(), [0.0, 0.0], 0.0).unwrap();
    let text = r#"(
        variables: [(name: "vx", value: Float(0.0)), (name: "vz", value: Float(0.0))],
        layers: [(name: "base", initial: "Move", states: [
            (name: "Move", motion: MotionMatching((database: "locomotion", velocity_x: "vx", velocity_z: "vz"))),
        ])],
    )"#;
    let machine = StateMachine::from_ron_with_databases(text, "mm.sm.ron", skeleton, &clips, &[("locomotion", database.clone())]).unwrap();
    let mut instance = StateMachineInstance::new(&machine);
    let mut context = StateMachineContext::new(&machine, skeleton);
    let (vx, vz) = (machine.variable_id("vx").unwrap(), machine.variable_id("vz").unwrap());
    let mut pose = skeleton.rest_pose().to_vec();
    let mut events = EventBuffer::with_capacity(64);
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for frame in 0..900 {
        // Speed and direction changing all the time: searches and switches.
        let (speed, heading) = (1.75 + 1.75 * (frame as f32 * 0.011).sin(), frame as f32 * 0.004);
        let input = LocomotionInput { velocity_xz: [speed * heading.sin(), speed * heading.cos()], yaw_radians: heading };
        controller.update(skeleton, &database, &looped, input, 1.0 / 60.0, &mut pose).unwrap();
        events.clear();
        instance.set_by_id(vx, Value::Float(speed * heading.sin())).unwrap();
        instance.set_by_id(vz, Value::Float(speed * heading.cos())).unwrap();
        instance.update(&machine, skeleton, 1.0 / 60.0, &mut events);
        instance.evaluate(&machine, skeleton, &mut context, &mut pose).unwrap();
    }
    let allocations = ALLOCATIONS.load(Ordering::SeqCst) - before;
    assert_eq!(allocations, 0, "{allocations} allocations over 900 frames");
    assert!(controller.matcher.stats().switches > 5, "{:?}", controller.matcher.stats());
}
