//! The RON format: reading (with line and column on syntax errors) and
//! writing state machine definitions. See `docs/state-machines.md`.

use super::compile::{StateMachine, StateMachineError};
use super::definition::StateMachineDefinition;
use crate::clip::Clip;
use crate::math::MathBackend;
use crate::skeleton::Skeleton;
use crate::ron_file::{options, parse, RonError};
use ron::extensions::Extensions;

/// Why a RON state machine could not be loaded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LoadError {
    /// The text is not a valid definition.
    #[error(transparent)]
    Ron(#[from] RonError),
    /// The definition does not fit the skeleton and clips.
    #[error("{file}: {source}")]
    Invalid {
        /// The file.
        file: String,
        /// Why.
        source: StateMachineError,
    },
}


impl StateMachineDefinition {
    /// Parses RON text. `file` names the source in errors.
    pub fn from_ron(text: &str, file: &str) -> Result<Self, RonError> {
        parse(text, file)
    }

    /// Writes the definition as pretty RON that [`StateMachineDefinition::from_ron`]
    /// reads back identically.
    pub fn to_ron(&self) -> String {
        let config = ron::ser::PrettyConfig::new().struct_names(false).extensions(Extensions::IMPLICIT_SOME).indentor("    ".to_owned());
        // Serialising plain data cannot fail; fall back to the compact form.
        options().to_string_pretty(self, config).unwrap_or_else(|e| format!("// serialisation failed: {e}\n"))
    }
}

impl<M: MathBackend> StateMachine<M> {
    /// Parses and validates a RON state machine for `skeleton` and `clips`.
    pub fn from_ron(text: &str, file: &str, skeleton: &Skeleton<M>, clips: &[Clip<M>]) -> Result<Self, LoadError> {
        let definition = StateMachineDefinition::from_ron(text, file)?;
        StateMachine::new(definition, skeleton, clips).map_err(|source| LoadError::Invalid { file: file.into(), source })
    }

    /// [`StateMachine::from_ron`] with motion databases for its
    /// `MotionMatching(...)` states (see [`StateMachine::with_databases`]).
    pub fn from_ron_with_databases(
        text: &str,
        file: &str,
        skeleton: &Skeleton<M>,
        clips: &[Clip<M>],
        databases: &[(&str, std::sync::Arc<crate::motion_matching::MotionDatabase>)],
    ) -> Result<Self, LoadError> {
        let definition = StateMachineDefinition::from_ron(text, file)?;
        StateMachine::with_databases(definition, skeleton, clips, databases).map_err(|source| LoadError::Invalid { file: file.into(), source })
    }
}
