//! `ommscope render` (one frame to a PNG) and the frame benchmark behind
//! `ommscope bench SCENE --methods ... --frames N`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use ommscope::gpu::View;
use ommscope::gpu::ray_query::{AnyRenderer, Traversal};
use ommscope::micromap::bake::LevelChoice;
use ommscope::micromap::index::Level;
use ommscope::micromap::state::Format;
use ommscope::output::{self, ImageKind};
use ommscope::scene::bake::{Bake, BakeSettings, micromaps_for};
use ommscope::scene::{Scene, load};
use ommscope::trace::layout::Counters;
use ommscope::trace::{Camera, EffectsChoice, Method, TraceEffects, TraceGeometry, TraceScene};
use ommscope::tracer::{
    Backend, CameraPath, Clock, Device, FramePlan, FrameStats, MeanCounters, Tracer,
};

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
    /// The effects simulated: `auto` (what the scene calls for), `none`, or a comma list of
    /// alpha-test, blend, transmission. With `alpha-test` alone, BLEND and transmissive
    /// materials are traced as opaque.
    #[arg(long, default_value = "auto")]
    effects: EffectsChoice,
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
        ("raw", None | Some(4)) => Method::RAW4,
        ("raw", Some(2)) => Method::RAW2,
        ("tree", None | Some(4)) => Method::TREE4,
        ("tree", Some(2)) => Method::TREE2,
        ("tree-lo", None | Some(4)) => Method::TREE4_LO,
        ("tree-lo", Some(2)) => Method::TREE2_LO,
        ("tree-cr", None | Some(4)) => Method::TREE4_CR,
        ("tree-cr", Some(2)) => Method::TREE2_CR,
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

/// Flattens `scene` for `method` and `effects`, baking first when the method reads
/// micromaps.
pub fn flatten(
    scene: &Scene,
    method: Method,
    level: Option<Level>,
    effects: TraceEffects,
) -> Result<TraceScene> {
    let bake = method
        .micromap_format()
        .map(|format| bake(scene, format, level))
        .transpose()?;
    let geometry = TraceGeometry::new(scene)?;
    Ok(TraceScene::with_effects(
        geometry,
        scene,
        method,
        bake.as_ref().map(|b| &b.micromaps),
        bake.as_ref().map(|b| &b.blend_micromaps),
        effects,
    )?)
}

fn bake(scene: &Scene, format: Format, level: Option<Level>) -> Result<Bake> {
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
    if !b.blend_micromaps.entries.is_empty() {
        eprintln!(
            "baked {} blended triangles' coverage ({} maps, {} bytes) in {:.2} s",
            b.blend_micromaps.entries.len(),
            b.blend_micromaps.maps.len(),
            b.blend_micromaps.raw_bytes(),
            b.blend_seconds
        );
    }
    Ok(b)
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
        "counters: rays {}, any-hits {} ({} on layered surfaces, {} of them decided by a \
         coverage map), texture fallbacks {}, texture look-ups {}, layers composited {}",
        c.rays, c.any_hits, c.layer_any_hits, c.layer_known, c.fallbacks, c.texture_tests, c.layers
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
    let effects = args.effects.resolve(&scene);
    let flat = flatten(&scene, method, args.level, effects)?;
    let camera = camera.unwrap_or_else(|| flat.default_camera());
    let view = if args.overlay {
        View::OmmStates
    } else {
        View::Shaded
    };
    println!(
        "scene: {} ({} triangles), method {method}, effects {effects} ({}), {width}×{height}",
        scene.name,
        scene.triangles.len(),
        args.effects
    );
    let backend = if args.cpu { Backend::Cpu } else { Backend::Gpu };
    let device = Device::open(backend)?;
    let traversal = if args.cpu {
        Traversal::Bvh
    } else {
        args.traversal
    };
    let flat = Arc::new(flat);
    let mut tracer = Tracer::new(&device, flat.clone(), traversal, (width, height))?;
    let result = tracer.frame(&camera, view, true)?;
    match backend {
        Backend::Cpu => println!(
            "device: {}, {:.1} ms wall",
            device.description(),
            result.wall_seconds * 1e3
        ),
        Backend::Gpu => {
            println!("adapter: {}", device.description());
            match tracer.renderer() {
                Some(AnyRenderer::Rq(r)) => println!(
                    "traversal: rq (the driver's BVH: {} opaque + {} MASK triangles, built in {:.1} ms)",
                    r.structures.opaque,
                    r.structures.masked,
                    r.structures.build_seconds * 1e3
                ),
                _ => println!("traversal: bvh (ours)"),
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
        }
    }
    print_counters(&result.counters);
    let pixels = result.pixels.context("the tracer returned no pixels")?;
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
    /// The tracers (`--tracer gpu,cpu`).
    pub backends: Vec<Backend>,
    /// The effect sets, each measured (`--effects auto`, or `;`-separated sets).
    pub effects: Vec<EffectsChoice>,
}

/// One row of the frame benchmark: a method on a tracer and traversal.
#[derive(Debug, serde::Serialize)]
struct Row {
    method: Method,
    effects: TraceEffects,
    tracer: Backend,
    traversal: Traversal,
    available: bool,
    reason: Option<String>,
    clock: Option<Clock>,
    median_ms: Option<f64>,
    p95_ms: Option<f64>,
    min_ms: Option<f64>,
    max_ms: Option<f64>,
    iqr_ms: Option<f64>,
    /// Frames beyond 3× the median.
    outliers: Option<usize>,
    /// (p75 - p25) / median.
    spread: Option<f64>,
    ratio_to_texture: Option<f64>,
    /// This row's median over the same method's `bvh` row on the same tracer (`rq` rows).
    ratio_to_bvh: Option<f64>,
    /// This row's median over the same method's `gpu` row (`cpu` rows).
    ratio_to_gpu: Option<f64>,
    /// This row's median over the same method's row with the first effect set (rows of
    /// the other sets).
    ratio_to_first_effects: Option<f64>,
    /// Mean per frame.
    counters: Option<MeanCounters>,
    memory_bytes: Option<u64>,
    memory: Option<ommscope::trace::flat::MethodMemory>,
    /// Every timed frame, ms, in order.
    series_ms: Option<Vec<f64>>,
    /// Building the tracer (uploads; a pipeline compile the first time a method runs), ms.
    setup_ms: Option<f64>,
}

impl Row {
    fn unavailable(
        method: Method,
        effects: TraceEffects,
        tracer: Backend,
        traversal: Traversal,
        reason: String,
    ) -> Row {
        Row {
            method,
            effects,
            tracer,
            traversal,
            available: false,
            reason: Some(reason),
            clock: None,
            median_ms: None,
            p95_ms: None,
            min_ms: None,
            max_ms: None,
            iqr_ms: None,
            outliers: None,
            spread: None,
            ratio_to_texture: None,
            ratio_to_bvh: None,
            ratio_to_gpu: None,
            ratio_to_first_effects: None,
            counters: None,
            memory_bytes: None,
            memory: None,
            series_ms: None,
            setup_ms: None,
        }
    }

    fn measured(tracer: &Tracer, stats: FrameStats) -> Row {
        let s = stats.summary;
        let flat = tracer.scene();
        Row {
            method: flat.method,
            effects: flat.effects,
            tracer: tracer.device().backend(),
            traversal: tracer.traversal(),
            available: true,
            reason: None,
            clock: Some(stats.clock),
            median_ms: Some(s.median_ms),
            p95_ms: Some(s.p95_ms),
            min_ms: Some(s.min_ms),
            max_ms: Some(s.max_ms),
            iqr_ms: Some(s.iqr_ms),
            outliers: Some(s.outliers),
            spread: Some(s.iqr_ms / s.median_ms.max(1e-12)),
            ratio_to_texture: None,
            ratio_to_bvh: None,
            ratio_to_gpu: None,
            ratio_to_first_effects: None,
            counters: Some(stats.counters),
            memory_bytes: Some(flat.memory.total()),
            memory: Some(flat.memory),
            series_ms: Some(stats.series_ms),
            setup_ms: Some(tracer.setup_seconds * 1e3),
        }
    }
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
    let devices: Vec<(Backend, Device)> = b
        .backends
        .iter()
        .map(|&backend| Ok((backend, Device::open(backend)?)))
        .collect::<Result<_>>()?;
    let (width, height) = b.size;
    // The scene's BVH once; each method's payload once (a bake per format), shared by every
    // tracer and traversal.
    let geometry = TraceGeometry::new(&scene)?;
    let mut bakes: Vec<(Format, Bake)> = Vec::new();
    let plan = FramePlan {
        warmup: b.warmup,
        frames: b.frames,
        path: CameraPath::QuarterOrbit,
        view: View::Shaded,
        keep_first_image: false,
    };
    let effect_sets: Vec<TraceEffects> = {
        let mut sets = Vec::new();
        for choice in &b.effects {
            let set = choice.resolve(&scene);
            if !sets.contains(&set) {
                sets.push(set);
            }
        }
        sets
    };
    let first_effects = effect_sets.first().copied().unwrap_or_default();
    let mut rows = Vec::new();
    for (&method, &effects) in methods
        .iter()
        .flat_map(|m| effect_sets.iter().map(move |e| (m, e)))
    {
        if let Err(e) = method.check() {
            for &(backend, _) in &devices {
                for &traversal in &b.traversals {
                    rows.push(Row::unavailable(
                        method,
                        effects,
                        backend,
                        traversal,
                        e.to_string(),
                    ));
                }
            }
            continue;
        }
        let maps = match method.micromap_format() {
            None => None,
            Some(format) => {
                if !bakes.iter().any(|(f, _)| *f == format) {
                    bakes.push((format, bake(&scene, format, b.level)?));
                }
                bakes.iter().find(|(f, _)| *f == format).map(|(_, m)| m)
            }
        };
        let flat = Arc::new(TraceScene::with_effects(
            geometry.clone(),
            &scene,
            method,
            maps.map(|b| &b.micromaps),
            maps.map(|b| &b.blend_micromaps),
            effects,
        )?);
        for (backend, device) in &devices {
            for &traversal in &b.traversals {
                // Our BVH's errors end the benchmark; a traversal the tracer lacks (ray
                // queries on an adapter without them, or on the CPU) makes an unavailable row.
                let mut tracer = match Tracer::new(device, flat.clone(), traversal, (width, height))
                {
                    Ok(t) => t,
                    Err(e) if traversal == Traversal::Rq => {
                        rows.push(Row::unavailable(
                            method,
                            effects,
                            *backend,
                            traversal,
                            e.to_string(),
                        ));
                        continue;
                    }
                    Err(e) => return Err(e.into()),
                };
                eprintln!("measuring {method} ({backend}, {traversal}, effects {effects})");
                let stats = tracer.measure(&plan)?;
                rows.push(Row::measured(&tracer, stats));
            }
        }
    }
    let median_of = |rows: &[Row],
                     method: Method,
                     effects: TraceEffects,
                     backend: Backend,
                     traversal: Traversal| {
        rows.iter()
            .find(|r| {
                r.method == method
                    && r.effects == effects
                    && r.tracer == backend
                    && r.traversal == traversal
            })
            .and_then(|r| r.median_ms)
    };
    for i in 0..rows.len() {
        let (method, effects, backend, traversal) = (
            rows[i].method,
            rows[i].effects,
            rows[i].tracer,
            rows[i].traversal,
        );
        let texture = median_of(&rows, Method::Texture, effects, backend, traversal);
        let bvh = median_of(&rows, method, effects, backend, Traversal::Bvh)
            .filter(|_| traversal != Traversal::Bvh);
        let gpu = median_of(&rows, method, effects, Backend::Gpu, traversal)
            .filter(|_| backend != Backend::Gpu);
        let first = median_of(&rows, method, first_effects, backend, traversal)
            .filter(|_| effects != first_effects);
        let r = &mut rows[i];
        r.ratio_to_texture = r.median_ms.zip(texture).map(|(m, t)| m / t);
        r.ratio_to_bvh = r.median_ms.zip(bvh).map(|(m, t)| m / t);
        r.ratio_to_gpu = r.median_ms.zip(gpu).map(|(m, t)| m / t);
        r.ratio_to_first_effects = r.median_ms.zip(first).map(|(m, t)| m / t);
    }
    let adapters: Vec<String> = devices
        .iter()
        .map(|(backend, d)| format!("{backend}: {} ({})", d.description(), d.clock().label()))
        .collect();
    if b.json {
        let doc = serde_json::json!({
            "benchmark": "frames",
            "scene": scene.name,
            "tracers": adapters,
            "size": [width, height],
            "frames": b.frames,
            "warmup": b.warmup,
            "path": "quarter orbit",
            "traversals": b.traversals,
            "effects": effect_sets,
            "rows": rows,
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(ExitCode::SUCCESS);
    }
    for a in &adapters {
        println!("tracer {a}");
    }
    println!(
        "scene: {}, {width}×{height}, {} timed frames after {} warm-up on a quarter orbit",
        scene.name, b.frames, b.warmup
    );
    let rq_columns = b.traversals.iter().any(|&t| t != Traversal::Bvh);
    let cpu_columns = b.backends.len() > 1;
    let effect_columns = effect_sets.len() > 1;
    let mut head = String::from("| method |");
    let mut rule = String::from("| --- |");
    if effect_columns {
        head.push_str(&format!(" effects | × {first_effects} |"));
        rule.push_str(" --- | ---: |");
    }
    if cpu_columns {
        head.push_str(" tracer | × gpu |");
        rule.push_str(" --- | ---: |");
    }
    if rq_columns {
        head.push_str(" traversal | × bvh |");
        rule.push_str(" --- | ---: |");
    }
    head.push_str(" median ms | p95 ms | min–max ms | outliers | × texture | rays/frame | any-hits/frame | fallbacks/frame | bytes read |");
    rule.push_str(" ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    println!("{head}\n{rule}");
    let ratio = |x: Option<f64>| x.map_or("—".to_owned(), |x| format!("{x:.3}"));
    for r in &rows {
        let mut cells = format!("| {} |", r.method);
        if effect_columns {
            cells.push_str(&format!(
                " {} | {} |",
                r.effects,
                ratio(r.ratio_to_first_effects)
            ));
        }
        if cpu_columns {
            cells.push_str(&format!(" {} | {} |", r.tracer, ratio(r.ratio_to_gpu)));
        }
        if rq_columns {
            cells.push_str(&format!(" {} | {} |", r.traversal, ratio(r.ratio_to_bvh)));
        }
        match (r.median_ms, r.counters) {
            (Some(m), Some(c)) => println!(
                "{cells} {m:.2} | {:.2} | {:.2}–{:.2} | {} | {} | {:.0} | {:.0} | {:.0} | {} |",
                r.p95_ms.unwrap_or(m),
                r.min_ms.unwrap_or(m),
                r.max_ms.unwrap_or(m),
                r.outliers.unwrap_or(0),
                ratio(r.ratio_to_texture),
                c.rays,
                c.any_hits,
                c.fallbacks,
                r.memory_bytes.unwrap_or(0)
            ),
            _ => println!(
                "{cells} unavailable: {} | | | | | | | | |",
                r.reason.as_deref().unwrap_or("")
            ),
        }
    }
    Ok(ExitCode::SUCCESS)
}
