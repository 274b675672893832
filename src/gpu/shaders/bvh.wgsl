// The BVH traversal: `trace` walking our binned-SAH BVH (`nodes`, `triangles` of group 0),
// near child first, with a fixed stack of STACK_SIZE entries. The twin of `trace::cpu`'s walk.
// Composed with shade.wgsl, which defines what it uses (`Ray`, `Hit`, `MISS`, `intersect`,
// `c_rays`) and calls it; the module is `shaders::trace_module`.

fn box_entry(node: Node, ray: Ray, tmax: f32) -> f32 {
    let t0x = (node.min.x - ray.o.x) * ray.inv.x;
    let t1x = (node.max.x - ray.o.x) * ray.inv.x;
    let t0y = (node.min.y - ray.o.y) * ray.inv.y;
    let t1y = (node.max.y - ray.o.y) * ray.inv.y;
    let t0z = (node.min.z - ray.o.z) * ray.inv.z;
    let t1z = (node.max.z - ray.o.z) * ray.inv.z;
    let tn = fmax(fmax(fmin(t0x, t1x), fmin(t0y, t1y)), fmax(fmin(t0z, t1z), 0.0));
    let tf = fmin(fmin(fmax(t0x, t1x), fmax(t0y, t1y)), fmin(fmax(t0z, t1z), tmax));
    return select(MISS, tn, tn <= tf);
}

fn trace(ray: Ray, tmin: f32, tmax: f32, shadow: bool) -> Hit {
    c_rays += 1u;
    var best = Hit(tmax, 0.0, 0.0, 0u, false);
    if (box_entry(nodes[0], ray, best.t) == MISS) {
        return best;
    }
    var stack: array<u32, STACK_SIZE>;
    var stack_t: array<f32, STACK_SIZE>;
    var sp = 0u;
    var node = 0u;
    loop {
        let n = nodes[node];
        var descend = false;
        if (n.count > 0u) {
            for (var k = n.first; k < n.first + n.count; k++) {
                let tri = triangles[k];
                let h = intersect(tri, ray, tmin, best.t);
                if (h.found) {
                    if (candidate(k, h.u, h.v, shadow)) {
                        best = Hit(h.t, h.u, h.v, k, true);
                        if (shadow) {
                            return best;
                        }
                    }
                }
            }
        } else {
            let l = n.first;
            let tl = box_entry(nodes[l], ray, best.t);
            let tr = box_entry(nodes[l + 1u], ray, best.t);
            if (tl != MISS && tr != MISS) {
                var near = l;
                var far = l + 1u;
                var t_far = tr;
                if (tr < tl) {
                    near = l + 1u;
                    far = l;
                    t_far = tl;
                }
                if (sp < STACK_SIZE) {
                    stack[sp] = far;
                    stack_t[sp] = t_far;
                    sp += 1u;
                }
                node = near;
                descend = true;
            } else if (tl != MISS) {
                node = l;
                descend = true;
            } else if (tr != MISS) {
                node = l + 1u;
                descend = true;
            }
        }
        if (!descend) {
            // Pop the next node still in front of the best hit.
            var next = false;
            loop {
                if (sp == 0u) {
                    break;
                }
                sp -= 1u;
                if (stack_t[sp] <= best.t) {
                    node = stack[sp];
                    next = true;
                    break;
                }
            }
            if (!next) {
                break;
            }
        }
    }
    return best;
}
