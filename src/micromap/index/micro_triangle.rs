//! Index → micro-triangle: the inverse of `uv2index` (the `index2dbary` / `index2bary` pair of
//! the Vulkan and OptiX reference code), with corners as exact integers over `2^level`.

use std::cmp::Ordering;

use super::{IndexError, Level, gather_even_bits, prefix_xor};

/// One micro-triangle of a subdivided triangle.
///
/// Corners are barycentric `(u, v)` numerators over `N = 2^level`: corner `k` lies at
/// `(corners[k][0] / N, corners[k][1] / N)`. An upright micro-triangle of cell `(a, b)` has
/// corners `(a, b), (a+1, b), (a, b+1)`; an inverted one `(a+1, b+1), (a, b+1), (a+1, b)`
/// (the order of the Vulkan reference code).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MicroTriangle {
    /// Its subdivision level.
    pub level: Level,
    /// Its index along the bird curve, `0..4^level`.
    pub index: u32,
    /// Whether it points the same way as the macro triangle.
    pub upright: bool,
    /// Its corners, numerators over `2^level`.
    pub corners: [[u32; 2]; 3],
}

/// Discrete barycentrics `(u, v, w)` of a curve index (the reference code's `index2dbary`);
/// only the low `level` bits are meaningful.
fn index_to_discrete_barycentrics(index: u32) -> (u32, u32, u32) {
    let b0 = gather_even_bits(index);
    let b1 = gather_even_bits(index >> 1);
    let fx = prefix_xor(b0);
    let fy = prefix_xor(b0 & !b1);
    let t = fy ^ b1;
    let u = (fx & !t) | (b0 & !t) | (!b0 & !fx & t);
    let v = fy ^ b0;
    let w = (!fx & !t) | (b0 & !t) | (!b0 & fx & t);
    (u, v, w)
}

impl MicroTriangle {
    /// The micro-triangle with curve index `index` at `level`. O(1), ~30 integer ops.
    ///
    /// ```
    /// use ommscope::micromap::index::{Level, MicroTriangle};
    ///
    /// let t = MicroTriangle::from_index(7, Level::new(2)?)?;
    /// assert!(!t.upright);
    /// assert_eq!(t.corners, [[2, 1], [1, 1], [2, 0]]); // over 2^2
    /// assert_eq!(t.cell(), (1, 0));
    /// # Ok::<(), ommscope::micromap::index::IndexError>(())
    /// ```
    pub fn from_index(index: u32, level: Level) -> Result<MicroTriangle, IndexError> {
        let count = level.micro_triangle_count();
        if index >= count {
            return Err(IndexError::IndexOutOfRange {
                index,
                level: level.get(),
                count,
            });
        }
        if level.get() == 0 {
            return Ok(MicroTriangle {
                level,
                index,
                upright: true,
                corners: [[0, 0], [1, 0], [0, 1]],
            });
        }
        let mask = level.segments() - 1;
        let (iu, iv, iw) = index_to_discrete_barycentrics(index);
        let (mut iu, mut iv, iw) = (iu & mask, iv & mask, iw & mask);
        let upright = ((iu ^ iv ^ iw) & 1) == 1;
        let corners = if upright {
            [[iu, iv], [iu + 1, iv], [iu, iv + 1]]
        } else {
            iu += 1;
            iv += 1;
            [[iu, iv], [iu - 1, iv], [iu, iv - 1]]
        };
        Ok(MicroTriangle {
            level,
            index,
            upright,
            corners,
        })
    }

    /// Its child `c` (`0..4`) along the bird curve: the micro-triangle with index
    /// `4·index + c` one level down, as [`from_index`](Self::from_index) gives it, but from
    /// this one's corners (a walk down the hierarchy needs no index decoding). `None` below
    /// level 12. O(1), a dozen integer ops.
    ///
    /// Child 1 is the middle one (inverted against this one), child 3 the one at corner 2;
    /// children 0 and 2 are those at corners 0 and 1, in an order that swaps with each odd
    /// digit (1 or 3) of the index from the root down, which is the curve's turn.
    #[inline]
    pub fn child(&self, c: u32) -> Option<MicroTriangle> {
        let level = Level::new(self.level.get() + 1).ok()?;
        let [p0, p1, p2] = self.corners;
        let twice = |p: [u32; 2]| [2 * p[0], 2 * p[1]];
        let mid = |p: [u32; 2], q: [u32; 2]| [p[0] + q[0], p[1] + q[1]];
        let (ab, bc, ca) = (mid(p0, p1), mid(p1, p2), mid(p2, p0));
        let at_0 = [twice(p0), ab, ca];
        let at_1 = [ab, twice(p1), bc];
        // The parity of the odd base-4 digits (their low bits).
        let turned = (self.index & 0x5555_5555).count_ones() & 1 == 1;
        let corners = match c {
            0 if turned => at_1,
            0 => at_0,
            1 => [bc, ca, ab],
            2 if turned => at_0,
            2 => at_1,
            3 => [ca, bc, twice(p2)],
            _ => return None,
        };
        Some(MicroTriangle {
            level,
            index: 4 * self.index + c,
            upright: self.upright ^ (c == 1),
            corners,
        })
    }

    /// Its four children, `[child(0), child(1), child(2), child(3)]`
    /// ([`child`](Self::child)), from one computation of the midpoints and the curve's turn
    /// (a walk pushes all four). `None` below level 12.
    #[inline]
    pub fn children(&self) -> Option<[MicroTriangle; 4]> {
        let level = Level::new(self.level.get() + 1).ok()?;
        let [p0, p1, p2] = self.corners;
        let twice = |p: [u32; 2]| [2 * p[0], 2 * p[1]];
        let mid = |p: [u32; 2], q: [u32; 2]| [p[0] + q[0], p[1] + q[1]];
        let (ab, bc, ca) = (mid(p0, p1), mid(p1, p2), mid(p2, p0));
        let (at_0, at_1) = ([twice(p0), ab, ca], [ab, twice(p1), bc]);
        let turned = (self.index & 0x5555_5555).count_ones() & 1 == 1;
        let (first, third) = if turned { (at_1, at_0) } else { (at_0, at_1) };
        let corners = [first, [bc, ca, ab], third, [ca, bc, twice(p2)]];
        let mut c = 0;
        Some(corners.map(|corners| {
            let child = MicroTriangle {
                level,
                index: 4 * self.index + c,
                upright: self.upright ^ (c == 1),
                corners,
            };
            c += 1;
            child
        }))
    }

    /// The grid cell `(iu, iv)` that holds it: the corner nearest the `w` vertex.
    pub fn cell(&self) -> (u32, u32) {
        if self.upright {
            (self.corners[0][0], self.corners[0][1])
        } else {
            (self.corners[0][0] - 1, self.corners[0][1] - 1)
        }
    }

    /// Corner `k` as f32 barycentrics `(u, v)` (exact: dyadic with at most 13 bits).
    pub fn corner_uv(&self, k: usize) -> [f32; 2] {
        let n = self.level.segments() as f32;
        [self.corners[k][0] as f32 / n, self.corners[k][1] as f32 / n]
    }

    /// The centroid as f64 `(u, v)`.
    pub fn centroid(&self) -> [f64; 2] {
        let n = self.level.segments() as f64;
        let su: u32 = self.corners.iter().map(|c| c[0]).sum();
        let sv: u32 = self.corners.iter().map(|c| c[1]).sum();
        [su as f64 / (3.0 * n), sv as f64 / (3.0 * n)]
    }

    /// Whether the closed micro-triangle holds `(u, v)`, decided exactly for finite f32 input
    /// with `|u|, |v| <= 2`.
    pub fn contains(&self, u: f32, v: f32) -> bool {
        let n = self.level.segments() as f32;
        // Power-of-two scaling: exact.
        let (su, sv) = (u * n, v * n);
        let (a, b) = (self.corners[0][0] as f32, self.corners[0][1] as f32);
        let diagonal = a + b + if self.upright { 1.0 } else { -1.0 };
        if self.upright {
            su >= a && sv >= b && cmp_sum_exact(su, sv, diagonal) != Ordering::Greater
        } else {
            su <= a && sv <= b && cmp_sum_exact(su, sv, diagonal) != Ordering::Less
        }
    }
}

/// Compares `a + b` with `c` exactly, where `c` is an f32 value and `a + b` cannot overflow.
///
/// Rounding is monotone, so `fl(a + b) > c` implies `a + b > c` (and likewise for `<`); when
/// `fl(a + b) == c`, the sign of the exact rounding error (Knuth's TwoSum) decides.
pub fn cmp_sum_exact(a: f32, b: f32, c: f32) -> Ordering {
    let s = a + b;
    if s != c {
        return s.partial_cmp(&c).unwrap_or(Ordering::Equal);
    }
    let bb = s - a;
    let err = (a - (s - bb)) + (b - bb);
    err.partial_cmp(&0.0).unwrap_or(Ordering::Equal)
}
