// comparison.h — one volume, three or four meshers, one judge (vdb_iso_compare).
//
// compareAtBudget() meshes a loaded volume with
//   "ours"           vpi::extractIsosurface() with the given settings; its vertex count N (the
//                    vertices referenced by its triangles: particles left in no triangle do not
//                    count) is the budget of the two peers;
//   "volumeToMesh"   OpenVDB tools::volumeToMesh with the adaptivity searched for N vertices
//                    (peers.h, volumeToMeshAtCount; winding flipped to outward);
//   "mc+decimation"  volumeToMesh at adaptivity 0, then Garland-Heckbert edge collapse to N
//                    vertices (peers.h, decimateQuadric);
//   "vtk-fe+decimation"  when built with VTK (VPI_HAVE_VTK): vtkFlyingEdges3D, then
//                    vtkQuadricDecimation to N vertices (peers.h, flyingEdgesQuadric), outward
//                    by the field's sign (Field::outsideSign);
// and judges the meshes with the same call, vpi::judgeMesh() against our result's field
// (same grid, same isovalue), so every number in a row group is measured by the same code.
//
// Topology check (topologyMatches): the reference is the dense volumeToMesh surface (adaptivity
// 0, flipped) of the same volume and isovalue, restricted to the field's domain (field.h) and
// analysed once with analyzeTopology(). The restriction drops the triangles whose centroid lies
// outside the domain: for a fog volume whose isosurface reaches the edge of the active voxels
// (the hyperboloid of the paper's Figure 4), volumeToMesh closes the surface there with caps
// against the inactive background, where the field is not defined; the isosurface itself is open
// (two sheets), and that is the topology a mesh of it should have. For level sets the domain is
// everywhere and nothing is dropped. A mesh's topology is "correct" when
//   - it has as many edge-connected components as the reference,
//   - the sorted list of (closed, genus) per component equals the reference's (so closed
//     components keep their genus and open ones stay open, with the same genus),
//   - every component is manifold, and
//   - when the reference is a closed manifold, the mesh is one too (TopologyReport::closedManifold:
//     no boundary, non-manifold, misoriented, duplicate or degenerate element).
// Boundary loop counts are reported but not compared (an open sheet may legitimately be cut
// differently at the domain's edge).
//
// Times (wall clock, seconds, from the loaded volume): ours = the extractIsosurface() call;
// volumeToMesh = the one call that produced the chosen mesh (and, separately, the whole search);
// mc+decimation = the adaptivity-0 volumeToMesh call plus the CGAL decimation (conversion to and
// from CGAL's Surface_mesh included); vtk-fe+decimation = the whole flyingEdgesQuadric() call
// (sampling into a vtkImageData, flying edges, decimation, conversion back). Everything else in a row is deterministic: independent of
// the thread count and of the run.
//
// Throws what extractIsosurface(), judgeMesh() and the peers throw (vpi::Error).
#pragma once

#include "compare/peers.h"

#include "vdb_particle_iso/extract.h"
#include "vdb_particle_iso/mesh.h"
#include "vdb_particle_iso/mesh_analysis.h"
#include "vdb_particle_iso/quality_report.h"
#include "vdb_particle_iso/volume.h"

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace vpi {
namespace compare {

/// What sets our mesh's level of detail in one row group.
struct Budget
{
    double scale = 1.0;                        ///< ParticleSettings::scale (the start, with a target)
    std::optional<std::size_t> targetVertices; ///< ExtractSettings::targetVertices
    /// "scale 1" or "target 5000 vertices".
    std::string label() const;
};

/// @a base with the budget applied (particles.scale, targetVertices), validated.
/// @throw vpi::Error (InvalidSetting) naming the bad option (validate(ExtractSettings)).
ExtractSettings withBudget(const ExtractSettings& base, const Budget& budget);

/// The dense reference surface's topology (volumeToMesh at adaptivity 0, flipped).
struct ReferenceTopology
{
    bool computed = false;
    std::size_t vertices = 0;          ///< of the whole volumeToMesh surface
    std::size_t triangles = 0;         ///< of the whole volumeToMesh surface
    std::size_t droppedTriangles = 0;  ///< centroid outside the field's domain
    TopologyReport rawTopology;        ///< of the whole surface
    TopologyReport topology;           ///< of the part inside the field's domain: the reference
};
/// The reference of @a field's isosurface (grid and isovalue from the field); see the header comment.
ReferenceTopology referenceTopology(const Field& field);

/// See the header comment. @a why (when not null) receives "" on a match, else a short reason
/// that starts with the mesh's topologySummary().
bool topologyMatches(const TopologyReport& reference, const TopologyReport& mesh, std::string* why = nullptr);

/// "1 closed genus 0", "2 open genus 0", "3 closed genus 0,0,1" (components sorted by
/// (closed, genus)).
std::string topologySummary(const TopologyReport& topology);

struct MethodRow
{
    std::string method;          ///< "ours", "volumeToMesh", "mc+decimation", "vtk-fe+decimation"
    TriangleMesh mesh;
    QualityReport report;
    bool topologyCorrect = false;
    std::string topologyWhy;     ///< "" when correct
    double seconds = 0.0;        ///< see the header comment

    // ours
    std::size_t particles = 0;
    int iterations = 0;          ///< of the last particle run
    std::string stopReason;
    struct ScaleRound { double scale; std::size_t vertices; };
    /// The vertex budget's rounds (scale tried, vertices got): ExtractResult::budget.rounds.
    std::vector<ScaleRound> scaleRounds;
    // volumeToMesh
    double adaptivity = 0.0;
    std::vector<AdaptivityTry> tries;
    double searchSeconds = 0.0;
    // mc+decimation and vtk-fe+decimation
    std::size_t denseVertices = 0;
    double denseSeconds = 0.0;       ///< mc+decimation: volumeToMesh; vtk: sampling + flying edges
    double decimationSeconds = 0.0;
    std::size_t collapses = 0;      ///< edge collapses (vertices removed)
    std::size_t removedEdges = 0;   ///< edges removed (3 per collapse inside the surface)
    bool inputRepaired = false;
    // vtk-fe+decimation
    std::size_t denseTriangles = 0;
    std::vector<double> reductions;  ///< VtkDecimationResult::reductions
    double conversionSeconds = 0.0;  ///< vtkPolyData to TriangleMesh
};

struct ComparisonGroup
{
    Budget budget;
    std::size_t vertexBudget = 0;   ///< N: our mesh's referenced vertices, the peers' target
    std::vector<MethodRow> rows;    ///< ours, volumeToMesh, mc+decimation[, vtk-fe+decimation]
};

struct CompareSettings
{
    ExtractSettings ours;                 ///< isovalue and particle settings (budget applied per group)
    AdaptivitySearchSettings search;
    ReportSettings report;
};

/// Called before each method runs with its name ("ours", ...): for progress messages.
using MethodCallback = std::function<void(const std::string& method)>;

/// The methods at one budget, judged; see the header comment. @a reference is computed
/// from our result's field on the first call (when !reference.computed) and reused after.
ComparisonGroup compareAtBudget(const Volume& volume, const Budget& budget,
                                const CompareSettings& settings, ReferenceTopology& reference,
                                const Progress& progress = {}, const MethodCallback& onMethod = {});

} // namespace compare
} // namespace vpi
