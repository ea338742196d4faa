//! State machines in RON: syntax and validation errors (each with what a
//! person needs to fix it), warnings, the size limit; round trips
//! (`roundtrip.rs`) and saved state (`snapshot.rs`) live in
//! `state_machine_ron/`.

mod support;

#[path = "state_machine_ron/roundtrip.rs"]
mod roundtrip;
#[path = "state_machine_ron/snapshot.rs"]
mod snapshot;

use std::sync::OnceLock;
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::state_machine::*;
use tromotion_core::*;

/// A small valid machine the error tests break one line at a time.
pub const BASE: &str = r#"// A test machine: locomotion and jump on the base layer, waving on top.
(
    variables: [
        (name: "speed", value: Float(0.0)),
        (name: "jump", value: Trigger),
        (name: "waving", value: Bool(false)),
        (name: "stance", value: Int(0)),
        (name: "tired", value: Float(0.0)),
    ],
    masks: {
        "UpperBody": (entries: [(joint: "spine")]),
    },
    layers: [
        (
            name: "base",
            initial: "Locomotion",
            states: [
                (
                    name: "Locomotion",
                    motion: BlendSpace1D(
                        variable: "speed",
                        samples: [("Idle", 0.0), ("Walk", 1.4), ("Run", 3.5)],
                        root_motion: Extract,
                    ),
                ),
                (name: "Jump", motion: Clip((clip: "Jump", loop_mode: Once, root_motion: Extract))),
            ],
            transitions: [
                (from: "Locomotion", to: "Jump", conditions: [Trigger("jump")], duration: 0.15, curve: Smooth),
                (from: "Jump", to: "Locomotion", conditions: [AtEnd], duration: 0.25),
            ],
        ),
        (
            name: "upper",
            mask: "UpperBody",
            weight: 0.8,
            initial: "Rest",
            states: [
                (name: "Rest", motion: Empty),
                (name: "Wave", motion: Clip((clip: "Wave", loop_mode: Repeat))),
            ],
            transitions: [
                (from: "Rest", to: "Wave", conditions: [Bool(var: "waving", value: true)], duration: 0.3),
                (from: "Wave", to: "Rest", conditions: [Bool(var: "waving", value: false)], duration: 0.4, curve: Smooth),
            ],
        ),
    ],
)
"#;

/// The demo character's skeleton and clips, imported once.
pub struct Rig {
    pub skeleton: Skeleton,
    pub clips: Vec<Clip>,
}

pub fn rig() -> &'static Rig {
    static RIG: OnceLock<Rig> = OnceLock::new();
    RIG.get_or_init(|| {
        let import = import_file::<GlamBackend>(support::demo_character(), &ImportOptions::default()).unwrap();
        let clips = import.clips.iter().map(|c| c.clip.clone()).collect();
        Rig { skeleton: import.skeletons[0].skeleton.clone(), clips }
    })
}

/// `text` with the one occurrence of `from` replaced by `to`.
pub fn edit(text: &str, from: &str, to: &str) -> String {
    assert_eq!(text.matches(from).count(), 1, "'{from}' must occur exactly once");
    text.replacen(from, to, 1)
}

/// 1-based line and column of the one occurrence of `needle`.
fn position_of(text: &str, needle: &str) -> (usize, usize) {
    assert_eq!(text.matches(needle).count(), 1, "'{needle}' must occur exactly once");
    let at = text.find(needle).unwrap();
    let line = text[..at].matches('\n').count() + 1;
    let column = at - text[..at].rfind('\n').map_or(0, |n| n + 1) + 1;
    (line, column)
}

pub fn load(text: &str) -> Result<StateMachine, LoadError> {
    let rig = rig();
    StateMachine::from_ron(text, "broken.sm.ron", &rig.skeleton, &rig.clips)
}

/// The validation error of `text` and the load error's message.
fn invalid(text: &str) -> (StateMachineError, String) {
    match load(text) {
        Err(e @ LoadError::Invalid { .. }) => {
            let message = e.to_string();
            let LoadError::Invalid { file, source } = e else { unreachable!() };
            assert_eq!(file, "broken.sm.ron");
            assert!(message.starts_with("broken.sm.ron: "), "{message}");
            (source, message)
        }
        Err(e) => panic!("expected a validation error, got {e}"),
        Ok(_) => panic!("expected a validation error, the machine loaded"),
    }
}

#[test]
fn the_base_machine_is_valid_and_warning_free() {
    let machine = load(BASE).unwrap_or_else(|e| panic!("{e}"));
    assert!(machine.warnings().is_empty(), "{:?}", machine.warnings());
    assert_eq!(machine.layer_count(), 2);
}

#[test]
fn syntax_errors_point_at_the_line_and_column() {
    // (what is wrong, replaced text, replacement, the token the error is at,
    // lines between that token and the reported line, what the message says)
    let cases: &[(&str, &str, &str, &str, usize, &[&str])] = &[
        ("missing comma", r#"(name: "jump", value"#, r#"(name: "jump" value"#, "value: Trigger", 0, &["Expected comma"]),
        (
            "missing opening paren",
            r#"Clip((clip: "Jump", loop_mode: Once, root_motion: Extract))),"#,
            r#"Clip(clip: "Jump", loop_mode: Once, root_motion: Extract)),"#,
            r#"clip: "Jump""#,
            0,
            &["ClipMotion", "clip"],
        ),
        // The state's `)` is missing: the parser notices on the next line,
        // where it finds `]` instead of another field.
        (
            "missing closing paren",
            r#"root_motion: Extract))),"#,
            r#"root_motion: Extract)),"#,
            r#"(name: "Jump""#,
            1,
            &["Expected identifier"],
        ),
        (
            "unterminated string",
            r#"(var: "waving", value: false)"#,
            r#"(var: "waving, value: false)"#,
            r#""waving, value"#,
            0,
            &["Expected end of string"],
        ),
        ("enum variant typo", r#"Trigger("jump")"#, r#"Trigerr("jump")"#, "Trigerr", 0, &["Trigerr", "`Trigger`", "`AtEnd`"]),
        ("variable type typo", r#""tired", value: Float"#, r#""tired", value: Flaot"#, "Flaot", 0, &["Flaot", "`Float`", "`Trigger`"]),
        ("unknown field", "[AtEnd], duration: 0.25", "[AtEnd], durration: 0.25", "durration", 0, &["durration", "`duration`", "`offset`"]),
        ("unknown field in a mask", r#"(joint: "spine")"#, r#"(joint: "spine", subtre: false)"#, "subtre", 0, &["subtre", "`subtree`"]),
        ("unknown field in a motion", r#"variable: "speed","#, r#"variable: "speed", sped: 2.0,"#, "sped", 0, &["sped", "`speed`"]),
        ("wrong type", "[AtEnd], duration: 0.25", r#"[AtEnd], duration: "fast""#, r#""fast""#, 0, &["Expected float"]),
        ("string without quotes", r#"initial: "Rest""#, "initial: Rest", "Rest,", 0, &["Expected string"]),
        (
            "duplicate mask",
            r#""UpperBody": (entries: [(joint: "spine")]),"#,
            r#""UpperBody": (entries: [(joint: "spine")]), "UpperBody": (entries: [(joint: "head")]),"#,
            r#"(joint: "head")"#,
            0,
            &["mask 'UpperBody' is defined twice"],
        ),
    ];
    for &(what, from, to, at, line_delta, needles) in cases {
        let text = edit(BASE, from, to);
        let (at_line, at_column) = position_of(&text, at);
        let err = match load(&text) {
            Err(e) => e,
            Ok(_) => panic!("{what}: loaded"),
        };
        let message = err.to_string();
        let LoadError::Ron(RonError::Syntax { file, line, column, message: code }) = err else { panic!("{what}: expected a syntax error, got {message}") };
        assert_eq!(file, "broken.sm.ron", "{what}");
        assert_eq!(line, at_line + line_delta, "{what}: {message}\n{}", text.lines().nth(line - 1).unwrap_or(""));
        if line_delta == 0 {
            // At the token or within a few columns of it (ron reports some
            // errors at the whitespace before a value or at the entry's end).
            let near = at_column.saturating_sub(2)..=at_column + at.len() + 30;
            assert!(near.contains(&column), "{what}: column {column}, token at {at_column}: {message}");
        }
        assert!(message.starts_with(&format!("broken.sm.ron:{line}:{column}: ")), "{what}: {message}");
        for n in needles {
            assert!(code.contains(n), "{what}: '{n}' not in {message}");
        }
    }
}

#[test]
fn a_missing_required_field_is_a_syntax_error() {
    let err = StateMachineDefinition::from_ron("(variables: [])", "no-layers.ron").unwrap_err();
    assert!(matches!(&err, RonError::Syntax { line: 1, message, .. } if message.contains("layers")), "{err}");
}

#[test]
fn files_over_the_size_limit_are_rejected_before_parsing() {
    let mut text = String::from(BASE);
    text.push_str(&" ".repeat(MAX_RON_BYTES - text.len()));
    assert!(StateMachineDefinition::from_ron(&text, "big.ron").is_ok(), "exactly at the limit");
    text.push(' ');
    let err = StateMachineDefinition::from_ron(&text, "big.ron").unwrap_err();
    assert_eq!(err, RonError::TooLarge { file: "big.ron".into(), size: MAX_RON_BYTES + 1 });
    let message = err.to_string();
    assert!(message.contains("big.ron") && message.contains(&MAX_RON_BYTES.to_string()), "{message}");
    assert!(matches!(load(&text), Err(LoadError::Ron(RonError::TooLarge { size, .. })) if size == MAX_RON_BYTES + 1));
}

#[test]
fn unknown_names_list_the_valid_choices() {
    // (replaced, replacement, kind, unknown name, a valid name, context)
    let cases = [
        (r#"initial: "Locomotion""#, r#"initial: "Locomotoin""#, "state", "Locomotoin", "Locomotion", "layer 'base' initial"),
        (r#"(from: "Jump""#, r#"(from: "Jmup""#, "state", "Jmup", "Jump", "transition 1 (Jmup -> Locomotion)"),
        (r#"to: "Jump""#, r#"to: "Jmup""#, "state", "Jmup", "Jump", "transition 0 (Locomotion -> Jmup)"),
        (r#"to: "Wave""#, r#"to: "Waev""#, "state", "Waev", "Wave", "layer 'upper' transition 0"),
        (r#"Trigger("jump")"#, r#"Trigger("jupm")"#, "variable", "jupm", "jump", "layer 'base' transition 0"),
        (r#"variable: "speed""#, r#"variable: "sped""#, "variable", "sped", "speed", "state 'Locomotion'"),
        (r#"(var: "waving", value: true)"#, r#"(var: "wavin", value: true)"#, "variable", "wavin", "waving", "layer 'upper'"),
        (r#"("Walk", 1.4)"#, r#"("Wlak", 1.4)"#, "clip", "Wlak", "Walk", "state 'Locomotion'"),
        (r#"(clip: "Wave""#, r#"(clip: "wave""#, "clip", "wave", "Wave", "state 'Wave'"),
        (r#"mask: "UpperBody""#, r#"mask: "UpperBdy""#, "mask", "UpperBdy", "UpperBody", "layer 'upper'"),
    ];
    for (from, to, kind, name, valid_name, where_) in cases {
        let (err, message) = invalid(&edit(BASE, from, to));
        let StateMachineError::Unknown { what, name: n, valid, context } = &err else { panic!("{to}: {message}") };
        assert_eq!((*what, n.as_str()), (kind, name), "{message}");
        assert!(valid.iter().any(|v| v == valid_name), "{to}: {valid:?}");
        assert!(context.contains(where_), "{to}: context '{context}'");
        assert!(message.contains(&format!("unknown {kind} '{name}'")) && message.contains(valid_name), "{message}");
    }
    // A transition's `from` may also be "*", and says so.
    let (err, _) = invalid(&edit(BASE, r#"(from: "Jump""#, r#"(from: "Jmup""#));
    assert!(matches!(&err, StateMachineError::Unknown { valid, .. } if valid.contains(&"*".to_owned()) && valid.contains(&"Locomotion".to_owned())));
    // A joint inside a mask.
    let (err, message) = invalid(&edit(BASE, r#"(joint: "spine")"#, r#"(joint: "spien")"#));
    let StateMachineError::Mask { mask, source: MaskError::UnknownJoint { name, valid } } = &err else { panic!("{message}") };
    assert_eq!((mask.as_str(), name.as_str()), ("UpperBody", "spien"));
    assert!(valid.iter().any(|v| v == "spine") && valid.iter().any(|v| v == "shoulder.L"), "{valid:?}");
    assert!(message.contains("mask 'UpperBody'") && message.contains("'spien'") && message.contains("spine"), "{message}");
}

#[test]
fn variables_of_the_wrong_type_are_rejected() {
    // (replaced, replacement, variable, declared type, required type)
    let cases = [
        (r#"Bool(var: "waving", value: true)"#, r#"Float(var: "waving", op: Gt, value: 0.5)"#, "waving", "Bool", "Float"),
        (r#"Trigger("jump")"#, r#"Trigger("speed")"#, "speed", "Float", "Trigger"),
        (r#"(clip: "Wave", loop_mode: Repeat)"#, r#"(clip: "Wave", loop_mode: Repeat, speed_variable: "jump")"#, "jump", "Trigger", "Float"),
        (r#"Bool(var: "waving", value: false)"#, r#"Bool(var: "stance", value: false)"#, "stance", "Int", "Bool"),
        (r#"Trigger("jump")"#, r#"Int(var: "tired", op: Ge, value: 1)"#, "tired", "Float", "Int"),
        (r#"variable: "speed""#, r#"variable: "stance""#, "stance", "Int", "Float"),
    ];
    for (from, to, var, declared, required) in cases {
        let (err, message) = invalid(&edit(BASE, from, to));
        assert!(
            matches!(&err, StateMachineError::TypeMismatch { name, actual, expected, .. } if name == var && *actual == declared && *expected == required),
            "{to}: {err:?}"
        );
        assert!(message.contains(&format!("variable '{var}' is {declared} but is used as {required}")), "{message}");
    }
}

#[test]
fn duplicate_names_are_rejected() {
    let cases = [
        (r#"(name: "tired", value: Float(0.0)),"#, r#"(name: "tired", value: Float(0.0)), (name: "speed", value: Float(1.0)),"#, "variable", "speed", ""),
        (r#"name: "upper","#, r#"name: "base","#, "layer", "base", ""),
        (r#"(name: "Wave", motion"#, r#"(name: "Rest", motion"#, "state", "Rest", " in layer 'upper'"),
    ];
    for (from, to, kind, name, where_) in cases {
        let (err, message) = invalid(&edit(BASE, from, to));
        assert_eq!(err, StateMachineError::Duplicate { what: kind, name: name.into(), context: where_.into() }, "{message}");
        assert!(message.contains(&format!("{kind} '{name}' is defined twice")) && message.contains("unique"), "{message}");
    }
}

#[test]
fn numbers_out_of_range_are_rejected() {
    // (replaced, replacement, which value, where, the rule's wording)
    let cases = [
        ("[AtEnd], duration: 0.25", "[AtEnd], duration: -0.25", "duration", "transition 1 (Jump -> Locomotion)", ">= 0"),
        ("[AtEnd], duration: 0.25", "[AtEnd], duration: NaN", "duration", "transition 1", ">= 0"),
        ("[AtEnd], duration: 0.25", "[AtEnd], duration: inf", "duration", "transition 1", ">= 0"),
        ("duration: 0.15,", "duration: 0.15, offset: 1.5,", "offset", "transition 0 (Locomotion -> Jump)", "0..=1"),
        ("duration: 0.15,", "duration: 0.15, offset: -0.1,", "offset", "transition 0", "0..=1"),
        ("weight: 0.8,", "weight: 1.5,", "weight", "layer 'upper'", "0..=1"),
        ("weight: 0.8,", "weight: -0.1,", "weight", "layer 'upper'", "0..=1"),
        ("weight: 0.8,", "weight: NaN,", "weight", "layer 'upper'", "0..=1"),
        ("root_motion: Extract))", "root_motion: Extract, speed: NaN))", "speed", "state 'Jump'", "finite"),
        (r#"variable: "speed","#, r#"variable: "speed", speed: inf,"#, "speed", "state 'Locomotion'", "finite"),
        (r#""tired", value: Float(0.0)"#, r#""tired", value: Float(NaN)"#, "default value", "variable 'tired'", "finite"),
        ("[AtEnd]", "[ExitTime(-1.0)]", "exit time", "transition 1", ">= 0"),
        (r#"Trigger("jump")"#, r#"Float(var: "speed", op: Eq, value: 1.0, tolerance: -0.1)"#, "tolerance", "transition 0", ">= 0"),
        (r#"Trigger("jump")"#, r#"Float(var: "speed", op: Gt, value: NaN)"#, "value", "transition 0", "finite"),
    ];
    for (from, to, which, where_, rule_text) in cases {
        let (err, message) = invalid(&edit(BASE, from, to));
        let StateMachineError::BadValue { what, value, rule, context } = &err else { panic!("{to}: {message}") };
        assert_eq!(*what, which, "{message}");
        assert!(context.contains(where_), "{to}: context '{context}'");
        assert!(rule.contains(rule_text), "{to}: rule '{rule}'");
        assert!(message.contains(&format!("{which} is {value}")) && message.contains(rule_text), "{message}");
    }
}

#[test]
fn layer_structure_errors() {
    assert!(matches!(load("(layers: [])"), Err(LoadError::Invalid { source: StateMachineError::NoLayers, .. })));
    assert!(StateMachineError::NoLayers.to_string().contains("add at least one layer"));
    let states = "                (name: \"Rest\", motion: Empty),\n                (name: \"Wave\", motion: Clip((clip: \"Wave\", loop_mode: Repeat))),\n";
    let (err, message) = invalid(&edit(BASE, states, ""));
    assert_eq!(err, StateMachineError::EmptyLayer { layer: "upper".into() });
    assert!(message.contains("layer 'upper' has no states"), "{message}");
    // 8 layers are fine, 9 are not.
    let rig = rig();
    let mut definition = StateMachineDefinition::from_ron(BASE, "base.ron").unwrap();
    for i in 2..MAX_LAYERS {
        let mut layer = definition.layers[1].clone();
        layer.name = format!("upper{i}");
        definition.layers.push(layer);
    }
    assert_eq!(definition.layers.len(), 8);
    let machine = StateMachine::new(definition.clone(), &rig.skeleton, &rig.clips).unwrap_or_else(|e| panic!("{e}"));
    let (mut instance, mut context) = (StateMachineInstance::new(&machine), StateMachineContext::new(&machine, &rig.skeleton));
    let mut pose = rig.skeleton.rest_pose().to_vec();
    instance.set_bool(&machine, "waving", true).unwrap();
    instance.update(&machine, &rig.skeleton, 0.1, &mut EventBuffer::with_capacity(64));
    instance.evaluate(&machine, &rig.skeleton, &mut context, &mut pose).unwrap();
    let mut layer = definition.layers[1].clone();
    layer.name = "one too many".into();
    definition.layers.push(layer);
    let err = StateMachine::new(definition, &rig.skeleton, &rig.clips).unwrap_err();
    assert!(matches!(err, StateMachineError::BadValue { what: "layer count", value: 9.0, .. }), "{err:?}");
    assert!(err.to_string().contains("at most 8 layers"), "{err}");
}

#[test]
fn blend_space_samples_at_one_position_are_rejected() {
    let (err, message) = invalid(&edit(BASE, r#"("Run", 3.5)"#, r#"("Run", 1.4)"#));
    let StateMachineError::BlendSpace { context, source: BlendSpaceError::DuplicatePosition { first, second } } = &err else { panic!("{message}") };
    assert!(context.contains("state 'Locomotion'"), "{context}");
    assert_ne!(first, second);
    assert!(message.contains("Locomotion") && message.contains("same position"), "{message}");
}

#[test]
fn suspicious_but_legal_machines_load_with_warnings() {
    let orphan = r#"(name: "Jump", motion: Clip((clip: "Jump", loop_mode: Once, root_motion: Extract))),"#;
    let text = edit(BASE, orphan, &format!("{orphan}\n                (name: \"Orphan\", motion: Clip((clip: \"Idle\", loop_mode: Repeat))),"));
    let machine = load(&text).unwrap_or_else(|e| panic!("{e}"));
    let expected = StateMachineWarning::UnreachableState { layer: "base".into(), state: "Orphan".into() };
    assert_eq!(machine.warnings(), [expected.clone()]);
    assert!(expected.to_string().contains("'Orphan' is unreachable"), "{expected}");
    // A transition from any state reaches it.
    let text = edit(&text, "duration: 0.25),", "duration: 0.25),\n                (from: \"*\", to: \"Orphan\", conditions: [Int(var: \"stance\", op: Eq, value: 3)]),");
    assert!(load(&text).unwrap().warnings().is_empty());
    // AtEnd on a looping clip.
    for mode in ["Repeat", "PingPong"] {
        let text = edit(BASE, "loop_mode: Once", &format!("loop_mode: {mode}"));
        let machine = load(&text).unwrap_or_else(|e| panic!("{e}"));
        let expected = StateMachineWarning::AtEndOnLoopingState { layer: "base".into(), state: "Jump".into() };
        assert_eq!(machine.warnings(), [expected.clone()], "{mode}");
        assert!(expected.to_string().contains("looping"), "{expected}");
    }
}

/// Every error and warning of `text` in one run.
fn report(text: &str) -> ValidationReport {
    let rig = rig();
    let definition = StateMachineDefinition::from_ron(text, "broken.sm.ron").unwrap_or_else(|e| panic!("{e}"));
    StateMachine::validate(&definition, &rig.skeleton, &rig.clips)
}

#[test]
fn validation_reports_every_error_of_a_file_at_once() {
    let mut text = edit(BASE, r#"("Walk", 1.4)"#, r#"("Wlak", 1.4)"#);
    text = edit(&text, r#"to: "Jump""#, r#"to: "Jmup""#);
    text = edit(&text, r#"Bool(var: "waving", value: true)"#, r#"Bool(var: "speed", value: true)"#);
    text = edit(&text, "weight: 0.8", "weight: 1.5");
    text = edit(&text, r#"mask: "UpperBody""#, r#"mask: "Upper""#);
    let r = report(&text);
    let messages: Vec<String> = r.errors.iter().map(ToString::to_string).collect();
    assert_eq!(r.errors.len(), 5, "{messages:#?}");
    for needle in ["unknown clip 'Wlak'", "unknown state 'Jmup'", "'speed' is Float but is used as Bool", "weight is 1.5", "unknown mask 'Upper'"] {
        assert!(messages.iter().any(|m| m.contains(needle)), "'{needle}' not in {messages:#?}");
    }
    // `new` still returns the first.
    assert!(load(&text).unwrap_err().to_string().contains("Wlak"));
    // A valid machine has no errors.
    assert!(report(BASE).errors.is_empty());
}

#[test]
fn warnings_for_play_once_idles_ends_that_never_come_instant_cycles_and_empty_masks() {
    // A clip state without loop_mode on a (glTF, play-once) clip: it would freeze after one pass.
    let text = edit(BASE, r#"(clip: "Wave", loop_mode: Repeat)"#, r#"(clip: "Wave")"#);
    let w = load(&text).unwrap().warnings().to_vec();
    assert_eq!(w, [StateMachineWarning::ClipPlaysOnce { layer: "upper".into(), state: "Wave".into(), clip: "Wave".into() }]);
    assert!(w[0].to_string().contains("loop_mode: Repeat"), "{}", w[0]);
    // AtEnd on a blend space; AtEnd / ExitTime on Empty; ExitTime > 1 on a play-once clip.
    let text = edit(BASE, r#"(from: "Locomotion", to: "Jump", conditions: [Trigger("jump")]"#, r#"(from: "Locomotion", to: "Jump", conditions: [AtEnd]"#);
    assert_eq!(load(&text).unwrap().warnings(), [StateMachineWarning::AtEndOnBlendSpace { layer: "base".into(), state: "Locomotion".into() }]);
    let text = edit(BASE, r#"conditions: [Bool(var: "waving", value: true)]"#, r#"conditions: [ExitTime(0.5)]"#);
    let w = load(&text).unwrap().warnings().to_vec();
    assert!(matches!(&w[..], [StateMachineWarning::NeverHolds { condition, .. }] if condition == "ExitTime(0.5)"), "{w:?}");
    let text = edit(BASE, "conditions: [AtEnd]", "conditions: [ExitTime(1.5)]");
    let w = load(&text).unwrap().warnings().to_vec();
    assert!(matches!(&w[..], [StateMachineWarning::NeverHolds { condition, .. }] if condition == "ExitTime(1.5)"), "{w:?}");
    // Two unconditional instant transitions forming a cycle.
    let text = edit(BASE, r#"conditions: [Bool(var: "waving", value: true)], duration: 0.3"#, "duration: 0");
    let text = edit(&text, r#"conditions: [Bool(var: "waving", value: false)], duration: 0.4"#, "duration: 0");
    let w = load(&text).unwrap().warnings().to_vec();
    assert!(matches!(&w[..], [StateMachineWarning::InstantCycle { states, .. }] if states.len() == 3), "{w:?}");
    assert!(w[0].to_string().contains("Rest -> Wave -> Rest"), "{}", w[0]);
    // A mask whose only entry has weight 0.
    let text = edit(BASE, r#"(entries: [(joint: "spine")])"#, r#"(entries: [(joint: "spine", weight: 0.0)])"#);
    assert_eq!(load(&text).unwrap().warnings(), [StateMachineWarning::EmptyMask { mask: "UpperBody".into() }]);
}
