//! Sharing a device with a host that opened it (the eframe app's wgpu renderer), so the app's
//! live render traces on the same device that draws the window. Knows no egui: the host hands
//! over plain `wgpu` handles.
//!
//! - [`device_descriptor`] is what the host should ask its adapter for: the host's own
//!   limits, plus `TIMESTAMP_QUERY` when the adapter has it (so [`super::Renderer`] can time
//!   its pass), `EXPERIMENTAL_RAY_QUERY` when it has that (so the app's live render can use
//!   the driver's traversal, [`super::ray_query`]) and the adapter's storage-buffer limits (the
//!   count per stage, and the binding size, so large scenes fit one binding, as
//!   with [`GpuContext::new`]).
//! - [`GpuContext::from_shared`] wraps the host's adapter, device and queue. Nothing is
//!   created; cloning the handles costs a reference count.

use super::GpuContext;

/// The device descriptor a host opens its device with so that the tracer runs on it at full
/// capability: `base` (the host's own descriptor: its limits, label, memory hints) with
/// `TIMESTAMP_QUERY` and `EXPERIMENTAL_RAY_QUERY` added when `adapter` has them (the latter
/// with wgpu's experimental features turned on and the acceleration-structure limits raised to
/// the adapter's, as [`GpuContext::new`] does), and `max_storage_buffer_binding_size` /
/// `max_buffer_size` and `max_storage_buffers_per_shader_stage` raised to the adapter's.
pub fn device_descriptor(
    adapter: &wgpu::Adapter,
    base: wgpu::DeviceDescriptor<'static>,
) -> wgpu::DeviceDescriptor<'static> {
    let have = adapter.features();
    let mut required_features = base.required_features;
    if have.contains(wgpu::Features::TIMESTAMP_QUERY) {
        required_features |= wgpu::Features::TIMESTAMP_QUERY;
    }
    let mut experimental_features = base.experimental_features;
    if have.contains(wgpu::Features::EXPERIMENTAL_RAY_QUERY) {
        required_features |= wgpu::Features::EXPERIMENTAL_RAY_QUERY;
        // SAFETY: as in `GpuContext::new`: wgpu's experimental features may have bugs, not
        // undefined behaviour of their own; only the ray-query traversal uses them.
        experimental_features = unsafe { wgpu::ExperimentalFeatures::enabled() };
    }
    let adapter_limits = adapter.limits();
    let mut base_limits = base.required_limits;
    if required_features.contains(wgpu::Features::EXPERIMENTAL_RAY_QUERY) {
        // The acceleration-structure limits default to 0, which refuses every BLAS: raise
        // them to the adapter's (what `GpuContext::new` asks for).
        base_limits.max_blas_primitive_count = adapter_limits.max_blas_primitive_count;
        base_limits.max_blas_geometry_count = adapter_limits.max_blas_geometry_count;
        base_limits.max_tlas_instance_count = adapter_limits.max_tlas_instance_count;
        base_limits.max_acceleration_structures_per_shader_stage =
            adapter_limits.max_acceleration_structures_per_shader_stage;
    }
    let required_limits = wgpu::Limits {
        // The ray-query pipeline binds 16 storage buffers (scene 12: four arrays and the
        // blob's eight parts; frame 3 — the frame parameters are read-only storage,
        // docs/bimodal-frames.md — and the primitive map), past the default limit of 8.
        max_storage_buffers_per_shader_stage: adapter_limits
            .max_storage_buffers_per_shader_stage
            .max(base_limits.max_storage_buffers_per_shader_stage),
        max_storage_buffer_binding_size: adapter_limits
            .max_storage_buffer_binding_size
            .max(base_limits.max_storage_buffer_binding_size),
        max_buffer_size: adapter_limits
            .max_buffer_size
            .max(base_limits.max_buffer_size),
        ..base_limits
    };
    wgpu::DeviceDescriptor {
        required_features,
        required_limits,
        experimental_features,
        ..base
    }
}

impl GpuContext {
    /// A context over a device someone else opened (eframe's). `timestamps` is on when the
    /// device was opened with `TIMESTAMP_QUERY` (see [`device_descriptor`]); without it the
    /// renderer reports wall time only.
    ///
    /// Uncaptured errors keep the host's handler: every operation of the tracer runs inside
    /// an error scope ([`GpuContext::scoped`]), and wgpu's scopes are per thread, so the
    /// tracer's errors are caught by its own scopes even while the host draws.
    pub fn from_shared(
        adapter: &wgpu::Adapter,
        device: wgpu::Device,
        queue: wgpu::Queue,
    ) -> GpuContext {
        let timestamps = device.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let blob_part_shift =
            super::device::blob_part_shift_for(device.limits().max_storage_buffer_binding_size);
        GpuContext {
            device,
            queue,
            info: adapter.get_info(),
            timestamps,
            blob_part_shift,
        }
    }
}
