//! Forests of leaf cards (see the module above).

use serde_json::{Map, Value, json};

use super::glb::Glb;
use super::math::{Rng, V3};
use super::mesh::Mesh;
use super::parts::{self, *};
use super::textures;
use super::tree::Tree;
use super::{FOREST_CARDS_PER_TRUNK, FOREST_CELL_METRES, ForestCounts, forest_counts};

/// Bytes of the binary chunk for `counts` (vertices, indices, the leaf PNG, slack).
fn bin_estimate(counts: &ForestCounts) -> usize {
    let vertices = 4 * counts.cards;
    let card_bytes = vertices * 32 + 6 * counts.cards * if vertices < 65535 { 2 } else { 4 };
    let trunk_bytes = counts.trunks * (24 * 24 + 36 * 4);
    card_bytes + trunk_bytes + 256 * 1024
}

pub(crate) fn glb(cards: usize, seed: u64) -> Vec<u8> {
    let counts = forest_counts(cards);
    let mut glb = Glb::with_capacity(bin_estimate(&counts));
    let mut rng = Rng::new(seed);

    let images = vec![png_image(&mut glb, "leaf", &textures::leaf())];
    let samplers = vec![sampler(
        "leaf",
        LINEAR,
        LINEAR_MIPMAP_LINEAR,
        CLAMP_TO_EDGE,
        CLAMP_TO_EDGE,
    )];
    let textures_json = vec![json!({ "name": "leaf", "sampler": 0, "source": 0 })];
    let materials = vec![
        opaque("ground", [0.22, 0.28, 0.12], 0.0, 1.0),
        opaque("bark", [0.23, 0.15, 0.09], 0.0, 0.9),
        masked("leaf", 0, 0.0, 0.7),
    ];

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
        let mut leaves = Mesh::with_capacity(cards);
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
            tree.crown(&mut leaves, n, &mut rng);
        }
        debug_assert_eq!(leaves.triangle_count(), counts.masked_triangles);
        debug_assert_eq!(trunks.triangle_count(), 12 * trees);
        let (attributes, indices) = glb.mesh_accessors(trunks, false);
        meshes.push(parts::mesh("trunks", attributes, indices, 1));
        nodes.push(json!({ "name": "trunks", "mesh": 1 }));
        let (attributes, indices) = glb.mesh_accessors(leaves, true);
        meshes.push(parts::mesh("leaf cards", attributes, indices, 2));
        nodes.push(json!({ "name": "leaf cards", "mesh": 2 }));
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
        json!({
            "cards": counts.cards,
            "trunks": counts.trunks,
            "seed": seed.to_string(),
            "cardsPerTrunk": FOREST_CARDS_PER_TRUNK,
        }),
    );
    glb.finish(root)
}
