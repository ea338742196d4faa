//! Headless `App` tests of the TroMotion plugin: binding, pose parity with the
//! core, gameplay variables, events and asset sharing. Root motion, sockets and
//! LOD are in `motion.rs`, hot reload in `hot_reload.rs`, third-party models in
//! `shared_assets.rs`.

mod common;

use bevy::prelude::*;
use common::*;
use std::sync::Arc;
use tromotion_bevy::core::state_machine::{StateMachineDefinition, Value, VariableError};
use tromotion_bevy::core::EventKind;
use tromotion_bevy::{AnimationEvent, AnimationEventMessage, StateMachineAsset, StateMachineErrorMessage, TroMotionPlugin, TroMotionSystems, WritebackMode};

const DEMO_MACHINE: &str = include_str!("../../assets/demo/character.sm.ron");

fn add_machine(app: &mut App, text: &str, path: &str) -> Handle<StateMachineAsset> {
    let definition = StateMachineDefinition::from_ron(text, path).unwrap_or_else(|e| panic!("{e}"));
    app.world_mut().resource_mut::<Assets<StateMachineAsset>>().add(StateMachineAsset::new(Arc::new(definition), path))
}

// ---------------------------------------------------------------- binding errors

#[test]
fn missing_skin_is_reported_once_and_never_binds() {
    let mut app = app();
    collect::<StateMachineErrorMessage>(&mut app);
    let c = spawn_demo(&mut app, Transform::default(), |a| a.skeleton = 3);
    run(&mut app, 60);
    let a = animator(&app, c);
    assert!(!a.is_bound());
    let error = a.error().expect("an error");
    assert!(error.contains("skin 3 does not exist"), "{error}");
    let messages = collected::<StateMachineErrorMessage>(&app);
    assert_eq!(messages.len(), 1, "reported once, not every frame: {messages:?}");
    assert_eq!(messages[0].entity, Some(c));
    assert!(messages[0].message.contains("skin 3"), "{:?}", messages[0]);
}

#[test]
fn machine_with_unknown_clip_is_reported_with_valid_names() {
    let mut app = app();
    collect::<StateMachineErrorMessage>(&mut app);
    let bad = DEMO_MACHINE.replace("(\"Walk\", 1.4)", "(\"Wlak\", 1.4)");
    let machine = add_machine(&mut app, &bad, "bad.sm.ron");
    let c = spawn_with_machine(&mut app, "demo/character.glb", machine, Transform::default(), |_| {});
    run(&mut app, 60);
    let a = animator(&app, c);
    assert!(!a.is_bound());
    let error = a.error().expect("an error").to_owned();
    assert!(error.contains("Wlak") && error.contains("Walk") && error.contains("Idle"), "{error}");
    let messages = collected::<StateMachineErrorMessage>(&app);
    assert_eq!(messages.len(), 1, "{messages:?}");
    assert_eq!(messages[0].path, "bad.sm.ron");
    assert!(messages[0].message.contains("Wlak"));
    // Setting variables on an unbound character queues them (no error yet).
    assert!(animator_mut(&mut app, c).set_float("speed", 1.0).is_ok());
}

// ---------------------------------------------------------------- pose parity

/// The character transform the core's root motion deltas produce from `start`.
fn integrate(start: Transform, deltas: &[tromotion_bevy::core::RootMotion]) -> Transform {
    let mut t = start;
    for d in deltas {
        t.translation += t.rotation * (t.scale * d.translation);
        t.rotation = (t.rotation * d.rotation).normalize();
    }
    t
}

#[test]
fn joint_transforms_match_the_core() {
    let mut app = app();
    let start = Transform::from_xyz(1.0, 0.0, -2.0).with_rotation(Quat::from_rotation_y(0.7));
    let fast = spawn_demo(&mut app, start, |a| a.writeback = WritebackMode::GlobalTransforms);
    let compat = spawn_demo(&mut app, start, |a| a.writeback = WritebackMode::Transforms);
    bind(&mut app, &[fast, compat]);
    for frame in 0..100 {
        let speed = match frame {
            10 => Some(1.4),
            45 => Some(3.0),
            80 => Some(0.6),
            _ => None,
        };
        if let Some(s) = speed {
            for c in [fast, compat] {
                animator_mut(&mut app, c).set_float("speed", s).unwrap();
            }
        }
        app.update();
    }
    for c in [fast, compat] {
        let frames = recorded(&app, c);
        assert_eq!(frames.len(), 101, "the bind frame plus 100");
        assert!(frames.iter().all(|f| f.dt.is_finite() && f.dt >= 0.0), "{frames:?}");
        let mut sim = CoreSim::demo();
        let mut deltas = Vec::new();
        for f in &frames {
            sim.set_float("speed", f.speed.unwrap());
            deltas.push(sim.step(f.dt));
        }
        let a = runtime(&app, c);
        let joints = a.joint_entities().to_vec();
        assert_eq!(joints.len(), sim.skeleton().joint_count());
        for (j, (got, want)) in a.model_matrices().iter().zip(sim.model()).enumerate() {
            assert_mat_eq(*got, *want, &format!("model matrix {j}"));
        }
        // Root motion moved the character exactly as the core's deltas say.
        let expected = integrate(start, &deltas);
        let actual = local(&app, c);
        assert!(actual.translation.distance(expected.translation) < 1e-3, "{actual:?} vs {expected:?}");
        assert!(actual.translation.distance(start.translation) > 1.0, "the character walked");
        let root = global(&app, c).to_matrix();
        let names = sim.skeleton().joint_names().to_vec();
        for (j, &e) in joints.iter().enumerate() {
            assert_mat_eq(global(&app, e).to_matrix(), root * sim.model()[j], &format!("{c} GlobalTransform of joint {}", names[j]));
            if c == compat {
                assert_mat_eq(local(&app, e).to_matrix(), pose_matrix(&sim.pose()[j]), &format!("Transform of joint {}", names[j]));
            }
        }
    }
}

#[test]
fn compressed_clips_play_within_the_bound_of_the_exact_core() {
    // The plugin's default.
    let settings = tromotion_bevy::core::compress::CompressionSettings::default();
    assert_eq!(TroMotionPlugin::default().compressed_clips, Some(settings));
    let mut app = app();
    let c = spawn_demo(&mut app, Transform::default(), |_| {});
    bind(&mut app, &[c]);
    // Bound at once on the exact clips, compressed in the background...
    let exact_machine = runtime(&app, c).state_machine().unwrap().clone();
    assert!(!exact_machine.uses_compressed_clips(), "the character binds before its clips are compressed");
    // ...and on the compressed machine from the next frame on, the exact pose keys freed.
    app.update();
    let machine = runtime(&app, c).state_machine().unwrap().clone();
    assert!(machine.uses_compressed_clips(), "the character moved to the compressed machine");
    let bytes = |m: &tromotion_bevy::core::state_machine::StateMachine| {
        m.clips().iter().map(|c| c.memory_bytes()).sum::<usize>() + m.compressed_clips().map(|c| c.memory_bytes()).sum::<usize>()
    };
    println!("clip memory: {} bytes exact, {} compressed", bytes(&exact_machine), bytes(&machine));
    assert!(bytes(&machine) < bytes(&exact_machine));
    assert!(!app.world().resource::<tromotion_bevy::MachineCache>().compression_pending());
    // Every clip is compressed, the cubic Jump too (its splines keep their Hermite keys).
    let exact: Vec<&str> = (0..machine.clips().len()).filter(|&i| machine.compressed_clip(i).is_none()).map(|i| machine.clips()[i].name()).collect();
    assert!(exact.is_empty(), "kept exact: {exact:?}");
    for frame in 0..120 {
        match frame {
            10 => animator_mut(&mut app, c).set_float("speed", 1.4).unwrap(),
            60 => animator_mut(&mut app, c).set_float("speed", 3.0).unwrap(),
            _ => {}
        }
        app.update();
    }
    // The same frames on the core with exact clips.
    let mut sim = CoreSim::demo_exact();
    for f in &recorded(&app, c) {
        sim.set_float("speed", f.speed.unwrap());
        sim.step(f.dt);
    }
    let mut worst = 0.0f32;
    for (got, want) in runtime(&app, c).model_matrices().iter().zip(sim.model()) {
        worst = worst.max(got.w_axis.truncate().distance(want.w_axis.truncate()));
    }
    // Joints sit inside their shells (the farthest skinned vertex, at least
    // 3 cm), so they move less than the points the bound holds for.
    assert!(worst <= 2.0 * settings.precision_m, "compressed playback is {worst} m from the exact core (precision {} m)", settings.precision_m);
    assert!(worst > 0.0, "the compressed machine gave exactly the exact pose: was it compressed at all?");
}

// ---------------------------------------------------------------- variables

#[test]
fn invalid_variables_are_rejected_once_bound() {
    let mut app = app();
    let c = spawn_demo(&mut app, Transform::default(), |a| {
        // Before binding everything is queued; unknown names only warn at bind.
        a.set_float("no_such_variable", 1.0).unwrap();
        a.set_float("speed", 1.0).unwrap();
        a.set_float("speed", 2.0).unwrap();
        a.set_bool("waving", true).unwrap();
        assert!(a.variable_id("speed").is_none(), "nothing resolved before binding");
        assert!(!a.is_bound());
    });
    bind(&mut app, &[c]);
    // Queued values were applied at bind (the last one wins).
    assert_eq!(runtime(&app, c).get("speed"), Some(Value::Float(2.0)));
    assert_eq!(runtime(&app, c).get("waving"), Some(Value::Bool(true)));
    let mut a = animator_mut(&mut app, c);
    match a.set_float("sped", 1.0) {
        Err(e @ VariableError::Unknown { .. }) => {
            let text = e.to_string();
            assert!(text.contains("sped") && text.contains("speed, jump, waving"), "{text}");
        }
        other => panic!("expected an unknown-variable error, got {other:?}"),
    }
    assert!(matches!(a.set_float("waving", 1.0), Err(VariableError::WrongType { .. })));
    assert!(matches!(a.set_float("speed", f32::NAN), Err(VariableError::NotFinite { .. })));
    assert!(a.set_trigger("speed").is_err());
    app.update();
    assert_eq!(runtime(&app, c).get("speed"), Some(Value::Float(2.0)), "failed sets change nothing");
    // By id, the per-frame way (applied at the next update).
    let mut a = animator_mut(&mut app, c);
    let id = a.variable_id("speed").unwrap();
    a.set_by_id(id, Value::Float(0.5)).unwrap();
    app.update();
    let a = runtime(&app, c);
    assert_eq!(a.get("speed"), Some(Value::Float(0.5)));
    let names: Vec<String> = a.variables().into_iter().map(|(n, _)| n).collect();
    assert_eq!(names, ["speed", "jump", "waving"]);
    assert_eq!(a.layer_count(), 2);
    assert_eq!(a.layer_name(1), Some("upper"));
}

#[derive(Resource)]
struct JumpScript {
    character: Entity,
    frames_bound: u32,
    jump_at: u32,
}

fn gameplay(mut script: ResMut<JumpScript>, mut animators: Query<&mut tromotion_bevy::TroMotionAnimator>) {
    let Ok(mut a) = animators.get_mut(script.character) else { return };
    if !a.is_bound() {
        return;
    }
    script.frames_bound += 1;
    if script.frames_bound == script.jump_at {
        a.set_trigger("jump").unwrap();
    }
}

#[test]
fn trigger_from_a_gameplay_system_changes_the_state() {
    let mut app = app();
    let c = spawn_demo(&mut app, Transform::default(), |a| a.set_float("speed", 1.4).unwrap());
    app.insert_resource(JumpScript { character: c, frames_bound: 0, jump_at: 20 });
    app.add_systems(Update, gameplay);
    bind(&mut app, &[c]);
    // `gameplay` counts frames from the first one it sees bound (the one after binding).
    let mut log: Vec<(u32, String, Option<(Option<String>, f32)>)> = Vec::new();
    for _ in 0..200 {
        app.update();
        let a = runtime(&app, c);
        let frame = app.world().resource::<JumpScript>().frames_bound;
        log.push((frame, a.current_state(0).unwrap().to_owned(), a.transition(0).map(|(f, p)| (f.map(str::to_owned), p))));
    }
    for (frame, state, transition) in &log {
        if *frame < 20 {
            assert_eq!(state, "Locomotion", "frame {frame}");
            assert!(transition.is_none(), "frame {frame}: {transition:?}");
        }
    }
    let jump_frames: Vec<_> = log.iter().filter(|(_, s, _)| s == "Jump").collect();
    assert_eq!(jump_frames.first().map(|l| l.0), Some(20), "Jump on the trigger's frame: {log:?}");
    // The inertialised transition from Locomotion shows progress, increasing,
    // then ends; no source state plays (only the decaying offset of its pose).
    let fading: Vec<f32> = jump_frames.iter().filter_map(|(_, _, t)| t.as_ref()).map(|(from, p)| {
        assert_eq!(from.as_deref(), None, "an inertialised transition evaluates only the destination");
        *p
    }).collect();
    assert!(fading.len() >= 6 && fading.len() <= 14, "0.2 s transition at 60 fps: {fading:?}");
    assert!(fading[0] > 0.0 && fading.windows(2).all(|w| w[1] > w[0]) && *fading.last().unwrap() < 1.0, "{fading:?}");
    // Jump (1.2 s, play once) ends, then back to Locomotion.
    let back = log.iter().position(|(f, s, _)| *f > 20 && s == "Locomotion").expect("back to Locomotion");
    let (frame, _, transition) = &log[back];
    assert!((80..=110).contains(frame), "back at frame {frame}");
    assert_eq!(transition.as_ref().and_then(|t| t.0.as_deref()), Some("Jump"));
    assert_eq!(log.last().unwrap().1, "Locomotion");
    assert_eq!(runtime(&app, c).get("jump"), Some(Value::Trigger(false)), "the transition consumed the trigger");
}

// ---------------------------------------------------------------- events

#[derive(Resource, Default)]
struct ObserverLog(Vec<(Entity, EventKind)>);

#[test]
fn events_arrive_once_through_messages_and_observers() {
    let mut app = app();
    collect::<AnimationEventMessage>(&mut app);
    app.init_resource::<ObserverLog>();
    let c = spawn_demo(&mut app, Transform::default(), |a| a.set_float("speed", 1.4).unwrap());
    // A second character whose events must not leak into the first's observer.
    let other = spawn_demo(&mut app, Transform::from_xyz(3.0, 0.0, 0.0), |a| a.set_trigger("jump").unwrap());
    app.world_mut().entity_mut(c).observe(|ev: On<AnimationEvent>, mut log: ResMut<ObserverLog>| {
        log.0.push((ev.event().entity, ev.event().kind.clone()));
    });
    bind(&mut app, &[c, other]);
    run(&mut app, 10);
    let jump_frame = recorded(&app, c).len();
    animator_mut(&mut app, c).set_trigger("jump").unwrap();
    run(&mut app, 150);

    let messages: Vec<EventKind> = collected::<AnimationEventMessage>(&app).into_iter().filter(|m| m.entity == c).map(|m| m.kind).collect();
    let observed = &app.world().resource::<ObserverLog>().0;
    assert!(observed.iter().all(|(e, _)| *e == c), "only this character's events reach its observer");
    let observed: Vec<EventKind> = observed.iter().map(|(_, k)| k.clone()).collect();
    let count = |list: &[EventKind], kind: &EventKind| list.iter().filter(|k| *k == kind).count();
    for list in [&messages, &observed] {
        assert_eq!(count(list, &EventKind::TransitionStarted("Locomotion->Jump".into())), 1, "{list:?}");
        assert_eq!(count(list, &EventKind::StateEntered("Jump".into())), 1, "{list:?}");
        assert_eq!(count(list, &EventKind::TransitionFinished("Locomotion->Jump".into())), 1, "{list:?}");
        assert_eq!(count(list, &EventKind::TransitionStarted("Jump->Locomotion".into())), 1, "{list:?}");
    }
    assert_eq!(messages, observed, "the same events, in the same order, through both paths");
    // And exactly the events the core fires for the same inputs.
    let mut sim = CoreSim::demo();
    let mut expected = Vec::new();
    for (i, f) in recorded(&app, c).iter().enumerate() {
        sim.set_float("speed", f.speed.unwrap());
        if i == jump_frame {
            sim.set_trigger("jump");
        }
        sim.step(f.dt);
        expected.extend(sim.character.events().events().iter().map(|e| e.kind.clone()));
    }
    assert_eq!(messages, expected);
    // Messages of the other character carry its entity.
    let theirs = collected::<AnimationEventMessage>(&app).into_iter().filter(|m| m.entity == other).count();
    assert!(theirs >= 2, "the other character jumped at bind: {theirs} events");
}

// ---------------------------------------------------------------- sharing

#[test]
fn characters_share_skeleton_and_compiled_machine() {
    let mut app = app();
    let a = spawn_demo(&mut app, Transform::default(), |_| {});
    let b = spawn_demo(&mut app, Transform::from_xyz(2.0, 0.0, 0.0), |_| {});
    // Same file, but another machine asset: shares the skeleton, not the machine.
    let separate = add_machine(&mut app, DEMO_MACHINE, "copy.sm.ron");
    let c = spawn_with_machine(&mut app, "demo/character.glb", separate, Transform::from_xyz(4.0, 0.0, 0.0), |_| {});
    bind(&mut app, &[a, b, c]);
    let (aa, ab, ac) = (runtime(&app, a), runtime(&app, b), runtime(&app, c));
    assert!(std::ptr::eq(aa.skeleton(), ab.skeleton()), "one skeleton for the glTF");
    assert!(std::ptr::eq(aa.skeleton(), ac.skeleton()));
    // The compiled machine owns its names: equal addresses mean one `Arc<StateMachine>`.
    let name_ptr = |x: &tromotion_bevy::TroMotionRuntime| x.layer_name(0).unwrap().as_ptr();
    assert_eq!(name_ptr(aa), name_ptr(ab), "one compiled machine for (machine, glTF, skin)");
    assert_ne!(name_ptr(aa), name_ptr(ac), "another machine asset compiles separately");
    // Each character still has its own scene instance and joints.
    let (ja, jb) = (aa.joint_entities(), ab.joint_entities());
    assert!(ja.iter().all(|e| !jb.contains(e)));
    assert_eq!(ja.len(), jb.len());
}

#[test]
fn messages_from_the_update_are_readable_in_post_update() {
    // A reader placed right after TroMotion's Events stage sees the frame's events.
    #[derive(Resource, Default)]
    struct Seen(usize);
    let mut app = app();
    app.init_resource::<Seen>();
    app.add_systems(PostUpdate, (|mut r: MessageReader<AnimationEventMessage>, mut s: ResMut<Seen>| s.0 += r.read().count()).after(TroMotionSystems::Events));
    let c = spawn_demo(&mut app, Transform::default(), |a| a.set_trigger("jump").unwrap());
    bind(&mut app, &[c]);
    assert!(app.world().resource::<Seen>().0 >= 2, "TransitionStarted and StateEntered on the bind frame");
}

// ---------------------------------------------------------------- Bind stage cost

/// Once every character is bound, no system of `TroMotionSystems::Bind`
/// runs: each is skipped by a run condition that reads a list, a message
/// cursor or an archetype, never the bound characters. Counted from the
/// systems' last-run ticks over 20 frames, with 8 bound characters, two of
/// them with IK whose targets gameplay changes every frame; the update (the
/// control) runs every frame. A new character, or a rig source replaced in
/// place, makes the binding systems run again, then stop.
#[test]
fn bind_stage_runs_nothing_once_bound() {
    use bevy::ecs::system::IntoSystem;
    use tromotion_bevy::core::ik::rig::RawIkRig;
    use tromotion_bevy::TroMotionIk;
    let mut app = app();
    let arm = r#"(chains: [TwoBone(name: "arm", start: "upper_arm.L", mid: "forearm.L", end: "hand.L", pole: (0.0, 0.0, -1.0))])"#;
    let characters: Vec<Entity> = (0..8).map(|i| spawn_demo(&mut app, Transform::from_xyz(i as f32, 0.0, 0.0), |a| a.set_float("speed", 1.4).unwrap())).collect();
    for &c in &characters[..2] {
        app.world_mut().entity_mut(c).insert(TroMotionIk::from_raw(RawIkRig::from_ron(arm, "arm").unwrap()));
    }
    app.add_systems(Update, |mut iks: Query<&mut TroMotionIk>, time: Res<Time>| {
        for mut ik in &mut iks {
            if let Some(id) = ik.chain_id("arm") {
                ik.set_target(id, Vec3::new(0.3, 1.0 + time.elapsed_secs().sin() * 0.1, 0.2), 1.0);
            }
        }
    });
    bind(&mut app, &characters);
    run(&mut app, 5);
    assert!(characters[..2].iter().all(|&c| app.world().get::<TroMotionIk>(c).unwrap().is_bound()));
    fn id<M>(system: impl IntoSystem<(), (), M>) -> std::any::TypeId {
        use bevy::ecs::system::System;
        IntoSystem::into_system(system).system_type()
    }
    let bind_systems = [
        ("reload_state_machines", id(tromotion_bevy::reload_state_machines)),
        ("bind_characters", id(tromotion_bevy::bind_characters)),
        ("refresh_sockets", id(tromotion_bevy::refresh_sockets)),
        ("bind_ik", id(tromotion_bevy::bind_ik)),
    ];
    let update = id(tromotion_bevy::update_characters);
    // (system, last run) of every system of interest in PostUpdate.
    let ticks = |app: &App| -> Vec<(&'static str, bevy::ecs::change_detection::Tick)> {
        let schedules = app.world().resource::<bevy::ecs::schedule::Schedules>();
        let schedule = schedules.get(PostUpdate).expect("PostUpdate");
        let mut out = Vec::new();
        for (_, system) in schedule.systems().expect("initialised") {
            let ty = system.system_type();
            if let Some((name, _)) = bind_systems.iter().find(|(_, t)| *t == ty) {
                out.push((*name, system.get_last_run()));
            } else if ty == update {
                out.push(("update_characters", system.get_last_run()));
            }
        }
        out
    };
    let ran = |before: &[(&'static str, bevy::ecs::change_detection::Tick)], after: &[(&'static str, bevy::ecs::change_detection::Tick)]| -> Vec<&'static str> {
        before.iter().zip(after).filter(|(a, b)| a.1 != b.1).map(|(a, _)| a.0).collect()
    };
    let before = ticks(&app);
    assert_eq!(before.len(), 6, "every Bind system (refresh_sockets twice) and the update found: {before:?}");
    for _ in 0..20 {
        let start = ticks(&app);
        app.update();
        assert_eq!(ran(&start, &ticks(&app)), ["update_characters"], "only the update runs once everything is bound");
    }
    // A new character binds (the binding systems run), then nothing again.
    let late = spawn_demo(&mut app, Transform::from_xyz(-2.0, 0.0, 0.0), |_| {});
    let start = ticks(&app);
    bind(&mut app, &[late]);
    assert!(ran(&start, &ticks(&app)).contains(&"bind_characters"));
    run(&mut app, 3);
    let start = ticks(&app);
    run(&mut app, 5);
    assert_eq!(ran(&start, &ticks(&app)), ["update_characters"]);
    // A respawned scene (Bevy spawns a new instance, e.g. after a glTF
    // reload) binds again to the new joint entities, then nothing.
    let old_joints = runtime(&app, characters[3]).joint_entities().to_vec();
    app.world_mut().get_mut::<bevy::world_serialization::WorldAssetRoot>(characters[3]).unwrap().set_changed();
    for _ in 0..60 {
        app.update();
        if app.world().get::<tromotion_bevy::TroMotionRuntime>(characters[3]).is_some_and(|r| r.joint_entities() != old_joints) {
            break;
        }
    }
    let new_joints = runtime(&app, characters[3]).joint_entities().to_vec();
    assert!(new_joints.iter().all(|j| !old_joints.contains(j)), "bound to the respawned joints");
    assert!(old_joints.iter().all(|&j| app.world().get_entity(j).is_err()), "the old instance is gone");
    run(&mut app, 3);
    let start = ticks(&app);
    run(&mut app, 5);
    assert_eq!(ran(&start, &ticks(&app)), ["update_characters"]);
    // A rig replaced in place is bound again (bind_ik runs), then nothing.
    let old_rig = app.world().get::<TroMotionIk>(characters[0]).unwrap().rig().map(|r| r as *const _);
    let other = arm.replace("upper_arm.L", "upper_arm.R").replace("forearm.L", "forearm.R").replace("hand.L", "hand.R");
    app.world_mut().get_mut::<TroMotionIk>(characters[0]).unwrap().rig = tromotion_bevy::IkRigSource::Raw(Arc::new(RawIkRig::from_ron(&other, "arm").unwrap()));
    let start = ticks(&app);
    run(&mut app, 3);
    assert!(ran(&start, &ticks(&app)).contains(&"bind_ik"));
    let new_rig = app.world().get::<TroMotionIk>(characters[0]).unwrap().rig().map(|r| r as *const _);
    assert!(new_rig.is_some() && new_rig != old_rig, "the new rig is bound");
    run(&mut app, 2);
    let start = ticks(&app);
    run(&mut app, 5);
    assert_eq!(ran(&start, &ticks(&app)), ["update_characters"]);
}
