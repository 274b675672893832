//! Stage 6: mesh primitives → world-space triangles, every instance expanded.

use glam::{Vec2, Vec3};
use gltf::Semantic;
use gltf::mesh::Mode;

use super::accessor::Ctx;
use super::buffers::Buffers;
use super::materials::Materials;
use super::nodes::Instance;
use super::{SceneError, label};
use crate::scene::{AlphaMode, Triangle};

/// A triangle of a mesh in the mesh's own space, with where it came from (for messages).
#[derive(Clone, Copy)]
struct LocalTriangle {
    /// The triangle, local positions.
    triangle: Triangle,
    /// The primitive's index in its mesh.
    primitive: usize,
    /// The corners' vertex indices.
    vertices: [u32; 3],
}

/// Every triangle of every drawn mesh instance, in instance order, in world space. Each mesh
/// is decoded once however often it is drawn. A world matrix with a negative determinant
/// (a mirroring transform) swaps corners 1 and 2 so that the winding stays counter-clockwise
/// as seen from the front.
pub(super) fn triangles(
    document: &gltf::Document,
    buffers: &Buffers<'_>,
    instances: &[Instance],
    materials: &mut Materials,
    warnings: &mut Vec<String>,
    file: &str,
) -> Result<Vec<Triangle>, SceneError> {
    let ctx = Ctx { buffers, file };
    let meshes: Vec<gltf::Mesh> = document.meshes().collect();
    let nodes: Vec<gltf::Node> = document.nodes().collect();
    let mut decoded: Vec<Option<Vec<LocalTriangle>>> = vec![None; meshes.len()];
    let mut out = Vec::new();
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
            let mut triangle = t.triangle;
            for (k, p) in triangle.positions.iter_mut().enumerate() {
                *p = instance.world.transform_point3(*p);
                if !p.is_finite() {
                    return Err(SceneError::NonFinite {
                        file: file.to_owned(),
                        mesh: label("mesh", mesh.index(), mesh.name()),
                        primitive: t.primitive,
                        vertex: t.vertices[k] as usize,
                        attribute: format!(
                            "world-space POSITION ({})",
                            label("node", node.index(), node.name())
                        ),
                        value: format!("{p:?}"),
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
    Ok(out)
}

/// Decodes every primitive of a mesh into local-space triangles.
fn decode_mesh(
    mesh: &gltf::Mesh,
    ctx: &Ctx<'_>,
    materials: &mut Materials,
    warnings: &mut Vec<String>,
) -> Result<Vec<LocalTriangle>, SceneError> {
    let mut out = Vec::new();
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
    let positions = read_positions(primitive, &site)?;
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
    // elements (checked).
    out.extend(triangle_list(mode, &indices).into_iter().map(|vertices| {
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
            vertices,
        }
    }));
    Ok(())
}

/// The primitive's POSITION attribute, all finite.
fn read_positions(primitive: &gltf::Primitive, site: &Site) -> Result<Vec<Vec3>, SceneError> {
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
    match positions.iter().position(|p| !p.is_finite()) {
        Some(v) => Err(site.non_finite(v, "POSITION".to_owned(), format!("{:?}", positions[v]))),
        None => Ok(positions),
    }
}

/// The primitive's indices (`0, 1, 2, …` when it has none), each below `vertex_count`.
fn read_indices(
    primitive: &gltf::Primitive,
    site: &Site,
    vertex_count: usize,
) -> Result<Vec<u32>, SceneError> {
    let Some(accessor) = primitive.indices() else {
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
    let mut uvs = Vec::with_capacity(raw.len());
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
/// `{vᵢ₊₁, vᵢ₊₂, v₀}`. Other modes give no triangles.
fn triangle_list(mode: Mode, indices: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::Triangles => indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect(),
        Mode::TriangleStrip => indices
            .windows(3)
            .enumerate()
            .map(|(i, w)| {
                if i % 2 == 0 {
                    [w[0], w[1], w[2]]
                } else {
                    [w[0], w[2], w[1]]
                }
            })
            .collect(),
        Mode::TriangleFan => match indices.split_first() {
            Some((&first, rest)) => rest.windows(2).map(|w| [w[0], w[1], first]).collect(),
            None => Vec::new(),
        },
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => Vec::new(),
    }
}
