// surface_fit.h — moves the mesh's vertices along their normals so that its triangles straddle
// the isosurface instead of cutting under it (a post-process after the paper's section 6).
//
// The particles sit on the isosurface, so every triangle is a chord: on a convex patch its
// interior lies inside the surface by up to the sag (about h^2 / 6R for an edge h on a radius R),
// and that chord error is all of the mesh's surface error. fitToSurface() moves each vertex i by
// t_i along its normal n_i to minimise the squared distance between the surface and the mesh,
//     E(t) = integral over the mesh of d(x)^2 dA,   d = signed distance |F| / |grad F|,
// with the offsets interpolated by the hat functions b_i (barycentric coordinates): each
// iteration is a Richardson step with the lumped mass matrix,
//     t_i <- t_i - (integral of b_i d dA) / (integral of b_i dA),
// the integrals taken with a degree-5, 7-point rule (Dunavant) per triangle. The default two
// iterations take most of the chord error away; the vertices then lie off the isosurface by a
// fraction of the local sag. Connectivity and normals are unchanged (the normals stay the
// gradient direction at the particle).
//
// Guards: a vertex moves by at most maxOffset times its shortest edge, and never out of the
// field's domain (a fog volume's faces: the move is halved until the vertex is inside, else
// dropped). The triangulation's quality is kept: after every iteration, a triangle whose smallest
// angle fell below min(its smallest angle before the fit, keepAngleDeg), or whose normal turned
// by 90 degrees or more, sends its three vertices back to their previous offsets (repeated
// until no triangle is worse; the previous offsets satisfy the rule). Vertices of no triangle
// do not move. No two triangles intersect: after the iterations, a pair that
// intersects (mesh_analysis.h findSelfIntersections) but did not at the particles sends the six
// vertices of its two triangles back to their particles, every such pair at once, and the angle
// rule is checked again around them; repeated until no new pair is left (at most 20 rounds, then
// every move is taken back). Pairs that intersected before the fit are left as they are.
//
// Deterministic: each triangle's samples are computed in parallel into their own slots and each
// vertex sums its triangles in index order, so the result is the same at any thread count.
//
// Throws vpi::Error (InvalidSetting) for a setting out of range; vpi::Error (InvalidInput) when the mesh has
// no normal per vertex.
#pragma once

#include "vdb_particle_iso/mesh.h"
#include "vdb_particle_iso/progress.h"

#include <cstddef>

namespace vpi {

class Field;

struct SurfaceFitSettings
{
    /// Richardson iterations; 0 leaves every vertex at its particle (on the isosurface).
    /// Must be in [0, 100].
    int iterations = 2;
    /// Largest move of a vertex as a fraction of its shortest edge. Must be in (0, 0.5].
    double maxOffset = 0.2;
    /// No triangle's smallest angle (degrees) falls below min(its value before the fit, this).
    /// Must be in [0, 60).
    double keepAngleDeg = 30.0;
};

struct SurfaceFitStats
{
    int iterations = 0;                ///< iterations run (0: the vertices were left alone)
    std::size_t movedVertices = 0;     ///< vertices whose final offset is not zero
    double maxOffsetVoxels = 0.0;      ///< largest |t_i|, in voxels
    double rmsOffsetVoxels = 0.0;      ///< RMS of t_i over the referenced vertices, in voxels
    std::size_t clampedMoves = 0;      ///< moves limited by maxOffset or by the domain
    std::size_t revertedMoves = 0;     ///< vertex moves taken back to keep the triangles' angles
    std::size_t crossingPairs = 0;     ///< intersecting pairs the moves made (summed over rounds)
    std::size_t crossingReverts = 0;   ///< vertex moves taken back so that no new pair intersects
};

/// @throw vpi::Error (InvalidSetting) naming the member for an out-of-range setting.
void validate(const SurfaceFitSettings& settings);

/// Fits @a mesh (vertices and normals in world space, #normals == #vertices) to @a field's
/// isosurface in place; see the header comment. @a progress is told after every iteration
/// ("surface fit"); false cancels (Error::Cancelled) and leaves the mesh partly moved.
SurfaceFitStats fitToSurface(TriangleMesh& mesh, const Field& field,
                             const SurfaceFitSettings& settings = {},
                             const Progress& progress = {});

} // namespace vpi
