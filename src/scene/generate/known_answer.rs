//! The effects' known-answer scene: a few flat quads whose shaded colours follow from the
//! tracer's model by hand (`tests/integration/effects.rs` computes them), so that blending,
//! transmission and the shadow rays through both are checked against numbers known in
//! advance, on the CPU and on the GPU.
//!
//! Everything faces +z, the sun shines straight down −z (a directional light), and the camera
//! looks down −z from [`EYE`], so every surface is lit at normal incidence (`n·l = 1`).
//!
//! | quad | z | x | y | material |
//! | --- | ---: | --- | --- | --- |
//! | back left | 0 | −4 … 0 | −2 … 2 | OPAQUE, [`RED`] |
//! | back right | 0 | 0 … 4 | −2 … 2 | OPAQUE, [`GREEN`] |
//! | blend plane | 1 | −3 … 3 | 0.2 … 1.8 | BLEND, [`BLEND_COLOR`], α = [`BLEND_ALPHA`] |
//! | thin pane | 1 | −3 … −0.2 | −1.8 … −0.2 | OPAQUE + transmission 1, [`PANE_COLOR`] |
//! | volume pane | 1 | 0.2 … 3 | −1.8 … −0.2 | the same + `KHR_materials_volume`: thickness 1, attenuation distance 1, colour [`VOLUME_COLOR`] |
//!
//! No textures: every colour is the `baseColorFactor`.

use glam::{Vec2, Vec3};

use crate::scene::{AlphaMode, Light, LightKind, Material, Scene, Triangle, Volume};

/// Where the camera looks from (toward the origin, up +y).
pub const EYE: Vec3 = Vec3::new(0.0, 0.0, 10.0);
/// The camera's vertical field of view, degrees.
pub const VFOV_DEGREES: f32 = 30.0;
/// The back left quad's colour.
pub const RED: [f32; 3] = [0.8, 0.1, 0.1];
/// The back right quad's colour.
pub const GREEN: [f32; 3] = [0.1, 0.8, 0.1];
/// The blend plane's colour.
pub const BLEND_COLOR: [f32; 3] = [0.2, 0.3, 0.9];
/// The blend plane's alpha.
pub const BLEND_ALPHA: f32 = 0.5;
/// The panes' colour (their transmission tint).
pub const PANE_COLOR: [f32; 3] = [1.0, 0.5, 0.25];
/// The volume pane's attenuation colour, reached after one attenuation distance (= its
/// thickness): one crossing multiplies by it.
pub const VOLUME_COLOR: [f32; 3] = [0.5, 0.75, 1.0];

/// Index of each material in the scene.
pub const RED_MATERIAL: u32 = 0;
/// See [`RED_MATERIAL`].
pub const GREEN_MATERIAL: u32 = 1;
/// See [`RED_MATERIAL`].
pub const BLEND_MATERIAL: u32 = 2;
/// See [`RED_MATERIAL`].
pub const PANE_MATERIAL: u32 = 3;
/// See [`RED_MATERIAL`].
pub const VOLUME_MATERIAL: u32 = 4;

fn material(name: &str, rgb: [f32; 3], alpha: f32, alpha_mode: AlphaMode) -> Material {
    Material {
        name: name.to_owned(),
        alpha_mode,
        base_color_factor: [rgb[0], rgb[1], rgb[2], alpha],
        base_color_texture: None,
        double_sided: true,
        transmission: 0.0,
        transmission_texture: false,
        volume: None,
        emissive: [0.0; 3],
    }
}

/// The two triangles of the axis-aligned quad `x0..x1 × y0..y1` at height `z`, facing +z.
fn quad((x0, x1): (f32, f32), (y0, y1): (f32, f32), z: f32, material: u32) -> [Triangle; 2] {
    let p = |x: f32, y: f32| Vec3::new(x, y, z);
    let t = |positions: [Vec3; 3]| Triangle {
        positions,
        uvs: [Vec2::ZERO; 3],
        material,
    };
    [
        t([p(x0, y0), p(x1, y0), p(x1, y1)]),
        t([p(x0, y0), p(x1, y1), p(x0, y1)]),
    ]
}

/// The scene (see the module docs).
pub fn scene() -> Scene {
    let mut pane = material("thin pane", PANE_COLOR, 1.0, AlphaMode::Opaque);
    pane.transmission = 1.0;
    let mut volume = pane.clone();
    volume.name = "volume pane".to_owned();
    volume.volume = Some(Volume {
        thickness: 1.0,
        attenuation_distance: 1.0,
        attenuation_color: VOLUME_COLOR,
    });
    let materials = vec![
        material("red", RED, 1.0, AlphaMode::Opaque),
        material("green", GREEN, 1.0, AlphaMode::Opaque),
        material("blend", BLEND_COLOR, BLEND_ALPHA, AlphaMode::Blend),
        pane,
        volume,
    ];
    let triangles = [
        quad((-4.0, 0.0), (-2.0, 2.0), 0.0, RED_MATERIAL),
        quad((0.0, 4.0), (-2.0, 2.0), 0.0, GREEN_MATERIAL),
        quad((-3.0, 3.0), (0.2, 1.8), 1.0, BLEND_MATERIAL),
        quad((-3.0, -0.2), (-1.8, -0.2), 1.0, PANE_MATERIAL),
        quad((0.2, 3.0), (-1.8, -0.2), 1.0, VOLUME_MATERIAL),
    ]
    .concat();
    Scene {
        name: "effects known-answer".to_owned(),
        triangles,
        materials,
        lights: vec![Light {
            kind: LightKind::Directional {
                direction: Vec3::new(0.0, 0.0, -1.0),
            },
            color: Vec3::ONE,
            intensity: 1.0,
            range: None,
        }],
        ..Scene::default()
    }
}

/// The spot light's height above the floor of [`spot_scene`].
pub const SPOT_HEIGHT: f32 = 4.0;
/// Its inner cone angle, degrees.
pub const SPOT_INNER_DEGREES: f32 = 10.0;
/// Its outer cone angle, degrees.
pub const SPOT_OUTER_DEGREES: f32 = 20.0;
/// Its intensity, candela (the exposure scales it away: it is the scene's brightest light).
pub const SPOT_INTENSITY: f32 = 16.0;
/// The floor's colour.
pub const FLOOR: [f32; 3] = [0.9, 0.9, 0.9];

/// The lights' known-answer scene: a white floor at z = 0 (x, y in −4 … 4, facing +z), lit
/// only by one spot light [`SPOT_HEIGHT`] above its centre shining straight down, with a
/// [`SPOT_INNER_DEGREES`] / [`SPOT_OUTER_DEGREES`] cone; the camera as in [`scene`].
pub fn spot_scene() -> Scene {
    Scene {
        name: "lights known-answer".to_owned(),
        triangles: quad((-4.0, 4.0), (-4.0, 4.0), 0.0, 0).to_vec(),
        materials: vec![material("floor", FLOOR, 1.0, AlphaMode::Opaque)],
        lights: vec![Light {
            kind: LightKind::Spot {
                position: Vec3::new(0.0, 0.0, SPOT_HEIGHT),
                direction: Vec3::new(0.0, 0.0, -1.0),
                inner_cone_angle: SPOT_INNER_DEGREES.to_radians(),
                outer_cone_angle: SPOT_OUTER_DEGREES.to_radians(),
            },
            color: Vec3::ONE,
            intensity: SPOT_INTENSITY,
            range: None,
        }],
        ..Scene::default()
    }
}
