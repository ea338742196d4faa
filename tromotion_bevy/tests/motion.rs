//! Root motion, sockets (children of joints in fast mode) and animation LOD.

mod common;

use bevy::prelude::*;
use common::*;
use std::f32::consts::FRAC_PI_2;
use tromotion_bevy::{AnimationLod, ParkedTransform, RootMotionDelta, RootMotionMessage, RootMotionTarget, Socket, TroMotionAnimator, WritebackMode};

/// Walking, with joint `GlobalTransform`s written (the tests below check them).
fn walking(a: &mut TroMotionAnimator) {
    a.set_float("speed", 1.4).unwrap();
    a.writeback = WritebackMode::GlobalTransforms;
}

/// Every joint's `GlobalTransform` is `character global × model[j]`.
fn assert_joints_follow(app: &App, c: Entity, what: &str) {
    let a = runtime(app, c);
    let root = global(app, c).to_matrix();
    for (j, (&e, m)) in a.joint_entities().iter().zip(a.model_matrices()).enumerate() {
        assert_mat_eq(global(app, e).to_matrix(), root * *m, &format!("{what}: joint {j}"));
    }
}

// ---------------------------------------------------------------- root motion

#[test]
fn root_motion_moves_the_character_along_its_forward() {
    let mut app = app();
    collect::<RootMotionMessage>(&mut app);
    let idle = spawn_demo(&mut app, Transform::from_xyz(0.0, 0.0, -5.0), |_| {});
    let straight = spawn_demo(&mut app, Transform::default(), walking);
    let turned_start = Transform::from_xyz(5.0, 0.0, 0.0).with_rotation(Quat::from_rotation_y(FRAC_PI_2));
    let turned = spawn_demo(&mut app, turned_start, walking);
    let report_start = Transform::from_xyz(-5.0, 0.0, 0.0);
    let reported = spawn_demo(&mut app, report_start, |a| {
        walking(a);
        a.root_motion = RootMotionTarget::Report;
    });
    app.world_mut().entity_mut(reported).insert(RootMotionDelta::default());
    bind(&mut app, &[idle, straight, turned, reported]);
    let before = [straight, turned].map(|c| local(&app, c).translation);
    let frames = 120; // 2 s at 60 fps
    run(&mut app, frames);
    let seconds = recorded(&app, straight)[1..].iter().map(|f| f.dt).sum::<f32>();
    assert!((seconds - 2.0).abs() < 1e-3, "{seconds}");

    // Walking at 1.4 m/s along +Z (the character's forward).
    let moved = local(&app, straight).translation - before[0];
    assert!((moved.z / seconds - 1.4).abs() < 0.07, "speed {} m/s ({moved})", moved.z / seconds);
    assert!(moved.x.abs() < 0.02 && moved.y.abs() < 1e-5, "{moved}");
    assert!(local(&app, straight).rotation.angle_between(Quat::IDENTITY) < 1e-3, "no turning");
    // Rotated 90° about Y: its forward is +X.
    let moved_turned = local(&app, turned).translation - before[1];
    assert!((moved_turned.x - moved.z).abs() < 1e-3 && moved_turned.z.abs() < 0.02, "{moved_turned} vs {moved}");
    assert!(local(&app, turned).rotation.angle_between(turned_start.rotation) < 1e-3);
    // Idle has no root motion.
    assert!(local(&app, idle).translation.distance(Vec3::new(0.0, 0.0, -5.0)) < 1e-4);

    // Report only: the Transform stays, the deltas arrive as messages.
    assert_eq!(local(&app, reported), report_start);
    let messages = collected::<RootMotionMessage>(&app);
    let reported_msgs: Vec<_> = messages.iter().filter(|m| m.entity == reported).collect();
    // One per updated frame with motion: the bind frame counts unless it was the
    // app's first update (ManualDuration's first delta is 0).
    let moving_frames = recorded(&app, reported).iter().filter(|f| f.dt > 0.0).count();
    assert!(moving_frames == frames || moving_frames == frames + 1);
    assert_eq!(reported_msgs.len(), moving_frames);
    let sum: Vec3 = reported_msgs.iter().map(|m| m.delta.translation).sum();
    let total_straight = local(&app, straight).translation;
    assert!(sum.distance(total_straight) < 1e-3, "reported {sum} vs applied {total_straight}");
    let last = reported_msgs.last().unwrap().delta;
    let component = app.world().get::<RootMotionDelta>(reported).unwrap().0;
    assert_eq!(component.translation, last.translation);
    assert!(last.translation.z > 0.0);
    // Moved characters report too; the idle one sends nothing.
    assert!(messages.iter().any(|m| m.entity == straight));
    assert!(!messages.iter().any(|m| m.entity == idle));
    // Joints follow the moved character in fast mode.
    assert_joints_follow(&app, turned, "turned walker");
}

// ---------------------------------------------------------------- sockets

#[test]
fn children_of_joints_follow_in_fast_mode() {
    let mut app = app();
    let c = spawn_demo(&mut app, Transform::from_xyz(0.5, 0.0, 1.0).with_rotation(Quat::from_rotation_y(-0.6)), walking);
    bind(&mut app, &[c]);
    assert_eq!(animator(&app, c).writeback, WritebackMode::GlobalTransforms);
    assert_eq!(WritebackMode::default(), WritebackMode::SkinMatrices, "the default is the direct skin-uniform path");
    run(&mut app, 5);
    let hand = joint_entity(&app, c, "hand.R");
    let grip = Transform::from_xyz(0.0, 0.12, 0.03).with_rotation(Quat::from_rotation_x(0.4));
    let tip = Transform::from_xyz(0.0, 0.9, 0.0).with_scale(Vec3::splat(0.5));
    let sword = app.world_mut().spawn((grip, ChildOf(hand))).id();
    let sword_tip = app.world_mut().spawn((tip, ChildOf(sword))).id();
    // A marked joint without children keeps its Transform in sync as well.
    let head = joint_entity(&app, c, "head");
    app.world_mut().entity_mut(head).insert(Socket);
    let (hand_j, head_j) = {
        let s = runtime(&app, c).skeleton();
        (s.joint_index("hand.R").unwrap(), s.joint_index("head").unwrap())
    };
    let mut hand_positions = Vec::new();
    for frame in 0..40 {
        app.update();
        if frame == 0 {
            continue; // the sockets are detected during this frame's update
        }
        let hand_global = global(&app, hand);
        assert_mat_eq(global(&app, sword).to_matrix(), (hand_global * grip).to_matrix(), &format!("frame {frame}: sword"));
        assert_mat_eq(global(&app, sword_tip).to_matrix(), (hand_global * grip * tip).to_matrix(), &format!("frame {frame}: sword tip"));
        let a = runtime(&app, c);
        let pose = a.local_pose();
        assert_mat_eq(local(&app, hand).to_matrix(), pose_matrix(&pose[hand_j]), "hand Transform");
        assert_mat_eq(local(&app, head).to_matrix(), pose_matrix(&pose[head_j]), "head Transform");
        assert_joints_follow(&app, c, &format!("frame {frame}"));
        hand_positions.push(hand_global.translation());
    }
    assert!(hand_positions.windows(2).any(|w| w[0].distance(w[1]) > 1e-3), "the hand moved");
}

#[test]
fn skin_matrices_mode_parks_the_skeleton_and_still_feeds_sockets() {
    let mut app = app();
    let c = spawn_demo(&mut app, Transform::from_xyz(0.5, 0.0, 1.0).with_rotation(Quat::from_rotation_y(-0.6)), |a| {
        walking(a);
        a.writeback = WritebackMode::SkinMatrices;
    });
    bind(&mut app, &[c]);
    run(&mut app, 3);
    let hand = joint_entity(&app, c, "hand.R");
    let foot = joint_entity(&app, c, "foot.L");
    let grip = Transform::from_xyz(0.0, 0.12, 0.03).with_rotation(Quat::from_rotation_x(0.4));
    let sword = app.world_mut().spawn((grip, ChildOf(hand))).id();
    let (skeleton, joints) = {
        let a = runtime(&app, c);
        (a.skeleton().clone(), a.joint_entities().to_vec())
    };
    let roots: Vec<Entity> = (0..joints.len()).filter(|&j| skeleton.parent(j).is_none()).map(|j| joints[j]).collect();
    assert!(!roots.is_empty());
    for &r in &roots {
        assert!(app.world().get::<Transform>(r).is_none(), "top-level skeleton node keeps no Transform while parked");
        assert!(app.world().get::<ParkedTransform>(r).is_some());
    }
    let foot_before = global(&app, foot);
    let start = local(&app, c).translation;
    let hand_j = skeleton.joint_index("hand.R").unwrap();
    let mut skins = Vec::new();
    for frame in 0..30 {
        app.update();
        let a = runtime(&app, c);
        let root = global(&app, c).to_matrix();
        let model = a.model_matrices();
        let world = world_skinning(&app, c).expect("skin matrices in this mode");
        for j in 0..skeleton.joint_count() {
            assert_mat_eq(world[j], root * model[j] * skeleton.inverse_bind_matrices()[j], &format!("frame {frame}: skin matrix {j}"));
        }
        skins.push(world[hand_j]);
        if frame > 0 {
            // The sword hangs on a socket: TroMotion propagates it.
            assert_mat_eq(global(&app, sword).to_matrix(), root * model[hand_j] * grip.to_matrix(), &format!("frame {frame}: sword"));
        }
    }
    assert!(local(&app, c).translation.distance(start) > 0.3, "the character walked");
    assert_eq!(global(&app, foot), foot_before, "Bevy no longer propagates ordinary joints");
    assert!(skins.windows(2).any(|w| mat_diff(w[0], w[1]) > 1e-3), "the skin matrices animate");
    // Back to the default mode: Transforms return and the joints follow again.
    animator_mut(&mut app, c).writeback = WritebackMode::GlobalTransforms;
    run(&mut app, 2);
    for &r in &roots {
        assert!(app.world().get::<Transform>(r).is_some());
        assert!(app.world().get::<ParkedTransform>(r).is_none());
    }
    assert!(world_skinning(&app, c).is_none());
    assert_joints_follow(&app, c, "after leaving SkinMatrices");
}

// ---------------------------------------------------------------- LOD

#[test]
fn lod_interval_updates_every_third_frame_and_catches_up() {
    let mut app = app();
    let full = spawn_demo(&mut app, Transform::default(), walking);
    let lod = spawn_demo(&mut app, Transform::default(), walking);
    app.world_mut().entity_mut(lod).insert(AnimationLod { interval: 3, paused: false });
    bind(&mut app, &[full, lod]);
    assert_eq!(recorded(&app, full).len(), recorded(&app, lod).len(), "bound on the same frame");
    assert_eq!(recorded(&app, full).len(), 1);
    let model = |app: &App, c: Entity| runtime(app, c).model_matrices().to_vec();
    let mut last = model(&app, lod);
    let mut updates = Vec::new();
    for frame in 1..=30 {
        app.update();
        let now = model(&app, lod);
        updates.push(now.iter().zip(&last).any(|(a, b)| mat_diff(*a, *b) > 1e-6));
        last = now;
        if frame % 3 == 0 {
            for (j, (a, b)) in model(&app, lod).iter().zip(model(&app, full)).enumerate() {
                assert_mat_eq(*a, b, &format!("frame {frame}: joint {j}"));
            }
            let (tl, tf) = (local(&app, lod), local(&app, full));
            assert!(tl.translation.distance(tf.translation) < EPS, "frame {frame}: {tl:?} vs {tf:?}");
            assert_joints_follow(&app, lod, &format!("frame {frame}"));
            for (&a, &b) in runtime(&app, lod).joint_entities().iter().zip(runtime(&app, full).joint_entities()) {
                assert_mat_eq(global(&app, a).to_matrix(), global(&app, b).to_matrix(), "same world pose");
            }
        }
    }
    let expected: Vec<bool> = (1..=30).map(|f| f % 3 == 0).collect();
    assert_eq!(updates, expected, "updates on every third frame only");
}

#[test]
fn paused_lod_and_paused_animator_hold_the_pose() {
    let mut app = app();
    let by_lod = spawn_demo(&mut app, Transform::default(), walking);
    let by_flag = spawn_demo(&mut app, Transform::from_xyz(2.0, 0.0, 0.0), walking);
    app.world_mut().entity_mut(by_lod).insert(AnimationLod::default());
    bind(&mut app, &[by_lod, by_flag]);
    run(&mut app, 10);
    app.world_mut().get_mut::<AnimationLod>(by_lod).unwrap().paused = true;
    animator_mut(&mut app, by_flag).paused = true;
    let snapshot = |app: &App, c: Entity| (runtime(app, c).model_matrices().to_vec(), local(app, c), global(app, joint_entity(app, c, "hand.R")));
    let held = [by_lod, by_flag].map(|c| snapshot(&app, c));
    run(&mut app, 30);
    for (c, (model, t, hand)) in [by_lod, by_flag].into_iter().zip(held) {
        let (model2, t2, hand2) = snapshot(&app, c);
        assert_eq!(model, model2, "{c}: pose held");
        assert_eq!(t, t2, "{c}: no root motion while paused");
        assert_mat_eq(hand.to_matrix(), hand2.to_matrix(), "joint held");
        assert_joints_follow(&app, c, "paused");
    }
    // Resuming continues from the held pose: no catch-up jump.
    app.world_mut().get_mut::<AnimationLod>(by_lod).unwrap().paused = false;
    animator_mut(&mut app, by_flag).paused = false;
    let before = [by_lod, by_flag].map(|c| local(&app, c).translation);
    app.update();
    for (c, b) in [by_lod, by_flag].into_iter().zip(before) {
        let step = local(&app, c).translation.distance(b);
        assert!(step > 0.0 && step < 0.05, "{c}: one frame of walking, not 30: {step}");
    }
}

/// Gameplay moving a character on frames where its animation does not update
/// (LOD skip, paused): Bevy re-propagates the joints from their (stale) local
/// `Transform`s, so fast mode must rewrite the joint `GlobalTransform`s anyway.
#[test]
fn joints_follow_a_moved_character_between_animation_updates() {
    let mut app = app();
    let lod = spawn_demo(&mut app, Transform::default(), walking);
    app.world_mut().entity_mut(lod).insert(AnimationLod { interval: 4, paused: false });
    let paused = spawn_demo(&mut app, Transform::from_xyz(3.0, 0.0, 0.0), walking);
    bind(&mut app, &[lod, paused]);
    run(&mut app, 6);
    animator_mut(&mut app, paused).paused = true;
    for frame in 0..12 {
        for c in [lod, paused] {
            let mut t = app.world_mut().get_mut::<Transform>(c).unwrap();
            t.translation.x += 0.1;
            t.rotation *= Quat::from_rotation_y(0.05);
        }
        app.update();
        assert_joints_follow(&app, lod, &format!("LOD character, frame {frame}"));
        assert_joints_follow(&app, paused, &format!("paused character, frame {frame}"));
    }
}

// ---------------------------------------------------------------- retargeting

/// A character retargeted from its own glTF (the identity retarget) moves
/// exactly like the same character without retargeting.
#[test]
fn identity_retarget_matches_the_plain_character() {
    let mut app = app();
    let source: Handle<tromotion_bevy::TroMotionGltf> = app.world().resource::<AssetServer>().load("demo/character.glb");
    let plain = spawn_demo(&mut app, Transform::default(), walking);
    let retargeted = spawn_demo(&mut app, Transform::default(), |a| {
        walking(a);
        a.retarget_from = Some(tromotion_bevy::RetargetSource { gltf: source.clone(), skeleton: 0, align_bone_directions: false });
    });
    bind(&mut app, &[plain, retargeted]);
    for frame in 0..40 {
        app.update();
        let (a, b) = (runtime(&app, plain).model_matrices(), runtime(&app, retargeted).model_matrices());
        for (j, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(mat_diff(*x, *y) < 1e-5, "frame {frame}, joint {j}: {x:?} vs {y:?}");
        }
    }
    assert!(local(&app, retargeted).translation.distance(local(&app, plain).translation) < 1e-4);
}

/// The generated robot (`assets/demo/robot.glb`: Unreal-style joint names,
/// three spine bones, bones along ±X, legs 29 % longer, no clips of its own)
/// plays the demo's machine and clips through `with_retarget_from`: it binds,
/// walks (its root motion the demo's scaled by the hip scale, along +Z),
/// jumps and returns to "Locomotion", its joints moving and finite.
#[test]
fn the_generated_robot_plays_the_demo_machine_through_retargeting() {
    let mut app = app();
    let server = app.world().resource::<AssetServer>().clone();
    let demo_gltf: Handle<tromotion_bevy::TroMotionGltf> = server.load("demo/character.glb");
    let robot_animator = TroMotionAnimator::new(server.load("demo/robot.glb"), server.load("demo/character.sm.ron")).with_retarget_from(demo_gltf, 0);
    let scene = server.load(bevy::gltf::GltfAssetLabel::Scene(0).from_asset("demo/robot.glb"));
    let start = Transform::from_xyz(1.5, 0.0, 0.0);
    let robot = app.world_mut().spawn((bevy::world_serialization::WorldAssetRoot(scene), robot_animator, start, Recorded::default())).id();
    let demo = spawn_demo(&mut app, Transform::default(), |_| {});
    bind(&mut app, &[robot, demo]);
    assert_eq!(animator(&app, robot).error(), None);
    assert_eq!(runtime(&app, robot).skeleton().joint_names()[1], "root");
    assert_eq!(runtime(&app, robot).current_state(0), Some("Locomotion"));
    for c in [robot, demo] {
        walking(&mut animator_mut(&mut app, c));
    }
    let mut frames = Vec::new();
    for frame in 0..=35 {
        app.update();
        let model = runtime(&app, robot).model_matrices().to_vec();
        assert!(model.iter().all(|m| m.is_finite()), "frame {frame}: non-finite joint matrix");
        frames.push(model);
    }
    assert_eq!(runtime(&app, robot).current_state(0), Some("Locomotion"));
    let skeleton = runtime(&app, robot).skeleton().clone();
    let moving: Vec<&str> = (0..skeleton.joint_count()).filter(|&j| mat_diff(frames[5][j], frames[35][j]) > 1e-2).map(|j| skeleton.joint_names()[j].as_str()).collect();
    for joint in ["pelvis", "thigh_l", "calf_r", "foot_l", "upperarm_l", "lowerarm_r", "spine_03"] {
        assert!(moving.contains(&joint), "{joint} does not animate; moving: {moving:?}");
    }
    // `spine_02` (no demo counterpart) keeps its rest pose.
    let spine_02 = skeleton.joint_index("spine_02").unwrap();
    assert_eq!(runtime(&app, robot).local_pose()[spine_02].rotation, skeleton.rest_pose()[spine_02].rotation);
    // Root motion: along +Z, the demo's distance times the hip scale (legs
    // 1.135 m vs 0.890 m from the upper legs to the balls of the feet).
    let (moved, moved_demo) = (local(&app, robot).translation - start.translation, local(&app, demo).translation);
    let ratio = moved.z / moved_demo.z;
    println!("robot walked {moved} in 36 frames, the demo {moved_demo}: ratio {ratio:.4}");
    assert!(moved.z > 0.5 && (ratio - 1.135 / 0.890).abs() < 0.01, "{moved} vs {moved_demo}");
    assert!(moved.x.abs() < 0.02 && moved.y.abs() < 1e-5, "{moved}");
    assert_joints_follow(&app, robot, "walking robot");
    // Jump and back to locomotion.
    animator_mut(&mut app, robot).set_trigger("jump").unwrap();
    run(&mut app, 20);
    assert_eq!(runtime(&app, robot).current_state(0), Some("Jump"));
    run(&mut app, 120);
    assert_eq!(runtime(&app, robot).current_state(0), Some("Locomotion"));
    assert!(runtime(&app, robot).model_matrices().iter().all(|m| m.is_finite()));
}

/// SkinMatrices mode writes its skin matrices on the bind frame even when the
/// character never updates (paused), and removing the animator gives the
/// skeleton its `Transform`s back.
#[test]
fn skin_matrices_mode_writes_when_paused_and_unparks_on_removal() {
    let mut app = app();
    let c = spawn_demo(&mut app, Transform::from_xyz(3.0, 0.0, -1.0), |a| {
        a.writeback = WritebackMode::SkinMatrices;
        a.paused = true;
    });
    bind(&mut app, &[c]);
    run(&mut app, 2);
    let a = runtime(&app, c);
    let (skeleton, model) = (a.skeleton().clone(), a.model_matrices().to_vec());
    let root = global(&app, c).to_matrix();
    let world = world_skinning(&app, c).expect("parked").to_vec();
    for j in 0..skeleton.joint_count() {
        assert_mat_eq(world[j], root * model[j] * skeleton.inverse_bind_matrices()[j], &format!("paused: skin matrix {j}"));
    }
    let tops: Vec<Entity> = a.joint_entities().iter().enumerate().filter(|(j, _)| skeleton.parent(*j).is_none()).map(|(_, &e)| e).collect();
    assert!(tops.iter().all(|&e| app.world().get::<ParkedTransform>(e).is_some()));
    app.world_mut().entity_mut(c).remove::<TroMotionAnimator>();
    run(&mut app, 1);
    for &e in &tops {
        assert!(app.world().get::<Transform>(e).is_some(), "Transform restored");
        assert!(app.world().get::<ParkedTransform>(e).is_none());
    }
}
