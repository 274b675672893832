//! Succinct-tree encodings of opacity micromaps, after the talk "Succinct Opacity Micromaps"
//! ("Tree Construction", "Look-up Algorithm — 1/2", "Degenerate Trees", "Future Work").
//!
//! Every layout encodes one triangle's map (level `L`, `4^L` states in bird-curve order) as
//! the quadtree of the curve's hierarchy, where a node whose micro-triangles all share a
//! state is a leaf, and answers look-ups with the exact index semantics of
//! [`crate::micromap::index::exact`]. No files, GPU or windows here.
//!
//! | layout | file | size (bits) | look-up | follows |
//! | --- | --- | --- | --- | --- |
//! | `talk` | [`talk`] | `nodes + leaves·b` | O(nodes before the leaf): bitscan | the slides, exactly |
//! | `compact` | [`compact`] | `1 + min(raw, nodes above L + leaves·b)` | as talk, raw O(1) | "Degenerate Trees" |
//! | `level-order` | [`level_order`] | `1 + min(raw, 4 + nodes in levels k..L + leaves·b + 25 % rank directory)` | O(L - k), O(1) rank per level | "Future Work" |
//! | `dag` | [`dag`] | `2L + w·(1 + 4·distinct nodes)` | O(L) field reads | "Future Work", Common Subtree Merging |
//! | `child-rank` | [`child_rank`] | `6 + 2L + 32·(4^t + internal nodes below t)`, `2 + b` uniform, `2 + raw` | at most L - t record loads, no rank or scan | "Future Work", built for speed |
//! | `unknown:N`, `majority:N` | [`lossy`] | compact of the collapsed map | as compact | "Future Work: lossy micromaps?" |
//!
//! `b` = 1 (2-state) or 2 (4-state) bits per value, `raw` = `4^L · b`, `k` = complete top
//! levels. Sizes in bits on example 4-state maps (pinned by `tests/integration/succinct_sizes.rs`):
//!
//! | map | raw | talk | compact | level-order | dag |
//! | --- | ---: | ---: | ---: | ---: | ---: |
//! | uniform, level 8 | 131072 | 3 | 4 | 8 | 18 |
//! | degenerate `0 1 2 3`…, level 2 | 32 | 53 | 33 | 33 | 31 |
//! | degenerate, level 8 | 131072 | 218453 | 131073 | 131073 | 148 |
//! | blobby (seed 1, frequency 2), level 6 | 8192 | 2493 | 1954 | 2081 | 4372 |
//! | blobby, level 8 | 131072 | 10553 | 8406 | 8981 | 15217 |
//! | blobby, level 10 | 2097152 | 42873 | 34254 | 36429 | 55867 |
//!
//! Look-up per `(u, v)` query, exact index included, blobby 4-state maps, release, 2-core
//! Xeon (`cargo bench --bench succinct`): raw ~11 ns; child-rank 19 / 12 / 12 ns; level-order and dag ~40 ns at levels 6 to
//! 10; compact 0.4 / 1.5 / 7 µs and talk 0.6 / 2.2 / 9 µs at levels 6 / 8 / 10.
//!
//! ```
//! use ommscope::micromap::index::Level;
//! use ommscope::micromap::state::{Format, OpacityState};
//! use ommscope::micromap::succinct::{Layout, OpacityTree};
//!
//! let states: Vec<OpacityState> = "0123".chars().filter_map(OpacityState::from_digit).collect();
//! let tree = Layout::Talk.build(&states, Level::new(1)?, Format::FourState)?;
//! assert_eq!(tree.listing().tree.to_string(), "10000"); // a root and four leaves
//! assert_eq!(tree.bits(), 5 + 4 * 2);
//! // (0.28, 0.4) lies in the middle child M, index 1: opaque.
//! assert_eq!(tree.lookup(0.28, 0.4)?, OpacityState::Opaque);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! All bit vectors here are LSB first: bit `k` is bit `k % 64` of word `k / 64`
//! ([`bits`]). Level and format are never stored: the Vulkan triangle descriptor holds them.
//!
//! - [`bits`]: the bit vector and the rank directory.
//! - [`stepper`]: the child digit per depth (the talk's `step()`), interleaved with the walk.
//! - [`Pyramid`]: the tree of a map before any layout, built once and encoded by every
//!   lossless layout's `from_pyramid`.
//! - [`tree`]: [`OpacityTree`], what every layout offers; [`TreeStats`]; [`Listing`].
//! - [`trace`]: a look-up as data.
//! - [`talk`], [`compact`], [`level_order`], [`dag`], [`child_rank`]: the layouts; [`lossy`]:
//!   lossy collapses.
//! - [`layout`]: [`Layout`] (the names) and [`Encoded`] (any layout behind one type).
//! - [`scene`]: a scene's bytes per layout, with and without map reuse.
//! - [`samples`]: seeded example maps (uniform, noisy, blobby, degenerate).
//! - [`error`]: the one error type, [`SuccinctError`].

pub mod bits;
pub mod child_rank;
pub mod compact;
pub mod dag;
pub mod error;
pub mod layout;
pub mod level_order;
pub mod lossy;
mod preorder;
mod pyramid;
pub mod samples;
pub mod scene;
pub mod stepper;
pub mod talk;
pub mod trace;
pub mod tree;

pub use bits::{BitVec, RankDirectory};
pub use child_rank::ChildRank;
pub use compact::Compact;
pub use dag::{Dag, LocalNodes, SceneDag, SceneDagCounter, SceneDagStats};
pub use error::SuccinctError;
pub use layout::{Encoded, Layout};
pub use level_order::LevelOrder;
pub use lossy::{Lossy, LossyBudget, LossyMode, LossyReport, collapse};
pub use pyramid::Pyramid;
pub use scene::{SceneSize, scene_size, scene_sizes};
pub use stepper::{DigitStepper, ExactStepper, IndexDigits, RecursiveStepper};
pub use talk::Talk;
pub use trace::{LeafRead, Read, Trace, TraceStep};
pub use tree::{Listing, OpacityTree, TreeStats};
