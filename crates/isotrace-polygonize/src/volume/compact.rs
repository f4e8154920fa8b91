//! The volume front end's helpers around the engine: the data's range, sub-sampling by a step, and
//! the compaction that drops degenerate triangles and unused vertices.

use super::VolumeMesh;
use super::engine::INTERIOR_CODE;
use glam::Vec3;
use rayon::prelude::*;
use std::collections::HashMap;

/// The smallest and largest value of a volume, or the flat index of its first NaN.
pub(super) fn value_range(values: &[f32]) -> Result<(f32, f32), usize> {
    const CHUNK: usize = 1 << 16;
    let (lo, hi, nan) = values
        .par_chunks(CHUNK)
        .map(|s| {
            // written to vectorize: min/max ignore NaN, which is looked for separately
            let (mut lo, mut hi, mut nan) = (f32::INFINITY, f32::NEG_INFINITY, false);
            for &v in s {
                lo = lo.min(v);
                hi = hi.max(v);
                nan |= v.is_nan();
            }
            (lo, hi, nan)
        })
        .reduce(|| (f32::INFINITY, f32::NEG_INFINITY, false), |a, b| (a.0.min(b.0), a.1.max(b.1), a.2 | b.2));
    if nan {
        return Err(values.par_iter().position_first(|v| v.is_nan()).expect("a NaN was seen"));
    }
    Ok((lo, hi))
}

/// Every `step`-th sample of a C-order volume along each axis.
pub(super) fn subsample<T: Copy + Send + Sync + Default>(values: &[T], dims: [usize; 3], step: usize) -> Vec<T> {
    let sub = dims.map(|d| (d - 1) / step + 1);
    let mut out = vec![T::default(); sub.iter().product()];
    out.par_chunks_mut(sub[1] * sub[2]).enumerate().for_each(|(i, plane)| {
        for j in 0..sub[1] {
            let src = (i * step * dims[1] + j * step) * dims[2];
            for (k, v) in plane[j * sub[2]..(j + 1) * sub[2]].iter_mut().enumerate() {
                *v = values[src + k * step];
            }
        }
    });
    out
}

/// Merges the vertices that sit on one sample (their edge's end is at the level), removes the
/// triangles that repeat a vertex, then drops the vertices no triangle uses. Merged vertices keep
/// the largest value and the average normal.
pub(super) fn compact(out: &mut VolumeMesh, edges: &[u64], samples: &[f32], dims: [usize; 3], level: f64, merge: bool) {
    let n_vertices = out.mesh.positions.len();
    let mut target: Vec<u32> = (0..n_vertices as u32).collect();
    if merge {
        let strides = [1usize, dims[2], dims[1] * dims[2]]; // lattice axis → flat stride
        let mut at_sample: HashMap<usize, u32> = HashMap::new();
        for (v, &code) in edges.iter().enumerate() {
            if code & INTERIOR_CODE != 0 {
                continue;
            }
            let (a, axis) = ((code / 3) as usize, (code % 3) as usize);
            let b = a + strides[axis];
            let sample = if samples[a] as f64 == level {
                a
            } else if samples[b] as f64 == level {
                b
            } else {
                continue;
            };
            target[v] = *at_sample.entry(sample).or_insert(v as u32);
        }
    }
    let mesh = &mut out.mesh;
    mesh.triangles = mesh
        .triangles
        .iter()
        .map(|t| t.map(|v| target[v as usize]))
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect();
    // gather merged attributes on the kept vertex
    if merge {
        let has_normals = !mesh.normals.is_empty();
        let mut sums: HashMap<u32, Vec3> = HashMap::new();
        for (v, &t) in target.iter().enumerate() {
            let t = t as usize;
            if t != v {
                if !out.values.is_empty() {
                    out.values[t] = out.values[t].max(out.values[v]);
                }
                if has_normals {
                    *sums.entry(t as u32).or_insert(mesh.normals[t]) += mesh.normals[v];
                }
            }
        }
        for (t, s) in sums {
            if let Some(n) = s.try_normalize() {
                mesh.normals[t as usize] = n;
            }
        }
    }
    let mut used = vec![false; n_vertices];
    for t in &mesh.triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    let mut index = vec![u32::MAX; n_vertices];
    let mut next = 0u32;
    for v in 0..n_vertices {
        if used[v] {
            index[v] = next;
            next += 1;
        }
    }
    if next as usize == n_vertices {
        return;
    }
    let keep = |v: &usize| used[*v];
    mesh.positions = (0..n_vertices).filter(keep).map(|v| mesh.positions[v]).collect();
    if !mesh.normals.is_empty() {
        mesh.normals = (0..n_vertices).filter(keep).map(|v| mesh.normals[v]).collect();
    }
    if !out.values.is_empty() {
        out.values = (0..n_vertices).filter(keep).map(|v| out.values[v]).collect();
    }
    for t in &mut mesh.triangles {
        *t = t.map(|v| index[v as usize]);
    }
}
