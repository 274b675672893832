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
//! `OPAQUE` and `BLEND` triangles never run any of this: they carry no
//! [`TRIANGLE_MASKED`](super::layout::TRIANGLE_MASKED) flag.

use std::fmt;
use std::str::FromStr;

use crate::micromap::state::Format;

/// One way to decide a hit on a `MASK` triangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// No alpha test.
    Opaque,
    /// The alpha texture at the hit's UV.
    Texture,
    /// One bit per texel, nearest.
    Bitmask,
    /// Packed 2-state micromap.
    Raw2,
    /// Packed 4-state micromap with texture fallback.
    Raw4,
    /// Succinct tree, 2-state.
    Tree2,
    /// Succinct tree, 4-state.
    Tree4,
    /// Level-order succinct tree, 2-state.
    #[serde(rename = "tree2-lo")]
    Tree2Lo,
    /// Level-order succinct tree, 4-state.
    #[serde(rename = "tree4-lo")]
    Tree4Lo,
    /// Child-rank succinct tree, 2-state.
    #[serde(rename = "tree2-cr")]
    Tree2Cr,
    /// Child-rank succinct tree, 4-state.
    #[serde(rename = "tree4-cr")]
    Tree4Cr,
    /// Hardware micromaps built for speed of building.
    FastBuild,
    /// Hardware micromaps built for speed of tracing.
    FastTrace,
}

/// Why a method cannot run here.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MethodError {
    /// The name is not a method.
    #[error(
        "unknown method '{0}': expected one of opaque, texture, bitmask, raw2, raw4, tree2, tree4, tree2-lo, tree4-lo, tree2-cr, tree4-cr, fast-build, fast-trace (or all)"
    )]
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

impl Method {
    /// Every named method, in the order tables show them.
    pub const ALL: [Method; 13] = [
        Method::Opaque,
        Method::Texture,
        Method::Bitmask,
        Method::Raw2,
        Method::Raw4,
        Method::Tree2,
        Method::Tree4,
        Method::Tree2Lo,
        Method::Tree4Lo,
        Method::Tree2Cr,
        Method::Tree4Cr,
        Method::FastBuild,
        Method::FastTrace,
    ];

    /// The methods that run in this build.
    pub fn available() -> impl Iterator<Item = Method> {
        Method::ALL.into_iter().filter(|m| m.check().is_ok())
    }

    /// The name on the command line and in JSON.
    pub const fn name(self) -> &'static str {
        match self {
            Method::Opaque => "opaque",
            Method::Texture => "texture",
            Method::Bitmask => "bitmask",
            Method::Raw2 => "raw2",
            Method::Raw4 => "raw4",
            Method::Tree2 => "tree2",
            Method::Tree4 => "tree4",
            Method::Tree2Lo => "tree2-lo",
            Method::Tree4Lo => "tree4-lo",
            Method::Tree2Cr => "tree2-cr",
            Method::Tree4Cr => "tree4-cr",
            Method::FastBuild => "fast-build",
            Method::FastTrace => "fast-trace",
        }
    }

    /// The value of the `METHOD` override constant in `anyhit.wgsl` (and the CPU tracer's
    /// switch): 0 opaque, 1 texture, 2 bitmask, 3 raw2, 4 raw4, 5 tree2, 6 tree4, 7 tree2-lo,
    /// 8 tree4-lo, 9 tree2-cr, 10 tree4-cr (11, 12: the hardware methods, never compiled). `shaders::constants` writes
    /// them as WGSL `METHOD_*` constants.
    pub const fn code(self) -> u32 {
        match self {
            Method::Opaque => 0,
            Method::Texture => 1,
            Method::Bitmask => 2,
            Method::Raw2 => 3,
            Method::Raw4 => 4,
            Method::Tree2 => 5,
            Method::Tree4 => 6,
            Method::Tree2Lo => 7,
            Method::Tree4Lo => 8,
            Method::Tree2Cr => 9,
            Method::Tree4Cr => 10,
            Method::FastBuild => 11,
            Method::FastTrace => 12,
        }
    }

    /// `Ok` when the method runs in this build; the reason otherwise.
    pub fn check(self) -> Result<(), MethodError> {
        let reason = match self {
            Method::Opaque
            | Method::Texture
            | Method::Bitmask
            | Method::Raw2
            | Method::Raw4
            | Method::Tree2
            | Method::Tree4
            | Method::Tree2Lo
            | Method::Tree4Lo
            | Method::Tree2Cr
            | Method::Tree4Cr => {
                return Ok(());
            }
            Method::FastBuild | Method::FastTrace => {
                "hardware opacity micromaps need VK_EXT_opacity_micromap, which wgpu 30 does not expose; they are never emulated under this name"
            }
        };
        Err(MethodError::Unavailable {
            method: self,
            reason,
        })
    }

    /// The micromap format the method reads, if it reads one.
    pub const fn micromap_format(self) -> Option<Format> {
        match self {
            Method::Raw2 | Method::Tree2 | Method::Tree2Lo | Method::Tree2Cr => {
                Some(Format::TwoState)
            }
            Method::Raw4 | Method::Tree4 | Method::Tree4Lo | Method::Tree4Cr => {
                Some(Format::FourState)
            }
            _ => None,
        }
    }

    /// Whether the method reads the f32 alpha texels (as the test or as the fallback).
    pub const fn reads_alpha_texels(self) -> bool {
        matches!(
            self,
            Method::Texture | Method::Raw4 | Method::Tree4 | Method::Tree4Lo | Method::Tree4Cr
        )
    }

    /// The succinct layout the method reads, if it reads a tree.
    pub const fn tree_layout(self) -> Option<crate::micromap::succinct::Layout> {
        use crate::micromap::succinct::Layout;
        match self {
            Method::Tree2 | Method::Tree4 => Some(Layout::Talk),
            Method::Tree2Lo | Method::Tree4Lo => Some(Layout::LevelOrder),
            Method::Tree2Cr | Method::Tree4Cr => Some(Layout::ChildRank),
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
        f.write_str(self.name())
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
