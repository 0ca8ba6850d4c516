// peers.h — the meshers a user would pick instead of ours, for vdb_iso_compare.
//
// Three peers, all producing a vpi::TriangleMesh in the library's conventions (mesh.h: world
// space, counter-clockwise seen from outside), so that quality_report.h judges them by the same
// code as our meshes:
//
//  1. OpenVDB's tools::volumeToMesh (dual marching cubes with adaptive cell merging) at a given
//     adaptivity, or with the adaptivity searched so the vertex count lands close to a budget.
//  2. The paper's baseline, marching cubes + decimation: volumeToMesh at adaptivity 0, then
//     quadric-error edge collapse (Garland & Heckbert 1997) with CGAL's
//     Surface_mesh_simplification down to a vertex budget.
//  3. The same baseline as VTK users build it (optional, libvtk9-dev): vtkFlyingEdges3D on the
//     grid sampled densely, vtkCleanPolyData, then vtkQuadricDecimation (Garland & Heckbert)
//     down to a vertex budget, all with VTK's defaults.
//
// Conventions of volumeToMeshTriangles():
//  - quads are split into the triangles (q0, q1, q2) and (q0, q2, q3) (as quality_report.h does
//    for its reference surface);
//  - the winding is FLIPPED: OpenVDB winds its polygons clockwise seen from the outside, for
//    level sets and for fog volumes alike (it inverts the orientation for non-level-set grids
//    itself); we reverse every triangle so the peers' meshes are "outward" like ours
//    (quality_report.h, ComponentOrientation). That is what a user comparing the meshes would do;
//  - points referenced by no polygon are dropped (indices renumbered in order of the points), so
//    the vertex count is the count of the surface's vertices; no normals are returned.
//
// Determinism: volumeToMesh's output, flying edges' output and CGAL's and VTK's sequential edge
// collapses do not depend on the thread count; the adaptivity search is a fixed bisection. Only
// the times vary.
//
// Throws vpi::Error: Kind::InvalidSetting for a zero vertex budget, an adaptivity outside [0, 1] or
// maxTries < 2; Kind::InvalidInput when the volume has no surface at the isovalue (empty mesh) or the
// mesh to decimate is not an orientable polygon mesh even after CGAL's soup orientation (and see
// flyingEdgesQuadric()).
#pragma once

#include "vdb_particle_iso/mesh.h"

#include <openvdb/openvdb.h>

#include <cstddef>
#include <vector>

namespace vpi {
namespace compare {

/// OpenVDB tools::volumeToMesh of @a grid at @a isovalue and @a adaptivity (in [0, 1]; 0 gives
/// the dense marching-cubes surface), quads split, winding flipped to outward (see above).
TriangleMesh volumeToMeshTriangles(const openvdb::FloatGrid& grid, double isovalue, double adaptivity);

struct AdaptivitySearchSettings
{
    /// Most volumeToMesh calls the search makes (the ends 0 and 1 included); at least 2.
    int maxTries = 24;
    /// Stop as soon as |vertices - target| <= relativeTolerance * target (at least 0.5, i.e.
    /// an exact hit always stops).
    double relativeTolerance = 0.005;
};

struct AdaptivityTry
{
    double adaptivity = 0.0;
    std::size_t vertices = 0;
};

struct AdaptivitySearchResult
{
    TriangleMesh mesh;            ///< the mesh whose vertex count is closest to the target
    double adaptivity = 0.0;      ///< its adaptivity
    std::vector<AdaptivityTry> tries; ///< every call, in order
    double finalSeconds = 0.0;    ///< wall time of the one call that produced @a mesh
    double totalSeconds = 0.0;    ///< wall time of the whole search
};

/// volumeToMeshTriangles() with the adaptivity chosen so the vertex count is closest to
/// @a targetVertices. Deterministic bisection: it tries adaptivity 0 (the densest mesh) and 1
/// (the sparsest); when the target lies outside [count(1), count(0)] the nearer end is the
/// answer; otherwise it bisects [0, 1], keeping the end whose count is above the target as `lo`
/// and the one below as `hi` (the count falls with the adaptivity, though not strictly, and not
/// always monotonically: the bisection then still returns the closest count it met). It stops at
/// a count within the tolerance, after settings.maxTries calls, or when the interval is below
/// 1e-7. Ties between equally close counts go to the earlier try. The closest mesh is kept as
/// it was produced (not recomputed); finalSeconds is the time of that one call.
AdaptivitySearchResult volumeToMeshAtCount(const openvdb::FloatGrid& grid, double isovalue,
                                           std::size_t targetVertices,
                                           const AdaptivitySearchSettings& settings = {});

struct DecimationResult
{
    TriangleMesh mesh;
    std::size_t collapses = 0;      ///< edge collapses made (each removes one vertex)
    std::size_t removedEdges = 0;   ///< edges removed, as CGAL's edge_collapse() counts them
    /// True when CGAL had to orient/repair the input soup (non-manifold vertices duplicated by
    /// CGAL::Polygon_mesh_processing::orient_polygon_soup), so #V of the input grew first.
    bool inputRepaired = false;
};

/// Quadric-error edge collapse (Garland & Heckbert 1997) of @a mesh with CGAL 5.5's
/// Surface_mesh_simplification::edge_collapse, GarlandHeckbert_plane_policies (classic plane
/// quadrics, optimal placement, boundary edges weighted by their perpendicular planes; the
/// placement wrapped in Bounded_normal_change_placement, which refuses collapses that would flip
/// a triangle, as CGAL's examples do), on a CGAL::Surface_mesh over
/// Exact_predicates_inexact_constructions_kernel. Needs Eigen (CGAL's GH policies use it).
/// Stops as soon as the mesh has @a targetVertices vertices: every collapse removes exactly one
/// vertex, so the result has exactly min(targetVertices, #V) vertices unless CGAL runs out of
/// collapsible edges first (link condition, topology-preserving: the collapse never changes the
/// genus, closes a boundary or merges components); then it has more, as few as CGAL could reach.
/// The output keeps the input's orientation (outward in, outward out), no normals.
/// @throw vpi::Error (InvalidSetting) for targetVertices == 0; (InvalidInput) for an empty mesh or a soup
/// CGAL cannot turn into an oriented polygon mesh.
DecimationResult decimateQuadric(const TriangleMesh& mesh, std::size_t targetVertices);

struct VtkDecimationResult
{
    TriangleMesh mesh;
    std::size_t denseVertices = 0;      ///< flying edges' surface
    std::size_t denseTriangles = 0;
    /// SetTargetReduction values used, in order (empty when no decimation was needed).
    std::vector<double> reductions;
    double samplingSeconds = 0.0;       ///< grid to vtkImageData
    double contourSeconds = 0.0;        ///< vtkFlyingEdges3D and vtkCleanPolyData
    double decimationSeconds = 0.0;     ///< every vtkQuadricDecimation call
    double conversionSeconds = 0.0;     ///< vtkPolyData to TriangleMesh
    double totalSeconds = 0.0;          ///< all of the above
};

#ifdef VPI_HAVE_VTK   // set on vpi_compare and its users when CMake finds VTK
/// Marching cubes + quadric decimation as VTK 9 users build it, every filter with its defaults:
///  1. the values of @a grid over its active voxels' bounding box grown by one voxel (inactive
///     voxels and the pad hold their OpenVDB values: the background or their tile's value) into
///     a vtkImageData in index space;
///  2. vtkFlyingEdges3D at @a isovalue (no normals, gradients or scalars);
///  3. vtkCleanPolyData: merges the coincident points flying edges makes where a sample equals
///     the isovalue (one per crossed edge around it) and drops the triangles that collapse; left
///     in, they stay through the decimation as zero-area triangles and touching pairs;
///  4. vtkQuadricDecimation (no volume preservation, no attributes) with the target reduction
///     r = 2 (V - N) / T, N = @a targetVertices, which removes V - N of the V vertices of a closed
///     surface of T triangles (each collapse removes two triangles). When the result misses N by
///     more than 2%, one more call from the same surface scales r by the ratio of the vertices
///     to remove to those removed, and the closer result is kept;
///  5. points to world space through the grid's transform, unreferenced points dropped,
///     triangles wound counter-clockwise seen from outside, where outside is above the isovalue
///     when @a insideBelow (a level set) and below it otherwise (a fog volume), mirrored
///     transforms included. No normals.
/// @throw vpi::Error (InvalidSetting) for targetVertices == 0;
/// (InvalidInput) for a grid without active voxels, a non-linear transform (a frustum), a
/// bounding box too large to sample densely (2^31 voxels or more) or no surface at the isovalue.
VtkDecimationResult flyingEdgesQuadric(const openvdb::FloatGrid& grid, double isovalue, bool insideBelow,
                                       std::size_t targetVertices);
#endif

} // namespace compare
} // namespace vpi
