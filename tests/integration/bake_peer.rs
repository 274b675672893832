//! Our exact baker against meshoptimizer's opacity-map rasterizer (`meshopt` 0.7.0), micro-
//! triangle by micro-triangle, on binary masks under meshoptimizer's rules (UNORM8 alpha,
//! clamp-to-edge bilinear for UVs inside `[0, 1]`, cutoff 0.5; `ommscope::bench::bake_peer`).
//!
//! Each micro-triangle has a class in each baker: known opaque, known transparent or unknown.
//! meshoptimizer is a sampling estimator (corners, centroid and, on large micro-triangles, up to
//! 7 points per edge), so it can call known a micro-triangle whose alpha crosses the cutoff
//! between its samples; and it rounds each sample position to 1/256 texel. Every disagreement is
//! checked against an independent brute-force oracle: the exact range of the clamp-to-edge
//! bilinear alpha over the micro-triangle, from every candidate for an extreme (its corners,
//! where its edges cross the texel-centre grid lines, the vertex of the quadratic that alpha is
//! along each edge piece, and the texel centres inside it), cross-checked by a dense barycentric
//! lattice. A disagreement is explained when
//!
//! - ours is unknown and the region truly reaches the cutoff: the alpha test changes on it
//!   (mixed), or it comes within our f32 margins of 0.5 without crossing (touches; then
//!   meshoptimizer's known state must be the side it is on). Our margins guard the f32 alpha
//!   test of a hit shader: `2^-19 · size` texels of position and `2^-20 + 2 · position` of
//!   alpha, about 0.0005 texel and 0.001 at 256², 0.002 and 0.004 at 1024², where UNORM8 texels
//!   of 127 and 128 (0.498 and 0.502) already count as touching;
//! - or ours is known, the oracle confirms it, and the alpha comes within meshoptimizer's
//!   rounding (1/128 of alpha: a shift of 1/512 texel plus f32 position error on each axis,
//!   bilinear alpha moving at most 1 per texel per axis) of the cutoff, so that its rounded
//!   samples can land across.
//!
//! Where both are known they must agree exactly. The same holds on the shared scenes'
//! materials that meshoptimizer's rules cover (`scene_cases`), with their real, partly
//! fractional alpha.
//!
//! **The leans differ and are not compared.** meshoptimizer leans an unknown micro-triangle by
//! its coverage estimator (`0.12·Σcorners + 0.64·centre`, or, with edge samples,
//! `0.22·centre + 0.23·Σ(fraction of each edge's samples opaque) + 0.03·Σcorners`, leaning
//! opaque when `>= 0.5`); ours by 4 sample points, the centroids of its level-1
//! sub-triangles (opaque on a tie). The counts of lean differences are printed.

use super::cli::ommscope;
use glam::DVec2;
use ommscope::bench::bake_peer::{
    PeerCase, Unorm8Alpha, blob_mask, circle_mask, class, mask, ours_bake, peer_rasterize,
    quad_triangles, scene_cases, unpack_states,
};
use ommscope::micromap::bake::TriangleBaker;
use ommscope::micromap::index::{Level, MicroTriangle};
use ommscope::micromap::state::OpacityState;

/// Alpha meshoptimizer's rounded sample positions can move the alpha by (see the module docs).
const PEER_ROUNDING: f64 = 1.0 / 128.0;

/// The masks, 256² each.
fn masks() -> Vec<(&'static str, Unorm8Alpha)> {
    vec![
        ("circle", circle_mask(256)),
        ("blobs", blob_mask(256)),
        (
            "checker 8×8",
            mask(256, |x, y| {
                ((x / 8.0).floor() as i64 + (y / 8.0).floor() as i64) % 2 == 0
            }),
        ),
        ("diagonal line", mask(256, |x, y| (x - y).abs() < 1.0)),
    ]
}

/// The quad's two triangles and an oblique one inside `[0, 1]`, whose micro-triangle corners
/// are not on the texel grid.
fn triangles() -> Vec<[[f32; 2]; 3]> {
    let mut t = quad_triangles();
    t.push([[0.05, 0.1], [0.93, 0.27], [0.31, 0.96]]);
    t
}

/// The brute-force oracle: the clamp-to-edge bilinear alpha of UNORM8 texels, in f64.
struct Oracle<'a> {
    texture: &'a Unorm8Alpha,
}

impl Oracle<'_> {
    fn texel(&self, i: i64, j: i64) -> f64 {
        let i = i.clamp(0, self.texture.width as i64 - 1) as usize;
        let j = j.clamp(0, self.texture.height as i64 - 1) as usize;
        self.texture.alpha[j * self.texture.width as usize + i] as f64 / 255.0
    }

    /// Alpha at texel-space point `p` (texel centres on the integer grid).
    fn alpha(&self, p: DVec2) -> f64 {
        let (i, j) = (p.x.floor(), p.y.floor());
        let (fx, fy) = (p.x - i, p.y - j);
        let (i, j) = (i as i64, j as i64);
        let top = self.texel(i, j) * (1.0 - fx) + self.texel(i + 1, j) * fx;
        let bottom = self.texel(i, j + 1) * (1.0 - fx) + self.texel(i + 1, j + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// The exact `(min, max)` of the alpha over the closed triangle `q`: a bilinear patch has
    /// no interior extreme, so they lie on the boundary of `q` clipped to each texel square;
    /// along a grid line alpha is linear, along an edge of `q` quadratic.
    fn range(&self, q: &[DVec2; 3]) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        let mut see = |p: DVec2| {
            let a = self.alpha(p);
            lo = lo.min(a);
            hi = hi.max(a);
        };
        for k in 0..3 {
            let (a, b) = (q[k], q[(k + 1) % 3]);
            let at = |t: f64| a + (b - a) * t;
            let mut ts = vec![0.0, 1.0];
            for axis in 0..2 {
                let (s, e) = (a[axis], b[axis]);
                if s != e {
                    let (l, h) = (s.min(e), s.max(e));
                    for g in (l.ceil() as i64)..=(h.floor() as i64) {
                        let t = (g as f64 - s) / (e - s);
                        if (0.0..=1.0).contains(&t) {
                            ts.push(t);
                        }
                    }
                }
            }
            ts.sort_by(f64::total_cmp);
            for w in ts.windows(2) {
                let (t0, t1) = (w[0], w[1]);
                see(at(t0));
                see(at(t1));
                if t1 - t0 <= 0.0 {
                    continue;
                }
                // Alpha along the piece, g(s) = A s² + B s + C over s in [0, 1], from three
                // values (the piece stays in one texel square, where alpha is bilinear).
                let g0 = self.alpha(at(t0));
                let gm = self.alpha(at(0.5 * (t0 + t1)));
                let g1 = self.alpha(at(t1));
                let big_a = 2.0 * g0 - 4.0 * gm + 2.0 * g1;
                let big_b = 4.0 * gm - 3.0 * g0 - g1;
                if big_a != 0.0 {
                    let s = -big_b / (2.0 * big_a);
                    if s > 0.0 && s < 1.0 {
                        see(at(t0 + (t1 - t0) * s));
                    }
                }
            }
        }
        // Texel centres inside q.
        let (min, max) = (q[0].min(q[1]).min(q[2]), q[0].max(q[1]).max(q[2]));
        let cross = (q[1] - q[0]).perp_dot(q[2] - q[0]);
        for j in (min.y.ceil() as i64)..=(max.y.floor() as i64) {
            for i in (min.x.ceil() as i64)..=(max.x.floor() as i64) {
                let p = DVec2::new(i as f64, j as f64);
                let inside = (0..3).all(|k| {
                    let e = q[(k + 1) % 3] - q[k];
                    e.perp_dot(p - q[k]) * cross.signum() >= -1e-12
                });
                if inside {
                    see(p);
                }
            }
        }
        (lo, hi)
    }

    /// The alpha on a barycentric lattice of `n` steps per edge.
    fn lattice(&self, q: &[DVec2; 3], n: u32) -> impl Iterator<Item = f64> + '_ {
        let q = *q;
        (0..=n).flat_map(move |a| {
            (0..=n - a).map(move |b| {
                let (u, v) = (a as f64 / n as f64, b as f64 / n as f64);
                self.alpha(q[0] + (q[1] - q[0]) * u + (q[2] - q[0]) * v)
            })
        })
    }
}

/// Texel-space corners of micro-triangle `tri` of the triangle with UVs `uvs`.
fn texel_corners(texture: &Unorm8Alpha, uvs: &[[f32; 2]; 3], tri: &MicroTriangle) -> [DVec2; 3] {
    let p = uvs.map(|uv| {
        DVec2::new(
            uv[0] as f64 * texture.width as f64 - 0.5,
            uv[1] as f64 * texture.height as f64 - 0.5,
        )
    });
    let n = tri.level.segments() as f64;
    tri.corners.map(|c| {
        let (u, v) = (c[0] as f64 / n, c[1] as f64 / n);
        p[0] + (p[1] - p[0]) * u + (p[2] - p[0]) * v
    })
}

/// The texels whose values enter the alpha on `q`, for the printout.
fn texels_involved(texture: &Unorm8Alpha, q: &[DVec2; 3]) -> String {
    let (min, max) = (q[0].min(q[1]).min(q[2]), q[0].max(q[1]).max(q[2]));
    let clamp_x = |x: f64| (x as i64).clamp(0, texture.width as i64 - 1);
    let clamp_y = |y: f64| (y as i64).clamp(0, texture.height as i64 - 1);
    let (i0, i1) = (clamp_x(min.x.floor()), clamp_x(max.x.floor() + 1.0));
    let (j0, j1) = (clamp_y(min.y.floor()), clamp_y(max.y.floor() + 1.0));
    let values: Vec<u8> = (j0..=j1)
        .flat_map(|j| (i0..=i1).map(move |i| (i, j)))
        .map(|(i, j)| texture.alpha[j as usize * texture.width as usize + i as usize])
        .collect();
    let listing = if values.len() <= 16 {
        format!("{values:?}")
    } else {
        let opaque = values.iter().filter(|&&a| a == 255).count();
        let clear = values.iter().filter(|&&a| a == 0).count();
        format!(
            "{opaque} at 255, {clear} at 0, {} other",
            values.len() - opaque - clear
        )
    };
    format!("texels x {i0}..={i1}, y {j0}..={j1}: {listing}")
}

/// Why a disagreement happened, when the oracle explains it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Why {
    /// Ours unknown: the alpha test changes on the micro-triangle.
    Mixed,
    /// Ours unknown: the alpha reaches within our margins of the cutoff (without crossing it;
    /// meshoptimizer's known state is then the side it is on).
    Touches,
    /// Ours known and right; meshoptimizer's rounded samples land across.
    PeerRounding,
}

/// The findings of one mask at one level, over all triangles.
#[derive(Debug, Default)]
struct Findings {
    micro_triangles: u64,
    disagreements: Vec<Why>,
    /// Disagreements on each triangle of the case.
    per_triangle: Vec<usize>,
    both_known: u64,
    lean_differences: u64,
}

fn level(l: u32) -> Level {
    Level::new(l).unwrap()
}

/// Compares both bakers on `case` at `level` and checks every disagreement with the oracle.
fn compare(case: &PeerCase, level: Level) -> Findings {
    case.check().unwrap();
    let (name, texture) = (&case.name, &case.texture);
    let uv_magnitude = case
        .triangles
        .iter()
        .flatten()
        .flatten()
        .fold(0f32, |m, &x| m.max(x.abs()));
    let margins = TriangleBaker::new(texture.test(), uv_magnitude);
    // Ours is conservative against the region grown by the position margin, with the alpha
    // margin: bilinear alpha moves at most 2 · margin over a √2 · margin shift.
    let our_band = margins.alpha_margin + 2.0 * margins.position_margin + 1e-12;
    let ours = ours_bake(case, level).unwrap();
    let oracle = Oracle { texture };
    let mut f = Findings {
        per_triangle: vec![0; case.triangles.len()],
        ..Findings::default()
    };
    for (t, uvs) in case.triangles.iter().enumerate() {
        let peer = unpack_states(&peer_rasterize(texture, *uvs, level), level);
        assert_eq!(peer.len(), ours[t].len());
        for (i, (&o, &p)) in ours[t].iter().zip(&peer).enumerate() {
            f.micro_triangles += 1;
            match (class(o), class(p)) {
                (Some(a), Some(b)) => {
                    f.both_known += 1;
                    assert_eq!(
                        a, b,
                        "{name}, level {level}, triangle {t}, micro-triangle {i}: both known, \
                         ours {a:?}, meshoptimizer {b:?}"
                    );
                    continue;
                }
                (None, None) => {
                    f.lean_differences += (o != p) as u64;
                    continue;
                }
                _ => {}
            }
            let tri = MicroTriangle::from_index(i as u32, level).unwrap();
            let q = texel_corners(texture, uvs, &tri);
            let (lo, hi) = oracle.range(&q);
            // The oracle's own check: a dense lattice never leaves its range.
            let leg = (q[1] - q[0]).length().max((q[2] - q[0]).length());
            let n = ((8.0 * leg).ceil() as u32).clamp(8, 128);
            for a in oracle.lattice(&q, n) {
                assert!(
                    a >= lo - 1e-9 && a <= hi + 1e-9,
                    "oracle: lattice alpha {a} outside its range [{lo}, {hi}]"
                );
            }
            let why = match class(o) {
                None if lo < 0.5 && hi >= 0.5 => Some(Why::Mixed),
                // Not crossing in exact arithmetic, so meshoptimizer's known state must be the
                // side the alpha is on (up to its rounding).
                None if lo < 0.5 + our_band
                    && hi > 0.5 - our_band
                    && match class(p) {
                        Some(OpacityState::Opaque) => lo > 0.5 - PEER_ROUNDING,
                        _ => hi < 0.5 + PEER_ROUNDING,
                    } =>
                {
                    Some(Why::Touches)
                }
                Some(OpacityState::Opaque) if (0.5..0.5 + PEER_ROUNDING).contains(&lo) => {
                    Some(Why::PeerRounding)
                }
                Some(OpacityState::Transparent) if hi < 0.5 && hi > 0.5 - PEER_ROUNDING => {
                    Some(Why::PeerRounding)
                }
                _ => None,
            };
            let corners = tri.corners.map(|c| {
                let n = level.segments();
                format!("({}/{n}, {}/{n})", c[0], c[1])
            });
            eprintln!(
                "{name}, level {level}, triangle {t}, micro-triangle {i}: ours {o:?}, \
                 meshoptimizer {p:?}; barycentric corners {}; alpha on it [{lo:.6}, {hi:.6}]; \
                 {}; {}",
                corners.join(" "),
                texels_involved(texture, &q),
                match why {
                    Some(Why::Mixed) =>
                        "explained: mixed, crossing 0.5 between meshoptimizer's samples",
                    Some(Why::Touches) => "explained: reaches 0.5 within our margins",
                    Some(Why::PeerRounding) => {
                        "explained: ours right, within meshoptimizer's sample rounding of 0.5"
                    }
                    None => "NOT EXPLAINED",
                }
            );
            let Some(why) = why else {
                panic!(
                    "{name}, level {level}, triangle {t}, micro-triangle {i}: ours {o:?}, \
                     meshoptimizer {p:?}, alpha on it [{lo}, {hi}]: not explained"
                );
            };
            f.disagreements.push(why);
            f.per_triangle[t] += 1;
        }
    }
    f
}

/// One line of findings.
fn summary_line(name: &str, l: u32, f: &Findings) -> String {
    let count = |w: Why| f.disagreements.iter().filter(|&&d| d == w).count();
    format!(
        "{name}, level {l}: {} micro-triangles, {} both known (all equal), {} disagreements \
         ({} mixed, {} touching, {} meshoptimizer rounding; per triangle {}), {} lean \
         differences among both unknown",
        f.micro_triangles,
        f.both_known,
        f.disagreements.len(),
        count(Why::Mixed),
        count(Why::Touches),
        count(Why::PeerRounding),
        if f.per_triangle.len() <= 4 {
            format!("{:?}", f.per_triangle)
        } else {
            format!(
                "{} of {} triangles have any",
                f.per_triangle.iter().filter(|&&n| n > 0).count(),
                f.per_triangle.len()
            )
        },
        f.lean_differences
    )
}

/// Masks × levels whose known classes agree exactly on all three triangles (measured; see
/// the printout): at level 4 every checker micro-triangle (16 texels across, cells of 8) is
/// mixed, and meshoptimizer's edge samples see it.
const EXACT: &[(&str, u32)] = &[("circle", 4), ("circle", 6), ("checker 8×8", 4)];

/// The one mask and level where the quad's two triangles (micro-triangle corners on dyadic
/// UVs, edges on texel-centre grid lines from level 8 on) do not agree exactly: one
/// micro-triangle of triangle 0 at the corner `v = 1`, 16 texels across, whose 32 transparent
/// texels lie between all of meshoptimizer's samples.
const QUAD_INEXACT: (&str, u32) = ("blobs", 4);

#[test]
fn every_disagreement_with_meshoptimizer_is_its_sampling_or_its_rounding() {
    let mut summary = Vec::new();
    for (name, texture) in masks() {
        for l in [4, 6, 8, 10] {
            let case = PeerCase {
                name: name.into(),
                texture: texture.clone(),
                triangles: triangles(),
                levels: vec![level(l)],
            };
            let f = compare(&case, level(l));
            let line = summary_line(name, l, &f);
            eprintln!("{line}");
            summary.push(line.clone());
            if EXACT.contains(&(name, l)) {
                assert!(f.disagreements.is_empty(), "{line}");
            }
            if (name, l) == QUAD_INEXACT {
                assert_eq!(f.per_triangle[..2], [1, 0], "{line}");
            } else {
                assert_eq!(f.per_triangle[..2], [0, 0], "{line}");
            }
            // At level 10 most micro-triangles are known in both: the comparison says something
            // (at level 4 the checker's micro-triangles, 16 texels across, are all mixed).
            assert!(l < 10 || f.both_known * 2 > f.micro_triangles, "{line}");
        }
    }
    eprintln!("summary:\n{}", summary.join("\n"));
}

/// A 128² mask, transparent but for a disc of radius 2.5 texels around UV `c`.
fn disc_at(c: [f64; 2]) -> Unorm8Alpha {
    let (cx, cy) = (c[0] * 128.0, c[1] * 128.0);
    mask(128, |x, y| (x - cx).hypot(y - cy) < 2.5)
}

#[test]
fn meshoptimizer_orders_micro_triangles_along_our_bird_curve() {
    // One disc at a time, at the centroid of each level-3 micro-triangle in turn (of an upright
    // and of an oblique triangle, so corner order and orientation count too): both bakers must
    // call that one micro-triangle, and only it, unknown, and every other one transparent.
    let l = level(3);
    for uvs in [
        [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
        [[0.1, 0.05], [0.95, 0.2], [0.3, 0.9]],
    ] {
        for i in 0..l.micro_triangle_count() {
            let tri = MicroTriangle::from_index(i, l).unwrap();
            let [u, v] = tri.centroid();
            let w = 1.0 - u - v;
            let c =
                [0, 1].map(|k| w * uvs[0][k] as f64 + u * uvs[1][k] as f64 + v * uvs[2][k] as f64);
            let texture = disc_at(c);
            let case = PeerCase {
                name: format!("disc in {i}"),
                texture: texture.clone(),
                triangles: vec![uvs],
                levels: vec![l],
            };
            let ours = ours_bake(&case, l).unwrap().remove(0);
            let peer = unpack_states(&peer_rasterize(&texture, uvs, l), l);
            for (k, (&o, &p)) in ours.iter().zip(&peer).enumerate() {
                let want = if k as u32 == i {
                    None
                } else {
                    Some(OpacityState::Transparent)
                };
                assert_eq!(
                    class(o),
                    want,
                    "ours, disc in {i} of {uvs:?}, micro-triangle {k}"
                );
                assert_eq!(
                    class(p),
                    want,
                    "meshoptimizer, disc in {i} of {uvs:?}, micro-triangle {k}"
                );
            }
        }
    }
}

/// The JSON rows of `ommscope bench bake --peer meshopt --repetitions 1 --json` and `args`.
fn peer_rows(args: &[&str]) -> Vec<serde_json::Value> {
    let mut all = vec![
        "bench",
        "bake",
        "--peer",
        "meshopt",
        "--repetitions",
        "1",
        "--json",
    ];
    all.extend_from_slice(args);
    let out = ommscope(&all);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{args:?}: {stderr}");
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn bench_bake_peer_json_is_one_array_of_rows_with_exactly_the_documented_fields() {
    let rows = peer_rows(&["--levels", "2,3"]);
    assert_eq!(rows.len(), 2 * 2, "two quads, two levels");
    let fields = [
        "case",
        "level",
        "threads",
        "ours_prepare_ms",
        "ours_classify_ms",
        "ours_total_ms",
        "peer_total_ms",
        "speedup",
        "known_states_agree",
        "ours_states",
        "peer_states",
        "disagreements",
        "ours_vs_one_thread",
        "peer_vs_one_thread",
    ];
    for row in &rows {
        let mut keys: Vec<&str> = row
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        keys.sort();
        let mut want = fields.to_vec();
        want.sort();
        assert_eq!(keys, want, "{row}");
        assert_eq!(row["threads"], 1);
        // One thread against itself.
        assert_eq!(row["ours_vs_one_thread"], 1.0, "{row}");
        assert_eq!(row["peer_vs_one_thread"], 1.0, "{row}");
        let ms = |k: &str| row[k].as_f64().unwrap();
        assert!(
            (ms("ours_prepare_ms") + ms("ours_classify_ms") - ms("ours_total_ms")).abs() < 1e-9
        );
        assert!(
            (ms("peer_total_ms") / ms("ours_total_ms") - ms("speedup")).abs()
                < 1e-9 * ms("speedup").max(1.0)
        );
        assert_eq!(
            row["known_states_agree"].as_bool().unwrap(),
            row["disagreements"] == 0,
            "{row}"
        );
        let level = row["level"].as_u64().unwrap();
        for side in ["ours_states", "peer_states"] {
            let c = &row[side];
            let total: u64 = [
                "opaque",
                "transparent",
                "unknown_opaque",
                "unknown_transparent",
            ]
            .iter()
            .map(|k| c[k].as_u64().unwrap())
            .sum();
            assert_eq!(total, 2 << (2 * level), "{side} of {row}");
        }
    }
}

/// `--threads 2,1`: each case and level gets a row per thread count, in the order given,
/// and each row's thread ratio is one thread's total over its own, from the same run; with
/// no one-thread row there is no ratio.
#[test]
fn bench_bake_peer_measures_each_thread_count_and_says_what_the_threads_give() {
    let run = |threads: &str| peer_rows(&["--levels", "3", "--threads", threads]);
    let rows = run("2,1");
    assert_eq!(rows.len(), 2 * 2, "two quads, one level, two thread counts");
    for pair in rows.chunks(2) {
        let (two, one) = (&pair[0], &pair[1]);
        assert_eq!(two["case"], one["case"]);
        assert_eq!(
            (two["threads"].as_u64(), one["threads"].as_u64()),
            (Some(2), Some(1))
        );
        let ms = |r: &serde_json::Value, k: &str| r[k].as_f64().unwrap();
        for (side, total) in [
            ("ours_vs_one_thread", "ours_total_ms"),
            ("peer_vs_one_thread", "peer_total_ms"),
        ] {
            assert_eq!(ms(one, side), 1.0, "{one}");
            let want = ms(one, total) / ms(two, total);
            assert!((ms(two, side) - want).abs() < 1e-9 * want, "{side}: {two}");
        }
        assert_eq!(
            two["ours_states"], one["ours_states"],
            "states do not depend on threads"
        );
    }
    for row in run("2") {
        assert_eq!(row["threads"], 2);
        assert!(row["ours_vs_one_thread"].is_null(), "{row}");
        assert!(row["peer_vs_one_thread"].is_null(), "{row}");
    }
}

#[test]
fn bench_bake_peer_refuses_what_it_cannot_do_naming_it() {
    for (args, needle) in [
        (
            &["bench", "bake", "--peer", "nvidia"][..],
            "unknown peer baker 'nvidia'",
        ),
        (
            &["bench", "index", "--peer", "meshopt"],
            "goes with `bench bake`",
        ),
        (
            &["bench", "bake", "--levels", "4"],
            "belong to `bench bake --peer meshopt`",
        ),
        (
            &["bench", "bake", "--peer", "meshopt", "--levels", "13"],
            "past the maximum of 12",
        ),
        (
            &["bench", "bake", "--peer", "meshopt", "--threads", "0"],
            "1..=1024",
        ),
        (
            &["bench", "bake", "--peer", "meshopt", "--threads", "1,x"],
            "invalid digit",
        ),
        (
            &[
                "bench",
                "bake",
                "--peer",
                "meshopt",
                "--levels",
                "1",
                "--scene",
                "/nonexistent.glb",
            ],
            "/nonexistent.glb",
        ),
    ] {
        let out = ommscope(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert!(
            stderr.contains(needle),
            "{args:?}: lacks {needle:?}: {stderr}"
        );
    }
}

fn shared(name: &str) -> String {
    format!(
        "{}/../shared/scenes/{name}/{name}.gltf",
        env!("CARGO_MANIFEST_DIR")
    )
}

#[test]
fn shared_scene_disagreements_are_explained_too() {
    // The shared scenes' materials that meshoptimizer's rules cover (`scene_cases`), with their
    // real alpha (the lamp's grill is mostly partial alpha), at levels 4 and 6, and 10 where a
    // case has two triangles.
    for name in [
        "AlphaBlendModeTest",
        "GlassVaseFlowers",
        "GlassBrokenWindow",
        "StainedGlassLamp",
    ] {
        let scene = ommscope::scene::load::open(&shared(name)).unwrap();
        let (cases, left_out) = scene_cases(&scene, &[level(4), level(6)]);
        for l in &left_out {
            eprintln!(
                "left out: {} ({} triangles): {}",
                l.what, l.triangles, l.reason
            );
        }
        assert!(!cases.is_empty(), "{name}: nothing covered");
        for case in &cases {
            // Deeper on the two-triangle cases (the window, the cutoff test's quad).
            let deep = if case.triangles.len() <= 2 {
                &[level(10)][..]
            } else {
                &[]
            };
            for &l in case.levels.iter().chain(deep) {
                let f = compare(case, l);
                eprintln!("{}", summary_line(&case.name, l.get(), &f));
            }
        }
    }
}

#[test]
fn generated_forest_disagreements_are_explained_too() {
    // A varied forest (`generate forest --variety`): procedural sprites with soft alpha
    // boundaries in 2048² atlases, every card a random sub-rectangle of one sprite's cell, the
    // case `docs/bake-peer.md` measures. 12 cards of 8 sprites, levels 4 and 6.
    let glb = ommscope::scene::generate::varied_forest_glb(12, 8, 3).unwrap();
    let scene = ommscope::scene::load::load_slice(&glb, None, "forest").unwrap();
    let (cases, left_out) = scene_cases(&scene, &[level(4), level(6)]);
    assert!(left_out.is_empty(), "left out: {:?}", left_out.len());
    assert!(!cases.is_empty(), "the forest: nothing covered");
    let mut triangles = 0;
    for case in &cases {
        triangles += case.triangles.len();
        for &l in &case.levels {
            let f = compare(case, l);
            eprintln!("{}", summary_line(&case.name, l.get(), &f));
        }
    }
    assert_eq!(triangles, 24, "every card's two triangles, each distinct");
}
