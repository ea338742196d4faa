//! Debug drawing of skeletons with gizmos (feature `debug_draw`).

use crate::runtime::TroMotionRuntime;
use bevy::color::Color;
use bevy::ecs::prelude::*;
use bevy::gizmos::gizmos::Gizmos;
use bevy::prelude::GlobalTransform;

/// Add to a character to draw its skeleton (bones as lines, joints as points).
#[derive(Component, Clone, Copy, Debug)]
pub struct DrawSkeleton {
    /// Line colour.
    pub color: Color,
}

impl Default for DrawSkeleton {
    fn default() -> Self {
        Self { color: Color::srgb(1.0, 0.85, 0.1) }
    }
}

/// Draws the skeleton of every character with a [`DrawSkeleton`].
pub fn draw_skeletons(mut gizmos: Gizmos, characters: Query<(&TroMotionRuntime, &GlobalTransform, &DrawSkeleton)>) {
    for (runtime, global, style) in &characters {
        let (skeleton, model) = (runtime.skeleton(), runtime.model_matrices());
        let root = global.to_matrix();
        for j in 0..skeleton.joint_count() {
            let at = (root * model[j]).w_axis.truncate();
            if let Some(p) = skeleton.parent(j) {
                gizmos.line((root * model[p]).w_axis.truncate(), at, style.color);
            }
        }
    }
}
