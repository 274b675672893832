//! The render view's camera: an orbit about the scene's centre, or a fly camera that moves
//! with the keys.
//!
//! | mode | drag | scroll | keys (while the pointer is over the image) |
//! | --- | --- | --- | --- |
//! | orbit | turn about the centre (yaw, pitch) | distance | — |
//! | fly | look around (yaw, pitch about the eye) | speed | W/S forward/back, A/D left/right, Q/E down/up |
//!
//! Both start from [`Camera::framing`] of the scene's bounds; switching from orbit to fly
//! keeps the current view.

use glam::{Quat, Vec3};

use crate::scene::Scene;
use crate::trace::Camera;

/// How the camera moves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CameraMode {
    /// About the scene's centre.
    #[default]
    Orbit,
    /// Free, with the keys.
    Fly,
}

/// The fly camera's pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlyPose {
    /// Eye, world space.
    pub eye: Vec3,
    /// Heading, radians about +Y (0 looks along +Z).
    pub yaw: f32,
    /// Radians above the horizon, within ±1.5.
    pub pitch: f32,
    /// Metres per second, as a fraction of the scene's diagonal.
    pub speed: f32,
}

/// The camera's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraRig {
    /// The mode.
    pub mode: CameraMode,
    /// Orbit: yaw (radians, about +Y), pitch (radians, within ±1.2), distance scale
    /// (0.05..=20, 1 frames the scene).
    pub orbit: [f32; 3],
    /// Fly: the pose (set from the orbit's view when fly mode is entered).
    pub fly: Option<FlyPose>,
}

impl Default for CameraRig {
    fn default() -> CameraRig {
        CameraRig {
            mode: CameraMode::Orbit,
            orbit: [0.0, 0.0, 1.0],
            fly: None,
        }
    }
}

fn forward(yaw: f32, pitch: f32) -> Vec3 {
    Vec3::new(
        pitch.cos() * yaw.sin(),
        pitch.sin(),
        pitch.cos() * yaw.cos(),
    )
}

impl CameraRig {
    /// The orbit camera: the default framing turned by yaw and pitch, moved by the distance.
    fn orbit_camera(&self, scene: &Scene) -> Option<Camera> {
        let (min, max) = scene.bounds()?;
        let base = Camera::framing(min, max);
        let offset = base.eye - base.target;
        let right = offset.cross(Vec3::Y).normalize_or_zero();
        let turn = Quat::from_axis_angle(Vec3::Y, self.orbit[0])
            * Quat::from_axis_angle(right, self.orbit[1]);
        Some(Camera {
            eye: base.target + turn * offset * self.orbit[2],
            ..base
        })
    }

    /// The camera for `scene` (`None` when the scene is empty).
    pub fn camera(&self, scene: &Scene) -> Option<Camera> {
        let orbit = self.orbit_camera(scene)?;
        match (self.mode, self.fly) {
            (CameraMode::Fly, Some(f)) => Some(Camera {
                eye: f.eye,
                target: f.eye + forward(f.yaw, f.pitch),
                ..orbit
            }),
            _ => Some(orbit),
        }
    }

    /// Switches mode; entering fly mode starts from the current view.
    pub fn set_mode(&mut self, mode: CameraMode, scene: &Scene) {
        if mode == CameraMode::Fly
            && self.mode != CameraMode::Fly
            && let Some(cam) = self.camera(scene)
        {
            let f = (cam.target - cam.eye).normalize_or_zero();
            self.fly = Some(FlyPose {
                eye: cam.eye,
                yaw: f.x.atan2(f.z),
                pitch: f.y.clamp(-1.0, 1.0).asin().clamp(-1.5, 1.5),
                speed: self.fly.map_or(0.25, |p| p.speed),
            });
        }
        self.mode = mode;
    }

    /// A drag of `(dx, dy)` points.
    pub fn drag(&mut self, dx: f32, dy: f32) {
        match (self.mode, &mut self.fly) {
            (CameraMode::Fly, Some(f)) => {
                f.yaw -= dx * 0.005;
                f.pitch = (f.pitch - dy * 0.005).clamp(-1.5, 1.5);
            }
            _ => {
                self.orbit[0] -= dx * 0.01;
                self.orbit[1] = (self.orbit[1] - dy * 0.01).clamp(-1.2, 1.2);
            }
        }
    }

    /// A scroll of `dy` points (up is positive): closer in orbit mode, faster in fly mode.
    pub fn scroll(&mut self, dy: f32) {
        match (self.mode, &mut self.fly) {
            (CameraMode::Fly, Some(f)) => {
                f.speed = (f.speed * (dy / 300.0).exp()).clamp(0.01, 5.0);
            }
            _ => self.orbit[2] = (self.orbit[2] * (-dy / 300.0).exp()).clamp(0.05, 20.0),
        }
    }

    /// Fly mode: moves by the keys held, for `dt` seconds; `true` when it moved.
    pub fn keys(&mut self, input: &egui::InputState, dt: f32, scene: &Scene) -> bool {
        let (CameraMode::Fly, Some(f)) = (self.mode, &mut self.fly) else {
            return false;
        };
        let Some((min, max)) = scene.bounds() else {
            return false;
        };
        let ahead = forward(f.yaw, f.pitch);
        let right = ahead.cross(Vec3::Y).normalize_or_zero();
        let mut step = Vec3::ZERO;
        for (key, dir) in [
            (egui::Key::W, ahead),
            (egui::Key::S, -ahead),
            (egui::Key::D, right),
            (egui::Key::A, -right),
            (egui::Key::E, Vec3::Y),
            (egui::Key::Q, -Vec3::Y),
        ] {
            if input.key_down(key) {
                step += dir;
            }
        }
        if step == Vec3::ZERO {
            return false;
        }
        let diagonal = (max - min).length().max(1e-3);
        f.eye += step.normalize() * f.speed * diagonal * dt.clamp(0.0, 0.1);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn builtin() -> Scene {
        crate::scene::load::open("builtin").expect("the built-in scene loads")
    }

    #[test]
    fn fly_mode_starts_from_the_orbit_view_and_moves_forward() {
        let scene = builtin();
        let mut rig = CameraRig::default();
        rig.drag(40.0, 10.0);
        let orbit = rig.camera(&scene).unwrap();
        rig.set_mode(CameraMode::Fly, &scene);
        let fly = rig.camera(&scene).unwrap();
        assert_eq!(fly.eye, orbit.eye);
        let (a, b) = (
            (orbit.target - orbit.eye).normalize(),
            (fly.target - fly.eye).normalize(),
        );
        assert!(a.dot(b) > 0.9999, "{a} vs {b}");

        // W for 0.1 s moves the eye along the view direction, by speed · diagonal · dt.
        let mut input = egui::InputState::default();
        input.keys_down.insert(egui::Key::W);
        assert!(rig.keys(&input, 0.1, &scene));
        let moved = rig.camera(&scene).unwrap();
        let step = moved.eye - fly.eye;
        let (min, max) = scene.bounds().unwrap();
        let want = 0.25 * (max - min).length() * 0.1;
        assert!((step.length() - want).abs() < 1e-3 * want, "{step}");
        assert!(step.normalize().dot(b) > 0.9999);

        // Orbit mode ignores the keys.
        rig.set_mode(CameraMode::Orbit, &scene);
        assert!(!rig.keys(&input, 0.1, &scene));
        assert_eq!(rig.camera(&scene).unwrap().eye, orbit.eye);
    }
}
