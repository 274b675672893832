//! The driver's BVH: the same frame traced through wgpu's ray queries
//! (`EXPERIMENTAL_RAY_QUERY`, Vulkan's `VK_KHR_ray_query`) instead of our binned-SAH BVH.
//!
//! The shader (`shaders/trace_rq.wgsl`) is trace.wgsl with its `fn trace` replaced, so the
//! frame, the shading, the counters and the entry point are the same code, and anyhit.wgsl's
//! `any_hit` decides every candidate. What changes is who walks the tree and who tests the
//! triangles: the driver, with its own intersection arithmetic.
//!
//! ## Acceleration structures
//!
//! One BLAS with up to two triangle geometries, one TLAS with one identity instance:
//!
//! | geometry | triangles | flag | what the shader sees |
//! | ---: | --- | --- | --- |
//! | 0 | without `TRIANGLE_MASKED` (OPAQUE and BLEND materials) | `OPAQUE` | committed hits only: no alpha-test code ever runs for them |
//! | 1 | with `TRIANGLE_MASKED` | none (non-opaque) | each candidate; `any_hit` confirms or skips it |
//!
//! An empty geometry is left out (a scene of only MASK triangles has one geometry, index 0).
//! The vertex buffer holds three `Float32x3` corners per triangle (`p0`, `p0 + e1`,
//! `p0 + e2` of [`GpuTriangle`](crate::trace::layout::GpuTriangle), in f32): geometry 0's
//! triangles first, then geometry 1's, 36 bytes per triangle. No index buffer.
//!
//! Group 2 of the pipeline:
//!
//! | binding | resource | size |
//! | ---: | --- | --- |
//! | 0 | `tlas`, `acceleration_structure` | the driver's |
//! | 1 | `rq_triangles`, `array<u32>`: `[start of geometry 0's map, start of geometry 1's map, k…]` | `4 · (2 + triangles)` B |
//!
//! Map entry `primitive_index` of a geometry is the triangle's position `k` in the
//! [`TraceScene`] arrays, so shading and any-hit read the same `shades` as trace.wgsl.
//! Groups 0 (the scene, [`SceneBuffers`]) and 1 (frame uniform, image, counters) are
//! trace.wgsl's, unchanged.
//!
//! ## Costs
//!
//! Building: one BLAS and one TLAS build on the GPU per scene and method (the arrays are
//! per method, the geometry is not; 1.8 ms for the built-in scene's 790 triangles on
//! Mesa 25 lavapipe, as `render --traversal rq` prints), plus 40 bytes per triangle uploaded (36 of corners, 4 of map) and the
//! driver's structures ([`AccelerationStructures::blas_bytes`] where known). Per frame: one
//! compute pass, as [`Renderer`].
//!
//! ## Where it runs
//!
//! Only on a device with `EXPERIMENTAL_RAY_QUERY` ([`GpuContext::ray_query`]): hardware
//! ray-tracing drivers, and lavapipe from Mesa 25 (Debian 12's Mesa 22.3 has no ray query;
//! `.ci/mesa25.sh` unpacks the bookworm-backports driver into a folder and runs the
//! ray-query tests on it). Elsewhere [`RqRenderer::new`] is an error that says so.

use std::fmt;
use std::str::FromStr;
use std::time::Instant;

use wgpu::util::DeviceExt;

use super::GpuError;
use super::device::{GpuContext, map_read};
use super::scene_buffers::{SceneBuffers, storage_buffer, storage_entry};
use super::shaders::{ANY_HIT_PARTS, TRACE, TRACE_RQ, TRACE_WORKGROUP, compose};
use super::trace::{BINDING_COUNTERS, BINDING_FRAME, BINDING_IMAGE, FrameResult, Renderer, View};
use crate::trace::layout::{Counters, GpuFrame, TRIANGLE_MASKED};
use crate::trace::{Method, TraceScene, check_size};

/// The bind group of the acceleration structures.
pub const GROUP_RQ: u32 = 2;
/// Binding of the TLAS in group 2.
pub const BINDING_TLAS: u32 = 0;
/// Binding of the primitive → triangle map in group 2.
pub const BINDING_RQ_TRIANGLES: u32 = 1;

/// Who walks the acceleration structure.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Traversal {
    /// Our binned-SAH BVH, walked in trace.wgsl ([`Renderer`]).
    #[default]
    Bvh,
    /// The driver's BLAS/TLAS, through ray queries ([`RqRenderer`]).
    Rq,
}

impl Traversal {
    /// The name on the command line and in JSON.
    pub const fn name(self) -> &'static str {
        match self {
            Traversal::Bvh => "bvh",
            Traversal::Rq => "rq",
        }
    }
}

impl fmt::Display for Traversal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is not a traversal.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown traversal '{0}': expected bvh (our BVH) or rq (the driver's, ray queries)")]
pub struct UnknownTraversal(pub String);

impl FromStr for Traversal {
    type Err = UnknownTraversal;
    fn from_str(s: &str) -> Result<Traversal, UnknownTraversal> {
        match s.trim().to_ascii_lowercase().as_str() {
            "bvh" => Ok(Traversal::Bvh),
            "rq" | "ray-query" | "rayquery" => Ok(Traversal::Rq),
            _ => Err(UnknownTraversal(s.to_owned())),
        }
    }
}

/// Whose `t` and barycentrics the any-hit code and the shading get (`RETEST_HITS` in
/// trace_rq.wgsl).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Barycentrics {
    /// The driver's, as a hardware any-hit shader would get them.
    #[default]
    Driver,
    /// trace.wgsl's `intersect` (Möller–Trumbore) re-run on the driver's candidate and
    /// committed triangle, where it finds the hit (the driver's where it does not): one more
    /// ray-triangle test per candidate, to measure what the driver's arithmetic alone changes.
    Retested,
}

/// The signature of trace.wgsl's BVH walk, which trace_rq.wgsl replaces.
const TRACE_FN: &str = "fn trace(ray: Ray, tmax: f32, shadow: bool) -> Hit {";

/// `source` without the function that starts with `header` (up to its matching closing
/// brace), or `None` when it has no such function.
fn cut_function(source: &str, header: &str) -> Option<String> {
    let start = source.find(header)?;
    let mut depth = 0usize;
    for (i, c) in source[start..].char_indices() {
        match c {
            '{' => depth += 1,
            '}' => {
                depth = depth.checked_sub(1)?;
                if depth == 0 {
                    let end = start + i + 1;
                    return Some(format!("{}{}", &source[..start], &source[end..]));
                }
            }
            _ => {}
        }
    }
    None
}

/// The ray-query pipeline's module: `enable wgpu_ray_query;`, then [`compose`] of
/// [`ANY_HIT_PARTS`], trace.wgsl without its `fn trace`, and trace_rq.wgsl.
///
/// Should trace.wgsl ever lose that exact `fn trace` signature, the module keeps both
/// definitions, which naga refuses (a redefinition): a pipeline error and a failing
/// `gpu_shaders` test, not a silently different shader.
pub fn trace_rq_module() -> String {
    let shading = cut_function(TRACE, TRACE_FN)
        .unwrap_or_else(|| format!("// trace.wgsl has no `{TRACE_FN}` to replace\n{TRACE}"));
    let mut parts: Vec<&str> = ANY_HIT_PARTS.to_vec();
    parts.extend([shading.as_str(), TRACE_RQ]);
    // An `enable` directive must come before every declaration, the constants included.
    format!("enable wgpu_ray_query;\n{}", compose(&parts))
}

/// The BLAS inputs of a scene: corners and the primitive → triangle map (see the module
/// docs), computed on the CPU.
#[derive(Clone, Debug, PartialEq)]
pub struct BlasInput {
    /// Three corners per triangle, geometry 0's triangles first.
    pub corners: Vec<[f32; 3]>,
    /// `[start of geometry 0's map, start of geometry 1's map, k…]`.
    pub map: Vec<u32>,
    /// Triangles in the opaque geometry.
    pub opaque: u32,
    /// Triangles in the non-opaque (MASK) geometry.
    pub masked: u32,
}

impl BlasInput {
    /// Splits `scene`'s triangles into the opaque and the MASK geometry.
    /// Cost: one pass, 40 bytes per triangle.
    pub fn new(scene: &TraceScene) -> BlasInput {
        let (masked, opaque): (Vec<u32>, Vec<u32>) = (0..scene.triangles.len() as u32)
            .partition(|&k| scene.triangles[k as usize].flags & TRIANGLE_MASKED != 0);
        let mut corners = Vec::with_capacity(3 * scene.triangles.len());
        for &k in opaque.iter().chain(&masked) {
            let t = &scene.triangles[k as usize];
            let add = |e: [f32; 3]| [t.p0[0] + e[0], t.p0[1] + e[1], t.p0[2] + e[2]];
            corners.extend([t.p0, add(t.e1), add(t.e2)]);
        }
        // An empty geometry is left out, so the second one present takes index 0.
        let first = 2u32;
        let second = if opaque.is_empty() {
            first
        } else {
            first + opaque.len() as u32
        };
        let mut map = vec![first, second];
        map.extend(&opaque);
        map.extend(&masked);
        BlasInput {
            corners,
            map,
            opaque: opaque.len() as u32,
            masked: masked.len() as u32,
        }
    }

    /// The geometries present: `(first triangle in corners, triangles, opaque?)`.
    pub fn geometries(&self) -> Vec<(u32, u32, bool)> {
        let mut g = Vec::with_capacity(2);
        if self.opaque > 0 {
            g.push((0, self.opaque, true));
        }
        if self.masked > 0 {
            g.push((self.opaque, self.masked, false));
        }
        g
    }
}

/// A scene's BLAS and TLAS on the device, with group 2's layout and bind group.
#[derive(Debug)]
pub struct AccelerationStructures {
    /// The bottom level.
    pub blas: wgpu::Blas,
    /// The top level, one instance.
    pub tlas: wgpu::Tlas,
    /// Layout of group 2.
    pub layout: wgpu::BindGroupLayout,
    /// Group 2.
    pub bind_group: wgpu::BindGroup,
    /// Triangles in the opaque / non-opaque geometry.
    pub opaque: u32,
    /// Triangles in the MASK geometry.
    pub masked: u32,
    /// Bytes of BLAS input and map uploaded (the driver's own structures not counted).
    pub input_bytes: u64,
    /// Wall time of the upload and the two builds, seconds.
    pub build_seconds: f64,
    _buffers: [wgpu::Buffer; 2],
}

impl AccelerationStructures {
    /// Uploads `scene`'s corners and builds the BLAS (PREFER_FAST_TRACE) and the TLAS.
    /// Blocks until the builds are done.
    pub fn new(ctx: &GpuContext, scene: &TraceScene) -> Result<AccelerationStructures, GpuError> {
        require_ray_query(ctx)?;
        let start = Instant::now();
        let input = BlasInput::new(scene);
        let map = storage_buffer(
            ctx,
            "ray-query triangle map",
            bytemuck::cast_slice(&input.map),
            wgpu::BufferUsages::empty(),
        )?;
        let geometries = input.geometries();
        let sizes: Vec<wgpu::BlasTriangleGeometrySizeDescriptor> = geometries
            .iter()
            .map(|&(_, n, opaque)| wgpu::BlasTriangleGeometrySizeDescriptor {
                vertex_format: wgpu::VertexFormat::Float32x3,
                vertex_count: 3 * n,
                index_format: None,
                index_count: None,
                flags: if opaque {
                    wgpu::AccelerationStructureGeometryFlags::OPAQUE
                } else {
                    wgpu::AccelerationStructureGeometryFlags::empty()
                },
            })
            .collect();
        let (vertices, blas, mut tlas, layout) = ctx.scoped("acceleration structures", || {
            let vertices = ctx
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("BLAS corners"),
                    contents: bytemuck::cast_slice(&input.corners),
                    usage: wgpu::BufferUsages::BLAS_INPUT,
                });
            let blas = ctx.device.create_blas(
                &wgpu::CreateBlasDescriptor {
                    label: Some("scene BLAS"),
                    flags: wgpu::AccelerationStructureFlags::PREFER_FAST_TRACE,
                    update_mode: wgpu::AccelerationStructureUpdateMode::Build,
                },
                wgpu::BlasGeometrySizeDescriptors::Triangles {
                    descriptors: sizes.clone(),
                },
            );
            let tlas = ctx.device.create_tlas(&wgpu::CreateTlasDescriptor {
                label: Some("scene TLAS"),
                max_instances: 1,
                flags: wgpu::AccelerationStructureFlags::PREFER_FAST_TRACE,
                update_mode: wgpu::AccelerationStructureUpdateMode::Build,
            });
            let layout = ctx
                .device
                .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some("ray-query layout"),
                    entries: &[
                        wgpu::BindGroupLayoutEntry {
                            binding: BINDING_TLAS,
                            visibility: wgpu::ShaderStages::COMPUTE,
                            ty: wgpu::BindingType::AccelerationStructure {
                                vertex_return: false,
                            },
                            count: None,
                        },
                        storage_entry(BINDING_RQ_TRIANGLES, true),
                    ],
                });
            (vertices, blas, tlas, layout)
        })?;
        let bind_group = ctx.scoped("acceleration structure build", || {
            const IDENTITY: [f32; 12] =
                [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0];
            tlas[0] = Some(wgpu::TlasInstance::new(&blas, IDENTITY, 0, 0xff));
            let triangle_geometries: Vec<wgpu::BlasTriangleGeometry<'_>> = geometries
                .iter()
                .zip(&sizes)
                .map(|(&(first, _, _), size)| wgpu::BlasTriangleGeometry {
                    size,
                    vertex_buffer: &vertices,
                    first_vertex: 3 * first,
                    vertex_stride: 12,
                    index_buffer: None,
                    first_index: None,
                    transform_buffer: None,
                    transform_buffer_offset: None,
                })
                .collect();
            let entry = wgpu::BlasBuildEntry {
                blas: &blas,
                geometry: wgpu::BlasGeometries::TriangleGeometries(triangle_geometries),
            };
            let mut encoder = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("acceleration structure build"),
                });
            encoder.build_acceleration_structures([&entry], [&tlas]);
            ctx.queue.submit([encoder.finish()]);
            ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("ray-query bind group"),
                layout: &layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: BINDING_TLAS,
                        resource: tlas.as_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: BINDING_RQ_TRIANGLES,
                        resource: map.as_entire_binding(),
                    },
                ],
            })
        })?;
        ctx.wait()?;
        Ok(AccelerationStructures {
            blas,
            tlas,
            layout,
            bind_group,
            opaque: input.opaque,
            masked: input.masked,
            input_bytes: (std::mem::size_of_val(input.corners.as_slice())
                + std::mem::size_of_val(input.map.as_slice())) as u64,
            build_seconds: start.elapsed().as_secs_f64(),
            _buffers: [vertices, map],
        })
    }
}

/// [`GpuError::Validation`] naming the missing feature, unless the device has ray queries.
pub fn require_ray_query(ctx: &GpuContext) -> Result<(), GpuError> {
    if ctx.ray_query() {
        return Ok(());
    }
    Err(GpuError::Validation {
        what: "ray-query traversal".to_owned(),
        message: format!(
            "the adapter {} does not offer EXPERIMENTAL_RAY_QUERY (VK_KHR_ray_query); \
             lavapipe has it from Mesa 25 on (see .ci/mesa25.sh), Debian 12's Mesa 22.3 does not",
            ctx.adapter_description()
        ),
    })
}

/// The compiled ray-query pipeline of one method.
#[derive(Debug)]
pub struct RqPipeline {
    /// The method compiled in.
    pub method: Method,
    /// Layout of group 1 (trace.wgsl's: frame, image, counters).
    pub frame_layout: wgpu::BindGroupLayout,
    /// The pipeline.
    pub pipeline: wgpu::ComputePipeline,
}

impl RqPipeline {
    /// Compiles [`trace_rq_module`] for `method` against the scene layout (group 0) and
    /// the acceleration structures' layout (group 2). Cost: one shader compile.
    pub fn new(
        ctx: &GpuContext,
        scene_layout: &wgpu::BindGroupLayout,
        rq_layout: &wgpu::BindGroupLayout,
        method: Method,
        barycentrics: Barycentrics,
    ) -> Result<RqPipeline, GpuError> {
        method.check().map_err(crate::trace::TraceError::from)?;
        require_ray_query(ctx)?;
        ctx.scoped("ray-query pipeline", || {
            let module = ctx
                .device
                .create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some("ray-query trace module"),
                    source: wgpu::ShaderSource::Wgsl(trace_rq_module().into()),
                });
            let frame_layout = frame_layout(ctx);
            let layout = ctx
                .device
                .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some("ray-query trace layout"),
                    bind_group_layouts: &[Some(scene_layout), Some(&frame_layout), Some(rq_layout)],
                    immediate_size: 0,
                });
            let label = format!("ray-query trace pipeline ({method})");
            let pipeline = ctx
                .device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(&label),
                    layout: Some(&layout),
                    module: &module,
                    entry_point: Some("main"),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &[
                            ("METHOD", method.code() as f64),
                            (
                                "RETEST_HITS",
                                match barycentrics {
                                    Barycentrics::Driver => 0.0,
                                    Barycentrics::Retested => 1.0,
                                },
                            ),
                        ],
                        zero_initialize_workgroup_memory: false,
                    },
                    cache: None,
                });
            RqPipeline {
                method,
                frame_layout,
                pipeline,
            }
        })
    }
}

/// Group 1's layout, as trace.wgsl declares it (see [`super::trace`]).
fn frame_layout(ctx: &GpuContext) -> wgpu::BindGroupLayout {
    ctx.device
        .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("ray-query frame layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: BINDING_FRAME,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                storage_entry(BINDING_IMAGE, false),
                storage_entry(BINDING_COUNTERS, false),
            ],
        })
}

/// Bytes of the small readback: counters (16) then two u64 timestamps (16).
const SMALL_READBACK: u64 = 32;

/// A scene on the GPU with its acceleration structures, one method's ray-query pipeline
/// and the buffers of a fixed-size frame: [`Renderer`]'s twin, with the same frame
/// uniform, image and counters.
#[derive(Debug)]
pub struct RqRenderer {
    view: View,
    ctx: GpuContext,
    /// The scene's buffers (group 0).
    pub scene: SceneBuffers,
    /// The BLAS, TLAS and group 2.
    pub structures: AccelerationStructures,
    /// The pipeline.
    pub pipeline: RqPipeline,
    width: u32,
    height: u32,
    frame_buffer: wgpu::Buffer,
    image: wgpu::Buffer,
    counters: wgpu::Buffer,
    frame_group: wgpu::BindGroup,
    image_staging: wgpu::Buffer,
    small_staging: wgpu::Buffer,
    timestamps: Option<(wgpu::QuerySet, wgpu::Buffer)>,
}

impl RqRenderer {
    /// Uploads `scene`, builds its acceleration structures, compiles its method's
    /// ray-query pipeline and makes `width × height` frame buffers. An error on a device
    /// without ray queries.
    pub fn new(
        ctx: &GpuContext,
        scene: &TraceScene,
        width: u32,
        height: u32,
    ) -> Result<RqRenderer, GpuError> {
        Self::with_barycentrics(ctx, scene, width, height, Barycentrics::Driver)
    }

    /// [`RqRenderer::new`] with a choice of whose hit arithmetic any-hit and shading get.
    pub fn with_barycentrics(
        ctx: &GpuContext,
        scene: &TraceScene,
        width: u32,
        height: u32,
        barycentrics: Barycentrics,
    ) -> Result<RqRenderer, GpuError> {
        check_size(width, height)?;
        require_ray_query(ctx)?;
        let scene_buffers = SceneBuffers::new(ctx, scene)?;
        let structures = AccelerationStructures::new(ctx, scene)?;
        let pipeline = RqPipeline::new(
            ctx,
            &scene_buffers.layout,
            &structures.layout,
            scene.method,
            barycentrics,
        )?;
        let image_bytes = 4 * width as u64 * height as u64;
        let limit = ctx.max_storage_binding();
        if image_bytes > limit {
            return Err(GpuError::TooLarge {
                what: "image".to_owned(),
                bytes: image_bytes,
                limit,
            });
        }
        let counters = storage_buffer(
            ctx,
            "counters",
            &[0u8; 16],
            wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
        )?;
        let (frame_buffer, image, frame_group, image_staging, small_staging, timestamps) = ctx
            .scoped("frame buffers", || {
                let image = ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("image"),
                    size: image_bytes,
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                    mapped_at_creation: false,
                });
                let frame_buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("frame uniform"),
                    size: std::mem::size_of::<GpuFrame>() as u64,
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                let frame_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("frame bind group"),
                    layout: &pipeline.frame_layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: BINDING_FRAME,
                            resource: frame_buffer.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: BINDING_IMAGE,
                            resource: image.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: BINDING_COUNTERS,
                            resource: counters.as_entire_binding(),
                        },
                    ],
                });
                let image_staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("image staging"),
                    size: image_bytes,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                });
                let small_staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("counters and timestamps staging"),
                    size: SMALL_READBACK,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                });
                let timestamps = ctx.timestamps.then(|| {
                    let query_set = ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
                        label: Some("ray-query pass timestamps"),
                        ty: wgpu::QueryType::Timestamp,
                        count: 2,
                    });
                    let resolve = ctx.device.create_buffer(&wgpu::BufferDescriptor {
                        label: Some("timestamp resolve"),
                        size: 16,
                        usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                        mapped_at_creation: false,
                    });
                    (query_set, resolve)
                });
                (
                    frame_buffer,
                    image,
                    frame_group,
                    image_staging,
                    small_staging,
                    timestamps,
                )
            })?;
        Ok(RqRenderer {
            view: View::Shaded,
            ctx: ctx.clone(),
            scene: scene_buffers,
            structures,
            pipeline,
            width,
            height,
            frame_buffer,
            image,
            counters,
            frame_group,
            image_staging,
            small_staging,
            timestamps,
        })
    }

    /// Picks what the next frames show, as [`Renderer::set_view`].
    pub fn set_view(&mut self, view: View) {
        self.view = view;
    }

    /// What the frames show.
    pub fn view(&self) -> View {
        self.view
    }

    /// Renders one frame (its size must be the renderer's) and reads back the counters,
    /// the pass's GPU time and, when `read_image`, the pixels. Blocks until done.
    pub fn render(&self, frame: &GpuFrame, read_image: bool) -> Result<FrameResult, GpuError> {
        let frame = &self.view.apply(frame);
        if (frame.width, frame.height) != (self.width, self.height) {
            return Err(GpuError::Validation {
                what: "render".to_owned(),
                message: format!(
                    "frame is {}×{}, the renderer's buffers {}×{}",
                    frame.width, frame.height, self.width, self.height
                ),
            });
        }
        let ctx = &self.ctx;
        let start = Instant::now();
        ctx.scoped("ray-query frame", || {
            ctx.queue
                .write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(frame));
            let mut encoder = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("ray-query encoder"),
                });
            encoder.clear_buffer(&self.counters, 0, None);
            {
                let timestamp_writes = self.timestamps.as_ref().map(|(query_set, _)| {
                    wgpu::ComputePassTimestampWrites {
                        query_set,
                        beginning_of_pass_write_index: Some(0),
                        end_of_pass_write_index: Some(1),
                    }
                });
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("ray-query pass"),
                    timestamp_writes,
                });
                pass.set_pipeline(&self.pipeline.pipeline);
                pass.set_bind_group(0, &self.scene.bind_group, &[]);
                pass.set_bind_group(1, &self.frame_group, &[]);
                pass.set_bind_group(GROUP_RQ, &self.structures.bind_group, &[]);
                pass.dispatch_workgroups(
                    self.width.div_ceil(TRACE_WORKGROUP),
                    self.height.div_ceil(TRACE_WORKGROUP),
                    1,
                );
            }
            encoder.copy_buffer_to_buffer(&self.counters, 0, &self.small_staging, 0, 16);
            if let Some((query_set, resolve)) = &self.timestamps {
                encoder.resolve_query_set(query_set, 0..2, resolve, 0);
                encoder.copy_buffer_to_buffer(resolve, 0, &self.small_staging, 16, 16);
            }
            if read_image {
                encoder.copy_buffer_to_buffer(
                    &self.image,
                    0,
                    &self.image_staging,
                    0,
                    self.image_staging.size(),
                );
            }
            ctx.queue.submit([encoder.finish()]);
        })?;
        let small = map_read(ctx, &self.small_staging, "counters")?;
        let pixels = if read_image {
            let bytes = map_read(ctx, &self.image_staging, "image")?;
            Some(bytemuck::pod_collect_to_vec::<u8, u32>(&bytes))
        } else {
            None
        };
        let wall_seconds = start.elapsed().as_secs_f64();
        let counters: Counters = bytemuck::pod_read_unaligned(&small[..16]);
        let gpu_seconds = self.timestamps.as_ref().map(|_| {
            let t0: u64 = bytemuck::pod_read_unaligned(&small[16..24]);
            let t1: u64 = bytemuck::pod_read_unaligned(&small[24..32]);
            t1.saturating_sub(t0) as f64 * ctx.queue.get_timestamp_period() as f64 * 1e-9
        });
        Ok(FrameResult {
            pixels,
            counters,
            gpu_seconds,
            wall_seconds,
        })
    }
}

/// Either traversal behind one interface, so `bench`, `render` and the app can swap them.
#[derive(Debug)]
pub enum AnyRenderer {
    /// Our BVH.
    Bvh(Renderer),
    /// The driver's, through ray queries.
    Rq(RqRenderer),
}

impl AnyRenderer {
    /// [`Renderer::new`] or [`RqRenderer::new`].
    pub fn new(
        ctx: &GpuContext,
        scene: &TraceScene,
        width: u32,
        height: u32,
        traversal: Traversal,
    ) -> Result<AnyRenderer, GpuError> {
        Ok(match traversal {
            Traversal::Bvh => AnyRenderer::Bvh(Renderer::new(ctx, scene, width, height)?),
            Traversal::Rq => AnyRenderer::Rq(RqRenderer::new(ctx, scene, width, height)?),
        })
    }

    /// Which one this is.
    pub fn traversal(&self) -> Traversal {
        match self {
            AnyRenderer::Bvh(_) => Traversal::Bvh,
            AnyRenderer::Rq(_) => Traversal::Rq,
        }
    }

    /// Picks what the next frames show: see [`Renderer::set_view`].
    pub fn set_view(&mut self, view: View) {
        match self {
            AnyRenderer::Bvh(r) => r.set_view(view),
            AnyRenderer::Rq(r) => r.set_view(view),
        }
    }

    /// Renders one frame: see [`Renderer::render`].
    pub fn render(&self, frame: &GpuFrame, read_image: bool) -> Result<FrameResult, GpuError> {
        match self {
            AnyRenderer::Bvh(r) => r.render(frame, read_image),
            AnyRenderer::Rq(r) => r.render(frame, read_image),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_module_replaces_the_bvh_walk_and_keeps_the_shading() {
        let m = trace_rq_module();
        assert!(m.starts_with("enable wgpu_ray_query;"));
        assert_eq!(m.matches("fn trace(").count(), 1, "one trace function");
        assert!(m.contains("rayQueryInitialize"));
        assert!(!m.contains("stack_t[sp]"), "the BVH walk is cut out");
        for f in ["fn pixel(", "fn albedo(", "fn main(", "fn any_hit("] {
            assert!(m.contains(f), "{f} is kept");
        }
    }

    #[test]
    fn cut_function_matches_braces() {
        let s = "a\nfn f() -> u32 {\n  if (x) { y(); }\n  return 1u;\n}\nb\n";
        assert_eq!(
            cut_function(s, "fn f() -> u32 {").as_deref(),
            Some("a\n\nb\n")
        );
        assert_eq!(cut_function(s, "fn g() {"), None);
        assert_eq!(cut_function("fn f() -> u32 { {", "fn f() -> u32 {"), None);
    }

    #[test]
    fn traversal_names_round_trip() {
        for t in [Traversal::Bvh, Traversal::Rq] {
            assert_eq!(t.name().parse::<Traversal>(), Ok(t));
        }
        assert_eq!("ray-query".parse::<Traversal>(), Ok(Traversal::Rq));
        assert!(
            "bhv"
                .parse::<Traversal>()
                .unwrap_err()
                .to_string()
                .contains("bvh")
        );
    }
}
