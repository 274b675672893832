//! A binary BVH over triangles: binned SAH build, flattened into [`GpuNode`]s.
//!
//! The builder (Wald's binned SAH: 16 bins on each of the three axes, traversal cost 1, one
//! intersection per triangle) splits a node while the best split is cheaper than a leaf or
//! the leaf would hold more than [`MAX_LEAF`] triangles. A split whose bins all fall on one
//! side (coincident centroids) and every split past depth [`MEDIAN_DEPTH`] is a median split
//! by index along the longest centroid axis, so the depth stays below
//! `MEDIAN_DEPTH + log2(n)` and traversal's fixed stack of [`STACK_SIZE`] entries is enough.
//!
//! Layout: node 0 is the root; the two children of an inner node are consecutive
//! (`first`, `first + 1`); leaves index the triangle arrays, which are reordered so that
//! each leaf's triangles are consecutive ([`Bvh::order`] maps back). Deterministic: the same
//! triangles always give the same arrays. Cost: O(n log n), about 0.3 s per million
//! triangles on one core.

use glam::Vec3;

use super::layout::GpuNode;

/// Most triangles in a leaf.
pub const MAX_LEAF: usize = 8;
/// Depth from which every split is a median split.
pub const MEDIAN_DEPTH: usize = 40;
/// Entries of the traversal stack (CPU and WGSL).
pub const STACK_SIZE: usize = 64;
const BINS: usize = 16;

/// A flattened BVH.
#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    /// The nodes, root first.
    pub nodes: Vec<GpuNode>,
    /// `order[k]`: the input triangle stored at position `k` of the reordered arrays.
    pub order: Vec<u32>,
    /// Deepest leaf (the root is depth 0).
    pub depth: usize,
}

/// What [`Bvh::validate`] measures.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct BvhStats {
    /// Nodes.
    pub nodes: usize,
    /// Leaves.
    pub leaves: usize,
    /// Deepest leaf.
    pub depth: usize,
    /// Mean triangles per leaf.
    pub mean_leaf: f64,
}

#[derive(Clone, Copy)]
struct Aabb {
    min: Vec3,
    max: Vec3,
}

impl Aabb {
    const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };
    fn grow(&mut self, o: &Aabb) {
        self.min = self.min.min(o.min);
        self.max = self.max.max(o.max);
    }
    fn grow_point(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }
    fn half_area(&self) -> f32 {
        let d = self.max - self.min;
        if d.x < 0.0 {
            return 0.0;
        }
        d.x * d.y + d.y * d.z + d.z * d.x
    }
}

thread_local! {
    static BUILDS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// How many BVHs [`Bvh::build`] has built on this thread. Tests read it to check that a
/// sweep or a method switch builds no BVH again (per thread, so tests running beside each
/// other do not disturb the count).
pub fn builds_on_this_thread() -> u64 {
    BUILDS.with(|b| b.get())
}

impl Bvh {
    /// Builds the BVH of `triangles` (corner positions). An empty input gives one empty
    /// leaf whose bounds no ray enters. Counted by [`builds_on_this_thread`].
    pub fn build(triangles: &[[Vec3; 3]]) -> Bvh {
        BUILDS.with(|b| b.set(b.get() + 1));
        let boxes: Vec<Aabb> = triangles
            .iter()
            .map(|t| Aabb {
                min: t[0].min(t[1]).min(t[2]),
                max: t[0].max(t[1]).max(t[2]),
            })
            .collect();
        let centroids: Vec<Vec3> = boxes.iter().map(|b| (b.min + b.max) * 0.5).collect();
        let mut order: Vec<u32> = (0..triangles.len() as u32).collect();
        let mut nodes = vec![GpuNode::default()];
        let mut depth = 0;
        // (node, start, end, depth)
        let mut todo = vec![(0usize, 0usize, triangles.len(), 0usize)];
        while let Some((node, start, end, d)) = todo.pop() {
            depth = depth.max(d);
            let mut bounds = Aabb::EMPTY;
            let mut cbounds = Aabb::EMPTY;
            for &t in &order[start..end] {
                bounds.grow(&boxes[t as usize]);
                cbounds.grow_point(centroids[t as usize]);
            }
            let n = end - start;
            let mid = if n <= 1 {
                None
            } else {
                split(
                    &mut order[start..end],
                    &boxes,
                    &centroids,
                    &bounds,
                    &cbounds,
                    d,
                )
                .map(|m| start + m)
            };
            let (min, max) = if n == 0 {
                ([f32::MAX; 3], [-f32::MAX; 3])
            } else {
                (bounds.min.to_array(), bounds.max.to_array())
            };
            match mid {
                Some(mid) => {
                    let first = nodes.len();
                    nodes.push(GpuNode::default());
                    nodes.push(GpuNode::default());
                    nodes[node] = GpuNode {
                        min,
                        first: first as u32,
                        max,
                        count: 0,
                    };
                    // Right first so the left subtree is laid out first (pop order).
                    todo.push((first + 1, mid, end, d + 1));
                    todo.push((first, start, mid, d + 1));
                }
                None => {
                    nodes[node] = GpuNode {
                        min,
                        first: start as u32,
                        max,
                        count: n as u32,
                    };
                }
            }
        }
        Bvh {
            nodes,
            order,
            depth,
        }
    }

    /// Checks the structure (every triangle in exactly one leaf, children inside their
    /// parent's bounds, depth within [`STACK_SIZE`]) and returns its statistics.
    pub fn validate(&self, triangles: &[[Vec3; 3]]) -> Result<BvhStats, String> {
        let mut seen = vec![false; triangles.len()];
        let mut leaves = 0;
        let mut in_leaves = 0usize;
        let mut stack = vec![(0usize, 0usize)];
        let mut depth = 0;
        while let Some((i, d)) = stack.pop() {
            depth = depth.max(d);
            let node = self.nodes.get(i).ok_or(format!("node {i} is missing"))?;
            if node.count > 0 || (i == 0 && triangles.is_empty()) {
                leaves += 1;
                for k in node.first..node.first + node.count {
                    let t = *self
                        .order
                        .get(k as usize)
                        .ok_or("leaf past the triangles")?;
                    if std::mem::replace(&mut seen[t as usize], true) {
                        return Err(format!("triangle {t} is in two leaves"));
                    }
                    in_leaves += 1;
                    for p in triangles[t as usize] {
                        for a in 0..3 {
                            if p[a] < node.min[a] || p[a] > node.max[a] {
                                return Err(format!("triangle {t} pokes out of node {i}"));
                            }
                        }
                    }
                }
            } else {
                for c in [node.first as usize, node.first as usize + 1] {
                    let child = self.nodes.get(c).ok_or(format!("child {c} is missing"))?;
                    for a in 0..3 {
                        if child.min[a] < node.min[a] || child.max[a] > node.max[a] {
                            return Err(format!("node {c} pokes out of its parent {i}"));
                        }
                    }
                    stack.push((c, d + 1));
                }
            }
        }
        if in_leaves != triangles.len() {
            return Err(format!(
                "{in_leaves} of {} triangles are in leaves",
                triangles.len()
            ));
        }
        if depth >= STACK_SIZE {
            return Err(format!(
                "depth {depth} needs more than {STACK_SIZE} stack entries"
            ));
        }
        Ok(BvhStats {
            nodes: self.nodes.len(),
            leaves,
            depth,
            mean_leaf: in_leaves as f64 / leaves.max(1) as f64,
        })
    }
}

/// Partitions `order` and returns the size of the left part, or `None` for a leaf.
fn split(
    order: &mut [u32],
    boxes: &[Aabb],
    centroids: &[Vec3],
    bounds: &Aabb,
    cbounds: &Aabb,
    depth: usize,
) -> Option<usize> {
    let n = order.len();
    let extent = cbounds.max - cbounds.min;
    let longest = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    if depth < MEDIAN_DEPTH {
        let leaf_cost = n as f32;
        let parent_area = bounds.half_area().max(f32::MIN_POSITIVE);
        // (cost, axis, bin boundary)
        let mut best: Option<(f32, usize, usize)> = None;
        for axis in 0..3 {
            if extent[axis] <= 0.0 {
                continue;
            }
            let scale = BINS as f32 / extent[axis];
            let bin_of = |t: u32| {
                let b = ((centroids[t as usize][axis] - cbounds.min[axis]) * scale) as usize;
                b.min(BINS - 1)
            };
            let mut bins = [(Aabb::EMPTY, 0usize); BINS];
            for &t in order.iter() {
                let b = bin_of(t);
                bins[b].0.grow(&boxes[t as usize]);
                bins[b].1 += 1;
            }
            let mut right_area = [0f32; BINS];
            let mut right_count = [0usize; BINS];
            let mut acc = (Aabb::EMPTY, 0usize);
            for b in (1..BINS).rev() {
                acc.0.grow(&bins[b].0);
                acc.1 += bins[b].1;
                right_area[b] = acc.0.half_area();
                right_count[b] = acc.1;
            }
            let mut left = (Aabb::EMPTY, 0usize);
            for b in 1..BINS {
                left.0.grow(&bins[b - 1].0);
                left.1 += bins[b - 1].1;
                if left.1 == 0 || right_count[b] == 0 {
                    continue;
                }
                let cost = 1.0
                    + (left.0.half_area() * left.1 as f32 + right_area[b] * right_count[b] as f32)
                        / parent_area;
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, axis, b));
                }
            }
        }
        match best {
            Some((cost, axis, boundary)) if cost < leaf_cost || n > MAX_LEAF => {
                let scale = BINS as f32 / extent[axis];
                let is_left = |t: &u32| {
                    let b = ((centroids[*t as usize][axis] - cbounds.min[axis]) * scale) as usize;
                    b.min(BINS - 1) < boundary
                };
                // Stable partition keeps the build deterministic and order-preserving.
                let (mut l, r): (Vec<u32>, Vec<u32>) = order.iter().partition(|t| is_left(t));
                let mid = l.len();
                l.extend(r);
                order.copy_from_slice(&l);
                return Some(mid);
            }
            Some(_) => return None,
            None if n <= MAX_LEAF => return None,
            None => {}
        }
    } else if n <= MAX_LEAF {
        return None;
    }
    // Median split by index along the longest axis (ties by triangle index).
    order.sort_by(|&a, &b| {
        centroids[a as usize][longest]
            .total_cmp(&centroids[b as usize][longest])
            .then(a.cmp(&b))
    });
    Some(n / 2)
}
