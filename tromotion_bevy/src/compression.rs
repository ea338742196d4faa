//! Compressed clips, the plugin's default ([`crate::TroMotionPlugin::compressed_clips`]):
//! a machine is compiled on exact clips and characters bind to it at once;
//! its clips are compressed on Bevy's async compute pool (milliseconds to
//! seconds per clip, never on the frame), and when that finishes every
//! character playing the exact machine is moved to the compressed one,
//! keeping its states, times and variables (as a hot reload does).

use crate::animator::TroMotionAnimator;
use crate::binding::{MachineCache, MachineKey};
use crate::runtime::TroMotionRuntime;
use bevy::ecs::prelude::*;
use bevy::log::{info, warn};
use bevy::tasks::{futures::check_ready, AsyncComputeTaskPool, Task, TaskPool};
use std::sync::Arc;
use tromotion_core::character::{CharacterDriver, CharacterRuntime};
use tromotion_core::compress::CompressionSettings;
use tromotion_core::state_machine::{StateMachine, StateMachineContext, StateMachineInstance};
use tromotion_core::Skeleton;

/// What a compression task hands back: the compressed machine and a line
/// for the log.
pub(crate) type Compressed = Result<(StateMachine, String), String>;

/// A machine whose clips are being compressed.
pub(crate) struct Compressing {
    /// The exact machine characters play until the task finishes.
    pub exact: Arc<StateMachine>,
    pub task: Task<Compressed>,
}

/// Starts compressing `exact`'s clips (shells per joint, model units) on the
/// async compute pool.
pub(crate) fn start(exact: Arc<StateMachine>, skeleton: Arc<Skeleton>, shells: Vec<f32>, settings: CompressionSettings, path: String) -> Compressing {
    let machine = exact.clone();
    // Bevy's TaskPoolPlugin makes the pool; an app without it gets one here.
    let task = AsyncComputeTaskPool::get_or_init(TaskPool::new).spawn(async move {
        let started = std::time::Instant::now();
        let mut compressed = (*machine).clone();
        let reports = compressed.compress_clips_with_shells(&skeleton, &settings, &shells).map_err(|e| format!("{path}: compressing clips: {e}"))?;
        let exact_bytes = clip_bytes(&compressed);
        compressed.drop_exact_tracks();
        let kept: Vec<&str> = reports.iter().enumerate().filter(|&(i, _)| compressed.compressed_clip(i).is_none()).map(|(_, r)| r.clip.as_str()).collect();
        let mut line = format!(
            "{path}: {} of {} clips compressed in {:.2} s; clip memory {exact_bytes} -> {} bytes",
            reports.len() - kept.len(),
            reports.len(),
            started.elapsed().as_secs_f32(),
            clip_bytes(&compressed)
        );
        if !kept.is_empty() {
            line += &format!(" (kept exact, compression missed the bound or grew: {})", kept.join(", "));
        }
        Ok((compressed, line))
    });
    Compressing { exact, task }
}

/// Bytes of a machine's exact and compressed clips.
fn clip_bytes(machine: &StateMachine) -> usize {
    machine.clips().iter().map(tromotion_core::Clip::memory_bytes).sum::<usize>() + machine.compressed_clips().map(|c| c.memory_bytes()).sum::<usize>()
}

/// True while a machine's clips are being compressed (the run condition of
/// [`finish_clip_compression`]).
pub fn compression_pending(cache: Res<MachineCache>) -> bool {
    cache.compression_pending()
}

/// Collects finished compressions: the cache hands the compressed machine to
/// characters bound from now on, and every character playing the exact
/// machine moves to it, state, times and variables kept. A compression that
/// fails leaves the characters on the exact machine (logged).
pub fn finish_clip_compression(mut cache: ResMut<MachineCache>, mut characters: Query<(Entity, &mut TroMotionAnimator, &mut TroMotionRuntime)>) {
    let mut finished: Vec<(MachineKey, Arc<StateMachine>, Arc<StateMachine>)> = Vec::new();
    cache.compressing.retain(|key, c| match check_ready(&mut c.task) {
        None => true,
        Some(Ok((machine, line))) => {
            info!("{line}");
            finished.push((*key, c.exact.clone(), Arc::new(machine)));
            false
        }
        Some(Err(message)) => {
            warn!("{message}; the exact clips keep playing");
            false
        }
    });
    for (key, exact, compressed) in finished {
        // Only if the cache still holds that exact machine (not reloaded since).
        match cache.machines.get_mut(&key) {
            Some(Ok(m)) if Arc::ptr_eq(m, &exact) => *m = compressed.clone(),
            _ => continue,
        }
        let mut moved = 0;
        for (entity, mut animator, mut runtime) in &mut characters {
            if !animator.compiled.as_ref().is_some_and(|m| Arc::ptr_eq(m, &exact)) {
                continue;
            }
            swap_machine(entity, &mut runtime.character, &compressed);
            animator.compiled = Some(compressed.clone());
            moved += 1;
        }
        if moved > 0 {
            info!("{moved} characters now play compressed clips");
        }
    }
}

/// Moves a character to `machine`, keeping its states, times and variables
/// where `machine` has them (a fresh start where it cannot).
pub(crate) fn swap_machine(entity: Entity, character: &mut CharacterRuntime, machine: &Arc<StateMachine>) {
    let CharacterDriver::StateMachine { machine: old, instance, context } = character.driver() else { return };
    let snapshot = instance.snapshot(old, Some(context));
    let mut context = StateMachineContext::new(machine, character.skeleton());
    // A snapshot of a running instance is always valid; were it not, the
    // new machine starts from its initial states.
    let instance = StateMachineInstance::restore(machine, &snapshot, Some(&mut context)).unwrap_or_else(|e| {
        warn!("character {entity}: {e}; the new machine starts from its initial states");
        context = StateMachineContext::new(machine, character.skeleton());
        StateMachineInstance::new(machine)
    });
    character.set_driver(CharacterDriver::StateMachine { machine: machine.clone(), instance, context });
}
