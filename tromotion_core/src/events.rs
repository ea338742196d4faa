//! Events fired by playback: clip events crossed by the playhead plus the
//! built-in started / ended / looped events.

use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// What kind of event fired.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum EventKind {
    /// A named clip event (footstep, sound cue, hit frame, …).
    Clip(Arc<str>),
    /// Playback started (from stopped).
    Started,
    /// A play-once montage reached its end (or its start, playing in reverse).
    Ended,
    /// A looping montage wrapped around (repeat) or turned (ping-pong).
    Looped,
    /// A state machine layer entered this state.
    StateEntered(Arc<str>),
    /// A state machine layer left this state (its fade-out finished).
    StateExited(Arc<str>),
    /// A transition (`"from->to"`) started.
    TransitionStarted(Arc<str>),
    /// A transition (`"from->to"`) finished blending.
    TransitionFinished(Arc<str>),
}

impl EventKind {
    /// The event's name: the clip event's name, `started` / `ended` / `looped`,
    /// the state's name or the transition's `"from->to"`.
    pub fn name(&self) -> &str {
        match self {
            EventKind::Clip(name) => name,
            EventKind::Started => "started",
            EventKind::Ended => "ended",
            EventKind::Looped => "looped",
            EventKind::StateEntered(name) | EventKind::StateExited(name) => name,
            EventKind::TransitionStarted(name) | EventKind::TransitionFinished(name) => name,
        }
    }
}

/// An event that fired during an update.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FiredEvent {
    /// What fired.
    pub kind: EventKind,
    /// The clip time (seconds, within the clip) of the event.
    pub clip_time_seconds: f32,
    /// Index of the montage section whose clip holds the event (0 for built-ins).
    pub section: u16,
}

/// A bounded, reusable list of fired events: it never grows past the capacity
/// it was created with, so collecting events allocates nothing per frame.
/// Events beyond the capacity are counted in [`EventBuffer::dropped`].
#[derive(Clone, Debug, Default)]
pub struct EventBuffer {
    events: Vec<FiredEvent>,
    dropped: usize,
}

impl EventBuffer {
    /// A buffer for up to `capacity` events per update.
    pub fn with_capacity(capacity: usize) -> Self {
        Self { events: Vec::with_capacity(capacity), dropped: 0 }
    }
    /// Forgets the events of the previous update.
    pub fn clear(&mut self) {
        self.events.clear();
        self.dropped = 0;
    }
    /// Adds an event, or counts it as dropped when full.
    pub fn push(&mut self, event: FiredEvent) {
        if self.events.len() < self.events.capacity() {
            self.events.push(event);
        } else {
            self.dropped += 1;
        }
    }
    /// The events, in firing order.
    pub fn events(&self) -> &[FiredEvent] {
        &self.events
    }
    /// Events that did not fit.
    pub fn dropped(&self) -> usize {
        self.dropped
    }
    /// Most events one update holds.
    pub fn capacity(&self) -> usize {
        self.events.capacity()
    }
    /// Number of events held.
    pub fn len(&self) -> usize {
        self.events.len()
    }
    /// True when no event is held.
    pub fn is_empty(&self) -> bool {
        self.events.is_empty()
    }
}
