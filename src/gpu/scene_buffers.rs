//! Bind group 0: the [`TraceScene`] arrays in read-only storage buffers.
//!
//! | binding | buffer | element |
//! | ---: | --- | --- |
//! | 0 | `nodes` | `GpuNode`, 32 B |
//! | 1 | `triangles` | `GpuTriangle`, 48 B |
//! | 2 | `shades` | `GpuShade`, 48 B |
//! | 3 | `materials` | `GpuMaterial`, 48 B |
//! | 4–11 | `blob0` … `blob7`: the blob, `2^s` words per binding | `u32` |
//!
//! Declared in `shaders/scene.wgsl`; the trace pipelines and the scene probes share it. The
//! blob (textures, maps and trees of every method) is the one array that grows with the
//! scene past a storage binding (lavapipe's is 128 MiB): it is cut into [`BLOB_PARTS`]
//! bindings of `2^s` words, `s` = [`GpuContext::blob_part_shift`] (the largest power of two
//! the device's binding holds), and the shaders read word `i` from binding `i >> s`: up to 1 GiB
//! on lavapipe. A blob that fits one binding leaves the other seven bound to 16 zero bytes.

use wgpu::util::DeviceExt;

use super::device::BLOB_PARTS;
use super::{GpuContext, GpuError};
use crate::trace::TraceScene;

/// Binding of the nodes in group 0.
pub const BINDING_NODES: u32 = 0;
/// Binding of the triangles.
pub const BINDING_TRIANGLES: u32 = 1;
/// Binding of the shading data.
pub const BINDING_SHADES: u32 = 2;
/// Binding of the materials.
pub const BINDING_MATERIALS: u32 = 3;
/// Bindings of the blob's parts, in order.
pub const BINDING_BLOB: [u32; BLOB_PARTS] = [4, 5, 6, 7, 8, 9, 10, 11];

/// The uploaded scene: its buffers, layout and bind group.
#[derive(Debug)]
pub struct SceneBuffers {
    /// Layout of group 0.
    pub layout: wgpu::BindGroupLayout,
    /// Group 0 over the buffers.
    pub bind_group: wgpu::BindGroup,
    /// Bytes uploaded in all.
    pub bytes: u64,
    /// The blob bindings that hold some of it (1 to [`BLOB_PARTS`]; 0 for an empty blob).
    pub blob_bindings: usize,
    buffers: Vec<wgpu::Buffer>,
}

/// `blob` cut into [`BLOB_PARTS`] runs of at most `2^ctx.blob_part_shift` words (the empty
/// ones past its end). An error when it needs more.
fn blob_parts<'b>(ctx: &GpuContext, blob: &'b [u32]) -> Result<[&'b [u32]; BLOB_PARTS], GpuError> {
    let words = ctx.blob_part_words() as usize;
    if blob.len() > BLOB_PARTS * words {
        return Err(GpuError::BlobTooLarge {
            bytes: 4 * blob.len() as u64,
            parts: BLOB_PARTS,
            part_bytes: 4 * words as u64,
        });
    }
    let mut parts: [&[u32]; BLOB_PARTS] = [&[]; BLOB_PARTS];
    for (part, chunk) in parts.iter_mut().zip(blob.chunks(words)) {
        *part = chunk;
    }
    Ok(parts)
}

/// The layout entry of a uniform buffer visible to compute.
pub fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// The layout entry of a storage buffer visible to compute, read-only or read-write.
pub fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// A storage buffer holding `bytes` (at least 16 bytes: empty arrays get zeros), checked
/// against the device's binding limit.
pub fn storage_buffer(
    ctx: &GpuContext,
    label: &str,
    bytes: &[u8],
    usage: wgpu::BufferUsages,
) -> Result<wgpu::Buffer, GpuError> {
    let limit = ctx.max_storage_binding();
    if bytes.len() as u64 > limit {
        return Err(GpuError::TooLarge {
            what: label.to_owned(),
            bytes: bytes.len() as u64,
            limit,
        });
    }
    let zeros = [0u8; 16];
    let contents = if bytes.is_empty() { &zeros[..] } else { bytes };
    ctx.scoped(label, || {
        ctx.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage: wgpu::BufferUsages::STORAGE | usage,
            })
    })
}

/// Group 0's bindings, in the order of [`SceneBuffers::buffers`].
const SCENE_BINDINGS: [u32; 4 + BLOB_PARTS] = [
    BINDING_NODES,
    BINDING_TRIANGLES,
    BINDING_SHADES,
    BINDING_MATERIALS,
    BINDING_BLOB[0],
    BINDING_BLOB[1],
    BINDING_BLOB[2],
    BINDING_BLOB[3],
    BINDING_BLOB[4],
    BINDING_BLOB[5],
    BINDING_BLOB[6],
    BINDING_BLOB[7],
];

/// Group 0's layout: twelve read-only storage buffers (four arrays and the blob's eight
/// parts). One layout serves every scene and method, so a pipeline compiled once runs any
/// [`SceneBuffers`] made with it (on a context with the same blob part shift).
pub fn scene_layout(ctx: &GpuContext) -> Result<wgpu::BindGroupLayout, GpuError> {
    ctx.scoped("scene layout", || {
        let entries: Vec<_> = SCENE_BINDINGS
            .iter()
            .map(|&b| storage_entry(b, true))
            .collect();
        ctx.device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("scene layout"),
                entries: &entries,
            })
    })
}

impl SceneBuffers {
    /// Uploads `scene`. Cost: one copy of every array (the geometry plus the method's texels).
    pub fn new(ctx: &GpuContext, scene: &TraceScene) -> Result<SceneBuffers, GpuError> {
        let layout = scene_layout(ctx)?;
        SceneBuffers::with_layout(ctx, scene, &layout)
    }

    /// Uploads `scene` into a bind group of `layout` ([`scene_layout`]), so that pipelines
    /// compiled against that layout run it. Cost: as [`SceneBuffers::new`].
    pub fn with_layout(
        ctx: &GpuContext,
        scene: &TraceScene,
        layout: &wgpu::BindGroupLayout,
    ) -> Result<SceneBuffers, GpuError> {
        let parts = blob_parts(ctx, &scene.blob)?;
        let mut arrays: Vec<(String, &[u8])> = vec![
            ("nodes".into(), bytemuck::cast_slice(&scene.geometry.nodes)),
            (
                "triangles".into(),
                bytemuck::cast_slice(&scene.geometry.triangles),
            ),
            ("shades".into(), bytemuck::cast_slice(&scene.shades)),
            ("materials".into(), bytemuck::cast_slice(&scene.materials)),
        ];
        for (k, part) in parts.iter().enumerate() {
            arrays.push((format!("blob (part {k})"), bytemuck::cast_slice(part)));
        }
        let blob_bindings = ctx.blob_bindings(scene.blob.len());
        let mut buffers = Vec::with_capacity(arrays.len());
        let mut bytes = 0;
        for (label, data) in arrays {
            buffers.push(storage_buffer(
                ctx,
                &label,
                data,
                wgpu::BufferUsages::empty(),
            )?);
            bytes += data.len() as u64;
        }
        let bind_group = ctx.scoped("scene bind group", || {
            let entries: Vec<_> = SCENE_BINDINGS
                .iter()
                .zip(&buffers)
                .map(|(&binding, buffer)| wgpu::BindGroupEntry {
                    binding,
                    resource: buffer.as_entire_binding(),
                })
                .collect();
            ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("scene bind group"),
                layout,
                entries: &entries,
            })
        })?;
        let layout = layout.clone();
        Ok(SceneBuffers {
            layout,
            bind_group,
            bytes,
            blob_bindings,
            buffers,
        })
    }

    /// The buffers, in binding order.
    pub fn buffers(&self) -> &[wgpu::Buffer] {
        &self.buffers
    }
}
