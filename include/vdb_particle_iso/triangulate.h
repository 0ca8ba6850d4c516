// triangulate.h — the triangle mesh from the particles and their neighbor web (paper, section 6).
//
// Takes the particle set at equilibrium (world positions, outward unit normals, repulsion radii,
// onBoundary flags, the neighbor web; see particles.h) and returns a TriangleMesh whose vertices
// are the particle positions and whose normals are the particle normals (same order, same ids).
// Triangles are wound counter-clockwise seen from outside (right-handed about the outward
// normal).
//
// Only the web is used to find triangles: no global search, no Delaunay pass over all points,
// so the web's separation of disconnected sheets (normals under 90 degrees apart) carries over to
// the mesh, and the work scales with the particle count, not with the volume's size.
//
// Guarantees (for any input that passes validation):
//   - every triangle has three distinct vertices, no triangle is repeated, every edge has at most
//     two triangles and they traverse it in opposite directions (consistent orientation);
//   - at every vertex the triangles' angular sectors, seen in the vertex's tangent plane, do not
//     overlap (no folds at a vertex);
//   - holes are closed: a boundary edge remains only where both its particles are onBoundary
//     (the surface meets the volume's faces; such boundaries are never capped), along a stretch
//     of border between two onBoundary particles too wide to be a sliver gap (taken to be
//     border whose particles were not flagged), or where a hole could not be closed without
//     breaking the rules above (TriangulationStats::holesLeftOpen);
//   - crossing triangles found by the final check are removed and their holes re-closed;
//   - particles in no triangle are inserted where they project into the mesh, so that on a
//     reasonable packing every particle is a vertex of the mesh (unreferencedVertices), except
//     those the quality repair takes out (removedVertices, see below);
//   - triangle quality (the output contract: no smallest angle under 20 degrees, at most 2%
//     under 30):
//     edge flips raise the smallest angles where the packing allows it; where two particles are
//     too close for any triangulation keeping both, one of them is left out of the mesh and its
//     neighbourhood re-triangulated (TriangulationSettings::removeBelowDeg,
//     maxFractionUnderTarget). Each change keeps every guarantee above (it is taken back
//     otherwise), so a triangle stays under the thresholds only where no such change is
//     possible. Vertices never move: every vertex is a particle's position.
// Closed sheets therefore come out as closed, outward-wound 2-manifolds with the sheet's
// topology, as long as the web connects each sheet and separates different sheets.
// The output is identical (byte for byte) for any number of threads.
//
// Method (details in triangulate.cpp), TriangulationSettings::method: the paper's front (the
// default: an edge list advanced pivot by pivot, per VDB leaf of a point grid of the particles
// in TBB tasks, the seams stitched in a fixed order) or the paper's per-pivot ring and star
// built for every particle at once, a triangle accepted when the stars of its vertices agree;
// then, for both, a deterministic local repair closes what is left open and mends the triangle
// quality.
//
// Throws vpi::Error (InvalidInput) when the arrays of @a particles disagree in length, a normal is not
// finite or zero, or the web names a particle id out of range; vpi::Error (InvalidSetting) for a
// setting out of range.
#pragma once

#include "vdb_particle_iso/mesh.h"
#include "vdb_particle_iso/particles.h"
#include "vdb_particle_iso/progress.h"

#include <cstddef>

namespace vpi {

class Field;

/// The primary pass (before the repair steps, which are common to both).
enum class TriangulationMethod
{
    /// The paper's front: an edge list advanced pivot by pivot from a seed particle, per block
    /// of particles in TBB tasks, the seams between blocks stitched in a fixed order.
    Front,
    /// Every particle's star at once; a triangle is accepted when its vertices' stars agree.
    Consensus,
};

struct TriangulationSettings
{
    /// Which primary pass proposes the triangles (see TriangulationMethod); the paper's front
    /// by default.
    TriangulationMethod method = TriangulationMethod::Front;
    /// Front method: a block of particles that advance their fronts in one task is the set of
    /// particles in one VDB leaf (8^3 bins) of the bin lattice of vpi::Bins with bins of
    /// frontBlockSize / 8 median repulsion radii, so a block spans frontBlockSize median radii
    /// (32: bins of 4 sigma, a few hundred particles of a surface per block); the leaves are
    /// found by a sort of the particles' leaf keys, the point grid itself is not built
    /// (detail::leafBlocks). Larger blocks leave fewer triangles to the serial stitch of the
    /// seams and make fewer tasks.
    /// Must be > 0.
    double frontBlockSize = 32.0;
    /// false: the primary pass alone, without the hole and quality repairs (steps 3-4): for
    /// tests and comparisons only, the guarantees below do not hold then.
    bool repair = true;
    /// A triangle of a particle's star is kept only when its circumradius (in the particle's
    /// tangent plane) is at most this factor times the particle's repulsion radius. The web
    /// reaches 2 sigma, so below 1.0 the star's circles are guaranteed to be seen whole; the
    /// default allows some slack for irregular packings. Larger stars come from gaps (open
    /// boundaries) and are left to the hole repair. Must be > 0.
    double maxCircumradiusFactor = 1.5;
    /// Holes (boundary loops of interior edges) with more vertices than this are left open and
    /// counted (the dynamic-programming fill is cubic in the loop length). Must be >= 3.
    std::size_t maxHoleVertices = 200;
    /// Particles per TBB task in the parallel star construction. Must be >= 1.
    std::size_t grainSize = 512;
    /// Quality repair (step 4 in triangulate.cpp): triangles whose smallest angle is below this
    /// (degrees) get edge flips that raise the smaller of the two triangles' smallest angles.
    /// 0 turns the quality repair off. Must be in [0, 60).
    double qualityTargetDeg = 30.0;
    /// A triangle still under this smallest angle (degrees) after flipping has one of its
    /// vertices removed from the mesh (the particle stays in the vertex array, unreferenced)
    /// when re-triangulating that vertex's link raises the smallest angle there. 0: never.
    /// Must be in [0, qualityTargetDeg].
    double removeBelowDeg = 20.0;
    /// While more than this share of the triangles is under qualityTargetDeg after the steps
    /// above, vertices of the worst of them are removed as well (same rule), worst first, until
    /// the share is reached or nothing helps. 1 turns this off (as does removeBelowDeg = 0).
    /// Must be in [0, 1].
    double maxFractionUnderTarget = 0.018;
    /// The quality repair removes at most this share of the particles (worst triangles first):
    /// on a badly packed input it mends the worst places and keeps the rest of the detail.
    /// Must be in [0, 1].
    double maxRemovedFraction = 0.1;
};

struct TriangulationStats
{
    std::size_t particles = 0;
    TriangulationMethod method = TriangulationMethod::Front;   ///< the primary pass that ran
    std::size_t starTriangles = 0;       ///< triangles proposed by all stars (with repeats);
                                         ///< front method: by all blocks' fronts
    std::size_t frontBlocks = 0;         ///< front method: blocks (point-grid leaves, tasks)
    std::size_t frontSeeds = 0;          ///< front method: edge lists begun
    std::size_t frontTriangles = 0;      ///< front method: accepted, inside one block
    std::size_t frontSeamTriangles = 0;  ///< front method: accepted, across blocks (stitch)
    std::size_t candidates = 0;          ///< distinct oriented candidate triangles
    std::size_t unanimous = 0;           ///< accepted, in the stars of all three vertices
    std::size_t majority = 0;            ///< accepted, in the stars of two vertices
    std::size_t rejected = 0;            ///< candidates with >= 2 votes that broke a rule
    std::size_t holesFilled = 0;         ///< loops (or pockets at the boundary) closed by repair
    std::size_t holeTriangles = 0;       ///< triangles added by the repair
    std::size_t holesLeftOpen = 0;       ///< loops the repair could not close
    std::size_t domainBoundaryLoops = 0; ///< loops of onBoundary edges, and wide runs between
                                         ///< boundary particles: the border, kept open
    std::size_t intersectionsRemoved = 0;///< intersecting triangle pairs removed (and refilled)
    std::size_t flips = 0;               ///< edge flips of the quality repair
    std::size_t removedVertices = 0;     ///< particles the quality repair took out of the mesh
    std::size_t unreferencedVertices = 0;///< particles in no triangle (removedVertices included)
    std::size_t triangles = 0;
    double secondsStars = 0.0;           ///< parallel star construction (front: fronts and stitch)
    double secondsMerge = 0.0;           ///< consensus and acceptance
    double secondsRepair = 0.0;          ///< hole repair
    double secondsQuality = 0.0;         ///< quality repair (flips, vertex removal)
};

/// Triangulate the particles (see the contract above).
/// @param particles  the particle set with its neighbor web
/// @param settings   tuning; defaults are documented in TriangulationSettings
/// @param stats      optional counters and timings
/// @param progress   told between the steps ("triangulation"); false cancels (Error::Cancelled)
TriangleMesh triangulate(const Particles& particles, const TriangulationSettings& settings = {},
                         TriangulationStats* stats = nullptr, const Progress& progress = {});

/// The same, recognising the volume's boundary from the field as well: a particle counts as on
/// the boundary when it is flagged onBoundary or when the field's domain ends within half its
/// repulsion radius along a world axis (Field::Sampler::inDomain, probed every half voxel along
/// the way), so that the border of an open sheet is recognised even where the particle system
/// did not flag every particle there. Use this one in the pipeline. For a level set, and a fog
/// volume whose surface does not run into the edge of its data (Field::edgeMask() empty), the
/// domain is unbounded (no extra flags).
TriangleMesh triangulate(const Particles& particles, const Field& field,
                         const TriangulationSettings& settings = {},
                         TriangulationStats* stats = nullptr, const Progress& progress = {});

} // namespace vpi
