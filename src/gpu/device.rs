//! The device: one adapter, one device and queue, and what the adapter can do.
//!
//! [`GpuContext::new`] picks an adapter the way wgpu's environment knobs say
//! (`WGPU_BACKEND=vulkan|gl`, `WGPU_ADAPTER_NAME`, `WGPU_POWER_PREF`), asks for the adapter's
//! own limits (so large scenes fit in one storage binding where the hardware allows) and
//! turns on `TIMESTAMP_QUERY` and `EXPERIMENTAL_RAY_QUERY` when the adapter has them. On a
//! machine without a GPU the Mesa software adapters work: lavapipe (Vulkan) or llvmpipe (GL).

use std::sync::Arc;

use super::GpuError;

/// A device with its queue and the facts about its adapter that the renderer reports.
///
/// Holds GPU handles only; cloning shares them.
#[derive(Clone, Debug)]
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter's name, driver and backend.
    pub info: wgpu::AdapterInfo,
    /// Whether compute passes can write timestamps (`TIMESTAMP_QUERY`).
    pub timestamps: bool,
    /// Each of the blob's [`BLOB_PARTS`] storage bindings holds `2^blob_part_shift` words
    /// ([`blob_part_shift_for`] of the device's binding limit; smaller through
    /// [`GpuContext::with_blob_part_shift`]). Scene buffers and every pipeline that reads a
    /// scene take it from the context, so both must come from contexts that agree.
    pub blob_part_shift: u32,
}

/// The storage bindings the blob is split over (`shaders/scene.wgsl`'s `blob0` … `blob7`).
pub const BLOB_PARTS: usize = 8;

/// The largest part shift (words per part `2^29`, 2 GiB): the whole blob, up to `2^32` words,
/// is indexed by `u32`.
pub const MAX_BLOB_PART_SHIFT: u32 = 29;

/// The blob part shift for a device whose storage bindings hold at most `max_binding` bytes:
/// the largest power of two of words that fits, at most [`MAX_BLOB_PART_SHIFT`]. (At least
/// 2, 16 bytes: every device allows more.)
pub fn blob_part_shift_for(max_binding: u64) -> u32 {
    let words = (max_binding / 4).max(4);
    (63 - words.leading_zeros()).min(MAX_BLOB_PART_SHIFT)
}

impl GpuContext {
    /// Opens the default adapter and a device on it. Blocks (pollster) for the few
    /// milliseconds the request takes (about 30 ms on lavapipe).
    ///
    /// Errors: [`GpuError::NoAdapter`] when no backend offers an adapter,
    /// [`GpuError::Device`] when the adapter refuses the device.
    pub fn new() -> Result<GpuContext, GpuError> {
        pollster::block_on(Self::new_async())
    }

    async fn new_async() -> Result<GpuContext, GpuError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::from_env().unwrap_or_default(),
                force_fallback_adapter: false,
                compatible_surface: None,
                apply_limit_buckets: false,
            })
            .await
            .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let mut required_features = if timestamps {
            wgpu::Features::TIMESTAMP_QUERY
        } else {
            wgpu::Features::empty()
        };
        // Ray queries (`gpu::ray_query`) only where the adapter offers them (lavapipe from
        // Mesa 25, hardware drivers); the feature is experimental in wgpu 30, so the device
        // opts in to experimental features only then.
        let ray_query = adapter
            .features()
            .contains(wgpu::Features::EXPERIMENTAL_RAY_QUERY);
        if ray_query {
            required_features |= wgpu::Features::EXPERIMENTAL_RAY_QUERY;
        }
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("ommscope device"),
                required_features,
                required_limits: adapter.limits(),
                experimental_features: if ray_query {
                    // SAFETY: wgpu's experimental features may have bugs, not undefined
                    // behaviour of their own; only the ray-query traversal uses them.
                    unsafe { wgpu::ExperimentalFeatures::enabled() }
                } else {
                    wgpu::ExperimentalFeatures::disabled()
                },
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await?;
        // Errors outside an error scope are reported, not turned into a panic (wgpu's
        // default handler panics); every operation that can fail runs inside a scope.
        device.on_uncaptured_error(Arc::new(|e: wgpu::Error| {
            eprintln!("wgpu error outside an error scope: {e}");
        }));
        let blob_part_shift = blob_part_shift_for(device.limits().max_storage_buffer_binding_size);
        Ok(GpuContext {
            device,
            queue,
            info,
            timestamps,
            blob_part_shift,
        })
    }

    /// Whether the device has `EXPERIMENTAL_RAY_QUERY`, so [`super::ray_query`] can trace
    /// through the driver's acceleration structures. [`GpuContext::new`] turns it on where
    /// the adapter offers it.
    pub fn ray_query(&self) -> bool {
        self.device
            .features()
            .contains(wgpu::Features::EXPERIMENTAL_RAY_QUERY)
    }

    /// `"NAME (BACKEND, DRIVER DRIVER_INFO)"`, for reports.
    pub fn adapter_description(&self) -> String {
        let i = &self.info;
        format!(
            "{} ({:?}, {:?}, {} {})",
            i.name, i.backend, i.device_type, i.driver, i.driver_info
        )
    }

    /// The largest storage buffer binding the device allows, bytes.
    pub fn max_storage_binding(&self) -> u64 {
        self.device.limits().max_storage_buffer_binding_size
    }

    /// This context with the blob split at `2^shift` words per binding (at most the device's
    /// own shift, which it keeps where `shift` is larger): what the tests use to split a small
    /// scene's blob over all [`BLOB_PARTS`] bindings. The same device and queue.
    pub fn with_blob_part_shift(&self, shift: u32) -> GpuContext {
        GpuContext {
            blob_part_shift: shift.clamp(2, self.blob_part_shift),
            ..self.clone()
        }
    }

    /// The blob bindings a pipeline for a blob of `words` words reads (`BLOB_PARTS` in
    /// `shaders/scene.wgsl`): [`blob_bindings`](Self::blob_bindings), at least 1; more than one
    /// means it reads the blob split.
    pub fn blob_parts(&self, words: usize) -> u32 {
        self.blob_bindings(words).clamp(1, BLOB_PARTS) as u32
    }

    /// The blob bindings a blob of `words` words fills: `ceil(words / 2^blob_part_shift)`
    /// (past [`BLOB_PARTS`], it cannot be bound).
    pub fn blob_bindings(&self, words: usize) -> usize {
        words.div_ceil(self.blob_part_words() as usize)
    }

    /// The words one blob binding holds: `2^blob_part_shift`.
    pub fn blob_part_words(&self) -> u64 {
        1 << self.blob_part_shift
    }

    /// Waits until the queue is idle.
    pub fn wait(&self) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| GpuError::Poll(e.to_string()))
    }

    /// Runs `f` inside a validation and an out-of-memory error scope; the first error caught
    /// becomes [`GpuError::Validation`] naming `what`.
    pub fn scoped<T>(&self, what: &str, f: impl FnOnce() -> T) -> Result<T, GpuError> {
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let value = f();
        let v = pollster::block_on(validation.pop());
        let o = pollster::block_on(oom.pop());
        match v.or(o) {
            Some(e) => Err(GpuError::Validation {
                what: what.to_owned(),
                message: e.to_string(),
            }),
            None => Ok(value),
        }
    }
}

/// Reads back `size` bytes of `buffer` (which must have `COPY_SRC`) through a staging buffer.
/// Blocks until the GPU is done. Cost: one copy and one map, ~0.1 ms + size / bandwidth.
pub fn read_buffer(
    ctx: &GpuContext,
    buffer: &wgpu::Buffer,
    size: u64,
    what: &str,
) -> Result<Vec<u8>, GpuError> {
    let staging = ctx.scoped(what, || {
        let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback staging"),
            size,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("readback encoder"),
            });
        encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, size);
        ctx.queue.submit([encoder.finish()]);
        staging
    })?;
    map_read(ctx, &staging, what)
}

/// Maps a `MAP_READ` buffer, copies it out and unmaps it. Blocks until the GPU is idle.
pub fn map_read(ctx: &GpuContext, buffer: &wgpu::Buffer, what: &str) -> Result<Vec<u8>, GpuError> {
    let (sender, receiver) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = sender.send(r);
    });
    ctx.wait()?;
    let fail = |message: String| GpuError::Readback {
        what: what.to_owned(),
        message,
    };
    receiver
        .recv()
        .map_err(|e| fail(e.to_string()))?
        .map_err(|e| fail(e.to_string()))?;
    let bytes = buffer
        .get_mapped_range(..)
        .map_err(|e| fail(e.to_string()))?
        .to_vec();
    buffer.unmap();
    Ok(bytes)
}
