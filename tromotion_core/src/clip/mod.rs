//! Animation clips: per-joint translation / rotation / scale tracks with glTF
//! channel semantics.
//!
//! [`RawClip`] is the editable form (one `Vec` per track, joints by index);
//! [`Clip`] is the validated runtime form, with all key times and values packed
//! into a few flat arrays and the tracks sorted by joint.

mod error;
pub(crate) mod extras;
mod interpolate;
mod subclip;

pub use error::ClipError;
pub use extras::{ClipEvent, FloatCurve, RawFloatCurve};
pub use interpolate::Interpolation;
pub(crate) use interpolate::{hermite, quat_in_segment, sample_quat, sample_vec3, segment, vec3_in_segment, Segment};

use crate::math::{generic, GlamBackend, MathBackend};
use crate::loop_mode::LoopMode;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicU64, Ordering};

/// Which joint property a track animates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum TrackProperty {
    /// Local translation.
    Translation,
    /// Local rotation.
    Rotation,
    /// Local scale.
    Scale,
}

impl core::fmt::Display for TrackProperty {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            TrackProperty::Translation => "translation",
            TrackProperty::Rotation => "rotation",
            TrackProperty::Scale => "scale",
        })
    }
}

/// One track of a [`RawClip`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RawTrack<V> {
    /// Target joint index in the skeleton.
    pub joint: usize,
    /// Interpolation between keys.
    pub interpolation: Interpolation,
    /// Key times in seconds, strictly increasing, >= 0.
    pub times: Vec<f32>,
    /// One value per key, or `[in_tangent, value, out_tangent]` per key for
    /// [`Interpolation::CubicSpline`].
    pub values: Vec<V>,
}

/// Editable clip: tracks per property, joints by index.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct RawClip<M: MathBackend = GlamBackend> {
    /// The clip's name (for glTF, the animation name).
    pub name: String,
    /// Length in seconds; at least the last key of every track.
    pub duration_seconds: f32,
    /// Translation tracks.
    #[serde(default)]
    pub translations: Vec<RawTrack<M::Vec3>>,
    /// Rotation tracks.
    #[serde(default)]
    pub rotations: Vec<RawTrack<M::Quat>>,
    /// Scale tracks.
    #[serde(default)]
    pub scales: Vec<RawTrack<M::Vec3>>,
    /// Named events at times on the clip (footsteps, sounds, hit frames).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<ClipEvent>,
    /// Float curves (user channels such as `foot_plant`), sampled with the pose.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub curves: Vec<RawFloatCurve>,
    /// True for an additive clip: tracks hold differences from a reference
    /// pose (see [`RawClip::make_additive`]); joints without tracks are identity.
    #[serde(default)]
    pub additive: bool,
    /// The clip's own loop setting, used unless a player overrides it.
    #[serde(default)]
    pub loop_mode: LoopMode,
}

/// A packed track header of a runtime [`Clip`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrackHeader {
    /// Target joint.
    pub joint: u16,
    /// Interpolation between keys.
    pub interpolation: Interpolation,
    /// First key in [`Clip`]'s time array.
    pub first_time: u32,
    /// Number of keys.
    pub key_count: u32,
    /// First value in the clip's value array of this track's kind.
    pub first_value: u32,
}

impl TrackHeader {
    #[inline]
    pub(crate) fn times<'a>(&self, all: &'a [f32]) -> &'a [f32] {
        &all[self.first_time as usize..(self.first_time + self.key_count) as usize]
    }
    #[inline]
    pub(crate) fn values<'a, V>(&self, all: &'a [V]) -> &'a [V] {
        let n = self.key_count as usize * self.interpolation.values_per_key();
        &all[self.first_value as usize..self.first_value as usize + n]
    }
}

static NEXT_CLIP_ID: AtomicU64 = AtomicU64::new(1);
fn next_clip_id() -> u64 {
    NEXT_CLIP_ID.fetch_add(1, Ordering::Relaxed)
}

/// Immutable runtime clip for a skeleton with [`Clip::joint_count`] joints.
///
/// Serialises as its [`RawClip`] (plus the joint count) and is validated again
/// when deserialised.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "", into = "SerializedClip<M>", try_from = "SerializedClip<M>")]
pub struct Clip<M: MathBackend = GlamBackend> {
    pub(crate) id: u64,
    pub(crate) name: String,
    pub(crate) duration_seconds: f32,
    pub(crate) joint_count: u16,
    pub(crate) times: Vec<f32>,
    pub(crate) vec3_values: Vec<M::Vec3>,
    pub(crate) quat_values: Vec<M::Quat>,
    pub(crate) translations: Vec<TrackHeader>,
    pub(crate) rotations: Vec<TrackHeader>,
    pub(crate) scales: Vec<TrackHeader>,
    pub(crate) events: Vec<ClipEvent>,
    pub(crate) curves: Vec<FloatCurve>,
    pub(crate) additive: bool,
    pub(crate) loop_mode: LoopMode,
}

impl<M: MathBackend> PartialEq for Clip<M> {
    /// Equal content (the per-instance identity used by sampling caches is ignored).
    fn eq(&self, o: &Self) -> bool {
        self.name == o.name
            && self.duration_seconds == o.duration_seconds
            && self.joint_count == o.joint_count
            && self.times == o.times
            && self.vec3_values == o.vec3_values
            && self.quat_values == o.quat_values
            && self.translations == o.translations
            && self.rotations == o.rotations
            && self.scales == o.scales
            && self.events == o.events
            && self.curves == o.curves
            && self.additive == o.additive
            && self.loop_mode == o.loop_mode
    }
}

/// Serialised form of a [`Clip`].
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct SerializedClip<M: MathBackend = GlamBackend> {
    /// Joint count of the skeleton the clip was built for.
    pub joint_count: usize,
    /// The clip's tracks.
    pub clip: RawClip<M>,
}
impl<M: MathBackend> From<Clip<M>> for SerializedClip<M> {
    fn from(c: Clip<M>) -> Self {
        SerializedClip { joint_count: c.joint_count as usize, clip: c.to_raw() }
    }
}
impl<M: MathBackend> TryFrom<SerializedClip<M>> for Clip<M> {
    type Error = ClipError;
    fn try_from(s: SerializedClip<M>) -> Result<Self, ClipError> {
        s.clip.build(s.joint_count)
    }
}

fn check_track<V: Copy>(
    clip: &str,
    property: TrackProperty,
    track: &RawTrack<V>,
    joint_count: usize,
    is_finite: impl Fn(V) -> bool,
) -> Result<f32, ClipError> {
    let joint = track.joint;
    if joint >= joint_count {
        return Err(ClipError::JointOutOfRange { clip: clip.into(), joint, property, joint_count });
    }
    if track.times.is_empty() {
        return Err(ClipError::NoKeys { clip: clip.into(), joint, property });
    }
    let expected = track.times.len() * track.interpolation.values_per_key();
    if track.values.len() != expected {
        return Err(ClipError::ValueCount {
            clip: clip.into(),
            joint,
            property,
            interpolation: track.interpolation,
            keys: track.times.len(),
            values: track.values.len(),
            expected,
        });
    }
    let mut previous = -1.0f32;
    for (key, &time) in track.times.iter().enumerate() {
        if !time.is_finite() || time < 0.0 || time <= previous {
            return Err(ClipError::BadKeyTime { clip: clip.into(), joint, property, key, time });
        }
        previous = time;
    }
    if let Some(index) = track.values.iter().position(|&v| !is_finite(v)) {
        return Err(ClipError::NonFiniteValue { clip: clip.into(), joint, property, index });
    }
    Ok(previous)
}

impl<M: MathBackend> RawClip<M> {
    /// An empty clip of the given duration to add tracks to.
    pub fn new(name: impl Into<String>, duration_seconds: f32) -> Self {
        Self {
            name: name.into(),
            duration_seconds,
            translations: Vec::new(),
            rotations: Vec::new(),
            scales: Vec::new(),
            events: Vec::new(),
            curves: Vec::new(),
            additive: false,
            loop_mode: LoopMode::Once,
        }
    }

    /// The largest key time over all tracks (0 for a clip without tracks).
    pub fn last_key_time(&self) -> f32 {
        let last = |t: &[f32]| t.last().copied().unwrap_or(0.0);
        self.translations
            .iter()
            .map(|t| last(&t.times))
            .chain(self.rotations.iter().map(|t| last(&t.times)))
            .chain(self.scales.iter().map(|t| last(&t.times)))
            .fold(0.0, f32::max)
    }

    /// Checks every rule [`Clip`] relies on, for a skeleton of `joint_count` joints.
    pub fn validate(&self, joint_count: usize) -> Result<(), ClipError> {
        let clip = self.name.as_str();
        let d = self.duration_seconds;
        if !d.is_finite() || d < 0.0 {
            return Err(ClipError::InvalidDuration { clip: clip.into(), duration: d });
        }
        let track_count = self.translations.len() + self.rotations.len() + self.scales.len() + self.curves.len();
        if track_count == 0 && d == 0.0 {
            return Err(ClipError::Empty { clip: clip.into() });
        }
        let mut last_key = 0.0f32;
        let mut seen = vec![0u8; joint_count];
        let mut check_dupes = |joint: usize, bit: u8, property: TrackProperty| {
            if seen[joint] & bit != 0 {
                return Err(ClipError::DuplicateTrack { clip: clip.into(), joint, property });
            }
            seen[joint] |= bit;
            Ok(())
        };
        for t in &self.translations {
            last_key = last_key.max(check_track(clip, TrackProperty::Translation, t, joint_count, generic::vec3_is_finite::<M>)?);
            check_dupes(t.joint, 1, TrackProperty::Translation)?;
        }
        for t in &self.rotations {
            last_key = last_key.max(check_track(clip, TrackProperty::Rotation, t, joint_count, generic::quat_is_finite::<M>)?);
            check_dupes(t.joint, 2, TrackProperty::Rotation)?;
        }
        for t in &self.scales {
            last_key = last_key.max(check_track(clip, TrackProperty::Scale, t, joint_count, generic::vec3_is_finite::<M>)?);
            check_dupes(t.joint, 4, TrackProperty::Scale)?;
        }
        last_key = last_key.max(extras::validate_curves(clip, &self.curves)?);
        if d < last_key {
            return Err(ClipError::DurationTooShort { clip: clip.into(), duration: d, last_key });
        }
        extras::validate_events(clip, d, &self.events)?;
        Ok(())
    }

    /// Validates and packs the clip for a skeleton of `joint_count` joints.
    pub fn build(&self, joint_count: usize) -> Result<Clip<M>, ClipError> {
        if joint_count > crate::skeleton::MAX_JOINTS {
            return Err(ClipError::JointOutOfRange {
                clip: self.name.clone(),
                joint: joint_count,
                property: TrackProperty::Translation,
                joint_count: crate::skeleton::MAX_JOINTS,
            });
        }
        self.validate(joint_count)?;
        let mut clip = Clip {
            id: next_clip_id(),
            name: self.name.clone(),
            duration_seconds: self.duration_seconds,
            joint_count: joint_count as u16,
            // Exact capacities: runtime clips carry no unused space.
            times: Vec::with_capacity(self.translations.iter().chain(&self.scales).map(|t| t.times.len()).sum::<usize>() + self.rotations.iter().map(|t| t.times.len()).sum::<usize>()),
            vec3_values: Vec::with_capacity(self.translations.iter().chain(&self.scales).map(|t| t.values.len()).sum()),
            quat_values: Vec::with_capacity(self.rotations.iter().map(|t| t.values.len()).sum()),
            translations: Vec::with_capacity(self.translations.len()),
            rotations: Vec::with_capacity(self.rotations.len()),
            scales: Vec::with_capacity(self.scales.len()),
            events: extras::sorted_events(&self.events),
            curves: FloatCurve::from_raws(&self.curves),
            additive: self.additive,
            loop_mode: self.loop_mode,
        };
        // Tracks with equal key times (glTF channels sharing an input
        // accessor, the common case) share one time range: smaller, and
        // the samplers find the key once for all of them.
        fn pack<V: Copy>(
            tracks: &[RawTrack<V>],
            flush: fn(V) -> V,
            times: &mut Vec<f32>,
            ranges: &mut Vec<(u32, u32)>,
            values: &mut Vec<V>,
            out: &mut Vec<TrackHeader>,
        ) {
            let mut order: Vec<&RawTrack<V>> = tracks.iter().collect();
            order.sort_by_key(|t| t.joint);
            for t in order {
                let same = |&&(first, count): &&(u32, u32)| {
                    count as usize == t.times.len() && times[first as usize..(first + count) as usize].iter().zip(&t.times).all(|(a, b)| a.to_bits() == b.to_bits())
                };
                let first_time = match ranges.iter().rev().find(same) {
                    Some(&(first, _)) => first,
                    None => {
                        let first = times.len() as u32;
                        times.extend_from_slice(&t.times);
                        ranges.push((first, t.times.len() as u32));
                        first
                    }
                };
                out.push(TrackHeader { joint: t.joint as u16, interpolation: t.interpolation, first_time, key_count: t.times.len() as u32, first_value: values.len() as u32 });
                values.extend(t.values.iter().map(|&v| flush(v)));
            }
        }
        // Tiny values become 0 (see `math::generic::FLUSH_TO_ZERO_BELOW`).
        let (flush3, flushq) = (crate::math::generic::vec3_flush_tiny::<M>, crate::math::generic::quat_flush_tiny::<M>);
        let mut ranges = Vec::new();
        pack(&self.translations, flush3, &mut clip.times, &mut ranges, &mut clip.vec3_values, &mut clip.translations);
        pack(&self.scales, flush3, &mut clip.times, &mut ranges, &mut clip.vec3_values, &mut clip.scales);
        pack(&self.rotations, flushq, &mut clip.times, &mut ranges, &mut clip.quat_values, &mut clip.rotations);
        clip.times.shrink_to_fit();
        Ok(clip)
    }
}

impl<M: MathBackend> Clip<M> {
    /// The clip's name.
    #[inline]
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Length in seconds.
    #[inline]
    pub fn duration_seconds(&self) -> f32 {
        self.duration_seconds
    }
    /// Joint count of the skeleton this clip was built for.
    #[inline]
    pub fn joint_count(&self) -> usize {
        self.joint_count as usize
    }
    /// Number of tracks (translation + rotation + scale).
    #[inline]
    pub fn track_count(&self) -> usize {
        self.translations.len() + self.rotations.len() + self.scales.len()
    }
    /// Translation track headers, sorted by joint.
    pub fn translation_tracks(&self) -> &[TrackHeader] {
        &self.translations
    }
    /// Rotation track headers, sorted by joint.
    pub fn rotation_tracks(&self) -> &[TrackHeader] {
        &self.rotations
    }
    /// Scale track headers, sorted by joint.
    pub fn scale_tracks(&self) -> &[TrackHeader] {
        &self.scales
    }
    /// Events, sorted by time.
    #[inline]
    pub fn events(&self) -> &[ClipEvent] {
        &self.events
    }
    /// Float curves, in definition order.
    #[inline]
    pub fn curves(&self) -> &[FloatCurve] {
        &self.curves
    }
    /// Index of the curve called `name` (resolve once, sample by index).
    pub fn curve_index(&self, name: &str) -> Option<usize> {
        self.curves.iter().position(|c| c.name() == name)
    }
    /// True for an additive clip (tracks are differences from a reference pose).
    #[inline]
    pub fn is_additive(&self) -> bool {
        self.additive
    }
    /// The clip's own loop setting.
    #[inline]
    pub fn loop_mode(&self) -> LoopMode {
        self.loop_mode
    }
    /// A copy that loops as `mode` says (e.g. a glTF walk cycle, `Once` as
    /// imported, made `Repeat` for a state machine or a motion database).
    pub fn with_loop_mode(&self, mode: LoopMode) -> Self {
        Self { id: next_clip_id(), loop_mode: mode, ..self.clone() }
    }
    /// Bytes this value occupies, counting `Vec` capacities: the inline
    /// struct plus the heap arrays (key times, vec3 and quaternion values,
    /// track headers, events, float curves and the name).
    ///
    /// An event's or curve's name (`Arc<str>`) counts its whole allocation
    /// (two reference counts plus the string) even when it is shared.
    pub fn memory_bytes(&self) -> usize {
        use core::mem::size_of;
        let arc_str = |s: &str| 2 * size_of::<usize>() + s.len();
        size_of::<Self>()
            + self.name.capacity()
            + self.times.capacity() * size_of::<f32>()
            + self.vec3_values.capacity() * size_of::<M::Vec3>()
            + self.quat_values.capacity() * size_of::<M::Quat>()
            + (self.translations.capacity() + self.rotations.capacity() + self.scales.capacity()) * size_of::<TrackHeader>()
            + self.events.capacity() * size_of::<ClipEvent>()
            + self.events.iter().map(|e| arc_str(&e.name)).sum::<usize>()
            + self.curves.capacity() * size_of::<FloatCurve>()
            + FloatCurve::heap_bytes_of(&self.curves)
    }
    /// This clip with the pose tracks of every joint `keep` refuses cut to
    /// their first key: the same track headers in the same order (so track
    /// indices cached elsewhere, e.g. [`crate::ClipRootMotion`]'s, stay
    /// valid), events, curves, duration and loop mode, but a constant pose
    /// for those joints. For a clip whose poses are sampled from another
    /// form (a compressed clip, see
    /// [`crate::state_machine::StateMachine::drop_exact_tracks`]) whose
    /// timing, events and root motion still come from this one.
    pub(crate) fn with_tracks_cut(&self, keep: impl Fn(usize) -> bool) -> Self {
        // Time ranges are shared between tracks with equal keys: each copied once.
        struct Cut<'a> {
            old_times: &'a [f32],
            times: Vec<f32>,
            copied: Vec<((u32, u32), u32)>,
        }
        impl Cut<'_> {
            fn tracks<V: Copy>(&mut self, headers: &[TrackHeader], values: &[V], out: &mut Vec<V>, keep: &impl Fn(usize) -> bool) -> Vec<TrackHeader> {
                let mut result = Vec::with_capacity(headers.len());
                for h in headers {
                    let key_count = if keep(h.joint as usize) { h.key_count } else { h.key_count.min(1) };
                    let range = (h.first_time, key_count);
                    let first_time = match self.copied.iter().find(|(r, _)| *r == range) {
                        Some(&(_, start)) => start,
                        None => {
                            let start = self.times.len() as u32;
                            self.times.extend_from_slice(&self.old_times[h.first_time as usize..(h.first_time + key_count) as usize]);
                            self.copied.push((range, start));
                            start
                        }
                    };
                    let first_value = out.len() as u32;
                    let n = key_count as usize * h.interpolation.values_per_key();
                    out.extend_from_slice(&values[h.first_value as usize..h.first_value as usize + n]);
                    result.push(TrackHeader { first_time, key_count, first_value, ..*h });
                }
                result
            }
        }
        let mut cut = Cut { old_times: &self.times, times: Vec::new(), copied: Vec::new() };
        let (mut vec3_values, mut quat_values) = (Vec::new(), Vec::new());
        let translations = cut.tracks(&self.translations, &self.vec3_values, &mut vec3_values, &keep);
        let scales = cut.tracks(&self.scales, &self.vec3_values, &mut vec3_values, &keep);
        let rotations = cut.tracks(&self.rotations, &self.quat_values, &mut quat_values, &keep);
        Self {
            id: next_clip_id(),
            name: self.name.clone(),
            duration_seconds: self.duration_seconds,
            joint_count: self.joint_count,
            times: cut.times,
            vec3_values,
            quat_values,
            translations,
            rotations,
            scales,
            events: self.events.clone(),
            curves: self.curves.clone(),
            additive: self.additive,
            loop_mode: self.loop_mode,
        }
    }

    /// The editable form of this clip.
    pub fn to_raw(&self) -> RawClip<M> {
        fn unpack<V: Copy>(headers: &[TrackHeader], times: &[f32], values: &[V]) -> Vec<RawTrack<V>> {
            headers
                .iter()
                .map(|h| RawTrack {
                    joint: h.joint as usize,
                    interpolation: h.interpolation,
                    times: h.times(times).to_vec(),
                    values: h.values(values).to_vec(),
                })
                .collect()
        }
        RawClip {
            name: self.name.clone(),
            duration_seconds: self.duration_seconds,
            translations: unpack(&self.translations, &self.times, &self.vec3_values),
            rotations: unpack(&self.rotations, &self.times, &self.quat_values),
            scales: unpack(&self.scales, &self.times, &self.vec3_values),
            events: self.events.clone(),
            curves: self.curves.iter().map(FloatCurve::to_raw).collect(),
            additive: self.additive,
            loop_mode: self.loop_mode,
        }
    }
}
