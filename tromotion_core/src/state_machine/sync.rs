//! Sync groups and sync markers: states of one sync group (per layer) align
//! their clips by *marker phase* — which named marker was passed last, and
//! how far it is to the next — rather than by normalised time, so walk → run
//! keeps the feet in step when the cycles have different numbers of steps or
//! different timing.
//!
//! A state's sync position is its clip's (a clip state) or its dominant
//! sample's (a blend space). When a transition enters a looping state of
//! the group from another state of it, the destination starts at the
//! source's marker phase (its `offset` is then unused); during the
//! cross-fade, the lighter of the two follows the heavier. The follower is
//! placed, among the times of its clip with the same marker phase, at the
//! one nearest its own playhead, so it never jumps a whole step. Play-once
//! states lead but are never moved (a jump plays from its start), a leader
//! past its last marker (a finished play-once clip) leads nothing, and
//! ping-pong clips are not synchronised.

use super::compile::{MotionRt, StateMachine};
use super::instance::{float, ActiveState, Value};
use crate::blend_space::MAX_BLEND_SPACE_SAMPLES;
use crate::math::MathBackend;
use crate::sampling::LoopMode;

/// Where a playhead is between markers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct MarkerPhase {
    /// The last marker passed.
    pub previous: u16,
    /// The next marker (none past a play-once clip's last marker).
    pub next: Option<u16>,
    /// How far from `previous` to `next` (0..1; 0 without a next marker).
    pub fraction: f32,
    /// Seconds since `previous`.
    pub since_seconds: f32,
}

/// The marker phase of clip time `t` (clip of `duration` seconds, looping
/// or not); `None` without markers, or before a play-once clip's first.
pub(crate) fn phase(markers: &[(u16, f32)], t: f32, duration: f32, looping: bool) -> Option<MarkerPhase> {
    let (first, last) = (*markers.first()?, *markers.last()?);
    let i = markers.partition_point(|m| m.1 <= t);
    let previous = match i {
        0 if looping => (last.0, last.1 - duration),
        0 => return None,
        _ => markers[i - 1],
    };
    let next = match markers.get(i) {
        Some(&m) => Some(m),
        None if looping => Some((first.0, first.1 + duration)),
        None => None,
    };
    let since_seconds = t - previous.1;
    let fraction = next.map_or(0.0, |n| if n.1 > previous.1 { (since_seconds / (n.1 - previous.1)).clamp(0.0, 1.0) } else { 0.0 });
    Some(MarkerPhase { previous: previous.0, next: next.map(|n| n.0), fraction, since_seconds })
}

/// The clip time at marker phase `p` in a clip with `markers`: among the
/// candidates (each occurrence of `p.previous`; those followed by `p.next`
/// first), the one nearest `near`. `None` when the clip lacks the marker.
pub(crate) fn time_at(markers: &[(u16, f32)], p: &MarkerPhase, duration: f32, looping: bool, near: f32) -> Option<f32> {
    let distance = |t: f32| {
        let d = (t - near).abs();
        if looping && duration > 0.0 {
            d.min(duration - d.min(duration))
        } else {
            d
        }
    };
    let mut best: Option<(bool, f32, f32)> = None;
    for (j, &(id, start)) in markers.iter().enumerate() {
        if id != p.previous {
            continue;
        }
        let following = match markers.get(j + 1) {
            Some(&m) => Some(m),
            None if looping => markers.first().map(|&(id, t)| (id, t + duration)),
            None => None,
        };
        let t = match (p.next, following) {
            (Some(_), Some((_, end))) => start + p.fraction * (end - start),
            (None, Some((_, end))) => (start + p.since_seconds).min(end),
            (_, None) => start + p.since_seconds,
        };
        let t = if looping && duration > 0.0 { t.rem_euclid(duration) } else { t.clamp(0.0, duration) };
        let matches = p.next.is_some() && following.map(|f| f.0) == p.next;
        let candidate = (matches, distance(t), t);
        best = match best {
            Some(b) if (b.0 && !matches) || (b.0 == matches && b.1 <= candidate.1) => Some(b),
            _ => Some(candidate),
        };
    }
    best.map(|b| b.2)
}

/// A playing state's sync position: its clip, clip time, duration and
/// whether it loops (`None`: not synchronisable or no markers).
#[derive(Clone, Copy, Debug)]
pub(crate) struct SyncPoint {
    pub clip: usize,
    pub time: f32,
    pub duration: f32,
    pub looping: bool,
}

/// `active`'s sync position in `layer`.
pub(crate) fn position<M: MathBackend>(machine: &StateMachine<M>, layer: usize, variables: &[Value], active: &ActiveState<M>) -> Option<SyncPoint> {
    let state = machine.layers.get(layer)?.states.get(active.state as usize)?;
    let point = match &state.motion {
        MotionRt::Empty | MotionRt::Matching(_) => return None,
        MotionRt::Clip { montage, .. } => {
            let looping = match montage.loop_mode() {
                LoopMode::Repeat => true,
                LoopMode::Once => false,
                _ => return None,
            };
            let clip = montage.sections.first()?.clip;
            SyncPoint { clip, time: active.player.time_seconds(montage) as f32, duration: montage.duration_seconds() as f32, looping }
        }
        MotionRt::BlendSpace { space, x, y, tree, .. } => {
            let mut weights = [0.0f32; MAX_BLEND_SPACE_SAMPLES];
            let weights = &mut weights[..space.samples().len()];
            super::blend_tree::leaf_weights(space, tree.as_deref(), [float(variables, *x), y.map_or(0.0, |y| float(variables, y))], variables, weights);
            let (i, _) = weights.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
            let clip = space.samples()[i].clip;
            let duration = machine.clips[clip].duration_seconds();
            SyncPoint { clip, time: (active.ratio.rem_euclid(1.0) as f32) * duration, duration, looping: true }
        }
    };
    (!machine.markers.get(point.clip)?.is_empty()).then_some(point)
}

/// The marker phase `active` shows.
pub(crate) fn phase_of<M: MathBackend>(machine: &StateMachine<M>, layer: usize, variables: &[Value], active: &ActiveState<M>) -> Option<MarkerPhase> {
    let p = position(machine, layer, variables, active)?;
    phase(&machine.markers[p.clip], p.time, p.duration, p.looping)
}

/// Moves looping `active` to marker phase `target` (the nearest such time
/// to where it is); play-once and unmarked states stay where they are.
/// Returns true when it moved.
pub(crate) fn follow<M: MathBackend>(machine: &StateMachine<M>, layer: usize, variables: &[Value], active: &mut ActiveState<M>, target: &MarkerPhase) -> bool {
    let Some(p) = position(machine, layer, variables, active) else { return false };
    if !p.looping || p.duration <= 0.0 {
        return false;
    }
    let Some(t) = time_at(&machine.markers[p.clip], target, p.duration, true, p.time) else { return false };
    // The signed step from where it is, the short way round the cycle.
    let mut step = t - p.time;
    if step > 0.5 * p.duration {
        step -= p.duration;
    } else if step < -0.5 * p.duration {
        step += p.duration;
    }
    if step == 0.0 {
        return false;
    }
    match &machine.layers[layer].states[active.state as usize].motion {
        MotionRt::Clip { montage, .. } => active.player.shift(montage, step as f64),
        MotionRt::BlendSpace { .. } => active.ratio += (step / p.duration) as f64,
        MotionRt::Empty | MotionRt::Matching(_) => return false,
    }
    true
}

/// A state's sync-marker phase, by name (see
/// [`super::StateMachineInstance::sync_phases`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SyncPhase<'a> {
    /// The last marker passed.
    pub previous: &'a str,
    /// The next marker (none past a play-once clip's last marker).
    pub next: Option<&'a str>,
    /// How far from `previous` to `next` (0..1; 0 without a next marker).
    pub fraction: f32,
    /// Seconds since `previous`.
    pub since_seconds: f32,
}

impl<M: MathBackend> super::StateMachineInstance<M> {
    /// The sync-marker phase of layer `layer`'s current state and of the
    /// state it fades out (`None` for states without markers).
    pub fn sync_phases<'m>(&self, machine: &'m StateMachine<M>, layer: usize) -> (Option<SyncPhase<'m>>, Option<SyncPhase<'m>>) {
        let Some(l) = self.layers.get(layer) else { return (None, None) };
        let named = |p: MarkerPhase| {
            let name = |id: u16| machine.marker_names.get(id as usize).map_or("", |n| &**n);
            SyncPhase { previous: name(p.previous), next: p.next.map(name), fraction: p.fraction, since_seconds: p.since_seconds }
        };
        let current = phase_of(machine, layer, &self.variables, &l.current).map(named);
        let source = match &l.source {
            super::instance::Source::Live(s) => phase_of(machine, layer, &self.variables, s).map(named),
            _ => None,
        };
        (current, source)
    }
}

impl<M: MathBackend> StateMachine<M> {
    /// Clip `clip`'s sync markers (index in [`StateMachine::clips`]):
    /// `(name, clip time in seconds)`, in time order.
    pub fn sync_markers(&self, clip: usize) -> impl Iterator<Item = (&str, f32)> + '_ {
        self.markers.get(clip).into_iter().flatten().map(|&(id, t)| (self.marker_names.get(id as usize).map_or("", |n| &**n), t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const L: u16 = 0;
    const R: u16 = 1;

    #[test]
    fn phases_wrap_on_looping_clips_and_stop_after_a_play_once_clips_last_marker() {
        let m = [(L, 0.1), (R, 0.6)];
        assert_eq!(phase(&m, 0.35, 1.0, true), Some(MarkerPhase { previous: L, next: Some(R), fraction: 0.5, since_seconds: 0.25 }));
        // Before the first marker of a loop: after the last, wrapped.
        let p = phase(&m, 0.05, 1.0, true).unwrap();
        assert_eq!((p.previous, p.next), (R, Some(L)));
        assert!((p.fraction - 0.45 / 0.5).abs() < 1e-6);
        assert_eq!(phase(&m, 0.05, 1.0, false), None);
        let p = phase(&m, 0.9, 1.0, false).unwrap();
        assert_eq!((p.previous, p.next, p.fraction), (R, None, 0.0));
        assert!((p.since_seconds - 0.3).abs() < 1e-6);
        assert_eq!(phase(&[], 0.5, 1.0, true), None);
    }

    #[test]
    fn the_same_phase_is_found_in_a_clip_with_other_timing_and_more_steps() {
        // Two steps at 0.1 / 0.6 s in 1 s; four at 0, 0.2, 0.4, 0.6 in 0.8 s.
        let walk = [(L, 0.1), (R, 0.6)];
        let run = [(L, 0.0), (R, 0.2), (L, 0.4), (R, 0.6)];
        let p = phase(&walk, 0.35, 1.0, true).unwrap();
        // Halfway from L to R: 0.1 or 0.5; the one nearer the playhead.
        assert!((time_at(&run, &p, 0.8, true, 0.0).unwrap() - 0.1).abs() < 1e-6);
        assert!((time_at(&run, &p, 0.8, true, 0.45).unwrap() - 0.5).abs() < 1e-6);
        // R → L wraps across the run's loop point (0.6 → 0.8 + 0.0).
        let p = phase(&walk, 0.8, 1.0, true).unwrap();
        assert!((time_at(&run, &p, 0.8, true, 0.7).unwrap() - 0.68).abs() < 1e-5);
        // A clip without the marker: none.
        assert_eq!(time_at(&[(R, 0.3)], &MarkerPhase { previous: L, next: Some(R), fraction: 0.5, since_seconds: 0.1 }, 1.0, true, 0.0), None);
        // Seconds since the marker when the leader has no next one.
        let landing = MarkerPhase { previous: L, next: None, fraction: 0.0, since_seconds: 0.15 };
        assert!((time_at(&walk, &landing, 1.0, true, 0.0).unwrap() - 0.25).abs() < 1e-6);
    }
}
