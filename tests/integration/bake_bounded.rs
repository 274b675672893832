//! The bake's cost is bounded by its output, not by the UV span (issue 14): quads whose UVs span
//! 10³ to 10⁷ texture repeats bake quickly (in the library and through the binary, under the
//! 3 GiB address cap); micro-triangles that contain a whole texture period take the period's
//! lean; the bounded classification stays conservative (dense alpha tests) and equals the
//! unbounded per-square walk (rebuilt here as the oracle) wherever that walk is within the work
//! bound; and a bake whose estimate is past the limit is refused, naming the triangle.

use std::time::{Duration, Instant};

use glam::{DVec2, Vec2, Vec3};
use ommscope::micromap::alpha::{AlphaTest, AlphaTexture, Filter, Texels, Wrap};
use ommscope::micromap::bake::grid::{AlphaMargin, SquareClass, SquareGrid};
use ommscope::micromap::bake::polygon::{Bilinear, Polygon};
use ommscope::micromap::bake::{LevelChoice, Mode, TriangleBaker, Verdict, leaf_work_bound};
use ommscope::micromap::index::{Level, MicroTriangle};
use ommscope::micromap::state::{Format, OpacityState};
use ommscope::scene::bake::{BakeError, BakeSettings, bake_scene};
use ommscope::scene::{AlphaMode, Material, Sampler, Scene, Texture, TextureBinding, Triangle};
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};
use serde_json::json;

use super::capped::run_capped;

const SIZE: u32 = 16;

/// A 16×16 alpha pattern: random texel values (`noise`), or a smooth blob that is opaque on
/// about three quarters of the texels.
fn pattern(noise: bool) -> Vec<f32> {
    let mut rng = SmallRng::seed_from_u64(14);
    (0..SIZE * SIZE)
        .map(|k| {
            if noise {
                rng.random_range(0..=255u8) as f32 / 255.0
            } else {
                let (x, y) = ((k % SIZE) as f32 + 0.5, (k / SIZE) as f32 + 0.5);
                let d = ((x - 4.0).powi(2) + (y - 4.0).powi(2)).sqrt();
                (d / 8.0).clamp(0.0, 1.0)
            }
        })
        .collect()
}

fn share_opaque(texels: &[f32]) -> f64 {
    texels.iter().filter(|&&a| a >= 0.5).count() as f64 / texels.len() as f64
}

/// The two corner-UV triangles of a quad whose UVs run over `0..repeats` on both axes.
fn quad_uvs(repeats: f32) -> [[[f32; 2]; 3]; 2] {
    let r = repeats;
    [
        [[0.0, 0.0], [r, 0.0], [0.0, r]],
        [[r, r], [0.0, r], [r, 0.0]],
    ]
}

/// A MASK quad (cutoff 0.5) over a 16×16 texture whose UVs span `repeats` on both axes.
fn quad_scene(repeats: f32, texels: &[f32], wrap: Wrap, filter: Filter) -> Scene {
    let texture = Texture {
        name: "pattern".into(),
        width: SIZE,
        height: SIZE,
        rgba8: texels
            .iter()
            .map(|&a| [255, 255, 255, (a * 255.0).round() as u8])
            .collect(),
        alpha: texels.to_vec(),
        has_alpha: true,
    };
    let material = Material {
        name: "tiled".into(),
        alpha_mode: AlphaMode::Mask { cutoff: 0.5 },
        base_color_factor: [1.0; 4],
        base_color_texture: Some(TextureBinding {
            texture: 0,
            sampler: Sampler {
                wrap_s: wrap,
                wrap_t: wrap,
                filter,
            },
            tex_coord: 0,
        }),
        double_sided: true,
        transmission: 0.0,
        transmission_texture: false,
        volume: None,
        emissive: [0.0; 3],
    };
    let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)];
    let uv = quad_uvs(repeats);
    let v2 = |t: [[f32; 2]; 3]| t.map(|[u, v]| Vec2::new(u, v));
    Scene {
        name: format!("quad of {repeats} repeats"),
        triangles: vec![
            Triangle {
                positions: [p[0], p[1], p[2]],
                uvs: v2(uv[0]),
                material: 0,
            },
            Triangle {
                positions: [p[3], p[2], p[1]],
                uvs: v2(uv[1]),
                material: 0,
            },
        ],
        materials: vec![material],
        textures: vec![texture],
        lights: vec![],
        warnings: vec![],
        ..Scene::default()
    }
}

fn settings(level: LevelChoice, format: Format) -> BakeSettings {
    BakeSettings {
        level,
        format,
        ..BakeSettings::default()
    }
}

fn level(l: u32) -> Level {
    Level::new(l).unwrap()
}

/// Every state of every masked triangle of a bake.
fn all_states(bake: &ommscope::scene::bake::Bake) -> Vec<OpacityState> {
    let m = &bake.micromaps;
    m.entries
        .iter()
        .flat_map(|e| (0..e.level.micro_triangle_count()).map(move |i| m.state(e, i).unwrap()))
        .collect()
}

/// Bakes `scene` once and returns the bake and its wall time.
fn timed(scene: &Scene, s: &BakeSettings) -> (ommscope::scene::bake::Bake, Duration) {
    let t = Instant::now();
    let bake = bake_scene(scene, s, &|_, _| {}).unwrap();
    (bake, t.elapsed())
}

#[test]
fn ten_million_repeats_bake_at_level_12_and_auto_level_in_well_under_a_second() {
    let texels = pattern(false);
    let lean_opaque = share_opaque(&texels) >= 0.5;
    assert!(lean_opaque, "the blob is mostly opaque");
    let scene = quad_scene(1e7, &texels, Wrap::Repeat, Filter::Bilinear);
    for (choice, format) in [
        (LevelChoice::Fixed(level(12)), Format::FourState),
        (LevelChoice::Fixed(level(12)), Format::TwoState),
        (LevelChoice::default(), Format::FourState),
    ] {
        let (bake, elapsed) = timed(&scene, &settings(choice, format));
        eprintln!("1e7 repeats, {choice:?}, {format:?}: {elapsed:?}");
        // Generous for a debug build on a shared machine; optimised builds take about 0.03 s
        // (measured figures in `micromap::bake`'s module docs).
        assert!(elapsed < Duration::from_secs(5), "{choice:?}: {elapsed:?}");
        assert_eq!(bake.micro_triangles, 2 << 24, "both triangles at level 12");
        // Every micro-triangle spans thousands of periods: unknown, leaning as the period.
        let want = match format {
            Format::FourState => OpacityState::UnknownOpaque,
            Format::TwoState => OpacityState::Opaque,
        };
        assert!(all_states(&bake).iter().all(|&s| s == want), "{choice:?}");
    }
}

#[test]
fn spans_of_a_thousand_and_a_hundred_thousand_repeats_bake_in_seconds() {
    let texels = pattern(true);
    for (repeats, l) in [(1e5f32, 12), (1e4, 12), (1e3, 10)] {
        for wrap in [Wrap::Repeat, Wrap::MirroredRepeat, Wrap::ClampToEdge] {
            let scene = quad_scene(repeats, &texels, wrap, Filter::Bilinear);
            let s = settings(LevelChoice::Fixed(level(l)), Format::FourState);
            let (bake, elapsed) = timed(&scene, &s);
            eprintln!("{repeats} repeats, {wrap:?}, level {l}: {elapsed:?}");
            assert!(
                elapsed < Duration::from_secs(5),
                "{repeats} {wrap:?}: {elapsed:?}"
            );
            assert_eq!(bake.micro_triangles, 2 << (2 * l));
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The oracle: the unbounded per-square walk, as the baker did it before issue 14
// ---------------------------------------------------------------------------------------------

/// Texel-space corners of micro-triangle `tri` of the triangle with UVs `uvs`.
fn texel_corners(tex: &AlphaTexture, uvs: &[[f32; 2]; 3], tri: &MicroTriangle) -> [DVec2; 3] {
    let shift = match tex.filter {
        Filter::Bilinear => 0.5,
        Filter::Nearest => 0.0,
    };
    let p = uvs.map(|uv| {
        DVec2::new(
            uv[0] as f64 * tex.width as f64 - shift,
            uv[1] as f64 * tex.height as f64 - shift,
        )
    });
    let n = tri.level.segments() as f64;
    tri.corners.map(|c| {
        let (u, v) = (c[0] as f64 / n, c[1] as f64 / n);
        p[0] + (p[1] - p[0]) * u + (p[2] - p[0]) * v
    })
}

fn floor(x: f64) -> i64 {
    x.floor() as i64
}

/// The verdict of the walk over every square that `q` (grown by the position margin) overlaps,
/// and the number of squares in its grown bounding box.
fn walk(
    baker: &TriangleBaker,
    grid: &SquareGrid,
    tex: &AlphaTexture,
    q: &[DVec2; 3],
) -> (Verdict, u64) {
    walk_with(baker, grid, tex, q, baker.margin)
}

/// [`walk`] with the alpha margin `margin` (the grid built with the same).
fn walk_with(
    baker: &TriangleBaker,
    grid: &SquareGrid,
    tex: &AlphaTexture,
    q: &[DVec2; 3],
    margin: AlphaMargin,
) -> (Verdict, u64) {
    let grid = grid.view(tex);
    let eps = baker.position_margin;
    let cutoff = baker.test().cutoff as f64;
    let lo = q[0].min(q[1]).min(q[2]);
    let hi = q[0].max(q[1]).max(q[2]);
    let (i0, i1) = (floor(lo.x - eps), floor(hi.x + eps));
    let (j0, j1) = (floor(lo.y - eps), floor(hi.y + eps));
    let squares = (i1 - i0 + 1) as u64 * (j1 - j0 + 1) as u64;
    let tri = Polygon::triangle(q);
    let (mut opaque, mut transparent) = (false, false);
    for j in j0..=j1 {
        let strip = tri
            .clip(1, j as f64 - eps, true)
            .clip(1, j as f64 + 1.0 + eps, false);
        let Some((x0, x1)) = strip.extent(0) else {
            continue;
        };
        for i in floor(x0 - eps)..=floor(x1 + eps) {
            match grid.class(i, j) {
                SquareClass::Opaque => opaque = true,
                SquareClass::Transparent => transparent = true,
                SquareClass::Mixed if tex.filter == Filter::Nearest => {
                    return (Verdict::Mixed, squares);
                }
                SquareClass::Mixed => {
                    let part = tri.clip_to_square(i as f64, j as f64);
                    if part.is_empty() {
                        continue;
                    }
                    let c = [
                        tex.texel(i, j) as f64,
                        tex.texel(i + 1, j) as f64,
                        tex.texel(i, j + 1) as f64,
                        tex.texel(i + 1, j + 1) as f64,
                    ];
                    let (a, b) = Bilinear::new(i as f64, j as f64, c).range(&part);
                    let spread = c.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                        - c.iter().copied().fold(f64::INFINITY, f64::min);
                    let m = margin.at(spread);
                    if a >= cutoff + m {
                        opaque = true;
                    } else if b <= cutoff - m {
                        transparent = true;
                    } else {
                        return (Verdict::Mixed, squares);
                    }
                }
            }
        }
    }
    let v = match (opaque, transparent) {
        (true, false) => Verdict::Opaque,
        (false, true) => Verdict::Transparent,
        _ => Verdict::Mixed,
    };
    (v, squares)
}

fn uv_at(uvs: &[[f32; 2]; 3], b: [f64; 2]) -> [f32; 2] {
    let (u, v) = (b[0] as f32, b[1] as f32);
    let w = 1.0 - u - v;
    [
        w * uvs[0][0] + u * uvs[1][0] + v * uvs[2][0],
        w * uvs[0][1] + u * uvs[1][1] + v * uvs[2][1],
    ]
}

/// Barycentric points on micro-triangle `tri`: the corners and centroids of its level-3
/// sub-triangles (64 centroids and their 45 corners).
fn dense_points(tri: &MicroTriangle) -> Vec<[f64; 2]> {
    let n = tri.level.segments() as f64;
    let c = tri.corners.map(|k| [k[0] as f64 / n, k[1] as f64 / n]);
    let sub = Level::new(3).unwrap();
    let mut out = Vec::new();
    for i in 0..sub.micro_triangle_count() {
        let s = MicroTriangle::from_index(i, sub).unwrap();
        let m = sub.segments() as f64;
        let mut pts = vec![s.centroid()];
        pts.extend(s.corners.map(|k| [k[0] as f64 / m, k[1] as f64 / m]));
        for [su, sv] in pts {
            let sw = 1.0 - su - sv;
            out.push([
                sw * c[0][0] + su * c[1][0] + sv * c[2][0],
                sw * c[0][1] + su * c[1][1] + sv * c[2][1],
            ]);
        }
    }
    out
}

#[test]
fn known_states_hold_at_dense_points_and_equal_the_per_square_walk() {
    let (mut compared, mut within, mut beyond_known, mut beyond_unknown) = (0, 0, 0, 0);
    for noise in [true, false] {
        let texels = pattern(noise);
        for wrap in [Wrap::Repeat, Wrap::MirroredRepeat, Wrap::ClampToEdge] {
            for filter in [Filter::Bilinear, Filter::Nearest] {
                let tex = AlphaTexture {
                    width: SIZE,
                    height: SIZE,
                    texels: Texels::F32(&texels),
                    wrap_s: wrap,
                    wrap_t: wrap,
                    filter,
                };
                let test = AlphaTest {
                    texture: Some(tex),
                    constant: 1.0,
                    cutoff: 0.5,
                };
                // Spans of a few repeats, off the period grid, and one shifted far out.
                for (offset, repeats) in [(0.0f32, 3.0f32), (-1.37, 4.6), (250.3, 2.2)] {
                    let baker = TriangleBaker::new(test, offset.abs() + repeats);
                    let grid = SquareGrid::new(&tex, 0.5, baker.margin).unwrap();
                    for uvs in quad_uvs(repeats) {
                        let uvs = uvs.map(|[u, v]| [u + offset, v + offset]);
                        for l in 3..=5 {
                            for format in [Format::FourState, Format::TwoState] {
                                let states = baker.bake(uvs, level(l), format, Mode::Exact);
                                for (i, &s) in states.iter().enumerate() {
                                    let tri =
                                        MicroTriangle::from_index(i as u32, level(l)).unwrap();
                                    let q = texel_corners(&tex, &uvs, &tri);
                                    let (old, squares) = walk(&baker, &grid, &tex, &q);
                                    let bound = leaf_work_bound(level(l)) as u64;
                                    if format == Format::FourState {
                                        let new = match s {
                                            OpacityState::Opaque => Verdict::Opaque,
                                            OpacityState::Transparent => Verdict::Transparent,
                                            _ => Verdict::Mixed,
                                        };
                                        compared += 1;
                                        // Within the bound the bake equals the walk; leaves past
                                        // 64 squares take the split path (counted apart).
                                        if squares <= bound {
                                            assert_eq!(new, old, "{wrap:?} {filter:?} l{l} #{i}");
                                        } else {
                                            assert!(new == old || new == Verdict::Mixed);
                                            beyond_unknown += (new != old) as usize;
                                        }
                                        if squares <= 64 {
                                            within += 1;
                                        } else {
                                            beyond_known += 1;
                                        }
                                        // Known states hold at dense points (the f32 test).
                                        if matches!(
                                            s,
                                            OpacityState::Opaque | OpacityState::Transparent
                                        ) {
                                            for b in dense_points(&tri) {
                                                let passes = test.passes(uv_at(&uvs, b));
                                                assert_eq!(
                                                    passes,
                                                    s == OpacityState::Opaque,
                                                    "{wrap:?} {filter:?} l{l} #{i} at {b:?}"
                                                );
                                            }
                                        }
                                    } else if old != Verdict::Mixed {
                                        // 2-state: known micro-triangles keep their state.
                                        let want = if old == Verdict::Opaque {
                                            OpacityState::Opaque
                                        } else {
                                            OpacityState::Transparent
                                        };
                                        if squares <= bound {
                                            assert_eq!(s, want, "2-state {wrap:?} l{l} #{i}");
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    eprintln!(
        "compared {compared} micro-triangles: {within} walked square by square, \
         {beyond_known} larger (split into sub-triangles), {beyond_unknown} given up at the bound"
    );
    assert!(
        within > 0 && beyond_known + beyond_unknown > 0,
        "both paths exercised"
    );
    // At these coarse levels the bound is 4096 squares or more: nothing is given up.
    assert_eq!(beyond_unknown, 0, "{beyond_unknown} given up");
}

#[test]
fn micro_triangles_containing_a_whole_period_take_its_lean() {
    for noise in [false, true] {
        let texels = pattern(noise);
        let share = share_opaque(&texels);
        // The blob is mostly opaque; invert it for the other lean.
        for invert in [false, true] {
            let texels: Vec<f32> = texels
                .iter()
                .map(|&a| if invert { 1.0 - a } else { a })
                .collect();
            let leans_opaque = if invert {
                texels.iter().filter(|&&a| a >= 0.5).count() * 2 >= texels.len()
            } else {
                share >= 0.5
            };
            for wrap in [Wrap::Repeat, Wrap::MirroredRepeat] {
                let tex = AlphaTexture {
                    width: SIZE,
                    height: SIZE,
                    texels: Texels::F32(&texels),
                    wrap_s: wrap,
                    wrap_t: wrap,
                    filter: Filter::Bilinear,
                };
                let test = AlphaTest {
                    texture: Some(tex),
                    constant: 1.0,
                    cutoff: 0.5,
                };
                // 64 repeats at level 2: micro-triangle legs of 16 periods.
                let baker = TriangleBaker::new(test, 64.0);
                let grid = SquareGrid::new(&tex, 0.5, baker.margin).unwrap();
                for uvs in quad_uvs(64.0) {
                    for (format, want) in [
                        (
                            Format::FourState,
                            if leans_opaque {
                                OpacityState::UnknownOpaque
                            } else {
                                OpacityState::UnknownTransparent
                            },
                        ),
                        (
                            Format::TwoState,
                            if leans_opaque {
                                OpacityState::Opaque
                            } else {
                                OpacityState::Transparent
                            },
                        ),
                    ] {
                        let states = baker.bake(uvs, level(2), format, Mode::Exact);
                        for (i, &s) in states.iter().enumerate() {
                            assert_eq!(s, want, "noise {noise} invert {invert} {wrap:?} #{i}");
                            // The unbounded walk agrees that it is mixed.
                            let tri = MicroTriangle::from_index(i as u32, level(2)).unwrap();
                            let (old, _) =
                                walk(&baker, &grid, &tex, &texel_corners(&tex, &uvs, &tri));
                            assert_eq!(old, Verdict::Mixed);
                        }
                    }
                }
            }
        }
    }
}

/// The baker over `texels` under `wrap`, for UVs up to 10⁵.
fn huge_magnitude_baker(texels: &[f32], wrap: Wrap) -> (TriangleBaker<'_>, AlphaTexture<'_>) {
    let tex = AlphaTexture {
        width: SIZE,
        height: SIZE,
        texels: Texels::F32(texels),
        wrap_s: wrap,
        wrap_t: wrap,
        filter: Filter::Bilinear,
    };
    let test = AlphaTest {
        texture: Some(tex),
        constant: 1.0,
        cutoff: 0.5,
    };
    let baker = TriangleBaker::new(test, 1e5);
    assert!(baker.alpha_margin > 0.5, "the widest margin covers [0, 1]");
    assert!(
        baker.margin.at(0.0) < 1e-5,
        "a flat square keeps the blend's margin"
    );
    (baker, tex)
}

#[test]
fn huge_magnitudes_under_clamp_leave_nothing_decidable_and_take_the_texture_lean() {
    // Every texel lies within the widest margin of the cutoff: the bake gives up at once and
    // takes the texture's lean; the per-square walk with that widest margin cannot decide
    // anything either.
    let texels = pattern(false);
    let want = if share_opaque(&texels) >= 0.5 {
        OpacityState::UnknownOpaque
    } else {
        OpacityState::UnknownTransparent
    };
    let (baker, tex) = huge_magnitude_baker(&texels, Wrap::ClampToEdge);
    let grid = SquareGrid::new(&tex, 0.5, baker.margin).unwrap();
    assert!(grid.is_undecidable());
    let widest = SquareGrid::new(&tex, 0.5, baker.alpha_margin).unwrap();
    for uvs in quad_uvs(1e5) {
        let states = baker.bake(uvs, level(3), Format::FourState, Mode::Exact);
        for (i, &s) in states.iter().enumerate() {
            assert_eq!(s, want, "#{i}");
            let tri = MicroTriangle::from_index(i as u32, level(3)).unwrap();
            let q = texel_corners(&tex, &uvs, &tri);
            let (walked, _) = walk_with(&baker, &widest, &tex, &q, baker.alpha_margin.into());
            assert_eq!(walked, Verdict::Mixed, "the walk cannot decide it either");
        }
    }
}

#[test]
fn huge_magnitudes_with_no_flat_square_leave_nothing_decidable_and_take_the_texture_lean() {
    // A 0.4 / 0.6 checkerboard under repeat: every square's corners spread 0.2 (under clamp
    // the four outside corners would be flat), so at 10⁵ repeats every square's margin covers
    // its range and the whole bake takes the texture's lean at once.
    let texels: Vec<f32> = (0..SIZE * SIZE)
        .map(|k| {
            if (k % SIZE + k / SIZE).is_multiple_of(2) {
                0.4
            } else {
                0.6
            }
        })
        .collect();
    let want = if share_opaque(&texels) >= 0.5 {
        OpacityState::UnknownOpaque
    } else {
        OpacityState::UnknownTransparent
    };
    let (baker, tex) = huge_magnitude_baker(&texels, Wrap::Repeat);
    let grid = SquareGrid::new(&tex, 0.5, baker.margin).unwrap();
    assert!(grid.is_undecidable());
    for uvs in quad_uvs(1e5) {
        let states = baker.bake(uvs, level(3), Format::FourState, Mode::Exact);
        for (i, &s) in states.iter().enumerate() {
            assert_eq!(s, want, "#{i}");
            let tri = MicroTriangle::from_index(i as u32, level(3)).unwrap();
            let (walked, _) = walk(&baker, &grid, &tex, &texel_corners(&tex, &uvs, &tri));
            assert_eq!(walked, Verdict::Mixed, "the walk cannot decide it either");
        }
    }
}

#[test]
fn a_bake_past_the_work_limit_is_refused_naming_the_triangle() {
    let scene = quad_scene(1000.0, &pattern(true), Wrap::ClampToEdge, Filter::Bilinear);
    let mut s = settings(LevelChoice::Fixed(level(6)), Format::FourState);
    s.max_work = 1000;
    let err = bake_scene(&scene, &s, &|_, _| {}).unwrap_err();
    let BakeError::TooMuchWork {
        inputs,
        triangle,
        span_u,
        span_v,
        level: l,
        total,
        limit,
        work,
        ..
    } = &err
    else {
        panic!("expected TooMuchWork, got {err}");
    };
    assert!(*triangle < 2);
    assert_eq!(*inputs, 2);
    assert_eq!((*span_u, *span_v, *l, *limit), (1000.0, 1000.0, 6, 1000));
    assert!(
        *total > 1000 && *work <= *total && 2 * *work >= *total,
        "{err}"
    );
    let text = err.to_string();
    assert!(
        text.contains(&format!("triangle {triangle} (material 'tiled')")),
        "{text}"
    );
    for needle in [
        "2 distinct triangles",
        "triangle ",
        "1000 × 1000 texture repeats",
        "--max-bake-work",
        "level 6",
    ] {
        assert!(text.contains(needle), "{needle:?} not in {text}");
    }
    // Raised to the estimate, it bakes.
    s.max_work = *total;
    let bake = bake_scene(&scene, &s, &|_, _| {}).unwrap();
    assert_eq!(bake.micro_triangles, 2 << 12);
}

// ---------------------------------------------------------------------------------------------
// Through the binary
// ---------------------------------------------------------------------------------------------

/// A .gltf (data-URI buffer and PNG) of the quad of `repeats` repeats over the blob pattern.
fn quad_gltf(repeats: f32) -> Vec<u8> {
    let r = repeats;
    let mut bin: Vec<u8> = Vec::new();
    for f in [0f32, 0., 0., 1., 0., 0., 0., 1., 0., 1., 1., 0.] {
        bin.extend(f.to_le_bytes());
    }
    for f in [0f32, 0., r, 0., 0., r, r, r] {
        bin.extend(f.to_le_bytes());
    }
    for i in [0u16, 1, 2, 3, 2, 1] {
        bin.extend(i.to_le_bytes());
    }
    let alpha: Vec<u8> = pattern(false)
        .iter()
        .flat_map(|&a| [255, (a * 255.0).round() as u8])
        .collect();
    let image: image::ImageBuffer<image::LumaA<u8>, Vec<u8>> =
        image::ImageBuffer::from_raw(SIZE, SIZE, alpha).unwrap();
    let mut png = std::io::Cursor::new(Vec::new());
    image.write_to(&mut png, image::ImageFormat::Png).unwrap();
    let b64 = |b: &[u8]| base64::encode(b);
    let doc = json!({
        "asset": { "version": "2.0" },
        "buffers": [{
            "byteLength": bin.len(),
            "uri": format!("data:application/octet-stream;base64,{}", b64(&bin))
        }],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": 48 },
            { "buffer": 0, "byteOffset": 48, "byteLength": 32 },
            { "buffer": 0, "byteOffset": 80, "byteLength": 12 }
        ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
              "min": [0, 0, 0], "max": [1, 1, 0] },
            { "bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2" },
            { "bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR" }
        ],
        "images": [{ "uri": format!("data:image/png;base64,{}", b64(png.get_ref())) }],
        "textures": [{ "source": 0 }],
        "materials": [{
            "name": "tiled", "alphaMode": "MASK",
            "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 } }
        }],
        "meshes": [{ "name": "Quad", "primitives": [{
            "attributes": { "POSITION": 0, "TEXCOORD_0": 1 }, "indices": 2, "material": 0
        }] }],
        "nodes": [{ "mesh": 0 }],
        "scenes": [{ "nodes": [0] }],
        "scene": 0
    });
    serde_json::to_vec(&doc).unwrap()
}

/// A scene file in a fresh temporary folder (removed on drop).
struct SceneFile(std::path::PathBuf);

impl SceneFile {
    fn new(tag: &str, bytes: &[u8]) -> SceneFile {
        let dir = std::env::temp_dir().join(format!(
            "ommscope-bake-bounded-{}-{tag}",
            std::process::id()
        ));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("quad.gltf");
        std::fs::write(&path, bytes).unwrap();
        SceneFile(path)
    }

    fn path(&self) -> &str {
        self.0.to_str().unwrap()
    }
}

impl Drop for SceneFile {
    fn drop(&mut self) {
        if let Some(dir) = self.0.parent() {
            let _ = std::fs::remove_dir_all(dir);
        }
    }
}

#[test]
fn stats_on_ten_million_repeats_ends_in_seconds_under_the_address_cap() {
    let file = SceneFile::new("1e7", &quad_gltf(1e7));
    for extra in [&["--level", "12"][..], &[][..]] {
        let mut args = vec!["stats", file.path(), "--json"];
        args.extend(extra);
        let run = run_capped(&args, Duration::from_secs(60));
        run.assert_success();
        eprintln!("stats {extra:?}: {:?}", run.elapsed);
        assert!(
            run.elapsed < Duration::from_secs(5),
            "{extra:?}: {:?}",
            run.elapsed
        );
        let stats: serde_json::Value = serde_json::from_str(&run.stdout).unwrap();
        assert_eq!(stats["masked_triangles"], 2, "{}", run.stdout);
    }
}

#[test]
fn stats_past_the_work_limit_names_the_triangle_and_the_flag_raises_it() {
    let file = SceneFile::new("limit", &quad_gltf(1000.0));
    let path = file.path();
    let run = run_capped(
        &["stats", path, "--level", "6", "--max-bake-work", "100"],
        Duration::from_secs(60),
    );
    run.assert_error(&[
        "2 distinct triangles",
        "triangle ",
        "1000 × 1000 texture repeats",
        "--max-bake-work",
        "level 6",
    ]);
    run_capped(
        &[
            "stats",
            path,
            "--level",
            "6",
            "--max-bake-work",
            "100000000",
        ],
        Duration::from_secs(60),
    )
    .assert_success();
    // Zero is refused by the argument's range.
    let zero = run_capped(
        &["stats", path, "--level", "6", "--max-bake-work", "0"],
        Duration::from_secs(60),
    );
    assert_eq!(zero.code, Some(2), "{zero:#?}");
}

/// On the shared scenes' real triangles (slivers included) at the automatic level, the bounded
/// classification calls every micro-triangle what the unbounded per-square walk calls it: at
/// coarse levels a triangle's micro-triangles share a larger budget
/// (`TRIANGLE_WORK_BUDGET`), so no tightness is lost where the old walk was affordable.
#[test]
fn on_the_shared_scenes_the_bake_equals_the_unbounded_walk() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/scenes");
    let mut compared = 0u64;
    for name in [
        "GlassVaseFlowers/GlassVaseFlowers.gltf",
        "AlphaBlendModeTest/AlphaBlendModeTest.gltf",
    ] {
        let path = dir.join(name);
        if !path.exists() {
            eprintln!("SKIPPED: {} is not here", path.display());
            continue;
        }
        let scene = ommscope::scene::load::load_path(&path).unwrap();
        let choice = LevelChoice::default();
        for (m, mat) in scene.materials.iter().enumerate() {
            if !matches!(mat.alpha_mode, AlphaMode::Mask { .. }) {
                continue;
            }
            let AlphaMode::Mask { cutoff } = mat.alpha_mode else {
                continue;
            };
            let Some(source) = scene.alpha_source(m) else {
                continue;
            };
            let test = source.test(cutoff);
            let Some(tex) = test.texture else { continue };
            let triangles: Vec<_> = scene
                .triangles
                .iter()
                .filter(|t| t.material as usize == m)
                .collect();
            let magnitude = triangles
                .iter()
                .flat_map(|t| t.uvs)
                .map(|uv| uv.abs().max_element())
                .fold(0.0f32, f32::max);
            let baker = TriangleBaker::new(test, magnitude);
            let grid = SquareGrid::new(&tex, cutoff as f64, baker.margin).unwrap();
            for t in triangles.iter().take(3000) {
                let uvs = t.uvs.map(|p| [p.x, p.y]);
                let l = choice.level_for(uvs, tex.width, tex.height);
                if l.get() > 6 {
                    continue;
                }
                let states = baker.bake(uvs, l, Format::FourState, Mode::Exact);
                for (i, &s) in states.iter().enumerate() {
                    let tri = MicroTriangle::from_index(i as u32, l).unwrap();
                    let (old, _) = walk(&baker, &grid, &tex, &texel_corners(&tex, &uvs, &tri));
                    let new = match s {
                        OpacityState::Opaque => Verdict::Opaque,
                        OpacityState::Transparent => Verdict::Transparent,
                        _ => Verdict::Mixed,
                    };
                    assert_eq!(new, old, "{name} material {m} level {} #{i}", l.get());
                    compared += 1;
                }
            }
        }
    }
    eprintln!("compared {compared} micro-triangles with the unbounded walk");
}
