//! bevy_animation's side of the benchmark: one shared `AnimationGraph`
//! (Idle/Walk/Run weighted like the 1D blend space, Jump cross-faded by
//! hand, Wave masked to the upper body) and the systems that attach and drive
//! the players with the same variable schedule as TroMotion's side.

use crate::{Agent, DemoGltf, JUMP_IN, JUMP_OUT, LOCO_SPEEDS};
use bevy::animation::graph::{AnimationGraph, AnimationGraphHandle, AnimationNodeIndex};
use bevy::animation::{AnimationClip, AnimationPlayer, AnimationTargetId, RepeatAnimation};
use bevy::gltf::Gltf;
use bevy::prelude::*;

/// On a Bevy `AnimationPlayer` entity: its character root and jump state.
#[derive(Component)]
pub(crate) struct BevyDriven {
    root: Entity,
    /// Seconds into the current jump (None: not jumping).
    jump_time: Option<f32>,
    /// The Wave layer's weight (0..1).
    wave: f32,
}

/// The Bevy animation graph shared by every character.
#[derive(Resource)]
pub(crate) struct BevyGraph {
    handle: Handle<AnimationGraph>,
    /// Idle, Walk, Run, Jump, Wave (masked to the upper body).
    nodes: [AnimationNodeIndex; 5],
    jump_duration: f32,
    /// Set once the lower-body targets are in mask group 0 (Wave excludes it).
    masked: bool,
}


/// Builds the shared graph once the glTF (and its clips) are loaded.
pub(crate) fn build_bevy_graph(mut commands: Commands, graph: Option<Res<BevyGraph>>, gltf: Res<DemoGltf>, gltfs: Res<Assets<Gltf>>, clips: Res<Assets<AnimationClip>>, mut graphs: ResMut<Assets<AnimationGraph>>) {
    if graph.is_some() {
        return;
    }
    let Some(gltf) = gltfs.get(&gltf.0) else { return };
    let names = ["Idle", "Walk", "Run", "Jump", "Wave"];
    let Some(handles) = names.iter().map(|n| gltf.named_animations.get(*n).cloned()).collect::<Option<Vec<_>>>() else {
        panic!("the demo glTF lacks one of {names:?}: has {:?}", gltf.named_animations.keys().collect::<Vec<_>>());
    };
    let Some(jump) = clips.get(&handles[3]) else { return };
    let jump_duration = jump.duration();
    let mut g = AnimationGraph::new();
    let root = g.root;
    let mut nodes: Vec<AnimationNodeIndex> = handles[..4].iter().map(|h| g.add_clip(h.clone(), 1.0, root)).collect();
    // Wave leaves out mask group 0 (the lower body, filled in by `attach_bevy_players`).
    nodes.push(g.add_clip_with_mask(handles[4].clone(), 1, 1.0, root));
    commands.insert_resource(BevyGraph { handle: graphs.add(g), nodes: [nodes[0], nodes[1], nodes[2], nodes[3], nodes[4]], jump_duration, masked: false });
}

/// Gives each new `AnimationPlayer` the graph, starts the locomotion loops and
/// links it to its character root.
pub(crate) fn attach_bevy_players(
    mut commands: Commands,
    graph: Option<ResMut<BevyGraph>>,
    mut graphs: ResMut<Assets<AnimationGraph>>,
    mut players: Query<(Entity, &mut AnimationPlayer), Without<AnimationGraphHandle>>,
    parents: Query<&ChildOf>,
    children: Query<&Children>,
    targets: Query<(Option<&Name>, &AnimationTargetId)>,
    agents: Query<(), With<Agent>>,
) {
    let Some(mut graph) = graph else { return };
    for (entity, mut player) in &mut players {
        let Some(root) = std::iter::once(entity).chain(parents.iter_ancestors(entity)).find(|e| agents.contains(*e)) else { continue };
        if !graph.masked {
            // The machine's "UpperBody" mask is the joint "spine" and its
            // descendants; every other animated node goes to group 0.
            graph.masked = true;
            let spine = children.iter_descendants(root).find(|e| targets.get(*e).is_ok_and(|(n, _)| n.is_some_and(|n| n.as_str() == "spine")));
            let upper: Vec<Entity> = spine.map(|s| std::iter::once(s).chain(children.iter_descendants(s)).collect()).unwrap_or_default();
            if upper.is_empty() {
                eprintln!("bench_bevy: no 'spine' joint found; bevy's Wave is not masked");
            }
            let handle = graph.handle.clone();
            if let Some(mut g) = graphs.get_mut(&handle) {
                let mut lower = 0;
                for e in children.iter_descendants(root) {
                    if let Ok((_, id)) = targets.get(e) {
                        if !upper.contains(&e) {
                            g.add_target_to_mask_group(*id, 0);
                            lower += 1;
                        }
                    }
                }
                println!("bevy: Wave masked to {} upper-body targets ({lower} lower-body targets in mask group 0)", upper.len());
            }
        }
        for &node in &graph.nodes[..3] {
            player.play(node).repeat().set_weight(0.0);
        }
        commands.entity(entity).insert((AnimationGraphHandle(graph.handle.clone()), BevyDriven { root, jump_time: None, wave: 0.0 }));
    }
}

pub(crate) fn smooth(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Bevy's side of the schedule: blend-space weights for Idle/Walk/Run, and a
/// cross-fade to Jump and back.
///
/// `AnimationTransitions` fades out one "main" animation, so it cannot fade a
/// three-clip blend into Jump and back; the cross-fade is done here on the
/// active-animation weights instead (the same per-frame weight writes its
/// `advance_transitions` system does).
pub(crate) fn drive_bevy(time: Res<Time>, graph: Option<Res<BevyGraph>>, agents: Query<&Agent>, mut players: Query<(&mut BevyDriven, &mut AnimationPlayer)>) {
    let Some(graph) = graph else { return };
    let dt = time.delta_secs();
    players.par_iter_mut().for_each(|(mut driven, mut player)| {
        let Ok(agent) = agents.get(driven.root) else { return };
        let [idle, walk, run, jump, wave] = graph.nodes;
        // Wave: fades in over 0.3 s and out over 0.4 s (as in the machine). The
        // blend is normalised, so weight w/(1-w) gives the masked joints a
        // w : (1-w) override of the locomotion.
        let before = driven.wave;
        driven.wave = if agent.waving { (before + dt / 0.3).min(1.0) } else { (before - dt / 0.4).max(0.0) };
        if driven.wave > 0.0 {
            if before == 0.0 {
                player.play(wave).repeat();
            }
            let w = driven.wave.min(0.99);
            if let Some(active) = player.animation_mut(wave) {
                active.set_weight(w / (1.0 - w));
            }
        } else if before > 0.0 {
            player.stop(wave);
        }
        if agent.jump && driven.jump_time.is_none() {
            driven.jump_time = Some(0.0);
            player.start(jump).set_repeat(RepeatAnimation::Never);
        } else if let Some(t) = driven.jump_time.as_mut() {
            *t += dt;
        }
        let jump_weight = match driven.jump_time {
            None => 0.0,
            Some(t) if t < graph.jump_duration => smooth(t / JUMP_IN),
            Some(t) => 1.0 - smooth((t - graph.jump_duration) / JUMP_OUT),
        };
        if driven.jump_time.is_some_and(|t| t >= graph.jump_duration + JUMP_OUT) {
            driven.jump_time = None;
            player.stop(jump);
        } else if let Some(active) = player.animation_mut(jump) {
            active.set_weight(jump_weight);
        }
        // 1D blend space over LOCO_SPEEDS.
        let s = agent.speed;
        let mut w = [0.0f32; 3];
        if s <= LOCO_SPEEDS[1] {
            let a = (s / LOCO_SPEEDS[1]).clamp(0.0, 1.0);
            w[0] = 1.0 - a;
            w[1] = a;
        } else {
            let a = ((s - LOCO_SPEEDS[1]) / (LOCO_SPEEDS[2] - LOCO_SPEEDS[1])).clamp(0.0, 1.0);
            w[1] = 1.0 - a;
            w[2] = a;
        }
        for (node, w) in [idle, walk, run].into_iter().zip(w) {
            if let Some(active) = player.animation_mut(node) {
                active.set_weight(w * (1.0 - jump_weight));
            }
        }
    });
}
