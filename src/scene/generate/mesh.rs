//! Triangle meshes as flat vertex arrays, ready to be copied into a GLB's binary chunk.

use super::math::{self, V3};

/// One primitive's vertices and triangles.
#[derive(Clone, Debug, Default)]
pub(crate) struct Mesh {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub uvs: Vec<[f32; 2]>,
    pub indices: Vec<u32>,
}

impl Mesh {
    pub(crate) fn with_capacity(quads: usize) -> Mesh {
        Mesh {
            positions: Vec::with_capacity(4 * quads),
            normals: Vec::with_capacity(4 * quads),
            uvs: Vec::with_capacity(4 * quads),
            indices: Vec::with_capacity(6 * quads),
        }
    }

    pub(crate) fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// A flat quad, corners counter-clockwise seen from the front (the side its normal
    /// `(c1 - c0) × (c3 - c0)` points to), as two triangles `0 1 2` and `0 2 3`.
    pub(crate) fn quad(&mut self, corners: [V3; 4], uvs: [[f64; 2]; 4]) {
        let n = math::normalize_or(
            math::cross(
                math::sub(corners[1], corners[0]),
                math::sub(corners[3], corners[0]),
            ),
            [0.0, 1.0, 0.0],
        );
        let base = self.positions.len() as u32;
        for (c, uv) in corners.iter().zip(uvs) {
            self.positions.push(math::f32s(*c));
            self.normals.push(math::f32s(n));
            self.uvs.push([uv[0] as f32, uv[1] as f32]);
        }
        self.indices
            .extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }

    /// A box: `centre` of its bottom face, half extents `half` along its own axes `x`, `z`
    /// (unit, horizontal, perpendicular) and height `height` along +Y. 6 faces, 24 vertices
    /// (flat normals, outward), 12 triangles; each face's UVs span `[0, 1]²` with v = 0 at the
    /// top.
    pub(crate) fn upright_box(&mut self, centre: V3, x: V3, z: V3, half: [f64; 2], height: f64) {
        let y = [0.0, 1.0, 0.0];
        let hx = math::scale(x, half[0]);
        let hz = math::scale(z, half[1]);
        let hy = math::scale(y, 0.5 * height);
        let mid = math::add(centre, hy);
        // (outward offset, u half axis, v half axis) with u × v along the offset.
        let faces = [
            (hx, math::scale(hz, -1.0), hy),
            (math::scale(hx, -1.0), hz, hy),
            (hy, hx, math::scale(hz, -1.0)),
            (math::scale(hy, -1.0), hx, hz),
            (hz, hx, hy),
            (math::scale(hz, -1.0), math::scale(hx, -1.0), hy),
        ];
        for (n, u, v) in faces {
            let c = math::add(mid, n);
            let corner =
                |su: f64, sv: f64| math::add(c, math::add(math::scale(u, su), math::scale(v, sv)));
            self.quad(
                [
                    corner(-1.0, -1.0),
                    corner(1.0, -1.0),
                    corner(1.0, 1.0),
                    corner(-1.0, 1.0),
                ],
                [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]],
            );
        }
    }

    /// A leaf card: a `width × length` quad whose bottom edge is centred on `base`, running
    /// along unit `side` (width) and unit `axis` (length, perpendicular to `side`). The whole
    /// leaf texture is mapped onto it: the bottom edge (where the twig enters) is v = 1, the top
    /// edge v = 0; `mirror` flips u.
    pub(crate) fn card(
        &mut self,
        base: V3,
        side: V3,
        axis: V3,
        width: f64,
        length: f64,
        mirror: bool,
    ) {
        let (u0, u1) = if mirror { (1.0, 0.0) } else { (0.0, 1.0) };
        self.card_with_uvs(
            base,
            side,
            axis,
            [width, length],
            [[u0, 1.0], [u1, 1.0], [u1, 0.0], [u0, 0.0]],
        );
    }

    /// A leaf card as [`card`](Self::card), `size` = `[width, length]`, with the UVs `uvs` of
    /// its corners bottom left, bottom right, top right, top left (bottom = at `base`).
    pub(crate) fn card_with_uvs(
        &mut self,
        base: V3,
        side: V3,
        axis: V3,
        size: [f64; 2],
        uvs: [[f64; 2]; 4],
    ) {
        let hs = math::scale(side, 0.5 * size[0]);
        let up = math::scale(axis, size[1]);
        let bl = math::sub(base, hs);
        let br = math::add(base, hs);
        self.quad([bl, br, math::add(br, up), math::add(bl, up)], uvs);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_normals_point_outwards_and_match_winding() {
        let mut m = Mesh::default();
        let (s, c) = math::sin_cos(0.3);
        m.upright_box([1.0, 0.0, 2.0], [c, 0.0, s], [-s, 0.0, c], [0.2, 0.3], 2.0);
        assert_eq!(m.triangle_count(), 12);
        let centre = [1.0, 1.0, 2.0];
        for t in m.indices.chunks(3) {
            let p = |i: u32| {
                let q = m.positions[i as usize];
                [q[0] as f64, q[1] as f64, q[2] as f64]
            };
            let (a, b, d) = (p(t[0]), p(t[1]), p(t[2]));
            let n = math::cross(math::sub(b, a), math::sub(d, a));
            let mid = math::scale(math::add(math::add(a, b), d), 1.0 / 3.0);
            assert!(math::dot(n, math::sub(mid, centre)) > 0.0);
            let stored = m.normals[t[0] as usize];
            let stored = [stored[0] as f64, stored[1] as f64, stored[2] as f64];
            assert!(math::dot(n, stored) > 0.0);
        }
    }
}
