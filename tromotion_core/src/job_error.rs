//! [`JobError`]: why a per-frame job refused its inputs (every job's
//! `validate()` returns it).

/// Why a job refused to run. Every job checks its inputs in `validate()`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JobError {
    /// A buffer's length does not match the skeleton's joint count (or the
    /// mesh's vertex count). Allocate buffers from the same skeleton / mesh.
    #[error("{what} has {actual} elements but {expected} are required")]
    LengthMismatch {
        /// Which buffer.
        what: &'static str,
        /// Its length.
        actual: usize,
        /// The required length.
        expected: usize,
    },
    /// The clip was built for a skeleton with a different joint count.
    #[error("clip '{clip}' was built for {clip_joints} joints but the skeleton has {skeleton_joints}; import the clip for this skeleton")]
    SkeletonMismatch {
        /// The clip's name.
        clip: String,
        /// Joints the clip expects.
        clip_joints: usize,
        /// Joints the skeleton has.
        skeleton_joints: usize,
    },
    /// A time or weight input is NaN or infinite.
    #[error("{what} is {value}, which is not finite")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// The value.
        value: f32,
    },
    /// A weight is negative, NaN or infinite.
    #[error("{what} has weight {value}; weights must be finite and >= 0")]
    BadWeight {
        /// Which input.
        what: &'static str,
        /// The offending weight.
        value: f32,
    },
    /// A joint index in the input is outside the skeleton.
    #[error("{what}: joint index {joint} is out of range (the skeleton has {joint_count} joints)")]
    JointOutOfRange {
        /// Which input.
        what: &'static str,
        /// The offending index.
        joint: usize,
        /// The skeleton's joint count.
        joint_count: usize,
    },
}
