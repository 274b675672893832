//! Trees: a box trunk and a crown of leaf cards.

use std::f64::consts::TAU;

use super::math::{self, Rng, V3};
use super::mesh::Mesh;

/// Where a tree stands and how big it is (metres).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Tree {
    /// The foot of the trunk, on the ground.
    pub foot: V3,
    /// Trunk height; the crown is centred on the trunk's top.
    pub trunk_height: f64,
    /// Half the trunk's width.
    pub trunk_half: f64,
    /// Radius of the crown (the cards reach about 1.5 times as far).
    pub crown_radius: f64,
    /// The trunk's turn about +Y, radians.
    pub yaw: f64,
}

impl Tree {
    pub(crate) fn crown_centre(&self) -> V3 {
        math::add(self.foot, [0.0, self.trunk_height, 0.0])
    }

    /// The trunk, baked into `mesh` (12 triangles).
    pub(crate) fn trunk(&self, mesh: &mut Mesh) {
        let (s, c) = math::sin_cos(self.yaw);
        mesh.upright_box(
            self.foot,
            [c, 0.0, -s],
            [s, 0.0, c],
            [self.trunk_half, self.trunk_half],
            self.trunk_height,
        );
    }

    /// `cards` leaf cards around the crown centre, each square, 0.55–0.8 crown radii on a
    /// side, its stalk end 0.15–0.7 radii from the centre and its tip pointing outwards (and
    /// a little upwards), turned at random about its own axis (2 triangles each), the whole
    /// leaf texture on each, mirrored at random.
    pub(crate) fn crown(&self, mesh: &mut Mesh, cards: usize, rng: &mut Rng) {
        self.crown_with(cards, rng, |rng, card| {
            let mirror = rng.next_u64() & 1 == 1;
            mesh.card(
                card.base, card.side, card.axis, card.size, card.size, mirror,
            );
        });
    }

    /// The frames of [`crown`](Self::crown)'s `cards` cards, each handed to `place` with the
    /// generator (which `place` may draw from) as soon as it is drawn.
    pub(crate) fn crown_with(
        &self,
        cards: usize,
        rng: &mut Rng,
        mut place: impl FnMut(&mut Rng, CardFrame),
    ) {
        let centre = self.crown_centre();
        let r = self.crown_radius;
        for _ in 0..cards {
            let y = rng.range(-0.6, 1.0);
            let (s, c) = math::sin_cos(rng.range(0.0, TAU));
            let ring = (1.0 - y * y).sqrt();
            let out = [ring * c, y, ring * s];
            let base = math::add(centre, math::scale(out, r * rng.range(0.15, 0.7)));
            let axis = math::normalize_or(math::add(out, [0.0, 0.3, 0.0]), [0.0, 1.0, 0.0]);
            let (hs, hc) = math::sin_cos(rng.range(0.0, TAU));
            let h = [hc, 0.0, hs];
            let side = math::normalize_or(
                math::sub(h, math::scale(axis, math::dot(h, axis))),
                math::normalize_or(math::cross([0.0, 1.0, 0.0], axis), [1.0, 0.0, 0.0]),
            );
            let size = r * rng.range(0.55, 0.8);
            place(
                rng,
                CardFrame {
                    base,
                    side,
                    axis,
                    size,
                },
            );
        }
    }
}

/// Where a leaf card of a crown goes (see [`Mesh::card`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct CardFrame {
    /// The middle of its bottom edge (metres).
    pub base: V3,
    /// Unit vector along its width.
    pub side: V3,
    /// Unit vector along its length, perpendicular to `side`.
    pub axis: V3,
    /// The side of the square the whole leaf texture would cover (metres).
    pub size: f64,
}
