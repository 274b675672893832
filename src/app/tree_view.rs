//! The succinct tree view: the selected triangle's map in the talk's layout
//! ([`crate::micromap::succinct::Talk`]): the tree drawn in layers (coloured by state, the
//! look-up's path highlighted), its bits as a strip (node bits and value bits apart, byte
//! boundaries marked), its size against the raw array, and the look-up of the selected point
//! one step at a time: each step's `t`, `d`, child digit and the bits its bitscan reads.

use std::collections::{HashMap, HashSet};
use std::sync::Arc;

use egui::{Color32, Pos2, Rect, Sense, Stroke, vec2};

use super::ViewerContext;
use super::palette;
use super::selection::Item;
use crate::micromap::index::Level;
use crate::micromap::micromaps::OmmIndex;
use crate::micromap::state::OpacityState;
use crate::micromap::succinct::{OpacityTree, Talk, Trace};

/// Trees with at most this many nodes are drawn whole; larger ones show the look-up's path
/// and the siblings along it.
pub const FULL_DRAWING_NODES: usize = 341;

/// Bits per row of the strip.
const STRIP_BITS_PER_ROW: usize = 64;

/// One node of the tree, in preorder (its position is its node bit `t`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TreeNode {
    /// Depth, 0 = root.
    pub depth: u32,
    /// Bird-curve index of the node's micro-triangle at its depth.
    pub index: u32,
    /// Internal (node bit 1) or leaf.
    pub internal: bool,
    /// A leaf's state.
    pub state: Option<OpacityState>,
    /// An internal node's children's node bits.
    pub children: [usize; 4],
}

/// A built tree with its nodes listed.
#[derive(Debug)]
pub struct TreeModel {
    /// The talk's tree.
    pub talk: Talk,
    /// Its nodes, preorder.
    pub nodes: Vec<TreeNode>,
}

impl TreeModel {
    /// Builds the talk's tree of `states` and lists its nodes.
    pub fn build(
        states: &[OpacityState],
        level: Level,
        format: crate::micromap::state::Format,
    ) -> Result<TreeModel, String> {
        let talk = Talk::build(states, level, format).map_err(|e| e.to_string())?;
        let nodes = list_nodes(&talk);
        Ok(TreeModel { talk, nodes })
    }
}

/// The nodes of a talk tree in preorder, parsed from its node bits.
pub fn list_nodes(talk: &Talk) -> Vec<TreeNode> {
    let len = talk.tree_len();
    let mut nodes: Vec<TreeNode> = Vec::with_capacity(len);
    // Open internal nodes: (node bit, children seen).
    let mut stack: Vec<(usize, usize)> = Vec::new();
    let mut leaf = 0;
    for t in 0..len {
        let (depth, index) = match stack.last_mut() {
            None => (0, 0),
            Some((parent, k)) => {
                let p = &mut nodes[*parent];
                p.children[*k] = t;
                *k += 1;
                (p.depth + 1, p.index * 4 + *k as u32 - 1)
            }
        };
        let internal = talk.tree_bit(t);
        let state = (!internal).then(|| talk.opacity_value(leaf));
        nodes.push(TreeNode {
            depth,
            index,
            internal,
            state,
            children: [0; 4],
        });
        if internal {
            stack.push((t, 0));
        } else {
            leaf += 1;
            while stack.last().is_some_and(|&(_, k)| k == 4) {
                stack.pop();
            }
        }
    }
    nodes
}

/// Which tree the cache holds: the bake ([`crate::scene::bake::Bake::id`]) and the entry.
type TreeKey = (u64, usize);

/// The view's state: the tree of the selected triangle and where the stepping stands.
#[derive(Debug, Default)]
pub struct TreeView {
    tree: Option<(TreeKey, Result<Arc<TreeModel>, String>)>,
    /// Steps of the look-up shown: 0 = at the root, `steps + 1` = the value read.
    pub position: usize,
    /// The point the stepping belongs to (it restarts when the point changes).
    stepped_point: Option<[f32; 2]>,
}

impl TreeView {
    /// Draws the view.
    pub fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut ViewerContext<'_>) {
        let TreeView {
            tree,
            position,
            stepped_point,
        } = self;
        let Some(bake) = ctx.bake else {
            ui.label("No bake yet: the tree appears when the scene is baked.");
            return;
        };
        let Some(entry_index) = ctx.selection.entry else {
            ui.label("This scene has no masked triangles.");
            return;
        };
        let Some(entry) = bake.micromaps.entries.get(entry_index).copied() else {
            return;
        };
        let map = match entry.index {
            OmmIndex::Special(s) => {
                ui.heading("Succinct tree (talk layout)");
                ui.label(format!(
                    "Entry {entry_index} is a special index ({}, value {}): the whole triangle \
                     is one state, so it needs no map at all. As a talk tree it would be one \
                     leaf: 1 node bit and one value.",
                    s.0,
                    s.value()
                ));
                return;
            }
            OmmIndex::Map(m) => match bake.micromaps.maps.get(m as usize) {
                Some(map) => map,
                None => return,
            },
        };
        let key = (bake.id, entry_index);
        if tree.as_ref().is_none_or(|(k, _)| *k != key) {
            let built = TreeModel::build(&map.states(), map.level(), map.format()).map(Arc::new);
            *tree = Some((key, built));
            *position = 0;
        }
        let model = match tree.as_ref().map(|(_, t)| t) {
            Some(Ok(model)) => model.clone(),
            Some(Err(e)) => {
                ui.colored_label(
                    ui.visuals().error_fg_color,
                    format!("tree build failed: {e}"),
                );
                return;
            }
            None => return,
        };
        let talk = &model.talk;
        let level = talk.level();

        ui.heading("Succinct tree (talk layout)");
        let stats = talk.validate().ok();
        let raw_bits = level.micro_triangle_count() as u64 * talk.format().bits_per_state() as u64;
        let value_bits = talk.bits() - talk.tree_len() as u64;
        ui.label(format!(
            "level {level}, {} nodes ({} internal, {} leaves{}): {} bits = {} node + {} value; \
             raw {} bits: {:.1} % of raw",
            model.nodes.len(),
            model.nodes.iter().filter(|n| n.internal).count(),
            model.nodes.iter().filter(|n| !n.internal).count(),
            stats
                .map(|s| format!(", depth {}", s.depth))
                .unwrap_or_default(),
            talk.bits(),
            talk.tree_len(),
            value_bits,
            raw_bits,
            100.0 * talk.bits() as f64 / raw_bits.max(1) as f64
        ));

        // The look-up of the selected point.
        let point = ctx.selection.point;
        if *stepped_point != point {
            *stepped_point = point;
            *position = 0;
        }
        let trace = match point {
            Some([u, v]) => match talk.trace(u, v) {
                Ok(trace) => Some(trace),
                Err(e) => {
                    ui.colored_label(ui.visuals().error_fg_color, e.to_string());
                    None
                }
            },
            None => {
                ui.label("Pick a point in the subdivision view to trace its look-up.");
                None
            }
        };
        if let Some(trace) = &trace {
            let last = trace.steps.len() + 1;
            *position = (*position).min(last);
            ui.horizontal(|ui| {
                if ui
                    .add_enabled(*position > 0, egui::Button::new("restart"))
                    .clicked()
                {
                    *position = 0;
                }
                if ui
                    .add_enabled(*position > 0, egui::Button::new("< back"))
                    .clicked()
                {
                    *position -= 1;
                }
                if ui
                    .add_enabled(*position < last, egui::Button::new("forward >"))
                    .clicked()
                {
                    *position += 1;
                }
                if ui
                    .add_enabled(*position < last, egui::Button::new("run to end >>"))
                    .clicked()
                {
                    *position = last;
                }
                ui.label(format!("step {} of {last}", *position));
            });
            step_text(ui, trace, *position);
        }
        ui.separator();

        let highlight = Highlight::new(trace.as_ref(), *position);
        let hovered = ctx.selection.hovered;
        let shown_level = ctx.selection.level;
        let avail = ui.available_height();
        let drawing_height = (avail * 0.55).clamp(120.0, 420.0);
        ui.allocate_ui(vec2(ui.available_width(), drawing_height), |ui| {
            if let Some(item) = draw_tree(ui, &model, &highlight, hovered, shown_level) {
                ctx.selection.hover(item);
            }
        });
        ui.separator();
        ui.horizontal_wrapped(|ui| {
            palette::swatch(ui, palette::NODE_INTERNAL, "node bit 1 (internal)");
            palette::swatch(ui, palette::NODE_LEAF, "node bit 0 (leaf)");
            ui.label("value bits in their state's colour;");
            palette::swatch(ui, palette::READ, "read by this step");
        });
        bit_strip(ui, talk, &highlight);
    }
}

/// What the current step highlights.
#[derive(Debug, Default)]
struct Highlight {
    /// Node bits on the path so far (the root, then each step's child).
    path: Vec<usize>,
    /// Bits the current step read.
    reads: Vec<u64>,
    /// Bits earlier steps read.
    earlier: Vec<u64>,
    /// The current node bit `t`.
    t: Option<u64>,
    /// The value bits, once the leaf is read: `(position, width)`.
    value: Option<(u64, u32)>,
}

impl Highlight {
    fn new(trace: Option<&Trace>, position: usize) -> Highlight {
        let Some(trace) = trace else {
            return Highlight::default();
        };
        let n = trace.steps.len();
        let mut h = Highlight {
            path: vec![0],
            t: Some(0),
            ..Highlight::default()
        };
        for (k, step) in trace.steps.iter().take(position.min(n)).enumerate() {
            let reads = step.reads.iter().map(|r| r.position);
            if k + 1 == position {
                h.reads.extend(reads);
                // The internal node's own bit was read to decide to step.
                h.reads.push(step.t);
            } else {
                h.earlier.extend(reads);
                h.earlier.push(step.t);
            }
            h.path.push(step.t_after as usize);
            h.t = Some(step.t_after);
        }
        if position > n {
            if let Some(p) = trace.leaf.node_bit {
                h.reads.push(p);
            }
            h.value = Some((trace.leaf.value_position, trace.leaf.value_width));
        }
        h
    }
}

/// The text of the step at `position`.
fn step_text(ui: &mut egui::Ui, trace: &Trace, position: usize) {
    let n = trace.steps.len();
    ui.label(format!(
        "look-up of micro-triangle {} (digits followed from the root)",
        trace.index
    ));
    if position == 0 {
        ui.label("at the root: t = 0, d = 0; node bit 0 says whether the root is internal");
    } else if position <= n {
        let s = &trace.steps[position - 1];
        let reads: Vec<String> = s
            .reads
            .iter()
            .map(|r| format!("{}:{}", r.position, r.value))
            .collect();
        ui.label(format!(
            "step {position}: depth {}, t = {}, d = {}, child digit {}",
            s.depth, s.t, s.d, s.digit
        ));
        ui.label(format!(
            "bitscan read {} bits{}{} -> t = {}, d = {}",
            s.reads.len(),
            if reads.is_empty() { "" } else { ": " },
            reads.join(" "),
            s.t_after,
            s.d_after
        ));
    } else {
        let leaf = &trace.leaf;
        ui.label(format!(
            "leaf at depth {}, node bit {}: value d = {} at bit {} ({} bits)",
            leaf.depth,
            leaf.node_bit
                .map(|p| p.to_string())
                .unwrap_or_else(|| "-".to_owned()),
            leaf.value_index,
            leaf.value_position,
            leaf.value_width
        ));
    }
    if position > n {
        ui.label(
            egui::RichText::new(format!("result: {}", trace.state()))
                .strong()
                .color(palette::state_color(trace.state())),
        );
    }
}

/// Draws the tree; returns the node under the pointer.
fn draw_tree(
    ui: &mut egui::Ui,
    model: &TreeModel,
    highlight: &Highlight,
    hovered: Option<Item>,
    shown_level: Level,
) -> Option<Item> {
    let size = ui.available_size().max(vec2(100.0, 80.0));
    let (response, painter) = ui.allocate_painter(size, Sense::hover());
    let rect = response.rect;
    painter.rect_filled(rect, 4.0, Color32::from_gray(22));
    let nodes = &model.nodes;
    // Which nodes to draw, and their rows.
    let shown: Vec<usize> = if nodes.len() <= FULL_DRAWING_NODES {
        (0..nodes.len()).collect()
    } else {
        let mut v = vec![0];
        for &t in &highlight.path {
            if let Some(n) = nodes.get(t)
                && n.internal
            {
                v.extend(n.children);
            }
        }
        if highlight.path.len() <= 1
            && let Some(root) = nodes.first().filter(|n| n.internal)
        {
            v.extend(root.children);
        }
        v.sort_unstable();
        v.dedup();
        v
    };
    let depth = shown
        .iter()
        .filter_map(|&t| nodes.get(t))
        .map(|n| n.depth)
        .max()
        .unwrap_or(0);
    let rows = depth as usize + 1;
    let mut per_row: Vec<Vec<usize>> = vec![Vec::new(); rows];
    for &t in &shown {
        if let Some(n) = nodes.get(t) {
            per_row[n.depth as usize].push(t);
        }
    }
    let row_h = (rect.height() - 20.0) / rows as f32;
    let mut pos: HashMap<usize, Pos2> = HashMap::new();
    let y_of = |d: u32| rect.top() + 10.0 + row_h * (d as f32 + 0.5);
    if shown.len() == nodes.len() {
        // The whole tree: leaves side by side in preorder, a parent above its children.
        let leaves = nodes.iter().filter(|n| !n.internal).count().max(1);
        let mut rank = 0;
        let mut x = vec![0.0f32; nodes.len()];
        for (t, n) in nodes.iter().enumerate() {
            if !n.internal {
                x[t] = rect.left() + rect.width() * (rank as f32 + 0.5) / leaves as f32;
                rank += 1;
            }
        }
        for t in (0..nodes.len()).rev() {
            let n = &nodes[t];
            if n.internal {
                x[t] = 0.5 * (x[n.children[0]] + x[n.children[3]]);
            }
            pos.insert(t, Pos2::new(x[t], y_of(n.depth)));
        }
    } else {
        for (d, row) in per_row.iter().enumerate() {
            for (k, &t) in row.iter().enumerate() {
                let x = rect.left() + rect.width() * (k as f32 + 0.5) / row.len() as f32;
                pos.insert(t, Pos2::new(x, y_of(d as u32)));
            }
        }
    }
    let radius = (row_h * 0.3)
        .min(rect.width() / (2.5 * per_row.iter().map(Vec::len).max().unwrap_or(1) as f32))
        .clamp(2.0, 12.0);
    let on_path = |t: usize| highlight.path.contains(&t);
    // Edges.
    for &t in &shown {
        let (Some(n), Some(p)) = (nodes.get(t), pos.get(&t)) else {
            continue;
        };
        if !n.internal {
            continue;
        }
        for c in n.children {
            if let Some(q) = pos.get(&c) {
                let stroke = if on_path(t) && on_path(c) {
                    Stroke::new(2.5, palette::READ)
                } else {
                    Stroke::new(1.0, Color32::from_gray(110))
                };
                painter.line_segment([*p, *q], stroke);
            }
        }
    }
    // Nodes.
    let pointer = response.hover_pos();
    let mut hovered_node = None;
    let hovered_micro = hovered.and_then(|h| h.micro_triangle_at(shown_level));
    for &t in &shown {
        let (Some(n), Some(p)) = (nodes.get(t), pos.get(&t)) else {
            continue;
        };
        let fill = match n.state {
            Some(s) => palette::state_color(s),
            None => palette::NODE_INTERNAL,
        };
        painter.circle_filled(*p, radius, fill);
        let covers_hovered = hovered_micro.is_some_and(|m| {
            n.depth <= shown_level.get() && m >> (2 * (shown_level.get() - n.depth)) == n.index
        }) || hovered
            == Some(Item::TreeNode {
                depth: n.depth,
                index: n.index,
            });
        if covers_hovered {
            painter.circle_stroke(*p, radius + 2.0, Stroke::new(2.0, palette::HOVERED));
        }
        if on_path(t) {
            painter.circle_stroke(*p, radius + 1.0, Stroke::new(2.0, palette::SELECTED));
        }
        if radius >= 9.0 {
            painter.text(
                *p,
                egui::Align2::CENTER_CENTER,
                t.to_string(),
                egui::FontId::monospace(radius * 0.9),
                Color32::WHITE,
            );
        }
        if pointer.is_some_and(|q| q.distance(*p) <= radius + 2.0) {
            hovered_node = Some(Item::TreeNode {
                depth: n.depth,
                index: n.index,
            });
            response.clone().on_hover_text(format!(
                "node bit {t}: depth {}, index {} at its depth, {}",
                n.depth,
                n.index,
                match n.state {
                    Some(s) => format!("leaf, {s}"),
                    None => "internal".to_owned(),
                }
            ));
        }
    }
    if nodes.len() > FULL_DRAWING_NODES {
        painter.text(
            rect.left_top() + vec2(6.0, 4.0),
            egui::Align2::LEFT_TOP,
            format!(
                "{} nodes: showing the look-up's path and its siblings",
                nodes.len()
            ),
            egui::FontId::proportional(11.0),
            Color32::from_gray(180),
        );
    }
    hovered_node
}

/// The serialized bits, 64 per row, node bits then values, bytes marked.
fn bit_strip(ui: &mut egui::Ui, talk: &Talk, highlight: &Highlight) {
    let bits = talk.to_bits();
    let total = bits.len();
    let tree_len = talk.tree_len();
    let b = talk.format().bits_per_state() as usize;
    let rows = total.div_ceil(STRIP_BITS_PER_ROW);
    let cell = 11.0;
    let gap = 3.0;
    let row_h = cell + 3.0;
    let label_w = 56.0;
    let focus_row = highlight
        .reads
        .first()
        .copied()
        .or(highlight.value.map(|(p, _)| p))
        .map(|p| p as usize / STRIP_BITS_PER_ROW);
    ui.label(format!(
        "bits: {total} ({tree_len} node bits, then {} values of {b} bit{})",
        (total - tree_len) / b.max(1),
        if b == 1 { "" } else { "s" }
    ));
    let read: HashSet<u64> = highlight.reads.iter().copied().collect();
    let earlier: HashSet<u64> = highlight.earlier.iter().copied().collect();
    egui::ScrollArea::vertical()
        .id_salt("bit_strip")
        .auto_shrink([false, true])
        .show_rows(ui, row_h, rows, |ui, range| {
            for row in range {
                let width = label_w + STRIP_BITS_PER_ROW as f32 * cell + 8.0 * gap;
                let (rect, _) = ui.allocate_exact_size(vec2(width, row_h), Sense::hover());
                let painter = ui.painter_at(rect);
                painter.text(
                    rect.left_center(),
                    egui::Align2::LEFT_CENTER,
                    format!("{:>6}", row * STRIP_BITS_PER_ROW),
                    egui::FontId::monospace(10.0),
                    Color32::from_gray(150),
                );
                if Some(row) == focus_row {
                    painter.rect_stroke(
                        rect,
                        0.0,
                        Stroke::new(1.0, Color32::from_gray(90)),
                        egui::StrokeKind::Inside,
                    );
                }
                for k in 0..STRIP_BITS_PER_ROW {
                    let pos = row * STRIP_BITS_PER_ROW + k;
                    if pos >= total {
                        break;
                    }
                    let bit = bits.get(pos).unwrap_or(false);
                    let x = rect.left() + label_w + k as f32 * cell + (k / 8) as f32 * gap;
                    let r =
                        Rect::from_min_size(Pos2::new(x, rect.top() + 1.0), vec2(cell - 1.0, cell));
                    let fill = if pos < tree_len {
                        if bit {
                            palette::NODE_INTERNAL
                        } else {
                            palette::NODE_LEAF
                        }
                    } else {
                        let v = (pos - tree_len) / b.max(1);
                        let state = talk.opacity_value(v);
                        palette::state_color(state)
                    };
                    painter.rect_filled(r, 1.0, fill);
                    let is_value_read = highlight
                        .value
                        .is_some_and(|(p, w)| pos as u64 >= p && (pos as u64) < p + w as u64);
                    if read.contains(&(pos as u64)) || is_value_read {
                        painter.rect_stroke(
                            r,
                            1.0,
                            Stroke::new(2.0, palette::READ),
                            egui::StrokeKind::Inside,
                        );
                    } else if earlier.contains(&(pos as u64)) {
                        painter.rect_stroke(
                            r,
                            1.0,
                            Stroke::new(1.0, Color32::from_gray(230)),
                            egui::StrokeKind::Inside,
                        );
                    }
                    if highlight.t == Some(pos as u64) {
                        painter.circle_filled(
                            r.center_bottom() + vec2(0.0, -1.0),
                            1.5,
                            Color32::WHITE,
                        );
                    }
                    painter.text(
                        r.center(),
                        egui::Align2::CENTER_CENTER,
                        if bit { "1" } else { "0" },
                        egui::FontId::monospace(8.5),
                        if (pos < tree_len && bit)
                            || fill == palette::state_color(OpacityState::Transparent)
                        {
                            Color32::WHITE
                        } else {
                            Color32::BLACK
                        },
                    );
                }
            }
        });
}
