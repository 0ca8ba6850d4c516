// self_check.h — does a mesh meet the output contract of its isosurface? Cheap enough to run on
// every extraction before the mesh is written.
//
// The contract (what tools/contract_sweep/check.py judges offline from a quality report):
//  - closed: no boundary edges, except where the field's domain is open (Field::hasEdge()):
//    there a boundary edge must lie at the domain's edge (Sampler::edgeNear of its midpoint
//    within edgeRadiusVoxels plus half its length), as the hyperboloid's two sheets end;
//  - edge-manifold: no non-manifold edges or vertices, no misoriented edges, no duplicate or
//    degenerate triangles (analyzeTopology);
//  - outward: every component wound outward by the field (quality_report.h,
//    ComponentOrientation::Outward);
//  - no intersecting triangle pairs (findSelfIntersections, counted up to maxIntersectionPairs);
//  - the isosurface's components and genus. The truth is the dense reference of the quality
//    report (OpenVDB volumeToMesh at the isovalue, adaptivity 0) without its caps (triangles
//    whose centroid is out of the field's domain). Each reference component is matched to the
//    mesh component nearest the most of its vertices within the coverage limit; one matched by no
//    vertex is missing. A reference component whose bounding-box diagonal is under
//    smallComponentEdges mean edge lengths of the mesh is too small for the mesh's level of
//    detail: missing, or matched only to a mesh component a larger one already holds, it is left
//    out (reported, not a failure). Every other reference component must have its own mesh
//    component of the same genus, and every mesh component must be matched;
//  - coverage: every in-domain vertex of a reference component that is neither missing nor
//    left out lies within the coverage limit of the mesh: the larger of coverageVoxels and
//    coverageEdges mean edge lengths (long edges cut under curved and sharp parts of the surface
//    by a share of their length: half an edge at the corners of a coarse octahedron).
// Units: mesh positions in world space of the field; distances in voxels (Field::voxelLength()).
// Threads: TBB; the verdict is independent of the thread count.
// Throws vpi::Error (Kind::InvalidInput) when a triangle references a vertex index >= #V; Kind::InvalidSetting
// naming the member when a setting is out of range.
#pragma once

#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/mesh.h"
#include "vdb_particle_iso/mesh_analysis.h"

#include <cstddef>
#include <string>
#include <vector>

namespace vpi {

struct SelfCheckSettings
{
    /// Largest distance, in voxels, from a reference vertex to the mesh ...
    double coverageVoxels = 2.0;
    /// ... or, when larger, this many mean edge lengths of the mesh (>= 0; 0: voxels only).
    double coverageEdges = 0.75;
    /// Reference components under this many mean mesh edge lengths across (bounding-box
    /// diagonal) may be left out.
    double smallComponentEdges = 2.0;
    /// A boundary edge is at the domain's edge when an edge voxel lies within this many voxels
    /// (plus half the edge's length) of its midpoint.
    double edgeRadiusVoxels = 1.5;
    /// Stop counting intersecting pairs at this many (the count is then a lower bound).
    std::size_t maxIntersectionPairs = 100;
};

/// An isosurface component the mesh's level of detail is too coarse to hold.
struct LeftOutComponent
{
    openvdb::math::Vec3d center{0.0}; ///< of its bounding box, world space
    double sizeVoxels = 0.0;          ///< bounding-box diagonal, voxels
    int genus = 0;
};

struct SelfCheck
{
    bool ok = true;
    /// What failed, then what was left out, comma-separated ("2 of 6 components open, 1145
    /// boundary edges, 14365 intersecting pairs"); empty when the mesh passes with nothing left
    /// out.
    std::string summary;

    // Mesh (analyzeTopology and the orientation by the field).
    std::size_t components = 0;
    std::size_t openComponents = 0;      ///< with a boundary edge inside the domain
    std::size_t boundaryEdges = 0;       ///< inside the domain (not at its edge)
    std::size_t nonManifoldEdges = 0;
    std::size_t nonManifoldVertices = 0;
    std::size_t misorientedEdges = 0;
    std::size_t duplicateTriangles = 0;
    std::size_t degenerateTriangles = 0;
    std::size_t inwardComponents = 0;    ///< consistently wound inward (inside out)
    std::size_t unorientedComponents = 0; ///< manifold but not oriented by the field (Mixed)
    std::size_t intersectingPairs = 0;
    bool intersectionsCapped = false;    ///< the count stopped at maxIntersectionPairs

    double meanEdgeVoxels = 0.0;          ///< the mesh's level of detail, voxels

    // Against the reference surface.
    std::size_t isosurfaceComponents = 0; ///< reference components (caps removed)
    std::size_t missingComponents = 0;    ///< not in the mesh, and not small
    double largestMissingVoxels = 0.0;    ///< bounding-box diagonal of the largest missing one
    std::size_t mergedComponents = 0;     ///< sharing a mesh component with a larger one
    std::size_t unmatchedComponents = 0;  ///< mesh components no reference component matched
    std::size_t genusMismatches = 0;      ///< matched pairs of a different genus
    std::vector<int> isosurfaceGenera;    ///< of the matched reference components, ascending
    std::vector<int> meshGenera;          ///< of their mesh components, ascending
    /// Largest distance from an in-domain vertex of a matched or joined reference component to
    /// the mesh, voxels (infinite when the mesh has no usable triangle).
    double coverageVoxels = 0.0;
    double coverageLimitVoxels = 0.0;     ///< the coverage limit (see the header comment)
    std::vector<LeftOutComponent> leftOut;
};

/// The truth a mesh is judged against: the dense reference surface of one field and its
/// topology (see the header comment). Build it once to judge several meshes of the same field.
struct ContractReference
{
    TriangleMesh mesh;                          ///< volumeToMesh at the isovalue, adaptivity 0
    TopologyReport topology;
    std::vector<std::uint32_t> triangleComponent; ///< per triangle (analyzeTopology)
};

ContractReference makeContractReference(const Field& field);

/// Judge @a mesh against @a field's isosurface; see the header comment. The reference is built
/// while the mesh is analysed.
SelfCheck checkOutputContract(const TriangleMesh& mesh, const Field& field,
                              const SelfCheckSettings& settings = {});

/// The same against a reference built by makeContractReference(@a field).
SelfCheck checkOutputContract(const TriangleMesh& mesh, const Field& field,
                              const ContractReference& reference,
                              const SelfCheckSettings& settings = {});

} // namespace vpi
