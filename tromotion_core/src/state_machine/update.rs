//! Advancing an instance: transitions, cross-fades, playback, events and
//! root motion.

use super::compile::{ConditionRt, MotionRt, StateMachine, TransitionRt};
use super::definition::{Compare, Interruption};
use super::instance::{float, ActiveState, Fade, Source, StateMachineInstance, Value};
use super::matching::{advance_matching, MatchedState};
use super::sync;
use super::blend_tree::{cycle_duration, leaf_weights};
use crate::blend_space::{blend_space_root_motion_cached, RootMotionCache, MAX_BLEND_SPACE_SAMPLES};
use crate::events::{EventBuffer, EventKind, EventOrigin, FiredEvent};
use crate::math::MathBackend;
use crate::root_motion::{RootMotion, RootMotionMode};
use crate::skeleton::Skeleton;

fn compare<T: PartialOrd>(a: T, op: Compare, b: T) -> bool {
    match op {
        Compare::Gt => a > b,
        Compare::Lt => a < b,
        Compare::Ge => a >= b,
        Compare::Le => a <= b,
        Compare::Eq => a == b,
        Compare::Ne => a != b,
    }
}

/// A state or transition event of `layer` (see the event order in
/// [`crate::events`]).
fn state_event(kind: EventKind, layer: usize, state: u16, from: Option<u16>) -> FiredEvent {
    let origin = EventOrigin::new(Some(layer as u16), Some(state), from, None);
    FiredEvent { kind, clip_time_seconds: 0.0, section: 0, origin }
}

impl<M: MathBackend> StateMachineInstance<M> {
    fn conditions_hold(&self, machine: &StateMachine<M>, layer: usize, active: &ActiveState<M>, t: &TransitionRt) -> bool {
        t.conditions.iter().all(|c| match *c {
            ConditionRt::Float { var, op, value, tolerance } => {
                let x = self.float(var);
                match op {
                    Compare::Eq => (x - value).abs() <= tolerance,
                    Compare::Ne => (x - value).abs() > tolerance,
                    _ => compare(x, op, value),
                }
            }
            ConditionRt::Int { var, op, value } => matches!(self.variables[var as usize], Value::Int(i) if compare(i, op, value)),
            ConditionRt::Bool { var, value } => self.variables[var as usize] == Value::Bool(value),
            ConditionRt::Trigger(var) => self.variables[var as usize] == Value::Trigger(true),
            ConditionRt::ExitTime(r) => active.normalized >= r as f64,
            ConditionRt::AtEnd => match &machine.layers[layer].states[active.state as usize].motion {
                MotionRt::Clip { montage, .. } if montage.loop_mode() == crate::sampling::LoopMode::Once => active.player.is_finished(),
                _ => active.normalized >= 1.0,
            },
        })
    }

    /// The first transition (priority order) that can fire in `layer` now,
    /// and the state it leaves: during a fade, the transitions its
    /// [`Interruption`] allows, in its order.
    fn pick_transition(&self, machine: &StateMachine<M>, layer: usize) -> Option<(usize, u16)> {
        let l = &self.layers[layer];
        let transitions = &machine.layers[layer].transitions;
        let current = l.current.state;
        // Out of the destination (the current state), `"*"` included.
        let destination = || transitions.iter().position(|t| t.applies_to(current) && self.conditions_hold(machine, layer, &l.current, t)).map(|i| (i, current));
        // Out of the fading source, while it still plays, to somewhere
        // else than where the fade already goes.
        let source = || match &l.source {
            Source::Live(s) => transitions.iter().position(|t| t.from == Some(s.state) && t.to != current && self.conditions_hold(machine, layer, s, t)).map(|i| (i, s.state)),
            _ => None,
        };
        let any_state = || transitions.iter().position(|t| t.from.is_none() && t.applies_to(current) && self.conditions_hold(machine, layer, &l.current, t)).map(|i| (i, current));
        let Some(f) = &l.fade else { return destination() };
        if !f.interruptible {
            return None;
        }
        match f.interruption {
            Interruption::None => None,
            Interruption::Destination => destination(),
            Interruption::Source => source().or_else(any_state),
            Interruption::SourceThenDestination => source().or_else(destination),
            Interruption::DestinationThenSource => destination().or_else(source),
        }
    }

    /// Advances every layer by `dt_seconds`: fires transitions whose conditions
    /// hold (consuming their triggers), advances the playing states (both sides
    /// of a cross-fade), and appends clip, state and transition events to
    /// `events` (each with its layer, state, clip and the state a transition
    /// actually left, in the order of [`crate::events`]). Returns the base
    /// layer's root motion since the last update.
    pub fn update(&mut self, machine: &StateMachine<M>, skeleton: &Skeleton<M>, dt_seconds: f32, events: &mut EventBuffer) -> RootMotion<M> {
        let dt = if dt_seconds.is_finite() { dt_seconds.max(0.0) } else { 0.0 };
        self.damp(dt);
        if self.matched.len() != machine.matched_count {
            // Deserialised (or made for another machine): the playbacks again.
            self.matched = super::instance::matched_states(machine);
        }
        let mut root = RootMotion::identity();
        for layer in 0..self.layers.len() {
            let lrt = &machine.layers[layer];
            let name = |s: u16| lrt.states[s as usize].name.clone();
            if self.layers[layer].entered_pending {
                self.layers[layer].entered_pending = false;
                let s = self.layers[layer].current.state;
                events.push(state_event(EventKind::StateEntered(name(s)), layer, s, None));
            }
            if let Some((ti, from)) = self.pick_transition(machine, layer) {
                let t = &lrt.transitions[ti];
                for c in &t.conditions {
                    if let ConditionRt::Trigger(var) = c {
                        self.variables[*var as usize] = Value::Trigger(false);
                    }
                }
                let entered = ActiveState::enter(machine, layer, t.to, t.offset);
                if layer == 0 {
                    // The cache belongs to the base layer's current state.
                    self.root_cache = RootMotionCache::default();
                }
                let l = &mut self.layers[layer];
                if let Some(f) = l.fade {
                    // Interrupted mid-fade: the running transition ends here;
                    // its states go on showing in the held pose and exit
                    // when that has faded out.
                    let running = &lrt.transitions[f.transition as usize];
                    events.push(state_event(EventKind::TransitionInterrupted(running.label.clone()), layer, running.to, Some(f.from)));
                }
                events.push(state_event(EventKind::TransitionStarted(t.label.clone()), layer, t.to, Some(from)));
                events.push(state_event(EventKind::StateEntered(name(t.to)), layer, t.to, None));
                let old = core::mem::replace(&mut l.current, entered);
                // Sync group: a looping destination starts at the marker
                // phase of the state it leaves (instead of at `offset`).
                let group = lrt.states[old.state as usize].sync_group;
                if group.is_some() && group == lrt.states[t.to as usize].sync_group {
                    if let Some(p) = sync::phase_of(machine, layer, &self.variables, &old) {
                        sync::follow(machine, layer, &self.variables, &mut l.current, &p);
                    }
                }
                // What the new transition fades out: the held pose (an
                // interrupted fade) or the state it left.
                let mut fading_out = |state: u16, events: &mut EventBuffer| {
                    if let Some(oldest) = l.held_states.push(state) {
                        events.push(state_event(EventKind::StateExited(name(oldest)), layer, oldest, None));
                    }
                };
                let interrupted = l.fade.is_some();
                // An inertialised transition evaluates no source: what it
                // leaves shows only through the decaying offset.
                let inertial = t.inertialize && t.duration > 0.0;
                if interrupted || inertial {
                    if let Source::Live(s) = core::mem::replace(&mut l.source, Source::None) {
                        fading_out(s.state, events);
                    }
                    fading_out(old.state, events);
                }
                if t.duration <= 0.0 {
                    for &s in l.held_states.as_slice() {
                        events.push(state_event(EventKind::StateExited(name(s)), layer, s, None));
                    }
                    l.held_states.clear();
                    if !interrupted {
                        events.push(state_event(EventKind::StateExited(name(old.state)), layer, old.state, None));
                    }
                    events.push(state_event(EventKind::TransitionFinished(t.label.clone()), layer, t.to, Some(from)));
                    l.fade = None;
                    l.source = Source::None;
                } else {
                    if inertial {
                        l.source = Source::None;
                        l.inertial_generation = l.inertial_generation.wrapping_add(1);
                    } else if interrupted {
                        // Blend from the pose as it is now, held still, so
                        // nothing jumps and nothing freezes.
                        l.source = Source::Frozen;
                        l.freeze_generation = l.freeze_generation.wrapping_add(1);
                    } else {
                        l.source = Source::Live(old);
                    }
                    let inertial = inertial.then_some(dt);
                    l.fade = Some(Fade { transition: ti as u16, from, elapsed: 0.0, duration: t.duration, curve: t.curve, interruptible: t.interruptible, interruption: t.interruption, inertial });
                }
            }
            // Advance the playing states. Only the base layer's root motion is
            // returned: upper layers' blend spaces skip computing theirs.
            let weight = self.layers[layer].fade.map_or(1.0, |f| f.curve.apply((f.elapsed + dt) / f.duration));
            let variables = &self.variables;
            let matched = &mut self.matched;
            let l = &mut self.layers[layer];
            let base = layer == 0;
            let current_motion = advance(variables, machine, skeleton, layer, &mut l.current, dt, true, base.then_some(&mut self.root_cache), matched, events);
            let mut motion = current_motion;
            if let Source::Live(s) = &mut l.source {
                // The fading-out state's events fire while it still dominates.
                let mut uncached = RootMotionCache::default();
                let source_motion = advance(variables, machine, skeleton, layer, s, dt, weight < 0.5, base.then_some(&mut uncached), matched, events);
                motion = RootMotion::blend([(source_motion, 1.0 - weight), (current_motion, weight)].into_iter());
                // Sync group: the lighter state follows the heavier one's
                // marker phase (a leader past its last marker leads nothing).
                let group = lrt.states[s.state as usize].sync_group;
                if group.is_some() && group == lrt.states[l.current.state as usize].sync_group {
                    let (leader, follower) = if weight < 0.5 { (&*s, &mut l.current) } else { (&l.current, &mut *s) };
                    if let Some(p) = sync::phase_of(machine, layer, variables, leader).filter(|p| p.next.is_some()) {
                        sync::follow(machine, layer, variables, follower, &p);
                    }
                }
            }
            if let Some(f) = &mut l.fade {
                f.elapsed += dt;
                if f.elapsed >= f.duration {
                    let t = &lrt.transitions[f.transition as usize];
                    if let Source::Live(s) = core::mem::replace(&mut l.source, Source::None) {
                        events.push(state_event(EventKind::StateExited(name(s.state)), layer, s.state, None));
                    }
                    for &s in l.held_states.as_slice() {
                        events.push(state_event(EventKind::StateExited(name(s)), layer, s, None));
                    }
                    l.held_states.clear();
                    events.push(state_event(EventKind::TransitionFinished(t.label.clone()), layer, t.to, Some(f.from)));
                    l.source = Source::None;
                    l.fade = None;
                }
            }
            if layer == 0 {
                root = motion;
            }
        }
        root
    }
}

/// Advances one playing state; returns its root motion (identity unless it
/// extracts root motion; blend spaces compute it only when given a cache).
#[allow(clippy::too_many_arguments)]
fn advance<M: MathBackend>(
    variables: &[Value],
    machine: &StateMachine<M>,
    skeleton: &Skeleton<M>,
    layer: usize,
    active: &mut ActiveState<M>,
    dt: f32,
    fire_events: bool,
    root_cache: Option<&mut RootMotionCache<M>>,
    matched: &mut [Option<MatchedState<M>>],
    events: &mut EventBuffer,
) -> RootMotion<M> {
    let Some(state) = machine.layers.get(layer).and_then(|l| l.states.get(active.state as usize)) else { return RootMotion::identity() };
    let mut scratch = EventBuffer::default();
    let sink = if fire_events { events } else { &mut scratch };
    let first = sink.len();
    let origin = EventOrigin::new(Some(layer as u16), Some(active.state), None, None);
    match &state.motion {
        // No length: its normalized time stays 0 (`ExitTime` / `AtEnd`
        // never hold on an `Empty` state; the validator warns).
        MotionRt::Empty => RootMotion::identity(),
        MotionRt::Matching(m) => {
            let Some(Some(playback)) = matched.get_mut(m.slot as usize) else { return RootMotion::identity() };
            if active.player.take_started_pending() {
                playback.restart();
                sink.push(FiredEvent { kind: EventKind::Started, clip_time_seconds: 0.0, section: 0, origin });
            }
            let velocity = [float(variables, m.velocity_x), float(variables, m.velocity_z)];
            let turn = m.turn.map(|v| float(variables, v));
            let motion = advance_matching(m, playback, velocity, turn, skeleton, dt);
            active.normalized += dt as f64;
            let (clip, _) = playback.matcher.playing();
            for e in sink.events_from_mut(first) {
                e.origin = origin.with_clip(m.machine_clips.get(clip).map(|&c| c as u16));
            }
            motion
        }
        MotionRt::Clip { montage, speed, speed_variable } => {
            let s = speed * speed_variable.map_or(1.0, |v| float(variables, v));
            active.player.set_speed(s);
            let motion = active.player.update(montage, skeleton, &machine.clips, dt, sink);
            if montage.duration_seconds() > 0.0 {
                active.normalized += (dt * s.abs()) as f64 / montage.duration_seconds();
                if montage.loop_mode() == crate::sampling::LoopMode::Once {
                    // A play-once clip that finished has played all of itself.
                    active.normalized = active.normalized.min(1.0);
                }
            }
            for e in sink.events_from_mut(first) {
                let clip = montage.sections.get(e.section as usize).map(|s| s.clip as u16);
                e.origin = origin.with_clip(clip);
            }
            motion
        }
        MotionRt::BlendSpace { space, x, y, speed, root_motion, motions, tree } => {
            let mut weights = [0.0f32; MAX_BLEND_SPACE_SAMPLES];
            let weights = &mut weights[..space.samples().len()];
            leaf_weights(space, tree.as_deref(), [float(variables, *x), y.map_or(0.0, |y| float(variables, y))], variables, weights);
            let duration = cycle_duration(space, tree.as_deref(), &machine.clips, weights);
            if duration <= 0.0 {
                return RootMotion::identity();
            }
            let step = (dt * speed) as f64 / duration as f64;
            let (r0, r1) = (active.ratio, active.ratio + step);
            active.ratio = r1;
            active.normalized += step.abs();
            if active.player.take_started_pending() {
                sink.push(FiredEvent { kind: EventKind::Started, clip_time_seconds: 0.0, section: 0, origin });
            }
            // A lap of the blended cycle: `looped` per whole ratio crossed
            // (at most MAX_EVENT_LAPS per update).
            let (k0, k1) = (r0.floor() as i64, r1.floor() as i64);
            let laps = k1.saturating_sub(k0).unsigned_abs().min(crate::montage::timeline::MAX_EVENT_LAPS as u64);
            for _ in 0..laps {
                sink.push(FiredEvent { kind: EventKind::Looped, clip_time_seconds: 0.0, section: 0, origin });
            }
            // Clip events of the dominant sample, on its own timeline.
            if let Some((i, _)) = weights.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)) {
                let c = space.samples()[i].clip;
                let clip = &machine.clips[c];
                let d = clip.duration_seconds() as f64;
                let before = sink.len();
                crate::montage::fire_clip_events_repeating(clip, r0 * d, r1 * d, sink);
                for e in sink.events_from_mut(before) {
                    e.origin = origin.with_clip(Some(c as u16));
                }
            }
            match root_cache {
                Some(cache) if *root_motion == RootMotionMode::Extract => blend_space_root_motion_cached(space, skeleton, &machine.clips, motions, weights, r0, r1, cache),
                _ => RootMotion::identity(),
            }
        }
    }
}
