// triangle_intersection.h — the one triangle-triangle intersection test of the library and its
// search over a mesh: the output contract's judge (findSelfIntersections) and the
// triangulation's crossing repair both use it, so the repair removes what the judge would
// report.
#pragma once

#include "geometry/grid_key.h"

#include <openvdb/math/Vec3.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace vpi {
namespace detail {

/// Do triangles (a0, a1, a2) and (b0, b1, b2) intersect? @a ia, @a ib are their vertex indices,
/// which say which corners they share: the rules are findSelfIntersections' (mesh_analysis.h),
/// with distances compared against kIntersectionTolerance times the pair's longest edge.
/// A zero-area triangle intersects nothing.
bool trianglesIntersect(const openvdb::math::Vec3d a[3], const std::uint32_t ia[3],
                        const openvdb::math::Vec3d b[3], const std::uint32_t ib[3]);

/// The same for triangles @a a, @a b given by their indices into @a X.
bool trianglesIntersect(const std::vector<openvdb::math::Vec3d>& X,
                        const std::array<std::uint32_t, 3>& a, const std::array<std::uint32_t, 3>& b);

/// Triangles @a a and @a b have a vertex in common.
inline bool shareVertex(const std::array<std::uint32_t, 3>& a, const std::array<std::uint32_t, 3>& b)
{
    for (int i = 0; i < 3; ++i)
        if (a[i] == b[0] || a[i] == b[1] || a[i] == b[2]) return true;
    return false;
}

/// Which pairs intersectingPairs tests.
struct PairSearch
{
    /// Per triangle (or null): nonzero leaves the triangle out of the search.
    const std::vector<std::uint8_t>* skip = nullptr;
    /// Test pairs that share a vertex; when false they count as apart (the triangulation's
    /// sector rule keeps such pairs of its meshes apart).
    bool sharedVertices = true;
    /// Keep at most this many pairs, the first in lexicographic order.
    std::size_t maxPairs = SIZE_MAX;
};

/// The pairs (i, j), i < j, of @a tris (vertices in @a X) that trianglesIntersect, sorted.
/// Broad phase: a uniform grid of the triangles' boxes (padded by the tolerance), each cell's
/// boxes swept along x; a triangle whose box covers too many cells is tested against every
/// box. Every pair of overlapping boxes is tested once, so the result does not depend on the
/// grid or the thread count.
std::vector<std::pair<std::uint32_t, std::uint32_t>>
intersectingPairs(const std::vector<openvdb::math::Vec3d>& X,
                  const std::vector<std::array<std::uint32_t, 3>>& tris, const PairSearch& search = {});

} // namespace detail
} // namespace vpi
