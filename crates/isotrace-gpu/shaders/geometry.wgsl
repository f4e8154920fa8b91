// Geometry: the analytic shapes (crates/isotrace-render/src/shape.rs), triangles by the watertight
// test of Woop, Benthin and Wald 2013, binary BVHs (the top level over objects and one per mesh),
// and the world's nearest-hit and occlusion queries.

const BVH_STACK: u32 = 64u;
const INTERIOR: u32 = 0x80000000u;

fn rectangle_hit(obj: Object, o_world: vec3<f32>, d_world: vec3<f32>, tmin: f32, tmax: f32) -> Hit {
    // (a, b, h) of the origin and the direction: h is the height over the plane
    let o = affine_point(obj.p, 0u, o_world);
    let d = affine_vector(obj.p, 0u, d_world);
    let t = -o.z / d.z;
    if !(t > tmin && t <= tmax) {
        return no_hit();
    }
    if abs(o.x + t * d.x) <= 1.0 && abs(o.y + t * d.y) <= 1.0 {
        return Hit(t, obj.p[2].xyz, 0u);
    }
    return no_hit();
}

fn affine_point(rows: array<vec4<f32>, 6>, first: u32, p: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(rows[first].xyz, p) + rows[first].w, dot(rows[first + 1u].xyz, p) + rows[first + 1u].w,
                     dot(rows[first + 2u].xyz, p) + rows[first + 2u].w);
}

fn affine_vector(rows: array<vec4<f32>, 6>, first: u32, v: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(rows[first].xyz, v), dot(rows[first + 1u].xyz, v), dot(rows[first + 2u].xyz, v));
}

// A cube's object normal n to world: the inverse transpose of to_world, the transpose of to_object.
fn cuboid_normal(obj: Object, n: vec3<f32>) -> vec3<f32> {
    return normalize(obj.p[0].xyz * n.x + obj.p[1].xyz * n.y + obj.p[2].xyz * n.z);
}

fn cuboid_hit(obj: Object, o_world: vec3<f32>, d_world: vec3<f32>, tmin: f32, tmax: f32) -> Hit {
    let o = affine_point(obj.p, 0u, o_world);
    let d = affine_vector(obj.p, 0u, d_world);
    let inv = safe_inverse(d);
    let t0 = (vec3<f32>(-1.0) - o) * inv;
    let t1 = (vec3<f32>(1.0) - o) * inv;
    let near = min(t0, t1);
    let far = max(t0, t1);
    let tn = max(near.x, max(near.y, near.z));
    let tf = min(far.x, min(far.y, far.z));
    if tn > tf {
        return no_hit();
    }
    var t = 0.0;
    var axis_of = near;
    var sign = -1.0;
    if tn > tmin {
        t = tn;
    } else if tf > tmin {
        t = tf;
        axis_of = far;
        sign = 1.0;
    } else {
        return no_hit();
    }
    if t > tmax {
        return no_hit();
    }
    var axis = 2u;
    if axis_of.x == t {
        axis = 0u;
    } else if axis_of.y == t {
        axis = 1u;
    }
    var n = vec3<f32>(0.0);
    n[axis] = sign * select(-1.0, 1.0, d[axis] >= 0.0);
    return Hit(t, cuboid_normal(obj, n), 0u);
}

fn sphere_hit(obj: Object, o: vec3<f32>, d: vec3<f32>, tmin: f32, tmax: f32) -> Hit {
    let center = obj.p[0].xyz;
    let radius = obj.p[0].w;
    let f = o - center;
    let a = dot(d, d);
    let b = -dot(f, d);
    let c = dot(f, f) - radius * radius;
    let foot = f + (b / a) * d;
    let disc = radius * radius - dot(foot, foot);
    if disc < 0.0 {
        return no_hit();
    }
    let q = b + select(-1.0, 1.0, b >= 0.0) * sqrt(a * disc);
    var t0 = 0.0;
    var t1 = 0.0;
    if q != 0.0 {
        t0 = c / q;
        t1 = q / a;
    }
    let near = min(t0, t1);
    let far = max(t0, t1);
    var t = far;
    if near > tmin {
        t = near;
    }
    if !(t > tmin && t <= tmax) {
        return no_hit();
    }
    return Hit(t, normalize((o + t * d - center) / radius), 0u);
}

// A ray sheared for the watertight triangle test.
struct Sheared {
    k: vec3<u32>,
    s: vec3<f32>,
}

fn shear(d: vec3<f32>) -> Sheared {
    let a = abs(d);
    var kz = 2u;
    if a.x >= a.y && a.x >= a.z {
        kz = 0u;
    } else if a.y >= a.z {
        kz = 1u;
    }
    var kx = (kz + 1u) % 3u;
    var ky = (kx + 1u) % 3u;
    if d[kz] < 0.0 {
        let swap = kx;
        kx = ky;
        ky = swap;
    }
    return Sheared(vec3<u32>(kx, ky, kz), vec3<f32>(d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]));
}

// t of the hit on triangle `tri` (global index), BIG for none.
fn triangle_t(tri: u32, o: vec3<f32>, sh: Sheared, tmin: f32, tmax: f32) -> f32 {
    let a = triangle_corner(tri, 0u) - o;
    let b = triangle_corner(tri, 1u) - o;
    let c = triangle_corner(tri, 2u) - o;
    let k = sh.k;
    let ax = a[k.x] - sh.s.x * a[k.z];
    let ay = a[k.y] - sh.s.y * a[k.z];
    let bx = b[k.x] - sh.s.x * b[k.z];
    let by = b[k.y] - sh.s.y * b[k.z];
    let cx = c[k.x] - sh.s.x * c[k.z];
    let cy = c[k.y] - sh.s.y * c[k.z];
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return BIG;
    }
    let det = u + v + w;
    if det == 0.0 {
        return BIG;
    }
    let tt = u * (sh.s.z * a[k.z]) + v * (sh.s.z * b[k.z]) + w * (sh.s.z * c[k.z]);
    let t = tt / det;
    if t > tmin && t <= tmax {
        return t;
    }
    return BIG;
}

fn triangle_corner(tri: u32, corner: u32) -> vec3<f32> {
    return triangles[3u * tri + corner].xyz;
}

fn triangle_normal(tri: u32) -> vec3<f32> {
    let a = triangle_corner(tri, 0u);
    let n = cross(triangle_corner(tri, 1u) - a, triangle_corner(tri, 2u) - a);
    let l = length(n);
    if l > 0.0 {
        return n / l;
    }
    return vec3<f32>(0.0);
}

// Where the ray enters the box [lo, hi] within [tmin, tmax], BIG where it does not meet it there.
fn box_entry(lo: vec3<f32>, hi: vec3<f32>, o: vec3<f32>, inv: vec3<f32>, tmin: f32, tmax: f32) -> f32 {
    let s = slab(lo, hi, o, inv);
    if s.x <= s.y && s.y >= tmin && s.x <= tmax {
        return max(s.x, tmin);
    }
    return BIG;
}

fn node_entry(n: BvhNode, o: vec3<f32>, inv: vec3<f32>, tmin: f32, tmax: f32) -> f32 {
    return box_entry(n.min, n.max, o, inv, tmin, tmax);
}

// An interior node's two children onto a traversal stack, the nearer last (visited first).
fn push_children(stack: ptr<function, array<u32, BVH_STACK>>, sp: ptr<function, u32>, n: BvhNode, d: vec3<f32>) {
    let axis = n.count_or_axis & 3u;
    var near = n.index;
    var far = n.index + 1u;
    if d[axis] < 0.0 {
        near = n.index + 1u;
        far = n.index;
    }
    (*stack)[*sp] = far;
    (*stack)[*sp + 1u] = near;
    *sp += 2u;
}

// The nearest triangle of mesh `obj` hit in (tmin, tmax], or any when `any` (then t is a hit's).
fn mesh_hit(obj: Object, o: vec3<f32>, d: vec3<f32>, tmin: f32, tmax_in: f32, any: bool) -> Hit {
    let base = obj.data0;
    let index_base = obj.data1;
    let tri_base = obj.data2;
    let inv = safe_inverse(d);
    let sh = shear(d);
    var tmax = tmax_in;
    var best = no_hit();
    var stack: array<u32, BVH_STACK>;
    var sp = 0u;
    if node_entry(nodes[base], o, inv, tmin, tmax) >= BIG {
        return best;
    }
    stack[0] = 0u;
    sp = 1u;
    while sp > 0u {
        sp--;
        let n = nodes[base + stack[sp]];
        if node_entry(n, o, inv, tmin, tmax) >= BIG {
            continue;
        }
        if (n.count_or_axis & INTERIOR) == 0u {
            for (var k = 0u; k < n.count_or_axis; k++) {
                let tri = tri_base + words[index_base + n.index + k];
                let t = triangle_t(tri, o, sh, tmin, tmax);
                if t < BIG {
                    tmax = t;
                    best = Hit(t, triangle_normal(tri), 0u);
                    if any {
                        return best;
                    }
                }
            }
        } else if sp + 2u <= BVH_STACK {
            push_children(&stack, &sp, n, d);
        }
    }
    return best;
}

// Object k's nearest hit in (tmin, tmax], for the analytic shapes (scene_hit marches implicit
// surfaces and traverses meshes after its own traversal).
fn object_hit(obj: Object, k: u32, o: vec3<f32>, d: vec3<f32>, tmin: f32, tmax: f32) -> Hit {
    var h = no_hit();
    if HAS_RECTANGLE && obj.kind == KIND_RECTANGLE {
        h = rectangle_hit(obj, o, d, tmin, tmax);
    } else if HAS_CUBOID && obj.kind == KIND_CUBOID {
        h = cuboid_hit(obj, o, d, tmin, tmax);
    } else if HAS_SPHERE && obj.kind == KIND_SPHERE {
        h = sphere_hit(obj, o, d, tmin, tmax);
    }
    h.object = k;
    return h;
}

// Object k as scene_hit reads it: from the uniform copy in a LINEAR_SCAN variant.
fn scene_object(k: u32) -> Object {
    if LINEAR_SCAN {
        return scan_objects[min(k, SCAN_OBJECTS - 1u)];
    }
    return objects[k];
}

// Implicit surfaces and meshes a traversal round collects before it marches or traverses them.
const CANDIDATES: u32 = 4u;

// What a round of scene_hit has found so far.
struct Round {
    best: Hit,
    tmax: f32,
    // implicit surfaces and meshes still to be marched or traversed, the lowest indices first
    candidates: array<u32, CANDIDATES>,
    count: u32,
}

// A round's visit of object k: an analytic shape is tested (in the first round only), an
// implicit surface or a mesh of index above `after` kept as a candidate (the CANDIDATES lowest).
fn visit(round: ptr<function, Round>, k: u32, o: vec3<f32>, d: vec3<f32>, inv: vec3<f32>, tmin: f32, after: i32,
         first_round: bool) {
    let obj = scene_object(k);
    let kind = obj.kind;
    if (HAS_IMPLICIT && kind == KIND_IMPLICIT) || (HAS_MESH && kind == KIND_MESH) {
        // the scan has not culled by the objects' boxes as the BVH's traversal has
        var meets_box = true;
        if LINEAR_SCAN {
            // an implicit surface's box is in its parameters, a mesh's is its BVH's root
            var lo = obj.p[0].xyz;
            var hi = obj.p[1].xyz;
            if kind == KIND_MESH {
                let root = nodes[obj.data0];
                lo = root.min;
                hi = root.max;
            }
            meets_box = box_entry(lo, hi, o, inv, tmin, (*round).tmax) < BIG;
        }
        if meets_box && i32(k) > after {
            if (*round).count < CANDIDATES {
                (*round).candidates[(*round).count] = k;
                (*round).count++;
            } else {
                var top = 0u;
                for (var c = 1u; c < CANDIDATES; c++) {
                    if (*round).candidates[c] > (*round).candidates[top] {
                        top = c;
                    }
                }
                if k < (*round).candidates[top] {
                    (*round).candidates[top] = k;
                }
            }
        }
    } else if first_round {
        let h = object_hit(obj, k, o, d, tmin, (*round).tmax);
        if h.t < BIG {
            (*round).tmax = h.t;
            (*round).best = h;
        }
    }
}

// The world's nearest hit in (tmin, tmax] (any hit when `any`).
//
// Neither the march of implicit surfaces nor the traversal of a mesh's BVH is called inside
// this traversal loop: each round visits the objects the ray may meet, testing the analytic
// shapes at once (in the first round) and collecting the implicit surfaces and meshes, up to
// CANDIDATES of the lowest indices not yet done; then marches or traverses those. A round that
// collected fewer than CANDIDATES was the last. (With the march and the mesh traversal inlined
// into the traversal loop, a software GPU ran every ray 8 to 17 times slower, whether it met an
// implicit surface or not.) A round visits the leaves of the top-level BVH the ray enters, or,
// in a LINEAR_SCAN variant (scenes of few objects), every object in turn: a loop of one trip
// count for all lanes, without a stack.
fn scene_hit(o: vec3<f32>, d: vec3<f32>, tmin: f32, tmax_in: f32, any: bool) -> Hit {
    var round: Round;
    round.best = no_hit();
    round.tmax = tmax_in;
    if header.top_node_count == 0u {
        return round.best;
    }
    let inv = safe_inverse(d);
    // implicit surfaces of index above `after` are still to be marched
    var after = -1;
    var first_round = true;
    loop {
        round.count = 0u;
        if LINEAR_SCAN {
            for (var k = 0u; k < header.object_count; k++) {
                visit(&round, k, o, d, inv, tmin, after, first_round);
                if any && round.best.t < BIG {
                    return round.best;
                }
            }
        } else {
            var stack: array<u32, BVH_STACK>;
            stack[0] = 0u;
            var sp = 1u;
            while sp > 0u {
                sp--;
                let n = nodes[stack[sp]];
                if node_entry(n, o, inv, tmin, round.tmax) >= BIG {
                    continue;
                }
                if (n.count_or_axis & INTERIOR) == 0u {
                    for (var j = 0u; j < n.count_or_axis; j++) {
                        visit(&round, words[n.index + j], o, d, inv, tmin, after, first_round);
                        if any && round.best.t < BIG {
                            return round.best;
                        }
                    }
                } else if sp + 2u <= BVH_STACK {
                    push_children(&stack, &sp, n, d);
                }
            }
        }
        first_round = false;
        var highest = after;
        for (var c = 0u; c < round.count; c++) {
            let k = round.candidates[c];
            highest = max(highest, i32(k));
            let obj = objects[k];
            var h = no_hit();
            if HAS_IMPLICIT && obj.kind == KIND_IMPLICIT {
                let m = march(obj, o, d, tmin, round.tmax);
                if m.t > tmin && m.t <= round.tmax {
                    h = Hit(m.t, m.normal, k);
                }
            } else if HAS_MESH && obj.kind == KIND_MESH {
                h = mesh_hit(obj, o, d, tmin, round.tmax, any);
                h.object = k;
            }
            if h.t < BIG {
                round.tmax = h.t;
                round.best = h;
                if any {
                    return round.best;
                }
            }
        }
        after = highest;
        if round.count < CANDIDATES {
            break;
        }
    }
    return round.best;
}

// The secondary-ray origin off a surface (Wächter and Binder 2019), the CPU's constants.
fn offset_origin(p: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    var out = p;
    for (var i = 0u; i < 3u; i++) {
        if abs(p[i]) < 1.0 / 32.0 {
            out[i] = p[i] + n[i] / 65536.0;
        } else {
            let units = i32(256.0 * n[i]);
            let step = select(units, -units, p[i] < 0.0);
            out[i] = bitcast<f32>(bitcast<i32>(p[i]) + step);
        }
    }
    return out;
}

// Whether the segment between two surface points is clear.
fn visible(origin_point: vec3<f32>, from_normal: vec3<f32>, to: vec3<f32>, to_normal: vec3<f32>) -> bool {
    let a = offset_origin(origin_point, from_normal);
    let b = offset_origin(to, to_normal);
    return scene_hit(a, b - a, 0.0, 1.0 - 1e-4, true).t >= BIG;
}
