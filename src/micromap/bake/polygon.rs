//! Small convex polygons in texel space (f64): clipping a triangle to a strip or a square,
//! and the exact range of a bilinear patch over the result.

use glam::DVec2;

/// A convex polygon of at most 8 vertices (a triangle clipped by four half-planes has at most
/// seven).
#[derive(Clone, Copy, Debug)]
pub struct Polygon {
    pts: [DVec2; 8],
    len: usize,
}

impl Polygon {
    /// The triangle `t`.
    pub fn triangle(t: &[DVec2; 3]) -> Polygon {
        let mut pts = [DVec2::ZERO; 8];
        pts[..3].copy_from_slice(t);
        Polygon { pts, len: 3 }
    }

    /// The vertices.
    pub fn points(&self) -> &[DVec2] {
        &self.pts[..self.len]
    }

    /// Keeps the part with `coordinate(axis) >= bound` (`keep_above`) or `<= bound`.
    /// Sutherland–Hodgman against one axis-aligned half-plane (`axis` 0 is x, any other y).
    pub fn clip(&self, axis: usize, bound: f64, keep_above: bool) -> Polygon {
        let mut out = Polygon {
            pts: [DVec2::ZERO; 8],
            len: 0,
        };
        let pts = self.points();
        let Some(&first) = pts.first() else {
            return out;
        };
        let n = pts.len();
        // Each vertex's signed distance is computed once, and carried to the next edge.
        let (mut a, mut da) = (first, side(first, axis, bound, keep_above));
        for k in 0..n {
            let b = if k + 1 == n { first } else { pts[k + 1] };
            let db = side(b, axis, bound, keep_above);
            if da >= 0.0 {
                out.push(a);
            }
            if (da >= 0.0) != (db >= 0.0) {
                let t = da / (da - db);
                let mut p = a + (b - a) * t;
                if axis == 0 {
                    p.x = bound;
                } else {
                    p.y = bound;
                }
                out.push(p);
            }
            (a, da) = (b, db);
        }
        out
    }

    /// The x-extent of the part with `ya <= y <= yb`: exactly
    /// `self.clip(1, ya, true).clip(1, yb, false).extent(0)`, the same arithmetic without
    /// building the second polygon (the baker asks this once per row of squares it walks).
    pub fn strip_extent(&self, ya: f64, yb: f64) -> Option<(f64, f64)> {
        // The first clip keeps the polygon itself where every vertex is on its kept side.
        let clipped;
        let above = if self.points().iter().all(|p| p.y - ya >= 0.0) {
            self
        } else {
            clipped = self.clip(1, ya, true);
            &clipped
        };
        let n = above.len;
        let mut extent: Option<(f64, f64)> = None;
        let mut add = |x: f64| {
            extent = Some(match extent {
                None => (x, x),
                Some((lo, hi)) => (lo.min(x), hi.max(x)),
            });
        };
        for k in 0..n {
            let (a, b) = (above.pts[k], above.pts[if k + 1 == n { 0 } else { k + 1 }]);
            let (da, db) = (-(a.y - yb), -(b.y - yb));
            if da >= 0.0 {
                add(a.x);
            }
            if (da >= 0.0) != (db >= 0.0) {
                let t = da / (da - db);
                add((a + (b - a) * t).x);
            }
        }
        extent
    }

    fn push(&mut self, p: DVec2) {
        if self.len < self.pts.len() {
            self.pts[self.len] = p;
            self.len += 1;
        }
    }

    /// Whether nothing is left.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// `(min, max)` of coordinate `axis` over the vertices; `None` when empty.
    pub fn extent(&self, axis: usize) -> Option<(f64, f64)> {
        let pts = self.points();
        let first = pts.first()?[axis];
        Some(pts.iter().fold((first, first), |(lo, hi), p| {
            (lo.min(p[axis]), hi.max(p[axis]))
        }))
    }

    /// The part inside the unit square `[i, i+1] × [j, j+1]`: the four clips of
    /// [`clip`](Self::clip) in turn, each skipped where every vertex already lies on its kept
    /// side (a clip that keeps every vertex and crosses no edge returns the polygon itself).
    pub fn clip_to_square(&self, i: f64, j: f64) -> Polygon {
        let mut part = *self;
        for (axis, bound, keep_above) in [
            (0, i, true),
            (0, i + 1.0, false),
            (1, j, true),
            (1, j + 1.0, false),
        ] {
            if !part.keeps_all(axis, bound, keep_above) {
                part = part.clip(axis, bound, keep_above);
            }
        }
        part
    }

    /// Whether every vertex lies on the kept side of [`clip`](Self::clip)'s half-plane
    /// (`false` where a coordinate is NaN).
    pub fn keeps_all(&self, axis: usize, bound: f64, keep_above: bool) -> bool {
        self.points()
            .iter()
            .all(|&p| side(p, axis, bound, keep_above) >= 0.0)
    }
}

/// Whether every point of `pts` lies in the unit square `[i, i+1] × [j, j+1]` (by the tests
/// [`Polygon::clip_to_square`] makes: where they all pass, it returns the polygon whole).
pub fn inside_square(pts: &[DVec2], i: f64, j: f64) -> bool {
    pts.iter().all(|&p| point_inside_square(p, i, j))
}

/// [`inside_square`] of one point: whether a clip to the square keeps it as it is.
#[inline]
pub fn point_inside_square(p: DVec2, i: f64, j: f64) -> bool {
    side(p, 0, i, true) >= 0.0
        && side(p, 0, i + 1.0, false) >= 0.0
        && side(p, 1, j, true) >= 0.0
        && side(p, 1, j + 1.0, false) >= 0.0
}

/// The signed distance of `p` into the half-plane `coordinate(axis) >= bound` (`keep_above`)
/// or `<= bound`: negative outside.
#[inline]
fn side(p: DVec2, axis: usize, bound: f64, keep_above: bool) -> f64 {
    let d = if axis == 0 { p.x } else { p.y } - bound;
    if keep_above { d } else { -d }
}

/// The bilinear patch `f(s, t) = a + b·s + c·t + d·s·t` over square `(i, j)`, with
/// `s = x - i`, `t = y - j`, from its corner values `a00, a10, a01, a11`.
#[derive(Clone, Copy, Debug)]
pub struct Bilinear {
    origin: DVec2,
    a: f64,
    b: f64,
    c: f64,
    d: f64,
}

impl Bilinear {
    /// The patch of square `(i, j)` with corners `[a00, a10, a01, a11]`.
    pub fn new(i: f64, j: f64, corners: [f64; 4]) -> Bilinear {
        let [a00, a10, a01, a11] = corners;
        Bilinear {
            origin: DVec2::new(i, j),
            a: a00,
            b: a10 - a00,
            c: a01 - a00,
            d: a00 - a10 - a01 + a11,
        }
    }

    /// The patch's value at `p`.
    #[inline]
    pub fn at(&self, p: DVec2) -> f64 {
        let q = p - self.origin;
        self.a + self.b * q.x + self.c * q.y + self.d * q.x * q.y
    }

    /// `(min, max)` of the patch over a non-empty convex polygon inside the square.
    ///
    /// A bilinear function is harmonic, so its extremes over a polygon lie on the boundary;
    /// along each edge it is a quadratic, whose extreme is at an end or at its vertex.
    pub fn range(&self, poly: &Polygon) -> (f64, f64) {
        self.range_of(poly.points())
    }

    /// [`range`](Self::range) over the polygon with vertices `pts`, in order.
    pub fn range_of(&self, pts: &[DVec2]) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for k in 0..pts.len() {
            let p = pts[k];
            let q = pts[(k + 1) % pts.len()];
            let fp = self.at(p);
            // Plain compares rather than `f64::min`: the same values (they differ only in the
            // sign of a zero result, which no comparison with the cutoff sees).
            if fp < lo {
                lo = fp;
            }
            if fp > hi {
                hi = fp;
            }
            let e = q - p;
            let pl = p - self.origin;
            let lin = (self.b + self.d * pl.y) * e.x + (self.c + self.d * pl.x) * e.y;
            let quad = self.d * e.x * e.y;
            if quad != 0.0 {
                let tau = -lin / (2.0 * quad);
                if tau > 0.0 && tau < 1.0 {
                    let f = fp + lin * tau + quad * tau * tau;
                    if f < lo {
                        lo = f;
                    }
                    if f > hi {
                        hi = f;
                    }
                }
            }
        }
        (lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The four clips one after another, none skipped: what `clip_to_square` was.
    /// The strip extent as its docs define it, from two full clips.
    fn strip_by_clips(t: &Polygon, ya: f64, yb: f64) -> Option<(f64, f64)> {
        naive_clip(&naive_clip(t, 1, ya, true), 1, yb, false).extent(0)
    }

    fn four_clips(t: &Polygon, i: f64, j: f64) -> Polygon {
        naive_clip(
            &naive_clip(
                &naive_clip(&naive_clip(t, 0, i, true), 0, i + 1.0, false),
                1,
                j,
                true,
            ),
            1,
            j + 1.0,
            false,
        )
    }

    /// Sutherland–Hodgman as written first: both ends' distances per edge, indexed axes.
    fn naive_clip(poly: &Polygon, axis: usize, bound: f64, keep_above: bool) -> Polygon {
        let mut out = Polygon {
            pts: [DVec2::ZERO; 8],
            len: 0,
        };
        let n = poly.len;
        let side = |p: DVec2| {
            let d = p[axis] - bound;
            if keep_above { d } else { -d }
        };
        for k in 0..n {
            let (a, b) = (poly.pts[k], poly.pts[if k + 1 == n { 0 } else { k + 1 }]);
            let (da, db) = (side(a), side(b));
            if da >= 0.0 {
                out.push(a);
            }
            if (da >= 0.0) != (db >= 0.0) {
                let t = da / (da - db);
                let mut p = a + (b - a) * t;
                p[axis] = bound;
                out.push(p);
            }
        }
        out
    }

    /// The clip, the clip to a square (skipping the half-planes every vertex keeps), the
    /// strip extent and the inside test against the naive clips, bit for bit.
    #[test]
    fn a_clip_to_a_square_and_a_strip_extent_equal_the_full_clips_bit_for_bit() {
        // Triangles of every size around the square (0, 0), corners on and off its edges.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        // On the square's edges, and a hair either side of them.
        let coords = [
            -1.0,
            -0.25,
            -1e-12,
            0.0,
            1e-12,
            0.125,
            0.5,
            1.0 - 1e-12,
            1.0,
            1.0 + 1e-12,
            1.5,
            2.0,
        ];
        for _ in 0..20_000 {
            let mut pick = || {
                let r = next();
                if r % 3 == 0 {
                    coords[(r >> 8) as usize % coords.len()]
                } else {
                    ((r >> 11) as f64 / (1u64 << 53) as f64) * 3.0 - 1.0
                }
            };
            let t = Polygon::triangle(&[
                DVec2::new(pick(), pick()),
                DVec2::new(pick(), pick()),
                DVec2::new(pick(), pick()),
            ]);
            let strip = |e: Option<(f64, f64)>| e.map(|(lo, hi)| [lo.to_bits(), hi.to_bits()]);
            assert_eq!(
                strip(t.strip_extent(0.0, 1.0)),
                strip(strip_by_clips(&t, 0.0, 1.0)),
                "strip of triangle {:?}",
                t.points()
            );
            let (a, b) = (t.clip_to_square(0.0, 0.0), four_clips(&t, 0.0, 0.0));
            let bits = |p: &Polygon| -> Vec<[u64; 2]> {
                p.points()
                    .iter()
                    .map(|q| [q.x.to_bits(), q.y.to_bits()])
                    .collect()
            };
            assert_eq!(bits(&a), bits(&b), "triangle {:?}", t.points());
            assert_eq!(
                inside_square(t.points(), 0.0, 0.0),
                bits(&a) == bits(&t),
                "inside: {:?}",
                t.points()
            );
            for (axis, bound, keep) in [(0, 0.0, true), (0, 1.0, false), (1, 0.5, true)] {
                let (a, b) = (t.clip(axis, bound, keep), naive_clip(&t, axis, bound, keep));
                assert_eq!(bits(&a), bits(&b), "clip {axis} {bound}: {:?}", t.points());
            }
        }
    }
}
