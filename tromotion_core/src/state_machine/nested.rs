//! Sub-state machines, compiled by flattening: a layer's nested machines
//! become plain states of the layer named by their path (`Combat/Draw`),
//! so the runtime (update, evaluate, events, snapshots) knows only flat
//! layers and a nested machine costs nothing extra per frame.
//!
//! The rules, for a sub-machine state `P`:
//! - a transition *to* `P` enters `P`'s initial state (recursively);
//! - a transition *from* `P` applies in every state inside `P`, or, with the
//!   condition `AtExit`, only in `P`'s exit states (recursively);
//! - inside `P`, `to: "../X"` leaves to state `X` of the enclosing machine
//!   (`../../X` two levels up) and `from: "*"` means any state of `P`;
//! - priority: an enclosing machine's transitions are checked before its
//!   sub-machines' own (so a `*->Death` or a parent's `Combat->Hit` always
//!   wins), each level in listed order;
//! - a state without `sync_group` inherits its sub-machine's.
//!
//! Transition events keep the transition's name as written, prefixed with
//! its sub-machine's path (`Combat/Draw->Swing`).

use super::compile::StateMachineError;
use super::definition::*;

/// Sub-machines nest at most this deep.
pub const MAX_NESTING: usize = 8;

/// A layer with its sub-machines flattened, and each transition's name as
/// written.
pub(crate) struct FlatLayer {
    pub layer: LayerDef,
    pub labels: Vec<String>,
}

/// True when the layer has sub-machines.
pub(crate) fn is_nested(layer: &LayerDef) -> bool {
    layer.states.iter().any(|s| matches!(s.motion, Motion::StateMachine(_)))
}

/// One machine level: its path prefix, states, exits and enclosing level.
struct Scope<'a> {
    prefix: String,
    states: &'a [StateDef],
    parent: Option<&'a Scope<'a>>,
}

impl Scope<'_> {
    fn find(&self, name: &str) -> Option<&StateDef> {
        self.states.iter().find(|s| s.name == name)
    }
    fn names(&self) -> Vec<String> {
        self.states.iter().map(|s| s.name.clone()).collect()
    }
}

fn sub(s: &StateDef) -> Option<&SubMachineDef> {
    match &s.motion {
        Motion::StateMachine(m) => Some(m),
        _ => None,
    }
}

/// Every leaf inside `state` (itself when it is not a sub-machine).
fn leaves(prefix: &str, state: &StateDef, out: &mut Vec<String>) {
    match sub(state) {
        Some(m) => {
            let p = format!("{prefix}{}/", state.name);
            for s in &m.states {
                leaves(&p, s, out);
            }
        }
        None => out.push(format!("{prefix}{}", state.name)),
    }
}

/// The leaf entered when a transition goes to `state`.
fn entry(prefix: &str, state: &StateDef) -> Option<String> {
    let mut prefix = prefix.to_owned();
    let mut state = state;
    for _ in 0..=MAX_NESTING {
        let Some(m) = sub(state) else { return Some(format!("{prefix}{}", state.name)) };
        prefix = format!("{prefix}{}/", state.name);
        match m.states.iter().find(|s| s.name == m.initial) {
            Some(s) => state = s,
            // (A missing initial state is reported where the sub-machine
            // is flattened.)
            None => return None,
        }
    }
    None
}

/// The leaves of `state`'s exit states (recursively), for `AtExit`.
fn exit_leaves(prefix: &str, state: &StateDef, out: &mut Vec<String>) {
    match sub(state) {
        Some(m) => {
            let p = format!("{prefix}{}/", state.name);
            for e in &m.exits {
                if let Some(s) = m.states.iter().find(|s| s.name == *e) {
                    exit_leaves(&p, s, out);
                }
            }
        }
        None => out.push(format!("{prefix}{}", state.name)),
    }
}

/// Resolves a destination written in `scope` (`"X"`, `"../X"`) to the
/// leaf it enters.
fn resolve_to(scope: &Scope, to: &str, context: &str, errors: &mut Vec<StateMachineError>) -> Option<String> {
    let mut scope = scope;
    let mut name = to;
    while let Some(rest) = name.strip_prefix("../") {
        match scope.parent {
            Some(p) => scope = p,
            None => {
                errors.push(StateMachineError::Nesting {
                    context: context.to_owned(),
                    problem: "'../' leaves a sub-machine, but this transition is not inside one",
                });
                return None;
            }
        }
        name = rest;
    }
    match scope.find(name) {
        Some(s) => entry(&scope.prefix, s),
        None => {
            let mut valid = scope.names();
            if scope.parent.is_some() {
                valid.push("../State (a state of the enclosing machine)".into());
            }
            errors.push(StateMachineError::Unknown { what: "state", name: to.to_owned(), valid, context: context.to_owned() });
            None
        }
    }
}

/// Flattens `layer` (unchanged, labels as written, when it has no
/// sub-machines).
pub(crate) fn flatten(layer: &LayerDef, errors: &mut Vec<StateMachineError>) -> FlatLayer {
    if !is_nested(layer) {
        let labels = layer.transitions.iter().map(|t| format!("{}->{}", t.from, t.to)).collect();
        return FlatLayer { layer: layer.clone(), labels };
    }
    let lctx = format!("layer '{}'", layer.name);
    let root = Scope { prefix: String::new(), states: &layer.states, parent: None };
    let mut flat = LayerDef { states: Vec::new(), transitions: Vec::new(), ..layer.clone() };
    let mut labels = Vec::new();
    flatten_states(&root, None, 0, &lctx, &mut flat.states, errors);
    // The layer's initial state may be a sub-machine: its entry leaf.
    match root.find(&layer.initial) {
        Some(s) => {
            if let Some(leaf) = entry("", s) {
                flat.initial = leaf;
            }
        }
        None => flat.initial = layer.initial.clone(), // reported by compile, with the valid names
    }
    flatten_transitions(&root, &layer.transitions, 0, &lctx, &mut flat.transitions, &mut labels, errors);
    FlatLayer { layer: flat, labels }
}

fn flatten_states(scope: &Scope, group: Option<&String>, depth: usize, lctx: &str, out: &mut Vec<StateDef>, errors: &mut Vec<StateMachineError>) {
    for s in scope.states {
        let sctx = format!("{lctx} state '{}{}'", scope.prefix, s.name);
        if s.name.contains('/') {
            errors.push(StateMachineError::Nesting {
                context: sctx.clone(),
                problem: "state names cannot contain '/' in a layer with sub-machines ('/' separates a sub-machine's path)",
            });
        }
        let group = s.sync_group.as_ref().or(group);
        match sub(s) {
            Some(m) => {
                if depth + 1 > MAX_NESTING {
                    errors.push(StateMachineError::Nesting { context: sctx, problem: "sub-machines nest at most 8 deep" });
                    continue;
                }
                if m.states.is_empty() {
                    errors.push(StateMachineError::Nesting { context: sctx, problem: "a sub-machine needs at least one state" });
                    continue;
                }
                let names: Vec<String> = m.states.iter().map(|s| s.name.clone()).collect();
                if !names.contains(&m.initial) {
                    errors.push(StateMachineError::Unknown {
                        what: "state",
                        name: m.initial.clone(),
                        valid: names.clone(),
                        context: format!("{sctx} initial"),
                    });
                }
                for e in &m.exits {
                    if !names.contains(e) {
                        errors.push(StateMachineError::Unknown { what: "state", name: e.clone(), valid: names.clone(), context: format!("{sctx} exits") });
                    }
                }
                let inner = Scope { prefix: format!("{}{}/", scope.prefix, s.name), states: &m.states, parent: Some(scope) };
                flatten_states(&inner, group, depth + 1, lctx, out, errors);
            }
            None => out.push(StateDef { name: format!("{}{}", scope.prefix, s.name), motion: s.motion.clone(), sync_group: group.cloned() }),
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn flatten_transitions(
    scope: &Scope,
    transitions: &[TransitionDef],
    depth: usize,
    lctx: &str,
    out: &mut Vec<TransitionDef>,
    labels: &mut Vec<String>,
    errors: &mut Vec<StateMachineError>,
) {
    let at_root = scope.parent.is_none();
    let where_ = if at_root { lctx.to_owned() } else { format!("{lctx} sub-machine '{}'", scope.prefix.trim_end_matches('/')) };
    for (ti, t) in transitions.iter().enumerate() {
        let tctx = format!("{where_} transition {ti} ({} -> {})", t.from, t.to);
        let label = format!("{}{}->{}", scope.prefix, t.from, t.to);
        let Some(to) = resolve_to(scope, &t.to, &tctx, errors) else { continue };
        let at_exit = t.conditions.iter().any(|c| matches!(c, Condition::AtExit));
        let conditions: Vec<Condition> = t.conditions.iter().filter(|c| !matches!(c, Condition::AtExit)).cloned().collect();
        // The states `except` names, as leaves.
        let mut except = Vec::new();
        for name in &t.except {
            match scope.find(name) {
                Some(s) => leaves(&scope.prefix, s, &mut except),
                None => errors.push(StateMachineError::Unknown { what: "state", name: name.clone(), valid: scope.names(), context: format!("{tctx} except") }),
            }
        }
        let sources: Vec<String> = if t.from == "*" {
            if at_exit {
                errors.push(StateMachineError::Nesting { context: tctx, problem: "AtExit needs a transition from a sub-machine state, not from \"*\"" });
                continue;
            }
            if at_root {
                // The layer's own "*": kept (the runtime applies it everywhere but `except`).
                out.push(TransitionDef { to, conditions, except, ..t.clone() });
                labels.push(label);
                continue;
            }
            let mut all = Vec::new();
            for s in scope.states {
                leaves(&scope.prefix, s, &mut all);
            }
            all.retain(|l| *l != to && !except.contains(l));
            all
        } else {
            if !t.except.is_empty() {
                // Reported by compile for flat layers too: only "*" has `except`.
                errors.push(StateMachineError::Nesting { context: tctx.clone(), problem: "except applies to transitions from \"*\" only" });
            }
            let Some(s) = scope.find(&t.from) else {
                errors.push(StateMachineError::Unknown {
                    what: "state",
                    name: t.from.clone(),
                    valid: scope.names().into_iter().chain(["*".to_owned()]).collect(),
                    context: tctx,
                });
                continue;
            };
            let mut from = Vec::new();
            match (sub(s), at_exit) {
                (Some(m), true) => {
                    if m.exits.is_empty() {
                        errors.push(StateMachineError::Nesting {
                            context: tctx,
                            problem: "AtExit on a sub-machine without exits: list its exit states in `exits`",
                        });
                        continue;
                    }
                    exit_leaves(&scope.prefix, s, &mut from);
                }
                (None, true) => {
                    errors.push(StateMachineError::Nesting {
                        context: tctx,
                        problem: "AtExit needs a transition from a sub-machine state (a state whose motion is StateMachine)",
                    });
                    continue;
                }
                _ => leaves(&scope.prefix, s, &mut from),
            }
            from
        };
        for from in sources {
            out.push(TransitionDef { from, to: to.clone(), conditions: conditions.clone(), except: Vec::new(), ..t.clone() });
            labels.push(label.clone());
        }
    }
    // Then each sub-machine's own transitions (lower priority).
    for s in scope.states {
        if let Some(m) = sub(s) {
            if depth + 1 > MAX_NESTING || m.states.is_empty() {
                continue;
            }
            let inner = Scope { prefix: format!("{}{}/", scope.prefix, s.name), states: &m.states, parent: Some(scope) };
            flatten_transitions(&inner, &m.transitions, depth + 1, lctx, out, labels, errors);
        }
    }
}
