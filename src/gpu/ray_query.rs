//! The driver's BVH: the same frame traced through wgpu's ray queries
//! (`EXPERIMENTAL_RAY_QUERY`, Vulkan's `VK_KHR_ray_query`) instead of our binned-SAH BVH.
//!
//! The shader (`shaders/trace_rq.wgsl`) is the traversal file composed with shade.wgsl in
//! place of bvh.wgsl ([`trace_rq_module`]), so the frame, the shading, the counters and the
//! entry point are the same code as [`Renderer`]'s, and anyhit.wgsl's `any_hit` decides
//! every candidate. What changes is who walks the tree and who tests the
//! triangles: the driver, with its own intersection arithmetic.
//!
//! ## Acceleration structures
//!
//! One BLAS with up to two triangle geometries, one TLAS with one identity instance:
//!
//! | geometry | triangles | flag | what the shader sees |
//! | ---: | --- | --- | --- |
//! | 0 | without `TRIANGLE_MASKED` (OPAQUE and BLEND materials) | `OPAQUE` | committed hits only: no alpha-test code ever runs for them |
//! | 1 | with `TRIANGLE_MASKED`, or a layered flag the effects simulate (`TraceEffects::layered_flags`) | none (non-opaque) | each candidate; `candidate` confirms or skips it |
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
//! [`TraceScene`] arrays, so shading and any-hit read the same `shades` as with bvh.wgsl.
//! Groups 0 (the scene, [`SceneBuffers`]) and 1 (frame uniform, image, counters) are
//! shade.wgsl's, unchanged.
//!
//! ## Costs
//!
//! Building: one BLAS and one TLAS build on the GPU per scene and method (the arrays are
//! per method, the geometry is not; 1.8 ms for the built-in scene's 790 triangles on
//! Mesa 25 lavapipe, as `render --traversal rq` prints), plus 40 bytes per triangle
//! uploaded (36 of corners, 4 of map: [`AccelerationStructures::input_bytes`]) and the
//! driver's own structures, not counted. Per frame: one compute pass and the readback of
//! [`FrameTargets`], the same as [`Renderer`]'s.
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
use super::device::GpuContext;
use super::frame::{FrameResult, FrameTargets, frame_layout};
use super::scene_buffers::{SceneBuffers, storage_buffer, storage_entry};
use super::shaders::{TRACE_RQ, compose, trace_parts};
use super::trace::{Renderer, View};
use crate::trace::layout::{GpuFrame, TRIANGLE_MASKED};
use crate::trace::{Method, TraceEffects, TraceScene, check_size};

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
    /// Our binned-SAH BVH, walked in bvh.wgsl ([`Renderer`]).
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
    /// shade.wgsl's `intersect` (Möller–Trumbore) re-run on the driver's candidate and
    /// committed triangle, where it finds the hit (the driver's where it does not): one more
    /// ray-triangle test per candidate, to measure what the driver's arithmetic alone changes.
    Retested,
}

/// The ray-query pipeline's module: `enable wgpu_ray_query;`, then [`compose`] of
/// [`trace_parts`] with trace_rq.wgsl as the traversal: the any-hit parts, trace_rq.wgsl's
/// `fn trace`, and shade.wgsl, the same shading file as the BVH module's.
pub fn trace_rq_module() -> String {
    // An `enable` directive must come before every declaration, the constants included.
    format!(
        "enable wgpu_ray_query;\n{}",
        compose(&trace_parts(TRACE_RQ))
    )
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
        // MASK triangles, and the layered ones where the effects simulate their layers.
        let any_hit_flags = TRIANGLE_MASKED | scene.effects.layered_flags();
        let scene = &*scene.geometry;
        let (masked, opaque): (Vec<u32>, Vec<u32>) = (0..scene.triangles.len() as u32)
            .partition(|&k| scene.triangles[k as usize].flags & any_hit_flags != 0);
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
    /// Layout of group 1 (shade.wgsl's: frame, image, counters).
    pub frame_layout: wgpu::BindGroupLayout,
    /// The pipeline.
    pub pipeline: wgpu::ComputePipeline,
}

impl RqPipeline {
    /// Compiles [`trace_rq_module`] for `method` against the scene layout (group 0) and
    /// the acceleration structures' layout (group 2), reading the blob split over its
    /// `blob_parts` bindings ([`GpuContext::blob_parts`]). Cost: one shader compile.
    pub fn new(
        ctx: &GpuContext,
        scene_layout: &wgpu::BindGroupLayout,
        rq_layout: &wgpu::BindGroupLayout,
        method: Method,
        effects: TraceEffects,
        barycentrics: Barycentrics,
        blob_parts: u32,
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
            let frame_layout = frame_layout(ctx, "ray-query frame layout");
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
                            ("EFFECTS", effects.bits() as f64),
                            ("BLOB_PART_SHIFT", ctx.blob_part_shift as f64),
                            ("BLOB_PARTS", blob_parts as f64),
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

/// A scene on the GPU with its acceleration structures, one method's ray-query pipeline
/// and the buffers of a fixed-size frame: [`Renderer`]'s twin, with the same
/// [`FrameTargets`] (frame uniform, image, counters, timestamps, readback).
#[derive(Debug)]
pub struct RqRenderer {
    view: View,
    /// The scene's buffers (group 0).
    pub scene: SceneBuffers,
    /// The BLAS, TLAS and group 2.
    pub structures: AccelerationStructures,
    /// The pipeline.
    pub pipeline: RqPipeline,
    targets: FrameTargets,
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
            scene.effects,
            barycentrics,
            ctx.blob_parts(scene.blob.len()),
        )?;
        let targets = FrameTargets::new(ctx, &pipeline.frame_layout, width, height, "ray-query")?;
        Ok(RqRenderer {
            view: View::Shaded,
            scene: scene_buffers,
            structures,
            pipeline,
            targets,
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
        self.targets.run(
            &self.view.apply(frame),
            read_image,
            &self.pipeline.pipeline,
            &[
                (0, &self.scene.bind_group),
                (GROUP_RQ, &self.structures.bind_group),
            ],
        )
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
    fn the_module_has_the_ray_query_walk_and_the_shading() {
        let m = trace_rq_module();
        assert!(m.starts_with("enable wgpu_ray_query;"));
        let defines_trace = |l: &str| l.starts_with("fn trace(");
        assert_eq!(
            m.lines().filter(|l| defines_trace(l)).count(),
            1,
            "one trace function"
        );
        assert!(
            TRACE_RQ.lines().any(defines_trace),
            "trace_rq.wgsl defines it"
        );
        assert!(m.contains("rayQueryInitialize"));
        assert!(!m.contains("stack_t[sp]"), "the BVH walk is not in it");
        assert!(m.contains(super::super::shaders::SHADE), "shade.wgsl whole");
        for f in ["fn pixel(", "fn albedo(", "fn main(", "fn any_hit("] {
            assert!(m.contains(f), "{f} is kept");
        }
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
