// extract.h — the whole method in one call: field, seeds, particle system, triangulation,
// surface fit.
//
//     #include <vdb_particle_iso/extract.h>
//     vpi::ExtractSettings s;
//     s.targetVertices = 20000;                       // or s.particles.scale = 2.0
//     const vpi::ExtractResult r = vpi::extractIsosurface(*grid, s);   // a FloatGrid
//     // r.mesh.vertices, r.mesh.triangles, r.mesh.normals; r.particles; r.budget, r.times
//
// extractIsosurface() runs the stages of Crossno & Angel's pseudo-code on a loaded volume and
// returns the particles and the mesh with the time each stage took. The mesh's vertices are the
// particles moved along their normals by the surface fit (surface_fit.h: the triangles straddle
// the isosurface instead of cutting under it; surfaceFit.iterations = 0 keeps them on it). It throws vpi::Error:
// Kind::InvalidSetting for nonsense settings, Kind::InvalidInput when the volume has no isosurface at the
// chosen isovalue (the message gives the data's value range; ExtractSettings::allowEmpty returns an
// empty mesh instead), Kind::InvalidSetting also when the
// level of detail is so coarse that the particles make no triangle, Kind::Cancelled when the
// progress callback asks to stop.
#pragma once

#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/mesh.h"
#include "vdb_particle_iso/particle_settings.h"
#include "vdb_particle_iso/particle_system.h"
#include "vdb_particle_iso/particles.h"
#include "vdb_particle_iso/progress.h"
#include "vdb_particle_iso/surface_fit.h"
#include "vdb_particle_iso/triangulate.h"
#include "vdb_particle_iso/vertex_budget.h"
#include "vdb_particle_iso/volume.h"
#include "vdb_particle_iso/warm_start.h"

#include <openvdb/openvdb.h>
#include <openvdb/util/NullInterrupter.h>

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace vpi {

struct ExtractSettings
{
    /// The isovalue s; unset means the volume's default (Volume::defaultIsovalue(): the grid's
    /// own, else 0 for level sets and 0.5 for fog volumes and masks).
    std::optional<double> isovalue;
    /// Where the isosurface may end open (field.h, Domain); Auto: open only at the faces of a
    /// dense fog volume's block of samples.
    Boundary boundary = Boundary::Auto;
    /// The particle system's settings; particles.scale is the level of detail (paper,
    /// section 4): larger gives fewer, larger particles.
    ParticleSettings particles;
    TriangulationSettings triangulation;
    /// Moves the vertices off the particles to fit the mesh to the isosurface (least squares).
    SurfaceFitSettings surfaceFit;
    /// Vertex budget: when set, the scale is adjusted (starting from particles.scale) until the
    /// mesh has this many vertices within targetTolerance (vertex_budget.h).
    std::optional<std::size_t> targetVertices;
    double targetTolerance = 0.05;
    /// Stop after seeding (the particles are the seeds, no mesh): for inspecting the seeds.
    bool seedsOnly = false;
    /// How the grid overloads read the grid: its class and inside (volume.h). The Volume
    /// overload takes the volume as it was made.
    GridInterpretation interpretation;
    /// Memory bound in bytes (0: none). The run is refused up front, before the field and again
    /// before the seeds are made, when its estimated peak (estimatePeakBytes) exceeds it.
    std::size_t maxMemoryBytes = 0;
    /// A volume with nothing to mesh (no active voxel, no crossing of the isovalue, or every
    /// piece of the isosurface too small for any level of detail) gives a result without
    /// triangles, ExtractResult::emptyReason saying why, instead of Error (InvalidInput): a
    /// frame of a sequence where the surface is absent.
    bool allowEmpty = false;
};

struct StageTime
{
    std::string stage;
    double seconds = 0.0;
};

struct ExtractResult
{
    double isovalue = 0.0;
    std::shared_ptr<const Field> field;   ///< the field the particles live on (for reports)
    std::size_t seedCount = 0;
    Particles particles;
    /// Empty when meshing was not run. Only the particles that are vertices of some triangle:
    /// vertex k is particle particleOfVertex[k] (the triangulator may leave a few out, see
    /// TriangulationStats::unreferencedVertices); --points writes all particles. Vertex k lies on
    /// the line through that particle along its normal (at it when surfaceFit is off).
    TriangleMesh mesh;
    std::vector<std::uint32_t> particleOfVertex;
    bool meshed = false;
    ParticleStats particleStats;
    TriangulationStats triangulationStats;
    SurfaceFitStats surfaceFitStats;
    /// The rounds of the vertex budget (one round, at particles.scale, without a budget).
    BudgetStats budget;
    std::vector<StageTime> times;
    /// Why the mesh is empty when ExtractSettings::allowEmpty let it be; "" otherwise.
    std::string emptyReason;
    /// What extractFromParticles made of the previous frame's particles (zeros otherwise).
    WarmStartStats warmStart;
    /// The number of crossing-edge seeds of the field (seeding.h), warm start or not.
    std::size_t crossingSeeds = 0;
    /// The isosurface's area from those seeds (world units squared; seeding.h, seedArea).
    double crossingArea = 0.0;
    /// The particles per unit area a coherent next frame keeps (previousFrame()): the count over
    /// crossingArea, or for a warm frame whose count stayed within kDensityBand of the density
    /// it carried (warm_start.h), that density, so that a slow growth adds up until seeds make
    /// it up instead of lowering the density frame by frame.
    double particleDensity = 0.0;
};

/// @throw vpi::Error (InvalidSetting) naming the option with a nonsense value.
void validate(const ExtractSettings& settings);

/// Estimated peak bytes of a run on a field of @a fieldBytes with @a seeds seeds: the field,
/// and the particle system's state per seed (kBytesPerSeed; all seeds live at the start).
constexpr std::size_t kBytesPerSeed = 1024;
inline std::size_t estimatePeakBytes(std::size_t fieldBytes, std::size_t seeds)
{
    return fieldBytes + seeds * kBytesPerSeed;
}

/// A grid in, a mesh out. The grid is read as makeVolume() reads it (settings.interpretation)
/// and not modified; its voxels are shared with the result's field, not copied.
/// @a interrupter (optional) is polled in every stage, from the calling thread: in the seeding,
/// in every iteration of the particle system, between the steps of the triangulation and in
/// every iteration of the surface fit. When it returns true the run stops with
/// Error (Cancelled).
ExtractResult extractIsosurface(const openvdb::FloatGrid& grid, const ExtractSettings& settings = {},
                                openvdb::util::NullInterrupter* interrupter = nullptr);

/// The same on grid @a gridName (the first scalar grid when empty) of the .vdb file @a path,
/// read by loadVolume().
ExtractResult extractIsosurface(const std::string& path, const std::string& gridName,
                                const ExtractSettings& settings = {},
                                openvdb::util::NullInterrupter* interrupter = nullptr);

/// The same on a volume made by loadVolume() or makeVolume(), with a progress callback.
ExtractResult extractIsosurface(const Volume& volume, const ExtractSettings& settings,
                                const Progress& progress = {});

/// The same, starting from @a previous, another frame's particles already moved for this one
/// (warm_start.h: pulled onto this isosurface, uncovered surface seeded), instead of one seed
/// per crossing edge: a frame of a temporally coherent sequence. When the surface is where the
/// particles were and kept its area (under 1% of them dropped or added, and the count of
/// crossing-edge seeds within 2% of the previous frame's), their count is kept (no births or
/// deaths: RunLimits::fixedPopulation), so that a settled population does not churn; otherwise
/// the system relaxes as a cold run does. With a vertex budget the first round runs so at the
/// previous frame's scale (PreviousFrame::scale), and the later rounds as usual.
ExtractResult extractFromParticles(const Volume& volume, const ExtractSettings& settings,
                                   const PreviousFrame& previous, const Progress& progress = {});

/// The same on a grid, and on grid @a gridName of the .vdb file @a path, polling
/// @a interrupter as extractIsosurface does.
ExtractResult extractFromParticles(const openvdb::FloatGrid& grid, const ExtractSettings& settings,
                                   const PreviousFrame& previous,
                                   openvdb::util::NullInterrupter* interrupter = nullptr);
ExtractResult extractFromParticles(const std::string& path, const std::string& gridName,
                                   const ExtractSettings& settings, const PreviousFrame& previous,
                                   openvdb::util::NullInterrupter* interrupter = nullptr);

/// What the frame of @a result leaves for the next one (its particles, crossing-edge count and
/// scale), before any motion (advect()).
PreviousFrame previousFrame(const ExtractResult& result);

/// One level of a level-of-detail chain: its scale, or a vertex budget.
struct DetailLevel
{
    double scale = 1.0;                           ///< ParticleSettings::scale of the level
    std::optional<std::size_t> targetVertices;    ///< a vertex budget (then scale is not used)
};

/// A level-of-detail chain from one particle run (paper, section 8): level 0 as
/// extractIsosurface makes it with the level's scale or budget, each next level starting from
/// the previous level's particles (positions and radii) instead of the seeds, redistributed at
/// its scale, or, for a budget, starting at the scale the previous level's count predicts
/// (counts fall as 1 / scale^2); a lower budget after a level whose count was forced well below
/// what its scale keeps (the feature bound's floor) starts at that level's scale and count and
/// fine-tunes from there, unless that start does not meet the output contract. Each result is a
/// whole one (mesh, stats, surface fit); all
/// share one field. ExtractSettings::particles.scale and targetVertices are taken from the
/// levels. A level after an empty one (allowEmpty) is empty too. @a levelDone, when given, is
/// called with each level's index and result as soon as it is made, before the next level
/// starts (a command writes its files then); it may change the result's mesh and attributes,
/// as the next level reads only its particles, field and budget.
/// @throw vpi::Error as extractIsosurface; (InvalidSetting) for no levels.
using LevelDone = std::function<void(std::size_t level, ExtractResult& result)>;
std::vector<ExtractResult> extractLevels(const Volume& volume, const ExtractSettings& settings,
                                         const std::vector<DetailLevel>& levels,
                                         const Progress& progress = {}, const LevelDone& levelDone = {});

} // namespace vpi
