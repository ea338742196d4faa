//! Animation events, state machine events and errors as Bevy messages and
//! observer events.

use crate::runtime::TroMotionRuntime;
use bevy::ecs::prelude::*;
use std::sync::Arc;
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
    /// Where it fired: layer, state, clip and the state a transition left.
    pub origin: EventOriginNames,
}

/// The names of where an event fired (see `tromotion_core::EventOrigin`):
/// `None` where the event has none.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct EventOriginNames {
    /// The state machine layer.
    pub layer: Option<Arc<str>>,
    /// The state entered, exited or playing (a transition's destination).
    pub state: Option<Arc<str>>,
    /// The state a transition actually left (the current state for `"*"`).
    pub from: Option<Arc<str>>,
    /// The clip of clip, started, looped and ended events.
    pub clip: Option<Arc<str>>,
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
    /// Where it fired: layer, state, clip and the state a transition left.
    pub origin: EventOriginNames,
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
        let machine = runtime.character.state_machine().map(|(m, _)| m);
        for e in runtime.character.events().events() {
            let origin = machine.map_or_else(EventOriginNames::default, |m| {
                let n = m.event_names(e);
                let name = |s: Option<&Arc<str>>| s.cloned();
                EventOriginNames { layer: name(n.layer), state: name(n.state), from: name(n.from), clip: name(n.clip) }
            });
            messages.write(AnimationEventMessage { entity, kind: e.kind.clone(), clip_time_seconds: e.clip_time_seconds, origin: origin.clone() });
            commands.trigger(AnimationEvent { entity, kind: e.kind.clone(), clip_time_seconds: e.clip_time_seconds, origin });
        }
        let delta = runtime.character.root_motion();
        if delta != RootMotion::identity() {
            root_motion.write(RootMotionMessage { entity, delta });
        }
    }
}
