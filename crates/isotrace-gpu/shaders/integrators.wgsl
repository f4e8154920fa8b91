// The integrators (crates/isotrace-render/src/integrator.rs), the camera, and the entry points:
// `render` adds samples sample_start .. sample_start + sample_count of the rows of this dispatch
// to the accumulation buffer; `raycast` casts the rays of a buffer against object 0.

const RR_DEPTH: u32 = 1u;
const PREVIEW_RR_DEPTH: u32 = 64u;

// A pixel's sums of its samples' radiance, and the rays they traced (wrapping; the host adds
// each call's counts, far below 2^32 a pixel). A count a pixel, not one atomic counter: the
// lanes of a software GPU take an atomic one at a time, and cores contend for its cache line.
struct Pixel {
    sum: vec3<f32>,
    rays: u32,
}

@group(0) @binding(8) var<storage, read_write> accum: array<Pixel>;

// A ray through film position (x, y) in pixels, with its near clip as tmin (camera space looks
// along +z, +x to the image's left, as Mitsuba's).
struct CameraRay {
    o: vec3<f32>,
    d: vec3<f32>,
    tmin: f32,
}

fn camera_ray(film: vec2<f32>) -> CameraRay {
    let s = film / vec2<f32>(f32(params.width), f32(params.height));
    let local = vec3<f32>((1.0 - 2.0 * s.x) * params.tan_x, (1.0 - 2.0 * s.y) * params.tan_y, 1.0);
    let m = header.camera;
    let world = vec3<f32>(dot(m[0].xyz, local), dot(m[1].xyz, local), dot(m[2].xyz, local));
    let length_ = length(world);
    let origin = vec3<f32>(m[0].w, m[1].w, m[2].w);
    return CameraRay(origin, world / length_, header.near_clip.x * length_ / local.z);
}

fn max3(v: vec3<f32>) -> f32 {
    return max(v.x, max(v.y, v.z));
}

// (radiance, rays traced)
struct Radiance {
    l: vec3<f32>,
    rays: u32,
}

// Every integrator in one loop around one scene query, so that the (large) traversal and march
// are compiled once: each turn traces either the path's next segment or a pending shadow ray,
// whose contribution is added when it arrives unoccluded. Path (with its two single-technique
// halves), preview and normals follow the CPU's integrators draw for draw.
fn trace(o_in: vec3<f32>, d_in: vec3<f32>, tmin_in: f32, rng: SampleRng) -> Radiance {
    var integrator = INTEGRATOR;
    if INTEGRATOR == ANY_INTEGRATOR {
        integrator = params.integrator;
    }
    let preview = integrator == 3u;
    let use_light = integrator != 2u;
    let use_bsdf = integrator != 1u;
    var o = o_in;
    var d = d_in;
    var tmin = tmin_in;
    var tmax = BIG;
    var shadow = false;
    // the path's next segment, held while a shadow ray is traced
    var next_o = vec3<f32>(0.0);
    var next_d = vec3<f32>(0.0);
    var has_next = false;
    var pending = vec3<f32>(0.0);
    var rays = 0u;
    var result = vec3<f32>(0.0);
    var throughput = vec3<f32>(1.0);
    var eta = 1.0;
    var has_previous = false;
    var previous = vec3<f32>(0.0);
    var previous_pdf = 0.0;
    var depth = 1u;
    loop {
        rays++;
        let hit = scene_hit(o, d, tmin, tmax, shadow);
        if shadow {
            if hit.t >= BIG {
                result += pending;
            }
            shadow = false;
            if !has_next {
                break;
            }
            o = next_o;
            d = next_d;
            tmin = 0.0;
            tmax = BIG;
            has_next = false;
            continue;
        }
        if hit.t >= BIG {
            break;
        }
        let obj = objects[hit.object];
        let point = o + hit.t * d;
        let wo = -d;
        let front = dot(hit.normal, wo) > 0.0;
        if integrator == 4u {
            result = 0.5 + 0.5 * hit.normal;
            break;
        }
        if obj.emits != 0u && front {
            var weight = 1.0;
            if !preview && has_previous && use_light {
                if !use_bsdf {
                    weight = 0.0;
                } else {
                    weight = power_heuristic(previous_pdf, light_pdf(previous, hit.object, point, hit.normal));
                }
            }
            result += throughput * obj.emission.xyz * weight;
        }
        let specular = is_specular(obj.material);
        // the draws of this vertex: the preview's light (slot 0) or bounce (slot 1), the path's both
        var u0 = vec4<f32>(0.0);
        var u1 = vec4<f32>(0.0);
        if preview {
            if specular {
                u1 = uniform4(rng, depth, 1u);
            } else {
                u0 = uniform4(rng, depth, 0u);
            }
        } else if !(params.max_depth != 0u && depth >= params.max_depth) {
            u0 = uniform4(rng, depth, 0u);
            u1 = uniform4(rng, depth, 1u);
        }
        if !preview && params.max_depth != 0u && depth >= params.max_depth {
            break;
        }
        // next-event estimation: a shadow ray to a point on a light
        var shadow_from = vec3<f32>(0.0);
        var shadow_to = vec3<f32>(0.0);
        var shadow_ray = false;
        if use_light && !specular && front {
            let light = sample_light(point, u0);
            if light.valid {
                let f = bsdf_eval(obj, wo, light.direction, hit.normal);
                if any(f != vec3<f32>(0.0)) || preview {
                    var weight = 1.0;
                    if use_bsdf && !preview {
                        weight = power_heuristic(light.pdf, bsdf_pdf(obj, wo, light.direction, hit.normal));
                    }
                    pending = throughput * f * light.radiance * (weight / light.pdf);
                    shadow_from = offset_origin(point, hit.normal);
                    shadow_to = offset_origin(light.point, light.normal);
                    shadow_ray = true;
                }
            }
        }
        // the path's next segment (the preview's ends at its first diffuse vertex)
        var go_on = !(preview && !specular);
        if preview && specular && params.max_depth != 0u && depth >= params.max_depth {
            go_on = false;
        }
        if go_on {
            let s = bsdf_sample(obj, wo, hit.normal, u1.xy, u1.z);
            go_on = s.valid;
            if go_on {
                throughput *= s.weight;
                var side = hit.normal;
                if dot(s.wi, hit.normal) < 0.0 {
                    side = -hit.normal;
                }
                next_o = offset_origin(point, side);
                next_d = s.wi;
                if preview {
                    if depth >= PREVIEW_RR_DEPTH {
                        let q = min(max3(throughput), 0.95);
                        if !(u1.w < q) {
                            go_on = false;
                        }
                        throughput /= q;
                    }
                } else {
                    eta *= s.eta;
                    has_previous = !s.specular;
                    previous = point;
                    previous_pdf = s.pdf;
                    if depth + 1u > RR_DEPTH {
                        let q = min(max3(throughput) * eta * eta, 0.95);
                        if !(u1.w < q) {
                            go_on = false;
                        }
                        throughput /= q;
                    }
                }
                if all(throughput == vec3<f32>(0.0)) {
                    go_on = false;
                }
                depth++;
            }
        }
        has_next = go_on;
        if shadow_ray {
            shadow = true;
            o = shadow_from;
            d = shadow_to - shadow_from;
            tmin = 0.0;
            tmax = 1.0 - 1e-4;
            continue;
        }
        if !go_on {
            break;
        }
        o = next_o;
        d = next_d;
        tmin = 0.0;
        tmax = BIG;
        has_next = false;
    }
    return Radiance(result, rays);
}

@compute @workgroup_size(8, 8, 1)
fn render(@builtin(global_invocation_id) id: vec3<u32>) {
    let x = id.x;
    let y = params.row_start + id.y;
    if x >= params.width || id.y >= params.rows || y >= params.height {
        return;
    }
    let pixel = y * params.width + x;
    let before = accum[pixel];
    var sum = before.sum;
    var rays = before.rays;
    for (var k = 0u; k < params.sample_count; k++) {
        let s = params.sample_start + k;
        let rng = SampleRng(vec2<u32>(pixel, params.seed), s);
        let jitter = uniform4(rng, 0u, 0u).xy;
        let offset = stratum_position(s, pixel ^ rotate_left_16(params.seed), jitter);
        let ray = camera_ray(vec2<f32>(f32(x), f32(y)) + offset);
        let r = trace(ray.o, ray.d, ray.tmin, rng);
        rays += r.rays;
        // a NaN or infinite sample is dropped, as on the CPU
        let l = r.l;
        if all(l == l) && all(abs(l) < vec3<f32>(BIG)) {
            sum += l;
        }
    }
    accum[pixel] = Pixel(sum, rays);
}

// Rays for `raycast`: (origin, tmin) and (direction, tmax) per ray.
@group(0) @binding(10) var<storage, read> rays_in: array<vec4<f32>>;
// Hits: (t, normal) per ray (t = BIG where missed), then (evaluations, steps) as bits.
@group(0) @binding(11) var<storage, read_write> hits_out: array<vec4<f32>>;

@compute @workgroup_size(64, 1, 1)
fn raycast(@builtin(global_invocation_id) id: vec3<u32>) {
    let k = id.x;
    if k >= params.ray_count {
        return;
    }
    let a = rays_in[2u * k];
    let b = rays_in[2u * k + 1u];
    let m = march(objects[0], a.xyz, b.xyz, a.w, b.w);
    hits_out[2u * k] = vec4<f32>(m.t, m.normal);
    hits_out[2u * k + 1u] = vec4<f32>(bitcast<f32>(m.evaluations), bitcast<f32>(m.steps), 0.0, 0.0);
}
