//! The RON format: reading (with line and column on syntax errors) and
//! writing state machine definitions. See `docs/state-machines.md`.

use super::compile::{StateMachine, StateMachineError};
use super::definition::StateMachineDefinition;
use crate::clip::Clip;
use crate::math::MathBackend;
use crate::skeleton::Skeleton;
use ron::extensions::Extensions;

/// Largest RON file accepted (1 MiB): a hand-written machine is a few KiB.
pub const MAX_RON_BYTES: usize = 1 << 20;

/// A RON file that could not be read as a state machine definition.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RonError {
    /// Not valid RON, or not the schema (unknown field, wrong type, …).
    #[error("{file}:{line}:{column}: {message}")]
    Syntax {
        /// The file (or `<memory>`).
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser expected.
        message: String,
    },
    /// The file exceeds [`MAX_RON_BYTES`].
    #[error("{file}: {size} bytes is larger than the {MAX_RON_BYTES}-byte limit for state machine files")]
    TooLarge {
        /// The file.
        file: String,
        /// Its size.
        size: usize,
    },
}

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

fn options() -> ron::Options {
    ron::Options::default().with_default_extension(Extensions::IMPLICIT_SOME)
}

impl StateMachineDefinition {
    /// Parses RON text. `file` names the source in errors.
    pub fn from_ron(text: &str, file: &str) -> Result<Self, RonError> {
        if text.len() > MAX_RON_BYTES {
            return Err(RonError::TooLarge { file: file.into(), size: text.len() });
        }
        options().from_str(text).map_err(|e| RonError::Syntax { file: file.into(), line: e.span.start.line, column: e.span.start.col, message: e.code.to_string() })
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
}
