//! The pinhole camera and the sun.
//!
//! The camera's ray basis is computed once per frame in f64 and rounded to f32
//! ([`GpuFrame`](super::layout::GpuFrame)'s `origin`, `corner`, `du`, `dv`), so the CPU and GPU tracers start from the
//! same numbers and only the per-pixel arithmetic runs on each side.

use glam::{DVec3, Vec3};

use super::TraceError;

/// A pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position, world space, metres.
    pub eye: Vec3,
    /// The point looked at.
    pub target: Vec3,
    /// Up hint (need not be orthogonal to the view direction, must not be parallel to it).
    pub up: Vec3,
    /// Vertical field of view, degrees, in `(0, 180)`.
    pub vfov_degrees: f32,
}

/// The direction the default camera looks from, toward the scene's centre: from the
/// south-east (+x, +z), about 25° above the horizon.
pub const DEFAULT_VIEW_FROM: Vec3 = Vec3::new(0.6, 0.4, 0.7);

/// The default sun when a scene has no directional light: light travelling down and away.
pub const DEFAULT_SUN_DIRECTION: Vec3 = Vec3::new(-0.37, -0.77, -0.53);

impl Camera {
    /// A camera that frames the box `(min, max)` from [`DEFAULT_VIEW_FROM`] with a 50° field
    /// of view: the box's bounding sphere fits the vertical view.
    pub fn framing(min: Vec3, max: Vec3) -> Camera {
        let centre = (min + max) * 0.5;
        let radius = ((max - min).length() * 0.5).max(1e-3);
        let vfov_degrees = 50.0f32;
        let half = (vfov_degrees.to_radians() * 0.5).sin();
        let distance = radius / half * 0.62;
        Camera {
            eye: centre + DEFAULT_VIEW_FROM.normalize() * distance,
            target: centre,
            up: Vec3::Y,
            vfov_degrees,
        }
    }

    /// Parses `EX,EY,EZ,TX,TY,TZ[,FOV]` (eye, target, vertical field of view in degrees,
    /// default 50); up is +Y.
    pub fn parse(text: &str) -> Result<Camera, TraceError> {
        let bad = |why: &str| TraceError::Camera(format!("'{text}': {why}"));
        let values: Vec<f32> = text
            .split(',')
            .map(|s| s.trim().parse::<f32>())
            .collect::<Result<_, _>>()
            .map_err(|_| bad("expected comma-separated numbers EX,EY,EZ,TX,TY,TZ[,FOV]"))?;
        if values.len() != 6 && values.len() != 7 {
            return Err(bad("expected 6 or 7 numbers"));
        }
        let camera = Camera {
            eye: Vec3::new(values[0], values[1], values[2]),
            target: Vec3::new(values[3], values[4], values[5]),
            up: Vec3::Y,
            vfov_degrees: values.get(6).copied().unwrap_or(50.0),
        };
        camera.check()?;
        Ok(camera)
    }

    /// Checks that the camera can make rays: finite, eye ≠ target, up not along the view,
    /// field of view in `(0, 180)`.
    pub fn check(&self) -> Result<(), TraceError> {
        let bad = |why: &str| Err(TraceError::Camera(why.to_owned()));
        if !(self.eye.is_finite() && self.target.is_finite() && self.up.is_finite()) {
            return bad("the camera's coordinates must be finite");
        }
        if !(self.vfov_degrees > 0.0 && self.vfov_degrees < 180.0) {
            return bad("the field of view must be in (0, 180) degrees");
        }
        let forward = (self.target - self.eye).as_dvec3();
        if forward.length() < 1e-9 {
            return bad("eye and target coincide");
        }
        if forward.normalize().cross(self.up.as_dvec3()).length() < 1e-6 {
            return bad("the view direction is parallel to up (+Y)");
        }
        Ok(())
    }

    /// The ray basis for a `width × height` image: `(origin, corner, du, dv)` where pixel
    /// `(x, y)` looks along `corner + du·(x + 0.5) + dv·(y + 0.5)` (row 0 at the top).
    pub fn basis(&self, width: u32, height: u32) -> [[f32; 3]; 4] {
        let forward = (self.target - self.eye).as_dvec3().normalize();
        let right = forward.cross(self.up.as_dvec3()).normalize();
        let up = right.cross(forward);
        let h = (self.vfov_degrees as f64).to_radians() * 0.5;
        let half_height = h.tan();
        let half_width = half_height * width as f64 / height.max(1) as f64;
        let corner: DVec3 = forward - right * half_width + up * half_height;
        let du = right * (2.0 * half_width / width.max(1) as f64);
        let dv = -up * (2.0 * half_height / height.max(1) as f64);
        [
            self.eye.to_array(),
            corner.as_vec3().to_array(),
            du.as_vec3().to_array(),
            dv.as_vec3().to_array(),
        ]
    }
}
