//! # tromotion_bevy
//!
//! The Bevy 0.19 plugin of TroMotion. This first version wires the public,
//! ordered system sets the animation update will run in and re-exports the
//! core with Bevy's math types (glam 0.32: `Vec3`, `Quat`, `Mat4` pass straight
//! through, no conversion). Converting Bevy-loaded glTF skins and animations,
//! the per-character update and joint-matrix write-back come with the plugin
//! issue.
#![warn(missing_docs)]

use bevy::app::{AnimationSystems, App, Plugin, PostUpdate};
use bevy::ecs::schedule::{IntoScheduleConfigs, SystemSet};
use bevy::transform::TransformSystems;

pub use tromotion_core as core;

/// The ordered stages of TroMotion's per-frame update, in `PostUpdate`, after
/// Bevy's own `AnimationSystems` and before transform propagation.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TroMotionSystems {
    /// State machines and playback advance; variables set by gameplay code this
    /// frame are seen here.
    Update,
    /// Sampling, blending and local-to-model for every character.
    Evaluate,
    /// Results are written to joints / skin matrices.
    Write,
}

/// Adds TroMotion to an app.
#[derive(Debug, Default, Clone, Copy)]
pub struct TroMotionPlugin;

impl Plugin for TroMotionPlugin {
    fn build(&self, app: &mut App) {
        app.configure_sets(
            PostUpdate,
            (TroMotionSystems::Update, TroMotionSystems::Evaluate, TroMotionSystems::Write)
                .chain()
                .after(AnimationSystems)
                .before(TransformSystems::Propagate),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bevy::prelude::*;

    #[derive(Resource, Default)]
    struct Order(Vec<&'static str>);

    #[test]
    fn sets_run_in_order_before_propagation() {
        let mut app = App::new();
        app.add_plugins((MinimalPlugins, TransformPlugin, TroMotionPlugin)).init_resource::<Order>();
        app.add_systems(PostUpdate, (|mut o: ResMut<Order>| o.0.push("write")).in_set(TroMotionSystems::Write));
        app.add_systems(PostUpdate, (|mut o: ResMut<Order>| o.0.push("update")).in_set(TroMotionSystems::Update));
        app.add_systems(PostUpdate, (|mut o: ResMut<Order>| o.0.push("propagate")).after(TransformSystems::Propagate));
        app.add_systems(PostUpdate, (|mut o: ResMut<Order>| o.0.push("evaluate")).in_set(TroMotionSystems::Evaluate));
        app.update();
        assert_eq!(app.world().resource::<Order>().0, vec!["update", "evaluate", "write", "propagate"]);
    }

    #[test]
    fn bevy_math_is_the_core_math() {
        // The core's default backend uses exactly Bevy's glam types.
        let v: bevy::math::Vec3 = tromotion_core::Transform::<tromotion_core::GlamBackend>::identity().scale;
        assert_eq!(v, Vec3::ONE);
    }
}
