//! Animation level of detail ("only compute and send what is needed", the
//! thesis's data selection): far characters update at a reduced rate, very far
//! or hidden ones pause.

use bevy::ecs::prelude::*;
use bevy::prelude::{GlobalTransform, Transform};

/// How often a character updates: every `interval` frames (1 = every frame),
/// with the skipped time accumulated so playback speed is unchanged; `paused`
/// stops it. Set each frame from [`LodSettings`] (when a `LodViewer` exists), or by hand.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct AnimationLod {
    /// Update every this many frames.
    pub interval: u32,
    /// Do not update at all.
    pub paused: bool,
}

impl Default for AnimationLod {
    fn default() -> Self {
        Self { interval: 1, paused: false }
    }
}

/// Marks the entity (usually the camera) distances are measured from.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct LodViewer;

/// Distance bands for characters with an [`AnimationLod`]: the first band
/// whose distance is not exceeded gives the interval; beyond `pause_beyond`
/// characters pause; with `pause_when_hidden` (and the `render` feature)
/// characters none of whose skinned meshes any camera saw last frame pause too.
#[derive(Resource, Clone, Debug)]
pub struct LodSettings {
    /// `(max distance, interval)`, ascending by distance.
    pub bands: Vec<(f32, u32)>,
    /// Pause characters farther than this.
    pub pause_beyond: Option<f32>,
    /// Pause characters that are not visible (needs rendering: Bevy's
    /// `ViewVisibility`; ignored in headless apps).
    pub pause_when_hidden: bool,
}

impl Default for LodSettings {
    fn default() -> Self {
        Self { bands: vec![(15.0, 1), (40.0, 2), (80.0, 4)], pause_beyond: Some(200.0), pause_when_hidden: false }
    }
}

/// Whether none of a character's skinned meshes was visible last frame.
#[cfg(feature = "render")]
type Visibility<'w, 's> = Query<'w, 's, &'static bevy::camera::visibility::ViewVisibility>;
#[cfg(not(feature = "render"))]
type Visibility<'w, 's> = Query<'w, 's, ()>;

fn hidden(runtime: Option<&crate::runtime::TroMotionRuntime>, visibility: &Visibility) -> bool {
    #[cfg(feature = "render")]
    {
        runtime.is_some_and(|r| !r.meshes.is_empty() && r.meshes.iter().all(|m| visibility.get(m.entity).is_ok_and(|v| !v.get())))
    }
    #[cfg(not(feature = "render"))]
    {
        let _ = (runtime, visibility);
        false
    }
}

/// Sets each [`AnimationLod`] from the distance to the [`LodViewer`] (and,
/// with `pause_when_hidden`, from visibility).
pub fn update_lod(
    settings: Res<LodSettings>,
    viewer: Query<&GlobalTransform, With<LodViewer>>,
    visibility: Visibility,
    mut characters: Query<(&Transform, Option<&GlobalTransform>, Option<&crate::runtime::TroMotionRuntime>, &mut AnimationLod)>,
) {
    let eye = viewer.single().ok().map(|v| v.translation());
    if eye.is_none() && !settings.pause_when_hidden {
        return;
    }
    for (transform, global, runtime, mut lod) in &mut characters {
        let at = global.map_or(transform.translation, |g| g.translation());
        let d = eye.map_or(0.0, |eye| at.distance(eye));
        let interval = settings.bands.iter().find(|(max, _)| d <= *max).map_or_else(|| settings.bands.last().map_or(1, |b| b.1), |b| b.1);
        let paused = settings.pause_beyond.is_some_and(|p| d > p) || (settings.pause_when_hidden && hidden(runtime, &visibility));
        let new = AnimationLod { interval: interval.max(1), paused };
        lod.set_if_neq(new);
    }
}
