//! Events fired by playback: clip events crossed by the playhead plus the
//! built-in started / ended / looped events, and a state machine's state
//! and transition events.
//!
//! Every event fired by a state machine carries its [`EventOrigin`]: the
//! layer, the state, the clip (where there is one) and, for transitions, the
//! state actually left (a `"*"` transition names the state it left). The
//! order within one update, per layer in layer order, is:
//!
//! 1. `state_entered` of the initial state (first update only);
//! 2. when a transition fires: `transition_interrupted` (if a fade was
//!    running), `transition_started`, `state_entered` (the destination);
//!    for a transition of duration 0 then `state_exited` and
//!    `transition_finished` at once;
//! 3. the playing states' events (`started`, clip events, `looped`, `ended`),
//!    the destination's first, then the fading-out state's while it still
//!    weighs more than half;
//! 4. when a fade ends: `state_exited` of every state it faded out (the
//!    source, or every state of an interrupted fade's held pose, in the
//!    order they were entered), then `transition_finished`.
//!
//! So every `state_entered` is followed by exactly one `state_exited` of the
//! same state, and a state exits only once nothing of it is shown.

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
    /// A transition started; the label is the transition as written in the
    /// machine (`"Walk->Jump"`, `"*->Death"`); [`EventOrigin::from`] and
    /// [`EventOrigin::state`] name the states actually left and entered.
    TransitionStarted(Arc<str>),
    /// A transition finished blending (label as for `TransitionStarted`).
    TransitionFinished(Arc<str>),
    /// A running transition was interrupted by another before it finished
    /// (its states fade out from the held pose; the new transition's
    /// `TransitionStarted` follows).
    TransitionInterrupted(Arc<str>),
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
            EventKind::TransitionStarted(name) | EventKind::TransitionFinished(name) | EventKind::TransitionInterrupted(name) => name,
        }
    }
    /// The kind in snake case (`clip`, `started`, `state_entered`,
    /// `transition_started`, …), as the CLI's trace prints it.
    pub fn kind_name(&self) -> &'static str {
        match self {
            EventKind::Clip(_) => "clip",
            EventKind::Started => "started",
            EventKind::Ended => "ended",
            EventKind::Looped => "looped",
            EventKind::StateEntered(_) => "state_entered",
            EventKind::StateExited(_) => "state_exited",
            EventKind::TransitionStarted(_) => "transition_started",
            EventKind::TransitionFinished(_) => "transition_finished",
            EventKind::TransitionInterrupted(_) => "transition_interrupted",
        }
    }
}

/// Where an event fired, as indices into the state machine that fired it
/// (`StateMachine::layer_name`, `state_name`, `clip_name` turn them into
/// names; `StateMachine::event_names` does all at once). Empty for a
/// montage played on its own. Stored in 8 bytes (an index of `u16::MAX`
/// reads as none; machines have fewer states and layers than that).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(from = "OriginFields", into = "OriginFields")]
pub struct EventOrigin {
    layer: u16,
    state: u16,
    from: u16,
    clip: u16,
}

const NO_INDEX: u16 = u16::MAX;

fn index(i: Option<u16>) -> u16 {
    i.filter(|&i| i != NO_INDEX).unwrap_or(NO_INDEX)
}
fn optional(i: u16) -> Option<u16> {
    (i != NO_INDEX).then_some(i)
}

impl Default for EventOrigin {
    fn default() -> Self {
        Self::NONE
    }
}

impl EventOrigin {
    /// No origin (a montage played on its own).
    pub const NONE: Self = Self { layer: NO_INDEX, state: NO_INDEX, from: NO_INDEX, clip: NO_INDEX };
    /// An origin from its parts (see the accessors).
    pub fn new(layer: Option<u16>, state: Option<u16>, from: Option<u16>, clip: Option<u16>) -> Self {
        Self { layer: index(layer), state: index(state), from: index(from), clip: index(clip) }
    }
    /// This origin with `clip` as its clip.
    pub fn with_clip(self, clip: Option<u16>) -> Self {
        Self { clip: index(clip), ..self }
    }
    /// The layer.
    pub fn layer(&self) -> Option<u16> {
        optional(self.layer)
    }
    /// The state: the one entered / exited / playing; for a transition, its
    /// destination.
    pub fn state(&self) -> Option<u16> {
        optional(self.state)
    }
    /// For a transition: the state actually left (the current state when a
    /// `"*"` transition fired).
    pub fn from(&self) -> Option<u16> {
        optional(self.from)
    }
    /// The clip (index in the machine's clip list) of clip, started,
    /// looped and ended events of a clip state, and of a blend space's clip
    /// events (its dominant sample).
    pub fn clip(&self) -> Option<u16> {
        optional(self.clip)
    }
}

/// [`EventOrigin`] as it is written (absent parts as `None`).
#[derive(Clone, Copy, Serialize, Deserialize)]
struct OriginFields {
    layer: Option<u16>,
    state: Option<u16>,
    from: Option<u16>,
    clip: Option<u16>,
}

impl From<OriginFields> for EventOrigin {
    fn from(o: OriginFields) -> Self {
        Self::new(o.layer, o.state, o.from, o.clip)
    }
}
impl From<EventOrigin> for OriginFields {
    fn from(o: EventOrigin) -> Self {
        Self { layer: o.layer(), state: o.state(), from: o.from(), clip: o.clip() }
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
    /// Layer, state, clip and transition source (filled by state machines).
    pub origin: EventOrigin,
}

impl FiredEvent {
    /// An event without origin (a montage played on its own).
    pub fn new(kind: EventKind, clip_time_seconds: f32, section: u16) -> Self {
        Self { kind, clip_time_seconds, section, origin: EventOrigin::default() }
    }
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
    /// The events from index `first` on, to fill in their origin.
    pub(crate) fn events_from_mut(&mut self, first: usize) -> &mut [FiredEvent] {
        let n = self.events.len();
        &mut self.events[first.min(n)..]
    }
    /// True when no event is held.
    pub fn is_empty(&self) -> bool {
        self.events.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_origin_keeps_its_parts_in_eight_bytes_and_writes_them_as_options() {
        assert_eq!(core::mem::size_of::<EventOrigin>(), 8);
        let o = EventOrigin::new(Some(1), None, Some(3), None).with_clip(Some(7));
        assert_eq!((o.layer(), o.state(), o.from(), o.clip()), (Some(1), None, Some(3), Some(7)));
        assert_eq!(EventOrigin::default(), EventOrigin::NONE);
        assert_eq!(EventOrigin::NONE.layer(), None);
        let text = ron::to_string(&o).unwrap();
        assert_eq!(text, "(layer:Some(1),state:None,from:Some(3),clip:Some(7))");
        assert_eq!(ron::from_str::<EventOrigin>(&text).unwrap(), o);
    }
}
