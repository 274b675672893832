//! The built-in scene (see the table in the module above).

use serde_json::{Map, Value, json};

use super::glb::{Glb, nums};
use super::math::Rng;
use super::mesh::Mesh;
use super::parts::{self, *};
use super::textures;
use super::tree::Tree;

/// Cards per crown, trees.
pub(crate) const CARDS_PER_TREE: usize = 64;
pub(crate) const TREES: usize = 5;

/// The five trees: (x, z, trunk height, trunk half width, crown radius, yaw in degrees).
const TREE_SPEC: [(f64, f64, f64, f64, f64, f64); TREES] = [
    (-5.5, -5.0, 3.8, 0.13, 2.0, 10.0),
    (-1.0, -6.5, 3.3, 0.11, 1.8, 40.0),
    (4.5, -4.0, 4.3, 0.15, 2.2, 75.0),
    (-6.5, 1.5, 3.6, 0.12, 1.9, 20.0),
    (6.0, 1.5, 3.8, 0.13, 2.0, 55.0),
];

/// Fixed seed of the crowns' card layout.
const SEED: u64 = 0x6F6D_6D73_636F_7065; // "ommscope"

fn node_trs(
    name: &str,
    mesh: Option<usize>,
    t: [f64; 3],
    yaw: Option<f64>,
    s: Option<[f64; 3]>,
) -> Value {
    let mut node = json!({ "name": name });
    if let Some(mesh) = mesh {
        node["mesh"] = json!(mesh);
    }
    if t != [0.0; 3] {
        node["translation"] = nums(&[t[0] as f32, t[1] as f32, t[2] as f32]);
    }
    if let Some(yaw) = yaw {
        node["rotation"] = yaw_rotation(yaw);
    }
    if let Some(s) = s {
        node["scale"] = nums(&[s[0] as f32, s[1] as f32, s[2] as f32]);
    }
    node
}

pub(crate) fn glb() -> Vec<u8> {
    let deg = std::f64::consts::PI / 180.0;
    let mut glb = Glb::with_capacity(256 * 1024);

    // Textures first: their bytes lead the binary chunk.
    let images = vec![
        png_image(&mut glb, "leaf", &textures::leaf()),
        png_image(&mut glb, "chain link", &textures::chain_link()),
        png_image(&mut glb, "grate", &textures::grate()),
    ];
    let samplers = vec![
        sampler(
            "leaf",
            LINEAR,
            LINEAR_MIPMAP_LINEAR,
            CLAMP_TO_EDGE,
            CLAMP_TO_EDGE,
        ),
        sampler("wire", LINEAR, LINEAR_MIPMAP_LINEAR, REPEAT, REPEAT),
        sampler(
            "grate",
            NEAREST,
            NEAREST_MIPMAP_NEAREST,
            MIRRORED_REPEAT,
            REPEAT,
        ),
    ];
    let textures_json = vec![
        json!({ "name": "leaf", "sampler": 0, "source": 0 }),
        json!({ "name": "chain link", "sampler": 1, "source": 1 }),
        json!({ "name": "grate", "sampler": 2, "source": 2 }),
    ];
    let materials = vec![
        opaque("ground", [0.22, 0.28, 0.12], 0.0, 1.0),
        opaque("bark", [0.23, 0.15, 0.09], 0.0, 0.9),
        masked("leaf", 0, 0.0, 0.7),
        masked("chain link", 1, 0.9, 0.4),
        masked("grate", 2, 0.8, 0.5),
        opaque("metal", [0.45, 0.46, 0.48], 0.9, 0.45),
    ];
    const GROUND: usize = 0;
    const BARK: usize = 1;
    const LEAF: usize = 2;
    const CHAIN_LINK: usize = 3;
    const GRATE: usize = 4;
    const METAL: usize = 5;

    let mut meshes = Vec::new();

    // 0 ground: 20 × 20 m at y = 0.
    let mut ground = Mesh::default();
    ground.quad(
        [
            [-10.0, 0.0, 10.0],
            [10.0, 0.0, 10.0],
            [10.0, 0.0, -10.0],
            [-10.0, 0.0, -10.0],
        ],
        [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]],
    );
    let (attributes, indices) = glb.mesh_accessors(ground, false);
    meshes.push(parts::mesh("ground", attributes, indices, GROUND));

    // 1 trunk and 2 post: one unit box, [-0.5, 0.5] × [0, 1] × [-0.5, 0.5], two materials;
    // nodes scale it.
    let mut unit_box = Mesh::default();
    unit_box.upright_box([0.0; 3], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.5, 0.5], 1.0);
    let (attributes, indices) = glb.mesh_accessors(unit_box, false);
    meshes.push(parts::mesh("trunk", attributes.clone(), indices, BARK));
    meshes.push(parts::mesh("post", attributes, indices, METAL));

    // 3 leaf cards, world space.
    let trees: Vec<Tree> = TREE_SPEC
        .iter()
        .map(
            |&(x, z, trunk_height, trunk_half, crown_radius, yaw)| Tree {
                foot: [x, 0.0, z],
                trunk_height,
                trunk_half,
                crown_radius,
                yaw: yaw * deg,
            },
        )
        .collect();
    let mut rng = Rng::new(SEED);
    let mut cards = Mesh::with_capacity(TREES * CARDS_PER_TREE);
    for tree in &trees {
        tree.crown(&mut cards, CARDS_PER_TREE, &mut rng);
    }
    let (attributes, indices) = glb.mesh_accessors(cards, true);
    meshes.push(parts::mesh("leaf cards", attributes, indices, LEAF));

    // 4 fence: 6 × 2 m, 0.25 m per texture repeat (24 × 8).
    let mut fence = Mesh::default();
    fence.quad(
        [
            [-3.0, 0.05, 0.0],
            [3.0, 0.05, 0.0],
            [3.0, 2.05, 0.0],
            [-3.0, 2.05, 0.0],
        ],
        [[0.0, 8.0], [24.0, 8.0], [24.0, 0.0], [0.0, 0.0]],
    );
    let (attributes, indices) = glb.mesh_accessors(fence, true);
    meshes.push(parts::mesh("fence", attributes, indices, CHAIN_LINK));

    // 5 grate: a 3 × 1.5 m deck 1.2 m up, facing up, 0.5 m per texture repeat (6 × 3).
    let mut deck = Mesh::default();
    deck.quad(
        [
            [-1.5, 1.2, 0.75],
            [1.5, 1.2, 0.75],
            [1.5, 1.2, -0.75],
            [-1.5, 1.2, -0.75],
        ],
        [[0.0, 3.0], [6.0, 3.0], [6.0, 0.0], [0.0, 0.0]],
    );
    let (attributes, indices) = glb.mesh_accessors(deck, true);
    meshes.push(parts::mesh("grate", attributes, indices, GRATE));

    // Nodes.
    let mut nodes = vec![node_trs("ground", Some(0), [0.0; 3], None, None)];
    let mut roots = vec![0];
    for (i, tree) in trees.iter().enumerate() {
        let w = 2.0 * tree.trunk_half;
        roots.push(nodes.len());
        nodes.push(node_trs(
            &format!("trunk {}", i + 1),
            Some(1),
            tree.foot,
            Some(tree.yaw),
            Some([w, tree.trunk_height, w]),
        ));
    }
    roots.push(nodes.len());
    nodes.push(node_trs("leaf cards", Some(3), [0.0; 3], None, None));

    let fence_node = nodes.len();
    roots.push(fence_node);
    nodes.push(node_trs(
        "fence",
        None,
        [-0.5, 0.0, 6.5],
        Some(12.0 * deg),
        None,
    ));
    let mut children = vec![nodes.len()];
    nodes.push(node_trs("fence panel", Some(4), [0.0; 3], None, None));
    for (i, x) in [-3.0, 0.0, 3.0].into_iter().enumerate() {
        children.push(nodes.len());
        nodes.push(node_trs(
            &format!("fence post {}", i + 1),
            Some(2),
            [x, 0.0, 0.0],
            None,
            Some([0.08, 2.2, 0.08]),
        ));
    }
    nodes[fence_node]["children"] = json!(children);

    let grate_node = nodes.len();
    roots.push(grate_node);
    nodes.push(node_trs(
        "grate",
        None,
        [1.0, 0.0, 1.0],
        Some(-20.0 * deg),
        None,
    ));
    let mut children = vec![nodes.len()];
    nodes.push(node_trs("grate deck", Some(5), [0.0; 3], None, None));
    for (i, (x, z)) in [(-1.4, 0.65), (1.4, 0.65), (1.4, -0.65), (-1.4, -0.65)]
        .into_iter()
        .enumerate()
    {
        children.push(nodes.len());
        nodes.push(node_trs(
            &format!("grate post {}", i + 1),
            Some(2),
            [x, 0.0, z],
            None,
            Some([0.06, 1.19, 0.06]),
        ));
    }
    nodes[grate_node]["children"] = json!(children);

    roots.push(nodes.len());
    nodes.push(sun_node());

    let mut root = Map::new();
    root.insert("asset".into(), asset());
    root.insert("extensionsUsed".into(), json!(["KHR_lights_punctual"]));
    root.insert("extensions".into(), lights_extension());
    root.insert("scene".into(), json!(0));
    root.insert(
        "scenes".into(),
        json!([{ "name": "builtin", "nodes": roots }]),
    );
    root.insert("nodes".into(), Value::Array(nodes));
    root.insert("meshes".into(), Value::Array(meshes));
    root.insert("materials".into(), Value::Array(materials));
    root.insert("textures".into(), Value::Array(textures_json));
    root.insert("samplers".into(), Value::Array(samplers));
    root.insert("images".into(), Value::Array(images));
    glb.finish(root)
}
