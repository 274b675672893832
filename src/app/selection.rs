//! The one selection every view reads and writes (Rerun's habit): which masked triangle, which
//! barycentric point on it, which subdivision level is shown, and what the pointer is over.
//!
//! A view never keeps its own copy of any of these: the subdivision view writes the point when
//! it is clicked, the tree view reads it to trace the look-up, and hovering a micro-triangle
//! lights the same tree node because both read [`Selection::hovered`].

use crate::micromap::index::Level;

/// Something a view can point at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Item {
    /// A micro-triangle of the selected triangle at the shown level.
    MicroTriangle {
        /// Its bird-curve index at [`Selection::level`].
        index: u32,
    },
    /// A node of the selected triangle's succinct tree.
    TreeNode {
        /// Its depth (0 = the root, the whole triangle).
        depth: u32,
        /// Its position along the curve at that depth: the bird-curve index of the
        /// micro-triangle of level `depth` it covers.
        index: u32,
    },
    /// A pixel of the render view.
    Pixel {
        /// Column, from the left.
        x: u32,
        /// Row, from the top.
        y: u32,
    },
}

impl Item {
    /// The micro-triangle at `level` this item covers or lies in, if it names one on the
    /// selected triangle: a micro-triangle directly, a tree node by its subtree (only when the
    /// node is at least as deep as `level`, or the one micro-triangle it ends up in).
    pub fn micro_triangle_at(self, level: Level) -> Option<u32> {
        match self {
            Item::MicroTriangle { index } => Some(index),
            Item::TreeNode { depth, index } if depth >= level.get() => {
                Some(index >> (2 * (depth - level.get())))
            }
            Item::TreeNode { .. } | Item::Pixel { .. } => None,
        }
    }
}

/// The shared selection.
#[derive(Clone, Debug, PartialEq)]
pub struct Selection {
    /// The selected masked triangle: an index into the bake's `micromaps.entries`.
    pub entry: Option<usize>,
    /// The selected barycentric point `(u, v)` on that triangle (`w = 1 - u - v`).
    pub point: Option<[f32; 2]>,
    /// The subdivision level the subdivision view shows (0..=12); it starts at the
    /// triangle's baked level.
    pub level: Level,
    /// Whether `level` follows the selected triangle's baked level when the triangle changes.
    pub level_follows_bake: bool,
    /// What the pointer was over in the last frame, in whichever view: what views highlight.
    pub hovered: Option<Item>,
    /// What the pointer is over in this frame: views write it with [`Selection::hover`], and
    /// [`Selection::end_frame`] moves it to `hovered`.
    pub next_hovered: Option<Item>,
}

impl Default for Selection {
    fn default() -> Selection {
        Selection {
            entry: None,
            point: None,
            level: Level::new(2).unwrap_or(Level::MAX),
            level_follows_bake: true,
            hovered: None,
            next_hovered: None,
        }
    }
}

impl Selection {
    /// Records that the pointer is over `item` this frame.
    pub fn hover(&mut self, item: Item) {
        self.next_hovered = Some(item);
    }

    /// Ends a frame: this frame's hover becomes what the next frame highlights.
    pub fn end_frame(&mut self) {
        self.hovered = self.next_hovered.take();
    }

    /// Selects entry `entry` whose map is baked at `baked_level`; the shown level follows it
    /// unless the user has picked one.
    pub fn select_entry(&mut self, entry: usize, baked_level: Level) {
        self.entry = Some(entry);
        if self.level_follows_bake {
            self.level = baked_level;
        }
    }
}
