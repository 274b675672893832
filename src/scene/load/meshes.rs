//! Stage 6: mesh primitives → world-space triangles, every instance expanded.

use glam::{Vec2, Vec3};
use gltf::Semantic;
use gltf::mesh::Mode;

use super::accessor::Ctx;
use super::buffers::Buffers;
use super::materials::Materials;
use super::nodes::Instance;
use super::{LoadLimits, MAX_COORDINATE, SceneError, label};
use crate::scene::{AlphaMode, Draw, Triangle};

/// A triangle of a mesh in the mesh's own space, with where it came from (for messages).
#[derive(Clone, Copy)]
struct LocalTriangle {
    /// The triangle, local positions.
    triangle: Triangle,
    /// The primitive's index in its mesh.
    primitive: usize,
    /// Its POSITION accessor's index.
    accessor: usize,
    /// The corners' vertex indices.
    vertices: [u32; 3],
}

/// The triangles a primitive makes, from its accessors' counts alone (nothing is read):
/// `n / 3` for a list, `n − 2` for a strip or fan, where `n` is the index count (the POSITION
/// count without indices); none for points and lines. Exactly what [`triangle_list`] makes
/// from an accessor that can be read ([`readable_count`]).
fn primitive_triangles(primitive: &gltf::Primitive) -> u64 {
    let n = match primitive.indices() {
        Some(indices) => readable_count(&indices),
        None => primitive
            .get(&Semantic::Positions)
            .map_or(0, |positions| readable_count(&positions)),
    };
    match primitive.mode() {
        Mode::Triangles => n / 3,
        Mode::TriangleStrip | Mode::TriangleFan => n.saturating_sub(2),
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => 0,
    }
}

/// An accessor's count, clamped to what its buffer view can hold (an accessor claiming more is
/// refused as a [`SceneError::BadAccessor`] when it is read, and should not be reported as a
/// scene too large instead).
fn readable_count(accessor: &gltf::Accessor) -> u64 {
    let count = accessor.count() as u64;
    let Some(view) = accessor.view() else {
        return count;
    };
    let size = accessor.size() as u64;
    let stride = view.stride().map_or(size, |s| s as u64).max(1);
    let room = (view.length() as u64).saturating_sub(accessor.offset() as u64);
    let fits = if room < size {
        0
    } else {
        (room - size) / stride + 1
    };
    count.min(fits)
}

/// The number of world-space triangles the scene will have: every drawn instance's mesh
/// triangles, counted from the accessors before anything is decoded. Past
/// `limits.max_triangles` it is a [`SceneError::TooManyTriangles`] naming the node and mesh
/// whose instance passes the limit. Cost: O(primitives + instances).
pub(super) fn count(
    document: &gltf::Document,
    instances: &[Instance],
    limits: &LoadLimits,
    file: &str,
) -> Result<usize, SceneError> {
    let per_mesh: Vec<u64> = document
        .meshes()
        .map(|mesh| {
            mesh.primitives()
                .map(|p| primitive_triangles(&p))
                .fold(0u64, u64::saturating_add)
        })
        .collect();
    let nodes: Vec<gltf::Node> = document.nodes().collect();
    let drawn = instances.iter().filter_map(|instance| {
        let node = nodes.get(instance.node)?;
        let mesh = node.mesh()?;
        Some((node, mesh))
    });
    let mut total = 0u64;
    let mut passed = None;
    for (k, (node, mesh)) in drawn.enumerate() {
        let n = per_mesh.get(mesh.index()).copied().unwrap_or(0);
        total = total.saturating_add(n);
        if total > limits.max_triangles && passed.is_none() {
            passed = Some((k, node, mesh, n));
        }
    }
    match passed {
        None => usize::try_from(total).map_err(|_| SceneError::OutOfMemory {
            file: file.to_owned(),
            what: format!("{total} triangles"),
            bytes: total as u128 * LoadLimits::TRIANGLE_BYTES as u128,
        }),
        Some((instance, node, mesh, per_mesh)) => Err(SceneError::TooManyTriangles {
            file: file.to_owned(),
            node: label("node", node.index(), node.name()),
            mesh: label("mesh", mesh.index(), mesh.name()),
            per_mesh,
            instance,
            total,
            limit: limits.max_triangles,
        }),
    }
}

/// An empty vector with room for `n` elements, or a [`SceneError::OutOfMemory`] for `what`.
fn with_capacity<T>(
    n: usize,
    file: &str,
    what: impl FnOnce() -> String,
) -> Result<Vec<T>, SceneError> {
    let mut v = Vec::new();
    v.try_reserve_exact(n)
        .map_err(|_| SceneError::OutOfMemory {
            file: file.to_owned(),
            what: what(),
            bytes: n as u128 * size_of::<T>() as u128,
        })?;
    Ok(v)
}

/// Every triangle of every drawn mesh instance, in instance order, in world space, with one
/// [`Draw`] per primitive of each instance; `total` is their number ([`count`]), allocated up
/// front. Each mesh is decoded once however often it is
/// drawn. A world matrix with a negative determinant (a mirroring transform) swaps corners 1
/// and 2 so that the winding stays counter-clockwise as seen from the front.
pub(super) fn triangles(
    document: &gltf::Document,
    buffers: &Buffers<'_>,
    instances: &[Instance],
    total: usize,
    materials: &mut Materials,
    warnings: &mut Vec<String>,
    file: &str,
) -> Result<(Vec<Triangle>, Vec<Draw>), SceneError> {
    let ctx = Ctx { buffers, file };
    let mut draws: Vec<Draw> = Vec::new();
    let meshes: Vec<gltf::Mesh> = document.meshes().collect();
    let nodes: Vec<gltf::Node> = document.nodes().collect();
    let mut decoded: Vec<Option<Vec<LocalTriangle>>> = vec![None; meshes.len()];
    let mut out = with_capacity(total, file, || {
        format!("the scene's {total} world-space triangles")
    })?;
    for instance in instances {
        let Some(node) = nodes.get(instance.node) else {
            continue;
        };
        let Some(mesh) = node.mesh().and_then(|m| meshes.get(m.index())) else {
            continue;
        };
        if node.skin().is_some() {
            warnings.push(format!(
                "{} is skinned; its mesh is placed by the node transform in its bind pose",
                label("node", node.index(), node.name())
            ));
        }
        let local = match &mut decoded[mesh.index()] {
            Some(local) => local,
            slot => slot.insert(decode_mesh(mesh, &ctx, materials, warnings)?),
        };
        let flip = instance.world.determinant() < 0.0;
        for t in local.iter() {
            let at = out.len() as u32;
            match draws.last_mut() {
                Some(d)
                    if d.node == instance.node as u32
                        && d.primitive == t.primitive as u32
                        && d.first + d.count == at =>
                {
                    d.count += 1
                }
                _ => draws.push(Draw {
                    node: instance.node as u32,
                    mesh: mesh.index() as u32,
                    primitive: t.primitive as u32,
                    first: at,
                    count: 1,
                    triangle_list: mesh
                        .primitives()
                        .nth(t.primitive)
                        .is_some_and(|p| p.mode() == Mode::Triangles),
                    mirrored: flip,
                }),
            }
            let mut triangle = t.triangle;
            for (k, p) in triangle.positions.iter_mut().enumerate() {
                *p = instance.world.transform_point3(*p);
                let finite = p.is_finite();
                if !finite || p.abs().max_element() > MAX_COORDINATE {
                    let mesh_label = label("mesh", mesh.index(), mesh.name());
                    let attribute = format!(
                        "world-space POSITION ({})",
                        label("node", node.index(), node.name())
                    );
                    let vertex = t.vertices[k];
                    return Err(if finite {
                        SceneError::PositionOutOfRange {
                            file: file.to_owned(),
                            mesh: mesh_label,
                            primitive: t.primitive,
                            accessor: t.accessor,
                            vertex,
                            attribute,
                            value: p.to_array(),
                        }
                    } else {
                        SceneError::NonFinite {
                            file: file.to_owned(),
                            mesh: mesh_label,
                            primitive: t.primitive,
                            vertex: vertex as usize,
                            attribute,
                            value: format!("{p:?}"),
                        }
                    });
                }
            }
            if flip {
                triangle.positions.swap(1, 2);
                triangle.uvs.swap(1, 2);
            }
            out.push(triangle);
        }
    }
    Ok((out, draws))
}

/// Decodes every primitive of a mesh into local-space triangles (room for all of them is
/// reserved first, from the accessors' counts).
fn decode_mesh(
    mesh: &gltf::Mesh,
    ctx: &Ctx<'_>,
    materials: &mut Materials,
    warnings: &mut Vec<String>,
) -> Result<Vec<LocalTriangle>, SceneError> {
    let n = mesh
        .primitives()
        .map(|p| primitive_triangles(&p))
        .fold(0u64, u64::saturating_add);
    let label = || label("mesh", mesh.index(), mesh.name());
    let mut out = with_capacity(usize::try_from(n).unwrap_or(usize::MAX), ctx.file, || {
        format!("the {n} triangles of {}", label())
    })?;
    for primitive in mesh.primitives() {
        decode_primitive(mesh, &primitive, ctx, materials, warnings, &mut out)?;
    }
    Ok(out)
}

/// Which primitive is being read, for messages.
struct Site<'a> {
    /// The read context (buffers, file).
    ctx: &'a Ctx<'a>,
    /// `mesh 3 "Leaves"`.
    mesh: String,
    /// The primitive's index in its mesh.
    primitive: usize,
}

impl Site<'_> {
    /// Who reads an accessor: `POSITION of primitive 0 of mesh 3 "Leaves"`.
    fn user(&self, what: &str) -> String {
        format!("{what} of primitive {} of {}", self.primitive, self.mesh)
    }

    /// A [`SceneError::NonFinite`] for this primitive.
    fn non_finite(&self, vertex: usize, attribute: String, value: String) -> SceneError {
        SceneError::NonFinite {
            file: self.ctx.file.to_owned(),
            mesh: self.mesh.clone(),
            primitive: self.primitive,
            vertex,
            attribute,
            value,
        }
    }
}

/// Decodes one primitive: positions, indices (sequential when it has none), the material's
/// UV set with its `KHR_texture_transform`, and the mode's triangles.
fn decode_primitive(
    mesh: &gltf::Mesh,
    primitive: &gltf::Primitive,
    ctx: &Ctx<'_>,
    materials: &mut Materials,
    warnings: &mut Vec<String>,
    out: &mut Vec<LocalTriangle>,
) -> Result<(), SceneError> {
    let site = Site {
        ctx,
        mesh: label("mesh", mesh.index(), mesh.name()),
        primitive: primitive.index(),
    };
    let (p, mesh_label) = (site.primitive, &site.mesh);
    let mode = primitive.mode();
    if matches!(
        mode,
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip
    ) {
        warnings.push(format!(
            "primitive {p} of {mesh_label} draws {mode:?}, not triangles; skipped"
        ));
        return Ok(());
    }
    if primitive.morph_targets().next().is_some() {
        warnings.push(format!(
            "primitive {p} of {mesh_label} has morph targets; its base shape is used"
        ));
    }
    let (positions, accessor) = read_positions(primitive, &site)?;
    let indices = read_indices(primitive, &site, positions.len())?;
    let material = materials.index_for(primitive.material().index());
    let uvs = read_uvs(
        primitive,
        &site,
        materials,
        material,
        positions.len(),
        warnings,
    )?;

    if mode == Mode::Triangles && indices.len() % 3 != 0 {
        warnings.push(format!(
            "primitive {p} of {mesh_label}: {} indices is not a multiple of 3; the last {} \
             are ignored",
            indices.len(),
            indices.len() % 3
        ));
    }
    // Every index is below `positions.len()` (checked), and `uvs` has at least as many
    // elements (checked). `out` has room for these triangles ([`decode_mesh`]).
    let list = triangle_list(mode, &indices).map_err(|bytes| SceneError::OutOfMemory {
        file: ctx.file.to_owned(),
        what: format!("the triangles of primitive {p} of {mesh_label}"),
        bytes,
    })?;
    out.extend(list.into_iter().map(|vertices| {
        let [a, b, c] = vertices.map(|v| v as usize);
        LocalTriangle {
            triangle: Triangle {
                positions: [positions[a], positions[b], positions[c]],
                uvs: match &uvs {
                    Some(uvs) => [uvs[a], uvs[b], uvs[c]],
                    None => [Vec2::ZERO; 3],
                },
                material,
            },
            primitive: p,
            accessor,
            vertices,
        }
    }));
    Ok(())
}

/// The primitive's POSITION attribute, all finite and at most [`MAX_COORDINATE`] in magnitude,
/// with the accessor's index.
fn read_positions(
    primitive: &gltf::Primitive,
    site: &Site,
) -> Result<(Vec<Vec3>, usize), SceneError> {
    let Some(accessor) = primitive.get(&Semantic::Positions) else {
        return Err(SceneError::Invalid {
            file: site.ctx.file.to_owned(),
            problems: vec![format!("{} is missing", site.user("POSITION"))],
        });
    };
    let positions: Vec<Vec3> = site
        .ctx
        .floats::<3>(&accessor, &site.user("POSITION"))?
        .into_iter()
        .map(Vec3::from)
        .collect();
    if let Some(v) = positions.iter().position(|p| !p.is_finite()) {
        return Err(site.non_finite(v, "POSITION".to_owned(), format!("{:?}", positions[v])));
    }
    match positions
        .iter()
        .position(|p| p.abs().max_element() > MAX_COORDINATE)
    {
        Some(v) => Err(SceneError::PositionOutOfRange {
            file: site.ctx.file.to_owned(),
            mesh: site.mesh.clone(),
            primitive: site.primitive,
            accessor: accessor.index(),
            vertex: v as u32,
            attribute: "POSITION".to_owned(),
            value: positions[v].to_array(),
        }),
        None => Ok((positions, accessor.index())),
    }
}

/// The primitive's indices (`0, 1, 2, …` when it has none), each below `vertex_count`.
fn read_indices(
    primitive: &gltf::Primitive,
    site: &Site,
    vertex_count: usize,
) -> Result<Vec<u32>, SceneError> {
    let Some(accessor) = primitive.indices() else {
        // `vertex_count` elements were just read, so this many more fit.
        return Ok((0..vertex_count as u32).collect());
    };
    let indices = site.ctx.indices(&accessor, &site.user("the indices"))?;
    match indices.iter().position(|&i| i as usize >= vertex_count) {
        Some(at) => Err(SceneError::VertexIndex {
            file: site.ctx.file.to_owned(),
            mesh: site.mesh.clone(),
            primitive: site.primitive,
            position: at,
            index: indices[at],
            vertex_count,
        }),
        None => Ok(indices),
    }
}

/// The UVs that scene material `material` reads, `KHR_texture_transform` applied, at least
/// `vertex_count` of them, all finite; `None` when the material has no base-colour texture,
/// or when the primitive lacks the UV set and the material is not `MASK` (with a warning).
fn read_uvs(
    primitive: &gltf::Primitive,
    site: &Site,
    materials: &Materials,
    material: u32,
    vertex_count: usize,
    warnings: &mut Vec<String>,
) -> Result<Option<Vec<Vec2>>, SceneError> {
    let source = materials.uvs[material as usize];
    let Some(set) = source.set else {
        return Ok(None);
    };
    let name = format!("TEXCOORD_{set}");
    let Some(accessor) = primitive.get(&Semantic::TexCoords(set)) else {
        let gltf_material = primitive.material();
        let index = gltf_material.index().unwrap_or(material as usize);
        let material_label = match gltf_material.name() {
            Some(name) => format!("{index} {name:?}"),
            None => index.to_string(),
        };
        if let AlphaMode::Mask { .. } = materials.list[material as usize].alpha_mode {
            return Err(SceneError::MissingTexCoord {
                file: site.ctx.file.to_owned(),
                mesh: site.mesh.clone(),
                primitive: site.primitive,
                material: material_label,
                set,
            });
        }
        warnings.push(format!(
            "primitive {} of {}: material {material_label} reads {name}, which the primitive \
             lacks; its UVs are set to 0",
            site.primitive, site.mesh
        ));
        return Ok(None);
    };
    let raw = site.ctx.floats::<2>(&accessor, &site.user(&name))?;
    if raw.len() < vertex_count {
        return Err(SceneError::BadAccessor {
            file: site.ctx.file.to_owned(),
            accessor: accessor.index(),
            user: site.user(&name),
            reason: format!(
                "it has {} elements, but POSITION has {vertex_count}",
                raw.len()
            ),
        });
    }
    let mut uvs = with_capacity(raw.len(), site.ctx.file, || {
        format!("the {} UVs of {}", raw.len(), site.user(&name))
    })?;
    for (v, uv) in raw.into_iter().enumerate() {
        let uv = Vec2::from(uv);
        if !uv.is_finite() {
            return Err(site.non_finite(v, name, format!("{uv:?}")));
        }
        let transformed = source.transform.apply(uv);
        if !transformed.is_finite() {
            return Err(site.non_finite(
                v,
                format!("{name} after KHR_texture_transform"),
                format!("{transformed:?}"),
            ));
        }
        uvs.push(transformed);
    }
    Ok(Some(uvs))
}

/// The triangles of a primitive as vertex-index triples, following the glTF spec (§3.7.2.1):
/// a list takes `{v₃ᵢ, v₃ᵢ₊₁, v₃ᵢ₊₂}` (a trailing partial triangle is dropped); a strip takes
/// `{vᵢ, vᵢ₊₁₊ᵢ%₂, vᵢ₊₂₋ᵢ%₂}`, so every triangle keeps the first one's winding; a fan takes
/// `{vᵢ₊₁, vᵢ₊₂, v₀}`. Other modes give no triangles. The list is allocated with
/// `try_reserve`; on failure, the bytes asked for.
fn triangle_list(mode: Mode, indices: &[u32]) -> Result<Vec<[u32; 3]>, u128> {
    let n = match mode {
        Mode::Triangles => indices.len() / 3,
        Mode::TriangleStrip | Mode::TriangleFan => indices.len().saturating_sub(2),
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => 0,
    };
    let mut list = Vec::new();
    list.try_reserve_exact(n)
        .map_err(|_| n as u128 * size_of::<[u32; 3]>() as u128)?;
    list.extend(triangle_iter(mode, indices));
    Ok(list)
}

/// The triangles of [`triangle_list`], one by one.
fn triangle_iter(mode: Mode, indices: &[u32]) -> Box<dyn Iterator<Item = [u32; 3]> + '_> {
    match mode {
        Mode::Triangles => Box::new(indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]])),
        Mode::TriangleStrip => Box::new(indices.windows(3).enumerate().map(|(i, w)| {
            if i % 2 == 0 {
                [w[0], w[1], w[2]]
            } else {
                [w[0], w[2], w[1]]
            }
        })),
        Mode::TriangleFan => match indices.split_first() {
            Some((&first, rest)) => Box::new(rest.windows(2).map(move |w| [w[0], w[1], first])),
            None => Box::new(std::iter::empty()),
        },
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => {
            Box::new(std::iter::empty())
        }
    }
}
