//! # tromotion_bevy
//!
//! The Bevy 0.19 plugin of TroMotion: glTF characters driven by RON state
//! machines.
//!
//! - [`TroMotionPlugin`] registers the assets ([`TroMotionGltf`],
//!   [`StateMachineAsset`] with hot reload), messages and the ordered system
//!   sets [`TroMotionSystems`] in `PostUpdate`, around transform propagation.
//! - [`TroMotionAnimator`] on a character entity (the one spawning the glTF
//!   scene) names the glTF and the state machine; gameplay code sets variables
//!   on it (`set_float("speed", 3.0)`, `set_trigger("jump")`) and reads its
//!   status (`current_state(layer)`, `transition(layer)`).
//! - Every character updates in parallel with the core's allocation-free jobs.
//!   Joint matrices reach Bevy's GPU skinning through joint `GlobalTransform`s
//!   written after propagation ([`WritebackMode::GlobalTransforms`], default)
//!   or through joint `Transform`s ([`WritebackMode::Transforms`]), or
//!   straight into Bevy's skin uniforms with the skeleton kept out of
//!   transform propagation ([`WritebackMode::SkinMatrices`], fastest).
//! - IK after the animation ([`TroMotionIk`]): foot placement on a
//!   [`GroundQuery`] ([`TroMotionGround`], [`FlatGround`],
//!   [`HeightfieldGround`]), look-at ([`LookAtTarget`]) and two-bone chains,
//!   from a hot-reloaded `.ik.ron` rig ([`IkRigAsset`]) or one built in code
//!   (see `docs/ik.md`).
//! - Retargeting: [`TroMotionAnimator::with_retarget_from`] plays a state
//!   machine and clips authored for another character (humanoid and
//!   same-name joint matching, clips baked onto this skeleton).
//! - Events arrive as [`AnimationEventMessage`] messages and [`AnimationEvent`]
//!   observer events; root motion moves the character's `Transform` or is
//!   reported ([`RootMotionTarget`]).
//!
//! Conventions are the core's: Bevy's `Vec3` / `Quat` / `Mat4` are the core's
//! math types (glam 0.32), Y up, right-handed, seconds.
#![warn(missing_docs)]

mod animator;
mod assets;
mod binding;
#[cfg(feature = "debug_draw")]
mod debug_draw;
mod events;
mod hot_reload;
mod ik;
mod lod;
mod skin;
mod update;
mod writeback;

pub use animator::{JointOf, ParkedTransform, RetargetSource, RootMotionDelta, RootMotionTarget, Socket, TroMotionAnimator, WritebackMode};
pub use assets::{GltfLoadError, StateMachineAsset, StateMachineLoadError, StateMachineLoader, TroMotionGltf, TroMotionGltfLoader};
#[cfg(feature = "debug_draw")]
pub use debug_draw::DrawSkeleton;
pub use ik::{FlatGround, FootStatus, GroundQuery, HeightfieldGround, IkRigAsset, IkRigLoadError, IkRigLoader, IkRigSource, LookAt, LookAtTarget, TroMotionGround, TroMotionIk};
pub use events::{AnimationEvent, AnimationEventMessage, RootMotionMessage, StateMachineError, StateMachineReloaded};
pub use lod::{AnimationLod, LodSettings, LodViewer};
pub use tromotion_core as core;

use bevy::app::{AnimationSystems, App, Plugin, PostUpdate};
use bevy::asset::AssetApp;
use bevy::ecs::schedule::{IntoScheduleConfigs, SystemSet};
use bevy::transform::TransformSystems;

/// The ordered stages of TroMotion's frame, in `PostUpdate`: after Bevy's own
/// `AnimationSystems` and, except `WriteGlobals`, before transform propagation.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TroMotionSystems {
    /// New characters bind to their joints and machines; edited machines
    /// reload; skeletons are parked or restored for
    /// [`WritebackMode::SkinMatrices`].
    Bind,
    /// State machines, sampling, blending, local-to-model and the IK
    /// post-process (parallel).
    Update,
    /// Events become messages / observer events; root motion moves characters.
    Events,
    /// Joint `Transform`s are written (all joints, or only sockets).
    WriteTransforms,
    /// After propagation: joint `GlobalTransform`s from TroMotion's matrices
    /// (default mode), or world-space skinning matrices and socket
    /// `GlobalTransform`s (SkinMatrices mode).
    WriteGlobals,
}

/// Adds TroMotion to an app. Works with or without Bevy's `AnimationPlugin`:
/// bound joints are removed from bevy_animation's control (with the
/// `bevy_animation` feature), so the two never fight over a joint.
#[derive(Debug, Default, Clone, Copy)]
pub struct TroMotionPlugin;

impl Plugin for TroMotionPlugin {
    fn build(&self, app: &mut App) {
        app.init_asset::<TroMotionGltf>()
            .init_asset::<StateMachineAsset>()
            .init_asset::<IkRigAsset>()
            .register_asset_loader(TroMotionGltfLoader)
            .register_asset_loader(StateMachineLoader)
            .register_asset_loader(IkRigLoader)
            .init_resource::<ik::IkRigCache>()
            .init_resource::<binding::MachineCache>()
            .init_resource::<binding::SocketRefresh>()
            .add_observer(binding::child_attached)
            .add_observer(binding::child_detached)
            .add_observer(binding::socket_marked)
            .add_observer(binding::socket_unmarked)
            .add_observer(skin::unpark_on_removal)
            .init_resource::<LodSettings>()
            .add_message::<AnimationEventMessage>()
            .add_message::<RootMotionMessage>()
            .add_message::<StateMachineError>()
            .add_message::<StateMachineReloaded>();
        app.configure_sets(
            PostUpdate,
            (TroMotionSystems::Bind, TroMotionSystems::Update, TroMotionSystems::Events, TroMotionSystems::WriteTransforms)
                .chain()
                .after(AnimationSystems)
                .before(TransformSystems::Propagate),
        );
        app.configure_sets(PostUpdate, TroMotionSystems::WriteGlobals.after(TransformSystems::Propagate));
        #[cfg(feature = "render")]
        app.configure_sets(PostUpdate, TroMotionSystems::WriteGlobals.before(bevy::camera::visibility::VisibilitySystems::CalculateBounds));
        app.add_systems(
            PostUpdate,
            (
                (hot_reload::reload_state_machines, binding::bind_characters, binding::refresh_sockets, skin::park_skeletons).chain().in_set(TroMotionSystems::Bind),
                ik::bind_ik.in_set(TroMotionSystems::Bind).after(binding::bind_characters),
                (lod::update_lod, ik::prepare_ik, update::update_characters).chain().in_set(TroMotionSystems::Update),
                (events::send_events, update::apply_root_motion).in_set(TroMotionSystems::Events),
                // Sockets flagged during Update (a prop attached by gameplay) count this frame.
                (binding::refresh_sockets, writeback::write_joint_transforms).chain().in_set(TroMotionSystems::WriteTransforms),
                (skin::write_sockets, (writeback::write_joint_globals, skin::world_skinning), skin::clear_force_write).chain().in_set(TroMotionSystems::WriteGlobals),
            ),
        );
        // Only where gizmos exist (a minimal app may leave GizmoPlugin out).
        #[cfg(feature = "debug_draw")]
        app.add_systems(
            PostUpdate,
            debug_draw::draw_skeletons.after(TroMotionSystems::WriteGlobals).run_if(bevy::ecs::schedule::common_conditions::resource_exists::<bevy::gizmos::config::GizmoConfigStore>),
        );
    }

    fn finish(&self, app: &mut App) {
        // The render world exists only with rendering; there, TroMotion's
        // skinning matrices overwrite Bevy's after `extract_skins`.
        #[cfg(feature = "render")]
        if let Some(render_app) = app.get_sub_app_mut(bevy::render::RenderApp) {
            render_app.add_systems(bevy::render::ExtractSchedule, skin::copy_skin_matrices.after(bevy::pbr::extract_skins));
        }
        #[cfg(not(feature = "render"))]
        let _ = app;
    }
}
