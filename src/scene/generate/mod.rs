//! The project's own scenes, written as glTF 2.0 binary (`.glb`) files: the built-in default
//! scene and Ecosys-like forests of N leaf cards.
//!
//! Every file is generated deterministically: the same bytes on every run and every machine
//! (a fixed pseudo-random generator, a sine and cosine of our own, `f64` arithmetic rounded to
//! `f32` once, JSON with sorted keys and shortest round-trip numbers, PNGs from pure-Rust
//! encoders). `tests/integration/scene_generate.rs` holds the committed `assets/builtin.glb` to
//! [`builtin_glb`] byte for byte; regenerate it with
//! `cargo run -- generate builtin --out assets/builtin.glb`.
//!
//! ## Conventions
//!
//! Y up, metres, counter-clockwise front faces, as glTF says. Each mesh has one primitive
//! (triangles, `POSITION` with `min`/`max`, flat `NORMAL`s, `TEXCOORD_0` on textured meshes,
//! `u16` indices, or `u32` once a mesh has 65535 vertices or more), every buffer view on a
//! 4-byte boundary in the one binary buffer; the JSON chunk is padded with spaces, the BIN
//! chunk with zeros. Textures are PNGs in the binary chunk (`bufferView` images,
//! `image/png`), sRGB colour with straight alpha, row 0 at UV v = 0 (no flip; see
//! [`crate::micromap::alpha`]). Every `MASK` material is double-sided, with
//! `alphaCutoff` 0.5 and `baseColorFactor` alpha 1, so its alpha is the texture's.
//!
//! A **leaf card** is a square quad (2 triangles) carrying the whole leaf texture: a twig
//! enters at the middle of its bottom edge (v = 1), eight teardrop leaves with midribs
//! around it; about half the texels are transparent.
//!
//! ## The built-in scene ([`builtin_glb`], `assets/builtin.glb`)
//!
//! A 20 × 20 m clearing with five small trees, a chain-link fence and a raised grate, lit by
//! a low sun: occluders whose alpha tests decide most shadow and visibility rays.
//!
//! | node | mesh | material | alpha mode | triangles |
//! | --- | --- | --- | --- | ---: |
//! | `ground` | `ground` (20 × 20 m at y = 0) | `ground` | OPAQUE | 2 |
//! | `trunk 1` … `trunk 5` | `trunk` (unit box, scaled 0.22–0.30 × 3.3–4.3 m by the node, turned about Y) | `bark` | OPAQUE | 5 × 12 |
//! | `leaf cards` | `leaf cards` (5 crowns × 64 cards, 1.0–1.75 m squares, world space) | `leaf` | MASK 0.5 | 320 × 2 |
//! | `fence` › `fence panel` | `fence` (6 × 2 m, 24 × 8 texture repeats) | `chain link` | MASK 0.5 | 2 |
//! | `fence` › `fence post 1` … `3` | `post` (the unit box, 0.08 × 2.2 m) | `metal` | OPAQUE | 3 × 12 |
//! | `grate` › `grate deck` | `grate` (3 × 1.5 m, 1.2 m up, 6 × 3 repeats) | `grate` | MASK 0.5 | 2 |
//! | `grate` › `grate post 1` … `4` | `post` (0.06 × 1.19 m) | `metal` | OPAQUE | 4 × 12 |
//! | `sun` | — | — | `KHR_lights_punctual` directional, 3 lux | — |
//!
//! In all [`BUILTIN_TRIANGLES`] = 790 triangles once instances are expanded, of which
//! [`BUILTIN_MASKED_TRIANGLES`] = 644 are `MASK`. The `fence` and `grate` nodes are turned
//! about Y (12° and −20°) and their children placed within them, so a loader must compose
//! transforms; `trunk` and `post` are two meshes sharing one set of accessors.
//!
//! | texture | size | sampler (mag / min, wrap S / T) | content |
//! | --- | --- | --- | --- |
//! | `leaf` | 256 × 256 RGBA | LINEAR / LINEAR_MIPMAP_LINEAR, CLAMP_TO_EDGE / CLAMP_TO_EDGE | the leaf twig; alpha 255 inside, 0 outside, a 2.5-texel linear ramp at every outline, a transparent border ≥ 4 texels |
//! | `chain link` | 128 × 128 RGBA | LINEAR / LINEAR_MIPMAP_LINEAR, REPEAT / REPEAT | seamless diagonal wire mesh, 2 × 2 diamonds per tile, 4.4-texel wires with 1.5-texel ramps |
//! | `grate` | 64 × 64 RGBA | NEAREST / NEAREST_MIPMAP_NEAREST, MIRRORED_REPEAT / REPEAT | 4 × 4 slanted slots per tile, alpha strictly 0 or 255 |
//!
//! Materials, in file order: `ground` (OPAQUE), `bark` (OPAQUE), `leaf` (MASK), `chain link`
//! (MASK), `grate` (MASK), `metal` (OPAQUE). The sun's node is turned 50° below the horizon
//! and 35° about Y; its light travels along the node's −Z, about `(-0.37, -0.77, -0.53)`.
//!
//! ## Forests ([`forest_glb`])
//!
//! `N` leaf cards in crowns of [`FOREST_CARDS_PER_TRUNK`] (the remainder spread one each over
//! the first trees), one box trunk per crown (trees 3–6.5 m tall, crowns 0.86–1.28 m in radius), the trees on a jittered square
//! grid of [`FOREST_CELL_METRES`]-metre cells, so the area grows with `N` and the density
//! stays constant, on a ground quad 3 m wider than the grid on every side; the same sun.
//! Nodes `ground`, `trunks`, `leaf cards` (all world space, one primitive each) and `sun`;
//! materials `ground`, `bark` and `leaf` (the leaf texture and sampler above). The document's
//! `extras` record `cards`, `trunks`, `seed` and `cardsPerTrunk`. See [`forest_counts`] for
//! the triangle counts. About 190 bytes per card: 10⁶ cards make a 190 MB file. Every card
//! carries the one leaf texture whole, so a bake finds at most 4 distinct micromaps (2 UV
//! sets, mirrored or not, × 2 triangles) however many cards there are.
//!
//! ## Varied forests ([`varied_forest_glb`], `generate forest --variety V`)
//!
//! The same trees, trunks, ground, sun and card frames as [`forest_glb`], but the leaves are
//! `V` distinct procedural sprites (1 ≤ `V` ≤ [`MAX_FOREST_VARIETY`]) and each card shows its
//! own part of one, so neighbouring cards bake to different micromaps.
//!
//! **Atlases** ([`ForestAtlases`]). `A` = 1 atlas for one sprite, else `max(2, ⌈V / 64⌉)`,
//! each [`FOREST_ATLAS_SIZE`]² = 2048² RGBA texels cut into 8 × 8 cells of
//! [`FOREST_SPRITE_CELL`]² = 256² (the built-in leaf texture's size, so a whole-cell card has
//! its texel density). Sprite `s` lies in atlas `s mod A`, cell `c = s div A`, cells row by
//! row, 8 to a row; the cells past the last sprite are fully transparent. Each atlas is one
//! image, one texture, and one material `leaf atlas k` (MASK, cutoff 0.5, double-sided, like
//! `leaf`); all share one sampler `leaf atlas` (LINEAR / LINEAR_MIPMAP_LINEAR, CLAMP_TO_EDGE
//! both ways).
//!
//! **Sprites** (`sprites.rs`). A union of tapered stalks and blades (half width
//! `τ^(a/2) (1-τ)^(b/2)` along the blade for one of 8 exponent pairs, optionally with rounded
//! lobes and triangular teeth), with round holes and edge bites cut out; alpha is 255 inside,
//! 0 outside, the built-in leaf's 2.5-texel linear ramp across every outline; transparent
//! texels carry the sprite's mean colour, darkened. Sprite `s` is of family
//! `(s mod A + s div A) mod 5`: a single leaf on a petiole (any profile, often lobed or
//! toothed, 0–3 holes), a leafy twig (3–9 leaves, alternate or opposite), a pinnate compound
//! leaf (2–6 pairs of leaflets), a palmate leaf (3–9 blades fanning out: maples, chestnuts) or
//! a needle spray (a bottle brush, or bundles of 2–5 needles); sizes, angles, counts and
//! colours (greens, one in six autumnal) are drawn from the sprite's own generator, seeded in
//! turn from the forest's seed. Each sprite is scaled and centred to stay
//! [`FOREST_SPRITE_BORDER`] + 2 texels inside its cell: two sprites' outlines are at least 20
//! texels apart, so bilinear filtering never mixes them (nor do mip levels down to 1/8).
//! Only `+ - × ÷ √` and our sine (no `powf`), so the same bits everywhere.
//!
//! **Cards.** Each card draws a sprite uniformly, then a sub-rectangle of its cell: each
//! side 0.5–1 of the cell less a 1-texel margin (254 texels), at a uniformly random place
//! within the margin, all continuous (not snapped to texels); then one of the 8 dihedral turns
//! (0, 90, 180, 270° and each mirrored). Its UVs stay inside the cell, 1 texel clear of its
//! edges, so no card reads another sprite; and as every side covers at least half the cell,
//! every card covers the cell's centre. The card keeps the texels' size: width and length are
//! the rectangle's sides (swapped by a quarter turn) times `size / 256`, `size` the square
//! card's side of the plain forest. The cards of atlas `k` form mesh and node
//! `leaf cards k` (one primitive, material `leaf atlas k`; an atlas no card uses has none).
//! The document's `extras` add `variety`, `atlases`, `atlasSize` (2048) and `spriteCell`
//! (256).
//!
//! **Sizes and costs.** The atlases are drawn once, O(their texels) and in parallel, and
//! stored as PNGs compressed with `fdeflate` (`CompressionType::Fast`, deterministic): about
//! 1.6 MB per full atlas of 64 sprites. `Best` saved 9 % of their bytes at 3.6 times the time
//! (V = 256: 6.10 MB in 3.4 s against 6.68 MB in 0.95 s), so it is not used. The cards cost
//! what they cost in the plain forest, about 190 bytes each. Measured with
//! `/usr/bin/time -v ommscope generate forest --cards N --variety V --out DIR` (release build,
//! the project's 2-core Xeon):
//!
//! | cards | V | atlases | file | time | peak RSS |
//! | ---: | ---: | ---: | ---: | ---: | ---: |
//! | 10⁴ | 16 | 2 | 2.1 MB | 0.05 s | 42 MB |
//! | 10⁴ | 256 | 4 | 6.7 MB | 0.46 s | 63 MB |
//! | 10⁶ | 256 | 4 | 193 MB | 1.8 s | 431 MB |
//! | 10⁴ | 4096 | 64 | 82 MB | 7.9 s | 253 MB |
//! | 10⁶ | plain | — | 188 MB | 1.5 s | 376 MB |
//!
//! Reading one back costs more than writing it: each atlas decodes to 16 MB of RGBA and an
//! exact bake prepares about 21 bytes per texel (88 MB per atlas). The maps really differ:
//! `ommscope stats` at `--level 5` finds 19 995 unique maps for the 19 995 non-uniform
//! triangles of 10⁴ cards with V = 256 (5.1 MB of raw maps), and 4 for the plain forest of
//! 10⁴ cards (1 KB).

mod builtin;
mod forest;
mod glb;
pub mod known_answer;
mod math;
mod mesh;
mod parts;
mod sprites;
mod textures;
mod tree;

/// Triangles in the built-in scene, every instance expanded (see the module's table).
pub const BUILTIN_TRIANGLES: usize = 790;

/// Triangles of the built-in scene under `MASK` materials: 320 leaf cards (640), the fence
/// panel (2) and the grate deck (2).
pub const BUILTIN_MASKED_TRIANGLES: usize = 644;

/// Leaf cards in the built-in scene (5 crowns of 64).
pub const BUILTIN_LEAF_CARDS: usize = builtin::TREES * builtin::CARDS_PER_TREE;

/// Leaf cards per trunk in a forest.
pub const FOREST_CARDS_PER_TRUNK: usize = 20;

/// Side of a forest's grid cell, metres: one tree per cell, so a forest of `N` cards covers
/// about `(N / 20) · 4.5²` m².
pub const FOREST_CELL_METRES: f64 = 4.5;

/// The most cards [`forest_glb`] accepts: 10⁷ cards make a file of about 1.9 GB (a `.glb`
/// must stay under 4 GiB) and take about twice that in memory while being written.
pub const MAX_FOREST_CARDS: usize = 10_000_000;

/// The most distinct leaf sprites a varied forest ([`varied_forest_glb`]) may have: 64
/// atlases of 2048² texels (a 4096-sprite forest decodes to 1 GiB of RGBA, and an exact bake
/// prepares about 21 bytes per texel, 5.6 GB).
pub const MAX_FOREST_VARIETY: usize = 4096;

/// Side of every leaf atlas of a varied forest, texels.
pub const FOREST_ATLAS_SIZE: u32 = 2048;

/// Side of a sprite's cell in a leaf atlas, texels: 8 × 8 cells per atlas.
pub const FOREST_SPRITE_CELL: u32 = 256;

/// Sprite cells per leaf atlas.
pub const FOREST_CELLS_PER_ATLAS: usize =
    ((FOREST_ATLAS_SIZE / FOREST_SPRITE_CELL) * (FOREST_ATLAS_SIZE / FOREST_SPRITE_CELL)) as usize;

/// Fully transparent texels around each sprite inside its cell (on every side).
pub const FOREST_SPRITE_BORDER: u32 = sprites::BORDER;

/// The names of the sprite families (see [`ForestAtlases::family`]).
pub const FOREST_SPRITE_FAMILIES: [&str; 5] = sprites::FAMILIES;

/// A forest that cannot be made from the arguments given.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ForestError {
    /// More cards than [`MAX_FOREST_CARDS`].
    #[error("a forest holds at most {MAX_FOREST_CARDS} cards, not {0}")]
    TooManyCards(usize),
    /// A variety outside `1..=`[`MAX_FOREST_VARIETY`].
    #[error("a varied forest has 1 to {MAX_FOREST_VARIETY} distinct leaf sprites, not {0}")]
    Variety(usize),
}

/// How a varied forest's sprites are packed into its leaf atlases (the rule in the module
/// docs, "Varied forests").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ForestAtlases {
    /// Distinct sprites.
    pub variety: usize,
    /// Atlases, each [`FOREST_ATLAS_SIZE`]² texels: 1 for one sprite, else
    /// `max(2, ceil(variety / 64))`.
    pub atlases: usize,
}

impl ForestAtlases {
    /// The packing of `variety` sprites.
    ///
    /// # Errors
    ///
    /// [`ForestError::Variety`] outside `1..=`[`MAX_FOREST_VARIETY`].
    pub fn new(variety: usize) -> Result<ForestAtlases, ForestError> {
        if !(1..=MAX_FOREST_VARIETY).contains(&variety) {
            return Err(ForestError::Variety(variety));
        }
        let atlases = if variety == 1 {
            1
        } else {
            variety.div_ceil(FOREST_CELLS_PER_ATLAS).max(2)
        };
        Ok(ForestAtlases { variety, atlases })
    }

    /// The atlas holding sprite `sprite` (`sprite mod atlases`) and the top-left texel of its
    /// cell (cell `sprite div atlases`, row by row, 8 to a row).
    pub fn cell(&self, sprite: usize) -> (usize, [u32; 2]) {
        let per_row = (FOREST_ATLAS_SIZE / FOREST_SPRITE_CELL) as usize;
        let c = sprite / self.atlases;
        let (x, y) = (c % per_row, c / per_row);
        (
            sprite % self.atlases,
            [x as u32 * FOREST_SPRITE_CELL, y as u32 * FOREST_SPRITE_CELL],
        )
    }

    /// The family of sprite `sprite` (an index into [`FOREST_SPRITE_FAMILIES`]): `(atlas +
    /// cell) mod 5`: each atlas cycles through the families cell by cell, and each family
    /// spreads over all the atlases.
    pub fn family(&self, sprite: usize) -> usize {
        (sprite % self.atlases + sprite / self.atlases) % FOREST_SPRITE_FAMILIES.len()
    }

    /// Sprites in atlas `atlas`: `ceil((variety - atlas) / atlases)`.
    pub fn sprites_in(&self, atlas: usize) -> usize {
        self.variety.saturating_sub(atlas).div_ceil(self.atlases)
    }
}

/// The built-in default scene as a `.glb` file (about 85 KB; contents in the module docs),
/// generated afresh. Same bytes on every run and machine; equal to [`builtin_glb_bytes`].
pub fn builtin_glb() -> Vec<u8> {
    builtin::glb()
}

/// The committed `assets/builtin.glb`, compiled in: what the app and every command open for
/// the scene name `builtin`. A test keeps it equal to [`builtin_glb`].
pub fn builtin_glb_bytes() -> &'static [u8] {
    include_bytes!("../../../assets/builtin.glb")
}

/// Sizes of a forest of a given number of cards.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ForestCounts {
    /// Leaf cards (each a quad of 2 `MASK` triangles).
    pub cards: usize,
    /// Trees, each one box trunk of 12 `OPAQUE` triangles: `ceil(cards / 20)`.
    pub trunks: usize,
    /// All triangles: `2 · cards + 12 · trunks + 2` (the ground).
    pub triangles: usize,
    /// Triangles under the `MASK` leaf material: `2 · cards`.
    pub masked_triangles: usize,
}

/// The sizes [`forest_glb`] gives for `cards` cards.
pub fn forest_counts(cards: usize) -> ForestCounts {
    let trunks = cards.div_ceil(FOREST_CARDS_PER_TRUNK);
    ForestCounts {
        cards,
        trunks,
        triangles: 2 * cards + 12 * trunks + 2,
        masked_triangles: 2 * cards,
    }
}

/// A forest of `cards` leaf cards as a `.glb` file (contents in the module docs), laid out by
/// `seed`: the same bytes for the same arguments on every machine, a different forest for
/// another seed. Zero cards give the ground and the sun alone. Linear in `cards`: in an
/// optimised build 10⁶ cards (2.6 M triangles, a 188 MB file) take about a second, written
/// to disk, and under 0.4 GB of memory.
///
/// # Panics
///
/// When `cards` exceeds [`MAX_FOREST_CARDS`].
pub fn forest_glb(cards: usize, seed: u64) -> Vec<u8> {
    assert!(
        cards <= MAX_FOREST_CARDS,
        "a forest holds at most {MAX_FOREST_CARDS} cards, not {cards}"
    );
    forest::glb(cards, seed, None)
}

/// A varied forest: [`forest_glb`]'s layout of `cards` cards, whose leaves are `variety`
/// distinct procedural sprites in several 2048² atlases, each card a random sub-rectangle of
/// one sprite's cell under one of the 8 dihedral turns (contents in the module docs, "Varied
/// forests"). The same bytes for the same arguments on every machine; another seed gives
/// other sprites and another layout. Linear in `cards` and in the atlases' texels: in an
/// optimised build 10⁶ cards with `variety` 256 (4 atlases, a 193 MB file) take about 2 s,
/// written to disk, and 0.43 GB of memory.
///
/// # Errors
///
/// [`ForestError`] when `cards` exceeds [`MAX_FOREST_CARDS`] or `variety` is outside
/// `1..=`[`MAX_FOREST_VARIETY`].
pub fn varied_forest_glb(cards: usize, variety: usize, seed: u64) -> Result<Vec<u8>, ForestError> {
    if cards > MAX_FOREST_CARDS {
        return Err(ForestError::TooManyCards(cards));
    }
    let layout = ForestAtlases::new(variety)?;
    Ok(forest::glb(cards, seed, Some(layout)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atlases_follow_the_packing_rule() {
        let atlases = |v| ForestAtlases::new(v).unwrap().atlases;
        assert_eq!(atlases(1), 1);
        assert_eq!(atlases(2), 2);
        assert_eq!(atlases(128), 2);
        assert_eq!(atlases(129), 3);
        assert_eq!(atlases(4096), 64);
        assert_eq!(ForestAtlases::new(0), Err(ForestError::Variety(0)));
        assert_eq!(
            ForestAtlases::new(MAX_FOREST_VARIETY + 1),
            Err(ForestError::Variety(MAX_FOREST_VARIETY + 1))
        );
        assert!(
            ForestError::Variety(0).to_string().contains("1 to 4096"),
            "{}",
            ForestError::Variety(0)
        );
    }

    #[test]
    fn every_sprite_has_its_own_cell_and_every_atlas_its_sprites_and_families() {
        for variety in 1..=MAX_FOREST_VARIETY {
            let layout = ForestAtlases::new(variety).unwrap();
            let mut cells = std::collections::HashSet::new();
            let mut families = vec![std::collections::HashSet::new(); layout.atlases];
            for sprite in 0..variety {
                let (atlas, origin) = layout.cell(sprite);
                assert!(atlas < layout.atlases);
                assert!(origin[0] + FOREST_SPRITE_CELL <= FOREST_ATLAS_SIZE);
                assert!(origin[1] + FOREST_SPRITE_CELL <= FOREST_ATLAS_SIZE);
                assert!(
                    cells.insert((atlas, origin)),
                    "{variety}: sprite {sprite} shares"
                );
                families[atlas].insert(layout.family(sprite));
            }
            for (atlas, families) in families.iter().enumerate() {
                let n = layout.sprites_in(atlas);
                assert!(
                    (1..=FOREST_CELLS_PER_ATLAS).contains(&n),
                    "{variety}: atlas {atlas}"
                );
                assert_eq!(families.len(), n.min(5), "{variety}: atlas {atlas}");
            }
            let total: usize = (0..layout.atlases).map(|a| layout.sprites_in(a)).sum();
            assert_eq!(total, variety);
        }
    }

    #[test]
    fn varied_forests_refuse_bad_arguments() {
        assert_eq!(varied_forest_glb(10, 0, 1), Err(ForestError::Variety(0)));
        assert_eq!(
            varied_forest_glb(MAX_FOREST_CARDS + 1, 4, 1),
            Err(ForestError::TooManyCards(MAX_FOREST_CARDS + 1))
        );
    }
}
