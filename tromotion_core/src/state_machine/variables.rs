//! Checking a variable change against a machine without an instance (for
//! engines that queue changes and apply them later by id).

use super::compile::{StateMachine, VariableId};
use super::instance::{Value, VariableError};
use crate::math::MathBackend;

impl VariableId {
    /// The variable's index (its position in the machine's variable list).
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl<M: MathBackend> StateMachine<M> {
    /// Number of variables.
    pub fn variable_count(&self) -> usize {
        self.variables.len()
    }
    /// Resolves `name` and checks that `value` fits it (type, finite floats):
    /// the id to set it with ([`super::StateMachineInstance::set_by_id`]).
    /// A [`Value::Trigger`] of either state fires the trigger.
    pub fn check_value(&self, name: &str, value: Value) -> Result<VariableId, VariableError> {
        let Some(&i) = self.variable_index.get(name) else {
            return Err(VariableError::Unknown { name: name.into(), valid: self.variable_names().map(str::to_owned).collect() });
        };
        let expected = Value::from_default(self.variables[i as usize].default);
        if core::mem::discriminant(&expected) != core::mem::discriminant(&value) {
            return Err(VariableError::WrongType { name: name.into(), actual: expected.type_name(), expected: value.type_name() });
        }
        if let Value::Float(x) = value {
            if !x.is_finite() {
                return Err(VariableError::NotFinite { name: name.into(), value: x });
            }
        }
        Ok(VariableId(i))
    }
}
