//! Clip validation errors.

use super::{Interpolation, TrackProperty};

/// Why a [`RawClip`](super::RawClip) cannot become a [`Clip`](super::Clip), or a clip operation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ClipError {
    /// The clip has no tracks and no duration: there is nothing to play. Give it
    /// at least one track.
    #[error("clip '{clip}' is empty: it has no tracks and a zero duration")]
    Empty {
        /// The clip's name.
        clip: String,
    },
    /// The duration is negative, NaN or infinite.
    #[error("clip '{clip}' has an invalid duration {duration} s; use a finite value >= 0")]
    InvalidDuration {
        /// The clip's name.
        clip: String,
        /// The offending duration.
        duration: f32,
    },
    /// A track has no keys. Remove the track or give it at least one key.
    #[error("clip '{clip}': the {property} track of joint {joint} has no keys")]
    NoKeys {
        /// The clip's name.
        clip: String,
        /// The joint index.
        joint: usize,
        /// The property.
        property: TrackProperty,
    },
    /// The number of values does not match the number of keys (cubic splines
    /// store three values per key: in-tangent, value, out-tangent).
    #[error("clip '{clip}': the {property} track of joint {joint} has {values} values for {keys} keys ({interpolation:?} needs {expected})")]
    ValueCount {
        /// The clip's name.
        clip: String,
        /// The joint index.
        joint: usize,
        /// The property.
        property: TrackProperty,
        /// The track's interpolation.
        interpolation: Interpolation,
        /// Key count.
        keys: usize,
        /// Value count.
        values: usize,
        /// Value count expected.
        expected: usize,
    },
    /// Key times must be finite, >= 0 and strictly increasing.
    #[error("clip '{clip}': the {property} track of joint {joint} has key {key} at {time} s, which is not finite, negative or not after the previous key; key times must strictly increase from >= 0")]
    BadKeyTime {
        /// The clip's name.
        clip: String,
        /// The joint index.
        joint: usize,
        /// The property.
        property: TrackProperty,
        /// The key index.
        key: usize,
        /// The offending time.
        time: f32,
    },
    /// A key value has a NaN or infinite component.
    #[error("clip '{clip}': the {property} track of joint {joint} has a non-finite value at index {index}")]
    NonFiniteValue {
        /// The clip's name.
        clip: String,
        /// The joint index.
        joint: usize,
        /// The property.
        property: TrackProperty,
        /// Index into the track's values.
        index: usize,
    },
    /// A track targets a joint the skeleton does not have.
    #[error("clip '{clip}': a {property} track targets joint {joint}, but the skeleton has {joint_count} joints (valid: 0..{joint_count})")]
    JointOutOfRange {
        /// The clip's name.
        clip: String,
        /// The offending joint index.
        joint: usize,
        /// The property.
        property: TrackProperty,
        /// The skeleton's joint count.
        joint_count: usize,
    },
    /// Two tracks animate the same property of the same joint. Merge them.
    #[error("clip '{clip}': joint {joint} has two {property} tracks; keep one")]
    DuplicateTrack {
        /// The clip's name.
        clip: String,
        /// The joint index.
        joint: usize,
        /// The property.
        property: TrackProperty,
    },
    /// The duration ends before the track's last key.
    #[error("clip '{clip}': duration {duration} s is shorter than the last key at {last_key} s; use at least the last key time")]
    DurationTooShort {
        /// The clip's name.
        clip: String,
        /// The duration given.
        duration: f32,
        /// The last key time found.
        last_key: f32,
    },
    /// A sub-clip range is empty, reversed, not finite or outside the clip.
    #[error("clip '{clip}': sub-clip range {start}..{end} s is invalid; it must satisfy 0 <= start < end <= duration ({duration} s)")]
    BadRange {
        /// The clip's name.
        clip: String,
        /// Range start (seconds).
        start: f32,
        /// Range end (seconds).
        end: f32,
        /// The clip duration.
        duration: f32,
    },
    /// A frame rate that is not finite and positive.
    #[error("invalid frame rate {fps}; use a finite value > 0")]
    BadFrameRate {
        /// The offending rate.
        fps: f32,
    },
    /// An event has an empty name or a time outside `0..=duration`.
    #[error("clip '{clip}': event {index} ('{name}') at {time} s is invalid: {reason}")]
    BadEvent {
        /// The clip's name.
        clip: String,
        /// The event index.
        index: usize,
        /// The event name.
        name: String,
        /// The event time.
        time: f32,
        /// What is wrong.
        reason: &'static str,
    },
    /// A float curve is invalid (no keys, bad times, non-finite values,
    /// duplicate name).
    #[error("clip '{clip}': float curve '{curve}': {reason}")]
    BadCurve {
        /// The clip's name.
        clip: String,
        /// The curve's name.
        curve: String,
        /// What is wrong.
        reason: String,
    },
}
