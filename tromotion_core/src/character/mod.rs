//! One playing character: [`CharacterRuntime`] owns what a character needs
//! per frame and runs the whole frame in [`CharacterRuntime::run_frame`]
//! (file `runtime.rs`, the per-frame path top to bottom).
//!
//! ```
//! # use std::sync::Arc;
//! # use tromotion_core::*;
//! # use tromotion_core::character::*;
//! # use tromotion_core::state_machine::*;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mut raw = RawSkeleton::<GlamBackend>::new();
//! raw.add_joint("root", None, JointTransform::identity());
//! let skeleton = Arc::new(raw.build()?);
//! let clip = RawClip::<GlamBackend>::new("still", 1.0).build(1)?;
//! let machine = StateMachine::from_ron(r#"(layers: [(name: "base", initial: "A", states: [(name: "A", motion: Clip((clip: "still")))])])"#,
//!     "inline.sm.ron", &skeleton, &[clip])?;
//! let mut character = CharacterRuntime::with_state_machine(skeleton, Arc::new(machine));
//! let frame = character.run_frame(&FrameInput::new(1.0 / 60.0))?;
//! assert!(frame.updated && frame.local_to_model.len() == 1);
//! assert!(frame.skinning.is_none(), "no skinning stage unless built with SkinningOutput::ModelSpace");
//! # Ok(())
//! # }
//! ```

mod driver;
mod ik_stage;
mod runtime;

pub use driver::CharacterDriver;
pub use ik_stage::{CharacterIk, FootStatus};
pub use runtime::{CharacterError, CharacterRuntime, Frame, FrameInput, Placement, SkinningOutput, EVENT_CAPACITY};
