//! What the reusable polygonizers share: the [`Polygonizer`] trait (mesh into a kept buffer, the
//! last run's statistics, the one-shot wrappers) and the prologue every run starts with.

use crate::progress::{Progress, Reporter};
use crate::sparse::check_grid;
use crate::{GridSpec, MeshOptions, PolygonizeError};
use isotrace_field::Field;
use isotrace_mesh::Mesh;

/// A polygonizer of fields on the marching cubes lattice of a [`GridSpec`] that keeps its buffers
/// from one mesh to the next (for animation: once they have grown, a frame allocates little or
/// nothing), and says what its last run did. [`Octree`](crate::Octree) and
/// [`Continuation`](crate::Continuation) are the two; [`crate::octree()`] and
/// [`crate::continuation()`] run a fresh one once.
pub trait Polygonizer: Default {
    /// What one run did (counts of cells, samples, vertices).
    type Stats: Copy;

    /// Meshes `field` over the lattice of `grid` into `mesh` (its contents replaced, its memory
    /// reused), reporting progress, and returns what it did. Refuses an invalid grid, more than
    /// 2²⁰ − 1 cells on an axis, an invalid refinement, a field that is NaN at a sampled lattice
    /// point, and meshes whose memory would exceed `options.max_bytes`.
    fn polygonize_into(
        &mut self,
        field: &Field,
        grid: &GridSpec,
        options: &MeshOptions,
        progress: Progress<'_>,
        mesh: &mut Mesh,
    ) -> Result<Self::Stats, PolygonizeError>;

    /// What the last run did.
    fn stats(&self) -> Self::Stats;

    /// [`Polygonizer::polygonize_into`] a new mesh, without progress.
    fn polygonize(&mut self, field: &Field, grid: &GridSpec, options: &MeshOptions) -> Result<Mesh, PolygonizeError> {
        let mut mesh = Mesh::default();
        self.polygonize_into(field, grid, options, None, &mut mesh)?;
        Ok(mesh)
    }
}

/// Refuses a field that does not validate (bad leaves, or past the depth and node limits that keep
/// its evaluation's recursion and cost bounded), then prepares it (builds its blobby indices).
pub(crate) fn prepare_field(field: &Field) -> Result<(), PolygonizeError> {
    field.validate().map_err(PolygonizeError::InvalidField)?;
    field.prepare();
    Ok(())
}

/// The prologue of every run of a [`Polygonizer`]: refuses a grid the sparse methods cannot key and
/// an invalid refinement, prepares the field ([`prepare_field`]), and returns the progress counter
/// of `units` work units.
pub(crate) fn begin<'a>(
    field: &Field,
    grid: &GridSpec,
    options: &MeshOptions,
    progress: Progress<'a>,
    units: u64,
) -> Result<Reporter<'a>, PolygonizeError> {
    check_grid(grid)?;
    if let Some(r) = &options.refine {
        r.validate()?;
    }
    prepare_field(field)?;
    Ok(Reporter::new(progress, units))
}

/// One run of a fresh polygonizer of kind `P`, into a new mesh.
pub(crate) fn mesh_once<P: Polygonizer>(
    field: &Field,
    grid: &GridSpec,
    options: &MeshOptions,
    progress: Progress<'_>,
) -> Result<Mesh, PolygonizeError> {
    let mut mesh = Mesh::default();
    P::default().polygonize_into(field, grid, options, progress, &mut mesh)?;
    Ok(mesh)
}
