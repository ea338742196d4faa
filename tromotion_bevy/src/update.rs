//! The per-frame update of every character, in parallel across entities:
//! queued variable changes, then the core's
//! [`CharacterRuntime::run_frame`](tromotion_core::character::CharacterRuntime::run_frame)
//! (state machine, sampling, blending, local-to-model, IK; no skinning
//! matrices: writeback makes its own rows from the model matrices). Only characters whose pose changed are marked changed. A
//! character whose writeback mode changed (or that just bound) first gets
//! its joints set up for it ([`crate::writeback::reshape`]).

use crate::animator::{Pending, RootMotionTarget, TroMotionAnimator};
use crate::clock::TroMotionClock;
use crate::diagnostics::TroMotionDiagnostics;
use crate::ik::{IkBindRequests, LookAt, LookAtTarget, TroMotionGround, TroMotionIk};
use crate::lod::AnimationLod;
use crate::runtime::TroMotionRuntime;
use crate::writeback::{needs_reshape, reshape, WritebackQueries};
use bevy::ecs::prelude::*;
use bevy::log::{error, warn};
use bevy::prelude::{ChildOf, GlobalTransform, Transform};
use bevy::time::Time;
use tromotion_core::character::{FrameInput, Placement};
use tromotion_core::JointTransform as JointPose;

/// The character entity's transform, in the core's type.
fn to_core(t: &Transform) -> JointPose {
    JointPose { translation: t.translation, rotation: t.rotation, scale: t.scale }
}

/// Advances and evaluates every bound character (in parallel).
#[allow(clippy::type_complexity, clippy::too_many_arguments)]
pub fn update_characters(
    time: Res<Time>,
    mut clock: ResMut<TroMotionClock>,
    diagnostics: Res<TroMotionDiagnostics>,
    ground: Option<Res<TroMotionGround>>,
    mut characters: Query<(
        Entity,
        &mut TroMotionAnimator,
        &mut TroMotionRuntime,
        Option<&AnimationLod>,
        Option<Ref<TroMotionIk>>,
        Option<&LookAtTarget>,
        Option<&Transform>,
        Option<&ChildOf>,
    )>,
    globals: Query<&GlobalTransform>,
    commands: ParallelCommands,
    shape: WritebackQueries,
) {
    // `None`: the clock holds every pose (paused, no step pending).
    let clock_dt = clock.frame_seconds(time.delta_secs());
    let measure = diagnostics.measure_frame_cost;
    let shared_ground = ground.as_deref();
    characters.par_iter_mut().for_each(|(entity, mut animator, mut runtime, lod, ik, look, transform, parent)| {
        // A new character or a new writeback mode: set its joints up (rare).
        if needs_reshape(&runtime, animator.writeback) {
            commands.command_scope(|mut commands| reshape(&mut commands, entity, animator.writeback, runtime.bypass_change_detection(), &shape));
        }
        // Queued variable changes, in order (draining the queue is the
        // plugin's bookkeeping, not a change of the user's settings).
        if !animator.pending.is_empty() {
            let pending = &mut animator.bypass_change_detection().pending;
            if let Some((machine, instance)) = runtime.bypass_change_detection().character.state_machine_mut() {
                for change in pending.drain(..) {
                    let result = match change {
                        Pending::Id(id, value) => instance.set_by_id(id, value),
                        Pending::Named(name, value) => machine.check_value(&name, value).and_then(|id| instance.set_by_id(id, value)),
                    };
                    if let Err(e) = result {
                        warn!("{e}");
                    }
                }
            }
        }
        let scale = animator.time_scale;
        let Some(dt) = clock_dt.filter(|_| !animator.paused && scale.is_finite() && !lod.is_some_and(|l| l.paused)) else {
            if runtime.updated {
                runtime.bypass_change_detection().updated = false;
            }
            return;
        };
        // IK inputs the user changed (a new rig source: `bind_ik` binds it);
        // the look-at point every frame.
        let ik_settings = ik.as_ref().filter(|ik| ik.is_changed() || runtime.is_added());
        if ik_settings.is_some_and(|ik| ik.source_changed()) {
            commands.command_scope(|mut commands| {
                commands.queue(move |world: &mut World| world.resource_mut::<IkBindRequests>().0.push(entity));
            });
        }
        let look_at = look.filter(|_| runtime.character.ik().is_some()).and_then(|l| {
            let point = match l.target {
                LookAt::Point(p) => Some(p),
                LookAt::Entity(e) => globals.get(e).ok().map(GlobalTransform::translation),
            };
            point.map(|p| (p, l.weight))
        });
        let ground: Option<&dyn tromotion_core::GroundQuery> = match ik.as_deref().and_then(|ik| ik.ground.as_deref()) {
            Some(own) => Some(own),
            None => shared_ground.map(|g| &*g.0),
        };
        // Only the IK stage works in world space.
        let placement = transform.filter(|_| runtime.character.ik().is_some()).map(|t| Placement {
            parent_to_world: parent.and_then(|p| globals.get(p.parent()).ok()).map_or(bevy::math::Mat4::IDENTITY, GlobalTransform::to_matrix),
            local: to_core(t),
            moved_by_root_motion: animator.root_motion == RootMotionTarget::Transform,
        });

        // Only a new pose is a change.
        let rt = runtime.bypass_change_detection();
        if let Some(core_ik) = rt.character.ik_mut() {
            if let Some(settings) = ik_settings {
                settings.apply_to(core_ik);
            }
            core_ik.set_look_at(look_at);
        }
        let input = FrameInput { delta_seconds: dt * scale.max(0.0), update_interval: lod.map_or(1, |l| l.interval), placement, ground };
        let started = measure.then(bevy::platform::time::Instant::now);
        let (updated, new_ik_error) = match rt.character.run_frame(&input) {
            Ok(frame) => (frame.updated, frame.new_ik_error),
            Err(e) => {
                error!("{e}");
                (false, false)
            }
        };
        if new_ik_error {
            if let Some(e) = rt.character.ik().and_then(|ik| ik.last_error()) {
                error!("IK stage failed: {e}");
            }
        }
        if let Some(started) = started {
            rt.frame_cost_seconds = started.elapsed().as_secs_f32();
        }
        if updated && !rt.morphs.is_empty() {
            crate::morph::evaluate_morph_weights(rt);
        }
        rt.updated = updated;
        if updated {
            runtime.set_changed();
        }
    });
    if clock.paused && clock.pending_steps() > 0 {
        clock.take_step();
    }
}
