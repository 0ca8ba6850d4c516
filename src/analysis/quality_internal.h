// detail/quality_internal.h — what the quality report (quality_report.cpp) shares with the
// self-check (self_check.cpp): the dense reference surface, nearest-triangle queries and the
// per-component orientation. Not public API; only the library's own sources include it.
#pragma once

#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/mesh.h"
#include "vdb_particle_iso/mesh_analysis.h"
#include "vdb_particle_iso/quality_report.h"

#include <array>
#include <cstdint>
#include <vector>

namespace vpi {
namespace detail {

/// The dense reference surface of @a field's isosurface: OpenVDB tools::volumeToMesh on
/// field.grid() at field.isovalue(), adaptivity 0, quads split in two (no normals; wound as
/// volumeToMesh winds it). For a fog volume with an edge it includes the caps where the active
/// data ends; their points lie outside the field's domain.
TriangleMesh referenceSurface(const Field& field);

/// Nearest-triangle queries on a mesh: a uniform grid of cells (about the mean edge length,
/// at least @a voxelLength) holding the triangles whose bounding box overlaps them. Index-
/// degenerate, zero-area and non-finite triangles are left out. The mesh must outlive the grid.
class NearestTriangle
{
public:
    NearestTriangle(const TriangleMesh& mesh, double voxelLength);

    /// Distance from @a p to the nearest triangle (infinite when there is none); with
    /// @a triangle, that triangle's index (the smallest-index one among equally near ones
    /// in a cell's order; unchanged when there is none).
    double distance(const openvdb::Vec3d& p, std::uint32_t* triangle = nullptr) const;

private:
    std::int64_t cellOf(double x, int axis) const;
    std::int64_t clampCell(int axis, std::int64_t c) const;
    std::size_t index(std::int64_t x, std::int64_t y, std::int64_t z) const;

    const TriangleMesh& mMesh;
    std::vector<std::uint32_t> mTris;
    std::vector<openvdb::BBoxd> mBoxes; // per triangle of the mesh (those in mTris set)
    double mH = 1.0;
    openvdb::Vec3d mOrigin{0.0};
    std::array<std::int64_t, 3> mDim{{1, 1, 1}};
    std::vector<std::size_t> mStart;
    std::vector<std::uint32_t> mItems;
};

/// What analyzeTopology's componentOf holds for an index-degenerate triangle.
constexpr std::uint32_t kNoComponent = 0xffffffffu;

/// Per component of @a topo (= analyzeTopology(mesh, &comp), same order) its orientation by the
/// field (ComponentReport).
std::vector<ComponentReport> judgeComponents(const TriangleMesh& mesh, const Field& field,
                                             const TopologyReport& topo,
                                             const std::vector<std::uint32_t>& comp);

} // namespace detail
} // namespace vpi
