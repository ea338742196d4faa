//! Blend trees: a blend-space sample that is a blend space again (leaf
//! weights are products along the branch, each node driven by its own
//! variables) and samples with their own playback speed; the errors.
//!
//! Every clip holds joint 0 at a constant `x` (A 0, B 10, C 20), so the
//! evaluated `x` is the weighted mean of the clips' `x`.

mod support;

use tromotion_core::glam::Vec3;
use tromotion_core::state_machine::*;
use tromotion_core::*;

fn clip(name: &str, duration: f32, x: f32) -> Clip {
    let mut raw = RawClip::new(name, duration);
    raw.translations.push(RawTrack { joint: 0, interpolation: Interpolation::Linear, times: vec![0.0, duration], values: vec![Vec3::new(x, 0.0, 0.0); 2] });
    raw.build(2).unwrap()
}

fn rig() -> (Skeleton, Vec<Clip>) {
    (support::chain(2), vec![clip("A", 1.0, 0.0), clip("B", 2.0, 10.0), clip("C", 1.0, 20.0)])
}

fn machine(motion: &str) -> Result<StateMachine, String> {
    let (skeleton, clips) = rig();
    let text = format!(
        r#"(variables: [(name: "x", value: Float(0.5)), (name: "y", value: Float(0.25))], layers: [(name: "base", initial: "T", states: [(name: "T", motion: {motion})])])"#
    );
    StateMachine::from_ron(&text, "tree.sm.ron", &skeleton, &clips).map_err(|e| e.to_string())
}

const TREE: &str = r#"BlendSpace1D(variable: "x", samples: [("A", 0.0), ("Fast", 1.0)],
    nested: { "Fast": BlendSpace1D(variable: "y", samples: [("B", 0.0), ("C", 1.0)]) })"#;

#[test]
fn a_nested_blend_space_weighs_its_clips_by_the_product_along_the_branch() {
    let (skeleton, _) = rig();
    let m = machine(TREE).unwrap();
    let mut i = StateMachineInstance::new(&m);
    let mut ctx = StateMachineContext::new(&m, &skeleton);
    let mut pose = skeleton.rest_pose().to_vec();
    let mut ev = EventBuffer::with_capacity(16);
    i.update(&m, &skeleton, 0.1, &mut ev);
    i.evaluate(&m, &skeleton, &mut ctx, &mut pose).unwrap();
    let w: Vec<(&str, f32)> = i.blend_space_weights(&m, 0).into_iter().map(|(c, _, w)| (c, w)).collect();
    assert_eq!(w.iter().map(|x| x.0).collect::<Vec<_>>(), ["A", "B", "C"]);
    for (got, want) in w.iter().map(|x| x.1).zip([0.5, 0.375, 0.125]) {
        assert!((got - want).abs() < 1e-6, "{w:?}");
    }
    let x = pose[0].translation.x;
    assert!((x - (0.375 * 10.0 + 0.125 * 20.0)).abs() < 1e-4, "{x}");
    // The inner node follows its own variable.
    i.set_float(&m, "y", 1.0).unwrap();
    i.update(&m, &skeleton, 0.1, &mut ev);
    i.evaluate(&m, &skeleton, &mut ctx, &mut pose).unwrap();
    assert!((pose[0].translation.x - 10.0).abs() < 1e-4, "{}", pose[0].translation.x);
}

#[test]
fn a_sample_with_its_own_speed_shortens_the_cycle_while_it_dominates() {
    let (skeleton, _) = rig();
    // Only B (2 s) weighs at x = 1: at speed 2 its cycle lasts 1 s.
    let m = machine(r#"BlendSpace1D(variable: "x", samples: [("A", 0.0), ("B", 1.0)], speeds: { "B": 2.0 })"#).unwrap();
    let plain = machine(r#"BlendSpace1D(variable: "x", samples: [("A", 0.0), ("B", 1.0)])"#).unwrap();
    let mut ev = EventBuffer::with_capacity(16);
    let mut normalized = |m: &StateMachine| {
        let mut i = StateMachineInstance::new(m);
        i.set_float(m, "x", 1.0).unwrap();
        for _ in 0..5 {
            i.update(m, &skeleton, 0.1, &mut ev);
        }
        i.layer_status(0).unwrap().normalized_time
    };
    assert!((normalized(&m) - 0.5).abs() < 1e-5, "{}", normalized(&m));
    assert!((normalized(&plain) - 0.25).abs() < 1e-5);
}

#[test]
fn malformed_trees_are_typed_errors() {
    let e = machine(r#"BlendSpace1D(variable: "x", samples: [("A", 0.0), ("N", 1.0)], nested: { "N": Clip((clip: "B")) })"#).unwrap_err();
    assert!(e.contains("must be a BlendSpace1D or BlendSpace2D"), "{e}");
    let e = machine(r#"BlendSpace1D(variable: "x", samples: [("A", 0.0), ("B", 1.0)], speeds: { "Q": 2.0 })"#).unwrap_err();
    assert!(e.contains("unknown sample 'Q'") && e.contains("valid samples: A, B"), "{e}");
    let e = machine(r#"BlendSpace1D(variable: "x", samples: [("A", 0.0), ("B", 1.0)], speeds: { "B": 0.0 })"#).unwrap_err();
    assert!(e.contains("sample speed") && e.contains("> 0"), "{e}");
    let e = machine(r#"BlendSpace1D(variable: "x", samples: [("A", 0.0)], nested: { "Z": BlendSpace1D(variable: "y", samples: [("B", 0.0)]) })"#).unwrap_err();
    assert!(e.contains("nested") && e.contains("unknown sample 'Z'"), "{e}");
    let e = machine(
        r#"BlendSpace1D(variable: "x", samples: [("A", 0.0), ("N", 1.0)], nested: { "N": BlendSpace1D(variable: "y", samples: [("B", 0.0)], speed: 2.0) })"#,
    )
    .unwrap_err();
    assert!(e.contains("outermost"), "{e}");
    let e =
        machine(r#"BlendSpace1D(variable: "x", samples: [("A", 0.0), ("N", 1.0)], nested: { "N": BlendSpace1D(variable: "nope", samples: [("B", 0.0)]) })"#)
            .unwrap_err();
    assert!(e.contains("unknown variable 'nope'"), "{e}");
    // Five levels.
    let mut motion = r#"BlendSpace1D(variable: "x", samples: [("A", 0.0)])"#.to_owned();
    for _ in 0..4 {
        motion = format!(r#"BlendSpace1D(variable: "x", samples: [("A", 0.0), ("N", 1.0)], nested: {{ "N": {motion} }})"#);
    }
    let e = machine(&motion).unwrap_err();
    assert!(e.contains("at most 4 deep"), "{e}");
}
