//! The render view: the scene traced by the CPU reference tracer ([`crate::trace`]; the GPU
//! tracer has no app bridge yet) at a small resolution on a background thread, with a method
//! switch (every method; those that cannot run are disabled with the reason), a camera that
//! orbits with the mouse, and clicking a pixel selects the triangle and barycentric point hit.

use std::sync::Arc;
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::time::Instant;

use egui::{ColorImage, Sense, TextureOptions, vec2};
use glam::{Quat, Vec3};

use super::ViewerContext;
use super::selection::Item;
use crate::micromap::index::{Variant, uv2index};
use crate::micromap::state::OpacityState;
use crate::scene::Scene;
use crate::scene::bake::Bake;
use crate::trace::{Camera, Method, TraceScene};

/// What a render depends on; a new one starts when it changes.
#[derive(Clone, Copy, Debug, PartialEq)]
struct RenderKey {
    bake: usize,
    method: Method,
    camera: [f32; 3],
    size: [u32; 2],
}

/// A finished render.
struct Rendered {
    key: RenderKey,
    result: Result<(ColorImage, f64), String>,
}

/// The view's state: method, orbit, the image and the render in flight.
pub struct RenderView {
    /// The method traced.
    pub method: Method,
    /// Orbit about the scene centre: yaw (radians, about +Y), pitch (radians), distance scale.
    pub orbit: [f32; 3],
    /// Image size, pixels.
    pub size: [u32; 2],
    /// The method of the image shown (what the renderer last ran).
    pub shown_method: Option<Method>,
    /// Milliseconds the last render took.
    pub last_ms: Option<f64>,
    texture: Option<egui::TextureHandle>,
    shown: Option<RenderKey>,
    pending: Option<(RenderKey, Receiver<Rendered>)>,
    error: Option<String>,
}

impl Default for RenderView {
    fn default() -> RenderView {
        RenderView {
            method: Method::Raw4,
            orbit: [0.0, 0.0, 1.0],
            size: [320, 200],
            shown_method: None,
            last_ms: None,
            texture: None,
            shown: None,
            pending: None,
            error: None,
        }
    }
}

impl std::fmt::Debug for RenderView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RenderView")
            .field("method", &self.method)
            .field("orbit", &self.orbit)
            .finish_non_exhaustive()
    }
}

/// Why `method` cannot trace this bake, if it cannot.
pub fn unavailable(method: Method, bake: &Bake) -> Option<String> {
    if let Err(e) = method.check() {
        return Some(e.to_string());
    }
    match (method.micromap_format(), bake.micromaps.format()) {
        (Some(want), Some(have)) if want != have => Some(format!(
            "reads {}-state micromaps; the bake is {}-state (bake again with that format)",
            want.bits_per_state() * 2,
            have.bits_per_state() * 2
        )),
        _ => None,
    }
}

/// The orbit camera: the default framing turned by yaw and pitch, moved by the distance scale.
fn camera(scene: &Scene, orbit: [f32; 3]) -> Option<Camera> {
    let (min, max) = scene.bounds()?;
    let base = Camera::framing(min, max);
    let offset = base.eye - base.target;
    let right = offset.cross(Vec3::Y).normalize_or_zero();
    let turn = Quat::from_axis_angle(Vec3::Y, orbit[0]) * Quat::from_axis_angle(right, orbit[1]);
    Some(Camera {
        eye: base.target + turn * offset * orbit[2],
        ..base
    })
}

impl RenderView {
    /// Draws the view.
    pub fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut ViewerContext<'_>) {
        let (Some(scene), Some(bake)) = (ctx.scene, ctx.bake) else {
            ui.label("No bake yet: the render appears when the scene is baked.");
            return;
        };
        ui.horizontal_wrapped(|ui| {
            ui.label("method");
            for m in Method::ALL {
                let why = unavailable(m, bake);
                let r = ui.add_enabled(
                    why.is_none(),
                    egui::Button::selectable(self.method == m, m.name()),
                );
                let r = match &why {
                    Some(why) => r.on_disabled_hover_text(why.as_str()),
                    None => r,
                };
                if r.clicked() {
                    self.method = m;
                }
            }
        });
        if let Some(why) = unavailable(self.method, bake) {
            ui.colored_label(ui.visuals().warn_fg_color, why);
            return;
        }
        let Some(cam) = camera(scene, self.orbit) else {
            ui.label("The scene is empty.");
            return;
        };
        let key = RenderKey {
            bake: Arc::as_ptr(bake) as usize,
            method: self.method,
            camera: cam.eye.to_array(),
            size: self.size,
        };
        self.poll(ui.ctx());
        let wanted = self.shown != Some(key) && self.pending.as_ref().map(|p| p.0) != Some(key);
        if wanted && self.pending.is_none() {
            self.start(ui.ctx(), key, scene, bake, cam);
        }
        if self.pending.is_some() {
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(30));
        }
        ui.label(format!(
            "CPU reference tracer, {}x{} px{}{}",
            self.size[0],
            self.size[1],
            self.last_ms
                .map(|ms| format!(", last frame {ms:.0} ms"))
                .unwrap_or_default(),
            if self.pending.is_some() {
                " (rendering...)"
            } else {
                ""
            }
        ));
        if let Some(e) = &self.error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
        let Some(texture) = &self.texture else {
            ui.spinner();
            return;
        };
        let avail = ui.available_size();
        let aspect = self.size[0] as f32 / self.size[1] as f32;
        let w = avail.x.min(avail.y * aspect).max(64.0);
        let image =
            egui::Image::new((texture.id(), vec2(w, w / aspect))).sense(Sense::click_and_drag());
        let response = ui.add(image);
        if response.dragged() {
            let d = response.drag_delta();
            self.orbit[0] -= d.x * 0.01;
            self.orbit[1] = (self.orbit[1] - d.y * 0.01).clamp(-1.2, 1.2);
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta().y);
            if scroll != 0.0 {
                self.orbit[2] = (self.orbit[2] * (-scroll / 300.0).exp()).clamp(0.05, 20.0);
            }
        }
        let to_pixel = |p: egui::Pos2| {
            let r = response.rect;
            let x = ((p.x - r.left()) / r.width() * self.size[0] as f32) as u32;
            let y = ((p.y - r.top()) / r.height() * self.size[1] as f32) as u32;
            (x.min(self.size[0] - 1), y.min(self.size[1] - 1))
        };
        if let Some(p) = response.hover_pos() {
            let (x, y) = to_pixel(p);
            ctx.selection.hover(Item::Pixel { x, y });
        }
        if response.clicked() {
            if let Some(p) = response.interact_pointer_pos() {
                let (x, y) = to_pixel(p);
                if let Some((tri, u, v)) = pick(scene, bake, &cam, self.size, x, y) {
                    if let Some(e) = bake
                        .micromaps
                        .entries
                        .iter()
                        .position(|e| e.triangle == tri)
                    {
                        ctx.selection
                            .select_entry(e, bake.micromaps.entries[e].level);
                        ctx.selection.point = Some([u, v]);
                    }
                }
            }
        }
        ui.small("drag: orbit, scroll: distance, click: select the masked triangle and point hit");
    }

    fn poll(&mut self, ctx: &egui::Context) {
        let Some((_, rx)) = &self.pending else {
            return;
        };
        match rx.try_recv() {
            Ok(done) => {
                self.pending = None;
                self.shown = Some(done.key);
                match done.result {
                    Ok((image, ms)) => {
                        self.texture =
                            Some(ctx.load_texture("render", image, TextureOptions::NEAREST));
                        self.shown_method = Some(done.key.method);
                        self.last_ms = Some(ms);
                        self.error = None;
                    }
                    Err(e) => self.error = Some(e),
                }
            }
            Err(TryRecvError::Empty) => {}
            Err(TryRecvError::Disconnected) => {
                self.pending = None;
                self.error = Some("the render thread ended without an image".to_owned());
            }
        }
    }

    fn start(
        &mut self,
        ctx: &egui::Context,
        key: RenderKey,
        scene: &Scene,
        bake: &Arc<Bake>,
        cam: Camera,
    ) {
        let (send, recv) = channel();
        // The scene is copied for the thread (it is small next to the texels the tracer copies).
        let scene = scene.clone();
        let bake = bake.clone();
        let wake = ctx.clone();
        let spawned = std::thread::Builder::new()
            .name("ommscope-render".to_owned())
            .spawn(move || {
                let start = Instant::now();
                let result = TraceScene::new(&scene, key.method, Some(&bake.micromaps))
                    .and_then(|ts| {
                        let frame = ts.frame(&cam, key.size[0], key.size[1])?;
                        Ok(ts.render_cpu(&frame).0)
                    })
                    .map(|pixels| {
                        let rgba: Vec<u8> = pixels.iter().flat_map(|p| p.to_le_bytes()).collect();
                        let image = ColorImage::from_rgba_unmultiplied(
                            [key.size[0] as usize, key.size[1] as usize],
                            &rgba,
                        );
                        (image, start.elapsed().as_secs_f64() * 1e3)
                    })
                    .map_err(|e| e.to_string());
                let _ = send.send(Rendered { key, result });
                wake.request_repaint();
            });
        match spawned {
            Ok(_) => self.pending = Some((key, recv)),
            Err(e) => self.error = Some(format!("could not start the render thread: {e}")),
        }
    }
}

/// The masked triangle and barycentric point under pixel `(x, y)`: the nearest hit whose
/// micromap state (at the entry's level) is not transparent. Brute force over the triangles
/// (Möller–Trumbore), which is instant for the scenes the app opens.
pub fn pick(
    scene: &Scene,
    bake: &Bake,
    cam: &Camera,
    size: [u32; 2],
    x: u32,
    y: u32,
) -> Option<(u32, f32, f32)> {
    let [origin, corner, du, dv] = cam.basis(size[0], size[1]);
    let o = Vec3::from(origin);
    let d =
        Vec3::from(corner) + Vec3::from(du) * (x as f32 + 0.5) + Vec3::from(dv) * (y as f32 + 0.5);
    let mut best: Option<(f32, u32, f32, f32)> = None;
    for (k, tri) in scene.triangles.iter().enumerate() {
        let [p0, p1, p2] = tri.positions;
        let (e1, e2) = (p1 - p0, p2 - p0);
        let pv = d.cross(e2);
        let det = e1.dot(pv);
        if det.abs() < 1e-12 {
            continue;
        }
        let tv = o - p0;
        let u = tv.dot(pv) / det;
        let qv = tv.cross(e1);
        let v = d.dot(qv) / det;
        let t = e2.dot(qv) / det;
        if u < 0.0 || v < 0.0 || u + v > 1.0 || t <= 0.0 || best.is_some_and(|b| t >= b.0) {
            continue;
        }
        if let Some(entry) = bake
            .micromaps
            .entries
            .iter()
            .find(|e| e.triangle == k as u32)
        {
            let micro = uv2index(Variant::Exact, u, v, entry.level).unwrap_or(0);
            if bake.micromaps.state(entry, micro) == Some(OpacityState::Transparent) {
                continue;
            }
        }
        best = Some((t, k as u32, u, v));
    }
    best.map(|(_, k, u, v)| (k, u, v))
}
