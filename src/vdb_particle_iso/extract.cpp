#include "vdb_particle_iso/extract.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/seeding.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

namespace vpi {

namespace {

class StageClock
{
public:
    StageClock(std::vector<StageTime>& out, const char* name, const Progress& progress)
        : mOut(out), mName(name), mStart(std::chrono::steady_clock::now())
    {
        if (progress && !progress(name, 0.0)) throw Error(Error::Kind::Cancelled, "cancelled");
    }
    ~StageClock()
    {
        const auto end = std::chrono::steady_clock::now();
        mOut.push_back({mName, std::chrono::duration<double>(end - mStart).count()});
    }

private:
    std::vector<StageTime>& mOut;
    const char* mName;
    std::chrono::steady_clock::time_point mStart;
};

Particles particlesFromSeeds(const Seeds& seeds, double voxelLength)
{
    Particles p;
    const std::size_t n = seeds.positions.size();
    p.positions = seeds.positions;
    p.normals = seeds.normals;
    p.radius.assign(n, voxelLength);
    p.desiredRadius.assign(n, voxelLength);
    p.curvature.assign(n, 0.0);
    p.onBoundary.assign(n, 0);
    p.neighbors.assign(n, {});
    return p;
}

/// The refusal of a volume without a crossing of the isovalue, with the range of values the
/// surface could have met: the active values and, when inactive voxels are data, the background.
Error noIsosurface(const Volume& volume, const Field& field)
{
    double lo = volume.minValue, hi = volume.maxValue;
    const bool withBackground = !field.openBoundary();
    if (withBackground) {
        lo = std::min(lo, double(volume.background));
        hi = std::max(hi, double(volume.background));
    }
    const double s = field.isovalue();
    std::ostringstream os;
    os << "grid '" << volume.gridName << "'";
    if (!volume.file.empty()) os << " in '" << volume.file << "'";
    os << " has no isosurface at --iso " << s << ": its values"
       << (withBackground ? " (its inactive background included)" : "") << " range from " << lo
       << " to " << hi;
    if (s == lo || s == hi) os << ", and the isovalue must lie strictly between them";
    else if (lo < s && s < hi) os << ", but no two neighbouring samples lie on either side of it";
    return Error(Error::Kind::Input, os.str());
}

} // namespace

void validate(const ExtractSettings& s)
{
    if (s.isovalue && !std::isfinite(*s.isovalue)) {
        throw Error(Error::Kind::Settings, "--iso: must be a finite number");
    }
    s.particles.validate();
    validate(s.surfaceFit);
    if (s.targetVertices) {
        VertexBudget b;
        b.target = *s.targetVertices;
        b.tolerance = s.targetTolerance;
        validate(b);
    }
}

ExtractResult extractIsosurface(const Volume& volume, const ExtractSettings& settings,
                                const Progress& progress)
{
    validate(settings);
    ExtractResult result;
    result.isovalue = settings.isovalue.value_or(volume.defaultIsovalue());

    const auto memoryError = [&](const std::string& what, std::size_t bytes) {
        std::ostringstream os;
        os << "grid '" << volume.gridName << "'";
        if (!volume.file.empty()) os << " in '" << volume.file << "'";
        os.precision(3);
        os << " needs about " << double(bytes) / double(1u << 30) << " GiB (" << what
           << "), more than the memory bound of " << double(settings.maxMemoryBytes) / double(1u << 30)
           << " GiB (--max-memory)";
        return Error(Error::Kind::Input, os.str());
    };
    if (settings.maxMemoryBytes > 0) {
        const std::size_t bytes = std::size_t(volume.grid->memUsage()) +
                                  Field::rowBytesAtLeast(*volume.grid);
        if (bytes > settings.maxMemoryBytes) throw memoryError("its field alone", bytes);
    }
    std::shared_ptr<const Field> field;
    {
        StageClock clock(result.times, "gradients", progress);
        field = std::make_shared<const Field>(volume, result.isovalue, settings.boundary, progress);
    }
    result.field = field;
    Seeds seeds;
    {
        StageClock clock(result.times, "seeding", progress);
        if (settings.maxMemoryBytes > 0) {
            const std::size_t n = countSeeds(*field, progress);
            const std::size_t bytes = estimatePeakBytes(field->memoryBytes(), n);
            if (bytes > settings.maxMemoryBytes) {
                throw memoryError("the field and " + std::to_string(n) +
                                  " particles seeded on its crossing edges", bytes);
            }
        }
        seeds = seedParticles(*field, progress);
    }
    result.seedCount = seeds.positions.size();
    if (seeds.positions.empty()) throw noIsosurface(volume, *field);

    const openvdb::Coord dim = volume.grid->evalActiveVoxelDim();
    if (std::max({dim[0], dim[1], dim[2]}) < 3) {
        // The particles' curvature probes reach 2 voxels at least.
        std::ostringstream os;
        os << "grid '" << volume.gridName << "' is too small to mesh: its active voxels fit in "
           << dim[0] << " x " << dim[1] << " x " << dim[2]
           << " voxels (an isosurface needs 3 across)";
        throw Error(Error::Kind::Input, os.str());
    }

    if (settings.seedsOnly) {
        result.particles = particlesFromSeeds(seeds, field->voxelLength());
        return result;
    }
    settings.particles.validate(*field);
    if (settings.targetVertices) {
        // Particles and triangulation alternate round by round: one stage.
        StageClock clock(result.times, "particles+triangulation", progress);
        ParticleSystem system(*field, seeds, settings.particles);
        VertexBudget budget;
        budget.target = *settings.targetVertices;
        budget.tolerance = settings.targetTolerance;
        BudgetResult b = meshToBudget(system, seeds, settings.particles.scale, *field,
                                      settings.triangulation, budget, progress);
        result.particles = std::move(b.particles);
        result.mesh = std::move(b.mesh);
        result.particleOfVertex = std::move(b.particleOfVertex);
        result.triangulationStats = b.triangulationStats;
        result.budget = std::move(b.budget);
        result.particleStats = system.stats();
    } else {
        {
            StageClock clock(result.times, "particles", progress);
            result.particles = runParticleSystem(*field, seeds, settings.particles,
                                                 &result.particleStats, progress);
        }
        {
            StageClock clock(result.times, "triangulation", progress);
            result.mesh = triangulate(result.particles, *field, settings.triangulation,
                                      &result.triangulationStats);
            result.particleOfVertex = dropUnreferencedVertices(result.mesh);
        }
        BudgetRound round;
        round.scale = settings.particles.scale;
        round.vertices = result.mesh.vertices.size();
        round.iterations = result.particleStats.iterations;
        round.stopReason = result.particleStats.stopReason;
        result.budget.rounds.push_back(round);
    }
    if (result.mesh.triangles.empty()) {
        // Nothing to write is a failure, not a result: the level of detail asked for is coarser
        // than the surface (a few particles do not make a triangle).
        std::ostringstream os;
        if (settings.targetVertices) os << "--target-verts " << *settings.targetVertices;
        else os << "--scale " << settings.particles.scale;
        // Under four particles no closed surface is possible; from four on, the particles were
        // too far apart for every triangle the rules of triangulate.h allow.
        os << ": the particle system kept " << result.particles.size() << " particles, "
           << (result.particles.size() < 4 ? "too few to mesh" : "too sparse to make a triangle of")
           << " the isosurface of grid '" << volume.gridName
           << "'; ask for more detail (a smaller --scale or a larger --target-verts)";
        throw Error(Error::Kind::Settings, os.str());
    }
    {
        StageClock clock(result.times, "surface fit", progress);
        result.surfaceFitStats = fitToSurface(result.mesh, *field, settings.surfaceFit);
    }
    result.meshed = true;
    return result;
}

} // namespace vpi
