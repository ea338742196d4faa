//! Animation state machines (the thesis's animation state machine): game code
//! sets typed variables, the machine decides what plays.
//!
//! - [`StateMachineDefinition`]: serialisable data, authored in RON (see
//!   `docs/state-machines.md`), everything by name.
//! - [`StateMachine`]: the definition validated and resolved against a skeleton
//!   and clip list; immutable, shared by every character.
//! - [`StateMachineInstance`]: per character — variables, per-layer state,
//!   cross-fades; `update` then `evaluate` each frame, allocation-free.
//! - [`StateMachineContext`]: the caller-owned scratch for `evaluate` (key
//!   cursors, per-joint weights, held poses of interrupted cross-fades).
//! - [`Snapshot`]: an instance saved by name, restorable into the same or an
//!   edited machine.

mod blend_tree;
mod clip_player;
mod compile;
mod compressed_clips;
mod curves;
mod definition;
mod evaluate;
mod held;
mod inertial;
mod instance;
mod matching;
mod nested;
#[cfg(feature = "ron")]
mod ron_format;
mod snapshot;
mod sync;
mod update;
mod variables;

pub use compile::{EventNames, StateMachine, StateMachineError, StateMachineWarning, ValidationReport, VariableId};
pub use clip_player::{CLIP_PLAYER_FADE_SECONDS, CLIP_VARIABLE};
pub use compressed_clips::ExactTracksDropped;
pub use curves::CurveBinding;
pub use definition::*;
pub use evaluate::StateMachineContext;
pub use instance::{LayerStatus, StateMachineInstance, Value, VariableError};
#[cfg(feature = "ron")]
pub use crate::ron_file::{RonError, MAX_RON_BYTES};
#[cfg(feature = "ron")]
pub use ron_format::LoadError;
pub use matching::MotionMatchingStatus;
pub use sync::SyncPhase;
pub use snapshot::{FadeSnapshot, LayerSnapshot, Snapshot, SnapshotError, StateSnapshot};
