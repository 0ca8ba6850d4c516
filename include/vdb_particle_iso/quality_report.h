// quality_report.h — judging any triangle mesh against the volume it was extracted from.
//
// judgeMesh() measures one mesh (ours, or a peer's: OpenVDB volumeToMesh, decimated marching
// cubes, ...) by the same code, so numbers are comparable across methods:
//  - counts: vertices, triangles;
//  - triangle quality: mesh_analysis.h triangleQuality() (smallest angle min / 5th percentile,
//    share under 20 and 30 degrees, mean radius ratio 2r/R);
//  - accuracy against the volume's own isosurface: the first-order distance |F| / |grad F| with
//    the trilinear field of field.h (F = G - s, interpolated world gradient), in voxels
//    (Field::voxelLength()), at the vertices and at area-weighted sample points inside the
//    triangles (RMS, 99th percentile, maximum). Points outside the field's domain are counted
//    and left out of the statistics.
//  - coverage: the distance from a dense reference surface of the same volume (OpenVDB
//    tools::volumeToMesh at the field's isovalue, adaptivity 0, quads split in two) to the
//    judged mesh, sampled at the reference's vertices and triangle centroids, in voxels
//    (99th percentile and maximum). A hole in the judged mesh shows up as a large maximum.
//    Reference samples outside the field's domain are left out (coverage.outOfDomain): for a
//    fog volume they are volumeToMesh's caps where the active data ends, not the isosurface.
//  - topology: mesh_analysis.h analyzeTopology() and findSelfIntersections(); per component
//    its genus, closedness and orientation (see ComponentOrientation).
//
// Sample points (deterministic, independent of the thread count): triangle t of area A gets
// k*k points, k = clamp(ceil(sqrt(A * samplesPerVoxelArea / voxelLength^2)), 1, 64): the
// centroids of the k*k congruent sub-triangles of its k-fold regular subdivision, each of
// weight A / k^2. Percentiles of the interior samples are area-weighted: the smallest value
// whose cumulative weight reaches the given share of the total. Unweighted percentiles (vertices,
// coverage) take the value at position floor(p * (n - 1)) of the ascending list, like
// triangleQuality().
//
// Units: mesh positions must be world space of the volume (as the library writes them).
// Non-finite vertex positions are counted as out of domain. Threads: TBB; all results are
// independent of the thread count.
// Throws vpi::Error (Kind::InvalidInput) when a triangle references a vertex index >= #V (from
// analyzeTopology); Kind::InvalidSetting when samplesPerVoxelArea is not a positive number.
#pragma once

#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/mesh.h"
#include "vdb_particle_iso/mesh_analysis.h"

#include <cstddef>
#include <string>
#include <vector>

namespace vpi {

struct ReportSettings
{
    /// Interior accuracy samples per voxel^2 of triangle area (at least one per triangle).
    double samplesPerVoxelArea = 4.0;
    /// Compute the coverage (builds the dense reference mesh of the volume; the costliest part).
    bool coverage = true;
    /// Search for intersecting triangle pairs (findSelfIntersections).
    bool intersections = true;
    /// Stop counting intersecting pairs at this many (the count is then a lower bound).
    std::size_t maxIntersectionPairs = 1000000;
};

/// Statistics of a distance-like quantity, in voxels.
struct DistanceStats
{
    std::size_t samples = 0;     ///< points that entered the statistics
    std::size_t outOfDomain = 0; ///< points where the field could not be evaluated (excluded)
    double rms = 0.0;            ///< root mean square (area-weighted for interior samples)
    double p99 = 0.0;            ///< 99th percentile
    double max = 0.0;            ///< maximum
};

/// "outward": wound counter-clockwise seen from outside (the library's convention);
/// "inward": consistently wound the other way (e.g. raw OpenVDB volumeToMesh output);
/// "mixed": not consistently oriented (misoriented or non-manifold edges in the component).
enum class ComponentOrientation { Outward, Inward, Mixed };
const char* toString(ComponentOrientation o);

struct ComponentReport
{
    TopologyReport::Component topology; ///< as analyzeTopology() reports it
    /// Share of the component's area (triangles whose centroid is in the field's domain) whose
    /// winding normal points to the outside given by the field (n . outsideSign * grad F > 0).
    double outwardAreaFraction = 0.0;
    /// Manifold components (no misoriented edge): Outward when outwardAreaFraction >= 0.5, else
    /// Inward (the sign of signedVolume agrees with it for a closed component that bounds the
    /// inside); Mixed otherwise.
    ComponentOrientation orientation = ComponentOrientation::Mixed;
};

struct QualityReport
{
    std::size_t vertices = 0;
    std::size_t triangles = 0;
    double voxelLength = 0.0;          ///< world length of one voxel (the unit below)
    double isovalue = 0.0;

    TriangleQuality quality;

    DistanceStats vertexAccuracy;      ///< |F| / |grad F| at the referenced vertices, voxels
    DistanceStats surfaceAccuracy;     ///< same at the interior sample points, voxels

    bool coverageComputed = false;
    std::size_t referenceVertices = 0;
    std::size_t referenceTriangles = 0;
    /// Distance from the reference samples to the judged mesh, voxels (rms unused: 0).
    /// Infinite when the judged mesh has no non-degenerate triangle.
    DistanceStats coverage;

    TopologyReport topology;
    std::vector<ComponentReport> components; ///< same order as topology.components
    bool intersectionsComputed = false;
    std::size_t intersectingPairs = 0;
    bool intersectionsCapped = false;  ///< the search stopped at maxIntersectionPairs
};

/// Judge @a mesh against @a field's isosurface; see the header comment.
QualityReport judgeMesh(const TriangleMesh& mesh, const Field& field,
                        const ReportSettings& settings = {});

} // namespace vpi
