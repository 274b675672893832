//! The subdivision view: the selected triangle cut into the micro-triangles of the shown level,
//! coloured by their baked state, with bird-curve indices where they fit and the curve drawn
//! through the centroids in index order. Clicking picks the barycentric point that the other
//! views follow; scroll zooms, drag pans.
//!
//! Deep levels are drawn through the bird hierarchy: a node off screen is skipped, and a node
//! that is smaller than [`TINY_PX`] on screen (or uniform with micro-triangles too small to
//! outline) is filled in one colour and not subdivided. The number of shapes is therefore
//! bounded by the canvas area, not by `4^level` (16 M at level 12).

use std::sync::Arc;

use egui::{Color32, Pos2, Rect, Sense, Shape, Stroke, Vec2, epaint::Mesh, vec2};

use super::ViewerContext;
use super::palette;
use super::selection::Item;
use super::state_pyramid::{NodeState, StatePyramid};
use crate::micromap::index::{
    Level, MicroTriangle, Variant, check_point, path_of_centroid, uv2index,
};

/// Below this size (longest screen edge, points) a node is filled and not subdivided.
pub const TINY_PX: f32 = 2.5;

/// The curve is drawn when most micro-triangles are at least this large (longest edge).
const CURVE_PX: f32 = 14.0;

/// Micro-triangles at least this large get an outline.
const OUTLINE_PX: f32 = 7.0;

/// The mapping from barycentric `(u, v)` to the screen of the last frame drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CanvasTransform {
    /// Screen position of `(u, v) = (0, 0)`, the `w` corner.
    pub origin: Pos2,
    /// Points per unit of `u` (and of `v`).
    pub scale: f32,
    /// The canvas.
    pub rect: Rect,
}

impl CanvasTransform {
    /// Screen position of `(u, v)`: `u` to the right, `v` up.
    pub fn to_screen(&self, uv: [f64; 2]) -> Pos2 {
        Pos2::new(
            self.origin.x + (uv[0] as f32) * self.scale,
            self.origin.y - (uv[1] as f32) * self.scale,
        )
    }

    /// Barycentric `(u, v)` under a screen position.
    pub fn to_uv(&self, p: Pos2) -> [f32; 2] {
        [
            (p.x - self.origin.x) / self.scale,
            (self.origin.y - p.y) / self.scale,
        ]
    }
}

/// Which triangle the cached pyramid belongs to: the bake ([`crate::scene::bake::Bake::id`]) and the entry.
type PyramidKey = (u64, usize);

/// Counts of the last frame's drawing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DrawStats {
    /// Micro-triangles of the shown level drawn one by one.
    pub micro_triangles: usize,
    /// Coarser nodes filled in one colour (tiny or uniform).
    pub merged_nodes: usize,
}

/// The view's own state: the camera and the pyramid of the selected triangle.
#[derive(Debug)]
pub struct SubdivisionView {
    /// Magnification; 1 fits the triangle in the canvas.
    pub zoom: f32,
    /// Offset of the view, points.
    pub pan: Vec2,
    /// The last frame's mapping (tests use it to click a known point).
    pub canvas: Option<CanvasTransform>,
    /// What the last frame drew.
    pub stats: DrawStats,
    pyramid: Option<(PyramidKey, Arc<StatePyramid>)>,
}

impl Default for SubdivisionView {
    fn default() -> SubdivisionView {
        SubdivisionView {
            zoom: 1.0,
            pan: Vec2::ZERO,
            canvas: None,
            stats: DrawStats::default(),
            pyramid: None,
        }
    }
}

/// One micro-triangle of the shown level as drawn.
struct Drawn {
    index: u32,
    corners: [Pos2; 3],
    size: f32,
}

impl SubdivisionView {
    /// Draws the controls on the right and the canvas in the rest.
    pub fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut ViewerContext<'_>) {
        let Some(bake) = ctx.bake else {
            ui.label("No bake yet: the subdivision appears when the scene is baked.");
            return;
        };
        let Some(entry_index) = ctx.selection.entry else {
            ui.label("This scene has no masked triangles: nothing to subdivide.");
            return;
        };
        let Some(entry) = bake.micromaps.entries.get(entry_index).copied() else {
            ui.label(format!("Entry {entry_index} is not in this bake."));
            return;
        };
        let key = (bake.id, entry_index);
        let pyramid = match &self.pyramid {
            Some((k, p)) if *k == key => p.clone(),
            _ => match StatePyramid::build(&bake.micromaps, &entry) {
                Some(p) => {
                    let p = Arc::new(p);
                    self.pyramid = Some((key, p.clone()));
                    p
                }
                None => {
                    ui.colored_label(
                        ui.visuals().error_fg_color,
                        format!("Entry {entry_index} names a map the bake does not hold."),
                    );
                    return;
                }
            },
        };
        egui::Panel::right("subdivision_controls")
            .resizable(true)
            .default_size(250.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    self.controls(ui, ctx, entry_index, &pyramid);
                });
            });
        egui::CentralPanel::default().show(ui, |ui| self.canvas(ui, ctx, &pyramid));
    }

    fn controls(
        &mut self,
        ui: &mut egui::Ui,
        ctx: &mut ViewerContext<'_>,
        entry_index: usize,
        pyramid: &StatePyramid,
    ) {
        let SubdivisionView {
            zoom,
            pan,
            canvas: _,
            stats,
            pyramid: _,
        } = self;
        let selection = &mut *ctx.selection;
        let baked = pyramid.level();
        ui.heading("Subdivision");
        if let Some(entry) = ctx.bake.and_then(|b| b.micromaps.entries.get(entry_index)) {
            ui.label(format!(
                "entry {entry_index}: scene triangle {}, baked at level {}",
                entry.triangle, entry.level
            ));
            ui.label(match entry.index {
                crate::micromap::micromaps::OmmIndex::Map(m) => format!("map {m}"),
                crate::micromap::micromaps::OmmIndex::Special(s) => {
                    format!("special index {} (all {})", s.value(), s.0)
                }
            });
        }
        let mut level = selection.level.get();
        let response = ui.add(egui::Slider::new(&mut level, 0..=12).text("level shown"));
        if response.changed()
            && let Ok(l) = Level::new(level)
        {
            selection.level = l;
            selection.level_follows_bake = l == baked;
        }
        if ui
            .add_enabled(
                selection.level != baked,
                egui::Button::new(format!("show baked level {baked}")),
            )
            .clicked()
        {
            selection.level = baked;
            selection.level_follows_bake = true;
        }
        ui.separator();
        ui.strong("Selected point");
        let [mut u, mut v] = selection.point.unwrap_or([1.0 / 3.0, 1.0 / 3.0]);
        let mut changed = false;
        ui.horizontal(|ui| {
            let label = ui.label("u");
            changed |= ui
                .add(
                    egui::DragValue::new(&mut u)
                        .speed(0.001)
                        .range(0.0..=1.0)
                        .max_decimals(7),
                )
                .labelled_by(label.id)
                .changed();
            let label = ui.label("v");
            changed |= ui
                .add(
                    egui::DragValue::new(&mut v)
                        .speed(0.001)
                        .range(0.0..=1.0)
                        .max_decimals(7),
                )
                .labelled_by(label.id)
                .changed();
        });
        if changed {
            // Keep the point in the triangle: the coordinate not being edited gives way.
            if u + v > 1.0 {
                let over = u + v - 1.0;
                let prev = selection.point.unwrap_or([u, v]);
                if prev[0] != u {
                    v = (v - over).max(0.0);
                } else {
                    u = (u - over).max(0.0);
                }
            }
            selection.point = Some([u, v]);
        }
        match selection.point {
            None => {
                ui.label("Click the triangle (or type u and v) to pick a point.");
            }
            Some([u, v]) => point_info(ui, u, v, selection.level, pyramid),
        }
        ui.separator();
        palette::state_legend(ui, selection.level < baked);
        ui.horizontal(|ui| {
            let swatch = |ui: &mut egui::Ui, c, t: &str| palette::swatch(ui, c, t);
            swatch(ui, palette::CURVE, "bird curve");
            swatch(ui, palette::SELECTED, "selected");
            swatch(ui, palette::HOVERED, "hovered");
        });
        ui.separator();
        if ui.button("reset view").clicked() {
            *zoom = 1.0;
            *pan = Vec2::ZERO;
        }
        ui.label(format!(
            "zoom {:.1}x; drawn: {} micro-triangles, {} merged nodes",
            zoom, stats.micro_triangles, stats.merged_nodes
        ));
        ui.small("scroll: zoom, drag: pan, click: pick a point");
    }

    fn canvas(&mut self, ui: &mut egui::Ui, ctx: &mut ViewerContext<'_>, pyramid: &StatePyramid) {
        let size = ui.available_size().max(vec2(64.0, 64.0));
        let (response, painter) = ui.allocate_painter(size, Sense::click_and_drag());
        let rect = response.rect;
        painter.rect_filled(rect, 0.0, Color32::from_gray(24));
        let base = (rect.width().min(rect.height()) - 40.0).max(16.0);

        // Zoom about the pointer, pan by dragging.
        if response.hovered() {
            let (zoom_delta, scroll) = ui.input(|i| (i.zoom_delta(), i.smooth_scroll_delta().y));
            let factor = zoom_delta * (scroll / 200.0).exp();
            if factor != 1.0
                && let Some(p) = response.hover_pos()
            {
                let before = self.transform(rect, base);
                let uv = before.to_uv(p);
                self.zoom = (self.zoom * factor).clamp(0.25, 1.0e5);
                let after = self.transform(rect, base);
                let moved = after.to_screen([uv[0] as f64, uv[1] as f64]);
                self.pan += p - moved;
            }
        }
        if response.dragged() {
            self.pan += response.drag_delta();
        }
        let t = self.transform(rect, base);
        self.canvas = Some(t);

        let level = ctx.selection.level;
        if response.clicked()
            && let Some(p) = response.interact_pointer_pos()
        {
            let [u, v] = t.to_uv(p);
            if check_point(u, v).is_ok() {
                ctx.selection.point = Some([u.clamp(0.0, 1.0), v.clamp(0.0, 1.0)]);
            }
        }
        if let Some(p) = response.hover_pos() {
            let [u, v] = t.to_uv(p);
            if let Ok(index) = uv2index(Variant::Exact, u, v, level) {
                ctx.selection.hover(Item::MicroTriangle { index });
            }
        }

        // The hierarchy walk.
        let mut mesh = Mesh::default();
        let mut drawn = Vec::new();
        let mut stats = DrawStats::default();
        let painter = painter.with_clip_rect(rect);
        walk(
            &t, rect, pyramid, level, 0, 0, &mut mesh, &mut drawn, &mut stats,
        );
        painter.add(Shape::mesh(mesh));
        self.stats = stats;

        let outline = Stroke::new(1.0, Color32::from_black_alpha(140));
        for d in drawn.iter().filter(|d| d.size >= OUTLINE_PX) {
            painter.add(Shape::closed_line(d.corners.to_vec(), outline));
        }
        // The curve: segments between consecutive indices that were both drawn.
        let fine = drawn.iter().filter(|d| d.size >= CURVE_PX).count() * 2 > drawn.len();
        if fine {
            let stroke = Stroke::new(1.5, palette::CURVE);
            for pair in drawn.windows(2) {
                if pair[1].index == pair[0].index + 1 {
                    painter.line_segment(
                        [centroid(&pair[0].corners), centroid(&pair[1].corners)],
                        stroke,
                    );
                }
            }
        }
        // Indices where they fit.
        for d in &drawn {
            let digits = d.index.checked_ilog10().unwrap_or(0) as f32 + 1.0;
            if d.size >= 22.0 + 9.0 * digits {
                let font = egui::FontId::proportional((d.size / 6.0).clamp(9.0, 16.0));
                painter.text(
                    centroid(&d.corners),
                    egui::Align2::CENTER_CENTER,
                    d.index.to_string(),
                    font,
                    Color32::WHITE,
                );
            }
        }
        // The macro triangle.
        let corners = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]].map(|c| t.to_screen(c));
        painter.add(Shape::closed_line(
            corners.to_vec(),
            Stroke::new(1.5, Color32::from_gray(200)),
        ));
        for (c, name) in corners.iter().zip(["w", "u", "v"]) {
            let offset = match name {
                "w" => vec2(-10.0, 10.0),
                "u" => vec2(10.0, 10.0),
                _ => vec2(-10.0, -10.0),
            };
            painter.text(
                *c + offset,
                egui::Align2::CENTER_CENTER,
                name,
                egui::FontId::proportional(14.0),
                Color32::from_gray(200),
            );
        }

        // Highlights: the hovered item, then the selected point on top.
        match ctx.selection.hovered {
            Some(Item::TreeNode { depth, index }) => {
                if let Ok(l) = Level::new(depth) {
                    outline_micro(&painter, &t, index, l, Stroke::new(2.5, palette::HOVERED));
                }
            }
            Some(item) => {
                if let Some(index) = item.micro_triangle_at(level) {
                    outline_micro(
                        &painter,
                        &t,
                        index,
                        level,
                        Stroke::new(2.0, palette::HOVERED),
                    );
                }
            }
            None => {}
        }
        if let Some([u, v]) = ctx.selection.point {
            if let Ok(index) = uv2index(Variant::Exact, u, v, level) {
                outline_micro(
                    &painter,
                    &t,
                    index,
                    level,
                    Stroke::new(2.5, palette::SELECTED),
                );
            }
            let p = t.to_screen([u as f64, v as f64]);
            painter.circle(p, 4.0, Color32::BLACK, Stroke::new(2.0, palette::SELECTED));
        }
    }

    fn transform(&self, rect: Rect, base: f32) -> CanvasTransform {
        let scale = base * self.zoom;
        CanvasTransform {
            origin: rect.center() + vec2(-0.5 * scale, 0.5 * scale) + self.pan,
            scale,
            rect,
        }
    }
}

/// The selected point's numbers: `u, v, w`, index, corners, path, state.
fn point_info(ui: &mut egui::Ui, u: f32, v: f32, level: Level, pyramid: &StatePyramid) {
    ui.label(format!("u = {u:.6}, v = {v:.6}, w = {:.6}", 1.0 - u - v));
    let index = match uv2index(Variant::Exact, u, v, level) {
        Ok(index) => index,
        Err(e) => {
            ui.colored_label(ui.visuals().error_fg_color, e.to_string());
            return;
        }
    };
    ui.label(format!("index at level {level}: {index}"));
    let Ok(tri) = MicroTriangle::from_index(index, level) else {
        return;
    };
    let n = level.segments();
    let corners: Vec<String> = tri
        .corners
        .iter()
        .map(|[a, b]| format!("({a}/{n}, {b}/{n})"))
        .collect();
    ui.label(format!(
        "{} micro-triangle, corners (u, v): {}",
        if tri.upright { "upright" } else { "inverted" },
        corners.join(" ")
    ));
    let path: String = path_of_centroid(&tri)
        .iter()
        .map(|s| s.child.letter())
        .collect();
    ui.label(format!(
        "path: {}",
        if path.is_empty() { "(root)" } else { &path }
    ));
    let digits: Vec<String> = path_of_centroid(&tri)
        .iter()
        .map(|s| s.digit.to_string())
        .collect();
    if !digits.is_empty() {
        ui.label(format!("digits (base 4): {}", digits.join(" ")));
    }
    let state = match pyramid.node(level.get(), index) {
        NodeState::Uniform(s) => s.to_string(),
        NodeState::Mixed => "mixed (several baked states)".to_owned(),
    };
    ui.label(format!("state: {state}"));
}

/// Draws node `index` of `depth` and, where it must, its children.
#[allow(clippy::too_many_arguments)] // the walk's state, passed down unchanged
fn walk(
    t: &CanvasTransform,
    clip: Rect,
    pyramid: &StatePyramid,
    level: Level,
    depth: u32,
    index: u32,
    mesh: &mut Mesh,
    drawn: &mut Vec<Drawn>,
    stats: &mut DrawStats,
) {
    let Ok(node_level) = Level::new(depth) else {
        return;
    };
    let Ok(tri) = MicroTriangle::from_index(index, node_level) else {
        return;
    };
    let corners = [0, 1, 2].map(|k| {
        let [u, v] = tri.corner_uv(k);
        t.to_screen([u as f64, v as f64])
    });
    let bounds = Rect::from_points(&corners);
    if !bounds.intersects(clip) {
        return;
    }
    let size = (corners[0] - corners[1])
        .length()
        .max((corners[1] - corners[2]).length())
        .max((corners[2] - corners[0]).length());
    let state = pyramid.node(depth, index);
    let color = match state {
        NodeState::Uniform(s) => palette::state_color(s),
        NodeState::Mixed => palette::MIXED,
    };
    if depth == level.get() {
        fill(mesh, corners, color);
        drawn.push(Drawn {
            index,
            corners,
            size,
        });
        stats.micro_triangles += 1;
        return;
    }
    let micro_size = size / (1u32 << (level.get() - depth)) as f32;
    let stop = size < TINY_PX
        || (matches!(state, NodeState::Uniform(_)) && micro_size < OUTLINE_PX.min(5.0));
    if stop {
        fill(mesh, corners, color);
        stats.merged_nodes += 1;
        return;
    }
    for child in 4 * index..4 * index + 4 {
        walk(
            t,
            clip,
            pyramid,
            level,
            depth + 1,
            child,
            mesh,
            drawn,
            stats,
        );
    }
}

fn fill(mesh: &mut Mesh, corners: [Pos2; 3], color: Color32) {
    let base = mesh.vertices.len() as u32;
    for c in corners {
        mesh.colored_vertex(c, color);
    }
    mesh.add_triangle(base, base + 1, base + 2);
}

fn centroid(c: &[Pos2; 3]) -> Pos2 {
    Pos2::new(
        (c[0].x + c[1].x + c[2].x) / 3.0,
        (c[0].y + c[1].y + c[2].y) / 3.0,
    )
}

fn outline_micro(
    painter: &egui::Painter,
    t: &CanvasTransform,
    index: u32,
    level: Level,
    stroke: Stroke,
) {
    if let Ok(tri) = MicroTriangle::from_index(index, level) {
        let corners: Vec<Pos2> = (0..3)
            .map(|k| {
                let [u, v] = tri.corner_uv(k);
                t.to_screen([u as f64, v as f64])
            })
            .collect();
        painter.add(Shape::closed_line(corners, stroke));
    }
}
