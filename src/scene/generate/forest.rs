//! Forests of leaf cards (see the module above).

use image::codecs::png::CompressionType;
use rayon::prelude::*;
use serde_json::{Map, Value, json};

use super::glb::Glb;
use super::math::{Rng, V3};
use super::mesh::Mesh;
use super::parts::{self, *};
use super::tree::{CardFrame, Tree};
use super::{
    FOREST_ATLAS_SIZE, FOREST_CARDS_PER_TRUNK, FOREST_CELL_METRES, FOREST_SPRITE_CELL,
    ForestAtlases, ForestCounts, forest_counts,
};
use super::{sprites, textures};

/// How the atlases of a varied forest are compressed: `fdeflate` (fast and deterministic);
/// the mostly transparent atlases compress about as well as with `Best`, many times faster.
const ATLAS_COMPRESSION: CompressionType = CompressionType::Fast;

/// Bytes of the binary chunk for `counts` (vertices, indices, the leaf PNG, slack).
fn bin_estimate(counts: &ForestCounts) -> usize {
    let vertices = 4 * counts.cards;
    let card_bytes = vertices * 32 + 6 * counts.cards * if vertices < 65535 { 2 } else { 4 };
    let trunk_bytes = counts.trunks * (24 * 24 + 36 * 4);
    card_bytes + trunk_bytes + 256 * 1024
}

/// Texels kept clear between a card's UVs and its cell's edge, so that bilinear filtering
/// never reads the neighbouring cell.
const CARD_MARGIN: f64 = 1.0;

/// The UVs (bottom left, bottom right, top right, top left) and `[width, length]` in texels
/// of a card of a varied forest on sprite `sprite`: a sub-rectangle of the sprite's cell, each
/// side 0.5–1 of the cell less its margins, at a random place, under dihedral turn `turn`
/// (`turn mod 4` quarter turns counter-clockwise on the card, mirrored across the card's
/// axis when `turn ≥ 4`).
fn card_uvs(
    layout: &ForestAtlases,
    sprite: usize,
    rng: &mut Rng,
) -> (usize, [[f64; 2]; 4], [f64; 2]) {
    let (atlas, origin) = layout.cell(sprite);
    let room = f64::from(FOREST_SPRITE_CELL) - 2.0 * CARD_MARGIN;
    let w = room * rng.range(0.5, 1.0);
    let h = room * rng.range(0.5, 1.0);
    let u0 = f64::from(origin[0]) + CARD_MARGIN + rng.unit() * (room - w);
    let v0 = f64::from(origin[1]) + CARD_MARGIN + rng.unit() * (room - h);
    let turn = rng.next_u64() % 8;
    let texels = f64::from(FOREST_ATLAS_SIZE);
    // Card corners (across, along) in [-1/2, 1/2]², mirrored, then turned, are the rectangle's
    // (x right, y up) coordinates.
    let uvs = [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]].map(|[a, b]: [f64; 2]| {
        let mut p = if turn >= 4 { [-a, b] } else { [a, b] };
        for _ in 0..turn % 4 {
            p = [-p[1], p[0]];
        }
        [
            (u0 + (p[0] + 0.5) * w) / texels,
            (v0 + (0.5 - p[1]) * h) / texels,
        ]
    });
    let size = if turn % 2 == 1 { [h, w] } else { [w, h] };
    (atlas, uvs, size)
}

/// The leaf atlases of `layout` as PNG files, drawn and encoded in parallel (the same bytes
/// whatever the thread count).
fn atlas_pngs(layout: &ForestAtlases, seed: u64) -> Vec<Vec<u8>> {
    let seeds = sprites::sprite_seeds(layout.variety, seed);
    (0..layout.atlases)
        .into_par_iter()
        .map(|a| sprites::atlas(layout, a, &seeds).png_with(ATLAS_COMPRESSION))
        .collect()
}

/// The forest; `varied` gives the leaf atlases of a varied forest, `None` the one leaf
/// texture.
pub(crate) fn glb(cards: usize, seed: u64, varied: Option<ForestAtlases>) -> Vec<u8> {
    let counts = forest_counts(cards);
    let mut rng = Rng::new(seed);

    let mut glb;
    let (images, samplers, textures_json, mut materials);
    match &varied {
        None => {
            glb = Glb::with_capacity(bin_estimate(&counts));
            images = vec![png_image(&mut glb, "leaf", &textures::leaf())];
            samplers = vec![sampler(
                "leaf",
                LINEAR,
                LINEAR_MIPMAP_LINEAR,
                CLAMP_TO_EDGE,
                CLAMP_TO_EDGE,
            )];
            textures_json = vec![json!({ "name": "leaf", "sampler": 0, "source": 0 })];
            materials = vec![
                opaque("ground", [0.22, 0.28, 0.12], 0.0, 1.0),
                opaque("bark", [0.23, 0.15, 0.09], 0.0, 0.9),
                masked("leaf", 0, 0.0, 0.7),
            ];
        }
        Some(layout) => {
            let pngs = atlas_pngs(layout, seed);
            glb = Glb::with_capacity(
                bin_estimate(&counts) + pngs.iter().map(Vec::len).sum::<usize>(),
            );
            let name = |a: usize| format!("leaf atlas {}", a + 1);
            images = pngs
                .iter()
                .enumerate()
                .map(|(a, png)| png_bytes_image(&mut glb, &name(a), png))
                .collect();
            samplers = vec![sampler(
                "leaf atlas",
                LINEAR,
                LINEAR_MIPMAP_LINEAR,
                CLAMP_TO_EDGE,
                CLAMP_TO_EDGE,
            )];
            textures_json = (0..layout.atlases)
                .map(|a| json!({ "name": name(a), "sampler": 0, "source": a }))
                .collect();
            materials = vec![
                opaque("ground", [0.22, 0.28, 0.12], 0.0, 1.0),
                opaque("bark", [0.23, 0.15, 0.09], 0.0, 0.9),
            ];
            materials.extend((0..layout.atlases).map(|a| masked(&name(a), a, 0.0, 0.7)));
        }
    }

    // Trees on a jittered square grid, row by row, centred on the origin.
    let trees = counts.trunks;
    let columns = (1..).find(|c| c * c >= trees).unwrap_or(1).max(1);
    let rows = trees.div_ceil(columns).max(1);
    let cell = FOREST_CELL_METRES;
    let (x0, z0) = (-0.5 * cell * columns as f64, -0.5 * cell * rows as f64);
    let margin = 3.0;
    let (hx, hz) = (-x0 + margin, -z0 + margin);

    let mut meshes = Vec::new();
    let mut nodes = Vec::new();
    let mut ground = Mesh::default();
    ground.quad(
        [
            [-hx, 0.0, hz],
            [hx, 0.0, hz],
            [hx, 0.0, -hz],
            [-hx, 0.0, -hz],
        ],
        [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]],
    );
    let (attributes, indices) = glb.mesh_accessors(ground, false);
    meshes.push(parts::mesh("ground", attributes, indices, 0));
    nodes.push(json!({ "name": "ground", "mesh": 0 }));

    if trees > 0 {
        let mut trunks = Mesh::with_capacity(6 * trees);
        let atlases = varied.map_or(1, |l| l.atlases);
        let per_mesh = cards / atlases
            + if atlases > 1 {
                cards / atlases / 16 + 16
            } else {
                0
            };
        let mut leaves: Vec<Mesh> = (0..atlases)
            .map(|_| Mesh::with_capacity(per_mesh))
            .collect();
        for i in 0..trees {
            let (ix, iz) = (i % columns, i / columns);
            let foot: V3 = [
                x0 + cell * (ix as f64 + rng.range(0.2, 0.8)),
                0.0,
                z0 + cell * (iz as f64 + rng.range(0.2, 0.8)),
            ];
            let height = rng.range(3.0, 6.5);
            let crown_radius = 0.12 * height + 0.5;
            let tree = Tree {
                foot,
                trunk_height: height - 0.6 * crown_radius,
                trunk_half: 0.04 + 0.012 * height,
                crown_radius,
                yaw: rng.range(0.0, std::f64::consts::TAU),
            };
            tree.trunk(&mut trunks);
            let n = cards / trees + usize::from(i < cards % trees);
            match &varied {
                None => tree.crown(&mut leaves[0], n, &mut rng),
                Some(layout) => tree.crown_with(n, &mut rng, |rng, card: CardFrame| {
                    let sprite =
                        ((rng.unit() * layout.variety as f64) as usize).min(layout.variety - 1);
                    let (atlas, uvs, texels) = card_uvs(layout, sprite, rng);
                    // Texels keep the size they have on a whole-cell card.
                    let metres = card.size / f64::from(FOREST_SPRITE_CELL);
                    leaves[atlas].card_with_uvs(
                        card.base,
                        card.side,
                        card.axis,
                        [metres * texels[0], metres * texels[1]],
                        uvs,
                    );
                }),
            }
        }
        debug_assert_eq!(
            leaves.iter().map(Mesh::triangle_count).sum::<usize>(),
            counts.masked_triangles
        );
        debug_assert_eq!(trunks.triangle_count(), 12 * trees);
        let (attributes, indices) = glb.mesh_accessors(trunks, false);
        meshes.push(parts::mesh("trunks", attributes, indices, 1));
        nodes.push(json!({ "name": "trunks", "mesh": 1 }));
        for (a, mesh) in leaves.into_iter().enumerate() {
            if mesh.triangle_count() == 0 {
                continue; // an atlas no card drew
            }
            let name = match varied {
                None => "leaf cards".to_owned(),
                Some(_) => format!("leaf cards {}", a + 1),
            };
            let (attributes, indices) = glb.mesh_accessors(mesh, true);
            nodes.push(json!({ "name": name, "mesh": meshes.len() }));
            meshes.push(parts::mesh(&name, attributes, indices, 2 + a));
        }
    }
    nodes.push(sun_node());

    let mut root = Map::new();
    root.insert("asset".into(), asset());
    root.insert("extensionsUsed".into(), json!(["KHR_lights_punctual"]));
    root.insert("extensions".into(), lights_extension());
    root.insert("scene".into(), json!(0));
    root.insert(
        "scenes".into(),
        json!([{ "name": "forest", "nodes": (0..nodes.len()).collect::<Vec<_>>() }]),
    );
    root.insert("nodes".into(), Value::Array(nodes));
    root.insert("meshes".into(), Value::Array(meshes));
    root.insert("materials".into(), Value::Array(materials));
    root.insert("textures".into(), Value::Array(textures_json));
    root.insert("samplers".into(), Value::Array(samplers));
    root.insert("images".into(), Value::Array(images));
    root.insert(
        "extras".into(),
        match varied {
            None => json!({
                "cards": counts.cards,
                "trunks": counts.trunks,
                "seed": seed.to_string(),
                "cardsPerTrunk": FOREST_CARDS_PER_TRUNK,
            }),
            Some(layout) => json!({
                "cards": counts.cards,
                "trunks": counts.trunks,
                "seed": seed.to_string(),
                "cardsPerTrunk": FOREST_CARDS_PER_TRUNK,
                "variety": layout.variety,
                "atlases": layout.atlases,
                "atlasSize": FOREST_ATLAS_SIZE,
                "spriteCell": FOREST_SPRITE_CELL,
            }),
        },
    );
    glb.finish(root)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn card_uvs_stay_in_their_cell_and_take_every_turn() {
        let layout = ForestAtlases::new(200).unwrap();
        let mut rng = Rng::new(5);
        let mut turns = std::collections::HashSet::new();
        let size = f64::from(FOREST_ATLAS_SIZE);
        let cell = f64::from(FOREST_SPRITE_CELL);
        for i in 0..2000 {
            let sprite = i % layout.variety;
            let (atlas, uvs, texels) = card_uvs(&layout, sprite, &mut rng);
            let (want_atlas, origin) = layout.cell(sprite);
            assert_eq!(atlas, want_atlas);
            let t = uvs.map(|[u, v]| [u * size, v * size]);
            for [x, y] in t {
                for (c, o) in [(x, origin[0]), (y, origin[1])] {
                    let o = f64::from(o);
                    assert!(
                        c >= o + CARD_MARGIN && c <= o + cell - CARD_MARGIN,
                        "{c} {o}"
                    );
                }
            }
            let dist =
                |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            // A rectangle: bottom and top, left and right edges alike; the card's size in
            // texels is its width (bottom edge) and length (left edge).
            assert!((dist(t[0], t[1]) - texels[0]).abs() < 1e-9);
            assert!((dist(t[3], t[2]) - texels[0]).abs() < 1e-9);
            assert!((dist(t[0], t[3]) - texels[1]).abs() < 1e-9);
            assert!((dist(t[1], t[2]) - texels[1]).abs() < 1e-9);
            assert!(
                texels
                    .iter()
                    .all(|&s| s >= 0.5 * (cell - 2.0) && s <= cell - 2.0)
            );
            // The turn: which way the bottom and the left edges run in the image.
            let way = |a: [f64; 2], b: [f64; 2]| {
                let d = [b[0] - a[0], b[1] - a[1]];
                if d[0].abs() > d[1].abs() {
                    d[0] > 0.0
                } else {
                    d[1] > 0.0
                }
            };
            let axis = (t[1][0] - t[0][0]).abs() > (t[1][1] - t[0][1]).abs();
            turns.insert((axis, way(t[0], t[1]), way(t[0], t[3])));
        }
        assert_eq!(turns.len(), 8, "{turns:?}");
    }
}
