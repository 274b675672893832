// The ray-query traversal: `trace` through the driver's acceleration structures
// (`gpu::ray_query`), in place of bvh.wgsl's walk of our own BVH.
//
// Composed by `gpu::ray_query::trace_rq_module`: `enable wgpu_ray_query;`, the constants,
// the any-hit parts (`shaders::ANY_HIT_PARTS`: scene, index, alpha, tree, anyhit), this
// file, then shade.wgsl (`shaders::trace_parts`), so the frame, the bindings of groups 0 and
// 1, the shading and the entry point are the very same code as with bvh.wgsl.
//
// Group 2:
//   binding 0: the TLAS, one instance (identity) of one BLAS with two geometries: 0 the
//              triangles without TRIANGLE_MASKED, built OPAQUE; 1 the MASK triangles, built
//              non-opaque, so only their candidates come back to the shader.
//   binding 1: `rq_triangles`: words 0 and 1 are where geometry 0's and geometry 1's maps
//              start in this array; map entry `primitive_index` is the triangle's index `k`
//              into `triangles` / `shades`. An empty geometry is left out of the BLAS, so the
//              next one takes its index (both words then name the same map).
//
// A candidate of a non-opaque triangle runs `any_hit` (anyhit.wgsl) with the driver's
// barycentrics and is confirmed when it passes. `opaque` (METHOD 0) traces with
// RAY_FLAG_FORCE_OPAQUE: no candidate comes back at all. Shadow rays end at the first
// committed hit (RAY_FLAG_TERMINATE_ON_FIRST_HIT). The ray's interval is [tmin, tmax] (a
// layered primary ray goes on with tmin = the t of the surface it composited, which is then
// skipped: our BVH's interval is open at tmin); the
// committed hit's `t` and barycentrics are the driver's, so they can differ from
// shade.wgsl's Möller–Trumbore by a few ulps: an alpha test or a nearest colour texel then
// flips on a rare pixel (README, "The driver's BVH"; RETEST_HITS below measures it).

// RETEST_HITS (`ray_query::Barycentrics`): 0 (default) gives any-hit and shading the
// driver's `t` and barycentrics; 1 re-runs shade.wgsl's `intersect` on the candidate and
// committed triangle and uses its (t, u, v) where it finds the hit (the driver's elsewhere),
// which tells how many pixels differ from our BVH only because of the barycentrics.
override RETEST_HITS: u32 = 0u;

@group(2) @binding(0) var tlas: acceleration_structure;
@group(2) @binding(1) var<storage, read> rq_triangles: array<u32>;

fn rq_triangle(geometry: u32, primitive: u32) -> u32 {
    return rq_triangles[rq_triangles[min(geometry, 1u)] + primitive];
}

fn trace(ray: Ray, tmin: f32, tmax: f32, shadow: bool) -> Hit {
    c_rays += 1u;
    var flags = select(RAY_FLAG_NONE, RAY_FLAG_TERMINATE_ON_FIRST_HIT, shadow);
    if ((METHOD == METHOD_OPAQUE || !ALPHA_TEST) && !LAYERED) {
        flags = flags | RAY_FLAG_FORCE_OPAQUE;
    }
    // A continued ray asks the driver from a little before tmin: the driver's t of a surface
    // just behind the composited one can round below tmin where ours does not; the exact test
    // against tmin is ours, below.
    var rq: ray_query;
    let driver_tmin = select(0.0, tmin - tmin * 1.0e-5, tmin > 0.0);
    rayQueryInitialize(&rq, tlas, RayDesc(flags, 0xFFu, driver_tmin, tmax, ray.o, ray.d));
    while (rayQueryProceed(&rq)) {
        let c = rayQueryGetCandidateIntersection(&rq);
        if (c.kind == RAY_QUERY_INTERSECTION_TRIANGLE) {
            let k = rq_triangle(c.geometry_index, c.primitive_index);
            var b = c.barycentrics;
            var t = c.t;
            if (RETEST_HITS == 1u) {
                let ours = intersect(triangles[k], ray, 0.0, MISS);
                if (ours.found) {
                    b = vec2<f32>(ours.u, ours.v);
                    t = ours.t;
                }
            }
            // A layered ray goes on from the surface it composited (tmin = its t): our BVH's
            // interval is open at tmin, so that surface (and anything before it) is skipped.
            if (tmin > 0.0 && t <= tmin) {
                continue;
            }
            if (candidate(k, b.x, b.y, shadow)) {
                rayQueryConfirmIntersection(&rq);
            }
        }
    }
    let h = rayQueryGetCommittedIntersection(&rq);
    if (h.kind == RAY_QUERY_INTERSECTION_NONE) {
        return Hit(tmax, 0.0, 0.0, 0u, false);
    }
    let k = rq_triangle(h.geometry_index, h.primitive_index);
    if (RETEST_HITS == 1u) {
        let ours = intersect(triangles[k], ray, 0.0, MISS);
        if (ours.found) {
            return Hit(ours.t, ours.u, ours.v, k, true);
        }
    }
    return Hit(h.t, h.barycentrics.x, h.barycentrics.y, k, true);
}
