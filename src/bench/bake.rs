//! `ommscope bench bake`: bake throughput (micro-triangles per second) at levels 4, 8, 12 and
//! auto, exact and sampled, on one core and on all cores, for the built-in scene, the largest
//! shared scene and a two-triangle quad over a 1024² binary alpha texture.

use std::time::Instant;

use glam::{Vec2, Vec3};

use crate::micromap::alpha::{Filter, Wrap};
use crate::micromap::bake::{LevelChoice, Mode};
use crate::micromap::index::Level;
use crate::micromap::state::Format;
use crate::scene::bake::{BakeSettings, bake_scene};
use crate::scene::{AlphaMode, Material, Sampler, Scene, Texture, TextureBinding, Triangle};

/// One measured bake.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    /// Which scene.
    pub case: String,
    /// `"4"`, `"8"`, `"12"` or `"auto"`.
    pub level: String,
    /// Exact or sampled.
    pub mode: Mode,
    /// Worker threads.
    pub threads: usize,
    /// Micro-triangles classified.
    pub micro_triangles: u64,
    /// Best wall time of the repetitions, whole bake, seconds.
    pub seconds: f64,
    /// Of which the per-material preparation (texels, square grids), seconds.
    pub prepare_seconds: f64,
    /// Of which the per-triangle classification, seconds.
    pub classify_seconds: f64,
    /// Millions of micro-triangles per second of classification.
    pub mtris_per_second: f64,
    /// Exact classification time over sampled, same case, level and threads (on exact rows).
    pub exact_over_sampled: Option<f64>,
}

/// A two-triangle quad over a `size²` binary alpha texture made from `alpha` (thresholded at
/// 0.5), or over procedural blobs when `alpha` is `None`.
pub fn binary_quad(size: u32, alpha: Option<&Texture>) -> Scene {
    let texels: Vec<f32> = (0..size * size)
        .map(|k| {
            let (x, y) = (k % size, k / size);
            let a = match alpha {
                Some(t) => {
                    let (tx, ty) = (x * t.width / size, y * t.height / size);
                    t.alpha[(ty * t.width + tx) as usize]
                }
                None => {
                    let (fx, fy) = (x as f32 / size as f32, y as f32 / size as f32);
                    0.5 + 0.5 * ((fx * 31.0).sin() * (fy * 27.0).cos())
                }
            };
            if a >= 0.5 { 1.0 } else { 0.0 }
        })
        .collect();
    let texture = Texture {
        name: "binary alpha".into(),
        width: size,
        height: size,
        rgba8: texels
            .iter()
            .map(|&a| [255, 255, 255, (a * 255.0) as u8])
            .collect(),
        alpha: texels,
        has_alpha: true,
    };
    let material = Material {
        name: "binary quad".into(),
        alpha_mode: AlphaMode::Mask { cutoff: 0.5 },
        base_color_factor: [1.0; 4],
        base_color_texture: Some(TextureBinding {
            texture: 0,
            sampler: Sampler {
                wrap_s: Wrap::Repeat,
                wrap_t: Wrap::Repeat,
                filter: Filter::Bilinear,
            },
            tex_coord: 0,
        }),
        double_sided: true,
        transmission: 0.0,
        transmission_texture: false,
        volume: None,
        emissive: [0.0; 3],
    };
    let p = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
    let uv = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
    Scene {
        name: format!("quad {size}²"),
        triangles: vec![
            Triangle {
                positions: [p[0], p[1], p[3]],
                uvs: [uv[0], uv[1], uv[3]],
                material: 0,
            },
            Triangle {
                positions: [p[2], p[3], p[1]],
                uvs: [uv[2], uv[3], uv[1]],
                material: 0,
            },
        ],
        materials: vec![material],
        textures: vec![texture],
        lights: vec![],
        warnings: vec![],
        ..Scene::default()
    }
}

fn level_name(level: &LevelChoice) -> String {
    match level {
        LevelChoice::Fixed(l) => l.to_string(),
        LevelChoice::Auto { .. } => "auto".into(),
    }
}

/// Measures every case. `levels_for(case)` picks the levels per case (deep levels on big
/// scenes take too much memory); `progress` gets a label per measurement.
pub fn run(
    cases: &[(String, Scene, Vec<LevelChoice>)],
    repetitions: usize,
    mut progress: impl FnMut(&str),
) -> Vec<Row> {
    let all = rayon::current_num_threads();
    let mut threads = vec![1];
    if all > 1 {
        threads.push(all);
    }
    let mut rows = Vec::new();
    for (case, scene, levels) in cases {
        for level in levels {
            for &t in &threads {
                let Ok(pool) = rayon::ThreadPoolBuilder::new().num_threads(t).build() else {
                    continue;
                };
                let mut pair = Vec::new();
                for mode in [Mode::Exact, Mode::Sampled] {
                    progress(&format!(
                        "{case}, level {}, {mode:?}, {t} thread(s)",
                        level_name(level)
                    ));
                    let settings = BakeSettings {
                        level: *level,
                        format: Format::FourState,
                        mode,
                        // A benchmark measures what it is given, however long.
                        max_work: u64::MAX,
                    };
                    let mut best: Option<(f64, f64, f64)> = None;
                    let mut micro = 0;
                    for _ in 0..repetitions.max(1) {
                        let start = Instant::now();
                        // Cannot be refused: there is no work limit.
                        let Ok(bake) = pool.install(|| bake_scene(scene, &settings, &|_, _| {}))
                        else {
                            continue;
                        };
                        let total = start.elapsed().as_secs_f64();
                        micro = bake.micro_triangles;
                        if best.is_none_or(|b| bake.classify_seconds < b.2) {
                            best = Some((total, bake.prepare_seconds, bake.classify_seconds));
                        }
                    }
                    let (total, prepare, classify) = best.unwrap_or((0.0, 0.0, 0.0));
                    pair.push(Row {
                        case: case.clone(),
                        level: level_name(level),
                        mode,
                        threads: t,
                        micro_triangles: micro,
                        seconds: total,
                        prepare_seconds: prepare,
                        classify_seconds: classify,
                        mtris_per_second: micro as f64 / classify.max(1e-9) / 1e6,
                        exact_over_sampled: None,
                    });
                }
                let ratio = pair[0].classify_seconds / pair[1].classify_seconds.max(1e-9);
                pair[0].exact_over_sampled = Some(ratio);
                rows.extend(pair);
            }
        }
    }
    rows
}

/// The cases of the README's table: the built-in scene, `largest` (a loaded shared scene) if
/// given, and the binary quad over `quad_texture`.
pub fn default_cases(
    builtin: Scene,
    largest: Option<Scene>,
    quad_texture: Option<&Texture>,
) -> Vec<(String, Scene, Vec<LevelChoice>)> {
    let l = |n| LevelChoice::Fixed(Level::new(n).unwrap_or(Level::MAX));
    let auto = LevelChoice::default();
    let mut cases = vec![("builtin".to_string(), builtin, vec![l(4), l(8), auto])];
    if let Some(s) = largest {
        cases.push((s.name.clone(), s, vec![l(4), l(8), auto]));
    }
    cases.push((
        "quad 1024² binary".to_string(),
        binary_quad(1024, quad_texture),
        vec![l(4), l(8), l(12), auto],
    ));
    cases
}

/// The rows as a Markdown table.
pub fn table(rows: &[Row]) -> String {
    let mut out = String::from(
        "| case | level | mode | threads | micro-triangles | prepare s | classify s | M micro-tris/s | exact / sampled |\n\
         |---|---:|---|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        out += &format!(
            "| {} | {} | {:?} | {} | {} | {:.4} | {:.4} | {:.1} | {} |\n",
            r.case,
            r.level,
            r.mode,
            r.threads,
            r.micro_triangles,
            r.prepare_seconds,
            r.classify_seconds,
            r.mtris_per_second,
            r.exact_over_sampled
                .map_or(String::new(), |x| format!("{x:.2}"))
        );
    }
    out
}
