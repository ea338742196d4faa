//! Foot IK and look-at: the demo character walks back and forth over uneven
//! ground (a generated heightfield) with TroMotion's IK post-process stage
//! planting its feet on the ground under them (the pelvis lowered for the
//! lower foot, the feet tilted with the slope) while its head, spread over
//! spine, chest and neck, follows a small sphere floating beside the path.
//! The rig is `assets/demo/character.ik.ron` (hot-reloaded: edit it while
//! this runs).
//!
//! ```text
//! cargo run --example foot_ik --features render
//! cargo run --example foot_ik -- --headless [--frames N]
//! ```
//!
//! `--headless` (no window, no GPU, no `render` feature needed) runs `N`
//! frames (600) at 60 fps and prints, once per simulated second, how far
//! each ankle is from where it should be over the ground under it (its
//! animated clearance, at least the foot height) with the IK and, for
//! comparison, in the animation alone, and the angle between the head's
//! forward and the orb (it grows while the orb is behind the character: the
//! rig's angle limits stop the spine and head); then the totals. It exits
//! with an error when the IK's worst ankle error exceeds 5 mm.

#[path = "common/mod.rs"]
mod common;

use bevy::prelude::*;
use common::*;
use std::time::{Duration, Instant};
use tromotion::bevy::{GroundQuery, HeightfieldGround, IkRigAsset, LookAtTarget, TroMotionAnimator, TroMotionGround, TroMotionIk, TroMotionPlugin};

/// The IK rig.
const RIG: &str = "demo/character.ik.ron";
/// The character turns back when it is this far from the centre along z.
const PATH_HALF_LENGTH: f32 = 3.5;
/// Walking speed, m/s.
const SPEED: f32 = 1.4;
/// The clearance error (metres) above which `--headless` fails.
const MAX_ERROR: f32 = 0.005;

/// The uneven ground: a few sine bumps, slopes up to about 0.3.
fn terrain(x: f32, z: f32) -> f32 {
    0.10 * (0.9 * x + 0.4).sin() * (0.6 * z).cos() + 0.07 * (1.3 * z + 0.8 * x).sin() + 0.03 * (2.9 * z).sin()
}

fn heightfield() -> HeightfieldGround {
    HeightfieldGround::from_fn(Vec3::new(-3.0, 0.0, -6.0), 0.1, 61, 121, terrain)
}

/// The character: walks along z, turning back at the ends.
#[derive(Component, Default)]
struct Walker {
    /// The heading it is turning to (0: +z, PI: -z).
    yaw_goal: f32,
}

/// The sphere the character looks at.
#[derive(Component)]
struct Orb;

/// Per-second and total statistics of the ankle errors.
#[derive(Resource, Default)]
struct Stats {
    window: Errors,
    total: Errors,
    frames: usize,
    last_line: String,
}

#[derive(Clone, Copy, Default)]
struct Errors {
    ik_sum: f32,
    ik_max: f32,
    anim_sum: f32,
    anim_max: f32,
    look_sum: f32,
    samples: usize,
    frames: usize,
}

impl Errors {
    fn describe(&self) -> String {
        let n = self.samples.max(1) as f32;
        format!(
            "ankle-vs-ground error with IK mean {:.2} µm max {:.2} µm | animation alone mean {:.1} mm max {:.1} mm | head-to-orb angle mean {:.3} rad",
            1e6 * self.ik_sum / n,
            1e6 * self.ik_max,
            1e3 * self.anim_sum / n,
            1e3 * self.anim_max,
            self.look_sum / self.frames.max(1) as f32
        )
    }
}

fn spawn_character(mut commands: Commands, asset_server: Res<AssetServer>) {
    let (scene, animator) = character_bundle(&asset_server, DEMO_MODEL, DEMO_MACHINE);
    let rig: Handle<IkRigAsset> = asset_server.load(RIG);
    let start = Vec3::new(0.0, terrain(0.0, -PATH_HALF_LENGTH), -PATH_HALF_LENGTH);
    let mut character = commands.spawn((scene, animator, TroMotionIk::new(rig), Transform::from_translation(start), Walker::default(), LookAtTarget::point(Vec3::new(1.5, 1.5, 0.0))));
    #[cfg(feature = "render")]
    character.insert(Player::default());
    #[cfg(not(feature = "render"))]
    let _ = &mut character;
    commands.spawn((Orb, Transform::from_xyz(1.5, 1.5, 0.0)));
}

/// Walks, turns at the path's ends, and stands on the ground (a stand-in for
/// a character controller: the feet are the IK's business).
fn walk(time: Res<Time>, mut walkers: Query<(&mut Walker, &mut TroMotionAnimator, &mut Transform)>) {
    let dt = time.delta_secs();
    for (mut walker, mut animator, mut transform) in &mut walkers {
        let p = transform.translation;
        if p.z > PATH_HALF_LENGTH {
            walker.yaw_goal = std::f32::consts::PI;
        } else if p.z < -PATH_HALF_LENGTH {
            walker.yaw_goal = 0.0;
        }
        let (yaw, _, _) = transform.rotation.to_euler(EulerRot::YXZ);
        let error = (walker.yaw_goal - yaw + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI;
        let turn = error.clamp(-1.6 * dt, 1.6 * dt);
        transform.rotate_y(turn);
        // Slower while turning.
        let speed = if error.abs() > 0.3 { 0.7 } else { SPEED };
        let _ = animator.set_float("speed", speed);
        transform.translation.y = terrain(p.x, p.z);
    }
}

/// Moves the orb beside the path and points the character's look-at at it.
fn move_orb(time: Res<Time>, mut orbs: Query<&mut Transform, With<Orb>>, mut lookers: Query<&mut LookAtTarget>) {
    let t = time.elapsed_secs();
    let p = Vec3::new(1.4 + 0.5 * (0.5 * t).sin(), 1.35 + 0.25 * (1.3 * t).sin(), 3.0 * (0.25 * t).sin());
    for mut orb in &mut orbs {
        orb.translation = p;
    }
    for mut look in &mut lookers {
        *look = LookAtTarget::point(p);
    }
}

/// Measures, after the frame's joints are written, each ankle's height above
/// the ground under it against what the IK aimed for.
fn measure(mut stats: ResMut<Stats>, ground: Res<TroMotionGround>, characters: Query<(&TroMotionAnimator, &TroMotionIk)>, orbs: Query<&Transform, With<Orb>>, globals: Query<&GlobalTransform>) {
    for (animator, ik) in &characters {
        let (Some(feet), Some(joints), Some(skeleton)) = (ik.feet(), animator.joint_entities(), animator.skeleton()) else { continue };
        let Some(ankles) = ik.rig().and_then(|r| r.foot_placement()).map(|f| f.ankles()) else { continue };
        let mut frame = Errors { frames: 1, ..default() };
        for (f, &ankle) in ankles.iter().enumerate() {
            let Ok(global) = globals.get(joints[ankle]) else { continue };
            let p = global.translation();
            let a = feet[f].animated_ankle;
            let (Some((g, _)), Some((ga, _))) = (ground.0.ground(p.x, p.z), ground.0.ground(a.x, a.z)) else { continue };
            let ik_error = (p.y - g - feet[f].wanted_clearance).abs();
            let anim_error = (a.y - ga - feet[f].wanted_clearance).abs();
            frame.ik_sum += ik_error;
            frame.ik_max = frame.ik_max.max(ik_error);
            frame.anim_sum += anim_error;
            frame.anim_max = frame.anim_max.max(anim_error);
            frame.samples += 1;
        }
        if let (Some(head), Ok(orb)) = (skeleton.joint_index("head"), orbs.single()) {
            if let Ok(h) = globals.get(joints[head]) {
                let m = h.to_matrix();
                let eyes = m.transform_point3(Vec3::new(0.0, 0.08, 0.09));
                frame.look_sum = m.transform_vector3(Vec3::Z).angle_between(orb.translation - eyes);
            }
        }
        let stats = &mut *stats;
        for e in [&mut stats.window, &mut stats.total] {
            e.ik_sum += frame.ik_sum;
            e.ik_max = e.ik_max.max(frame.ik_max);
            e.anim_sum += frame.anim_sum;
            e.anim_max = e.anim_max.max(frame.anim_max);
            e.look_sum += frame.look_sum;
            e.samples += frame.samples;
            e.frames += 1;
        }
        stats.frames += 1;
        if stats.window.frames == 60 {
            let end = stats.frames as f32 / 60.0;
            stats.last_line = format!("{:>4.1}-{:>4.1} s: {}", end - 1.0, end, stats.window.describe());
            stats.window = Errors::default();
        }
    }
}

fn is_ready(world: &mut World) -> (bool, Option<String>) {
    let mut query = world.query::<(&TroMotionAnimator, &TroMotionIk)>();
    match query.iter(world).next() {
        Some((a, ik)) => (a.is_bound() && ik.is_bound(), a.error().or(ik.error()).map(str::to_owned)),
        None => (false, None),
    }
}

fn base_app(app: &mut App) {
    app.add_plugins(TroMotionPlugin)
        .insert_resource(TroMotionGround::new(heightfield()))
        .init_resource::<Stats>()
        .add_systems(Startup, spawn_character)
        .add_systems(Update, (walk, move_orb))
        .add_systems(Last, measure);
}

fn run_headless(frames: usize) -> AppExit {
    let mut app = App::new();
    add_headless_plugins(&mut app, false);
    base_app(&mut app);
    app.insert_resource(bevy::time::TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(1.0 / 60.0)));
    app.finish();
    app.cleanup();
    let start = Instant::now();
    loop {
        app.update();
        let (ready, error) = is_ready(app.world_mut());
        if ready {
            break;
        }
        if start.elapsed() > Duration::from_secs(120) {
            eprintln!("foot_ik: the character did not bind: {}", error.unwrap_or_else(|| "no error reported".to_owned()));
            return AppExit::error();
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    println!("bound after {:.2} s; walking over the heightfield for {frames} frames", start.elapsed().as_secs_f64());
    app.world_mut().resource_mut::<Stats>().total = Errors::default();
    let mut printed = String::new();
    for _ in 0..frames {
        app.update();
        let line = &app.world().resource::<Stats>().last_line;
        if *line != printed {
            println!("{line}");
            printed = line.clone();
        }
    }
    let stats = app.world().resource::<Stats>();
    println!("total ({} frames, {} ankle samples): {}", stats.total.frames, stats.total.samples, stats.total.describe());
    if stats.total.ik_max > MAX_ERROR || stats.total.samples == 0 {
        eprintln!("foot_ik: worst ankle error {:.2} mm exceeds {:.1} mm", 1e3 * stats.total.ik_max, 1e3 * MAX_ERROR);
        return AppExit::error();
    }
    AppExit::Success
}

fn main() -> AppExit {
    let (mut headless, mut frames) = (false, 600usize);
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--headless" => headless = true,
            "--frames" => match args.next().and_then(|v| v.parse().ok()) {
                Some(n) if n > 0 => frames = n,
                _ => {
                    eprintln!("foot_ik: --frames needs a positive number");
                    return AppExit::error();
                }
            },
            other => {
                eprintln!("foot_ik: unknown argument '{other}'\nusage: foot_ik [--headless] [--frames N]");
                return AppExit::error();
            }
        }
    }
    if headless {
        run_headless(frames)
    } else {
        run_windowed()
    }
}

#[cfg(not(feature = "render"))]
fn run_windowed() -> AppExit {
    eprintln!("foot_ik: the windowed mode needs the `render` feature:");
    eprintln!("    cargo run --example foot_ik --features render");
    eprintln!("or run without a window or GPU:");
    eprintln!("    cargo run --example foot_ik -- --headless");
    AppExit::error()
}

/// The heightfield as a lit mesh (positions, smooth normals, two triangles per cell).
#[cfg_attr(not(feature = "render"), allow(dead_code))]
fn terrain_mesh(field: &HeightfieldGround) -> Mesh {
    use bevy::mesh::{Indices, PrimitiveTopology};
    let (w, d) = (field.width, field.depth);
    let mut positions = Vec::with_capacity(w * d);
    let mut normals = Vec::with_capacity(w * d);
    for j in 0..d {
        for i in 0..w {
            let (x, z) = (field.origin.x + i as f32 * field.cell_size, field.origin.z + j as f32 * field.cell_size);
            let (h, n) = field.ground(x, z).unwrap_or((0.0, Vec3::Y));
            positions.push([x, h, z]);
            normals.push(n.to_array());
        }
    }
    let mut indices = Vec::with_capacity((w - 1) * (d - 1) * 6);
    for j in 0..d as u32 - 1 {
        for i in 0..w as u32 - 1 {
            let a = j * w as u32 + i;
            let (b, c, e) = (a + 1, a + w as u32, a + w as u32 + 1);
            // Counter-clockwise seen from above (+Y).
            indices.extend_from_slice(&[a, c, b, b, c, e]);
        }
    }
    Mesh::new(PrimitiveTopology::TriangleList, bevy::asset::RenderAssetUsages::default())
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, positions)
        .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, normals)
        .with_inserted_indices(Indices::U32(indices))
}

#[cfg(feature = "render")]
fn run_windowed() -> AppExit {
    use bevy::core_pipeline::tonemapping::Tonemapping;

    fn setup(mut commands: Commands, mut meshes: ResMut<Assets<Mesh>>, mut materials: ResMut<Assets<StandardMaterial>>) {
        commands.spawn((
            Camera3d::default(),
            Tonemapping::Reinhard,
            Transform::from_xyz(3.0, 2.0, -1.0).looking_at(Vec3::new(0.0, 0.9, -3.0), Vec3::Y),
            FollowCamera::default(),
        ));
        commands.spawn((
            DirectionalLight { illuminance: 9_000.0, shadow_maps_enabled: true, ..default() },
            Transform::from_rotation(Quat::from_euler(EulerRot::YXZ, 0.6, -0.9, 0.0)),
        ));
        commands.insert_resource(GlobalAmbientLight { brightness: 400.0, ..default() });
        commands.spawn((
            Mesh3d(meshes.add(terrain_mesh(&heightfield()))),
            MeshMaterial3d(materials.add(StandardMaterial { base_color: Color::srgb(0.45, 0.52, 0.42), perceptual_roughness: 0.95, ..default() })),
        ));
        commands.spawn((
            Text::new("loading…"),
            TextFont { font_size: bevy::text::FontSize::Px(15.0), ..default() },
            TextColor(Color::WHITE),
            Node { position_type: PositionType::Absolute, top: px(8), left: px(8), padding: UiRect::all(px(8)), ..default() },
            BackgroundColor(Color::srgba(0.0, 0.0, 0.0, 0.55)),
            HudText,
        ));
    }

    /// Gives the orb (spawned with the character) its sphere mesh.
    fn dress_orb(mut commands: Commands, orbs: Query<Entity, Added<Orb>>, mut meshes: ResMut<Assets<Mesh>>, mut materials: ResMut<Assets<StandardMaterial>>) {
        for orb in &orbs {
            let material = materials.add(StandardMaterial { base_color: Color::srgb(1.0, 0.75, 0.2), emissive: LinearRgba::rgb(0.8, 0.5, 0.1), ..default() });
            commands.entity(orb).insert((Mesh3d(meshes.add(Sphere::new(0.07))), MeshMaterial3d(material)));
        }
    }

    fn hud(stats: Res<Stats>, characters: Query<&TroMotionIk>, mut texts: Query<&mut Text, With<HudText>>) {
        let mut lines = vec!["Foot IK on a heightfield, look-at on the orb (edit assets/demo/character.ik.ron to retune)".to_owned()];
        for ik in &characters {
            if let Some(e) = ik.error() {
                lines.push(format!("IK: {e}"));
            }
        }
        lines.push(if stats.last_line.is_empty() { "measuring…".to_owned() } else { stats.last_line.clone() });
        lines.push(format!("since start: {}", stats.total.describe()));
        for mut text in &mut texts {
            text.0 = lines.join("\n");
        }
    }

    let mut app = App::new();
    app.add_plugins(DefaultPlugins.set(AssetPlugin { file_path: ASSET_ROOT.to_owned(), ..default() }).set(window_plugin("TroMotion — foot IK and look-at")));
    base_app(&mut app);
    app.add_systems(Startup, setup).add_systems(Update, (dress_orb, follow_camera, hud));
    app.run()
}
