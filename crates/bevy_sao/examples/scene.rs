//! A box, a sphere and a row of pillars on a ground plane under a sky-like
//! ambient light and a sun, with an orbiting camera. Space cycles the
//! ambient occlusion between SAO (`bevy_sao`), Bevy's own SSAO and none;
//! 1 / 2 / 3 / 4 pick SAO's preset, H cycles its resolution (full, half,
//! quarter), T toggles temporal accumulation (8 frames); the text at the top
//! says what is on.
//!
//! `cargo run --release -p bevy_sao --example scene --features window`
//! (the window feature keeps winit and the UI out of the crate's tests).

use bevy::core_pipeline::tonemapping::Tonemapping;
use bevy::pbr::ScreenSpaceAmbientOcclusion;
use bevy::prelude::*;
use bevy::render::view::Msaa;
use bevy_sao::{Resolution, Sao, SaoPlugin, SaoQuality};

#[derive(Clone, Copy, PartialEq, Debug)]
enum Mode {
    Sao,
    BevySsao,
    Off,
}

#[derive(Resource)]
struct State {
    mode: Mode,
    quality: SaoQuality,
    resolution: Resolution,
    temporal: Option<u32>,
}

#[derive(Component)]
struct Label;

fn main() {
    App::new()
        .add_plugins((DefaultPlugins, SaoPlugin))
        .insert_resource(State {
            mode: Mode::Sao,
            quality: SaoQuality::Medium,
            resolution: Resolution::Full,
            temporal: None,
        })
        .add_systems(Startup, setup)
        .add_systems(Update, (input, orbit, apply).chain())
        .run();
}

fn setup(
    mut commands: Commands,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    let grey = materials.add(StandardMaterial {
        base_color: Color::srgb(0.7, 0.7, 0.7),
        perceptual_roughness: 0.9,
        ..default()
    });
    let blue = materials.add(Color::srgb(0.45, 0.55, 0.9));
    commands.spawn((
        Mesh3d(meshes.add(Plane3d::default().mesh().size(20.0, 20.0))),
        MeshMaterial3d(grey.clone()),
    ));
    commands.spawn((
        Mesh3d(meshes.add(Cuboid::new(1.5, 1.5, 1.5))),
        MeshMaterial3d(blue.clone()),
        Transform::from_xyz(0.0, 0.75, 0.0),
    ));
    commands.spawn((
        Mesh3d(meshes.add(Sphere::new(0.6).mesh().uv(48, 24))),
        MeshMaterial3d(grey.clone()),
        Transform::from_xyz(1.6, 0.6, 1.0),
    ));
    for i in 0..6 {
        commands.spawn((
            Mesh3d(meshes.add(Cylinder::new(0.2, 2.5))),
            MeshMaterial3d(grey.clone()),
            Transform::from_xyz(-3.0 + i as f32 * 0.7, 1.25, -2.2),
        ));
    }
    commands.spawn((
        DirectionalLight {
            illuminance: 2500.0,
            shadow_maps_enabled: true,
            ..default()
        },
        Transform::from_xyz(4.0, 8.0, 3.0).looking_at(Vec3::ZERO, Vec3::Y),
    ));
    commands.spawn((
        Camera3d::default(),
        Msaa::Off,
        Tonemapping::TonyMcMapface,
        AmbientLight {
            color: Color::WHITE,
            brightness: 1200.0,
            ..default()
        },
        Transform::from_xyz(6.0, 4.0, 6.0).looking_at(Vec3::new(0.0, 0.6, 0.0), Vec3::Y),
    ));
    commands.spawn((
        Label,
        Text::new(""),
        Node {
            position_type: PositionType::Absolute,
            top: Val::Px(12.0),
            left: Val::Px(12.0),
            ..default()
        },
    ));
}

fn input(keys: Res<ButtonInput<KeyCode>>, mut state: ResMut<State>) {
    if keys.just_pressed(KeyCode::Space) {
        state.mode = match state.mode {
            Mode::Sao => Mode::BevySsao,
            Mode::BevySsao => Mode::Off,
            Mode::Off => Mode::Sao,
        };
    }
    if keys.just_pressed(KeyCode::KeyH) {
        state.resolution = match state.resolution {
            Resolution::Full => Resolution::Half,
            Resolution::Half => Resolution::Quarter,
            Resolution::Quarter => Resolution::Full,
        };
    }
    if keys.just_pressed(KeyCode::KeyT) {
        state.temporal = match state.temporal {
            None => Some(8),
            Some(_) => None,
        };
    }
    for (key, quality) in [
        (KeyCode::Digit1, SaoQuality::Low),
        (KeyCode::Digit2, SaoQuality::Medium),
        (KeyCode::Digit3, SaoQuality::High),
        (KeyCode::Digit4, SaoQuality::Ultra),
    ] {
        if keys.just_pressed(key) {
            state.quality = quality;
        }
    }
}

fn orbit(
    time: Res<Time>,
    mut angle: Local<f32>,
    mut cameras: Query<&mut Transform, With<Camera3d>>,
) {
    *angle += 0.25 * time.delta_secs();
    let (s, c) = (0.6 + *angle).sin_cos();
    for mut t in &mut cameras {
        *t = Transform::from_xyz(7.0 * c, 3.5, 7.0 * s)
            .looking_at(Vec3::new(0.0, 0.6, 0.0), Vec3::Y);
    }
}

fn apply(
    state: Res<State>,
    mut commands: Commands,
    cameras: Query<Entity, With<Camera3d>>,
    mut labels: Query<&mut Text, With<Label>>,
) {
    if !state.is_changed() {
        return;
    }
    for camera in &cameras {
        let mut e = commands.entity(camera);
        e.remove::<(Sao, ScreenSpaceAmbientOcclusion)>();
        match state.mode {
            Mode::Sao => {
                e.insert(Sao {
                    quality: state.quality,
                    radius: 0.6,
                    resolution: state.resolution,
                    temporal: state.temporal,
                    ..default()
                });
            }
            Mode::BevySsao => {
                e.insert(ScreenSpaceAmbientOcclusion::default());
            }
            Mode::Off => {}
        }
    }
    let text = match state.mode {
        Mode::Sao => format!(
            "SAO (bevy_sao), {:?}, r = 0.6 m, {:?} resolution, temporal {}. \
             Space: next mode, 1-4: preset, H: resolution, T: temporal",
            state.quality,
            state.resolution,
            state
                .temporal
                .map_or("off".to_string(), |n| format!("{n} frames")),
        ),
        Mode::BevySsao => "Bevy SSAO (High). Space: next mode".to_string(),
        Mode::Off => "No ambient occlusion. Space: next mode".to_string(),
    };
    for mut label in &mut labels {
        label.0 = text.clone();
    }
}
