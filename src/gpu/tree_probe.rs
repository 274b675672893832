//! A compute pipeline that runs the WGSL succinct-tree look-ups (`shaders/tree.wgsl`:
//! `talk_state`, `level_order_state`, `child_rank_state`) over `(map, u, v)` queries of an uploaded
//! [`TraceScene`] built for a tree method, for the parity tests against
//! `micromap::succinct` and `trace::cpu`.
//!
//! Setup: module → layouts (group 0 the scene's; group 1 queries, states, the map table's
//! offset as a uniform) → pipeline → per-call buffers and bind group
//! ([`super::probe::ProbePipeline`]). Cost per call: 16 bytes up and 4 bytes back per query,
//! one dispatch of `ceil(n / 64)` workgroups.

use super::GpuError;
use super::device::{GpuContext, read_buffer};
use super::probe::ProbePipeline;
use super::scene_buffers::{SceneBuffers, storage_buffer, storage_entry, uniform_entry};
use super::shaders::tree_probe_module;
use crate::micromap::succinct::Layout;
use crate::trace::{TraceError, TraceScene};

/// The compiled probe with its scene.
#[derive(Debug)]
pub struct TreeProbe {
    scene: SceneBuffers,
    layout_code: u32,
    map_table: u32,
    maps: u32,
    probe: ProbePipeline,
}

impl TreeProbe {
    /// Uploads `scene` (built for a `tree*` method; `maps` = the bake's map count) and
    /// compiles the probe.
    pub fn new(ctx: &GpuContext, scene: &TraceScene, maps: usize) -> Result<TreeProbe, GpuError> {
        let layout_code = match scene.method.tree_layout() {
            Some(Layout::Talk) => 0,
            Some(Layout::LevelOrder) => 1,
            Some(Layout::ChildRank) => 4,
            _ => {
                return Err(GpuError::Trace(TraceError::Tree(format!(
                    "the tree probe needs a scene built for a tree method, not {}",
                    scene.method
                ))));
            }
        };
        let scene_buffers = SceneBuffers::new(ctx, scene)?;
        let probe = ProbePipeline::new(
            ctx,
            "tree probe",
            tree_probe_module(),
            &[
                storage_entry(0, true),
                storage_entry(1, false),
                uniform_entry(2),
            ],
            Some(&scene_buffers.layout),
        )?;
        Ok(TreeProbe {
            scene: scene_buffers,
            layout_code,
            map_table: scene.map_table,
            maps: u32::try_from(maps).map_err(|_| TraceError::TooLarge("micromaps"))?,
            probe,
        })
    }

    /// The GPU's 2-bit state of map `map` at each `(u, v)`. A map index past the bake's maps
    /// is an error.
    pub fn run(&self, queries: &[(u32, [f32; 2])]) -> Result<Vec<u32>, GpuError> {
        self.run_kind(queries, self.layout_code)
    }

    /// For a talk-layout scene: the leaf the WGSL walk ends in, `(node bit, value index)`
    /// per query (`Talk::trace`'s `leaf.node_bit` and `leaf.value_index`).
    pub fn talk_leaves(&self, queries: &[(u32, [f32; 2])]) -> Result<Vec<(u32, u32)>, GpuError> {
        if self.layout_code != 0 {
            return Err(GpuError::Validation {
                what: "tree probe".to_owned(),
                message: "talk leaves need a scene built for tree2 or tree4".to_owned(),
            });
        }
        let t = self.run_kind(queries, 2)?;
        let d = self.run_kind(queries, 3)?;
        Ok(t.into_iter().zip(d).collect())
    }

    fn run_kind(&self, queries: &[(u32, [f32; 2])], kind: u32) -> Result<Vec<u32>, GpuError> {
        let ctx = self.probe.ctx();
        if let Some(&(m, _)) = queries.iter().find(|(m, _)| *m >= self.maps) {
            return Err(GpuError::Validation {
                what: "tree probe".to_owned(),
                message: format!("map {m} past the scene's {} maps", self.maps),
            });
        }
        let words: Vec<u32> = queries
            .iter()
            .flat_map(|&(m, [u, v])| [u.to_bits(), v.to_bits(), m, kind])
            .collect();
        let input = storage_buffer(
            ctx,
            "tree probe queries",
            bytemuck::cast_slice(&words),
            wgpu::BufferUsages::empty(),
        )?;
        let size = 4 * queries.len();
        let output = storage_buffer(
            ctx,
            "tree probe states",
            &vec![0u8; size.max(16)],
            wgpu::BufferUsages::COPY_SRC,
        )?;
        let table = ctx.scoped("tree probe table", || {
            use wgpu::util::DeviceExt;
            ctx.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("tree probe table"),
                    contents: bytemuck::cast_slice(&[self.map_table, 0, 0, 0]),
                    usage: wgpu::BufferUsages::UNIFORM,
                })
        })?;
        self.probe.dispatch(
            Some(&self.scene.bind_group),
            &[&input, &output, &table],
            queries.len(),
        )?;
        let bytes = read_buffer(ctx, &output, size.max(16) as u64, "tree probe states")?;
        Ok(bytemuck::pod_collect_to_vec::<u8, u32>(&bytes[..size]))
    }
}
