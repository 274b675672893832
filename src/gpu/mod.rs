//! The wgpu side: device, buffers, pipelines and timestamp queries. Knows no egui.
//!
//! | file | holds |
//! | --- | --- |
//! | [`device`] | [`GpuContext`]: adapter, device, queue, timestamp support; buffer readback |
//! | [`shaders`] | the WGSL files (`shaders/*.wgsl`, `include_str!`) and how modules are composed |
//! | [`frame`] | [`frame::FrameTargets`]: group 1 (frame uniform, image, counters), timestamps, readback; both renderers' |
//! | [`scene_buffers`] | bind group 0: a `trace::TraceScene` in storage buffers |
//! | [`trace`] | the trace pipeline (one per method) and the frame [`Renderer`] with GPU timings |
//! | [`ray_query`] | the driver's BVH: BLAS/TLAS and the ray-query pipeline and renderer |
//! | [`index_probe`] | a pipeline running the WGSL `uv2index_exact` over points (parity tests) |
//! | [`alpha_probe`] | a pipeline running the WGSL alpha test over samples (parity tests) |
//! | [`probe`] | the probes' shared one-shot pipeline and dispatch |
//! | [`tree_probe`] | a pipeline running the WGSL succinct-tree look-ups over points (parity tests) |
//!
//! Every GPU object is labelled; every fallible wgpu call runs inside an error scope
//! ([`GpuContext::scoped`]), so a device error is a [`GpuError`], never a panic.

pub mod alpha_probe;
pub mod app_bridge;
pub mod device;
pub mod frame;
pub mod index_probe;
pub mod probe;
pub mod ray_query;
pub mod scene_buffers;
pub mod shaders;
pub mod trace;
pub mod tree_probe;

pub use device::GpuContext;
pub use frame::FrameResult;
pub use trace::{Renderer, View};

/// Why a GPU operation failed.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No backend offered an adapter.
    #[error(
        "no GPU adapter found ({0}); on a machine without a GPU install the software Vulkan driver (apt-get install mesa-vulkan-drivers libvulkan1) or try WGPU_BACKEND=gl"
    )]
    NoAdapter(String),
    /// The adapter refused the device.
    #[error("the adapter refused to open a device: {0}")]
    Device(#[from] wgpu::RequestDeviceError),
    /// A validation or out-of-memory error in a GPU operation.
    #[error("GPU error in {what}: {message}")]
    Validation {
        /// Which operation.
        what: String,
        /// wgpu's message.
        message: String,
    },
    /// Mapping a buffer for reading failed.
    #[error("reading back {what} failed: {message}")]
    Readback {
        /// Which buffer.
        what: String,
        /// Why.
        message: String,
    },
    /// A buffer past the device's storage binding limit.
    #[error(
        "the {what} buffer takes {bytes} bytes, past the device's storage binding limit of \
         {limit} bytes"
    )]
    TooLarge {
        /// Which buffer.
        what: String,
        /// Its size.
        bytes: u64,
        /// The limit.
        limit: u64,
    },
    /// A blob past all the storage bindings it may be split over.
    #[error(
        "the blob takes {bytes} bytes, past its {parts} storage bindings of {part_bytes} bytes \
         each (the device's storage binding limit, rounded down to a power of two)"
    )]
    BlobTooLarge {
        /// Its size.
        bytes: u64,
        /// The bindings it may take.
        parts: usize,
        /// The bytes each holds.
        part_bytes: u64,
    },
    /// Preparing the scene failed.
    #[error(transparent)]
    Trace(#[from] crate::trace::TraceError),
    /// Waiting for the device failed.
    #[error("waiting for the GPU failed: {0}")]
    Poll(String),
}
