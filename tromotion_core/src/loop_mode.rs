//! [`LoopMode`]: how playback maps times outside a clip onto it.

use serde::{Deserialize, Serialize};

/// How a time outside `0..=duration` maps onto the clip.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum LoopMode {
    /// Clamp to `0..=duration`: after the end the last pose holds.
    #[default]
    Once,
    /// Wrap: `time - duration * floor(time / duration)`; `time == duration`
    /// gives the first pose (as three.js and most engines do).
    Repeat,
    /// Forward then backward: period `2 * duration`, time `duration` is the
    /// turning point.
    PingPong,
}

impl LoopMode {
    /// Maps `time_seconds` to a clip-local time in `0..=duration_seconds`.
    #[inline]
    pub fn clip_time(self, time_seconds: f32, duration_seconds: f32) -> f32 {
        if duration_seconds <= 0.0 {
            return 0.0;
        }
        match self {
            LoopMode::Once => time_seconds.clamp(0.0, duration_seconds),
            LoopMode::Repeat => {
                let t = time_seconds - duration_seconds * (time_seconds / duration_seconds).floor();
                // Rounding can land exactly on (or a hair past) the duration.
                if t >= duration_seconds || t < 0.0 {
                    0.0
                } else {
                    t
                }
            }
            LoopMode::PingPong => {
                let period = 2.0 * duration_seconds;
                let u = time_seconds - period * (time_seconds / period).floor();
                let t = if u <= duration_seconds { u } else { period - u };
                t.clamp(0.0, duration_seconds)
            }
        }
    }
}
