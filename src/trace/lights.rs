//! The light table of the `lights` effect: the scene's `KHR_lights_punctual` lights as
//! [`GpuLight`] records, in scene order.
//!
//! ## Model
//!
//! A light adds `albedo × colour × k × n·l` to a surface point whose shadow ray toward it gets
//! through (times what the ray still carries past layered surfaces), with
//!
//! - `k = 1` for a directional light;
//! - `k = window / d²` for a point or spot light at distance `d`, `window =
//!   clamp(1 - (d / range)^4, 0, 1)` (1 without a range): glTF's recommended falloff;
//! - times `clamp(cos θ · scale + offset, 0, 1)²` for a spot light, `θ` the angle off its
//!   axis (glTF's cone: full inside the inner angle, none outside the outer one).
//!
//! **Exposure.** glTF gives intensities in lux (directional) and candela (point, spot). The
//! tracer is not photometric: it scales every light by `0.85 / I`, `I` the largest intensity
//! among the scene's lights, so the brightest light adds 0.85 at normal incidence at 1 m (a
//! directional light everywhere), as the sun path's sun does. A scene with one white
//! directional light looks the same with and without the effect.
//!
//! Without lights in the scene, the table holds the default sun (the sun path's).
//! Point and spot shadow rays end at the light (`tmax = d`).

use glam::DVec3;

use super::camera::DEFAULT_SUN_DIRECTION;
use super::layout::{GpuLight, LIGHT_DIRECTIONAL, LIGHT_POINT, LIGHT_SPOT};
use crate::scene::{LightKind, Scene};

/// What the brightest light adds at normal incidence at 1 m: the sun path's sun strength.
pub const BRIGHTEST: f64 = 0.85;

/// The light table of `scene` (see the module docs). O(lights).
pub fn light_table(scene: &Scene) -> Vec<GpuLight> {
    let usable: Vec<_> = scene
        .lights
        .iter()
        .filter(|l| l.intensity.is_finite() && l.intensity > 0.0 && l.color.is_finite())
        .collect();
    if usable.is_empty() {
        let to_sun = -DEFAULT_SUN_DIRECTION.as_dvec3().normalize();
        return vec![GpuLight {
            position: to_sun.as_vec3().to_array(),
            kind: LIGHT_DIRECTIONAL,
            color: [BRIGHTEST as f32; 3],
            ..GpuLight::default()
        }];
    }
    let brightest = usable
        .iter()
        .map(|l| l.intensity as f64)
        .fold(0.0, f64::max);
    let exposure = BRIGHTEST / brightest;
    usable
        .iter()
        .map(|l| {
            let color = (l.color.as_dvec3() * (l.intensity as f64 * exposure))
                .as_vec3()
                .to_array();
            let range = l.range.filter(|r| r.is_finite() && *r > 0.0).unwrap_or(0.0);
            let unit = |v: glam::Vec3| {
                let v = v.as_dvec3();
                if v.length() > 0.0 {
                    v.normalize()
                } else {
                    DVec3::NEG_Z
                }
            };
            match l.kind {
                LightKind::Directional { direction } => GpuLight {
                    position: (-unit(direction)).as_vec3().to_array(),
                    kind: LIGHT_DIRECTIONAL,
                    color,
                    ..GpuLight::default()
                },
                LightKind::Point { position } => GpuLight {
                    position: position.to_array(),
                    kind: LIGHT_POINT,
                    color,
                    range,
                    ..GpuLight::default()
                },
                LightKind::Spot {
                    position,
                    direction,
                    inner_cone_angle,
                    outer_cone_angle,
                } => {
                    let cos_outer = (outer_cone_angle as f64).cos();
                    let cos_inner = (inner_cone_angle as f64).cos();
                    let scale = 1.0 / (cos_inner - cos_outer).max(0.001);
                    GpuLight {
                        position: position.to_array(),
                        kind: LIGHT_SPOT,
                        color,
                        range,
                        direction: unit(direction).as_vec3().to_array(),
                        spot_scale: scale as f32,
                        spot_offset: (-cos_outer * scale) as f32,
                        pad: [0; 3],
                    }
                }
            }
        })
        .collect()
}
