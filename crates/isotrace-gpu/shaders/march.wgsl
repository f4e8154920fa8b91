// Ray casting of an implicit surface: the CPU's segment tracing (crates/isotrace-render/src/
// implicit.rs) step for step, in single precision: the ray clipped to the field's box and to the
// first support it meets, candidate segments with their directional slope bounds, jumps over
// stretches where the field is constant, the probe one tolerance ahead, the sign-change bracket
// refined by the Illinois method and its secant. A hit only where φ changes sign.

const MAX_MARCH_STEPS: u32 = 100000u;
const RELAXATION: f32 = 1.2;

struct March {
    t: f32,
    normal: vec3<f32>,
    evaluations: u32,
    steps: u32,
}

fn march_value(obj: Object, o: vec3<f32>, d: vec3<f32>, t: f32) -> f32 {
    return field_value(obj.data0, obj.data1, o + t * d);
}

// The crossing in [lo, hi] (values of opposite signs at the ends, or 0 at hi): Illinois while
// wider than the tolerance, then the secant's zero. Returns (root, evaluations).
fn refine(obj: Object, o: vec3<f32>, d: vec3<f32>, lo: f32, f_lo: f32, hi: f32, f_hi: f32, width: f32) -> vec2<f32> {
    var a = lo;
    var b = hi;
    var fa = f_lo;
    var fb = f_hi;
    var weight = 1.0;
    var steps = 0u;
    var last = 0;
    while abs(b - a) > width && fb != 0.0 && steps < 100u {
        var c = b - fb * (b - a) / (fb - weight * fa);
        if !(c > min(a, b) && c < max(a, b)) {
            c = 0.5 * (a + b);
        }
        let fc = march_value(obj, o, d, c);
        steps++;
        if fc == 0.0 {
            return vec2<f32>(c, f32(steps));
        }
        if (fc < 0.0) == (fb < 0.0) {
            b = c;
            fb = fc;
            if last == 1 {
                weight *= 0.5;
            }
            last = 1;
        } else {
            a = b;
            fa = fb;
            b = c;
            fb = fc;
            weight = 1.0;
            last = -1;
        }
    }
    if fb == 0.0 {
        return vec2<f32>(b, f32(steps));
    }
    let c = b - fb * (b - a) / (fb - fa);
    if c > min(a, b) && c < max(a, b) {
        return vec2<f32>(c, f32(steps));
    }
    return vec2<f32>(0.5 * (a + b), f32(steps));
}

fn march_hit(obj: Object, o: vec3<f32>, d: vec3<f32>, t: f32, evaluations: u32, steps: u32) -> March {
    let g = field_value_gradient(obj.data0, obj.data1, o + t * d).yzw;
    var n = -normalize(d);
    let l2 = dot(g, g);
    if l2 > 0.0 && l2 < BIG {
        n = g / sqrt(l2);
    }
    return March(t, n, evaluations, steps);
}

// The nearest zero crossing of φ along o + t d with t in (tmin, tmax] (t = BIG for none).
fn march(obj: Object, o: vec3<f32>, d: vec3<f32>, tmin: f32, tmax: f32) -> March {
    let lo = obj.p[0].xyz;
    let hi = obj.p[1].xyz;
    let tolerance = obj.p[0].w;
    let global_slope = obj.p[1].w;
    let distance_only = (obj.data2 & 1u) != 0u;
    let sphere = (obj.data2 & 2u) != 0u;
    var result = March(BIG, vec3<f32>(0.0), 0u, 0u);
    let span = slab(lo, hi, o, safe_inverse(d));
    let enter = span.x;
    // past tmax no hit counts: the march stops there
    let leave = min(span.y, tmax);
    if !(enter <= span.y) || leave < tmin {
        return result;
    }
    let speed = length(d);
    let unit = d / speed;
    var evals = 0u;
    var iterations = 0u;
    var t = max(enter, tmin);
    var v = 0.0;
    var have_v = false;
    if enter <= tmin {
        let v0 = march_value(obj, o, d, t);
        evals = 1u;
        iterations = 1u;
        if v0 == 0.0 && t > tmin {
            return march_hit(obj, o, d, t, evals, iterations);
        }
        v = v0;
        have_v = true;
    }
    let inside = have_v && v < 0.0;
    let local = !sphere && !distance_only;
    if local {
        let e = field_support_entry(obj.data0, obj.data1, o, unit, t * speed, leave * speed);
        if e >= BIG {
            result.evaluations = evals;
            result.steps = iterations;
            return result;
        }
        t = max(e / speed, t);
    }
    var segment = BIG;
    if local {
        segment = max((leave - t) / 8.0, tolerance / speed);
    }
    var relaxed = !sphere && distance_only;
    while t < leave && iterations < MAX_MARCH_STEPS {
        iterations++;
        let end = min(t + segment, leave);
        var slope = global_slope * speed;
        if !sphere {
            if distance_only {
                slope = speed;
            } else {
                slope = field_directional_slope(obj.data0, obj.data1, o, unit, t * speed, end * speed) * speed;
            }
        }
        if slope == 0.0 {
            let e = field_support_entry(obj.data0, obj.data1, o, unit, end * speed, leave * speed);
            if e >= BIG {
                break;
            }
            t = max(e / speed, end);
            segment = 2.0 * segment;
            continue;
        }
        var v_t = v;
        if !have_v {
            let v0 = march_value(obj, o, d, t);
            evals++;
            if v0 <= 0.0 {
                return march_hit(obj, o, d, t, evals, iterations);
            }
            v_t = v0;
        }
        let safe = abs(v_t) / slope;
        var next = end;
        var grow = true;
        if safe < end - t {
            grow = false;
            if safe * speed > tolerance {
                next = t + safe;
            } else {
                next = min(t + tolerance / speed, leave);
            }
        }
        if relaxed && !grow && safe * speed > tolerance {
            let far = t + RELAXATION * safe;
            if far < leave {
                let w = march_value(obj, o, d, far);
                evals++;
                if ((w < 0.0) == inside && w != 0.0) && (abs(v_t) + abs(w)) / slope >= far - t {
                    t = far;
                    v = w;
                    have_v = true;
                    continue;
                }
                relaxed = false;
            }
        }
        let w = march_value(obj, o, d, next);
        evals++;
        if (w < 0.0) != inside || w == 0.0 {
            let r = refine(obj, o, d, t, v_t, next, w, 1.001 * tolerance / speed);
            let refinements = u32(r.y);
            if r.x > tmin && r.x <= tmax {
                return march_hit(obj, o, d, r.x, evals + refinements, iterations + refinements);
            }
            result.evaluations = evals + refinements;
            result.steps = iterations + refinements;
            return result;
        }
        if local {
            if grow {
                segment = 2.0 * segment;
            } else {
                segment = max(2.0 * (next - t), tolerance / speed);
            }
        }
        t = next;
        v = w;
        have_v = true;
    }
    result.evaluations = evals;
    result.steps = iterations;
    return result;
}
