// Fields: the kernels, the blobby primitives, the support grid (point lookups and a 3D-DDA along
// rays, Amanatides and Woo 1987), the distance shapes, and the field program's three readings:
// the value (and gradient), the directional slope bound over a segment of a ray (Galin et al.
// 2020), and where along a ray the field may first vary.

// ---- kernels, as functions of q = r²/R² ----

fn expm1(x: f32) -> f32 {
    if abs(x) < 1e-3 {
        return x * (1.0 + x * (0.5 + x * (1.0 / 6.0)));
    }
    return exp(x) - 1.0;
}

fn kernel_value(pr: Prim, q: f32) -> f32 {
    if q >= 1.0 {
        return 0.0;
    }
    let k = pr.kernel;
    if KERNEL_BLINN && k == 0u {
        return (expm1(-pr.blobbiness * q) - pr.floor_m1) * pr.inverse_norm;
    }
    if KERNEL_METABALL && k == 1u {
        if q < 1.0 / 9.0 {
            return 1.0 - 3.0 * q;
        }
        let x = sqrt(q);
        return 1.5 * (1.0 - x) * (1.0 - x);
    }
    if KERNEL_SOFT && k == 2u {
        return 1.0 + q * (-22.0 / 9.0 + q * (17.0 / 9.0 - q * 4.0 / 9.0));
    }
    if KERNEL_MURAKAMI && k == 3u {
        return (1.0 - q) * (1.0 - q);
    }
    if KERNEL_CUBIC {
        let t = 1.0 - q;
        return t * t * t;
    }
    return 0.0;
}

// dk/dq.
fn kernel_derivative(pr: Prim, q: f32) -> f32 {
    if q >= 1.0 {
        return 0.0;
    }
    let k = pr.kernel;
    if KERNEL_BLINN && k == 0u {
        return -pr.blobbiness * exp(-pr.blobbiness * q) * pr.inverse_norm;
    }
    if KERNEL_METABALL && k == 1u {
        if q < 1.0 / 9.0 {
            return -3.0;
        }
        let x = sqrt(q);
        return -1.5 * (1.0 - x) / x;
    }
    if KERNEL_SOFT && k == 2u {
        return -22.0 / 9.0 + q * (34.0 / 9.0 - q * 4.0 / 3.0);
    }
    if KERNEL_MURAKAMI && k == 3u {
        return -2.0 * (1.0 - q);
    }
    if KERNEL_CUBIC {
        let t = 1.0 - q;
        return -3.0 * t * t;
    }
    return 0.0;
}

// |dk/dr| at distance r (unit strength), the limit from inside at and past R.
fn kernel_slope(pr: Prim, r_in: f32) -> f32 {
    let r = min(r_in, pr.radius * (1.0 - 1e-6));
    return abs(kernel_derivative(pr, r * r * pr.inverse_radius2) * pr.inverse_radius2 * 2.0 * r);
}

// max |dk/dr| for r in [r0, r1] (|dk/dr| is unimodal in r).
fn max_slope_between(pr: Prim, r0: f32, r1: f32) -> f32 {
    if r0 > pr.radius {
        return 0.0;
    }
    let peak = pr.peak_x * pr.radius;
    return kernel_slope(pr, clamp(peak, r0, min(r1, pr.radius)));
}

// ---- primitives ----

fn prim_offset(pr: Prim, p: vec3<f32>) -> vec3<f32> {
    let d = p - pr.start;
    if pr.inverse_axis_length2 == 0.0 {
        return d;
    }
    let t = clamp(dot(d, pr.axis) * pr.inverse_axis_length2, 0.0, 1.0);
    return d - pr.axis * t;
}

fn prim_value(pr: Prim, p: vec3<f32>) -> f32 {
    let d = prim_offset(pr, p);
    let s = dot(d, d);
    if s >= pr.radius2 {
        return 0.0;
    }
    return pr.strength * kernel_value(pr, s * pr.inverse_radius2);
}

// (value, gradient).
fn prim_value_gradient(pr: Prim, p: vec3<f32>) -> vec4<f32> {
    let d = prim_offset(pr, p);
    let s = dot(d, d);
    if s >= pr.radius2 {
        return vec4<f32>(0.0);
    }
    let q = s * pr.inverse_radius2;
    let slope = pr.strength * kernel_derivative(pr, q) * pr.inverse_radius2;
    return vec4<f32>(pr.strength * kernel_value(pr, q), d * (2.0 * slope));
}

// (min, max) squared distance from a segment skeleton to the points of a box.
fn segment_box_range(pr: Prim, lo: vec3<f32>, hi: vec3<f32>) -> vec2<f32> {
    var far = 0.0;
    for (var k = 0u; k < 8u; k++) {
        let c = vec3<f32>(select(lo.x, hi.x, (k & 1u) != 0u), select(lo.y, hi.y, (k & 2u) != 0u),
                          select(lo.z, hi.z, (k & 4u) != 0u));
        let o = prim_offset(pr, c);
        far = max(far, dot(o, o));
    }
    let center = 0.5 * (lo + hi);
    let oc = prim_offset(pr, center);
    let near = max(sqrt(dot(oc, oc)) - 0.5 * length(hi - lo), 0.0);
    let sk_lo = min(pr.start, pr.start + pr.axis);
    let sk_hi = max(pr.start, pr.start + pr.axis);
    let gap = max(max(sk_lo - hi, lo - sk_hi), vec3<f32>(0.0));
    return vec2<f32>(max(near * near, dot(gap, gap)), far);
}

// A bound on |d/ds F(o + s d)| over s in [s0, s1] (d a unit direction).
fn prim_directional_slope(pr: Prim, o: vec3<f32>, d: vec3<f32>, s0: f32, s1: f32) -> f32 {
    if pr.inverse_axis_length2 == 0.0 {
        let c = pr.start;
        let along = dot(c - o, d);
        let foot = o + along * d;
        let h2 = dot(c - foot, c - foot);
        let u0 = s0 - along;
        let u1 = s1 - along;
        var nearest2 = h2;
        if !(u0 <= 0.0 && u1 >= 0.0) {
            nearest2 = h2 + min(u0 * u0, u1 * u1);
        }
        let farthest2 = h2 + max(u0 * u0, u1 * u1);
        let u = max(abs(u0), abs(u1));
        var cosine = 0.0;
        if farthest2 > 0.0 {
            cosine = min(u / sqrt(farthest2), 1.0);
        }
        return abs(pr.strength) * max_slope_between(pr, sqrt(nearest2), sqrt(farthest2)) * cosine;
    }
    let a = o + s0 * d;
    let b = o + s1 * d;
    let range = segment_box_range(pr, min(a, b), max(a, b));
    return abs(pr.strength) * max_slope_between(pr, sqrt(range.x), sqrt(range.y));
}

// The first s in [s0, s1] at which o + s d is in the primitive's support (BIG: never).
fn prim_support_entry(pr: Prim, o: vec3<f32>, d: vec3<f32>, s0: f32, s1: f32) -> f32 {
    let reach = pr.radius;
    var enter = 0.0;
    var exit = 0.0;
    if pr.inverse_axis_length2 == 0.0 {
        let c = pr.start;
        let along = dot(c - o, d);
        let off = o + along * d - c;
        let h2 = dot(off, off);
        if h2 > reach * reach {
            return BIG;
        }
        let half = sqrt(reach * reach - h2);
        enter = along - half;
        exit = along + half;
    } else {
        let lo = min(pr.start, pr.start + pr.axis) - vec3<f32>(reach);
        let hi = max(pr.start, pr.start + pr.axis) + vec3<f32>(reach);
        let e = slab(lo, hi, o, safe_inverse(d));
        enter = e.x;
        exit = e.y;
    }
    if enter <= exit && exit >= s0 && enter <= s1 {
        return max(enter, s0);
    }
    return BIG;
}

// ---- the support grid of a blobby leaf at ops[pc] (two slots) ----

fn blob_cell_span(pc: u32, c: u32) -> vec2<u32> {
    let at = ops[pc].head.w + c;
    return vec2<u32>(words[at], words[at + 1u]);
}

fn blob_sum(pc: u32, p: vec3<f32>) -> f32 {
    let a = ops[pc];
    let b = ops[pc + 1u];
    let lo = a.p0.xyz;
    let hi = a.p2.xyz;
    if !(all(p >= lo) && all(p <= hi)) {
        return 0.0;
    }
    let res = b.head.xyz;
    let g = min(vec3<u32>((p - lo) * a.p1.xyz), res - vec3<u32>(1u));
    let span = blob_cell_span(pc, g.x + res.x * (g.y + res.y * g.z));
    var f = 0.0;
    for (var k = span.x; k < span.y; k++) {
        f += prim_value(prims[a.head.y + words[b.head.w + k]], p);
    }
    return f;
}

fn blob_sum_gradient(pc: u32, p: vec3<f32>) -> vec4<f32> {
    let a = ops[pc];
    let b = ops[pc + 1u];
    let lo = a.p0.xyz;
    let hi = a.p2.xyz;
    if !(all(p >= lo) && all(p <= hi)) {
        return vec4<f32>(0.0);
    }
    let res = b.head.xyz;
    let g = min(vec3<u32>((p - lo) * a.p1.xyz), res - vec3<u32>(1u));
    let span = blob_cell_span(pc, g.x + res.x * (g.y + res.y * g.z));
    var f = vec4<f32>(0.0);
    for (var k = span.x; k < span.y; k++) {
        f += prim_value_gradient(prims[a.head.y + words[b.head.w + k]], p);
    }
    return f;
}

// A walk through the cells of a blobby leaf's grid along o + s d, s in [s, end].
struct Dda {
    cell: vec3<i32>,
    step: vec3<i32>,
    t_next: vec3<f32>,
    t_delta: vec3<f32>,
    t: f32,
    end: f32,
}

fn dda_begin(pc: u32, o: vec3<f32>, d: vec3<f32>, s0: f32, s1: f32) -> Dda {
    let a = ops[pc];
    let b = ops[pc + 1u];
    let lo = a.p0.xyz;
    let hi = a.p2.xyz;
    let inv = safe_inverse(d);
    let span = slab(lo, hi, o, inv);
    var w: Dda;
    w.t = max(span.x, s0);
    w.end = min(span.y, s1);
    if w.t > w.end {
        return w;
    }
    let res = vec3<i32>(b.head.xyz);
    let size = b.p0.xyz;
    let p = o + w.t * d;
    w.cell = clamp(vec3<i32>(floor((p - lo) * a.p1.xyz)), vec3<i32>(0), res - vec3<i32>(1));
    w.step = select(vec3<i32>(-1), vec3<i32>(1), d >= vec3<f32>(0.0));
    let boundary = lo + (vec3<f32>(w.cell) + select(vec3<f32>(0.0), vec3<f32>(1.0), d >= vec3<f32>(0.0))) * size;
    w.t_next = select((boundary - o) * inv, vec3<f32>(BIG), abs(d) < vec3<f32>(1e-30));
    w.t_delta = select(size * abs(inv), vec3<f32>(BIG), abs(d) < vec3<f32>(1e-30));
    return w;
}

fn dda_exit(w: Dda) -> f32 {
    return min(min(w.t_next.x, min(w.t_next.y, w.t_next.z)), w.end);
}

// Steps into the next cell; false once past the end or out of the grid.
fn dda_advance(w: ptr<function, Dda>, res: vec3<i32>) -> bool {
    let tn = (*w).t_next;
    var axis = 0;
    if tn.y < tn.x && tn.y <= tn.z {
        axis = 1;
    } else if tn.z < tn.x && tn.z < tn.y {
        axis = 2;
    }
    (*w).t = tn[axis];
    if (*w).t > (*w).end {
        return false;
    }
    (*w).cell[axis] += (*w).step[axis];
    (*w).t_next[axis] += (*w).t_delta[axis];
    let c = (*w).cell[axis];
    return c >= 0 && c < res[axis];
}

// The first s in [s0, s1] where a primitive's support meets the ray (BIG: none), walking the
// cells in order and stopping once no later cell can hold a nearer entry.
fn blob_support_entry(pc: u32, o: vec3<f32>, d: vec3<f32>, s0: f32, s1: f32) -> f32 {
    let a = ops[pc];
    let b = ops[pc + 1u];
    let res = vec3<i32>(b.head.xyz);
    var w = dda_begin(pc, o, d, s0, s1);
    var best = BIG;
    if w.t > w.end {
        return best;
    }
    let limit = u32(res.x + res.y + res.z) + 3u;
    for (var i = 0u; i < limit; i++) {
        let c = vec3<u32>(w.cell);
        let span = blob_cell_span(pc, c.x + u32(res.x) * (c.y + u32(res.y) * c.z));
        for (var k = span.x; k < span.y; k++) {
            let e = prim_support_entry(prims[a.head.y + words[b.head.w + k]], o, d, s0, min(s1, best));
            best = min(best, e);
        }
        if best <= dda_exit(w) {
            break;
        }
        if !dda_advance(&w, res) {
            break;
        }
    }
    return best;
}

// A bound on |dF/ds| along the segment: the largest, over the cells the segment crosses, of the
// sum of the slope bounds of the primitives listed there over the part of the segment in the
// cell (every point of the segment is in some cell, and only that cell's primitives reach it).
fn blob_directional_slope(pc: u32, o: vec3<f32>, d: vec3<f32>, s0: f32, s1: f32) -> f32 {
    let a = ops[pc];
    let b = ops[pc + 1u];
    let res = vec3<i32>(b.head.xyz);
    var w = dda_begin(pc, o, d, s0, s1);
    var worst = 0.0;
    if w.t > w.end {
        return worst;
    }
    // each cell's stretch is widened a little against the walk's rounding
    let margin = 1e-3 * min(b.p0.x, min(b.p0.y, b.p0.z));
    let limit = u32(res.x + res.y + res.z) + 3u;
    for (var i = 0u; i < limit; i++) {
        let c = vec3<u32>(w.cell);
        let span = blob_cell_span(pc, c.x + u32(res.x) * (c.y + u32(res.y) * c.z));
        let lo = max(s0, w.t - margin);
        let hi = min(s1, dda_exit(w) + margin);
        var sum = 0.0;
        for (var k = span.x; k < span.y; k++) {
            sum += prim_directional_slope(prims[a.head.y + words[b.head.w + k]], o, d, lo, hi);
        }
        worst = max(worst, sum);
        if !dda_advance(&w, res) {
            break;
        }
    }
    // (single precision's rounding of the bounds, covered)
    return worst * 1.0001;
}

// ---- distance shapes ----

fn box3(p: vec3<f32>, h: vec3<f32>) -> vec4<f32> {
    let q = abs(p) - h;
    let outside = max(q, vec3<f32>(0.0));
    let len = length(outside);
    let m = max(q.x, max(q.y, q.z));
    let s = select(vec3<f32>(-1.0), vec3<f32>(1.0), p >= vec3<f32>(0.0));
    var g: vec3<f32>;
    if len > 0.0 {
        g = outside / len * s;
    } else if q.x == m {
        g = vec3<f32>(s.x, 0.0, 0.0);
    } else if q.y == m {
        g = vec3<f32>(0.0, s.y, 0.0);
    } else {
        g = vec3<f32>(0.0, 0.0, s.z);
    }
    return vec4<f32>(len + min(m, 0.0), g);
}

fn box2(p: vec2<f32>, h: vec2<f32>) -> vec3<f32> {
    let q = abs(p) - h;
    let outside = max(q, vec2<f32>(0.0));
    let len = length(outside);
    let inside = min(max(q.x, q.y), 0.0);
    let s = select(vec2<f32>(-1.0), vec2<f32>(1.0), p >= vec2<f32>(0.0));
    var g: vec2<f32>;
    if len > 0.0 {
        g = outside / len * s;
    } else if q.x > q.y {
        g = vec2<f32>(s.x, 0.0);
    } else {
        g = vec2<f32>(0.0, s.y);
    }
    return vec3<f32>(len + inside, g);
}

fn unit_or(v: vec3<f32>, fallback: vec3<f32>) -> vec3<f32> {
    let l = length(v);
    if l > 0.0 {
        return v / l;
    }
    return fallback;
}

// (signed distance, gradient) of the shape of op at p.
fn shape_value_gradient(o: FieldOp, p: vec3<f32>) -> vec4<f32> {
    let kind = o.head.y;
    if SHAPE_SPHERE && kind == 0u {
        return vec4<f32>(length(p) - o.p0.x, unit_or(p, vec3<f32>(0.0, 1.0, 0.0)));
    }
    if SHAPE_BOX && kind == 1u {
        let r = o.p0.w;
        let b = box3(p, o.p0.xyz - vec3<f32>(r));
        return vec4<f32>(b.x - r, b.yzw);
    }
    if SHAPE_TORUS && kind == 2u {
        let ring = vec2<f32>(p.x, p.z);
        let rl = length(ring);
        let q = vec2<f32>(rl - o.p0.x, p.y);
        let ql = length(q);
        var dir = vec2<f32>(1.0, 0.0);
        if rl > 0.0 {
            dir = ring / rl;
        }
        var g = vec2<f32>(1.0, 0.0);
        if ql > 0.0 {
            g = q / ql;
        }
        return vec4<f32>(ql - o.p0.y, dir.x * g.x, g.y, dir.y * g.x);
    }
    if SHAPE_CYLINDER && kind == 3u {
        let ring = vec2<f32>(p.x, p.z);
        let rl = length(ring);
        let b = box2(vec2<f32>(rl, p.y), o.p0.xy);
        var dir = vec2<f32>(1.0, 0.0);
        if rl > 0.0 {
            dir = ring / rl;
        }
        return vec4<f32>(b.x, dir.x * b.y, b.z, dir.y * b.y);
    }
    if SHAPE_CAPSULE && kind == 4u {
        let a = o.p0.xyz;
        let ab = o.p1.xyz - a;
        let len2 = dot(ab, ab);
        var t = 0.0;
        if len2 > 0.0 {
            t = clamp(dot(p - a, ab) / len2, 0.0, 1.0);
        }
        let d = p - (a + ab * t);
        return vec4<f32>(length(d) - o.p0.w, unit_or(d, vec3<f32>(0.0, 1.0, 0.0)));
    }
    if SHAPE_PLANE {
        return vec4<f32>(dot(o.p0.xyz, p) - o.p0.w, o.p0.xyz);
    }
    return vec4<f32>(BIG, 0.0, 1.0, 0.0);
}

// ---- the field program ----

// The quadratic smooth minimum: (value, weight of a).
fn smooth_min(a: f32, b: f32, k: f32) -> vec2<f32> {
    if k <= 0.0 {
        return select(vec2<f32>(b, 0.0), vec2<f32>(a, 1.0), a <= b);
    }
    let h = max(k - abs(a - b), 0.0) / k;
    let v = min(a, b) - h * h * k * 0.25;
    return vec2<f32>(v, select(0.5 * h, 1.0 - 0.5 * h, a <= b));
}

// A Boolean of (value, gradient) pairs.
fn csg(o: FieldOp, a: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    let k = o.p0.x;
    switch o.head.y {
        case 0u: {
            let m = smooth_min(a.x, b.x, k);
            return vec4<f32>(m.x, a.yzw * m.y + b.yzw * (1.0 - m.y));
        }
        case 1u: {
            let m = smooth_min(-a.x, -b.x, k);
            return vec4<f32>(-m.x, a.yzw * m.y + b.yzw * (1.0 - m.y));
        }
        default: {
            let m = smooth_min(-a.x, b.x, k);
            return vec4<f32>(-m.x, a.yzw * m.y - b.yzw * (1.0 - m.y));
        }
    }
}

// φ and ∇φ at p of the program ops[first .. first + count].
fn field_value_gradient(first: u32, count: u32, p_world: vec3<f32>) -> vec4<f32> {
    // a lone blobby sum or shape needs no stack machine
    if count <= 2u || !FIELD_PROGRAMS {
        let o = ops[first];
        if o.head.x == OP_BLOBBY {
            let f = blob_sum_gradient(first, p_world);
            return vec4<f32>(o.p0.w - f.x, -f.yzw);
        }
        if count == 1u || !FIELD_PROGRAMS {
            return shape_value_gradient(o, p_world);
        }
    }
    var values: array<vec4<f32>, VALUE_STACK>;
    var frames: array<vec3<f32>, FRAME_STACK>;
    var sp = 0u;
    var fp = 0u;
    var p = p_world;
    var pc = first;
    let end = first + count;
    while pc < end {
        let o = ops[pc];
        switch o.head.x {
            case OP_SHAPE: {
                values[sp] = shape_value_gradient(o, p);
                sp++;
                pc++;
            }
            case OP_BLOBBY: {
                var f = vec4<f32>(0.0);
                if PROGRAM_BLOBBY {
                    f = blob_sum_gradient(pc, p);
                }
                values[sp] = vec4<f32>(o.p0.w - f.x, -f.yzw);
                sp++;
                pc += 2u;
            }
            case OP_CSG: {
                let top = values[sp - 1u];
                let below = values[sp - 2u];
                sp--;
                if o.head.z == 1u {
                    values[sp - 1u] = csg(o, top, below);
                } else {
                    values[sp - 1u] = csg(o, below, top);
                }
                pc++;
            }
            case OP_PUSH: {
                if PROGRAM_FRAMES {
                    frames[fp] = p;
                    fp++;
                    p = rotate(conjugate(o.p1), p - o.p0.xyz) / o.p0.w;
                }
                pc++;
            }
            default: {
                if PROGRAM_FRAMES {
                    let v = values[sp - 1u];
                    values[sp - 1u] = vec4<f32>(o.p0.w * v.x, rotate(o.p1, v.yzw));
                    fp--;
                    p = frames[fp];
                }
                pc++;
            }
        }
    }
    return values[0];
}

// φ at p (the program without gradients).
fn field_value(first: u32, count: u32, p_world: vec3<f32>) -> f32 {
    if count <= 2u || !FIELD_PROGRAMS {
        let o = ops[first];
        if o.head.x == OP_BLOBBY {
            return o.p0.w - blob_sum(first, p_world);
        }
        if count == 1u || !FIELD_PROGRAMS {
            return shape_value_gradient(o, p_world).x;
        }
    }
    var values: array<f32, VALUE_STACK>;
    var frames: array<vec3<f32>, FRAME_STACK>;
    var sp = 0u;
    var fp = 0u;
    var p = p_world;
    var pc = first;
    let end = first + count;
    while pc < end {
        let o = ops[pc];
        switch o.head.x {
            case OP_SHAPE: {
                values[sp] = shape_value_gradient(o, p).x;
                sp++;
                pc++;
            }
            case OP_BLOBBY: {
                var f = 0.0;
                if PROGRAM_BLOBBY {
                    f = blob_sum(pc, p);
                }
                values[sp] = o.p0.w - f;
                sp++;
                pc += 2u;
            }
            case OP_CSG: {
                let top = values[sp - 1u];
                let below = values[sp - 2u];
                sp--;
                var a = below;
                var b = top;
                if o.head.z == 1u {
                    a = top;
                    b = below;
                }
                let k = o.p0.x;
                if o.head.y == 0u {
                    values[sp - 1u] = smooth_min(a, b, k).x;
                } else if o.head.y == 1u {
                    values[sp - 1u] = -smooth_min(-a, -b, k).x;
                } else {
                    values[sp - 1u] = -smooth_min(-a, b, k).x;
                }
                pc++;
            }
            case OP_PUSH: {
                if PROGRAM_FRAMES {
                    frames[fp] = p;
                    fp++;
                    p = rotate(conjugate(o.p1), p - o.p0.xyz) / o.p0.w;
                }
                pc++;
            }
            default: {
                if PROGRAM_FRAMES {
                    values[sp - 1u] = o.p0.w * values[sp - 1u];
                    fp--;
                    p = frames[fp];
                }
                pc++;
            }
        }
    }
    return values[0];
}

// A ray in a frame of the program: origin, unit direction, and the arc-length scale (lengths
// in the frame are world lengths over it).
struct RayFrame {
    o: vec3<f32>,
    d: vec3<f32>,
    scale: f32,
}

// The program's bound on |dφ/ds| along o + s d, s in [s0, s1]: the largest of its leaves' bounds
// (a Boolean's gradient is a convex combination of its operands'; a similarity keeps slopes).
fn field_directional_slope(first: u32, count: u32, o: vec3<f32>, d: vec3<f32>, s0: f32, s1: f32) -> f32 {
    if (count == 2u && ops[first].head.x == OP_BLOBBY) || !FIELD_PROGRAMS {
        if ops[first].head.x == OP_BLOBBY {
            return blob_directional_slope(first, o, d, s0, s1);
        }
        return 1.0;
    }
    var frames: array<RayFrame, FRAME_STACK>;
    var fp = 0u;
    var f = RayFrame(o, d, 1.0);
    var worst = 0.0;
    var pc = first;
    let end = first + count;
    while pc < end {
        let op = ops[pc];
        switch op.head.x {
            case OP_SHAPE: {
                worst = max(worst, 1.0);
                pc++;
            }
            case OP_BLOBBY: {
                if PROGRAM_BLOBBY {
                    worst = max(worst, blob_directional_slope(pc, f.o, f.d, s0 / f.scale, s1 / f.scale));
                }
                pc += 2u;
            }
            case OP_PUSH: {
                if PROGRAM_FRAMES {
                    frames[fp] = f;
                    fp++;
                    let q = conjugate(op.p1);
                    f = RayFrame(rotate(q, f.o - op.p0.xyz) / op.p0.w, rotate(q, f.d), f.scale * op.p0.w);
                }
                pc++;
            }
            case OP_POP: {
                if PROGRAM_FRAMES {
                    fp--;
                    f = frames[fp];
                }
                pc++;
            }
            default: {
                pc++;
            }
        }
    }
    return worst;
}

// The first s in [s0, s1] from which φ may vary along o + s d (BIG: constant all along): the
// least of its leaves' (a distance shape's is s0).
fn field_support_entry(first: u32, count: u32, o: vec3<f32>, d: vec3<f32>, s0: f32, s1: f32) -> f32 {
    if (count == 2u && ops[first].head.x == OP_BLOBBY) || !FIELD_PROGRAMS {
        if ops[first].head.x == OP_BLOBBY {
            return blob_support_entry(first, o, d, s0, s1);
        }
        return select(BIG, s0, s0 <= s1);
    }
    var frames: array<RayFrame, FRAME_STACK>;
    var fp = 0u;
    var f = RayFrame(o, d, 1.0);
    var best = BIG;
    var pc = first;
    let end = first + count;
    while pc < end {
        let op = ops[pc];
        switch op.head.x {
            case OP_SHAPE: {
                if s0 <= s1 {
                    best = min(best, s0);
                }
                pc++;
            }
            case OP_BLOBBY: {
                var e = BIG;
                if PROGRAM_BLOBBY {
                    e = blob_support_entry(pc, f.o, f.d, s0 / f.scale, min(s1, best) / f.scale);
                }
                if e < BIG {
                    best = min(best, clamp(e * f.scale, s0, s1));
                }
                pc += 2u;
            }
            case OP_PUSH: {
                if PROGRAM_FRAMES {
                    frames[fp] = f;
                    fp++;
                    let q = conjugate(op.p1);
                    f = RayFrame(rotate(q, f.o - op.p0.xyz) / op.p0.w, rotate(q, f.d), f.scale * op.p0.w);
                }
                pc++;
            }
            case OP_POP: {
                if PROGRAM_FRAMES {
                    fp--;
                    f = frames[fp];
                }
                pc++;
            }
            default: {
                pc++;
            }
        }
    }
    return best;
}
