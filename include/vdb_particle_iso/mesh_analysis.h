// mesh_analysis.h — judging a triangle mesh: topology, self-intersections, triangle quality.
//
// Used by the tests (the triangulation's output contract, Crossno & Angel 1997 section 5: the
// particle triangulation must yield a closed, consistently oriented surface) and by the quality
// report, on our meshes and on any peer's (OpenVDB volumeToMesh, decimated marching cubes).
// Pure geometry: no volume needed. Works on arbitrary (bad) meshes: duplicate, degenerate and
// non-manifold triangles are counted, never fatal.
//
// Conventions
// - Vertices are identified by index only: two vertices at the same position with different
//   indices are different vertices (an unwelded seam shows up as boundary edges, and its
//   touching triangles as self-intersections).
// - A triangle is "index-degenerate" when it repeats a vertex index. Such triangles are counted
//   (triangles, degenerateTriangles, referenced vertices) but contribute no edges, belong to no
//   component and are skipped by findSelfIntersections.
// - A triangle is "zero-area" when its vertices are collinear within a relative tolerance:
//   |(b - a) x (c - a)| <= 1e-12 * (longest edge)^2, i.e. its height is below 1e-12 times its
//   longest edge (or a coordinate is not finite). Zero-area triangles keep their place in the
//   topology (edges, components), are counted in degenerateTriangles and are skipped by
//   findSelfIntersections.
// - Threads: TBB; every result is independent of the thread count and of scheduling.
//
// Throws vpi::Error (Kind::InvalidInput) when a triangle references a vertex index >= #V, or when the
// mesh has more than 2^32 / 3 triangles (indices are 32-bit).
#pragma once

#include "vdb_particle_iso/mesh.h"

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace vpi {

struct TopologyReport
{
    /// A set of triangles connected through shared edges (two triangles that only share a
    /// vertex are in different components unless connected otherwise: a bow-tie is two
    /// components meeting at a non-manifold vertex). Index-degenerate triangles are in none.
    struct Component
    {
        std::size_t vertices = 0;       ///< vertices referenced by the component's triangles
        std::size_t edges = 0;
        std::size_t triangles = 0;
        std::size_t boundaryEdges = 0;  ///< edges of the component with one triangle
        std::size_t boundaryLoops = 0;  ///< boundary curves, walked through the vertex fans
        long euler = 0;                 ///< V - E + F
        /// (2 - chi - boundaryLoops) / 2 for an orientable manifold. chi is V - E + F with each
        /// vertex counted once per fan of the component's triangles around it, so that a pinch
        /// vertex does not make the value fractional; for a manifold component chi == euler.
        /// Meaningless (but still computed, truncated toward zero) when !manifold.
        int genus = 0;
        bool closed = false;            ///< no boundary edges
        /// Taken on its own: no edge with more than two triangles, no misoriented edge, and the
        /// component's triangles around each of its vertices form one disk or half-disk.
        bool manifold = false;
        /// Sum over the triangles of det(v0, v1, v2) / 6, with coordinates as given (for an open
        /// component the value depends on the origin). > 0 when a closed component is wound
        /// outward (counter-clockwise seen from outside).
        double signedVolume = 0.0;
        std::uint32_t firstTriangle = 0; ///< smallest triangle index in the component
    };

    std::size_t vertices = 0;            ///< referenced vertices (by any triangle)
    std::size_t unreferencedVertices = 0;
    std::size_t edges = 0;               ///< unordered vertex pairs of non-index-degenerate triangles
    std::size_t triangles = 0;           ///< all triangles, degenerate ones included
    std::size_t boundaryEdges = 0;       ///< edges with one triangle
    std::size_t boundaryLoops = 0;       ///< sum over the components
    std::size_t nonManifoldEdges = 0;    ///< edges with more than two triangles
    /// Vertices whose triangles do not form one fan (fans: triangles around the vertex connected
    /// through the edges at the vertex), or whose fan is neither a closed disk nor a half-disk
    /// with exactly two boundary edges (e.g. it contains a non-manifold edge).
    std::size_t nonManifoldVertices = 0;
    std::size_t misorientedEdges = 0;    ///< interior (two-triangle) edges traversed in the same direction twice
    std::size_t duplicateTriangles = 0;  ///< same sorted index triple as an earlier triangle
    std::size_t degenerateTriangles = 0; ///< repeated vertex index or zero area (see above)
    /// Edge-connected components, largest (most triangles) first; ties broken by the smaller
    /// firstTriangle. Per-component vertex counts may add up to more than `vertices` when
    /// components meet at a vertex.
    std::vector<Component> components;

    /// A closed, consistently oriented 2-manifold without duplicates or degenerate triangles.
    bool closedManifold() const
    {
        return boundaryEdges == 0 && nonManifoldEdges == 0 && nonManifoldVertices == 0 &&
               misorientedEdges == 0 && duplicateTriangles == 0 && degenerateTriangles == 0;
    }
};

/// Topology of @a mesh, see TopologyReport. Linear time.
/// With @a componentOf, also each triangle's index into components (#F; 0xffffffff for
/// index-degenerate triangles).
TopologyReport analyzeTopology(const TriangleMesh& mesh,
                               std::vector<std::uint32_t>* componentOf = nullptr);

/// Relative tolerance of findSelfIntersections: distances are compared with
/// kIntersectionTolerance * (longest edge of the two triangles in the pair).
constexpr double kIntersectionTolerance = 1e-9;

/// Pairs (i, j), i < j, of triangles that intersect, triangles sharing a vertex or an edge
/// excluded unless they overlap beyond that shared element:
/// - no shared vertex: the closed triangles intersect or come within the tolerance of each other
///   (touching counts);
/// - one shared vertex: the intersection reaches farther than the tolerance from that vertex
///   (one triangle pierces the other, or coplanar triangles overlap);
/// - a shared edge: the triangles are coplanar within the tolerance (third vertex within the
///   tolerance of the other's plane) and overlap farther than the tolerance from the edge (a
///   fold-over). Non-coplanar triangles on a common edge meet only in that edge.
/// - all three vertices shared (duplicates, either orientation): always reported.
/// Broad phase: a uniform grid over triangle bounding boxes, each cell swept along x; narrow
/// phase: the plane-distance interval test of Möller (1997) with distances snapped to zero
/// within the tolerance, and Sutherland-Hodgman clipping in the common plane for coplanar pairs
/// and for nearly coplanar ones (normals within 1e-6 radians of parallel), whose common line
/// is ill-conditioned. (Both in src/geometry/triangle_intersection.)
/// Index-degenerate and zero-area triangles are skipped (analyzeTopology counts them).
/// Returns the first @a maxPairs pairs in lexicographic order (so the result is the same at any
/// thread count; the search holds at most a few times maxPairs pairs at once).
std::vector<std::pair<std::uint32_t, std::uint32_t>>
findSelfIntersections(const TriangleMesh& mesh, std::size_t maxPairs = SIZE_MAX);

struct TriangleQuality
{
    double minAngleDeg = 0.0;        ///< smallest angle over all triangles
    /// 5th percentile of the per-triangle smallest angle: the value at position
    /// floor(0.05 * (F - 1)) of the ascending sorted list.
    double p5MinAngleDeg = 0.0;
    double fractionUnder20 = 0.0;    ///< share of triangles whose smallest angle is < 20 degrees
    double fractionUnder30 = 0.0;    ///< share of triangles whose smallest angle is < 30 degrees
    double meanRadiusRatio = 0.0;    ///< mean of 2r/R (inradius over circumradius; 1 for equilateral)
};

/// Angle quality of all triangles. Degenerate triangles (index-degenerate or zero-area, as in
/// analyzeTopology) count with a smallest angle of 0 degrees and radius ratio 0. An empty mesh
/// gives all zeros.
TriangleQuality triangleQuality(const TriangleMesh& mesh);

} // namespace vpi
