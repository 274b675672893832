//! The alpha-test methods a frame can be rendered with.
//!
//! | method | any-hit of a `MASK` triangle reads | exact? |
//! | --- | --- | --- |
//! | `opaque` | nothing: masked triangles are traced as opaque | no (the reference for "no alpha test") |
//! | `texture` | the premultiplied f32 alpha texels, filtered as the sampler says | the reference |
//! | `bitmask` | 1 bit per texel (`alpha >= cutoff`), nearest texel | no (nearest instead of bilinear) |
//! | `raw2` | the hit micro-triangle's 1-bit state in the packed Vulkan map | no (the bake's majority side) |
//! | `raw4` | its 2-bit state; unknown states fall back to the texture test | yes |
//! | `tree2` | the 1-bit state in the talk's succinct tree (preorder, bitscan look-up) | as `raw2` |
//! | `tree4` | the 2-bit state in the talk's tree; unknown states fall back to the texture test | yes |
//! | `tree2-lo`, `tree4-lo` | the same in the level-order tree (rank directory, look-up bounded by the depth) | as `tree2`, `tree4` |
//! | `tree2-cr`, `tree4-cr` | the same in the child-rank tree (one 32-bit record per internal node, top table) | as `tree2`, `tree4` |
//! | `fast-build`, `fast-trace` | hardware micromaps (`VK_EXT_opacity_micromap`) | never faked: wgpu has no such API |
//!
//! The tree methods answer exactly what `raw2`/`raw4` answer (the same bake, another
//! encoding), so their images equal those methods' pixel for pixel; only the cost differs.
//! `-lo` is the level-order layout ([`crate::micromap::succinct::LevelOrder`]), named as its
//! own method so that `bench` tables and the app's method switch show it as one row; `-cr` is
//! the child-rank layout ([`crate::micromap::succinct::ChildRank`]) likewise.
//!
//! ## Typed: format × encoding
//!
//! A micromap method is a [`Format`] (2- or 4-state) × an [`Encoding`] (the raw array, or a
//! succinct-tree layout, [`TreeLayout`]); its name, its shader code and the WGSL that reads
//! it are derived from those two. A new layout is one entry in [`TreeLayout`] (its name
//! suffix and its `succinct::Layout`) and one branch in `anyhit.wgsl`'s `omm_state` (its
//! look-up in `tree.wgsl`); `Method::ALL`, the codes, the `METHOD_*` constants and the
//! `method_*` WGSL functions follow ([`crate::gpu::shaders::constants`]).
//!
//! | code | method |
//! | ---: | --- |
//! | 0, 1, 2 | `opaque`, `texture`, `bitmask` |
//! | `3 + 2·e + f` | the micromap method of [`ENCODINGS`]`[e]`, `f` = 0 for 2-state, 1 for 4-state |
//! | after them | the hardware methods (never compiled) |
//!
//! `OPAQUE` and `BLEND` triangles never run any of this: they carry no
//! [`TRIANGLE_MASKED`](super::layout::TRIANGLE_MASKED) flag.

use std::fmt;
use std::str::FromStr;

use crate::micromap::state::Format;

/// A succinct-tree layout the tracers can walk (the `tree*` methods).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TreeLayout {
    /// The talk's preorder tree, bitscan look-up (`tree2`, `tree4`).
    Talk,
    /// Level order with a rank directory, bounded look-up (`tree2-lo`, `tree4-lo`).
    LevelOrder,
    /// One 32-bit record per internal node, a top table (`tree2-cr`, `tree4-cr`).
    ChildRank,
}

impl TreeLayout {
    /// Every layout, in declaration order (a layout's position is its discriminant).
    pub const ALL: [TreeLayout; 3] = [
        TreeLayout::Talk,
        TreeLayout::LevelOrder,
        TreeLayout::ChildRank,
    ];

    /// What the method name carries after `tree2` / `tree4`.
    pub const fn suffix(self) -> &'static str {
        match self {
            TreeLayout::Talk => "",
            TreeLayout::LevelOrder => "-lo",
            TreeLayout::ChildRank => "-cr",
        }
    }

    /// The succinct layout packed for it.
    pub const fn layout(self) -> crate::micromap::succinct::Layout {
        use crate::micromap::succinct::Layout;
        match self {
            TreeLayout::Talk => Layout::Talk,
            TreeLayout::LevelOrder => Layout::LevelOrder,
            TreeLayout::ChildRank => Layout::ChildRank,
        }
    }
}

/// How a micromap method stores the states it reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Encoding {
    /// The packed Vulkan array (`raw2`, `raw4`).
    Raw,
    /// A succinct tree.
    Tree(TreeLayout),
}

/// Every encoding, in the order tables show them (and their shader codes follow): the raw
/// array, then every tree layout.
pub const ENCODINGS: [Encoding; 1 + TreeLayout::ALL.len()] = {
    let mut all = [Encoding::Raw; 1 + TreeLayout::ALL.len()];
    let mut k = 0;
    while k < TreeLayout::ALL.len() {
        all[1 + k] = Encoding::Tree(TreeLayout::ALL[k]);
        k += 1;
    }
    all
};

impl Encoding {
    /// Its position in [`ENCODINGS`] (the `ENCODING_*` WGSL constant): the raw array first,
    /// then the tree layouts in [`TreeLayout::ALL`] order.
    pub const fn index(self) -> u32 {
        match self {
            Encoding::Raw => 0,
            Encoding::Tree(l) => 1 + l as u32,
        }
    }

    /// `raw`, `tree`, `tree-lo`, `tree-cr`: the name without the state count.
    pub fn stem(self) -> String {
        match self {
            Encoding::Raw => "raw".to_owned(),
            Encoding::Tree(l) => format!("tree{}", l.suffix()),
        }
    }
}

/// The hardware micromap builds, named and never emulated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Hardware {
    /// Built for speed of building.
    FastBuild,
    /// Built for speed of tracing.
    FastTrace,
}

/// One way to decide a hit on a `MASK` triangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// No alpha test.
    Opaque,
    /// The alpha texture at the hit's UV.
    Texture,
    /// One bit per texel, nearest.
    Bitmask,
    /// A micromap of `Format` stored in `Encoding` (4-state ones fall back to the texture on
    /// unknown states).
    Micromap(Format, Encoding),
    /// Hardware micromaps (`VK_EXT_opacity_micromap`).
    Hardware(Hardware),
}

/// Why a method cannot run here.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MethodError {
    /// The name is not a method.
    #[error("unknown method '{0}': expected one of {names} (or all)", names = Method::names())]
    Unknown(String),
    /// The method is named but cannot run in this build.
    #[error("method '{method}' is not available: {reason}")]
    Unavailable {
        /// The method.
        method: Method,
        /// Why.
        reason: &'static str,
    },
}

/// The first shader code after the plain methods.
const FIRST_MICROMAP_CODE: u32 = 3;

impl Method {
    /// Packed 2-state micromap.
    pub const RAW2: Method = Method::Micromap(Format::TwoState, Encoding::Raw);
    /// Packed 4-state micromap with texture fallback.
    pub const RAW4: Method = Method::Micromap(Format::FourState, Encoding::Raw);
    /// The talk's succinct tree, 2-state.
    pub const TREE2: Method = Method::Micromap(Format::TwoState, Encoding::Tree(TreeLayout::Talk));
    /// The talk's succinct tree, 4-state.
    pub const TREE4: Method = Method::Micromap(Format::FourState, Encoding::Tree(TreeLayout::Talk));
    /// Level-order succinct tree, 2-state.
    pub const TREE2_LO: Method =
        Method::Micromap(Format::TwoState, Encoding::Tree(TreeLayout::LevelOrder));
    /// Level-order succinct tree, 4-state.
    pub const TREE4_LO: Method =
        Method::Micromap(Format::FourState, Encoding::Tree(TreeLayout::LevelOrder));
    /// Child-rank succinct tree, 2-state.
    pub const TREE2_CR: Method =
        Method::Micromap(Format::TwoState, Encoding::Tree(TreeLayout::ChildRank));
    /// Child-rank succinct tree, 4-state.
    pub const TREE4_CR: Method =
        Method::Micromap(Format::FourState, Encoding::Tree(TreeLayout::ChildRank));
    /// Hardware micromaps built for speed of building.
    pub const FAST_BUILD: Method = Method::Hardware(Hardware::FastBuild);
    /// Hardware micromaps built for speed of tracing.
    pub const FAST_TRACE: Method = Method::Hardware(Hardware::FastTrace);

    /// Every named method, in the order tables show them: the plain ones, then per encoding
    /// its 2- and 4-state method, then the hardware ones.
    pub const ALL: [Method; 5 + 2 * ENCODINGS.len()] = {
        let mut all = [Method::Opaque; 5 + 2 * ENCODINGS.len()];
        all[1] = Method::Texture;
        all[2] = Method::Bitmask;
        let mut e = 0;
        while e < ENCODINGS.len() {
            all[3 + 2 * e] = Method::Micromap(Format::TwoState, ENCODINGS[e]);
            all[4 + 2 * e] = Method::Micromap(Format::FourState, ENCODINGS[e]);
            e += 1;
        }
        all[3 + 2 * ENCODINGS.len()] = Method::FAST_BUILD;
        all[4 + 2 * ENCODINGS.len()] = Method::FAST_TRACE;
        all
    };

    /// The methods that run in this build.
    pub fn available() -> impl Iterator<Item = Method> {
        Method::ALL.into_iter().filter(|m| m.check().is_ok())
    }

    /// Every name, comma-separated (for messages).
    fn names() -> String {
        Method::ALL
            .iter()
            .map(|m| m.name())
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The name on the command line and in JSON: `raw2`, `tree4-lo`, … (the encoding's stem,
    /// the state count, the layout's suffix).
    pub fn name(self) -> String {
        match self {
            Method::Opaque => "opaque".to_owned(),
            Method::Texture => "texture".to_owned(),
            Method::Bitmask => "bitmask".to_owned(),
            Method::Micromap(format, encoding) => {
                let states = 2 * format.bits_per_state();
                match encoding {
                    Encoding::Raw => format!("raw{states}"),
                    Encoding::Tree(l) => format!("tree{states}{}", l.suffix()),
                }
            }
            Method::Hardware(Hardware::FastBuild) => "fast-build".to_owned(),
            Method::Hardware(Hardware::FastTrace) => "fast-trace".to_owned(),
        }
    }

    /// The value of the `METHOD` override constant in `anyhit.wgsl` (and the CPU tracer's
    /// switch): its position in [`Method::ALL`] (see the module docs). `shaders::constants`
    /// writes them as WGSL `METHOD_*` constants.
    pub const fn code(self) -> u32 {
        match self {
            Method::Opaque => 0,
            Method::Texture => 1,
            Method::Bitmask => 2,
            Method::Micromap(format, encoding) => {
                FIRST_MICROMAP_CODE
                    + 2 * encoding.index()
                    + matches!(format, Format::FourState) as u32
            }
            Method::Hardware(h) => {
                FIRST_MICROMAP_CODE
                    + 2 * ENCODINGS.len() as u32
                    + matches!(h, Hardware::FastTrace) as u32
            }
        }
    }

    /// `Ok` when the method runs in this build; the reason otherwise.
    pub fn check(self) -> Result<(), MethodError> {
        match self {
            Method::Hardware(_) => Err(MethodError::Unavailable {
                method: self,
                reason: "hardware opacity micromaps need VK_EXT_opacity_micromap, which wgpu 30 does not expose; they are never emulated under this name",
            }),
            _ => Ok(()),
        }
    }

    /// The micromap format the method reads, if it reads one.
    pub const fn micromap_format(self) -> Option<Format> {
        match self {
            Method::Micromap(format, _) => Some(format),
            _ => None,
        }
    }

    /// How the method stores its micromap, if it reads one.
    pub const fn encoding(self) -> Option<Encoding> {
        match self {
            Method::Micromap(_, encoding) => Some(encoding),
            _ => None,
        }
    }

    /// Whether the method reads the f32 alpha texels (as the test or as the fallback).
    pub const fn reads_alpha_texels(self) -> bool {
        matches!(
            self,
            Method::Texture | Method::Micromap(Format::FourState, _)
        )
    }

    /// The succinct layout the method reads, if it reads a tree.
    pub const fn tree_layout(self) -> Option<crate::micromap::succinct::Layout> {
        match self {
            Method::Micromap(_, Encoding::Tree(l)) => Some(l.layout()),
            _ => None,
        }
    }

    /// Whether the method reads the bitmask.
    pub const fn reads_bitmask(self) -> bool {
        matches!(self, Method::Bitmask)
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

impl serde::Serialize for Method {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.name())
    }
}

impl FromStr for Method {
    type Err = MethodError;
    fn from_str(s: &str) -> Result<Method, MethodError> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| MethodError::Unknown(s.to_owned()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The derived names and codes are the ones the CLI, JSON and shaders have always used.
    #[test]
    fn names_and_codes_are_derived_in_table_order() {
        let names: Vec<String> = Method::ALL.iter().map(|m| m.name()).collect();
        assert_eq!(
            names,
            [
                "opaque",
                "texture",
                "bitmask",
                "raw2",
                "raw4",
                "tree2",
                "tree4",
                "tree2-lo",
                "tree4-lo",
                "tree2-cr",
                "tree4-cr",
                "fast-build",
                "fast-trace"
            ]
        );
        for (k, m) in Method::ALL.iter().enumerate() {
            assert_eq!(m.code(), k as u32, "{m}");
            assert_eq!(m.name().parse::<Method>(), Ok(*m));
        }
        assert_eq!(
            Method::TREE4_LO.encoding(),
            Some(Encoding::Tree(TreeLayout::LevelOrder))
        );
        assert_eq!(Method::RAW2.micromap_format(), Some(Format::TwoState));
        assert!(Method::TREE4_CR.reads_alpha_texels() && !Method::TREE2_CR.reads_alpha_texels());
        assert!("raw3".parse::<Method>().is_err());
        for (k, e) in ENCODINGS.iter().enumerate() {
            assert_eq!(e.index(), k as u32, "{e:?}");
        }
    }
}
