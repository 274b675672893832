//! The scene panel (left): what the scene holds, the bake settings and the Bake button, the
//! bake's progress and result, and which masked triangle is selected.

use std::path::PathBuf;
use std::sync::mpsc::{Receiver, TryRecvError, channel};

use super::bake_job::SceneSource;
use super::{AppCommand, ViewerContext};
use crate::micromap::bake::{LevelChoice, Mode};
use crate::micromap::index::Level;
use crate::micromap::micromaps::OmmIndex;
use crate::micromap::state::Format;
use crate::scene::bake::{BakeSettings, MicromapsSource};
use crate::scene::effects::Effects;
use crate::scene::{AlphaMode, Scene};

/// The panel's state: the settings being edited and a file dialog that may be open.
#[derive(Debug)]
pub struct ScenePanel {
    /// The settings the next bake uses.
    pub settings: BakeSettings,
    /// The level used when "fixed" is chosen.
    fixed_level: u32,
    /// The answer of an open file dialog (run on its own thread; `None` = cancelled).
    dialog: Option<Receiver<Option<PathBuf>>>,
    /// The loaded scene's effects, one line each ([`Effects::lines`]), made once per load.
    effects: Vec<String>,
}

impl Default for ScenePanel {
    fn default() -> ScenePanel {
        ScenePanel {
            settings: BakeSettings::default(),
            fixed_level: 6,
            dialog: None,
            effects: Vec::new(),
        }
    }
}

impl ScenePanel {
    /// Takes in a newly loaded scene: what it calls for, read once (O(triangles)).
    pub fn scene_loaded(&mut self, scene: &Scene) {
        self.effects = Effects::of(scene).lines(scene);
    }

    /// Draws the panel; what the user asks for goes to `ctx.commands`.
    pub fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut ViewerContext<'_>) {
        let ScenePanel {
            settings,
            fixed_level,
            dialog,
            effects,
        } = self;
        // A dialog's answer.
        if let Some(rx) = dialog {
            match rx.try_recv() {
                Ok(Some(path)) => {
                    ctx.commands.push(AppCommand::Open(SceneSource::Path(path)));
                    *dialog = None;
                }
                Ok(None) | Err(TryRecvError::Disconnected) => *dialog = None,
                Err(TryRecvError::Empty) => {}
            }
        }

        ui.heading("Scene");
        ui.horizontal(|ui| {
            if ui
                .add_enabled(dialog.is_none(), egui::Button::new("Open..."))
                .on_hover_text("Open a .gltf or .glb file (or drop one on the window)")
                .clicked()
            {
                *dialog = Some(open_dialog(ui.ctx().clone()));
            }
            if ui.button("Built-in scene").clicked() {
                ctx.commands
                    .push(AppCommand::Open(SceneSource::Named("builtin".to_owned())));
            }
        });
        match ctx.scene {
            None => {
                ui.label("No scene loaded.");
            }
            Some(scene) => {
                ui.label(egui::RichText::new(&scene.name).strong());
                let masked = scene.masked_triangles().len();
                ui.label(format!(
                    "{} triangles, {} masked, {} materials, {} textures",
                    scene.triangles.len(),
                    masked,
                    scene.materials.len(),
                    scene.textures.len()
                ));
                egui::CollapsingHeader::new("Masked materials")
                    .default_open(true)
                    .show(ui, |ui| {
                        let mut any = false;
                        for (m, mat) in scene.materials.iter().enumerate() {
                            let AlphaMode::Mask { cutoff } = mat.alpha_mode else {
                                continue;
                            };
                            any = true;
                            let count = scene
                                .triangles
                                .iter()
                                .filter(|t| t.material as usize == m)
                                .count();
                            let texture = mat
                                .base_color_texture
                                .as_ref()
                                .and_then(|b| scene.textures.get(b.texture))
                                .map(|t| format!("{}x{}", t.width, t.height))
                                .unwrap_or_else(|| "no texture".to_owned());
                            ui.label(format!(
                                "{}: cutoff {cutoff}, {count} triangles, {texture}",
                                mat.name
                            ));
                        }
                        if !any {
                            ui.label("none");
                        }
                    });
                egui::CollapsingHeader::new("Effects")
                    .default_open(true)
                    .show(ui, |ui| {
                        for line in effects.iter() {
                            ui.label(line);
                        }
                    });
                if !scene.warnings.is_empty() {
                    egui::CollapsingHeader::new(format!("{} load warnings", scene.warnings.len()))
                        .default_open(true)
                        .show(ui, |ui| {
                            for w in &scene.warnings {
                                ui.colored_label(ui.visuals().warn_fg_color, w);
                            }
                        });
                }
            }
        }

        ui.separator();
        ui.heading("Bake");
        let mut auto = matches!(settings.level, LevelChoice::Auto { .. });
        ui.horizontal(|ui| {
            ui.label("level");
            ui.radio_value(&mut auto, true, "auto");
            ui.radio_value(&mut auto, false, "fixed");
        });
        if auto {
            let mut scale = match settings.level {
                LevelChoice::Auto { scale, .. } => scale,
                LevelChoice::Fixed(_) => 2.0,
            };
            ui.horizontal(|ui| {
                let label = ui.label("texels per micro-edge");
                ui.add(
                    egui::DragValue::new(&mut scale)
                        .speed(0.05)
                        .range(0.25..=64.0),
                )
                .labelled_by(label.id);
            });
            settings.level = LevelChoice::Auto {
                scale,
                max: Level::MAX,
            };
        } else {
            if let LevelChoice::Fixed(l) = settings.level {
                *fixed_level = l.get();
            }
            ui.add(egui::Slider::new(fixed_level, 0..=12).text("fixed level"));
            settings.level = LevelChoice::Fixed(Level::new(*fixed_level).unwrap_or(Level::MAX));
        }
        ui.horizontal(|ui| {
            ui.label("format");
            ui.radio_value(&mut settings.format, Format::TwoState, "2-state");
            ui.radio_value(&mut settings.format, Format::FourState, "4-state");
        });
        ui.horizontal(|ui| {
            ui.label("mode");
            ui.radio_value(&mut settings.mode, Mode::Exact, "exact");
            ui.radio_value(&mut settings.mode, Mode::Sampled, "sampled");
        });
        let busy = ctx.job.is_some();
        if ui
            .add_enabled(!busy && ctx.scene.is_some(), egui::Button::new("Bake"))
            .clicked()
        {
            ctx.commands.push(AppCommand::Bake);
        }
        if let Some(job) = ctx.job {
            let (done, total) = job.progress();
            if job.is_loading() {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label(format!("loading {}", job.label));
                });
            } else {
                let fraction = if total == 0 {
                    0.0
                } else {
                    done as f32 / total as f32
                };
                ui.add(
                    egui::ProgressBar::new(fraction)
                        .text(format!("baking: {done} / {total} triangles")),
                );
            }
        }
        if let Some(bake) = ctx.bake {
            let m = &bake.micromaps;
            let special = m
                .entries
                .iter()
                .filter(|e| matches!(e.index, OmmIndex::Special(_)))
                .count();
            let source = match (
                bake.source,
                ctx.scene.and_then(|s| s.file_micromaps.as_ref()),
            ) {
                (MicromapsSource::File, Some(file)) => format!(
                    "micromaps from file (EXT_mesh_opacity_micromap, {} records, levels {}, {}): ",
                    file.records,
                    list(&file.levels),
                    file.formats
                        .iter()
                        .map(|&f| if f == 1 { "2-state" } else { "4-state" })
                        .collect::<Vec<_>>()
                        .join(" and ")
                ),
                _ => format!("baked in {:.0} ms: ", bake.seconds * 1e3),
            };
            ui.label(format!(
                "{source}{} entries ({} special), {} unique maps, {} raw bytes",
                m.entries.len(),
                special,
                m.maps.len(),
                m.raw_bytes()
            ));
            if bake.source == MicromapsSource::File {
                ui.label("level and format settings do not rebake: start with --rebake to bake");
            }

            ui.separator();
            ui.heading("Triangle");
            if m.entries.is_empty() {
                ui.label("no masked triangles");
            } else {
                let last = m.entries.len() - 1;
                let mut e = ctx.selection.entry.unwrap_or(0).min(last);
                let before = e;
                ui.horizontal(|ui| {
                    let label = ui.label("entry");
                    ui.add(egui::DragValue::new(&mut e).range(0..=last))
                        .labelled_by(label.id);
                    if ui
                        .small_button("<")
                        .on_hover_text("previous entry")
                        .clicked()
                    {
                        e = e.saturating_sub(1);
                    }
                    if ui.small_button(">").on_hover_text("next entry").clicked() {
                        e = (e + 1).min(last);
                    }
                });
                if ui
                    .button("next with a map")
                    .on_hover_text("the next entry that is not a special index")
                    .clicked()
                {
                    let n = m.entries.len();
                    if let Some(found) = (1..=n)
                        .map(|k| (e + k) % n)
                        .find(|&i| matches!(m.entries[i].index, OmmIndex::Map(_)))
                    {
                        e = found;
                    }
                }
                if e != before || ctx.selection.entry.is_none() {
                    ctx.selection.select_entry(e, m.entries[e].level);
                }
                if let Some(entry) = m.entries.get(e) {
                    let kind = match entry.index {
                        OmmIndex::Map(map) => format!("map {map}"),
                        OmmIndex::Special(s) => format!("special ({})", s.0),
                    };
                    ui.label(format!(
                        "scene triangle {}, level {}, {kind}",
                        entry.triangle, entry.level
                    ));
                }
            }
        }
    }
}

/// Runs the file dialog on its own thread (it blocks until the user answers).
/// `1, 2, 5`.
fn list(values: &[u32]) -> String {
    values
        .iter()
        .map(u32::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

fn open_dialog(ctx: egui::Context) -> Receiver<Option<PathBuf>> {
    let (send, recv) = channel();
    let spawned = std::thread::Builder::new()
        .name("ommscope-dialog".to_owned())
        .spawn(move || {
            let path = rfd::FileDialog::new()
                .add_filter("glTF", &["gltf", "glb"])
                .pick_file();
            let _ = send.send(path);
            ctx.request_repaint();
        });
    if spawned.is_err() {
        log_error("could not start the file dialog thread");
    }
    recv
}

fn log_error(message: &str) {
    eprintln!("error: {message}");
}
