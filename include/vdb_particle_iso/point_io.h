// point_io.h — the particles as an OpenVDB PointDataGrid (`--points FILE.vdb`).
//
// The grid (name "particles") carries, per particle:
//   P          Vec3f  world position (stored voxel-relative, full float precision)
//   N          Vec3f  outward unit normal
//   pscale     float  repulsion radius sigma, world units
//   curvature  float  c = scale * (ln(r) - 1), paper section 4
// so vdb_print, vdb_tool and Houdini read it directly.
//
// Point-grid voxel size: OpenVDB works best with a few (~8) points per voxel. Particles on a
// surface sheet sit about 1.5 sigma apart, so a voxel edge of 4 * median(sigma) holds about 8
// of them. When @a fieldTransform is linear, the point grid uses that transform pre-scaled by
// the integer factor k = max(1, round(4 * median(sigma) / fieldVoxel)) (fieldVoxel = the
// smallest voxel edge), so point voxels are blocks of k x k x k volume voxels with the volume's
// orientation; for a non-linear (frustum) transform, or when no particle has a positive finite
// radius, a uniform linear transform with edge 4 * median(sigma) (or the field's voxel size)
// is used instead.
//
// Point order: points are grouped by point-grid voxel (leaf order, then voxel order), and by
// particle id inside a voxel; it depends only on the input, not on the thread count. The
// particle id itself is not stored.
//
// Throws vpi::Error: Kind::Internal when the Particles arrays (positions, normals, radius,
// curvature) or an attribute differ in length or a position is not finite; Kind::InvalidSetting
// for an attribute name that is empty or taken; Kind::IO (naming the path) when
// the file cannot be written. Files are written atomically (atomic_file.h); an empty particle
// set gives a valid file with one empty grid.
//
// Reproducible files: the archive's UUID (which OpenVDB draws at random) is derived from the
// rest of the file's bytes (a 128-bit FNV-1a hash, formatted as a version-8 UUID), so the same
// particles give byte-identical files.
#pragma once

#include "vdb_particle_iso/mesh.h"
#include "vdb_particle_iso/particles.h"

#include <openvdb/math/Transform.h>
#include <openvdb/points/PointDataGrid.h>

#include <iosfwd>
#include <string>
#include <vector>

namespace vpi {

/// Build the PointDataGrid described above (grid name "particles"), with @a attributes (one
/// value per particle; float or Vec3f point attributes of their names) after the four above.
openvdb::points::PointDataGrid::Ptr makePointDataGrid(const Particles& particles,
    const openvdb::math::Transform& fieldTransform, const std::vector<VertexAttribute>& attributes = {});

/// The transform makePointDataGrid() uses for these particles (see the header comment).
openvdb::math::Transform::Ptr pointGridTransform(const Particles& particles,
    const openvdb::math::Transform& fieldTransform);

/// Write makePointDataGrid(particles, fieldTransform, attributes) to @a path as a .vdb file,
/// atomically.
void writePoints(const std::string& path, const Particles& particles,
    const openvdb::math::Transform& fieldTransform, const std::vector<VertexAttribute>& attributes = {});

/// The same bytes to a stream (binary mode). Does not check the stream state.
void writePoints(std::ostream& os, const Particles& particles,
    const openvdb::math::Transform& fieldTransform, const std::vector<VertexAttribute>& attributes = {});

} // namespace vpi
