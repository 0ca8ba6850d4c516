#include "vdb_particle_iso/particle_system.h"

#include "particles/curvature.h"
#include "particles/integrator.h"
#include "particles/neighbor_web.h"
#include "particles/particle_arrays.h"
#include "particles/population.h"
#include "particles/repulsion.h"
#include "vdb_particle_iso/error.h"
#include "geometry/grid_key.h"
#include "vdb_particle_iso/geometry.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <chrono>
#include <unordered_map>
#include <cmath>
#include <limits>
#include <optional>

namespace vpi {

using namespace detail;   // the particle system's internals (bins, web, forces, radii, steps)

namespace {

using openvdb::Vec3d;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0)
{
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// The simulation state, struct of arrays indexed by the particle's current slot. Slots follow
/// the bins' spatial order (renumbered by Bins::build after every rebuild); between rebuilds
/// births and deaths keep the survivors' order and append the children in their parents' order.
/// The stable id (children get new ids) is what the hashed draws use.
struct State
{
    detail::ParticleArrays arrays;   // every array below; declared first, built first
    std::vector<Vec3d>& pos = arrays.add<Vec3d>();
    std::vector<Vec3d>& grad = arrays.add<Vec3d>();
    std::vector<Vec3d>& normal = arrays.add<Vec3d>();
    std::vector<Vec3d>& force = arrays.add<Vec3d>();
    std::vector<Vec3d>& curvaturePos = arrays.add<Vec3d>();
    std::vector<double>& F = arrays.add<double>();
    std::vector<double>& sigma = arrays.add<double>();
    std::vector<double>& sigmaHat = arrays.add<double>();
    std::vector<double>& energy = arrays.add<double>();
    std::vector<double>& dEnergy = arrays.add<double>();
    std::vector<double>& speed = arrays.add<double>();
    std::vector<double>& step = arrays.add<double>();
    // The last curvature estimate, unscaled: c = ln(r + e) - 1, the feature radius (voxels,
    // featureRadius) and the reach it was probed at (voxels; 0: none yet). The target of
    // sigma-hat they give at the current scale is desiredFromCurvature(c, r).
    std::vector<double>& curvatureC = arrays.add<double>();
    std::vector<double>& curvatureR = arrays.add<double>();
    std::vector<double>& curvatureReach = arrays.add<double>();
    // This iteration's changes (voxels / relative).
    std::vector<Vec3d>& moved = arrays.add<Vec3d>();
    std::vector<double>& dSigma = arrays.add<double>();
    std::vector<double>& dSigmaHat = arrays.add<double>();
    std::vector<std::uint8_t>& onBoundary = arrays.add<std::uint8_t>();
    std::vector<std::uint8_t>& nearEq = arrays.add<std::uint8_t>();
    std::vector<std::uint8_t>& lost = arrays.add<std::uint8_t>();
    std::vector<std::uint8_t>& fate = arrays.add<std::uint8_t>();
    std::vector<std::uint8_t>& accepted = arrays.add<std::uint8_t>();
    std::vector<std::uint8_t>& rejected = arrays.add<std::uint8_t>();
    std::vector<std::uint8_t>& saddle = arrays.add<std::uint8_t>();   // the last estimate saw a saddle
    std::vector<std::uint64_t>& id = arrays.add<std::uint64_t>();
    NeighborWeb web, nextWeb;

    std::size_t size() const { return pos.size(); }
    void resize(std::size_t n) { arrays.resize(n); }
};

/// True when the 90th percentile of n values (the k-th smallest, k = floor(0.9 n)) is below a
/// limit, given how many values are below it: when more than k are. The same test as selecting
/// that value (nth_element) and comparing it, without a copy of the values.
bool percentile90Below(std::size_t n, std::uint64_t below, double limit)
{
    if (n == 0) return 0.0 < limit;
    const std::size_t k = std::min(n - 1, std::size_t(0.9 * double(n)));
    return below > k;
}

/// New slot j of @a to gets the list of old slot @a source[j] of @a from (j < @a count), its
/// entries renumbered by @a oldToNew, those that died (~0u) left out. In parallel: each slot
/// writes its own list.
void renumberLists(const NeighborWeb& from, const std::vector<std::uint32_t>& source,
                   std::size_t count, const std::vector<std::uint32_t>& oldToNew, NeighborWeb& to)
{
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t j = r.begin(); j != r.end(); ++j) {
            const std::uint32_t i = source[j];
            const std::uint32_t* src = from.list(i);
            std::uint32_t* dst = to.list(j);
            int c = 0;
            for (int k = 0; k < from.count[i]; ++k)
                if (oldToNew[src[k]] != ~0u) dst[c++] = oldToNew[src[k]];
            to.count[j] = std::uint8_t(c);
        }
    });
}

Vec3d outwardNormal(const Vec3d& g, double outsideSign)
{
    const double len = g.length();
    return len > 0.0 ? g * (outsideSign / len) : Vec3d(0.0);
}

/// The chord-error sizing aims an edge's stand-off at maxError / kChordMargin
/// (ParticleSettings::maxError).
constexpr double kChordMargin = 3.0;

class System
{
public:
    System(const Field& field, const ParticleSettings& s, ParticleStats& stats)
        : mField(field), mS(s), mStats(stats), mVoxel(field.voxelLength())
    {
        const Vec3d ext = field.worldBounds().extents();
        mRMax = std::max(kE, std::max({ext[0], ext[1], ext[2]}) / mVoxel);
        mSigmaCap = mRMax * mVoxel;
        mFlatC = std::log(mRMax + kE) - 1.0;
    }

    void init(const Seeds& seeds, const Progress& progress);
    void run(const Progress& progress, const RunLimits& limits);
    void setScale(double scale);
    /// Target of sigma-hat (voxels) from an unscaled estimate: scale * c (paper, section 4), at
    /// most featureCap * r (particle_settings.h).
    double desiredFromCurvature(double c, double r) const { return desiredFromCurvature(c, r, mS.scale); }
    double desiredFromCurvature(double c, double r, double scale) const
    {
        return featureBounded(c, r, scale) ? mS.featureCap * r : freeTarget(c, scale);
    }
    /// The target before the feature bound: scale * c, or the chord-error sizing
    /// (ParticleSettings::maxError) from the curvature radius exp(c + 1) that c = ln(r) - 1 holds.
    double freeTarget(double c, double scale) const
    {
        if (!(mS.maxError > 0.0)) return scale * c;
        const double chord = std::sqrt(8.0 * std::exp(c + 1.0) * mS.maxError / kChordMargin) / kEdgePerDesiredRadius;
        return std::min(chord, scale * mFlatC);
    }
    /// True when featureCap * r, not the free target, is that target (the feature bound holds
    /// it down).
    bool featureBounded(double c, double r, double scale) const
    {
        return mS.featureCap > 0.0 && freeTarget(c, scale) > mS.featureCap * r;
    }
    bool featureBounded(double c, double r) const { return featureBounded(c, r, mS.scale); }
    long adjustPopulation(long change);
    double predictCount(double scale) const;
    /// A curvature estimate as the state keeps it: c = ln(r + e) - 1, the feature radius
    /// (voxels, featureRadius) and whether the probes saw a saddle.
    struct Estimate { double c = 0.0, r = 0.0; bool saddle = false; };
    /// A seed the field can sample, before it is a particle; for the settled start also its
    /// first estimate, the reach it was probed at and its target of sigma-hat (voxels).
    struct SeedPoint
    {
        Vec3d pos, grad, normal;
        double F = 0.0;
        std::uint32_t seed = 0;   // index into Seeds (its given radii)
        bool valid = false;       // sampled; after keepPoissonDisk, kept
        Estimate estimate;
        double reach = 0.0, target = 0.0;
    };
    /// The settled start (ParticleSettings::settleSpacing): each seed's first curvature
    /// estimate and its target of sigma-hat.
    void seedTargets(std::vector<SeedPoint>& points) const;
    /// ParticleSystem::seedCountMeasure at the settings' scale.
    double seedCountMeasure(const Seeds& seeds, std::size_t stride) const;
    /// Every @a stride-th seed the field can sample (a non-zero gradient), in seed order:
    /// sampled in parallel, each into its own record, then the others left out.
    std::vector<SeedPoint> sampledSeeds(const Seeds& seeds, std::size_t stride) const;
    /// Keep a Poisson-disk subset of @a points at their targets, in order.
    void keepPoissonDisk(std::vector<SeedPoint>& points) const;
    static void dropInvalid(std::vector<SeedPoint>& points)
    {
        points.erase(std::remove_if(points.begin(), points.end(), [](const SeedPoint& q) { return !q.valid; }),
                     points.end());
    }
    /// The bins and a complete web search at the current particles.
    void initialWeb();
    /// The curvature estimate at @a p (gradient @a g, non-zero) and reach @a reach (voxels;
    /// curvature.h, @a valueTest too).
    Estimate estimate(Field::Sampler& sampler, const Vec3d& p, const Vec3d& g, double reach,
                      bool valueTest) const;
    /// Particle @a i's estimate at @a p, stored with where and how far it was probed.
    void estimateAt(std::size_t i, Field::Sampler& sampler, const Vec3d& p, const Vec3d& g, double reach);
    std::size_t size() const { return mState.size(); }
    Particles output();

private:
    /// The targets of sigma-hat at @a scale smoothed over the web, 0 where no estimate is yet
    /// (@a inv and @a next: work buffers).
    void smoothTargets(double scale, std::vector<double>& target, std::vector<double>& inv,
                       std::vector<double>& next) const;
    /// Particle @a i's target of sigma-hat at @a scale: the smoothed one (@a smoothed, when
    /// targetSmoothing is on and it has one; none: empty) or its own, held to featureCap at a
    /// saddle.
    double particleTarget(std::size_t i, const std::vector<double>& smoothed, double scale) const
    {
        const State& st = mState;
        const Estimate e{st.curvatureC[i], st.curvatureR[i], st.saddle[i] != 0};
        if (mS.targetSmoothing > 0 && i < smoothed.size() && smoothed[i] > 0.0)
            return heldAtSaddle(smoothed[i], e);
        return ownTarget(e, scale);
    }
    /// The target of sigma-hat an estimate gives alone at @a scale.
    double ownTarget(const Estimate& e, double scale) const
    {
        return heldAtSaddle(desiredFromCurvature(e.c, e.r, scale), e);
    }
    double heldAtSaddle(double target, const Estimate& e) const
    {
        return mS.featureCap > 0.0 && e.saddle ? std::min(target, mS.featureCap * e.r) : target;
    }
    template<typename Body> void forEachLeaf(const Body& body) const;
    /// body(i) for every slot, in parallel (for bodies that write slot i only).
    template<typename Body> void forEachSlot(const Body& body) const
    {
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mState.size()),
            [&](const tbb::blocked_range<std::size_t>& r) {
                for (std::size_t i = r.begin(); i != r.end(); ++i) body(i);
            });
    }
    /// The sum of the integers count(i) over all slots (in parallel: integer sums are exact in
    /// any order).
    template<typename Count> std::uint64_t countSlots(const Count& count) const
    {
        return tbb::parallel_reduce(tbb::blocked_range<std::size_t>(0, mState.size()), std::uint64_t(0),
            [&](const tbb::blocked_range<std::size_t>& r, std::uint64_t c) {
                for (std::size_t i = r.begin(); i != r.end(); ++i) c += std::uint64_t(count(i));
                return c;
            },
            [](std::uint64_t a, std::uint64_t b) { return a + b; });
    }
    void cutPieces();   // after every Bins::build or renumber: the tasks of forEachLeaf
    void population(std::uint64_t iteration);
    /// This iteration's RMS displacement (voxels), or the RMS relative to the web neighbours'
    /// mean when that is smaller: the stop's measure of motion.
    double rmsMotion();
    std::size_t applyFates(std::uint64_t iteration);   // st.fate applied; births + deaths
    void updateBins(bool force);
    void adoptBinOrder();   // after every Bins::build: slots in the bins' order
    void webAndForces(bool forcesToo);
    /// @a keepEstimates: leave the curvature estimates as they are (see the body).
    void motion(bool keepEstimates);

    const Field& mField;
    ParticleSettings mS;   // a copy: setScale() changes the scale between runs
    ParticleStats& mStats;
    double mVoxel;
    double mRMax;        // flat-region cap of the curvature radius (voxels)
    double mSigmaCap;    // largest sigma (world)
    double mFlatC;       // c = ln(r) - 1 of a flat region (r = mRMax + e)
    double mPhi = 0.0;
    std::uint64_t mIteration = 0;   // over all runs: the hashed draws never repeat
    std::uint64_t mNextId = 0;
    State mState;
    Bins mBins;
    std::size_t mLastChanges = 0;
    double mDrift = 0.0;            // largest |pos - mBins.positions()|
    bool mRebuilt = false;          // the bins were rebuilt since the last web update
    std::vector<std::uint32_t> mLabel;   // web components at the last rebuild (labelComponents)
    std::vector<double> mBinRadii;       // Bins::largestRadii of sigma for this web pass
    std::vector<double> mTarget;    // smoothed curvature radius (voxels), 0 where none yet
    std::vector<double> mSmoothA, mSmoothB;   // the smoothing passes' inverse radii
    int mPopulationQuiet = 0;       // consecutive iterations with little churn
    std::vector<std::size_t> mCounts;   // this run's particle count after each iteration
    bool mPopulationSettled = false;   // births and deaths stopped for the rest of this run
    // The tasks of forEachLeaf: pieces of the bins' leaves (cutPieces()).
    struct Piece
    {
        const std::uint32_t* ids;
        std::size_t n;
    };
    std::vector<Piece> mPieces;
    // Buffers reused from iteration to iteration (their contents never outlive one use).
    std::vector<double> mSigmaScratch;              // updateBins: the median radius
    std::vector<std::uint8_t> mCandidate;           // population: death candidates
    std::vector<double> mDraw;                      // population: their draws
    std::vector<double> mShear;                     // run: each particle's motion among its web
    std::vector<std::uint32_t> mRemap;              // applyFates, adoptBinOrder: old -> new slot
    std::vector<std::uint32_t> mKeep;               // applyFates: old slots of the survivors
    std::vector<std::uint32_t> mParentOf;           // applyFates: old slot of each child's parent
    std::vector<std::pair<std::uint32_t, std::uint32_t>> mChildren;   // (old parent, new child)
    std::vector<std::uint32_t> mNewToOld;           // Bins::build's order: new slot -> old slot
    mutable tbb::enumerable_thread_specific<WebScratch> mScratch;   // per-thread web scratch
    // Per-thread samplers, kept between tasks (their cache changes no result, field.h): a task
    // does not pay for new accessors and a cold cache.
    mutable tbb::enumerable_thread_specific<Field::Sampler> mSamplers{
        [this] { return Field::Sampler(mField); }};
};

void System::cutPieces()
{
    // One task per leaf of the bin grid, a crowded leaf cut into pieces of at most kChunk
    // particles: the bins are 2 sigma_max wide, so a few leaves can hold most of the particles
    // and would leave a core idle. Every particle's result is written to its own slot, so the
    // cut changes nothing but the balance. The pieces point into the bins' task lists, which
    // only build() and renumber() change.
    constexpr std::size_t kChunk = 256;
    mPieces.clear();
    for (std::size_t leaf = 0; leaf < mBins.leafCount(); ++leaf) {
        std::size_t n = 0;
        const std::uint32_t* ids = mBins.leafIds(leaf, n);
        for (std::size_t k = 0; k < n; k += kChunk) mPieces.push_back({ids + k, std::min(kChunk, n - k)});
    }
}

double System::rmsMotion()
{
    // The RMS displacement, or the RMS of each particle's displacement less the mean of its
    // web neighbours', whichever is smaller. A patch that slides as a whole changes no
    // triangle, and that slow drift (damped only as phi(t) grows, and longer the more
    // particles across the surface) must not hold the stop; neighbours that jitter
    // independently (or against each other) differ by more than each moves, and there the
    // displacement itself is the measure. Per particle in parallel, summed in slot order:
    // deterministic.
    const State& st = mState;
    if (st.size() == 0) return 0.0;
    mShear.resize(st.size());
    forEachSlot([&](std::size_t i) {
        const std::uint32_t* list = st.web.list(i);
        const int n = st.web.count[i];
        Vec3d mean(0.0);
        for (int k = 0; k < n; ++k) mean += st.moved[list[k]];
        if (n > 0) mean *= 1.0 / double(n);
        mShear[i] = (st.moved[i] - mean).lengthSqr();
    });
    double shear = 0.0, moved = 0.0;
    for (std::size_t i = 0; i < st.size(); ++i) {
        shear += mShear[i];
        moved += st.moved[i].lengthSqr();
    }
    return std::sqrt(std::min(shear, moved) / double(st.size()));
}

template<typename Body>
void System::forEachLeaf(const Body& body) const
{
    const std::vector<Piece>& pieces = mPieces;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, pieces.size()),
        [&](const tbb::blocked_range<std::size_t>& range) {
            Field::Sampler& sampler = mSamplers.local();
            WebScratch& scratch = mScratch.local();   // kept between tasks: no result depends on it
            for (std::size_t p = range.begin(); p != range.end(); ++p)
                for (std::size_t k = 0; k < pieces[p].n; ++k) body(pieces[p].ids[k], sampler, scratch);
        });
}

void System::init(const Seeds& seeds, const Progress& progress)
{
    State& st = mState;
    std::vector<SeedPoint> points = sampledSeeds(seeds, 1);
    mStats.initialCount = seeds.positions.size();
    // The settled start (ParticleSettings::settleSpacing): the seeds thinned at their targets.
    // Only the kept ones become particles, so the state (and the memory) follows the mesh.
    const bool settle = mS.settleSpacing > 0.0 && seeds.radii.empty();
    if (settle) {
        seedTargets(points);
        keepPoissonDisk(points);
    }

    const double sigma0 = mS.initialRadius * mVoxel;
    st.resize(0);
    st.resize(points.size());
    forEachSlot([&](std::size_t n) {
        const SeedPoint& q = points[n];
        const std::size_t i = q.seed;
        st.pos[n] = q.pos;
        st.F[n] = q.F;
        st.grad[n] = q.grad;
        st.normal[n] = q.normal;
        st.force[n] = Vec3d(0.0);
        if (settle) {
            // Its first estimate (seedTargets), and sigma = sigma-hat = its target.
            st.sigma[n] = st.sigmaHat[n] = q.target * mVoxel;
            st.curvatureC[n] = q.estimate.c;
            st.curvatureR[n] = q.estimate.r;
            st.saddle[n] = q.estimate.saddle;
            st.curvatureReach[n] = q.reach;
            st.curvaturePos[n] = q.pos;
        } else {
            const auto given = [&](const std::vector<double>& r) {
                return i < r.size() && r[i] > 0.0 && std::isfinite(r[i]);
            };
            st.sigma[n] = given(seeds.radii) ? seeds.radii[i] : sigma0;
            st.sigmaHat[n] = given(seeds.desiredRadii) ? seeds.desiredRadii[i] : st.sigma[n];
            st.curvatureC[n] = st.curvatureR[n] = st.curvatureReach[n] = 0.0;
            st.saddle[n] = 0;
            st.curvaturePos[n] = Vec3d(std::numeric_limits<double>::infinity());
        }
        st.energy[n] = st.dEnergy[n] = st.speed[n] = 0.0;
        st.step[n] = mS.initialStep;
        st.moved[n] = Vec3d(0.0);
        st.dSigma[n] = st.dSigmaHat[n] = 0.0;
        st.onBoundary[n] = st.nearEq[n] = st.lost[n] = st.fate[n] = st.accepted[n] = 0;
        st.rejected[n] = 0;
        st.id[n] = n;
    });
    std::vector<SeedPoint>().swap(points);   // before the web: a record per seed, most of them gone
    poll(progress, "particles", 0.0);
    initialWeb();
    mNextId = st.size();
    mPhi = mS.phiStart;
    poll(progress, "particles", 0.0);
}

std::vector<System::SeedPoint> System::sampledSeeds(const Seeds& seeds, std::size_t stride) const
{
    std::vector<SeedPoint> points((seeds.positions.size() + stride - 1) / stride);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size()),
        [&](const tbb::blocked_range<std::size_t>& r) {
            Field::Sampler& sampler = mSamplers.local();   // its cache changes no result (field.h)
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                SeedPoint& q = points[i];
                q.seed = std::uint32_t(i * stride);
                q.pos = seeds.positions[q.seed];
                q.valid = sampler.sample(q.pos, q.F, q.grad) && q.grad.lengthSqr() > 0.0;
                q.normal = outwardNormal(q.grad, mField.outsideSign());
            }
        });
    dropInvalid(points);
    return points;
}

double System::seedCountMeasure(const Seeds& seeds, std::size_t stride) const
{
    // Each seed's first target (seedTargets); summed in seed order: deterministic at any
    // thread count.
    std::vector<SeedPoint> points = sampledSeeds(seeds, stride);
    seedTargets(points);
    double sum = 0.0;
    for (const SeedPoint& q : points) sum += seedArea(q.grad) / (q.target * q.target);
    return sum * double(stride);
}

void System::seedTargets(std::vector<SeedPoint>& points) const
{
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size()),
        [&](const tbb::blocked_range<std::size_t>& r) {
            Field::Sampler& sampler = mSamplers.local();
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                SeedPoint& q = points[i];
                // Two estimates, as the system's loop of reach and sigma-hat would make them: the
                // first at the reach of a radius of `scale` voxels, the second at the first's
                // target. The particle keeps the second (motion() refreshes it as it moves).
                // Both leave out the probes that crossed a kink (estimateCurvature's valueTest):
                // the first reach is one no particle has yet held, and a crossed estimate sets
                // both the thinning's spacing and the start's sigma-hat, so the seeds by a
                // union's medial plane would be kept densely and churn until the population
                // deadline.
                double t = mS.scale;
                for (int pass = 0; pass < 2; ++pass) {
                    q.reach = std::max(mS.epsilon, mS.probeReach * t);
                    q.estimate = estimate(sampler, q.pos, q.grad, q.reach, true);
                    t = std::max(ownTarget(q.estimate, mS.scale), mS.minDesiredRadius);
                }
                q.target = t;
            }
        });
}

System::Estimate System::estimate(Field::Sampler& sampler, const Vec3d& p, const Vec3d& g, double reach,
                                  bool valueTest) const
{
    const double glen = g.length();
    const CurvatureEstimate ce = estimateCurvature(sampler, p, g * (1.0 / glen), mS.epsilon, mVoxel, mRMax,
                                                   reach, mField.levelSet() ? 0.5 * glen : 0.0, valueTest);
    return {ce.c, featureRadius(ce, mS.bendRatio, mRMax), ce.kLow < 0.0 && ce.kHigh > 0.0};
}

void System::estimateAt(std::size_t i, Field::Sampler& sampler, const Vec3d& p, const Vec3d& g,
                        double reach)
{
    State& st = mState;
    const Estimate e = estimate(sampler, p, g, reach, false);
    st.curvatureC[i] = e.c;
    st.curvatureR[i] = e.r;
    st.saddle[i] = e.saddle;
    st.curvatureReach[i] = reach;
    st.curvaturePos[i] = p;
}

void System::keepPoissonDisk(std::vector<SeedPoint>& points) const
{
    const double vox = mVoxel;
    // Greedy Poisson-disk selection in seed order (leaf by leaf, so deterministic): a seed is
    // kept unless a kept seed facing the same way lies within settleSpacing * min(t_i, t_j)
    // voxels. The kept seeds are hashed by radius class c (t under 2^c voxels) into grids of
    // cells settleSpacing * 2^c voxels wide, so a query reads at most 3 x 3 x 3 cells of each.
    const double rho = mS.settleSpacing;
    // A cell holds the last seed kept in it; next[] chains it to the earlier ones.
    struct ClassGrid { double cell; std::unordered_map<std::uint64_t, std::uint32_t> cells; };
    std::vector<ClassGrid> grids;
    std::vector<std::uint32_t> next(points.size(), ~0u);
    auto cellOf = [](double x, double cell) { return std::int64_t(std::floor(x / cell)); };
    for (std::size_t i = 0; i < points.size(); ++i) {
        const double ti = points[i].target;
        const Vec3d& p = points[i].pos;
        bool free = true;
        for (const ClassGrid& g : grids) {
            if (g.cells.empty()) continue;
            const double reach = std::min(rho * vox * ti, g.cell);   // no farther in this class
            std::int64_t lo[3], hi[3];
            for (int a = 0; a < 3; ++a) {
                lo[a] = cellOf(p[a] - reach, g.cell);
                hi[a] = cellOf(p[a] + reach, g.cell);
            }
            for (std::int64_t x = lo[0]; x <= hi[0] && free; ++x)
            for (std::int64_t y = lo[1]; y <= hi[1] && free; ++y)
            for (std::int64_t z = lo[2]; z <= hi[2] && free; ++z) {
                const auto found = g.cells.find(detail::gridCellKey(x, y, z));
                if (found == g.cells.end()) continue;
                for (std::uint32_t j = found->second; j != ~0u; j = next[j]) {
                    const double d = rho * vox * std::min(ti, points[j].target);
                    if ((p - points[j].pos).lengthSqr() < d * d && points[i].normal.dot(points[j].normal) > 0.0) {
                        free = false;
                        break;
                    }
                }
            }
            if (!free) break;
        }
        points[i].valid = free;
        if (!free) continue;
        const std::size_t c = std::size_t(std::max(0, int(std::floor(std::log2(ti))) + 1));
        while (grids.size() <= c) grids.push_back({rho * vox * std::ldexp(1.0, int(grids.size())), {}});
        ClassGrid& g = grids[c];
        const auto slot = g.cells.try_emplace(
            detail::gridCellKey(cellOf(p[0], g.cell), cellOf(p[1], g.cell), cellOf(p[2], g.cell)), ~0u);
        next[i] = slot.first->second;
        slot.first->second = std::uint32_t(i);
    }
    dropInvalid(points);
}

void System::initialWeb()
{
    State& st = mState;
    const std::size_t n = st.size();
    st.web.resize(n);
    st.nextWeb.resize(n);
    updateBins(true);
    // Initial web: search the bins (paper, section 3).
    const double sigmaMax = n ? *std::max_element(st.sigma.begin(), st.sigma.end()) : 0.0;
    mBins.largestRadii(st.sigma.data(), mBinRadii);
    WebInput in{st.pos.data(), st.normal.data(), st.sigma.data(), sigmaMax, mS.webRange, 0.0};
    in.binRadii = &mBinRadii;
    forEachLeaf([&](std::uint32_t i, Field::Sampler&, WebScratch& scratch) {
        st.web.count[i] = std::uint8_t(searchNeighbors(i, in, mBins, scratch, st.web.list(i)));
    });
    mRebuilt = false;   // the initial web is a complete search already
}

void System::updateBins(bool force)
{
    const auto t0 = Clock::now();
    State& st = mState;
    const std::size_t n = st.size();
    if (n == 0) return;
    const double sigmaMax = *std::max_element(st.sigma.begin(), st.sigma.end());
    // Paper, section 3: bins follow the largest radius (range * sigma_max); capped (settings) at
    // binCapFactor * median. The median (a selection, serial) is only needed when the cap
    // applies: when more than n/2 radii have binCapFactor * sigma < sigma_max (x -> cap * x is
    // monotone, so this is exactly binCapFactor * median < sigma_max).
    const std::size_t half = n / 2;
    const std::uint64_t belowCap =
        countSlots([&](std::size_t i) { return mS.binCapFactor * st.sigma[i] < sigmaMax; });
    double capped = sigmaMax;
    if (belowCap > half) {
        mSigmaScratch = st.sigma;
        std::nth_element(mSigmaScratch.begin(), mSigmaScratch.begin() + std::ptrdiff_t(half),
                         mSigmaScratch.end());
        capped = mS.binCapFactor * mSigmaScratch[half];
    }
    const double wanted = mS.webRange * std::min(sigmaMax, capped);
    const double current = mBins.binSize();
    mDrift = 0.0;
    const std::vector<Vec3d>& built = mBins.positions();
    if (built.size() != n) force = true;
    else mDrift = tbb::parallel_reduce(tbb::blocked_range<std::size_t>(0, n), 0.0,
        [&](const tbb::blocked_range<std::size_t>& r, double d) {   // a max: any order is exact
            for (std::size_t i = r.begin(); i != r.end(); ++i)
                d = std::max(d, (st.pos[i] - built[i]).lengthSqr());
            return d;
        },
        [](double a, double b) { return std::max(a, b); });
    mDrift = std::sqrt(mDrift);
    // Rebuilding the point grid costs milliseconds, so the bins are "loose": they are rebuilt
    // when they must grow, when they are far too large, when some particle drifted a quarter bin
    // from where it was binned (searches widen by the drift meanwhile) or when a fifth of the
    // population was renumbered by births and deaths.
    if (force || wanted > current || wanted < 0.5 * current || mDrift > 0.25 * current ||
        mBins.churn() * 5 > n) {
        // 25% headroom so that slowly growing radii do not force a rebuild every iteration.
        mBins.build(st.pos, 1.25 * wanted, &mNewToOld);
        adoptBinOrder();
        cutPieces();
        mDrift = 0.0;
        mRebuilt = true;
        ++mStats.binRebuilds;
    }
    mStats.secondsBins += since(t0);
}

void System::adoptBinOrder()
{
    // Slots renumbered in the bins' order: a task's particles are consecutive slots and their
    // neighbours are near them, so the web update, the forces and the motion read nearby memory
    // instead of slots scattered by birth order. Every per-particle value moves with its
    // particle (the stable id too), the lists keep their order with the new numbers.
    State& st = mState;
    const std::vector<std::uint32_t>& newToOld = mNewToOld;   // from Bins::build
    const std::size_t n = newToOld.size();
    bool identity = true;
    for (std::size_t k = 0; k < n && identity; ++k) identity = newToOld[k] == k;
    if (identity) return;
    std::vector<std::uint32_t>& oldToNew = mRemap;
    oldToNew.resize(n);
    for (std::size_t k = 0; k < n; ++k) oldToNew[newToOld[k]] = std::uint32_t(k);
    st.arrays.permute(newToOld);
    NeighborWeb& web = st.nextWeb;   // spare: its lists are written before they are read
    web.resizeUninitialized(n);
    renumberLists(st.web, newToOld, n, oldToNew, web);
    std::swap(st.web, st.nextWeb);
}

void System::webAndForces(bool forcesToo)
{
    const auto t0 = Clock::now();
    State& st = mState;
    const double sigmaMax = *std::max_element(st.sigma.begin(), st.sigma.end());
    WebInput in{st.pos.data(), st.normal.data(), st.sigma.data(), sigmaMax, mS.webRange, mDrift};
    // After a rebuild of the bins every particle searches them, within its web component
    // (neighbor_web.h): the incremental update alone misses particles of the same component that
    // came into range without being a neighbour's neighbour (a child's neighbours beyond its
    // parent's, particles that slid past each other).
    if (mRebuilt) {
        labelComponents(st.web, mLabel);
        in.label = mLabel.data();
        mRebuilt = false;
    }
    // The bins' largest radii: a particle's bin search reaches range * sigma of the particles
    // there (or its own) instead of range * sigmaMax.
    mBins.largestRadii(st.sigma.data(), mBinRadii);
    in.binRadii = &mBinRadii;
    forEachLeaf([&](std::uint32_t i, Field::Sampler&, WebScratch& scratch) {
        std::uint32_t* list = st.nextWeb.list(i);
        const int count = updateNeighbors(i, in, st.web, mBins, scratch, list);
        st.nextWeb.count[i] = std::uint8_t(count);
        if (!forcesToo) return;
        const Repulsion r = computeRepulsion(i, st.pos.data(), st.sigma.data(), list, count, mS.alpha);
        st.force[i] = r.force;
        st.energy[i] = r.energy;
        st.dEnergy[i] = r.dEnergy;
    });
    std::swap(st.web, st.nextWeb);
    mStats.secondsWebForces += since(t0);
}

void System::smoothTargets(double scale, std::vector<double>& target, std::vector<double>& inv,
                           std::vector<double>& next) const
{
    // The curvature radius, smoothed over the web (harmonic mean of the particle's and its
    // neighbours' radii, settings.targetSmoothing passes). Each pass reads the previous pass
    // only: deterministic at any thread count. A radius under the minimum enters as the minimum
    // (sigma-hat never goes below it either). Where the probes' normals turn by nearly 90
    // degrees (a gap under a voxel wide, a neck, the tip of a lobe) the estimate falls far below
    // a voxel; unclamped, its inverse outweighs a dozen neighbours' and drags the means of
    // everything within the smoothing's reach down by ragged amounts, and the particles there
    // keep splitting and dying up to the iteration cap.
    const State& st = mState;
    inv.resize(st.size());
    next.resize(st.size());
    target.resize(st.size());
    const double minimum = mS.minDesiredRadius;
    forEachSlot([&](std::size_t i) {
        const double c = desiredFromCurvature(st.curvatureC[i], st.curvatureR[i], scale);
        inv[i] = c > 0.0 ? 1.0 / std::max(c, minimum) : 0.0;
    });
    for (int pass = 0; pass < mS.targetSmoothing; ++pass) {
        forEachSlot([&](std::size_t i) {
            if (!(inv[i] > 0.0)) { next[i] = inv[i]; return; }
            double sum = inv[i];
            int c = 1;
            const std::uint32_t* list = st.web.list(i);
            for (int k = 0; k < st.web.count[i]; ++k) {
                const double v = inv[list[k]];
                if (v > 0.0) { sum += v; ++c; }
            }
            next[i] = sum / c;
        });
        inv.swap(next);
    }
    forEachSlot([&](std::size_t i) { target[i] = inv[i] > 0.0 ? 1.0 / inv[i] : 0.0; });
}

void System::motion(bool keepEstimates)
{
    const auto t0 = Clock::now();
    State& st = mState;
    const double vox = mVoxel;
    const double stepLimit = std::min(mS.maxStep, mS.stability / std::max(mPhi, 1e-12));
    const double outside = mField.outsideSign();
    if (mS.targetSmoothing > 0) smoothTargets(mS.scale, mTarget, mSmoothA, mSmoothB);
    // Every particle reads and writes only its own state here: forces were all computed before.
    forEachLeaf([&](std::uint32_t i, Field::Sampler& sampler, WebScratch&) {
        // Adjust the repulsion radius (W&H eq. 10, in voxel units), at most maxRadiusRatio times
        // the desired radius (the fission W&H would do stands in for it; particle_settings.h).
        const double s0 = st.sigma[i];
        const double cap = std::min(mSigmaCap, mS.maxRadiusRatio * st.sigmaHat[i]);
        const double s1 = vox * adaptRadius(s0 / vox, st.energy[i], st.dEnergy[i] * vox, mS, cap / vox);
        st.sigma[i] = s1;
        st.dSigma[i] = std::abs(s1 - s0) / std::max(s0, vox);   // relative; absolute under a voxel

        // Velocity and position: one Cash-Karp step (paper, section 5).
        StepRequest req;
        req.position = st.pos[i];
        req.force = st.force[i];
        req.phi = mPhi;
        req.step = st.step[i];
        req.stepLimit = stepLimit;
        req.tolerance = mS.tolerance * vox;
        req.maxDisplacement = mS.maxMove * s1;
        // st.F / st.grad always hold the sample at st.pos: the step need not sample it again.
        req.startKnown = true;
        req.startF = st.F[i];
        req.startGradient = st.grad[i];
        const StepResult res = cashKarpStep(sampler, req);
        if (!res.valid) { st.lost[i] = 1; return; }
        st.moved[i] = (res.position - st.pos[i]) * (1.0 / vox);
        st.pos[i] = res.position;
        st.F[i] = res.F;
        st.grad[i] = res.gradient;
        st.step[i] = res.nextStep;
        st.speed[i] = res.speed;
        st.onBoundary[i] = res.onBoundary ? 1 : 0;
        st.nearEq[i] = res.accepted && nearEquilibrium(res.speed, s1, mS) ? 1 : 0;
        st.accepted[i] = res.accepted ? 1 : 0;
        st.rejected[i] = std::uint8_t(res.rejected);
        const double glen = res.gradient.length();
        if (glen > 0.0) st.normal[i] = res.gradient * (outside / glen);

        // Desired radius from the curvature (paper, section 4), probed at the particle's reach
        // (settings.probeReach) and bounded by the feature radius (featureCap). The estimate (8
        // gradient probes) is refreshed when the particle moved a tenth of a voxel since the
        // last one or its reach changed by a tenth: near equilibrium neither changes and the
        // estimate would not either. On a level set (|grad F| = 1 but at kinks) a probe beyond
        // epsilon whose gradient is under half the particle's is not used: it straddles a kink
        // of the field (the medial plane of a union, where the stencil averages two opposite
        // gradients), not a bend of this sheet. A fog's gradient varies with the density's
        // profile: no such test.
        // Once this run's births and deaths have stopped (populationSettle, populationDeadline;
        // not in a run started with a fixed population) the estimates are kept, a child born
        // just before with its parent's: the reach follows sigma-hat and the estimate follows
        // the reach, and without births to hold the radii down that loop runs away where the
        // particles are far apart for their curvature: in a thin neck at a coarse scale
        // sigma-hat grows and the particles drain out of the neck until the mesh comes apart.
        // A kept estimate is still refreshed once the reach has fallen below nine tenths of the
        // one it was probed at: a far probe can cross a kink (the medial plane of a union) and
        // read a small saddle there, and kept, it would hold sigma-hat far below the
        // neighbours' although the particle no longer probes that far. Only a shrinking reach
        // refreshes: the loop above cannot grow.
        const double reach = std::max(mS.epsilon, mS.probeReach * st.sigmaHat[i] / vox);
        const bool refresh = !keepEstimates || !(st.curvatureReach[i] > 0.0) ||
                             reach < 0.9 * st.curvatureReach[i];
        if (glen > 0.0 && refresh
            && ((res.position - st.curvaturePos[i]).lengthSqr() > 0.01 * vox * vox
                || std::abs(reach - st.curvatureReach[i]) > 0.1 * st.curvatureReach[i])) {
            estimateAt(i, sampler, res.position, res.gradient, reach);
        }
        const double h0 = st.sigmaHat[i];
        // At a saddle the smoothed target is bounded by the particle's own feature radius again
        // (featureCap): the mean of the neighbours' targets can exceed it, and the rim of a
        // hole or a neck then gets too few particles to stay open. On a cap (one-signed turns)
        // the smoothing is left to widen the bound: a bump next to gentler parts coarsens with
        // them, which changes no topology (a small closed component has the same bound all
        // round, so its mean is the bound), while bounding caps too would keep many more
        // vertices than coarse scales ask for.
        const double target = particleTarget(i, mTarget, mS.scale);
        const double h1 = relaxDesiredRadius(h0, target * vox, mS.minDesiredRadius * vox,
                                             mS.radiusStep);
        st.sigmaHat[i] = h1;
        st.dSigmaHat[i] = std::abs(h1 - h0) / std::max(h0, vox);
    });
    // Both counts in one pass: the accepted steps (at most one per particle, so under 2^32) in
    // the low 32 bits, the rejected trials in the high ones.
    const std::uint64_t steps = countSlots([&](std::size_t i) {
        return std::uint64_t(st.accepted[i]) | (std::uint64_t(st.rejected[i]) << 32);
    });
    mStats.particleSteps += steps & 0xffffffffu;
    mStats.rejectedSteps += steps >> 32;
    mStats.secondsMotion += since(t0);
}

void System::population(std::uint64_t iteration)
{
    const auto t0 = Clock::now();
    State& st = mState;
    const std::size_t n = st.size();
    // Decide per particle from its own state (parallel, deterministic), then thin the deaths so
    // that no two neighbors die together (population.h).
    std::vector<std::uint8_t>& candidate = mCandidate;
    std::vector<double>& draw = mDraw;
    candidate.assign(n, 0);
    draw.assign(n, 1.0);
    forEachLeaf([&](std::uint32_t i, Field::Sampler&, WebScratch&) {
        Fate f = st.lost[i] ? Fate::Die
               : decideFate(st.id[i], iteration, st.nearEq[i] != 0, st.sigma[i], st.sigmaHat[i],
                            st.energy[i], mS);
        // A particle without neighbors is the only one covering its region: it never dies.
        if (f == Fate::Die && !st.lost[i] && st.web.count[i] == 0) f = Fate::Live;
        st.fate[i] = std::uint8_t(f);
        if (f == Fate::Die && !st.lost[i]) {
            candidate[i] = 1;
            draw[i] = deathDraw(st.id[i], iteration);
        }
    });
    forEachLeaf([&](std::uint32_t i, Field::Sampler&, WebScratch&) {
        if (candidate[i] && !winsDeathRound(i, st.web.list(i), st.web.count[i], candidate.data(),
                                            draw.data()))
            st.fate[i] = std::uint8_t(Fate::Live);
    });
    applyFates(iteration);
    mStats.secondsPopulation += since(t0);
}

std::size_t System::applyFates(std::uint64_t iteration)
{
    State& st = mState;
    const std::size_t n = st.size();
    std::size_t deaths = 0, births = 0;
    for (std::size_t i = 0; i < n; ++i) {
        deaths += st.fate[i] == std::uint8_t(Fate::Die);
        births += st.fate[i] == std::uint8_t(Fate::Split);
    }
    if (deaths == 0 && births == 0) return 0;

    // Survivors keep their order, children are appended in their parents' order with new ids.
    // The survivors move down in place, the arrays in parallel (State::compact).
    Field::Sampler& sampler = mSamplers.local();   // its cache changes no result (field.h)
    std::vector<std::uint32_t>& remap = mRemap;
    std::vector<std::uint32_t>& keep = mKeep;
    remap.resize(n);
    keep.clear();
    std::size_t firstMoved = n;
    for (std::size_t i = 0; i < n; ++i) {
        if (st.fate[i] == std::uint8_t(Fate::Die)) {
            remap[i] = ~0u;
            firstMoved = std::min(firstMoved, keep.size());
            continue;
        }
        remap[i] = std::uint32_t(keep.size());
        keep.push_back(std::uint32_t(i));
    }
    st.arrays.compact(keep, firstMoved);
    std::size_t m = keep.size();
    const std::size_t survivors = m;
    // Old slot -> fate is still needed for the splits: st.fate was compacted with the rest, and
    // fate[remap[i]] is particle i's own fate.
    if (births > 0) st.resize(survivors + births);
    std::vector<std::uint32_t>& parentOf = mParentOf;
    std::vector<std::pair<std::uint32_t, std::uint32_t>>& children = mChildren;
    parentOf.clear();
    children.clear();
    for (std::size_t i = 0; i < n && births > 0; ++i) {
        const std::uint32_t parent = remap[i];
        if (parent == ~0u || st.fate[parent] != std::uint8_t(Fate::Split)) continue;
        // Fission (W&H): two particles of radius sigma / sqrt(2); the child is placed a little
        // away from the parent along a tangent direction drawn from the hash.
        const double sigmaChild = st.sigma[parent] * kSqrtHalf;
        const Vec3d dir = fissionDirection(st.id[parent], iteration, st.normal[parent]);
        Vec3d where;
        double F = 0.0;
        Vec3d g(0.0);
        bool placed = false;
        for (double sign : {1.0, -1.0}) {
            where = st.pos[parent] + dir * (sign * 0.5 * sigmaChild);
            if (sampler.sample(where, F, g) && g.lengthSqr() > 0.0) { placed = true; break; }
        }
        if (!placed) { st.sigma[parent] = sigmaChild; continue; }   // no room: the parent only shrinks
        st.arrays.copy(parent, m);   // the parent as it was (its sigma is set below)
        st.sigma[parent] = sigmaChild;
        st.pos[m] = where;
        st.F[m] = F;
        st.grad[m] = g;
        st.normal[m] = outwardNormal(g, mField.outsideSign());
        st.sigma[m] = sigmaChild;
        st.nearEq[m] = 0;
        st.id[m] = mNextId++;
        parentOf.push_back(std::uint32_t(i));
        children.emplace_back(std::uint32_t(i), std::uint32_t(m));
        ++m;
    }
    st.resize(m);
    births = parentOf.size();

    // Web: drop the dead, renumber; a child starts with its parent's list plus the parent,
    // and the parent gets the child. The lists are written before they are read: the buffers
    // of the spare web are reused without clearing them.
    NeighborWeb web = std::move(st.nextWeb);
    web.resizeUninitialized(m);
    renumberLists(st.web, keep, survivors, remap, web);
    const std::size_t firstChild = m - births;
    for (std::size_t c = 0; c < births; ++c) {
        const std::uint32_t child = std::uint32_t(firstChild + c);
        const std::uint32_t parent = remap[parentOf[c]];
        std::uint32_t* dst = web.list(child);
        int count = web.count[parent];
        std::copy(web.list(parent), web.list(parent) + count, dst);
        if (count == kMaxNeighbors) --count;
        dst[count++] = parent;
        web.count[child] = std::uint8_t(count);
        std::uint32_t* plist = web.list(parent);
        int pc = web.count[parent];
        if (pc == kMaxNeighbors) --pc;
        plist[pc++] = child;
        web.count[parent] = std::uint8_t(pc);
    }
    st.nextWeb = std::move(st.web);
    st.nextWeb.resizeUninitialized(m);
    st.web = std::move(web);
    mBins.renumber(remap, children);
    cutPieces();
    mStats.births += births;
    mStats.deaths += deaths;
    mLastChanges = births + deaths;
    return births + deaths;
}

long System::adjustPopulation(long change)
{
    // Deterministic births (change > 0) at the particles whose repulsion radius is largest
    // relative to their desired radius (the sparsest, the next to split) or deaths (change < 0)
    // at the smallest ratio (the most crowded, the next to die): the natural population's own
    // choice (population.h), without its thresholds. Deaths take the particles whose target the
    // feature bound holds down (featureCap: holes, necks, small bumps) only when no other is
    // left: a budget far below the count the bound keeps would otherwise thin a small feature
    // to a few particles at their largest radius, far apart with normals far apart, where no
    // flip or removal of the quality repair passes; flat and gently curved parts, thinned
    // first, triangulate well at any spacing. Per pass no two web neighbours change;
    // passes repeat on the updated web until the change is made or no candidate is left. Order:
    // the ratio, ties by id: the same at any thread count.
    const auto t0 = Clock::now();
    State& st = mState;
    const bool grow = change > 0;
    long left = std::labs(change);
    long done = 0;
    for (int pass = 0; pass < 16 && left > 0 && st.size() > 0; ++pass) {
        const std::size_t n = st.size();
        std::vector<std::uint32_t> order;
        order.reserve(n);
        for (std::size_t i = 0; i < n; ++i) {
            if (st.lost[i] || st.web.count[i] == 0) continue;   // a lone particle stays as it is
            order.push_back(std::uint32_t(i));
        }
        auto ratio = [&](std::uint32_t i) { return st.sigma[i] / st.sigmaHat[i]; };
        auto bounded = [&](std::uint32_t i) {
            return featureBounded(st.curvatureC[i], st.curvatureR[i]);
        };
        std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
            if (!grow && bounded(a) != bounded(b)) return bounded(b);
            const double ra = ratio(a), rb = ratio(b);
            if (ra != rb) return grow ? ra > rb : ra < rb;
            return st.id[a] < st.id[b];
        });
        std::vector<std::uint8_t> blocked(n, 0);
        std::fill(st.fate.begin(), st.fate.end(), std::uint8_t(Fate::Live));
        long picked = 0;
        for (const std::uint32_t i : order) {
            if (picked >= left) break;
            if (blocked[i]) continue;
            st.fate[i] = std::uint8_t(grow ? Fate::Split : Fate::Die);
            blocked[i] = 1;
            const std::uint32_t* list = st.web.list(i);
            for (int k = 0; k < st.web.count[i]; ++k) blocked[list[k]] = 1;
            ++picked;
        }
        if (picked == 0) break;
        // Hash draws (fission directions) of a forced pass: an iteration number that the
        // loop of run() never uses.
        const std::uint64_t drawIteration =
            (std::uint64_t(1) << 40) + 16 * mIteration + std::uint64_t(pass);
        const std::size_t before = st.size();
        applyFates(drawIteration);
        const long made = grow ? long(st.size()) - long(before) : long(before) - long(st.size());
        if (made <= 0) break;
        left -= made;
        done += made;
    }
    mStats.secondsPopulation += since(t0);
    return grow ? done : -done;
}

void System::run(const Progress& progress, const RunLimits& limits)
{
    State& st = mState;
    int quiet = 0;
    mPopulationQuiet = 0;
    mCounts.clear();
    // Every run starts with births and deaths allowed, unless the population is fixed.
    mPopulationSettled = limits.fixedPopulation;
    mStats.stopReason = "iteration cap";
    const int maxIterations = limits.maxIterations > 0 ? limits.maxIterations : mS.maxIterations;
    const int settle = limits.populationSettle >= 0 ? limits.populationSettle : mS.populationSettle;
    // Births and deaths stop at this iteration at the latest (settings.populationDeadline).
    const int deadline = mS.populationDeadline < 1.0
                             ? int(std::ceil(mS.populationDeadline * double(mS.maxIterations)))
                             : std::numeric_limits<int>::max();
    for (int it = 0; it < maxIterations; ++it) {
        // Polled between the phases too: one iteration over all the seeds is long.
        const double done = double(it) / double(std::max(1, maxIterations));
        poll(progress, "particles", done);
        mLastChanges = 0;
        if (it >= deadline) mPopulationSettled = true;
        // Split or kill particles; not in the very first iteration, which has no forces yet.
        // Once the population has settled (settings.populationSettle, populationDeadline) it
        // stays as it is.
        if (mIteration > 0 && !mPopulationSettled) population(mIteration);
        ++mIteration;
        if (st.size() == 0) { mStats.stopReason = "all particles died"; break; }
        updateBins(false);                                     // adjust bin size
        poll(progress, "particles", done);
        webAndForces(true);                                    // web connections, repulsion
        poll(progress, "particles", done);
        // Curvature estimates are kept once this run has settled its population itself.
        motion(mPopulationSettled && !limits.fixedPopulation);  // radii, velocities, positions
        ++mStats.iterations;

        // Paper, section 5: equilibrium when the changes in radii, positions and population are
        // all small: the RMS displacement (rmsMotion), and the 90th percentile of
        // the relative changes of the radii. A handful of particles in a region where sigma-hat
        // varies sharply (a kink of the field) keep splitting and dying, and must not hold the
        // thousands of others hostage.
        const double count = double(st.size());
        const double motionRms = rmsMotion();
        // Once births and deaths have stopped (a fixed population, or one that has settled)
        // sigma-hat steers nothing (it only decides births and deaths): its changes do not
        // count. Near creases the web's harmonic mean of a few tiny and many large radii moves
        // by a tenth whenever a neighbour enters or leaves the web's range, and a tenth of the
        // particles' sigma-hat never stops changing.
        const bool still = double(mLastChanges) <= mS.populationTolerance * count &&
                           motionRms < mS.positionTolerance &&
                           percentile90Below(st.size(), countSlots([&](std::size_t i) {
                               return st.dSigma[i] < mS.radiusTolerance; }), mS.radiusTolerance) &&
                           (limits.fixedPopulation || mPopulationSettled ||
                            percentile90Below(st.size(), countSlots([&](std::size_t i) {
                                return st.dSigmaHat[i] < mS.radiusTolerance; }), mS.radiusTolerance));
        quiet = still ? quiet + 1 : 0;
        if (settle > 0 && !mPopulationSettled) {
            const bool calm = double(mLastChanges) <= mS.populationTolerance * count;
            mPopulationQuiet = calm ? mPopulationQuiet + 1 : 0;
            // Or the count has stopped moving: over the last 2 * populationSettle iterations it
            // changed by at most populationTolerance * count, whatever the births and deaths in
            // between. At coarse scales about 1% of the particles split or die every iteration
            // around a steady count (the estimates move with the particles, and the targets
            // with them); that churn is no calmer after hundreds of iterations, and only
            // populationDeadline would stop it.
            mCounts.push_back(st.size());
            const std::size_t window = 2 * std::size_t(settle);
            const bool steady =
                mCounts.size() > window &&
                std::abs(count - double(mCounts[mCounts.size() - 1 - window])) <= mS.populationTolerance * count;
            mPopulationSettled = mPopulationQuiet >= settle || steady;
        }
        mPhi += mS.phiIncrement;                               // phi(t) incremented every step
        if (quiet >= mS.quietIterations) { mStats.stopReason = "equilibrium"; break; }
    }
    mStats.finalPhi = mPhi;
    mStats.finalCount = st.size();
    poll(progress, "particles", 1.0);
}

double System::predictCount(double scale) const
{
    // Each particle covers an area about proportional to its desired radius squared: at the new
    // scale its share holds (target now / target then)^2 particles. Both targets as the next
    // iteration would set them (particleTarget, at least minDesiredRadius), from the current
    // curvature estimates: those that longer probes would give at a coarser scale are not
    // foreseen. Summed in slot order: deterministic.
    std::vector<double> now, then, inv, next;
    if (mS.targetSmoothing > 0) {
        smoothTargets(mS.scale, now, inv, next);
        smoothTargets(scale, then, inv, next);
    }
    const double minimum = mS.minDesiredRadius;
    double sum = 0.0;
    for (std::size_t i = 0; i < mState.size(); ++i) {
        const double ratio = std::max(particleTarget(i, now, mS.scale), minimum) /
                             std::max(particleTarget(i, then, scale), minimum);
        sum += ratio * ratio;
    }
    return sum;
}

void System::setScale(double scale)
{
    // The estimates are stored unscaled: the targets (desiredFromCurvature) follow the new
    // scale, the desired radii relax toward them in the next run, and the population follows by
    // births and deaths (paper, section 8: "the system starts from the current particle
    // configuration").
    mS.scale = scale;
    // A new run of the paper's loop: phi(t) starts again, so the steps are not held at the
    // small stability limit that the grown feedback term imposed at the end of the last run.
    mPhi = mS.phiStart;
}

Particles System::output()
{
    State& st = mState;
    const std::size_t n = st.size();
    Particles out;
    if (n == 0) return out;
    // The final web, from the final positions; the bins rebuilt there, so the particles come out
    // in the bins' spatial order (leaf by leaf, bin by bin).
    updateBins(true);
    webAndForces(false);
    out.positions = st.pos;
    out.normals = st.normal;
    out.radius = st.sigma;
    out.desiredRadius = st.sigmaHat;
    out.curvature.resize(n);
    for (std::size_t i = 0; i < n; ++i)
        out.curvature[i] = desiredFromCurvature(st.curvatureC[i], st.curvatureR[i]);
    out.onBoundary = st.onBoundary;
    out.neighbors.resize(n);
    const WebInput in{st.pos.data(), st.normal.data(), st.sigma.data(), 0.0, mS.webRange, 0.0};
    for (std::size_t i = 0; i < n; ++i) {
        const std::uint32_t* list = st.web.list(i);
        auto& dst = out.neighbors[i];
        for (int k = 0; k < st.web.count[i]; ++k) {
            const std::uint32_t j = list[k];
            if (inWebRange(in, std::uint32_t(i), j, (st.pos[i] - st.pos[j]).lengthSqr()))
                dst.push_back(j);
        }
    }
    return out;
}

} // namespace

struct ParticleSystem::Impl
{
    Impl(const Field& field, const ParticleSettings& settings)
        : field(field), settings(settings),
          arena(settings.threads > 0 ? settings.threads : tbb::task_arena::automatic)
    {}

    /// A new System at the current settings, seeded (the constructor and restart()).
    void start(const Seeds& seeds, const Progress& progress)
    {
        system.emplace(field, settings, stats);
        timed([&] { system->init(seeds, progress); });
        stats.finalCount = system->size();
    }

    template<typename F> void timed(const F& body)
    {
        const auto t0 = Clock::now();
        arena.execute(body);
        stats.secondsTotal += since(t0);
    }

    const Field& field;
    ParticleSettings settings;   // the scale of the last restart()
    ParticleStats stats;
    tbb::task_arena arena;
    std::optional<System> system;   // replaced by restart()
};

ParticleSystem::ParticleSystem(const Field& field, const Seeds& seeds,
                               const ParticleSettings& settings, const Progress& progress)
{
    settings.validate(field);
    mImpl = std::make_unique<Impl>(field, settings);
    mImpl->start(seeds, progress);
    if (seeds.positions.empty()) mImpl->stats.stopReason = "no seeds";
}

ParticleSystem::~ParticleSystem() = default;

void ParticleSystem::run(const Progress& progress, const RunLimits& limits)
{
    if (mImpl->system->size() == 0) return;
    mImpl->timed([&] { mImpl->system->run(progress, limits); });
}

namespace {
void checkScale(double scale)
{
    if (!(scale > 0.0) || !std::isfinite(scale))
        throw Error(Error::Kind::InvalidSetting, "ParticleSettings::scale must be a positive number");
}
} // namespace

void ParticleSystem::setScale(double scale)
{
    checkScale(scale);
    mImpl->system->setScale(scale);
}

void ParticleSystem::restart(const Seeds& seeds, double scale, const Progress& progress)
{
    checkScale(scale);
    mImpl->settings.scale = scale;
    mImpl->start(seeds, progress);
}

long ParticleSystem::adjustPopulation(long change)
{
    long made = 0;
    if (change == 0 || mImpl->system->size() == 0) return 0;
    mImpl->timed([&] { made = mImpl->system->adjustPopulation(change); });
    mImpl->stats.finalCount = mImpl->system->size();
    return made;
}

std::size_t ParticleSystem::size() const { return mImpl->system->size(); }

double ParticleSystem::predictCount(double scale) const
{
    if (!(scale > 0.0 && std::isfinite(scale)))
        throw Error(Error::Kind::InvalidSetting, "ParticleSystem::predictCount: the scale must be a positive finite number");
    double count = 0.0;
    mImpl->arena.execute([&] { count = mImpl->system->predictCount(scale); });
    return count;
}

double ParticleSystem::seedCountMeasure(const Field& field, const Seeds& seeds,
                                        const ParticleSettings& settings, std::size_t stride)
{
    settings.validate(field);
    if (stride == 0) throw Error(Error::Kind::InvalidSetting, "ParticleSystem::seedCountMeasure: the stride must be positive");
    Impl impl(field, settings);
    double measure = 0.0;
    impl.arena.execute([&] {
        const System system(field, settings, impl.stats);
        measure = system.seedCountMeasure(seeds, stride);
    });
    return measure;
}

const ParticleStats& ParticleSystem::stats() const { return mImpl->stats; }

Particles ParticleSystem::particles()
{
    Particles out;
    mImpl->timed([&] { out = mImpl->system->output(); });
    return out;
}

Particles runParticleSystem(const Field& field, const Seeds& seeds, const ParticleSettings& settings,
                            ParticleStats* stats, const Progress& progress)
{
    ParticleSystem system(field, seeds, settings, progress);
    system.run(progress);
    Particles out = system.particles();
    if (stats) *stats = system.stats();
    return out;
}

} // namespace vpi
