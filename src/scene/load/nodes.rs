//! Stage 5: the node hierarchy → world matrices; stage 7: lights placed with them.

use glam::{Mat4, Quat, Vec3};

use super::{SceneError, label};
use crate::scene::{Light, LightKind};

/// One node of the scene being drawn, with its world matrix (parents' matrices applied).
pub(super) struct Instance {
    /// The node's index.
    pub node: usize,
    /// Local-to-world matrix.
    pub world: Mat4,
}

/// Every node reached from the scene's roots, in depth-first pre-order (children in file
/// order), with world matrices.
///
/// The roots are those of the default scene (`scene`), else of scene 0, else (a file with no
/// scenes) every node that is no node's child. The whole hierarchy (every node, drawn or not)
/// must be a forest of trees, as glTF requires ([`check_forest`]): a cycle or a node with two
/// parents is a [`SceneError::BadNode`], and so is a node reached twice from the roots and a
/// transform that is not finite. The walk keeps its own stack, so deep hierarchies cannot
/// overflow the thread's stack.
pub(super) fn instances(
    document: &gltf::Document,
    file: &str,
) -> Result<Vec<Instance>, SceneError> {
    let nodes: Vec<gltf::Node> = document.nodes().collect();
    check_forest(&nodes, file)?;
    let roots: Vec<usize> = match document
        .default_scene()
        .or_else(|| document.scenes().next())
    {
        Some(scene) => scene.nodes().map(|n| n.index()).collect(),
        None => {
            let mut is_child = vec![false; nodes.len()];
            for node in &nodes {
                for child in node.children() {
                    if let Some(flag) = is_child.get_mut(child.index()) {
                        *flag = true;
                    }
                }
            }
            (0..nodes.len()).filter(|&n| !is_child[n]).collect()
        }
    };
    let bad = |node: &gltf::Node, reason: &str| SceneError::BadNode {
        file: file.to_owned(),
        node: label("node", node.index(), node.name()),
        reason: reason.to_owned(),
    };
    let mut visited = vec![false; nodes.len()];
    let mut stack: Vec<(usize, Mat4)> = roots.iter().rev().map(|&r| (r, Mat4::IDENTITY)).collect();
    let mut out = Vec::new();
    while let Some((index, parent)) = stack.pop() {
        let Some(node) = nodes.get(index) else {
            continue; // Validation guarantees every node index; nothing to draw otherwise.
        };
        if std::mem::replace(&mut visited[index], true) {
            return Err(bad(
                node,
                "it is reached twice from the scene's roots (a cycle, or a node with two \
                 parents); glTF node hierarchies must be trees",
            ));
        }
        let local = local_matrix(node);
        if !local.is_finite() {
            return Err(bad(
                node,
                "its transform is not finite (or its rotation is zero)",
            ));
        }
        let world = parent * local;
        if !world.is_finite() {
            return Err(bad(node, "its world transform overflows"));
        }
        out.push(Instance { node: index, world });
        let children: Vec<usize> = node.children().map(|c| c.index()).collect();
        stack.extend(children.into_iter().rev().map(|c| (c, world)));
    }
    Ok(out)
}

/// Checks that the nodes form a forest: no node is a child twice (of two parents, or twice of
/// one), and no chain of children leads back to where it started. A cycle is named node by
/// node, from its lowest index: `node 0 "A" → node 1 → node 0 "A"`. Cost: O(nodes + children).
fn check_forest(nodes: &[gltf::Node], file: &str) -> Result<(), SceneError> {
    let name = |i: usize| match nodes.get(i) {
        Some(node) => label("node", i, node.name()),
        None => label("node", i, None),
    };
    let bad = |node: usize, reason: String| SceneError::BadNode {
        file: file.to_owned(),
        node: name(node),
        reason,
    };
    let mut parent: Vec<Option<usize>> = vec![None; nodes.len()];
    for node in nodes {
        for child in node.children() {
            let c = child.index();
            let Some(slot) = parent.get_mut(c) else {
                continue; // Validation guarantees every child index.
            };
            match *slot {
                Some(p) if p == node.index() => {
                    return Err(bad(
                        c,
                        format!(
                            "it is listed twice among the children of {}; glTF node \
                             hierarchies must be trees",
                            name(p)
                        ),
                    ));
                }
                Some(p) => {
                    return Err(bad(
                        c,
                        format!(
                            "it is a child of both {} and {}; glTF node hierarchies must be \
                             trees",
                            name(p),
                            name(node.index())
                        ),
                    ));
                }
                None => *slot = Some(node.index()),
            }
        }
    }
    // Each node has at most one parent, so following parents from any node either ends at a
    // root or runs into a cycle. 0: not seen, 1: on the current path, 2: known to end at a root
    // (or already reported).
    let mut state = vec![0u8; nodes.len()];
    for start in 0..nodes.len() {
        let mut path = Vec::new();
        let mut at = Some(start);
        while let Some(i) = at {
            match state[i] {
                2 => break,
                1 => {
                    let from = path.iter().position(|&p| p == i).unwrap_or(0);
                    // `path[from..]` follows parents; reversed it follows children.
                    let mut cycle: Vec<usize> = path[from..].iter().rev().copied().collect();
                    let lowest = (0..cycle.len()).min_by_key(|&k| cycle[k]).unwrap_or(0);
                    cycle.rotate_left(lowest);
                    let first = cycle[0];
                    let mut names: Vec<String> = cycle.iter().map(|&n| name(n)).collect();
                    names.push(name(first));
                    return Err(bad(
                        first,
                        format!(
                            "its children lead back to it, a cycle: {} (each → a child); glTF \
                             node hierarchies must be trees",
                            names.join(" → ")
                        ),
                    ));
                }
                _ => {
                    state[i] = 1;
                    path.push(i);
                    at = parent[i];
                }
            }
        }
        for i in path {
            state[i] = 2;
        }
    }
    Ok(())
}

/// A node's local matrix: its `matrix`, or `T · R · S` from `translation`, `rotation` (a
/// quaternion `[x, y, z, w]`, normalised here) and `scale`.
fn local_matrix(node: &gltf::Node) -> Mat4 {
    match node.transform() {
        gltf::scene::Transform::Matrix { matrix } => Mat4::from_cols_array_2d(&matrix),
        gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => Mat4::from_scale_rotation_translation(
            Vec3::from(scale),
            Quat::from_array(rotation).normalize(),
            Vec3::from(translation),
        ),
    }
}

/// The `KHR_lights_punctual` lights of the drawn nodes, in world space: a point or spot light
/// sits at the node's origin; directional and spot lights shine along the node's −Z axis
/// (transformed by the world matrix, then normalised). A light whose direction collapses
/// (zero scale) is skipped with a warning.
pub(super) fn lights(
    document: &gltf::Document,
    instances: &[Instance],
    warnings: &mut Vec<String>,
) -> Vec<Light> {
    let nodes: Vec<gltf::Node> = document.nodes().collect();
    let mut out = Vec::new();
    for instance in instances {
        let Some(node) = nodes.get(instance.node) else {
            continue;
        };
        let Some(light) = node.light() else {
            continue;
        };
        let position = instance.world.transform_point3(Vec3::ZERO);
        let direction = instance
            .world
            .transform_vector3(Vec3::NEG_Z)
            .normalize_or_zero();
        let needs_direction = !matches!(light.kind(), gltf::khr_lights_punctual::Kind::Point);
        if needs_direction && direction == Vec3::ZERO {
            warnings.push(format!(
                "{} of {}: its direction is degenerate (zero scale); skipped",
                label("light", light.index(), light.name()),
                label("node", node.index(), node.name()),
            ));
            continue;
        }
        let kind = match light.kind() {
            gltf::khr_lights_punctual::Kind::Directional => LightKind::Directional { direction },
            gltf::khr_lights_punctual::Kind::Point => LightKind::Point { position },
            gltf::khr_lights_punctual::Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => LightKind::Spot {
                position,
                direction,
                inner_cone_angle,
                outer_cone_angle,
            },
        };
        out.push(Light {
            kind,
            color: Vec3::from(light.color()),
            intensity: light.intensity(),
            range: light.range(),
        });
    }
    out
}
