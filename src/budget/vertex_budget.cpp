#include "vdb_particle_iso/vertex_budget.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/mesh_analysis.h"
#include "vdb_particle_iso/self_check.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <tuple>
#include <utility>

namespace vpi {

void validate(const VertexBudget& b)
{
    if (b.target == 0) throw Error(Error::Kind::InvalidSetting, "VertexBudget::target must be a positive count");
    if (!(b.tolerance > 0.0 && b.tolerance < 1.0))
        throw Error(Error::Kind::InvalidSetting, "VertexBudget::tolerance must be in (0, 1)");
    if (b.maxAdjustments < 0)
        throw Error(Error::Kind::InvalidSetting, "VertexBudget::maxAdjustments must be >= 0");
}

bool withinBudget(std::size_t vertices, const VertexBudget& b)
{
    const double t = double(b.target);
    return std::abs(double(vertices) - t) <= b.tolerance * t;
}

namespace {

/// The smallest angle (degrees) that a bisecting round keeps when the first round had it.
constexpr double kKeptMinAngle = 20.0;

/// Particles a level set of a real mesh settles at per unit of the seeds' count measure
/// (ParticleSystem::seedCountMeasure), at any resolution.
constexpr double kSettledPerMeasure = 0.42;
/// Seeds the coarse start's measure reads (every n-th seed beyond them).
constexpr std::size_t kMeasureSeeds = 20000;
/// The coarse first round is at most this factor coarser than the caller's scale, where the
/// seeds' count falls at least as scale^-kCoarseStartSlope, and only from this many seeds: on
/// a smaller surface the full-detail round costs little, and small, simple shapes settle at
/// more than kSettledPerMeasure, so a coarse start can cost a round more than it saves.
constexpr double kCoarseStartMax = 8.0;
constexpr double kCoarseStartSlope = 1.75;
constexpr std::size_t kCoarseStartSeeds = 50000;

double logCount(const BudgetRound& r) { return std::log(double(std::max<std::size_t>(r.vertices, 1))); }

/// The count's local exponent from round @a prev to round @a last: -d log(vertices) / d log(scale)
/// (about 2 for a surface sampled at a spacing proportional to the scale). The scales must differ.
double countExponent(const BudgetRound& prev, const BudgetRound& last)
{
    return -(logCount(last) - logCount(prev)) / std::log(last.scale / prev.scale);
}

} // namespace

double nextScale(const std::vector<BudgetRound>& rounds, const VertexBudget& b)
{
    const double target = double(b.target);
    // The bracket: the largest scale that gave too many vertices and the smallest that gave too
    // few. Inside it, interpolate log(count) linearly in log(scale) (count ~ A scale^-k locally),
    // kept away from the ends so that every round shrinks the bracket.
    const BudgetRound* tooMany = nullptr;
    const BudgetRound* tooFew = nullptr;
    for (const BudgetRound& r : rounds) {
        if (double(r.vertices) > target && (!tooMany || r.scale > tooMany->scale)) tooMany = &r;
        if (double(r.vertices) < target && (!tooFew || r.scale < tooFew->scale)) tooFew = &r;
    }
    if (tooMany && tooFew) {
        const double s0 = std::log(tooMany->scale), s1 = std::log(tooFew->scale);
        if (s0 >= s1) return std::exp(0.5 * (s0 + s1));   // not monotone (path effects): bisect
        double t = (logCount(*tooMany) - std::log(target)) / (logCount(*tooMany) - logCount(*tooFew));
        t = std::clamp(t, 0.2, 0.8);
        return std::exp(s0 + t * (s1 - s0));
    }
    // Not bracketed yet: extrapolate with k from the last two rounds (2 after the first, the count
    // of a surface sampled at a spacing proportional to the scale), at most a factor 4 in count.
    const BudgetRound& last = rounds.back();
    double k = 2.0;
    if (rounds.size() >= 2) {
        const BudgetRound& prev = rounds[rounds.size() - 2];
        if (std::abs(std::log(last.scale / prev.scale)) > 1e-6) {
            const double local = countExponent(prev, last);
            if (local > 0.0) k = std::clamp(local, 1.0, 4.0);
        }
    }
    const double ratio = std::clamp(double(std::max<std::size_t>(last.vertices, 1)) / target, 0.25, 4.0);
    return last.scale * std::pow(ratio, 1.0 / k);
}

namespace {

/// Fine-tuning: the population moved by @a change in steps of at most fineTuneStep of the count
/// (deterministic births at the sparsest or deaths at the most crowded particles,
/// ParticleSystem::adjustPopulation), each followed by a few iterations at the fixed population
/// so that the next step ranks the particles by their relaxed radii. Returns the change made.
long fineTune(ParticleSystem& system, long change, const VertexBudget& b, const Progress& progress)
{
    long made = 0;
    while (made != change) {
        const long left = change - made;
        const long most = std::max(1L, long(b.fineTuneStep * double(system.size())));
        const long step = left > 0 ? std::min(left, most) : std::max(left, -most);
        const long got = system.adjustPopulation(step);
        if (got == 0) break;
        made += got;
        if (made != change) {
            RunLimits relax;
            relax.maxIterations = b.fineTuneRelax;
            relax.fixedPopulation = true;
            system.run(progress, relax);
        }
    }
    return made;
}

/// The scale at which @a system's particles predict @a target vertices once redistributed
/// (ParticleSystem::predictCount, calibrated by the round's @a vertices against its particles),
/// by bisection in log(scale). The prediction falls with the scale down to a floor (the
/// feature bound), where it no longer tells scales apart: a target under 1.25 times that floor
/// aims at 1.25 times it (a finer scale at which the population still follows the scale; the
/// fine-tuning goes the rest of the way). At most a factor of @a maxStep from @a scale either way.
double predictedScale(const ParticleSystem& system, double scale, std::size_t vertices,
                      std::size_t target, double maxStep)
{
    const double perParticle = double(vertices) / double(std::max<std::size_t>(system.size(), 1));
    auto count = [&](double logScale) { return perParticle * system.predictCount(std::exp(logScale)); };
    double lo = std::log(scale / maxStep), hi = std::log(scale * maxStep);
    const double floorCount = perParticle * system.predictCount(scale * 1e3);
    const double goal = std::max(double(target), 1.25 * floorCount);
    if (count(lo) <= goal) return std::exp(lo);
    if (count(hi) > goal) return std::exp(hi);
    for (int k = 0; k < 30; ++k) {   // count(lo) > goal >= count(hi)
        const double mid = 0.5 * (lo + hi);
        (count(mid) > goal ? lo : hi) = mid;
    }
    return std::exp(hi);
}

/// Per component (closed, genus, boundary loops), sorted: what a coarser round must keep.
std::vector<std::tuple<bool, int, std::size_t>> topologySignature(const TriangleMesh& mesh)
{
    std::vector<std::tuple<bool, int, std::size_t>> sig;
    for (const auto& c : analyzeTopology(mesh).components)
        sig.emplace_back(c.closed, c.genus, c.boundaryLoops);
    std::sort(sig.begin(), sig.end());
    return sig;
}

/// The scale search from a first round at particles.scale (meshToBudget). With
/// @a abandonUnmet, none when that round's mesh fails the output contract.
std::optional<BudgetResult> searchBudget(const Field& field, const Seeds& seeds,
                                         const ParticleSettings& particles,
                                         const TriangulationSettings& triangulation,
                                         const VertexBudget& budget, const Progress& progress,
                                         const RunLimits& firstRound, bool abandonUnmet)
{
    ParticleSystem system(field, seeds, particles, progress);
    BudgetResult out, current;
    out.budget.target = budget.target;
    auto miss = [&](std::size_t v) { return std::abs(double(v) - double(budget.target)); };
    double scale = particles.scale;
    long change = 0;   // forced population change of the next round (fine-tuning)
    std::vector<std::tuple<bool, int, std::size_t>> reference;   // the first round's topology
    // The first round's verdict on the output contract (self_check.h): when it met it, a round
    // that does not (a coarse mesh that cut off a thin part, such as an ear) has not kept the
    // first round's surface either.
    const ContractReference contract = makeContractReference(field);
    bool firstMetContract = false;
    // Likewise the smallest angle, while bisecting: the bisection's fine-tunings, far below
    // the free count and stopped at their iteration cap, can leave slivers.
    bool firstMetAngle = false;
    bool bestKept = true;
    bool floor = false;   // the count met its floor (VertexBudget::floorExponent)
    // The round the current fine-tuning started from (and its particles), and the one a
    // fine-tuning that lost the topology started from: a natural round that repeats it would
    // only repeat the loss.
    struct Start { double scale; std::size_t vertices; bool restarted; int round; };
    std::optional<Start> tunedFrom, lostFrom;
    std::optional<Seeds> tuneStart;
    bool restore = false;   // this round starts again from tuneStart
    // Once the search would only repeat a loss, it bisects the count at that scale: between the
    // last count that kept the topology and lostAt, the largest one that lost it.
    bool bisecting = false;
    std::size_t lostAt = 0;
    bool regrowing = false;   // this round regrows the population after a lost fine-tuning
    int losses = 0;           // fine-tunings that lost the topology
    bool coverable = false;   // the last loss's cut was within what the radii can cover
    // The scale search's first step is the particles' own prediction (predictedScale); the
    // round at that scale fine-tunes however far it landed.
    bool predicted = false, atPrediction = false;
    const bool fixedStart = firstRound.fixedPopulation;
    for (int round = 0;; ++round) {
        const auto t0 = std::chrono::steady_clock::now();
        long made = 0;
        if (restore) {
            // The restarted particles keep their radii; a few iterations settle their desired
            // radii before the fine-tuning ranks them.
            system.restart(*tuneStart, tunedFrom->scale, progress);
            RunLimits settle;
            settle.maxIterations = budget.fineTuneRelax;
            settle.fixedPopulation = true;
            system.run(progress, settle);
            restore = false;
        }
        if (round > 0 && change == 0) system.setScale(scale);
        const int before = system.stats().iterations;
        if (change != 0) made = fineTune(system, change, budget, progress);
        RunLimits limits = round == 0 ? firstRound : RunLimits{};
        if (round > 0) limits.maxIterations = budget.roundIterations;
        // Fine-tuning: the count is set, positions relax.
        limits.fixedPopulation = limits.fixedPopulation || change != 0;
        system.run(progress, limits);
        auto mesh = [&] {
            current.particles = system.particles();
            current.triangulationStats = TriangulationStats{};
            current.mesh = triangulate(current.particles, field, triangulation,
                                       &current.triangulationStats, progress);
            current.particleOfVertex = dropUnreferencedVertices(current.mesh);
            const auto signature = topologySignature(current.mesh);
            // Once the first round failed the contract, later verdicts decide nothing.
            const bool met = (round == 0 || firstMetContract) &&
                             checkOutputContract(current.mesh, field, contract).ok &&
                             (!bisecting || !firstMetAngle ||
                              triangleQuality(current.mesh).minAngleDeg >= kKeptMinAngle);
            poll(progress, "particles+triangulation", 1.0);
            if (round == 0) {
                reference = signature;
                firstMetContract = met;
                firstMetAngle = triangleQuality(current.mesh).minAngleDeg >= kKeptMinAngle;
            }
            return signature == reference && (met || !firstMetContract);
        };
        bool kept = mesh();
        if (round == 0 && abandonUnmet && !firstMetContract) return std::nullopt;
        BudgetRound r;
        // A redistribution that went wrong starts again from the seeds (see restartLeftOut). At
        // the predicted scale only for a lost topology: the fine-tuning that follows relaxes
        // the positions again and sets the count from the mesh's vertices.
        const double leftOut = double(current.particles.size() - current.mesh.vertices.size());
        const bool holes = !atPrediction && leftOut > budget.restartLeftOut * double(current.particles.size());
        // Not the round that regrows a lost fine-tuning: it bisects from that fine-tuning's start
        // instead (below), which is cheaper than a run from the seeds and keeps the count lower.
        const bool regrowFailed = regrowing && (!kept || holes);
        regrowing = false;
        if (round > 0 && change == 0 && (!kept || holes) && !regrowFailed) {
            system.restart(seeds, scale, progress);
            system.run(progress);
            kept = mesh();
            r.restarted = true;
        }
        r.scale = scale;
        r.vertices = current.mesh.vertices.size();
        r.iterations = system.stats().iterations - before;
        r.stopReason = system.stats().stopReason;
        r.populationChange = made;
        r.topologyKept = kept;
        r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        out.budget.rounds.push_back(r);
        // Keep the round closest to the target (the first one on ties); a mesh without
        // triangles (a scale so coarse that too few particles were left) only when all are, one
        // that lost the first round's topology only when all did.
        const bool empty = current.mesh.triangles.empty(), bestEmpty = out.mesh.triangles.empty();
        const bool better = empty != bestEmpty ? !empty
                          : r.topologyKept != bestKept ? r.topologyKept
                          : miss(r.vertices) < miss(out.mesh.vertices.size());
        if (round == 0 || better) {
            bestKept = r.topologyKept;
            out.particles = std::move(current.particles);
            out.mesh = std::move(current.mesh);
            out.particleOfVertex = std::move(current.particleOfVertex);
            out.triangulationStats = current.triangulationStats;
            out.budget.chosenRound = round;
        }
        out.budget.reached = withinBudget(out.mesh.vertices.size(), budget);
        if (round >= budget.maxAdjustments) break;
        // Within the tolerance: done, unless a fine-tuning round (one more at most) can bring
        // a count in the outer half of the tolerance closer, a margin against the vertices
        // the triangulator leaves out.
        if (out.budget.reached) {
            int fineTunes = 0;
            for (const BudgetRound& b : out.budget.rounds) fineTunes += b.populationChange != 0;
            const bool outerHalf = miss(out.mesh.vertices.size()) >
                                   0.5 * budget.tolerance * double(budget.target);
            if (!outerHalf || fineTunes >= 2 || out.budget.chosenRound != round) break;
        }
        change = 0;
        // The count a fine-tuning from @a from aims at: the target, or, when bisecting and the
        // target is at or below the lost count, halfway (in log) between @a from and that count.
        // None when no count between the two differs from @a from by more than the tolerance.
        auto aimFrom = [&](std::size_t from) -> std::optional<double> {
            const double target = double(budget.target);
            if (!bisecting || double(lostAt) < target || double(from) <= target) return target;
            if (double(from) - double(lostAt) <= budget.tolerance * target) return std::nullopt;
            return std::sqrt(double(from) * double(lostAt));
        };
        // The next round fine-tunes from this one; false when no count is left to aim at.
        auto fineTuneFrom = [&](std::size_t vertices, const Particles& particles) {
            const std::optional<double> aim = aimFrom(vertices);
            if (!aim) return false;
            change = std::lround(*aim) - long(vertices);
            tunedFrom = Start{r.scale, vertices, r.restarted, round};
            tuneStart = seedsFromParticles(particles);
            return true;
        };
        // Bisecting: the next round starts again from the particles the last fine-tuning
        // started from, aiming between their count and lostAt; false when no count is left.
        auto bisectFromStart = [&] {
            bisecting = true;
            const std::optional<double> aim = aimFrom(tunedFrom->vertices);
            if (!aim) return false;
            change = std::lround(*aim) - long(tunedFrom->vertices);
            restore = true;
            return true;
        };
        // This round's particles: the start of a fine-tuning from here.
        const Particles& roundParticles =
            out.budget.chosenRound == round ? out.particles : current.particles;
        // A fine-tuning that lost the topology (the forced deaths emptied a rim or a neck or cut
        // a thin part off) is not fine-tuned further: the next round lets the population regrow
        // at this scale (births refill the feature) and fine-tunes again from there. When that
        // round is the one the lost fine-tuning started from again (the same count, or a restart
        // from the seeds at the same scale, which is the same state), it would only repeat the
        // loss, and when it would have to start again from the seeds (regrowFailed) a run from
        // the seeds costs more than the bisection: the search bisects the count instead, and
        // every later loss starts again from the particles its fine-tuning started from.
        // A given first population (RunLimits::fixedPopulation: the previous level or frame's
        // count) does not regrow: a loss from it bisects at once.
        if (made != 0 && !r.topologyKept) {
            ++losses;
            const std::size_t reached = std::size_t(std::max(0L, long(tunedFrom->vertices) + made));
            coverable = double(reached) * particles.maxRadiusRatio * particles.maxRadiusRatio >=
                        double(tunedFrom->vertices);
            lostAt = bisecting ? std::max(lostAt, reached) : reached;
            if (!bisecting && !(fixedStart && tunedFrom->round == 0)) {
                lostFrom = tunedFrom;
                regrowing = true;
                continue;
            }
            if (!bisectFromStart()) break;
            continue;
        }
        if (made == 0 && lostFrom && r.scale == lostFrom->scale &&
            (r.vertices == lostFrom->vertices || (r.restarted && lostFrom->restarted))) {
            bisecting = true;
            if (!fineTuneFrom(r.vertices, roundParticles)) break;
            continue;
        }
        // The round that regrows the first loss of a cut the radii could have covered (to
        // 1 / maxRadiusRatio^2 of the count: lost by the draw of the deaths): back to that
        // fine-tuning's start, and on to the scale search, where a coarser scale can go lower.
        // After a deeper cut, or a later loss, bisect.
        const bool explore = regrowFailed && losses == 1 && coverable;
        if (regrowFailed && !explore) {
            if (!bisectFromStart()) break;
            continue;
        }
        restore = restore || explore;
        const bool fromPrediction = atPrediction && made == 0;
        atPrediction = false;
        // A given first population fine-tunes from there whatever the distance.
        if (!empty && !explore && (floor || (bisecting && made != 0) || (round == 0 && fixedStart) ||
                       (fromPrediction && r.topologyKept) ||
                       miss(r.vertices) <= budget.fineTuneRange * double(budget.target))) {
            // Close: set the count directly instead of searching the staircase of the scale.
            if (!fineTuneFrom(r.vertices, roundParticles)) break;
            continue;
        }
        // The scale search reads the rounds whose count the natural population made.
        std::vector<BudgetRound> natural;
        for (const BudgetRound& b : out.budget.rounds)
            if (b.populationChange == 0) natural.push_back(b);
        // A floor: the count no longer follows the scale (VertexBudget::floorExponent). Coarser
        // scales would give the same count again; set it directly. Only from a round that kept
        // the topology: the fine-tuning stays at its scale.
        const double target = double(budget.target);
        if (!empty && !explore && r.topologyKept && natural.size() >= 2 && double(r.vertices) > target) {
            const BudgetRound& a = natural[natural.size() - 2];
            const BudgetRound& b = natural.back();
            if (b.scale > a.scale && double(a.vertices) > target &&
                countExponent(a, b) < budget.floorExponent) {
                floor = true;   // from now on every round fine-tunes from the last
                if (!fineTuneFrom(r.vertices, roundParticles)) break;
                continue;
            }
        }
        if (!predicted && !empty && !explore) {
            predicted = true;
            const double next = predictedScale(system, r.scale, r.vertices, budget.target, 4.0);
            if (std::abs(next / scale - 1.0) >= 1e-3) {
                atPrediction = true;
                scale = next;
                continue;
            }
        }
        const double next = nextScale(natural, budget);
        // The count is a step function of the scale: once the search has narrowed to a step of
        // the staircase that misses the budget, more rounds change nothing.
        if (std::abs(next / scale - 1.0) < 1e-3) break;
        scale = next;
    }
    out.particleStats = system.stats();
    return out;
}

/// The scale of a coarse first round (VertexBudget::coarseStart), or none: the seeds' count
/// measure (ParticleSystem::seedCountMeasure) times kSettledPerMeasure, solved for the target
/// in log-log steps.
std::optional<double> coarseStartScale(const Field& field, const Seeds& seeds,
                                       const ParticleSettings& particles, const VertexBudget& budget,
                                       const RunLimits& firstRound)
{
    if (!(budget.coarseStart > 0.0) || firstRound.fixedPopulation || particles.settleSpacing <= 0.0 ||
        !seeds.radii.empty() || seeds.positions.size() < kCoarseStartSeeds)
        return std::nullopt;
    const std::size_t stride = std::max<std::size_t>(1, seeds.positions.size() / kMeasureSeeds);
    auto count = [&](double scale) {
        ParticleSettings at = particles;
        at.scale = scale;
        return kSettledPerMeasure * ParticleSystem::seedCountMeasure(field, seeds, at, stride);
    };
    const double target = double(budget.target);
    const double first = particles.scale, atFirst = count(first);
    if (!(target < budget.coarseStart * atFirst)) return std::nullopt;
    // count ~ scale^-k: k = 2 first, then from the last two (a secant in log-log). Where the
    // count has fallen more slowly than scale^-kCoarseStartSlope since the caller's scale, the
    // feature bound holds part of the surface (holes, necks, small parts), where a coarse round
    // can lose what the full-detail one keeps: the first round is at the last scale short of
    // that, if any, and the search goes on from there.
    std::optional<double> kept;
    double s0 = first, n0 = atFirst, k = 2.0;
    for (int step = 0; step < 3; ++step) {
        const double s1 = std::min(s0 * std::pow(n0 / target, 1.0 / k), kCoarseStartMax * first);
        if (!(s1 > s0)) break;
        const double n1 = count(s1);
        if (!(std::log(atFirst / n1) >= kCoarseStartSlope * std::log(s1 / first))) break;
        kept = s1;
        if (std::abs(n1 / target - 1.0) <= 0.5 * budget.tolerance) break;
        k = std::max(std::log(n0 / n1) / std::log(s1 / s0), 0.5);
        s0 = s1;
        n0 = n1;
    }
    return kept;
}

} // namespace

BudgetResult meshToBudget(const Field& field, const Seeds& seeds, const ParticleSettings& particles,
                          const TriangulationSettings& triangulation, const VertexBudget& budget,
                          const Progress& progress, const RunLimits& firstRound)
{
    validate(budget);
    if (const std::optional<double> scale = coarseStartScale(field, seeds, particles, budget, firstRound)) {
        ParticleSettings coarse = particles;
        coarse.scale = *scale;
        if (std::optional<BudgetResult> out =
                searchBudget(field, seeds, coarse, triangulation, budget, progress, firstRound, true))
            return std::move(*out);
        // A coarse first round that failed the output contract (a thin part cut off) is no
        // reference: the search starts again at the caller's scale.
    }
    return std::move(*searchBudget(field, seeds, particles, triangulation, budget, progress, firstRound, false));
}

} // namespace vpi
