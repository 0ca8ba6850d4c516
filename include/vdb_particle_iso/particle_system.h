// particle_system.h — the particle system of Crossno & Angel 1997 (sections 3-5): from the
// seeds to a curvature-adaptive, evenly packed set of particles on the isosurface.
//
// The loop of the paper's pseudo-code, one iteration:
//   split or kill particles (population.h; decided per particle, applied in id order)
//   rebuild the bins if needed (neighbor_web.h; a PointDataGrid whose voxels are the bins)
//   update web connections + compute repulsion forces (neighbor_web.h, repulsion.h)
//   adjust repulsion radii (population.h, W&H eq. 10)
//   calculate velocities, update positions (integrator.h, one Cash-Karp step per particle)
//   update desired repulsion radii (curvature.h + population.h)
// until equilibrium (no birth or death, and positions and radii changing less than the
// thresholds, for ParticleSettings::quietIterations iterations in a row) or the iteration cap.
//
// Parallelism: every per-particle stage runs in TBB tasks over the VDB leaves of the point grid;
// a particle only writes its own state and reads the others' state of the previous stage, so the
// result is bit-identical for any thread count.
//
// Input: the field and its seeds (seeding.h). Output: vpi::Particles (particles.h): world
// positions, outward normals, sigma and sigma-hat in world units, the curvature's target of
// sigma-hat (scale (ln r - 1), at most featureCap times the feature radius) in voxels, the
// boundary flag, and the final neighbor web recomputed at the final positions
// (same sheet, distance under ParticleSettings::webRange * max(sigma_i, sigma_j) — 3 by
// default, the paper's 2 is too tight, see particle_settings.h — nearest first, ties by id).
//
// @throw vpi::Error (InvalidSetting) for bad settings (ParticleSettings::validate(field)),
//        vpi::Error (Cancelled) when @a progress returns false (polled once per iteration).
#pragma once

#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/particle_settings.h"
#include "vdb_particle_iso/particles.h"
#include "vdb_particle_iso/progress.h"
#include "vdb_particle_iso/seeding.h"

#include <cstdint>
#include <memory>
#include <string>

namespace vpi {

/// Counters and times; for a ParticleSystem that ran several times they add up over the runs,
/// except stopReason, finalPhi and finalCount, which are those of the last run.
struct ParticleStats
{
    int iterations = 0;                ///< iterations run
    std::uint64_t births = 0;          ///< splits
    std::uint64_t deaths = 0;
    std::size_t initialCount = 0;      ///< seeds
    std::size_t finalCount = 0;
    std::uint64_t particleSteps = 0;   ///< accepted solver steps (one particle, one step)
    std::uint64_t rejectedSteps = 0;
    std::uint64_t binRebuilds = 0;
    std::string stopReason;            ///< "equilibrium", "iteration cap", "no seeds"
    double finalPhi = 0.0;
    // wall-clock seconds per phase
    double secondsPopulation = 0.0;    ///< split and kill, compaction
    double secondsBins = 0.0;          ///< PointDataGrid rebuilds
    double secondsWebForces = 0.0;     ///< web update and repulsion
    double secondsMotion = 0.0;        ///< radii, Cash-Karp steps, curvature, desired radii
    double secondsTotal = 0.0;
};

/// Limits of one ParticleSystem::run() (the vertex budget's rounds, vertex_budget.h).
struct RunLimits
{
    int maxIterations = 0;          ///< 0: ParticleSettings::maxIterations
    bool fixedPopulation = false;   ///< no births or deaths: only positions and radii relax
    int populationSettle = -1;      ///< -1: ParticleSettings::populationSettle
};

/// The particle system as an object that can run more than once: after a run, setScale() changes
/// the level of detail and the next run() redistributes the existing particles to the new density
/// (paper, section 8), instead of starting again from the seeds. Holds a reference to @a field,
/// which must outlive it. Work runs in a TBB arena of ParticleSettings::threads threads.
class ParticleSystem
{
public:
    /// Seeds the system: a Poisson-disk subset of @a seeds at their desired radii
    /// (ParticleSettings::settleSpacing; all of them at initialRadius for 0, and all of them with
    /// their own radii when the seeds carry radii).
    /// @throw vpi::Error (InvalidSetting) for bad settings (ParticleSettings::validate(field));
    ///        (Cancelled) when @a progress returns false.
    ParticleSystem(const Field& field, const Seeds& seeds, const ParticleSettings& settings = {},
                   const Progress& progress = {});
    ~ParticleSystem();
    ParticleSystem(const ParticleSystem&) = delete;
    ParticleSystem& operator=(const ParticleSystem&) = delete;

    /// Iterate until equilibrium or ParticleSettings::maxIterations (limits.maxIterations) more
    /// iterations.
    /// @throw vpi::Error (Cancelled) when @a progress returns false (polled between the phases of
    ///        every iteration).
    void run(const Progress& progress = {}, const RunLimits& limits = RunLimits{});
    /// New global scale factor for the next run(): the curvature targets are recomputed, the
    /// desired radii relax toward them, births and deaths follow; phi(t) restarts at phiStart.
    /// @throw vpi::Error (InvalidSetting) when @a scale is not a positive finite number.
    void setScale(double scale);
    /// Start again from @a seeds at @a scale, as a new ParticleSystem would (the same particles,
    /// bit for bit, after the same runs), for when the redistribution of setScale() fails (the
    /// vertex budget's rounds, vertex_budget.h). stats() keep adding up over both.
    /// @throw vpi::Error (InvalidSetting) when @a scale is not a positive finite number;
    ///        (Cancelled) when @a progress returns false.
    void restart(const Seeds& seeds, double scale, const Progress& progress = {});

    /// Deterministic population change for fine-tuning a budget (paper, section 8): @a change > 0
    /// splits that many particles, those with the largest sigma / sigma-hat (the sparsest), < 0
    /// kills those with the smallest (the most crowded), those whose desired radius the feature
    /// bound holds down (ParticleSettings::featureCap) last; no two web neighbours in one pass,
    /// passes repeat until done or no candidate is left. The next run() settles the positions.
    /// Counted in the stats' births and deaths. Returns the change made.
    long adjustPopulation(long change);

    std::size_t size() const;
    /// The population the current particles predict for @a scale once they have redistributed:
    /// the sum over the particles of (desired radius at the current scale / at @a scale)^2,
    /// each target from the particle's current curvature estimate (featureCap and
    /// minDesiredRadius included, the smoothing left out). Equals size() at the current scale.
    /// @throw vpi::Error (InvalidSetting) when @a scale is not a positive finite number.
    double predictCount(double scale) const;
    /// What the settled start's seeds say of the count at @a settings' scale, before any run:
    /// the sum over every @a stride-th seed (times @a stride) of its share of the isosurface's
    /// area, a crossing edge's |n| / |n|_1 voxel^2, over the square of its first target of
    /// sigma-hat (voxels, as the settled start estimates it). At scale 1 level sets of real
    /// meshes settle at about 0.42 times it, whatever their resolution; the smoothing of the
    /// targets and the feature bound make coarse scales and small shapes vary more.
    /// @throw vpi::Error (InvalidSetting) for bad settings or a zero @a stride.
    static double seedCountMeasure(const Field& field, const Seeds& seeds,
                                   const ParticleSettings& settings, std::size_t stride = 1);
    const ParticleStats& stats() const;
    /// The current particles with their web recomputed at the current positions.
    Particles particles();

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

/// Run the particle system on @a field from @a seeds: ParticleSystem, run(), particles().
Particles runParticleSystem(const Field& field, const Seeds& seeds,
                            const ParticleSettings& settings = {}, ParticleStats* stats = nullptr,
                            const Progress& progress = {});

} // namespace vpi
