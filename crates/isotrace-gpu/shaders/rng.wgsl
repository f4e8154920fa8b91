// Philox4x32-10 (Salmon et al. 2011), the CPU's counter-based generator word for word: draws keyed
// by (pixel, seed) and counted by (sample, bounce, slot); and the CPU's keyed pixel strata.

const PHILOX_M0: u32 = 0xD2511F53u;
const PHILOX_M1: u32 = 0xCD9E8D57u;
const PHILOX_W0: u32 = 0x9E3779B9u;
const PHILOX_W1: u32 = 0xBB67AE85u;

// The high half of a · b (WGSL has no 64-bit integers): four 16-bit partial products.
fn mulhi(a: u32, b: u32) -> u32 {
    let a_lo = a & 0xFFFFu;
    let a_hi = a >> 16u;
    let b_lo = b & 0xFFFFu;
    let b_hi = b >> 16u;
    let lo_lo = a_lo * b_lo;
    let hi_lo = a_hi * b_lo;
    let lo_hi = a_lo * b_hi;
    let hi_hi = a_hi * b_hi;
    // (at most 2^32 - 1: no overflow)
    let cross = (lo_lo >> 16u) + (hi_lo & 0xFFFFu) + lo_hi;
    return hi_hi + (hi_lo >> 16u) + (cross >> 16u);
}

fn philox(counter: vec4<u32>, key: vec2<u32>) -> vec4<u32> {
    var c = counter;
    var k = key;
    for (var round = 0u; round < 10u; round++) {
        if round > 0u {
            k = k + vec2<u32>(PHILOX_W0, PHILOX_W1);
        }
        let hi0 = mulhi(PHILOX_M0, c.x);
        let lo0 = PHILOX_M0 * c.x;
        let hi1 = mulhi(PHILOX_M1, c.z);
        let lo1 = PHILOX_M1 * c.z;
        c = vec4<u32>(hi1 ^ c.y ^ k.x, lo1, hi0 ^ c.w ^ k.y, lo0);
    }
    return c;
}

// The top 24 bits over 2^24: exact, below 1.
fn unit_floats(bits: vec4<u32>) -> vec4<f32> {
    return vec4<f32>(bits >> vec4<u32>(8u)) * (1.0 / 16777216.0);
}

struct SampleRng {
    key: vec2<u32>,
    sample: u32,
}

fn uniform4(rng: SampleRng, bounce: u32, slot: u32) -> vec4<f32> {
    return unit_floats(philox(vec4<u32>(rng.sample, bounce, slot, 0u), rng.key));
}

// The keyed permutation of 0..n of the CPU's strata (a bijection on the next power of two,
// walked until it lands below n).
fn permute(i: u32, key: u32) -> u32 {
    let n = params.strata_cells;
    if n <= 1u {
        return 0u;
    }
    let mask = params.strata_mask;
    let half = params.strata_half;
    var x = i;
    loop {
        x ^= key & mask;
        x = (x * 0x9E3779B1u) & mask;
        x ^= x >> half;
        x = (x * ((0x85EBCA77u ^ key) | 1u)) & mask;
        x ^= x >> 1u;
        x = (x * 0xC2B2AE3Du) & mask;
        x ^= x >> half;
        if x < n {
            return x;
        }
    }
    return 0u;
}

// Where in its pixel sample `sample` looks: its stratum, jittered.
fn stratum_position(sample: u32, key: u32, jitter: vec2<f32>) -> vec2<f32> {
    let n = params.strata_cells;
    var i = sample;
    if sample >= n {
        i = sample % n;
    }
    let s = permute(i, key);
    let cols = params.strata_columns;
    let cell = vec2<f32>(f32(s % cols), f32(s / cols));
    let size = vec2<f32>(f32(cols), f32(params.strata_rows));
    return min((cell + jitter) / size, vec2<f32>(1.0 - 5.9604645e-8));
}

fn rotate_left_16(x: u32) -> u32 {
    return (x << 16u) | (x >> 16u);
}
