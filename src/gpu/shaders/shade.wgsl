// The ray tracer's shading: one invocation per pixel, a primary ray and a shadow ray toward
// the sun, Lambert shading; under a layered effect (blend, transmission) the primary ray
// composites layered surfaces front to back (`radiance`). The twin of `trace::cpu` (same functions, same names, same f32
// operations in the same order). Everything but the traversal: the frame parameters and group 1,
// camera rays, the ray-triangle test `intersect`, shading, the overlay and the entry point.
//
// It calls `fn trace(ray: Ray, tmin: f32, tmax: f32, shadow: bool) -> Hit`, which a traversal file
// defines: bvh.wgsl (our BVH, `shaders::trace_module`) or trace_rq.wgsl (ray queries,
// `gpu::ray_query::trace_rq_module`). Composed after scene.wgsl, index.wgsl, alpha.wgsl,
// tree.wgsl, anyhit.wgsl and that traversal file (`shaders::trace_parts`).
//
// The any-hit code (METHOD, omm_state, any_hit) and its counters live in anyhit.wgsl.

struct Frame {
    origin: vec3<f32>, width: u32,
    corner: vec3<f32>, height: u32,
    du: vec3<f32>, srgb_to_linear: u32,
    dv: vec3<f32>, linear_to_srgb: u32,
    to_sun: vec3<f32>, ray_offset: f32,
    sky: vec3<f32>, sun_strength: f32,
    ground: vec3<f32>, ambient: f32,
    map_table: u32, overlay: u32, lights: u32, light_count: u32,
}

@group(1) @binding(0) var<storage, read> frame: Frame;
// Packed RGBA8 (red in the low byte), row 0 at the top.
@group(1) @binding(1) var<storage, read_write> image: array<u32>;
// rays, any-hits, fallbacks, texture tests, layers, layer any-hits, layer any-hits a map
// decided, 1 unused
// (`trace::layout::Counters`).
@group(1) @binding(2) var<storage, read_write> counters: array<atomic<u32>, 8>;

const MISS: f32 = 3.0e38;
const TINY_DIRECTION: f32 = 1e-20;
const TINY_DETERMINANT: f32 = 1e-30;

var<private> c_rays: u32;

struct Ray { o: vec3<f32>, d: vec3<f32>, inv: vec3<f32> }
struct Hit { t: f32, u: f32, v: f32, k: u32, found: bool }

fn dot3(a: vec3<f32>, b: vec3<f32>) -> f32 {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}

fn cross3(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

fn safe_inverse(x: f32) -> f32 {
    let s = select(x, select(TINY_DIRECTION, -TINY_DIRECTION, x < 0.0), abs(x) < TINY_DIRECTION);
    return 1.0 / s;
}

fn make_ray(o: vec3<f32>, d: vec3<f32>) -> Ray {
    return Ray(o, d, vec3<f32>(safe_inverse(d.x), safe_inverse(d.y), safe_inverse(d.z)));
}

fn intersect(tri: Triangle, ray: Ray, tmin: f32, tmax: f32) -> Hit {
    var miss = Hit(0.0, 0.0, 0.0, 0u, false);
    let p = cross3(ray.d, tri.e2);
    let det = dot3(tri.e1, p);
    if (abs(det) < TINY_DETERMINANT) {
        return miss;
    }
    let inv = 1.0 / det;
    let s = ray.o - tri.p0;
    let u = dot3(s, p) * inv;
    if (u < 0.0 || u > 1.0) {
        return miss;
    }
    let q = cross3(s, tri.e1);
    let v = dot3(ray.d, q) * inv;
    if (v < 0.0 || u + v > 1.0) {
        return miss;
    }
    let t = dot3(tri.e2, q) * inv;
    if (t > tmin && t < tmax) {
        return Hit(t, u, v, 0u, true);
    }
    return miss;
}

fn albedo(m: Material, uv: vec2<f32>) -> vec3<f32> {
    if ((m.flags & MATERIAL_COLOR_TEXTURE) == 0u) {
        return m.base_color.xyz;
    }
    let i = wrap_texel(floor_to_int(uv.x * f32(m.width)), m.width, m.flags & 3u);
    let j = wrap_texel(floor_to_int(uv.y * f32(m.height)), m.height, (m.flags >> MATERIAL_WRAP_BITS) & 3u);
    let texel = blob_word(m.color_offset + j * m.width + i);
    let r = bitcast<f32>(blob_word(frame.srgb_to_linear + (texel & 255u)));
    let g = bitcast<f32>(blob_word(frame.srgb_to_linear + ((texel >> 8u) & 255u)));
    let b = bitcast<f32>(blob_word(frame.srgb_to_linear + ((texel >> 16u) & 255u)));
    return vec3<f32>(m.base_color.x * r, m.base_color.y * g, m.base_color.z * b);
}

fn encode(c: f32) -> u32 {
    let x = fmin(fmax(c, 0.0), 1.0);
    return blob_word(frame.linear_to_srgb + u32(x * 4095.0 + 0.5));
}

// The overlay colour of a primary ray's outcome (`trace::layout::OVERLAY_STATES`).
fn overlay_color(hit: Hit, skipped: u32) -> vec3<f32> {
    var c = OVERLAY_MISS;
    if (hit.found) {
        c = OVERLAY_GEOMETRY;
        let tri = triangles[hit.k];
        if ((tri.flags & TRIANGLE_MASKED) != 0u && RUNS_ANY_HIT) {
            let b = clamp_barycentrics(hit.u, hit.v);
            if (reads_two_state() || reads_four_state()) {
                let state = omm_state(shades[hit.k].omm, b.x, b.y);
                if (reads_two_state() || state < 2u) {
                    c = OVERLAY_KNOWN_OPAQUE;
                } else {
                    c = OVERLAY_FALLBACK;
                }
            } else {
                c = OVERLAY_TESTED;
            }
        } else if (overlay_blends(tri.flags)) {
            // A blended hit: what its coverage map knew, or that the texture was read.
            let shade = shades[hit.k];
            let b = clamp_barycentrics(hit.u, hit.v);
            let textured = (materials[shade.material].flags & MATERIAL_ALPHA_TEXTURE) != 0u;
            if (method_reads_micromap(METHOD) && shade.omm != OMM_NONE) {
                if (omm_state(shade.omm, b.x, b.y) < 2u) {
                    c = OVERLAY_KNOWN_OPAQUE;
                } else {
                    c = OVERLAY_FALLBACK;
                }
            } else if (textured) {
                c = OVERLAY_TESTED;
            }
        }
    }
    if ((skipped & SKIP_TRANSPARENT) != 0u) {
        c = mix_half(c, OVERLAY_SKIPPED_TRANSPARENT);
    }
    if ((skipped & SKIP_TESTED) != 0u) {
        c = mix_half(c, OVERLAY_SKIPPED_TESTED);
    }
    return c;
}

// Whether a hit's triangle is composited by its alpha (BLEND under blend).
fn overlay_blends(flags: u32) -> bool {
    if (BLEND) {
        return (flags & TRIANGLE_BLEND) != 0u;
    }
    return false;
}

fn mix_half(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(0.5 * a.x + 0.5 * b.x, 0.5 * a.y + 0.5 * b.y, 0.5 * a.z + 0.5 * b.z);
}

struct Lit { color: vec3<f32>, albedo: vec3<f32>, m: Material }

fn light_word(w: u32) -> f32 {
    return bitcast<f32>(blob_word(w));
}

// `light` plus what every light of the table adds at hit t along the ray (direction d) with
// normal n, a shadow ray each (`trace::lights` has the model, `trace::layout::GpuLight` the
// record).
fn punctual_lights(ray: Ray, d: vec3<f32>, t: f32, n: vec3<f32>, light0: vec3<f32>) -> vec3<f32> {
    var light = light0;
    let x = ray.o + d * t;
    let p = x + n * frame.ray_offset;
    for (var i = 0u; i < frame.light_count; i++) {
        let base = frame.lights + LIGHT_WORDS * i;
        let kind = blob_word(base + 3u);
        let lp = vec3<f32>(light_word(base), light_word(base + 1u), light_word(base + 2u));
        let color = vec3<f32>(light_word(base + 4u), light_word(base + 5u), light_word(base + 6u));
        let range = light_word(base + 7u);
        let dir = vec3<f32>(light_word(base + 8u), light_word(base + 9u), light_word(base + 10u));
        let scale = light_word(base + 11u);
        let offset = light_word(base + 12u);
        var l = lp;
        var dist = MISS;
        var atten = 1.0;
        if (kind != LIGHT_DIRECTIONAL) {
            let v = lp - x;
            let d2 = dot3(v, v);
            if (d2 > 0.0) {
                dist = sqrt(d2);
                l = vec3<f32>(v.x / dist, v.y / dist, v.z / dist);
                atten = 1.0 / d2;
                if (range > 0.0) {
                    let q = dist / range;
                    let q2 = q * q;
                    atten = atten * fmin(fmax(1.0 - q2 * q2, 0.0), 1.0);
                }
                if (kind == LIGHT_SPOT) {
                    let cd = -dot3(dir, l);
                    let s = fmin(fmax(cd * scale + offset, 0.0), 1.0);
                    atten = atten * (s * s);
                }
            } else {
                atten = 0.0;
            }
        }
        let ndotl = dot3(n, l);
        if (ndotl > 0.0 && atten > 0.0) {
            let shadow = make_ray(p, l);
            c_shadow = vec3<f32>(1.0, 1.0, 1.0);
            if (!trace(shadow, 0.0, dist, true).found) {
                let k = atten * ndotl;
                light = vec3<f32>(
                    light.x + color.x * k * c_shadow.x,
                    light.y + color.y * k * c_shadow.y,
                    light.z + color.z * k * c_shadow.z,
                );
            }
        }
    }
    return light;
}

// The lit colour of hit `hit` of `ray` (direction d): albedo × (ambient + the sun where its
// shadow ray gets through, times what that ray still carries).
fn shade_hit(ray: Ray, d: vec3<f32>, hit: Hit) -> Lit {
    let shade = shades[hit.k];
    let m = materials[shade.material];
    let b = clamp_barycentrics(hit.u, hit.v);
    let a = albedo(m, hit_uv(shade, b.x, b.y));
    var n = shade.normal;
    if (dot3(n, d) > 0.0) {
        n = -n;
    }
    var light = vec3<f32>(frame.ambient, frame.ambient, frame.ambient);
    if (LIGHTS) {
        light = punctual_lights(ray, d, hit.t, n, light);
        return Lit(vec3<f32>(a.x * light.x, a.y * light.y, a.z * light.z), a, m);
    }
    let ndotl = dot3(n, frame.to_sun);
    if (ndotl > 0.0) {
        let p = ray.o + d * hit.t + n * frame.ray_offset;
        let shadow = make_ray(p, frame.to_sun);
        c_shadow = vec3<f32>(1.0, 1.0, 1.0);
        if (!trace(shadow, 0.0, MISS, true).found) {
            let sun = frame.sun_strength * ndotl;
            light = vec3<f32>(light.x + sun * c_shadow.x, light.y + sun * c_shadow.y, light.z + sun * c_shadow.z);
        }
    }
    return Lit(vec3<f32>(a.x * light.x, a.y * light.y, a.z * light.z), a, m);
}

// The shaded colour of the primary ray (direction d) whose first hit is `first`: front to
// back, each layered surface adds its shading × layer_weight × what still passes and the
// ray goes on behind it (tmin = its t); an opaque surface, a miss, the layer after
// MAX_LAYERS (shaded as opaque) or a pass below COVERED ends it.
fn radiance(ray: Ray, d: vec3<f32>, first: Hit) -> vec3<f32> {
    var color = vec3<f32>(0.0, 0.0, 0.0);
    var through = vec3<f32>(1.0, 1.0, 1.0);
    var hit = first;
    var layers = 0u;
    loop {
        if (!hit.found) {
            let bg = select(frame.ground, frame.sky, d.y >= 0.0);
            return vec3<f32>(color.x + through.x * bg.x, color.y + through.y * bg.y, color.z + through.z * bg.z);
        }
        let lit = shade_hit(ray, d, hit);
        let surface = lit.color;
        let flags = triangles[hit.k].flags;
        let last = vec3<f32>(color.x + through.x * surface.x, color.y + through.y * surface.y, color.z + through.z * surface.z);
        if (!LAYERED) {
            return last;
        }
        if ((flags & LAYERED_FLAGS) == 0u || layers == MAX_LAYERS) {
            return last;
        }
        layers += 1u;
        c_layers += 1u;
        let shade = shades[hit.k];
        let b = clamp_barycentrics(hit.u, hit.v);
        let a = layer_alpha(lit.m, flags, hit_uv(shade, b.x, b.y));
        let w = layer_weight(lit.m, flags, a);
        color = vec3<f32>(
            color.x + through.x * (w * surface.x),
            color.y + through.y * (w * surface.y),
            color.z + through.z * (w * surface.z),
        );
        let p = layer_pass(lit.m, flags, a, lit.albedo);
        through = vec3<f32>(through.x * p.x, through.y * p.y, through.z * p.z);
        if (fmax(fmax(through.x, through.y), through.z) < COVERED) {
            return color;
        }
        hit = trace(ray, hit.t + hit.t * LAYER_GAP, MISS, false);
    }
    return color;
}

fn pixel(x: u32, y: u32) -> u32 {
    let fx = f32(x) + 0.5;
    let fy = f32(y) + 0.5;
    let d = frame.corner + frame.du * fx + frame.dv * fy;
    let ray = make_ray(frame.origin, d);
    c_skipped = 0u;
    let hit = trace(ray, 0.0, MISS, false);
    if (frame.overlay == OVERLAY_TRIANGLES) {
        return select(0u, triangles[hit.k].scene_triangle + 1u, hit.found);
    }
    var color: vec3<f32>;
    if (frame.overlay == OVERLAY_STATES) {
        color = overlay_color(hit, c_skipped);
    } else {
        color = radiance(ray, d, hit);
    }
    let r = encode(color.x);
    let g = encode(color.y);
    let bl = encode(color.z);
    return r | (g << 8u) | (bl << 16u) | (255u << 24u);
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= frame.width || gid.y >= frame.height) {
        return;
    }
    image[gid.y * frame.width + gid.x] = pixel(gid.x, gid.y);
    atomicAdd(&counters[0], c_rays);
    atomicAdd(&counters[1], c_any_hits);
    atomicAdd(&counters[2], c_fallbacks);
    atomicAdd(&counters[3], c_texture_tests);
    atomicAdd(&counters[4], c_layers);
    atomicAdd(&counters[5], c_layer_any_hits);
    atomicAdd(&counters[6], c_layer_known);
}
