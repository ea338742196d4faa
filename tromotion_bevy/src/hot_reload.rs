//! Hot reload of state machines: an edited file swaps every character to the
//! new definition, keeping each one's state, times and variables where the
//! names still exist; a broken edit keeps the last good machine running and
//! reports why (log + [`StateMachineErrorMessage`] message).

use crate::animator::TroMotionAnimator;
use crate::assets::{StateMachineAsset, TroMotionGltf};
use crate::binding::MachineCache;
use crate::events::{StateMachineErrorMessage, StateMachineReloaded};
use bevy::asset::{AssetEvent, AssetLoadFailedEvent, Assets};
use bevy::ecs::prelude::*;
use bevy::log::{error, info};
use crate::runtime::TroMotionRuntime;
use tromotion_core::character::CharacterDriver;

/// Rebinds characters to edited machines; reports failed reloads.
#[allow(clippy::too_many_arguments)]
pub fn reload_state_machines(
    mut commands: Commands,
    mut gltf_events: MessageReader<AssetEvent<TroMotionGltf>>,
    mut modified: MessageReader<AssetEvent<StateMachineAsset>>,
    mut failed: MessageReader<AssetLoadFailedEvent<StateMachineAsset>>,
    machines: Res<Assets<StateMachineAsset>>,
    gltfs: Res<Assets<TroMotionGltf>>,
    mut cache: ResMut<MachineCache>,
    mut animators: Query<(Entity, &mut TroMotionAnimator, Option<&mut TroMotionRuntime>)>,
    mut errors: MessageWriter<StateMachineErrorMessage>,
    mut reloaded: MessageWriter<StateMachineReloaded>,
) {
    // A reloaded glTF: recompile for its new skeletons and rebind its characters.
    for event in gltf_events.read() {
        let AssetEvent::Modified { id } = *event else { continue };
        cache.forget_gltf(id);
        for (entity, mut animator, runtime) in &mut animators {
            if animator.gltf.id() == id || animator.retarget_from.as_ref().is_some_and(|r| r.gltf.id() == id) {
                animator.compiled = None;
                if runtime.is_some() {
                    commands.entity(entity).remove::<TroMotionRuntime>();
                }
            }
        }
    }
    for event in failed.read() {
        // Only the first line: with RUST_BACKTRACE set, the loader's BevyError
        // appends a captured backtrace to its Display.
        let reason = event.error.to_string();
        let reason = reason.lines().next().unwrap_or_default().trim_end();
        let message = format!("reload failed, the last good version keeps running: {reason}");
        error!("{}: {message}", event.path);
        errors.write(StateMachineErrorMessage { entity: None, path: event.path.to_string(), message });
    }
    for event in modified.read() {
        let AssetEvent::Modified { id } = *event else { continue };
        let Some(asset) = machines.get(id) else { continue };
        cache.forget(id);
        let (mut swapped, mut rejected) = (0, false);
        for (entity, mut animator, runtime) in &mut animators {
            if animator.machine.id() != id {
                continue;
            }
            // Unbound characters (e.g. bound to a broken version) retry binding.
            if animator.error.is_some() {
                animator.error = None;
            }
            let skin = animator.skeleton;
            let Some(gltf) = gltfs.get(&animator.gltf) else { continue };
            let gltf_id = animator.gltf.id();
            let source = match &animator.retarget_from {
                None => None,
                Some(r) => match gltfs.get(&r.gltf) {
                    Some(g) => Some((r.gltf.id(), g, r.skeleton, r.align_bone_directions)),
                    None => continue,
                },
            };
            let Some(mut runtime) = runtime else { continue };
            match cache.get(id, asset, gltf_id, gltf, skin, source) {
                Ok(machine) => {
                    if !matches!(runtime.character.driver(), CharacterDriver::StateMachine { .. }) {
                        continue;
                    }
                    crate::compression::swap_machine(entity, &mut runtime.character, &machine);
                    animator.compiled = Some(machine);
                    swapped += 1;
                }
                Err(message) => {
                    let message = format!("reload rejected, the last good version keeps running: {message}");
                    error!("character {entity}: {message}");
                    errors.write(StateMachineErrorMessage { entity: Some(entity), path: asset.path.clone(), message: message.clone() });
                    animator.error = Some(message);
                    rejected = true;
                }
            }
        }
        if swapped > 0 {
            info!("{}: reloaded for {swapped} characters", asset.path);
        }
        if !rejected {
            reloaded.write(StateMachineReloaded { path: asset.path.clone(), characters: swapped });
        }
    }
}
