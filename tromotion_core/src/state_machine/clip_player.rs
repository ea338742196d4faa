//! A state machine generated for a model that has none: every clip a
//! looping state, chosen by the Int variable `clip` (its index in the list),
//! with cross-fades, so any model's clips can be played without writing a
//! machine first.

use super::definition::*;

/// The variable that picks the clip (an index into the clip list).
pub const CLIP_VARIABLE: &str = "clip";

/// Cross-fade between clips, seconds.
pub const CLIP_PLAYER_FADE_SECONDS: f32 = 0.25;

impl StateMachineDefinition {
    /// A machine playing `clips` (names as the model's animations): one
    /// looping state per clip, named after it (a repeated name gets ` (2)`,
    /// ` (3)`, …), the first playing at the start; setting the Int variable
    /// [`CLIP_VARIABLE`] to `i` cross-fades to clip `i` in
    /// [`CLIP_PLAYER_FADE_SECONDS`]. No clips: one `Empty` state (the rest
    /// pose).
    pub fn clip_player<'a>(clips: impl IntoIterator<Item = &'a str>) -> Self {
        let mut states: Vec<StateDef> = Vec::new();
        let mut transitions = Vec::new();
        for (i, clip) in clips.into_iter().enumerate() {
            let mut name = clip.to_owned();
            let mut k = 2;
            while states.iter().any(|s| s.name == name) {
                name = format!("{clip} ({k})");
                k += 1;
            }
            let motion = Motion::Clip(ClipMotion {
                clip: clip.to_owned(),
                speed: 1.0,
                speed_variable: None,
                loop_mode: Some(crate::loop_mode::LoopMode::Repeat),
                root_motion: Default::default(),
                root_joint: None,
            });
            transitions.push(TransitionDef {
                from: "*".into(),
                to: name.clone(),
                conditions: vec![Condition::Int { var: CLIP_VARIABLE.into(), op: Compare::Eq, value: i as i32 }],
                duration: CLIP_PLAYER_FADE_SECONDS,
                curve: FadeCurve::Smooth,
                offset: 0.0,
                interruptible: true,
                interruption: Interruption::default(),
                except: Vec::new(),
                inertialize: false,
            });
            states.push(StateDef { name, motion, sync_group: None });
        }
        if states.is_empty() {
            states.push(StateDef { name: "Rest".into(), motion: Motion::Empty, sync_group: None });
        }
        let layer = LayerDef {
            name: "clips".into(),
            weight: 1.0,
            mask: None,
            blend: LayerBlend::Override,
            initial: states[0].name.clone(),
            states,
            transitions,
        };
        Self {
            variables: vec![VariableDef { name: CLIP_VARIABLE.into(), value: VariableValue::Int(0), damping: 0.0 }],
            masks: Default::default(),
            layers: vec![layer],
            sync_markers: Default::default(),
        }
    }
}
