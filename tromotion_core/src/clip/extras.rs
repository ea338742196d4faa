//! Clip events and float curves (the thesis's user-defined events and
//! metachannels).

use super::interpolate::{segment, Interpolation};
use super::ClipError;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// A named event at a time on a clip. Names are shared (`Arc<str>`), so firing
/// an event copies a pointer, never a string.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClipEvent {
    /// Seconds from the clip start, in `0..=duration`.
    pub time_seconds: f32,
    /// The event's name, e.g. `"footstep_left"`.
    pub name: Arc<str>,
}

impl ClipEvent {
    /// An event called `name` at `time_seconds`.
    pub fn new(name: &str, time_seconds: f32) -> Self {
        Self { time_seconds, name: Arc::from(name) }
    }
}

/// Editable float curve: a named scalar channel with glTF-style keys.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RawFloatCurve {
    /// Unique name within the clip, e.g. `"foot_plant"`.
    pub name: String,
    /// Interpolation between keys (cubic keys store `[in, value, out]`).
    pub interpolation: Interpolation,
    /// Key times in seconds, strictly increasing from >= 0.
    pub times: Vec<f32>,
    /// One value per key (three for cubic splines).
    pub values: Vec<f32>,
}

/// Runtime float curve. Curves of one clip keyed at the same times (the
/// morph target weights of one glTF channel) share one time array.
#[derive(Clone, Debug, PartialEq)]
pub struct FloatCurve {
    name: Arc<str>,
    interpolation: Interpolation,
    times: Arc<[f32]>,
    values: Box<[f32]>,
}

impl FloatCurve {
    /// Runtime curves for `raws`, each time array stored once among them.
    pub(crate) fn from_raws(raws: &[RawFloatCurve]) -> Vec<Self> {
        let mut out: Vec<Self> = Vec::with_capacity(raws.len());
        for raw in raws {
            let times = match out.iter().find(|c| *c.times == *raw.times) {
                Some(shared) => shared.times.clone(),
                None => Arc::from(raw.times.as_slice()),
            };
            out.push(Self { name: Arc::from(raw.name.as_str()), interpolation: raw.interpolation, times, values: raw.values.clone().into_boxed_slice() });
        }
        out
    }
    /// `curves` with every constant `STEP` or `LINEAR` curve cut to its
    /// first key (it samples the same value at every time; lossless), time
    /// arrays shared again.
    pub(crate) fn without_constant_keys(curves: &[FloatCurve]) -> Vec<Self> {
        let raws: Vec<RawFloatCurve> = curves
            .iter()
            .map(|c| {
                let mut raw = c.to_raw();
                let constant = c.interpolation != Interpolation::CubicSpline && raw.values.windows(2).all(|w| w[0].to_bits() == w[1].to_bits());
                if constant && raw.times.len() > 1 {
                    raw.times.truncate(1);
                    raw.values.truncate(1);
                }
                raw
            })
            .collect();
        Self::from_raws(&raws)
    }
    pub(crate) fn to_raw(&self) -> RawFloatCurve {
        RawFloatCurve { name: self.name.to_string(), interpolation: self.interpolation, times: self.times.to_vec(), values: self.values.to_vec() }
    }
    /// The curve's name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Heap bytes of `curves`: key arrays (a shared time array counted once,
    /// with its reference counts) and names (pointer, length and bytes).
    pub(crate) fn heap_bytes_of(curves: &[FloatCurve]) -> usize {
        let f32s = core::mem::size_of::<f32>();
        curves
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let shared = curves[..i].iter().any(|o| Arc::ptr_eq(&o.times, &c.times));
                let times = if shared { 0 } else { 2 * core::mem::size_of::<usize>() + c.times.len() * f32s };
                times + c.values.len() * f32s + 2 * core::mem::size_of::<usize>() + c.name.len()
            })
            .sum()
    }
    /// The value at clip time `t` (seconds, already mapped into the clip).
    pub fn sample(&self, t: f32) -> f32 {
        sample_scalar(self.interpolation, &self.times, &self.values, t)
    }
}

/// Samples a scalar channel (binary search; curves are few and short).
pub(crate) fn sample_scalar(interpolation: Interpolation, times: &[f32], values: &[f32], t: f32) -> f32 {
    let mut cursor = times.partition_point(|&x| x <= t).saturating_sub(1) as u32;
    let s = segment(times, t, &mut cursor);
    match interpolation {
        Interpolation::Step => values[s.key],
        Interpolation::Linear => {
            if s.inside {
                values[s.key] + (values[s.key + 1] - values[s.key]) * s.alpha
            } else {
                values[s.key]
            }
        }
        Interpolation::CubicSpline => {
            if s.inside {
                let k = 3 * s.key;
                super::interpolate::hermite([values[k + 1]], [values[k + 2]], [values[k + 4]], [values[k + 3]], s.alpha, s.span)[0]
            } else {
                values[3 * s.key + 1]
            }
        }
    }
}

/// Validates curves; returns their last key time.
pub(crate) fn validate_curves(clip: &str, curves: &[RawFloatCurve]) -> Result<f32, ClipError> {
    let mut last = 0.0f32;
    for (i, c) in curves.iter().enumerate() {
        let bad = |reason: String| ClipError::BadCurve { clip: clip.into(), curve: c.name.clone(), reason };
        if c.name.is_empty() {
            return Err(bad(format!("curve {i} has an empty name")));
        }
        if curves[..i].iter().any(|o| o.name == c.name) {
            return Err(bad("two curves share this name".into()));
        }
        if c.times.is_empty() {
            return Err(bad("no keys".into()));
        }
        if c.values.len() != c.times.len() * c.interpolation.values_per_key() {
            return Err(bad(format!("{} values for {} {} keys", c.values.len(), c.times.len(), c.interpolation.gltf_name())));
        }
        let mut previous = -1.0f32;
        for (k, &t) in c.times.iter().enumerate() {
            if !t.is_finite() || t < 0.0 || t <= previous {
                return Err(bad(format!("key {k} at {t} s: key times must strictly increase from >= 0")));
            }
            previous = t;
        }
        if let Some(k) = c.values.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!("value {k} is not finite")));
        }
        last = last.max(previous);
    }
    Ok(last)
}

pub(crate) fn validate_events(clip: &str, duration: f32, events: &[ClipEvent]) -> Result<(), ClipError> {
    for (index, e) in events.iter().enumerate() {
        let bad = |reason| ClipError::BadEvent { clip: clip.into(), index, name: e.name.to_string(), time: e.time_seconds, reason };
        if e.name.is_empty() {
            return Err(bad("the name is empty"));
        }
        if !e.time_seconds.is_finite() || e.time_seconds < 0.0 || e.time_seconds > duration {
            return Err(bad("the time must be within 0..=duration"));
        }
    }
    Ok(())
}

pub(crate) fn sorted_events(events: &[ClipEvent]) -> Vec<ClipEvent> {
    let mut sorted = events.to_vec();
    sorted.sort_by(|a, b| a.time_seconds.total_cmp(&b.time_seconds));
    sorted
}
