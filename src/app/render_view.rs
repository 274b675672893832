//! The Render view: draws the [`LiveRender`] model the app owns — the scene traced live by
//! the wgpu compute tracer (or the CPU reference tracer, bit-identical) — with a method switch
//! (every method; those that cannot run are disabled with the reason), a traversal switch (our
//! BVH, or the driver's through ray queries: disabled with the reason where the device has no
//! `EXPERIMENTAL_RAY_QUERY` or the CPU tracer draws), the bake's level and format, an orbit or
//! fly camera ([`camera_rig`](super::camera_rig)), the A/B difference image, and a click that
//! selects the triangle and barycentric point the drawn method hit at that pixel ([`pick`]).
//!
//! The view's own state is only what egui needs to draw: the uploaded textures and where the
//! image was drawn. Everything else is the model's ([`super::render_model`]).

use egui::{Sense, TextureOptions, vec2};

use super::camera_rig::{CameraMode, CameraRig};
pub use super::render_model::{AbMode, LiveRender, RenderKey, unavailable};
use super::selection::Item;
use super::{AppCommand, ViewerContext};
use crate::gpu::ray_query::Traversal;
use crate::micromap::bake::LevelChoice;
use crate::micromap::index::Level;
use crate::micromap::state::Format;
use crate::scene::Scene;
use crate::scene::bake::Bake;
use crate::trace::effects::EFFECT_NAMES;
use crate::trace::layout::{
    OVERLAY_FALLBACK, OVERLAY_GEOMETRY, OVERLAY_KNOWN_OPAQUE, OVERLAY_MISS, OVERLAY_SKIPPED_TESTED,
    OVERLAY_SKIPPED_TRANSPARENT, OVERLAY_TESTED,
};
use crate::trace::{Camera, EffectsChoice, Method, TraceScene};
use crate::tracer::Backend;

/// Image sizes offered.
pub const SIZES: [[u32; 2]; 4] = [[160, 100], [320, 200], [640, 400], [1280, 800]];

/// The overlay's legend: what each colour of `trace::layout::OVERLAY_STATES` means.
pub const OVERLAY_LEGEND: [(&str, [f32; 3]); 7] = [
    ("miss", OVERLAY_MISS),
    ("opaque geometry", OVERLAY_GEOMETRY),
    ("micromap: opaque", OVERLAY_KNOWN_OPAQUE),
    ("unknown: texture fallback", OVERLAY_FALLBACK),
    ("texture/bitmask test", OVERLAY_TESTED),
    ("+ skipped transparent", OVERLAY_SKIPPED_TRANSPARENT),
    ("+ rejected by a test", OVERLAY_SKIPPED_TESTED),
];

/// How the switch names a traversal.
pub const fn traversal_label(t: Traversal) -> &'static str {
    match t {
        Traversal::Bvh => "our BVH",
        Traversal::Rq => "driver BVH (ray query)",
    }
}

/// What the Render view keeps to draw the model: the uploaded textures and the image's place.
#[derive(Default)]
pub struct RenderView {
    /// Where the image was drawn last frame, screen points (tests click into it).
    pub image_rect: Option<egui::Rect>,
    texture: Option<egui::TextureHandle>,
    diff_texture: Option<egui::TextureHandle>,
    /// The model's [`LiveRender::image_generation`] the textures hold.
    uploaded: Option<u64>,
}

impl std::fmt::Debug for RenderView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RenderView")
            .field("image_rect", &self.image_rect)
            .finish_non_exhaustive()
    }
}

/// Uploads `image` into `slot` (a new texture the first time).
fn upload(
    ctx: &egui::Context,
    slot: &mut Option<egui::TextureHandle>,
    name: &str,
    image: &egui::ColorImage,
) {
    match slot {
        Some(t) => t.set(image.clone(), TextureOptions::NEAREST),
        None => *slot = Some(ctx.load_texture(name, image.clone(), TextureOptions::NEAREST)),
    }
}

impl RenderView {
    /// Draws the view.
    pub fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut ViewerContext<'_>) {
        let (Some(scene), Some(bake)) = (ctx.scene, ctx.bake) else {
            ui.label("No bake yet: the render appears when the scene is baked.");
            return;
        };
        let render = &mut *ctx.render;
        if self.uploaded != Some(render.image_generation) {
            if let Some(image) = &render.image {
                upload(ui.ctx(), &mut self.texture, "render", image);
            }
            if let Some((_, _, d)) = &render.ab_difference {
                upload(ui.ctx(), &mut self.diff_texture, "A/B difference", &d.image);
            }
            self.uploaded = Some(render.image_generation);
        }
        method_row(ui, render, bake);
        controls_row(ui, render, scene);
        bake_row(ui, bake, ctx.job.is_some(), ctx.commands);
        if let Some(why) = unavailable(render.method, bake) {
            ui.colored_label(ui.visuals().warn_fg_color, why);
            return;
        }
        if let Some(why) = render.traversal_unavailable(render.traversal) {
            ui.colored_label(
                ui.visuals().warn_fg_color,
                format!("{}: {why}", traversal_label(render.traversal)),
            );
        }
        if render.camera.camera(scene).is_none() {
            ui.label("The scene is empty.");
            return;
        }
        ui.label(render.status());
        if let Some(e) = &render.gpu_error {
            ui.colored_label(
                ui.visuals().warn_fg_color,
                format!("no GPU tracer ({e}); the CPU reference tracer draws instead"),
            );
        }
        if let Some(e) = render.error() {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
        let difference = render
            .ab_difference
            .as_ref()
            .filter(|_| render.ab.enabled && render.ab.show_difference);
        if let Some((a, b, d)) = difference {
            ui.label(format!("{} against {}: {}", b.label(), a.label(), d.label()))
                .on_hover_text("magenta: pixels that differ; elsewhere A's image, dimmed. Click one to select its triangle and point (as A hit it)");
        }
        let (texture, click_frame) = match (difference, &self.diff_texture) {
            (Some((a, _, _)), Some(t)) => (Some(t), render.ab_frame(*a)),
            _ => (self.texture.as_ref(), render.shown_frame.clone()),
        };
        let Some(texture) = texture else {
            // A spinner only while a frame is on its way (one that failed says why above).
            if render.busy() {
                ui.spinner();
            }
            return;
        };
        let avail = ui.available_size() - vec2(0.0, 24.0);
        let aspect = render.size[0] as f32 / render.size[1] as f32;
        let w = avail.x.min(avail.y * aspect).max(64.0);
        let image =
            egui::Image::new((texture.id(), vec2(w, w / aspect))).sense(Sense::click_and_drag());
        let response = ui.add(image);
        self.image_rect = Some(response.rect);
        if response.dragged() {
            let d = response.drag_delta();
            render.camera.drag(d.x, d.y);
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta().y);
            if scroll != 0.0 {
                render.camera.scroll(scroll);
            }
            let moved = ui.input(|i| render.camera.keys(i, i.stable_dt, scene));
            if moved {
                ui.ctx().request_repaint();
            }
        }
        let size = render.size;
        let to_pixel = |p: egui::Pos2| {
            let r = response.rect;
            let x = ((p.x - r.left()) / r.width() * size[0] as f32) as u32;
            let y = ((p.y - r.top()) / r.height() * size[1] as f32) as u32;
            (x.min(size[0] - 1), y.min(size[1] - 1))
        };
        if let Some(p) = response.hover_pos() {
            let (x, y) = to_pixel(p);
            ctx.selection.hover(Item::Pixel { x, y });
        }
        if response.clicked()
            && let Some(p) = response.interact_pointer_pos()
        {
            let (x, y) = to_pixel(p);
            if let Some((flat, shown_camera)) = &click_frame
                && let Some((tri, u, v)) = pick(flat, shown_camera, size, x, y)
                && let Some(e) = bake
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
        if render.overlay && !render.ab.enabled {
            overlay_legend(ui);
        }
        ui.small(match render.camera.mode {
            CameraMode::Orbit => {
                "drag: orbit, scroll: distance, click: select the masked triangle and point hit"
            }
            CameraMode::Fly => {
                "drag: look, W/A/S/D/Q/E: move, scroll: speed, click: select the masked triangle and point hit"
            }
        });
    }
}

fn method_row(ui: &mut egui::Ui, render: &mut LiveRender, bake: &Bake) {
    ui.horizontal_wrapped(|ui| {
        ui.label("method");
        for m in Method::ALL {
            let why = unavailable(m, bake);
            let r = ui.add_enabled(
                why.is_none(),
                egui::Button::selectable(render.method == m, m.name()),
            );
            let r = match &why {
                Some(why) => r.on_disabled_hover_text(why.as_str()),
                None => r,
            };
            if r.clicked() {
                render.method = m;
            }
        }
    });
    ui.horizontal_wrapped(|ui| {
        ui.label("traversal");
        for t in [Traversal::Bvh, Traversal::Rq] {
            let why = render.traversal_unavailable(t);
            let r = ui.add_enabled(
                why.is_none(),
                egui::Button::selectable(render.traversal == t, traversal_label(t)),
            );
            let r = match &why {
                Some(why) => r.on_disabled_hover_text(why.as_str()),
                None => r.on_hover_text(match t {
                    Traversal::Bvh => "our binned-SAH BVH, walked in bvh.wgsl",
                    Traversal::Rq => {
                        "the driver's BLAS/TLAS through ray queries; any_hit decides each \
                         MASK candidate"
                    }
                }),
            };
            if r.clicked() {
                render.traversal = t;
            }
        }
    });
}

fn controls_row(ui: &mut egui::Ui, render: &mut LiveRender, scene: &Scene) {
    ui.horizontal_wrapped(|ui| {
        ui.label("tracer");
        for t in [Backend::Gpu, Backend::Cpu] {
            ui.selectable_value(&mut render.tracer, t, t.label());
        }
        let r = ui
            .add_enabled(
                render.shared_gpu.is_some(),
                egui::Checkbox::new(&mut render.share_device, "window's device"),
            )
            .on_hover_text(
                "trace on the device that draws the window (no second device; on a \
                 software adapter its frame times include the window's drawing)",
            )
            .on_disabled_hover_text("the window does not lend its wgpu device here");
        if r.changed() {
            // A new worker on the other device (dropping the old one waits for its frame).
            render.restart_worker();
        }
        ui.separator();
        ui.label("camera");
        let mut mode = render.camera.mode;
        ui.selectable_value(&mut mode, CameraMode::Orbit, "orbit");
        ui.selectable_value(&mut mode, CameraMode::Fly, "fly");
        if mode != render.camera.mode {
            render.camera.set_mode(mode, scene);
        }
        if ui.small_button("reset").clicked() {
            render.camera = CameraRig::default();
        }
        ui.separator();
        egui::ComboBox::from_label("size")
            .selected_text(format!("{}x{}", render.size[0], render.size[1]))
            .show_ui(ui, |ui| {
                for s in SIZES {
                    ui.selectable_value(&mut render.size, s, format!("{}x{}", s[0], s[1]));
                }
            });
        ui.checkbox(&mut render.continuous, "continuous")
            .on_hover_text("trace every frame, for a steady frame-time graph");
        ui.checkbox(&mut render.ab.enabled, "A/B")
            .on_hover_text("alternate the Timings view's A/B methods, one frame each");
        ui.add_enabled(
            render.ab.enabled,
            egui::Checkbox::new(&mut render.ab.show_difference, "A/B difference"),
        )
        .on_hover_text(
            "show where the first two A/B methods' images differ (magenta), with the count",
        );
        ui.checkbox(&mut render.overlay, "OMM overlay")
            .on_hover_text(
                "colour each primary hit by what the any-hit code decided (no shading, no \
             shadow rays; A/B frames stay shaded)",
            );
        effects_row(ui, render);
    });
}

/// The effects simulated: what the scene calls for, or a set the user picks (each effect's
/// pipeline holds only its code, so switching one off shows and times what it costs).
fn effects_row(ui: &mut egui::Ui, render: &mut LiveRender) {
    ui.separator();
    let calls_for = render.scene_effects;
    let mut auto = render.effects == EffectsChoice::Auto;
    if ui
        .checkbox(&mut auto, "scene's effects")
        .on_hover_text(format!("simulate what the scene calls for: {calls_for}"))
        .changed()
    {
        render.effects = if auto {
            EffectsChoice::Auto
        } else {
            EffectsChoice::Set(calls_for)
        };
    }
    let mut set = render.effects_traced();
    for (name, bit) in EFFECT_NAMES {
        let mut on = set.has(bit);
        let r = ui.add_enabled(!auto, egui::Checkbox::new(&mut on, name));
        let r = if calls_for.has(bit) {
            r
        } else {
            r.on_hover_text("the scene does not call for it")
        };
        if r.changed() {
            set = set.with(bit, on);
            render.effects = EffectsChoice::Set(set);
        }
    }
}

/// The overlay's colours, in a row.
fn overlay_legend(ui: &mut egui::Ui) {
    ui.horizontal_wrapped(|ui| {
        for (name, [r, g, b]) in OVERLAY_LEGEND {
            // The palette is linear; the tracers encode it to sRGB, as egui's `Rgba` does.
            let color = egui::Color32::from(egui::Rgba::from_rgb(r, g, b));
            let (rect, _) = ui.allocate_exact_size(vec2(12.0, 12.0), Sense::hover());
            ui.painter().rect_filled(rect, 2.0, color);
            ui.small(name);
        }
    });
}

/// The bake's format and level, changed here by baking again (the scene panel's settings
/// follow).
fn bake_row(ui: &mut egui::Ui, bake: &Bake, busy: bool, commands: &mut Vec<AppCommand>) {
    let current = bake.settings;
    ui.horizontal_wrapped(|ui| {
        ui.label("bake");
        for (format, name) in [
            (Format::TwoState, "bake 2-state"),
            (Format::FourState, "bake 4-state"),
        ] {
            let r = ui.add_enabled(
                !busy,
                egui::Button::selectable(current.format == format, name),
            );
            if r.clicked() && current.format != format {
                commands.push(AppCommand::BakeWith(crate::scene::bake::BakeSettings {
                    format,
                    ..current
                }));
            }
        }
        let level_text = |l: &LevelChoice| match l {
            LevelChoice::Auto { .. } => "auto".to_owned(),
            LevelChoice::Fixed(l) => l.get().to_string(),
        };
        let mut chosen = current.level;
        ui.add_enabled_ui(!busy, |ui| {
            egui::ComboBox::from_label("level")
                .selected_text(level_text(&current.level))
                .show_ui(ui, |ui| {
                    ui.selectable_value(&mut chosen, LevelChoice::default(), "auto");
                    for l in 0..=Level::MAX.get() {
                        if let Ok(level) = Level::new(l) {
                            ui.selectable_value(
                                &mut chosen,
                                LevelChoice::Fixed(level),
                                l.to_string(),
                            );
                        }
                    }
                });
        });
        if chosen != current.level {
            commands.push(AppCommand::BakeWith(crate::scene::bake::BakeSettings {
                level: chosen,
                ..current
            }));
        }
        if busy {
            ui.spinner();
        }
    });
}

/// The triangle and barycentric point that pixel `(x, y)` of a `size` image of `flat` at `cam`
/// shows: its primary ray replayed on the CPU twin with `flat`'s own method (the GPU's
/// traversal and any-hit bit for bit, [`TraceScene::primary_hit`]), so a click never selects
/// a triangle the image does not show. `None` for a miss.
pub fn pick(
    flat: &TraceScene,
    cam: &Camera,
    size: [u32; 2],
    x: u32,
    y: u32,
) -> Option<(u32, f32, f32)> {
    let frame = flat.frame(cam, size[0], size[1]).ok()?;
    flat.primary_hit(&frame, x, y)
        .map(|h| (h.scene_triangle, h.u, h.v))
}
