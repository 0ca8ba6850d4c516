#include "vdb_particle_iso/extract.h"
#include "vdb_particle_iso/warm_start.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/seeding.h"
#include "vdb_particle_iso/self_check.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>
#include <sstream>

namespace vpi {

namespace {

class StageClock
{
public:
    StageClock(std::vector<StageTime>& out, const char* name, const Progress& progress)
        : mOut(out), mName(name), mStart(std::chrono::steady_clock::now())
    {
        poll(progress, name, 0.0);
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

/// A level-of-detail chain's level whose fine-tuning cut more than this share of the particles
/// was at the count's floor (extractLevels).
constexpr double kForcedCut = 1.0 / 3.0;
/// A warm start that changed fewer than this share of its particles (dropped, or seeds added)
/// keeps their count.
constexpr double kSettledShare = 0.01;
/// ... and whose crossing-edge count (its area) changed by at most this share.
constexpr double kSameArea = 0.02;
/// A warm start whose count is free settles its population after this many calm iterations
/// (ParticleSettings::populationSettle, 50 for a cold start): the particles were settled on
/// the previous frame, the births and deaths where the surface changed come in the first
/// iterations, and the churn after them only makes the vertices swim.
constexpr int kWarmPopulationSettle = 10;

/// Under this width, in voxels, a piece of isosurface is smaller than the particles can mesh
/// at any level of detail (a blob 2.5 voxels across is meshed; one voxel of a level set gives a
/// surface 0.5 across).
constexpr double kMinVoxelsAcross = 2.0;

/// The largest width of the clusters of @a seeds, in voxels: the middle side of a cluster's
/// bounding box (a rod of voxels is as thin as one voxel), two seeds being in one cluster when a
/// chain of seeds under 1.5 voxels apart joins them.
double widestSeedCluster(const Seeds& seeds, double voxel)
{
    const std::size_t n = seeds.positions.size();
    const double cell = 1.5 * voxel;
    std::vector<std::uint32_t> parent(n);
    std::iota(parent.begin(), parent.end(), 0u);
    const auto root = [&](std::uint32_t i) {
        while (parent[i] != i) i = parent[i] = parent[parent[i]];
        return i;
    };
    std::map<std::array<std::int64_t, 3>, std::vector<std::uint32_t>> cells;
    const auto key = [&](const openvdb::Vec3d& x) {
        return std::array<std::int64_t, 3>{std::int64_t(std::floor(x[0] / cell)),
                                           std::int64_t(std::floor(x[1] / cell)),
                                           std::int64_t(std::floor(x[2] / cell))};
    };
    for (std::uint32_t i = 0; i < n; ++i) cells[key(seeds.positions[i])].push_back(i);
    for (const auto& [k, members] : cells)
        for (int dx = -1; dx <= 1; ++dx)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dz = -1; dz <= 1; ++dz) {
                    const auto it = cells.find({k[0] + dx, k[1] + dy, k[2] + dz});
                    if (it == cells.end()) continue;
                    for (std::uint32_t i : members)
                        for (std::uint32_t j : it->second)
                            if ((seeds.positions[i] - seeds.positions[j]).lengthSqr() < cell * cell)
                                parent[root(i)] = root(j);
                }
    std::map<std::uint32_t, openvdb::BBoxd> boxes;
    for (std::uint32_t i = 0; i < n; ++i) {
        auto [it, fresh] = boxes.try_emplace(root(i), seeds.positions[i], seeds.positions[i]);
        if (!fresh) it->second.expand(seeds.positions[i]);
    }
    double widest = 0.0;
    for (const auto& [r, box] : boxes) {
        openvdb::Vec3d e = box.extents();
        std::sort(e.asPointer(), e.asPointer() + 3);
        widest = std::max(widest, e[1] / voxel);
    }
    return widest;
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
    os << " has no isosurface at ExtractSettings::isovalue " << s << ": its values"
       << (withBackground ? " (its inactive background included)" : "") << " range from " << lo
       << " to " << hi;
    if (s == lo || s == hi) os << ", and the isovalue must lie strictly between them";
    else if (lo < s && s < hi) os << ", but no two neighbouring samples lie on either side of it";
    return Error(Error::Kind::InvalidInput, os.str());
}

} // namespace

void validate(const ExtractSettings& s)
{
    if (s.isovalue && !std::isfinite(*s.isovalue)) {
        throw Error(Error::Kind::InvalidSetting, "ExtractSettings::isovalue must be a finite number");
    }
    s.particles.validate();
    validate(s.surfaceFit);
    if (s.targetVertices) {
        VertexBudget b;
        b.target = *s.targetVertices;
        b.tolerance = s.targetTolerance;
        validate(b);
        if (s.particles.maxError > 0.0)
            throw Error(Error::Kind::InvalidSetting,
                        "ExtractSettings::targetVertices and ParticleSettings::maxError exclude each "
                        "other: the budget adjusts the scale, which only caps maxError's sizing");
    }
}

namespace {

/// ExtractResult::crossingArea of the crossing-edge @a seeds on voxels of side @a voxel.
double crossingArea(const Seeds& seeds, double voxel)
{
    double area = 0.0;
    for (const openvdb::Vec3d& n : seeds.normals) area += seedArea(n);
    return area * voxel * voxel;
}

/// extractIsosurface, on @a sharedField when given (else the field is made) and from @a warm
/// seeds when given (else one seed per crossing edge); with @a keepCount, a vertex budget's
/// first round keeps the seeds' count (RunLimits::fixedPopulation) and fine-tunes from it.
ExtractResult extractFrom(const Volume& volume, const ExtractSettings& settings, const Progress& progress,
                          std::shared_ptr<const Field> sharedField, const Seeds* warm,
                          const PreviousFrame* previous = nullptr, bool keepCount = false)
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
           << " GiB (ExtractSettings::maxMemoryBytes)";
        return Error(Error::Kind::InvalidInput, os.str());
    };
    if (settings.maxMemoryBytes > 0) {
        const std::size_t bytes = std::size_t(volume.grid->memUsage()) +
                                  Field::rowBytesAtLeast(*volume.grid);
        if (bytes > settings.maxMemoryBytes) throw memoryError("its field alone", bytes);
    }
    // allowEmpty: a volume with nothing to mesh gives an empty mesh, the refusal its reason.
    const auto nothingToMesh = [&](const Error& refusal) {
        if (!settings.allowEmpty) throw refusal;
        result.mesh = TriangleMesh();
        result.particleOfVertex.clear();
        result.emptyReason = refusal.what();
        result.meshed = true;
        return std::move(result);
    };
    if (volume.grid->tree().activeVoxelCount() == 0) {
        return nothingToMesh(Error(Error::Kind::InvalidInput,
                                   "grid '" + volume.gridName + "' is empty (no active voxels)"));
    }
    std::shared_ptr<const Field> field = sharedField;
    if (!field) {
        StageClock clock(result.times, "gradients", progress);
        field = std::make_shared<const Field>(volume, result.isovalue, settings.boundary, progress);
    }
    result.field = field;
    Seeds seeds;
    if (warm) {
        seeds = *warm;
    } else {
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
    if (seeds.positions.empty()) return nothingToMesh(noIsosurface(volume, *field));
    result.crossingSeeds = seeds.positions.size();
    result.crossingArea = crossingArea(seeds, field->voxelLength());
    double expected = 0.0;   // the count of the density the previous frame carries
    if (previous) {
        StageClock clock(result.times, "warm start", progress);
        // The carried density on this frame's area; a budget sets its own count.
        if (!settings.targetVertices) expected = previous->density * result.crossingArea;
        seeds = warmStartSeeds(*field, previous->particles, seeds, &result.warmStart, expected);
    }
    result.seedCount = seeds.positions.size();

    // The volume's fault, not the settings': no level of detail meshes it.
    const auto tooSmall = [&](const std::string& why) {
        return Error(Error::Kind::InvalidInput, "grid '" + volume.gridName + "' is too small to mesh: " + why);
    };
    const openvdb::Coord dim = volume.grid->evalActiveVoxelDim();
    if (std::max({dim[0], dim[1], dim[2]}) < 3) {
        // The particles' curvature probes reach 2 voxels at least.
        std::ostringstream os;
        os << "its active voxels fit in " << dim[0] << " x " << dim[1] << " x " << dim[2]
           << " voxels (an isosurface needs 3 across)";
        return nothingToMesh(tooSmall(os.str()));
    }

    if (settings.seedsOnly) {
        result.particles = particlesFromSeeds(seeds, field->voxelLength());
        return result;
    }
    settings.particles.validate(*field);
    // A warm start that found the surface where the particles were (under 1% of them dropped,
    // or seeds added) and of the same area (its crossing edges within 2%) keeps their count:
    // births and deaths would only churn a settled population and make the vertices swim.
    WarmStartStats& w = result.warmStart;
    const bool settled = previous &&
                         double(w.added + w.filled + w.dropped) < kSettledShare * double(w.kept) &&
                         std::abs(double(result.crossingSeeds) - double(previous->crossingSeeds)) <=
                             kSameArea * double(previous->crossingSeeds);
    RunLimits limits;
    limits.fixedPopulation = w.countKept = settled;
    if (previous) limits.populationSettle = kWarmPopulationSettle;
    if (keepCount && settings.targetVertices) limits.fixedPopulation = true;
    if (settings.targetVertices) {
        // Particles and triangulation alternate round by round: one stage.
        StageClock clock(result.times, "particles+triangulation", progress);
        VertexBudget budget;
        budget.target = *settings.targetVertices;
        budget.tolerance = settings.targetTolerance;
        // A warm start's first round at the scale the previous frame's particles settled at.
        ParticleSettings particles = settings.particles;
        if (previous && previous->scale > 0.0) particles.scale = previous->scale;
        BudgetResult b = meshToBudget(*field, seeds, particles, settings.triangulation, budget,
                                      progress, limits);
        result.particles = std::move(b.particles);
        result.mesh = std::move(b.mesh);
        result.particleOfVertex = std::move(b.particleOfVertex);
        result.triangulationStats = b.triangulationStats;
        result.budget = std::move(b.budget);
        result.particleStats = b.particleStats;
    } else {
        {
            StageClock clock(result.times, "particles", progress);
            ParticleSystem system(*field, seeds, settings.particles, progress);
            system.run(progress, limits);
            result.particles = system.particles();
            result.particleStats = system.stats();
        }
        {
            StageClock clock(result.times, "triangulation", progress);
            result.mesh = triangulate(result.particles, *field, settings.triangulation,
                                      &result.triangulationStats, progress);
            result.particleOfVertex = dropUnreferencedVertices(result.mesh);
        }
        BudgetRound round;
        round.scale = settings.particles.scale;
        round.vertices = result.mesh.vertices.size();
        round.iterations = result.particleStats.iterations;
        round.stopReason = result.particleStats.stopReason;
        result.budget.rounds.push_back(round);
    }
    // The density the next frame keeps: this frame's own, or the carried one while the count
    // stays near it without seeds to fill (a slow growth then adds up to a fill).
    const double count = double(result.particles.size());
    const bool carried = expected > 0.0 && result.warmStart.filled == 0 &&
                         std::abs(count - expected) <= kDensityBand * expected;
    result.particleDensity = carried                   ? previous->density
                             : result.crossingArea > 0.0 ? count / result.crossingArea
                                                         : 0.0;
    if (result.mesh.triangles.empty()) {
        // Nothing to write is a failure, not a result. When every piece of the isosurface is
        // smaller than the particles can mesh at any level of detail, the volume is to blame;
        // otherwise the level of detail asked for is coarser than the surface (a few particles
        // do not make a triangle).
        const double widest = widestSeedCluster(seeds, field->voxelLength());
        if (widest < kMinVoxelsAcross) {
            std::ostringstream os;
            os.precision(3);
            os << "every piece of its isosurface is at most " << widest
               << " voxels wide (an isosurface needs " << kMinVoxelsAcross
               << " across in two directions)";
            return nothingToMesh(tooSmall(os.str()));
        }
        std::ostringstream os;
        if (settings.targetVertices) os << "ExtractSettings::targetVertices " << *settings.targetVertices;
        else os << "ParticleSettings::scale " << settings.particles.scale;
        // Under four particles no closed surface is possible; from four on, the particles were
        // too far apart for every triangle the rules of triangulate.h allow.
        os << ": the particle system kept " << result.particles.size() << " particles, "
           << (result.particles.size() < 4 ? "too few to mesh" : "too sparse to make a triangle of")
           << " the isosurface of grid '" << volume.gridName
           << "'; ask for more detail (a smaller ParticleSettings::scale or a larger "
              "ExtractSettings::targetVertices)";
        throw Error(Error::Kind::InvalidSetting, os.str());
    }
    {
        StageClock clock(result.times, "surface fit", progress);
        result.surfaceFitStats = fitToSurface(result.mesh, *field, settings.surfaceFit, progress);
    }
    result.meshed = true;
    return result;
}

} // namespace

ExtractResult extractIsosurface(const Volume& volume, const ExtractSettings& settings,
                                const Progress& progress)
{
    return extractFrom(volume, settings, progress, nullptr, nullptr);
}

ExtractResult extractFromParticles(const Volume& volume, const ExtractSettings& settings,
                                   const PreviousFrame& previous, const Progress& progress)
{
    return extractFrom(volume, settings, progress, nullptr, nullptr, &previous);
}

std::vector<ExtractResult> extractLevels(const Volume& volume, const ExtractSettings& settings,
                                         const std::vector<DetailLevel>& levels, const Progress& progress,
                                         const LevelDone& levelDone)
{
    if (levels.empty()) throw Error(Error::Kind::InvalidSetting, "extractLevels: no DetailLevel given");
    std::vector<ExtractResult> out;
    // Level k from the previous level's particles (level 0 from the seeds).
    const auto make = [&](std::size_t k) -> ExtractResult {
        ExtractSettings s = settings;
        s.particles.scale = levels[k].scale;
        s.targetVertices = levels[k].targetVertices;
        if (k == 0) return extractFrom(volume, s, progress, nullptr, nullptr);
        const ExtractResult& prev = out.back();
        if (!prev.emptyReason.empty()) return prev;   // nothing to mesh at level 0: nothing at any level
        // A budget starts at the scale the previous count predicts (count ~ 1 / scale^2).
        // Unless the previous level's count was forced well below what births and deaths
        // keep at its scale (its fine-tuning cut more than kForcedCut of the particles: the
        // feature bound's floor, ParticleSettings::featureCap): a coarser scale would only
        // regrow that floor. A lower budget then starts from the previous level's particles
        // at its scale and count, and fine-tunes from there.
        // When that start cannot keep the isosurface (its particles, relaxed at their count,
        // closed a hole the previous level kept) the level starts as the others do.
        bool keepCount = false;
        double predicted = s.particles.scale;
        if (s.targetVertices) {
            const BudgetRound& chosen = prev.budget.rounds[std::size_t(prev.budget.chosenRound)];
            const double from = double(chosen.vertices) - double(chosen.populationChange);
            keepCount = *s.targetVertices < prev.mesh.vertices.size() &&
                        double(chosen.vertices) < (1.0 - kForcedCut) * from;
            predicted = chosen.scale * std::sqrt(double(prev.mesh.vertices.size()) /
                                                 double(*s.targetVertices));
            s.particles.scale = keepCount ? chosen.scale : predicted;
        }
        const Seeds seeds = seedsFromParticles(prev.particles);
        ExtractResult r = extractFrom(volume, s, progress, prev.field, &seeds, nullptr, keepCount);
        if (keepCount && !checkOutputContract(r.mesh, *r.field).ok) {
            s.particles.scale = predicted;
            r = extractFrom(volume, s, progress, prev.field, &seeds);
        }
        return r;
    };
    for (std::size_t k = 0; k < levels.size(); ++k) {
        ExtractResult r = make(k);
        out.push_back(std::move(r));
        if (levelDone) levelDone(k, out.back());
    }
    return out;
}

namespace {

/// start() and end() around a run.
struct Interruptible
{
    explicit Interruptible(openvdb::util::NullInterrupter* i) : interrupter(i)
    {
        if (interrupter) interrupter->start("vdb_particle_iso");
    }
    ~Interruptible()
    {
        if (interrupter) interrupter->end();
    }
    openvdb::util::NullInterrupter* interrupter;
};

} // namespace

ExtractResult extractIsosurface(const openvdb::FloatGrid& grid, const ExtractSettings& settings,
                                openvdb::util::NullInterrupter* interrupter)
{
    const Interruptible run(interrupter);
    return extractIsosurface(makeVolume(grid, settings.interpretation), settings, progressOf(interrupter));
}

ExtractResult extractIsosurface(const std::string& path, const std::string& gridName,
                                const ExtractSettings& settings,
                                openvdb::util::NullInterrupter* interrupter)
{
    const Interruptible run(interrupter);
    return extractIsosurface(loadVolume(path, gridName, settings.interpretation), settings,
                             progressOf(interrupter));
}

ExtractResult extractFromParticles(const openvdb::FloatGrid& grid, const ExtractSettings& settings,
                                   const PreviousFrame& previous,
                                   openvdb::util::NullInterrupter* interrupter)
{
    const Interruptible run(interrupter);
    return extractFromParticles(makeVolume(grid, settings.interpretation), settings, previous,
                                progressOf(interrupter));
}

ExtractResult extractFromParticles(const std::string& path, const std::string& gridName,
                                   const ExtractSettings& settings, const PreviousFrame& previous,
                                   openvdb::util::NullInterrupter* interrupter)
{
    const Interruptible run(interrupter);
    return extractFromParticles(loadVolume(path, gridName, settings.interpretation), settings,
                                previous, progressOf(interrupter));
}

PreviousFrame previousFrame(const ExtractResult& result)
{
    PreviousFrame p;
    p.particles = result.particles;
    p.crossingSeeds = result.crossingSeeds;
    p.density = result.particleDensity;
    if (!result.budget.rounds.empty())
        p.scale = result.budget.rounds[std::size_t(result.budget.chosenRound)].scale;
    return p;
}

} // namespace vpi
