// Sampling, materials and lights: crates/isotrace-render/src/{sampling,material,world}.rs in WGSL
// (the concentric disk of Shirley and Chiu 1997, Duff et al.'s 2017 basis, GGX with Heitz's 2018
// visible normals, Schlick's Fresnel, the exact dielectric Fresnel, PBRT's cone sampling of
// spheres, the power heuristic of Veach and Guibas 1995).

fn basis(n: vec3<f32>) -> mat2x3<f32> {
    let sign = select(-1.0, 1.0, n.z >= 0.0);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    return mat2x3<f32>(vec3<f32>(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
                       vec3<f32>(b, sign + n.y * n.y * a, -n.y));
}

fn sin_cos_quarter(x: f32) -> vec2<f32> {
    let x2 = x * x;
    let s = x * (1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362880.0)))));
    let c = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40320.0 + x2 * (-1.0 / 3628800.0)))));
    return vec2<f32>(s, c);
}

fn concentric_disk(u: vec2<f32>) -> vec2<f32> {
    let p = 2.0 * u - vec2<f32>(1.0);
    if p.x == 0.0 && p.y == 0.0 {
        return vec2<f32>(0.0);
    }
    if abs(p.x) > abs(p.y) {
        let sc = sin_cos_quarter(0.785398163397448 * (p.y / p.x));
        return p.x * vec2<f32>(sc.y, sc.x);
    }
    let sc = sin_cos_quarter(0.785398163397448 * (p.x / p.y));
    return p.y * vec2<f32>(sc.x, sc.y);
}

fn cosine_hemisphere(u: vec2<f32>) -> vec3<f32> {
    let d = concentric_disk(u);
    return vec3<f32>(d.x, d.y, sqrt(max(1.0 - dot(d, d), 0.0)));
}

fn uniform_sphere(u: vec2<f32>) -> vec3<f32> {
    let z = 1.0 - 2.0 * u.x;
    let r = sqrt(max(1.0 - z * z, 0.0));
    let phi = 2.0 * PI * u.y;
    return vec3<f32>(r * cos(phi), r * sin(phi), z);
}

fn power_heuristic(a: f32, b: f32) -> f32 {
    if !(a > 0.0) {
        return 0.0;
    }
    if a >= BIG {
        return 1.0;
    }
    if b >= BIG {
        return 0.0;
    }
    let r = b / a;
    return 1.0 / (1.0 + r * r);
}

// ---- materials ----

struct BsdfSample {
    wi: vec3<f32>,
    weight: vec3<f32>,
    pdf: f32,
    specular: bool,
    eta: f32,
    // false where the path ends
    valid: bool,
}

fn no_sample() -> BsdfSample {
    return BsdfSample(vec3<f32>(0.0), vec3<f32>(0.0), 0.0, false, 1.0, false);
}

fn is_specular(m: u32) -> bool {
    return (HAS_MIRROR && m == MAT_MIRROR) || (HAS_DIELECTRIC && m == MAT_DIELECTRIC);
}

fn ggx_alpha(a: f32) -> f32 {
    return max(a, 1e-3);
}

fn ggx_d(alpha: f32, cos_h: f32) -> f32 {
    if cos_h <= 0.0 {
        return 0.0;
    }
    let a2 = ggx_alpha(alpha) * ggx_alpha(alpha);
    let x = cos_h * cos_h * (a2 - 1.0) + 1.0;
    return a2 / (PI * x * x);
}

fn ggx_g1(alpha: f32, c: f32) -> f32 {
    let a2 = ggx_alpha(alpha) * ggx_alpha(alpha);
    return 2.0 * c / (c + sqrt(a2 + (1.0 - a2) * c * c));
}

fn ggx_sample_visible(alpha: f32, wo: vec3<f32>, u: vec2<f32>) -> vec3<f32> {
    let a = ggx_alpha(alpha);
    let vh = normalize(vec3<f32>(a * wo.x, a * wo.y, wo.z));
    let lensq = vh.x * vh.x + vh.y * vh.y;
    var t1 = vec3<f32>(1.0, 0.0, 0.0);
    if lensq > 0.0 {
        t1 = vec3<f32>(-vh.y, vh.x, 0.0) / sqrt(lensq);
    }
    let t2 = cross(vh, t1);
    let r = sqrt(u.x);
    let phi = 2.0 * PI * u.y;
    let p1 = r * cos(phi);
    let s = 0.5 * (1.0 + vh.z);
    let p2 = (1.0 - s) * sqrt(max(1.0 - p1 * p1, 0.0)) + s * (r * sin(phi));
    let nh = p1 * t1 + p2 * t2 + sqrt(max(1.0 - p1 * p1 - p2 * p2, 0.0)) * vh;
    return normalize(vec3<f32>(a * nh.x, a * nh.y, max(nh.z, 0.0)));
}

fn schlick(f0: vec3<f32>, cos_d: f32) -> vec3<f32> {
    let x = pow(1.0 - clamp(cos_d, 0.0, 1.0), 5.0);
    return f0 + (vec3<f32>(1.0) - f0) * x;
}

// The exact dielectric Fresnel reflectance and the refracted cosine (0: total internal reflection).
fn fresnel_dielectric(cos_i: f32, eta: f32) -> vec2<f32> {
    let sin2_t = max(1.0 - cos_i * cos_i, 0.0) / (eta * eta);
    if sin2_t >= 1.0 {
        return vec2<f32>(1.0, 0.0);
    }
    let cos_t = sqrt(1.0 - sin2_t);
    let rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    let rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    return vec2<f32>(0.5 * (rs * rs + rp * rp), cos_t);
}

// BSDF × cos θi.
fn bsdf_eval(obj: Object, wo: vec3<f32>, wi: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    let co = dot(n, wo);
    let ci = dot(n, wi);
    if HAS_DIFFUSE && obj.material == MAT_DIFFUSE {
        if co > 0.0 && ci > 0.0 {
            return obj.albedo.xyz * (INV_PI * ci);
        }
        return vec3<f32>(0.0);
    }
    if HAS_ROUGH && obj.material == MAT_ROUGH {
        if co <= 0.0 || ci <= 0.0 {
            return vec3<f32>(0.0);
        }
        let h = normalize(wo + wi);
        let alpha = obj.albedo.w;
        return schlick(obj.albedo.xyz, dot(wo, h))
            * (ggx_d(alpha, dot(n, h)) * ggx_g1(alpha, co) * ggx_g1(alpha, ci) / (4.0 * co));
    }
    return vec3<f32>(0.0);
}

fn bsdf_pdf(obj: Object, wo: vec3<f32>, wi: vec3<f32>, n: vec3<f32>) -> f32 {
    let co = dot(n, wo);
    let ci = dot(n, wi);
    if HAS_DIFFUSE && obj.material == MAT_DIFFUSE {
        if co > 0.0 && ci > 0.0 {
            return INV_PI * ci;
        }
        return 0.0;
    }
    if HAS_ROUGH && obj.material == MAT_ROUGH {
        if co <= 0.0 || ci <= 0.0 {
            return 0.0;
        }
        let h = normalize(wo + wi);
        let alpha = obj.albedo.w;
        return ggx_g1(alpha, co) * ggx_d(alpha, dot(n, h)) / (4.0 * co);
    }
    return 0.0;
}

fn bsdf_sample(obj: Object, wo: vec3<f32>, n_in: vec3<f32>, u: vec2<f32>, pick: f32) -> BsdfSample {
    let cos_o = dot(n_in, wo);
    let m = obj.material;
    if HAS_DIFFUSE && m == MAT_DIFFUSE {
        if cos_o <= 0.0 {
            return no_sample();
        }
        let local = cosine_hemisphere(u);
        let tb = basis(n_in);
        let wi = tb[0] * local.x + tb[1] * local.y + n_in * local.z;
        let pdf = INV_PI * local.z;
        if !(pdf > 0.0) {
            return no_sample();
        }
        return BsdfSample(wi, obj.albedo.xyz, pdf, false, 1.0, true);
    }
    if HAS_MIRROR && m == MAT_MIRROR {
        if cos_o <= 0.0 {
            return no_sample();
        }
        let wi = normalize(2.0 * cos_o * n_in - wo);
        return BsdfSample(wi, obj.albedo.xyz, BIG, true, 1.0, true);
    }
    if HAS_ROUGH && m == MAT_ROUGH {
        if cos_o <= 0.0 {
            return no_sample();
        }
        let tb = basis(n_in);
        let local = vec3<f32>(dot(wo, tb[0]), dot(wo, tb[1]), cos_o);
        let alpha = obj.albedo.w;
        let micro = ggx_sample_visible(alpha, local, u);
        let h = tb[0] * micro.x + tb[1] * micro.y + n_in * micro.z;
        let wi = normalize(2.0 * dot(wo, h) * h - wo);
        let ci = dot(n_in, wi);
        if ci <= 0.0 {
            return no_sample();
        }
        let pdf = bsdf_pdf(obj, wo, wi, n_in);
        if !(pdf > 0.0 && pdf < BIG) {
            return no_sample();
        }
        return BsdfSample(wi, schlick(obj.albedo.xyz, dot(wo, h)) * ggx_g1(alpha, ci), pdf, false, 1.0, true);
    }
    if HAS_DIELECTRIC && m == MAT_DIELECTRIC {
        let ior = obj.albedo.w;
        var n = n_in;
        var cos_i = cos_o;
        var eta = ior;
        if cos_o < 0.0 {
            n = -n_in;
            cos_i = -cos_o;
            eta = 1.0 / ior;
        }
        let f = fresnel_dielectric(cos_i, eta);
        if pick < f.x {
            let wi = normalize(2.0 * cos_i * n - wo);
            return BsdfSample(wi, vec3<f32>(1.0), BIG, true, 1.0, true);
        }
        let wi = normalize(-wo / eta + (cos_i / eta - f.y) * n);
        return BsdfSample(wi, vec3<f32>(1.0 / (eta * eta)), BIG, true, eta, true);
    }
    return no_sample();
}

// ---- lights ----

struct LightSample {
    point: vec3<f32>,
    normal: vec3<f32>,
    direction: vec3<f32>,
    radiance: vec3<f32>,
    pdf: f32,
    valid: bool,
}

fn no_light() -> LightSample {
    return LightSample(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0), 0.0, false);
}

// cos θmax of the cone a sphere subtends seen from `receiver`, or 1 when `receiver` is (nearly) inside it.
fn sphere_cone_cos(obj: Object, receiver: vec3<f32>) -> f32 {
    let to = obj.p[0].xyz - receiver;
    let d2 = dot(to, to);
    let r2 = obj.p[0].w * obj.p[0].w;
    if d2 <= r2 * 1.0001 {
        return 1.0;
    }
    return sqrt(max(1.0 - r2 / d2, 0.0));
}

// A point on the object's surface uniformly by area, receiver u and pick (for lights).
fn surface_sample(obj: Object, u: vec2<f32>, pick: f32) -> mat2x3<f32> {
    if EMITS_RECTANGLE && obj.kind == KIND_RECTANGLE {
        // the center and half-edges in rows 3 to 5, the unit normal in row 2
        let p = obj.p[3].xyz + (2.0 * u.x - 1.0) * obj.p[4].xyz + (2.0 * u.y - 1.0) * obj.p[5].xyz;
        return mat2x3<f32>(p, obj.p[2].xyz);
    }
    if EMITS_CUBOID && obj.kind == KIND_CUBOID {
        // the faces' areas receiver to_world's columns (rows 3..5 of p hold to_world)
        let cx = vec3<f32>(obj.p[3].x, obj.p[4].x, obj.p[5].x);
        let cy = vec3<f32>(obj.p[3].y, obj.p[4].y, obj.p[5].y);
        let cz = vec3<f32>(obj.p[3].z, obj.p[4].z, obj.p[5].z);
        let area = vec3<f32>(4.0 * length(cross(cy, cz)), 4.0 * length(cross(cz, cx)), 4.0 * length(cross(cx, cy)));
        let total = 2.0 * (area.x + area.y + area.z);
        var x = pick * total;
        var face = 5u;
        for (var k = 0u; k < 6u; k++) {
            let a = area[k / 2u];
            if x < a {
                face = k;
                break;
            }
            x -= a;
        }
        let axis = face / 2u;
        let side = select(1.0, -1.0, face % 2u == 0u);
        var p = vec3<f32>(0.0);
        p[axis] = side;
        p[(axis + 1u) % 3u] = 2.0 * u.x - 1.0;
        p[(axis + 2u) % 3u] = 2.0 * u.y - 1.0;
        var n = vec3<f32>(0.0);
        n[axis] = side;
        return mat2x3<f32>(affine_point(obj.p, 3u, p), cuboid_normal(obj, n));
    }
    if EMITS_SPHERE && obj.kind == KIND_SPHERE {
        let n = uniform_sphere(u);
        return mat2x3<f32>(obj.p[0].xyz + obj.p[0].w * n, n);
    }
    if EMITS_MESH && obj.kind == KIND_MESH {
        // a mesh: the triangle by area (binary search of the cumulative areas), then a point
        let first = obj.data2;
        let count = obj.data3;
        let goal = pick * obj.emission.w;
        var lo = 0u;
        var hi = count;
        while lo < hi {
            let mid = (lo + hi) / 2u;
            if triangles[3u * (first + mid)].w <= goal {
                lo = mid + 1u;
            } else {
                hi = mid;
            }
        }
        let tri = first + min(lo, count - 1u);
        let a = triangle_corner(tri, 0u);
        let b = triangle_corner(tri, 1u);
        let c = triangle_corner(tri, 2u);
        let s = sqrt(u.x);
        let p = (1.0 - s) * a + s * (1.0 - u.y) * b + s * u.y * c;
        return mat2x3<f32>(p, triangle_normal(tri));
    }
    return mat2x3<f32>(vec3<f32>(0.0), vec3<f32>(0.0));
}

fn sample_light(receiver: vec3<f32>, u: vec4<f32>) -> LightSample {
    let count = header.light_count;
    if count == 0u {
        return no_light();
    }
    var k = 0u;
    if count > 1u {
        k = min(u32(u.x * f32(count)), count - 1u);
    }
    let obj = objects[words[header.light_offset + k]];
    if EMITS_SPHERE && obj.kind == KIND_SPHERE {
        let cos_max = sphere_cone_cos(obj, receiver);
        if cos_max < 1.0 {
            let center = obj.p[0].xyz;
            let radius = obj.p[0].w;
            let to = center - receiver;
            let distance = length(to);
            let axis = to / distance;
            let cos_theta = 1.0 - u.y * (1.0 - cos_max);
            let sin_theta = sqrt(max(1.0 - cos_theta * cos_theta, 0.0));
            let phi = 2.0 * PI * u.z;
            let tb = basis(axis);
            let w = normalize(tb[0] * (sin_theta * cos(phi)) + tb[1] * (sin_theta * sin(phi)) + axis * cos_theta);
            let along = distance * cos_theta;
            let perp2 = max(distance * distance - along * along, 0.0);
            let half = sqrt(max(radius * radius - perp2, 0.0));
            let point = receiver + w * (along - half);
            let normal = normalize(point - center);
            let dir = normalize(point - receiver);
            let pdf = 1.0 / (2.0 * PI * (1.0 - cos_max)) / f32(count);
            return LightSample(point, normal, dir, obj.emission.xyz, pdf, true);
        }
    }
    let s = surface_sample(obj, u.yz, u.w);
    let to = s[0] - receiver;
    let distance2 = dot(to, to);
    let distance = sqrt(distance2);
    let direction = to / distance;
    let cos_light = -dot(s[1], direction);
    if !(cos_light > 0.0 && distance > 0.0) || obj.emission.w <= 0.0 {
        return no_light();
    }
    let pdf = distance2 / (cos_light * obj.emission.w * f32(count));
    return LightSample(s[0], s[1], direction, obj.emission.xyz, pdf, true);
}

// The density with which sample_light from `receiver` picks the point `point` on light `k`.
fn light_pdf(receiver: vec3<f32>, k: u32, point: vec3<f32>, normal: vec3<f32>) -> f32 {
    let obj = objects[k];
    if obj.emits == 0u || obj.emission.w <= 0.0 {
        return 0.0;
    }
    let count = f32(header.light_count);
    if EMITS_SPHERE && obj.kind == KIND_SPHERE {
        let cos_max = sphere_cone_cos(obj, receiver);
        if cos_max < 1.0 {
            return 1.0 / (2.0 * PI * (1.0 - cos_max)) / count;
        }
    }
    let to = point - receiver;
    let distance2 = dot(to, to);
    let cos_light = -dot(normal, to / sqrt(distance2));
    if cos_light <= 0.0 {
        return 0.0;
    }
    return distance2 / (cos_light * obj.emission.w * count);
}
