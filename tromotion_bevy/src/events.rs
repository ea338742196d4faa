//! Animation events, state machine events and errors as Bevy messages and
//! observer events.

use crate::runtime::TroMotionRuntime;
use bevy::ecs::prelude::*;
use tromotion_core::{EventKind, RootMotion};

/// An animation or state machine event of a character, as a buffered message
/// (`MessageReader<AnimationEventMessage>`). The same event is also triggered
/// as the observer event [`AnimationEvent`] on the character entity.
#[derive(Message, Clone, Debug)]
pub struct AnimationEventMessage {
    /// The character.
    pub entity: Entity,
    /// What fired (clip event name, started / ended / looped, state or transition).
    pub kind: EventKind,
    /// The clip time of clip events, in seconds.
    pub clip_time_seconds: f32,
}

impl AnimationEventMessage {
    /// The event's name (`footstep`, `ended`, `Jump`, `Locomotion->Jump`, …).
    pub fn name(&self) -> &str {
        self.kind.name()
    }
}

/// Observer form of [`AnimationEventMessage`], targeted at the character:
/// `commands.entity(character).observe(|ev: On<AnimationEvent>| …)`.
#[derive(EntityEvent, Clone, Debug)]
pub struct AnimationEvent {
    /// The character.
    pub entity: Entity,
    /// What fired.
    pub kind: EventKind,
    /// The clip time of clip events, in seconds.
    pub clip_time_seconds: f32,
}

/// A character's root motion for this frame (always sent while the machine
/// extracts root motion; also applied to the `Transform` unless the animator
/// reports only).
#[derive(Message, Clone, Copy, Debug)]
pub struct RootMotionMessage {
    /// The character.
    pub entity: Entity,
    /// The delta in the character's frame.
    pub delta: RootMotion,
}

/// A state machine that could not be bound or reloaded; the last good one
/// keeps running.
#[derive(Message, Clone, Debug)]
pub struct StateMachineErrorMessage {
    /// The character, when the error is specific to one.
    pub entity: Option<Entity>,
    /// The state machine file.
    pub path: String,
    /// What is wrong (with line/column or the valid names).
    pub message: String,
}

/// A state machine file was edited and every character using it now runs the
/// new version (their states, times and variables kept where names exist).
#[derive(Message, Clone, Debug)]
pub struct StateMachineReloaded {
    /// The state machine file.
    pub path: String,
    /// How many characters switched.
    pub characters: usize,
}

/// Turns the events collected during the parallel update into messages and
/// observer events, and reports root motion.
pub fn send_events(mut commands: Commands, runtimes: Query<(Entity, &TroMotionRuntime)>, mut messages: MessageWriter<AnimationEventMessage>, mut root_motion: MessageWriter<RootMotionMessage>) {
    for (entity, runtime) in &runtimes {
        if !runtime.updated {
            continue;
        }
        for e in runtime.character.events().events() {
            messages.write(AnimationEventMessage { entity, kind: e.kind.clone(), clip_time_seconds: e.clip_time_seconds });
            commands.trigger(AnimationEvent { entity, kind: e.kind.clone(), clip_time_seconds: e.clip_time_seconds });
        }
        let delta = runtime.character.root_motion();
        if delta != RootMotion::identity() {
            root_motion.write(RootMotionMessage { entity, delta });
        }
    }
}
