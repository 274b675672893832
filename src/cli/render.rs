//! `ommscope render` (one frame to a PNG) and the frame benchmark behind
//! `ommscope bench SCENE --methods ... --frames N`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use ommscope::gpu::ray_query::{AnyRenderer, Traversal};
use ommscope::gpu::{GpuContext, View};
use ommscope::micromap::bake::LevelChoice;
use ommscope::micromap::index::Level;
use ommscope::micromap::state::Format;
use ommscope::output::{self, ImageKind};
use ommscope::scene::bake::{BakeSettings, micromaps_for};
use ommscope::scene::{Scene, load};
use ommscope::trace::layout::Counters;
use ommscope::trace::{Camera, Method, TraceScene};

#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// A .gltf / .glb file, or `builtin`.
    scene: String,
    /// opaque, texture, bitmask, raw2, raw4 (or raw with --format), tree2, tree4 (the talk's
    /// succinct tree, or tree with --format), tree2-lo, tree4-lo (the level-order tree, or
    /// tree-lo with --format), tree2-cr, tree4-cr (the child-rank tree, or tree-cr with
    /// --format); fast-build and fast-trace are named but not available.
    #[arg(long, default_value = "texture")]
    method: String,
    /// Fixed subdivision level 0..=12 of the bake (default: automatic, 2×2 texels per
    /// micro-triangle).
    #[arg(long)]
    level: Option<Level>,
    /// 2 or 4 states, for `raw` / `tree` (raw2 and raw4 name it already).
    #[arg(long)]
    format: Option<u32>,
    /// Image size, WIDTHxHEIGHT, each side 1..=16384.
    #[arg(long, default_value = "640x480", value_parser = size_arg)]
    size: (u32, u32),
    /// EX,EY,EZ,TX,TY,TZ[,FOV]: eye, target, vertical field of view in degrees (default:
    /// frame the scene's bounds). A negative first number is fine: `--camera -0.5,1,2,0,0,0`
    /// (or `--camera=-0.5,1,2,0,0,0`).
    #[arg(long, allow_hyphen_values = true, value_parser = Camera::parse)]
    camera: Option<Camera>,
    /// Where to write the image: FILE.png, or FILE.jpg / FILE.jpeg (RGB: JPEG has no alpha).
    /// Checked before any work; written atomically (a failure leaves an old file as it was).
    #[arg(long, value_name = "FILE", value_parser = image_out)]
    out: PathBuf,
    /// Render with the CPU reference tracer instead of the GPU.
    #[arg(long)]
    cpu: bool,
    /// Colour each primary hit by what the any-hit code decided (green: known opaque,
    /// yellow: unknown + texture fallback, white: texture test, grey: opaque geometry; blue /
    /// red tint: skipped transparent / rejected by the texture test) instead of shading.
    #[arg(long)]
    overlay: bool,
    /// Who walks the acceleration structure: `bvh` (ours, default) or `rq` (the driver's,
    /// through ray queries; needs EXPERIMENTAL_RAY_QUERY, e.g. Mesa 25 lavapipe).
    #[arg(long, default_value = "bvh")]
    traversal: Traversal,
    #[command(flatten)]
    load: super::load_options::LoadOptions,
}

/// Parses `WIDTHxHEIGHT`.
pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("size '{s}' is not WIDTHxHEIGHT"))?;
    let w: u32 = w
        .trim()
        .parse()
        .with_context(|| format!("width in '{s}'"))?;
    let h: u32 = h
        .trim()
        .parse()
        .with_context(|| format!("height in '{s}'"))?;
    ommscope::trace::check_size(w, h)?;
    Ok((w, h))
}

/// `--size WIDTHxHEIGHT` as a clap value parser: each side 1..=16384 (`trace::check_size`).
pub fn size_arg(s: &str) -> Result<(u32, u32), String> {
    parse_size(s).map_err(|e| format!("{e:#}"))
}

/// An image output path as a clap value parser: `.png`, `.jpg` or `.jpeg`
/// (`ommscope::output::ImageKind`), else an error naming the extension and those accepted.
pub fn image_out(s: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(s);
    ImageKind::from_path(&path).map_err(|e| e.to_string())?;
    Ok(path)
}

/// The method a name and an optional `--format` give.
pub fn parse_method(name: &str, format: Option<u32>) -> Result<Method> {
    let method = match (name, format) {
        ("raw", None | Some(4)) => Method::Raw4,
        ("raw", Some(2)) => Method::Raw2,
        ("tree", None | Some(4)) => Method::Tree4,
        ("tree", Some(2)) => Method::Tree2,
        ("tree-lo", None | Some(4)) => Method::Tree4Lo,
        ("tree-lo", Some(2)) => Method::Tree2Lo,
        ("tree-cr", None | Some(4)) => Method::Tree4Cr,
        ("tree-cr", Some(2)) => Method::Tree2Cr,
        (_, Some(f)) if f != 2 && f != 4 => bail!("--format {f}: expected 2 or 4"),
        (name, format) => {
            let method: Method = name.parse()?;
            if let (Some(f), Some(own)) = (format, method.micromap_format())
                && own.bits_per_state() * 2 != f
            {
                bail!("--format {f} contradicts method {method}");
            }
            method
        }
    };
    method.check()?;
    Ok(method)
}

/// Flattens `scene` for `method`, baking first when the method reads micromaps.
pub fn flatten(scene: &Scene, method: Method, level: Option<Level>) -> Result<TraceScene> {
    let maps = method
        .micromap_format()
        .map(|format| bake(scene, format, level))
        .transpose()?;
    Ok(TraceScene::new(scene, method, maps.as_ref())?)
}

fn bake(
    scene: &Scene,
    format: Format,
    level: Option<Level>,
) -> Result<ommscope::micromap::micromaps::Micromaps> {
    let settings = BakeSettings {
        level: level.map_or_else(LevelChoice::default, LevelChoice::Fixed),
        format,
        ..BakeSettings::default()
    };
    let b = micromaps_for(scene, &settings, &|_, _| {})?;
    eprintln!(
        "baked {} masked triangles ({} maps, {} bytes, {}-state) in {:.2} s",
        b.micromaps.entries.len(),
        b.micromaps.maps.len(),
        b.micromaps.raw_bytes(),
        format.bits_per_state() * 2,
        b.seconds
    );
    Ok(b.micromaps)
}

/// Writes the frame as PNG or JPEG (by the extension), encoded in memory and then written
/// atomically (`ommscope::output`).
fn save_image(path: &Path, width: u32, height: u32, pixels: &[u32]) -> Result<()> {
    let bytes: Vec<u8> = pixels.iter().flat_map(|p| p.to_le_bytes()).collect();
    let img = image::RgbaImage::from_raw(width, height, bytes)
        .context("the image has the wrong number of pixels")?;
    output::write_image(path, &image::DynamicImage::ImageRgba8(img))?;
    Ok(())
}

fn print_counters(c: &Counters) {
    println!(
        "counters: rays {}, any-hits {}, texture fallbacks {}, texture look-ups {}",
        c.rays, c.any_hits, c.fallbacks, c.texture_tests
    );
}

pub fn run(args: RenderArgs) -> Result<ExitCode> {
    let method = parse_method(&args.method, args.format)?;
    let (width, height) = args.size;
    let camera = args.camera;
    // Before any work: the output can be written and is not the scene.
    output::check_target(&args.out)?;
    output::refuse_overwriting_input(&args.scene, &args.out, false, false)?;
    let scene = args.load.open(&args.scene)?;
    let flat = flatten(&scene, method, args.level)?;
    let camera = camera.unwrap_or_else(|| flat.default_camera());
    let view = if args.overlay {
        View::OmmStates
    } else {
        View::Shaded
    };
    let frame = view.apply(&flat.frame(&camera, width, height)?);
    println!(
        "scene: {} ({} triangles), method {method}, {width}×{height}",
        scene.name,
        scene.triangles.len()
    );
    let pixels = if args.cpu {
        let start = Instant::now();
        let (pixels, counters) = flat.render_cpu(&frame);
        println!(
            "device: CPU reference tracer, {:.1} ms wall",
            start.elapsed().as_secs_f64() * 1e3
        );
        print_counters(&counters);
        pixels
    } else {
        let ctx = GpuContext::new()?;
        let mut renderer = AnyRenderer::new(&ctx, &flat, width, height, args.traversal)?;
        renderer.set_view(view);
        let result = renderer.render(&frame, true)?;
        println!("adapter: {}", ctx.adapter_description());
        match &renderer {
            AnyRenderer::Rq(r) => println!(
                "traversal: rq (the driver's BVH: {} opaque + {} MASK triangles, built in {:.1} ms)",
                r.structures.opaque,
                r.structures.masked,
                r.structures.build_seconds * 1e3
            ),
            AnyRenderer::Bvh(_) => println!("traversal: bvh (ours)"),
        }
        match result.gpu_seconds {
            Some(s) => println!(
                "time: {:.2} ms GPU (timestamp queries), {:.2} ms wall",
                s * 1e3,
                result.wall_seconds * 1e3
            ),
            None => println!(
                "time: {:.2} ms wall (no TIMESTAMP_QUERY on this adapter)",
                result.wall_seconds * 1e3
            ),
        }
        print_counters(&result.counters);
        result.pixels.context("the renderer returned no pixels")?
    };
    println!(
        "memory the method reads: {} bytes (alpha texels {}, bitmask {}, micromaps {}, indices {})",
        flat.memory.total(),
        flat.memory.alpha_texels,
        flat.memory.bitmask,
        flat.memory.micromaps,
        flat.memory.micromap_indices
    );
    save_image(&args.out, width, height, &pixels)?;
    println!("wrote {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

/// The frame benchmark's settings.
#[derive(Clone, Debug)]
pub struct FrameBench {
    /// SCENE.
    pub scene: String,
    /// `all` or a comma-separated list.
    pub methods: String,
    /// Timed frames per method.
    pub frames: usize,
    /// Untimed frames first.
    pub warmup: usize,
    /// Image size.
    pub size: (u32, u32),
    /// Fixed bake level.
    pub level: Option<Level>,
    /// JSON output.
    pub json: bool,
    /// The traversals to measure each method with (`--traversal bvh|rq|both`).
    pub traversals: Vec<Traversal>,
}

/// The camera of frame `k` of `n` on the fixed path: a quarter orbit about the scene's
/// centre at the default framing distance and height.
pub fn path_camera(flat: &TraceScene, k: usize, n: usize) -> Camera {
    let base = flat.default_camera();
    let offset = base.eye - base.target;
    let angle = std::f32::consts::FRAC_PI_2 * k as f32 / n.max(1) as f32;
    let (s, c) = angle.sin_cos();
    let eye = glam::Vec3::new(
        offset.x * c - offset.z * s,
        offset.y,
        offset.x * s + offset.z * c,
    );
    Camera {
        eye: base.target + eye,
        ..base
    }
}

/// Counters averaged over the timed frames.
#[derive(Clone, Copy, Debug, serde::Serialize)]
struct MeanCounters {
    rays: f64,
    any_hits: f64,
    fallbacks: f64,
    texture_tests: f64,
}

#[derive(Debug, serde::Serialize)]
struct Row {
    method: Method,
    traversal: Traversal,
    available: bool,
    reason: Option<String>,
    median_ms: Option<f64>,
    min_ms: Option<f64>,
    max_ms: Option<f64>,
    /// (p75 - p25) / median.
    spread: Option<f64>,
    ratio_to_texture: Option<f64>,
    /// This row's median over the same method's `bvh` row (for `rq` rows).
    ratio_to_bvh: Option<f64>,
    /// Mean per frame.
    counters: Option<MeanCounters>,
    memory_bytes: Option<u64>,
    memory: Option<ommscope::trace::flat::MethodMemory>,
}

pub fn run_bench(b: FrameBench) -> Result<ExitCode> {
    let methods: Vec<Method> = if b.methods == "all" {
        Method::ALL.to_vec()
    } else {
        b.methods
            .split(',')
            .map(|m| m.trim().parse::<Method>())
            .collect::<Result<_, _>>()?
    };
    if b.frames == 0 {
        bail!("--frames must be at least 1");
    }
    let scene = load::open(&b.scene)
        .context("loading the scene (a benchmark target other than `index` and `bake` is one)")?;
    let ctx = GpuContext::new()?;
    let timing = if ctx.timestamps {
        "GPU timestamp queries"
    } else {
        "wall clock (no TIMESTAMP_QUERY)"
    };
    let (width, height) = b.size;
    let mut rows = Vec::new();
    let mut flat_cache: Option<(Method, TraceScene)> = None;
    for (method, traversal) in methods
        .iter()
        .flat_map(|&m| b.traversals.iter().map(move |&t| (m, t)))
    {
        // Our BVH's errors end the benchmark; the ray-query traversal's (an adapter without
        // ray queries) make an unavailable row. Both traversals of a method share its bake.
        let prepared = match method.check() {
            Err(e) => Err(e.to_string()),
            Ok(()) => {
                let flat = match &flat_cache {
                    Some((m, f)) if *m == method => f.clone(),
                    _ => {
                        let f = flatten(&scene, method, b.level)?;
                        flat_cache = Some((method, f.clone()));
                        f
                    }
                };
                match AnyRenderer::new(&ctx, &flat, width, height, traversal) {
                    Ok(r) => Ok((flat, r)),
                    Err(e) if traversal == Traversal::Rq => Err(e.to_string()),
                    Err(e) => return Err(e.into()),
                }
            }
        };
        let (flat, renderer) = match prepared {
            Ok(r) => r,
            Err(reason) => {
                rows.push(Row {
                    method,
                    traversal,
                    available: false,
                    reason: Some(reason),
                    median_ms: None,
                    min_ms: None,
                    max_ms: None,
                    spread: None,
                    ratio_to_texture: None,
                    ratio_to_bvh: None,
                    counters: None,
                    memory_bytes: None,
                    memory: None,
                });
                continue;
            }
        };
        eprintln!("measuring {method} ({traversal})");
        let total = b.warmup + b.frames;
        let mut times = Vec::with_capacity(b.frames);
        let mut sums = [0f64; 4];
        for k in 0..total {
            // Warm-up frames walk the same path as the timed ones.
            let camera = path_camera(&flat, k.saturating_sub(b.warmup), b.frames);
            let frame = flat.frame(&camera, width, height)?;
            let r = renderer.render(&frame, false)?;
            if k >= b.warmup {
                times.push(r.gpu_seconds.unwrap_or(r.wall_seconds) * 1e3);
                let c = r.counters;
                for (s, v) in
                    sums.iter_mut()
                        .zip([c.rays, c.any_hits, c.fallbacks, c.texture_tests])
                {
                    *s += v as f64;
                }
            }
        }
        times.sort_by(f64::total_cmp);
        let q = |p: f64| times[((times.len() - 1) as f64 * p).round() as usize];
        let median = q(0.5);
        rows.push(Row {
            method,
            traversal,
            available: true,
            reason: None,
            median_ms: Some(median),
            min_ms: Some(times[0]),
            max_ms: Some(times[times.len() - 1]),
            spread: Some((q(0.75) - q(0.25)) / median.max(1e-12)),
            ratio_to_texture: None,
            ratio_to_bvh: None,
            counters: {
                let [rays, any_hits, fallbacks, texture_tests] = sums.map(|s| s / b.frames as f64);
                Some(MeanCounters {
                    rays,
                    any_hits,
                    fallbacks,
                    texture_tests,
                })
            },
            memory_bytes: Some(flat.memory.total()),
            memory: Some(flat.memory),
        });
    }
    let median_of = |rows: &[Row], method: Method, traversal: Traversal| {
        rows.iter()
            .find(|r| r.method == method && r.traversal == traversal)
            .and_then(|r| r.median_ms)
    };
    for i in 0..rows.len() {
        let (method, traversal) = (rows[i].method, rows[i].traversal);
        let texture = median_of(&rows, Method::Texture, traversal);
        let bvh = median_of(&rows, method, Traversal::Bvh).filter(|_| traversal != Traversal::Bvh);
        let r = &mut rows[i];
        r.ratio_to_texture = r.median_ms.zip(texture).map(|(m, t)| m / t);
        r.ratio_to_bvh = r.median_ms.zip(bvh).map(|(m, t)| m / t);
    }
    // One column more when a traversal other than our BVH is measured.
    let rq_columns = b.traversals.iter().any(|&t| t != Traversal::Bvh);
    if b.json {
        let doc = serde_json::json!({
            "benchmark": "frames",
            "scene": scene.name,
            "adapter": ctx.adapter_description(),
            "timing": timing,
            "size": [width, height],
            "frames": b.frames,
            "warmup": b.warmup,
            "traversals": b.traversals,
            "rows": rows,
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!("adapter: {}", ctx.adapter_description());
        println!(
            "scene: {}, {width}×{height}, {} timed frames after {} warm-up, timing: {timing}",
            scene.name, b.frames, b.warmup
        );
        let (rq_head, rq_rule) = if rq_columns {
            (" traversal | × bvh |", " --- | ---: |")
        } else {
            ("", "")
        };
        println!(
            "| method |{rq_head} median ms | min–max ms | spread (IQR/median) | × texture | rays/frame | any-hits/frame | fallbacks/frame | bytes read |"
        );
        println!("| --- |{rq_rule} ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
        for r in &rows {
            let rq_cells = if rq_columns {
                format!(
                    " {} | {} |",
                    r.traversal,
                    r.ratio_to_bvh.map_or("—".to_owned(), |x| format!("{x:.3}"))
                )
            } else {
                String::new()
            };
            match (r.median_ms, r.counters) {
                (Some(m), Some(c)) => println!(
                    "| {} |{rq_cells} {m:.2} | {:.2}–{:.2} | {:.1}% | {} | {:.0} | {:.0} | {:.0} | {} |",
                    r.method,
                    r.min_ms.unwrap_or(m),
                    r.max_ms.unwrap_or(m),
                    100.0 * r.spread.unwrap_or(0.0),
                    r.ratio_to_texture
                        .map_or("—".to_owned(), |x| format!("{x:.3}")),
                    c.rays,
                    c.any_hits,
                    c.fallbacks,
                    r.memory_bytes.unwrap_or(0)
                ),
                _ => println!(
                    "| {} |{rq_cells} unavailable: {} | | | | | | | |",
                    r.method,
                    r.reason.as_deref().unwrap_or("")
                ),
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
