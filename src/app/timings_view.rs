//! The Timings view: the render's frame time per method and traversal (a [`Series`]:
//! `raw4 · bvh`, `raw4 · rq`) over the last seconds (egui_plot; the driver's traversal dashed),
//! a table per series (frames, median / p95 / fastest time, outliers beyond 3× the
//! median, which the plot marks with red crosses, rays, any-hits, fallbacks and texture tests
//! per frame, the bytes the method reads), the A/B controls, and the app's own frame time.
//!
//! The frames come from the live render the app owns ([`LiveRender`], read and set through the
//! view context): turn on **A/B** to alternate the chosen methods on the
//! chosen traversals one frame each (same camera, same load, interleaved in time; one method on
//! both traversals compares our BVH with the driver's), or **continuous** to repeat the shown
//! method. The times are GPU timestamps of the trace pass where the adapter has
//! `TIMESTAMP_QUERY`, else wall time; the view says which.

use egui_plot::{Legend, Line, LineStyle, MarkerShape, Plot, PlotPoints, Points};

use super::ViewerContext;
use super::frame_timer::FrameTimer;
use super::render_view::{LiveRender, traversal_label, unavailable};
use super::timings::{MethodStats, Series};
use crate::gpu::ray_query::Traversal;
use crate::trace::Method;
use crate::tracer::OUTLIER_FACTOR;

/// The view's own state (none: the data is the live render's, [`LiveRender`]).
#[derive(Debug, Default)]
pub struct TimingsView {}

/// A method's colour in the plot and the table: fixed per method, so A and B keep theirs.
pub fn method_color(method: Method) -> egui::Color32 {
    const COLORS: [egui::Color32; 9] = [
        egui::Color32::from_rgb(150, 150, 150),
        egui::Color32::from_rgb(230, 159, 0),
        egui::Color32::from_rgb(86, 180, 233),
        egui::Color32::from_rgb(0, 158, 115),
        egui::Color32::from_rgb(213, 94, 0),
        egui::Color32::from_rgb(204, 121, 167),
        egui::Color32::from_rgb(0, 114, 178),
        egui::Color32::from_rgb(240, 228, 66),
        egui::Color32::from_rgb(120, 60, 200),
    ];
    let k = Method::ALL.iter().position(|m| *m == method).unwrap_or(0);
    COLORS[k % COLORS.len()]
}

/// Bytes for people: B, KB, MB (powers of 1000, as the README's tables).
pub fn bytes(n: u64) -> String {
    match n {
        n if n >= 10_000_000 => format!("{:.1} MB", n as f64 / 1e6),
        n if n >= 10_000 => format!("{:.1} KB", n as f64 / 1e3),
        n => format!("{n} B"),
    }
}

impl TimingsView {
    /// Draws the view.
    pub fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut ViewerContext<'_>, frame_timer: &FrameTimer) {
        let TimingsView {} = self;
        controls(ui, ctx);
        let render: &LiveRender = ctx.render;
        let log = &render.timings;
        let stats = log.all_stats();
        match stats.first() {
            Some(s) => ui.label(format!("frame times: {}", s.source.describe())),
            None => ui.label(
                "No frames yet: turn on A/B or continuous (or open the Render tab) to trace some.",
            ),
        };
        if let Some(adapter) = &render.adapter {
            ui.label(format!("adapter: {adapter}"));
        }

        let now = log.newest().unwrap_or(0.0);
        let window = log.window_seconds;
        Plot::new("frame_times")
            .legend(Legend::default())
            .height(220.0)
            .include_x(-window)
            .include_x(0.0)
            .include_y(0.0)
            .x_axis_label("seconds before the newest frame")
            .y_axis_label("ms")
            .allow_scroll(false)
            .show(ui, |plot| {
                for series in log.series() {
                    let points: PlotPoints = log
                        .samples
                        .iter()
                        .filter(|s| s.series() == series)
                        .map(|s| [s.at - now, s.ms])
                        .collect();
                    let style = match series.traversal {
                        Traversal::Bvh => LineStyle::Solid,
                        Traversal::Rq => LineStyle::dashed_loose(),
                    };
                    plot.line(
                        Line::new(series.label(), points)
                            .color(method_color(series.method))
                            .style(style),
                    );
                    // Outliers (beyond 3× the series' median) marked, so a slow frame is seen
                    // as one and not read as the method's cost.
                    if let Some(s) = stats.iter().find(|s| s.series() == series) {
                        let outliers: PlotPoints = log
                            .samples
                            .iter()
                            .filter(|x| x.series() == series && x.ms > OUTLIER_FACTOR * s.median_ms)
                            .map(|x| [x.at - now, x.ms])
                            .collect();
                        plot.points(
                            Points::new(format!("{} outliers", series.label()), outliers)
                                .shape(MarkerShape::Cross)
                                .radius(5.0)
                                .color(egui::Color32::RED),
                        );
                    }
                }
            });

        // Wider than the view on small windows: scroll sideways to the byte columns.
        egui::ScrollArea::horizontal()
            .id_salt("timings_table_scroll")
            .show(ui, |ui| table(ui, &stats));
        ab_ratios(ui, render, &stats);
        ui.separator();
        ui.label(format!("app: {}", frame_timer.text()));
        super::eval_view::show(ui, ctx);
    }
}

fn controls(ui: &mut egui::Ui, ctx: &mut ViewerContext<'_>) {
    let bake = ctx.bake;
    let render = &mut *ctx.render;
    ui.horizontal_wrapped(|ui| {
        ui.checkbox(&mut render.ab.enabled, "A/B mode")
            .on_hover_text("trace the methods ticked here in turn, one frame each");
        for m in Method::ALL {
            let why = bake.and_then(|b| unavailable(m, b));
            let mut on = render.ab.methods.contains(&m);
            let r = ui.add_enabled(
                why.is_none(),
                egui::Checkbox::new(&mut on, format!("A/B {}", m.name())),
            );
            let r = match &why {
                Some(why) => r.on_disabled_hover_text(why.as_str()),
                None => r,
            };
            if r.changed() {
                if on {
                    render.ab.methods.push(m);
                    // Keep the table's order.
                    render
                        .ab
                        .methods
                        .sort_by_key(|x| Method::ALL.iter().position(|y| y == x));
                } else {
                    render.ab.methods.retain(|x| *x != m);
                }
            }
        }
    });
    ui.horizontal_wrapped(|ui| {
        ui.label("A/B traversals");
        for t in [Traversal::Bvh, Traversal::Rq] {
            let why = render.traversal_unavailable(t);
            let mut on = render.ab.traversals.contains(&t);
            let r = ui.add_enabled(
                why.is_none(),
                egui::Checkbox::new(&mut on, format!("A/B {}", traversal_label(t))),
            );
            let r = match &why {
                Some(why) => r.on_disabled_hover_text(why.as_str()),
                None => r.on_hover_text("trace each A/B method on this traversal too"),
            };
            if r.changed() {
                if on {
                    render.ab.traversals.push(t);
                    render.ab.traversals.sort_by_key(|x| *x == Traversal::Rq);
                } else {
                    render.ab.traversals.retain(|x| *x != t);
                }
            }
        }
    });
    ui.horizontal_wrapped(|ui| {
        ui.checkbox(&mut render.continuous, "continuous")
            .on_hover_text("trace the Render tab's method every frame");
        ui.add(
            egui::Slider::new(&mut render.timings.window_seconds, 2.0..=60.0)
                .text("seconds kept")
                .integer(),
        );
        if ui.button("clear").clicked() {
            render.timings.clear();
        }
        ui.label(format!("{} frames traced", render.frames));
    });
}

fn table(ui: &mut egui::Ui, stats: &[MethodStats]) {
    egui::Grid::new("timings_table")
        .striped(true)
        .num_columns(13)
        .show(ui, |ui| {
            for h in [
                "method · traversal",
                "frames",
                "median ms",
                "p95 ms",
                "outliers",
                "fastest ms",
                "wall median ms",
                "rays / frame",
                "any-hits / frame",
                "fallbacks / frame",
                "texture tests / frame",
                "method reads",
                "geometry",
            ] {
                ui.strong(h);
            }
            ui.end_row();
            for s in stats {
                ui.colored_label(method_color(s.method), s.series().label());
                ui.label(s.frames.to_string());
                ui.label(format!("{:.2}", s.median_ms));
                ui.label(format!("{:.2}", s.p95_ms));
                ui.label(s.outliers.to_string())
                    .on_hover_text("frames beyond 3× the median (red crosses in the plot)");
                ui.label(format!("{:.2}", s.min_ms));
                ui.label(format!("{:.2}", s.median_wall_ms));
                for count in [s.rays, s.any_hits, s.fallbacks, s.texture_tests] {
                    ui.label(format!("{count:.0}"));
                }
                ui.label(s.memory.map(|m| bytes(m.total())).unwrap_or_default())
                    .on_hover_text(s.memory.map(|m| format!("{m:?}")).unwrap_or_default());
                ui.label(s.geometry_bytes.map(bytes).unwrap_or_default());
                ui.end_row();
            }
        });
}

/// Each A/B series' median against the first one's (`× A`), when both have frames: the
/// methods × traversals of the cycle, method-major.
fn ab_ratios(ui: &mut egui::Ui, render: &LiveRender, stats: &[MethodStats]) {
    let of = |k: Series| stats.iter().find(|s| s.series() == k);
    let cycle = render.ab.methods.iter().flat_map(|m| {
        render
            .ab
            .traversals
            .iter()
            .map(move |t| Series::new(*m, *t))
    });
    let mut present = cycle.filter_map(of);
    let Some(a) = present.next() else { return };
    let rest: Vec<String> = present
        .map(|s| {
            format!(
                "{} {:.2}x",
                s.series().label(),
                s.median_ms / a.median_ms.max(1e-9)
            )
        })
        .collect();
    if !rest.is_empty() {
        ui.label(format!(
            "A/B, median against {} (= 1): {}",
            a.series().label(),
            rest.join(", ")
        ));
    }
}
