// vertex_budget.h — a mesh with a given number of vertices, by the level of detail of the
// particle system (paper, section 8).
//
// The scale factor sets the density (particle_settings.h): the vertex count falls roughly as
// scale^-k with k about 2. meshToBudget() runs the particle system, triangulates, and while the
// mesh's vertex count is more than the tolerance away from the target:
//   - far from it (more than fineTuneRange), changes the scale and lets the EXISTING particles
//     redistribute (ParticleSystem::setScale + run: births and deaths, paper section 8), for at
//     most roundIterations iterations; where that fails (the mesh lost the first round's
//     topology or leaves particles out, VertexBudget::restartLeftOut) the round starts again
//     from the seeds at that scale. The first new scale is the particles' own prediction
//     (ParticleSystem::predictCount: each particle's area over its desired radius at the new
//     scale, feature bound included; at most a factor of 4 in scale, and no nearer than 1.25
//     times the count's predicted floor), and the round there fine-tunes however far it landed
//     (it restarts only for a lost topology: the fine-tuning relaxes the left-out particles);
//     a later one comes from nextScale(): until a round with too many and one with too few
//     vertices bracket the target, a power law through the last two rounds (k = 2 after the
//     first, each change at most a factor of 4 in count); then log-log interpolation inside
//     the bracket, which shrinks every round;
//   - close to it, fine-tunes: the population is moved by (target - vertices) with deterministic
//     births at the sparsest particles or deaths at the most crowded ones (largest / smallest
//     sigma / sigma-hat, ParticleSystem::adjustPopulation), in steps of at most fineTuneStep of
//     the count with fineTuneRelax iterations between them, and the positions and radii then
//     relax at that fixed population (RunLimits::fixedPopulation) to equilibrium. The scale is
//     kept;
//   - at the count's floor (floorExponent: a coarser scale no longer lowers it), fine-tunes
//     likewise however far the target, in every later round. A fine-tuning whose mesh lost the
//     first round's topology is followed by a round at the same scale with births and deaths
//     (the population regrows), then a fine-tuning from there. When that round is the one the
//     lost fine-tuning started from (same count, or restarted from the seeds both times), the
//     loss would only repeat, and when it would have to start again from the seeds (the lost
//     state leaves holes), a run from the seeds costs more than the bisection: the search
//     bisects the count instead, except after a first loss whose cut the radii could have
//     covered (at most maxRadiusRatio^2): then it goes on from that fine-tuning's start to the
//     scale search, where a coarser scale can go lower. Each fine-tuning aims
//     halfway (in log) between the last count that kept the topology and the largest lost one,
//     after a loss starting again from the kept round's particles, and counts as lost when its
//     smallest angle falls under 20 degrees (the first round's being above); it stops once the
//     two counts are within the tolerance.
// Why not the scale alone: the count at a given scale is a staircase with wide steps (a particle
// splits when sigma exceeds sigma-hat but dies only below delta = 0.7 sigma-hat, so a whole
// range of populations is stable at one scale), and at coarse scales the rounds do not settle
// at all (births and deaths go on at every iteration), so the count is noisy: a search by the
// scale alone steps over the budget or goes on to scales where the mesh falls apart.
// Fine-tuning sets the count.
// The first round (at the caller's scale, or with coarseStart at the scale the seeds predict
// for the target on a large surface far above it) gives the reference topology: a coarser
// round whose mesh has other components, genus or borders (a surface too thin for the particle
// size: a thin ring can close up), or that fails the output contract the
// first round met (a thin part cut off), is not returned while some round kept both, and
// BudgetRound::topologyKept says which rounds did.
// Deterministic: the same input gives the same rounds at any thread count.
#pragma once

#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/mesh.h"
#include "vdb_particle_iso/particle_system.h"
#include "vdb_particle_iso/particles.h"
#include "vdb_particle_iso/progress.h"
#include "vdb_particle_iso/seeding.h"
#include "vdb_particle_iso/triangulate.h"

#include <cstddef>
#include <string>
#include <vector>

namespace vpi {

struct VertexBudget
{
    std::size_t target = 0;      ///< wanted vertex count (> 0)
    double tolerance = 0.05;     ///< accepted relative distance |V - target| / target
    int maxAdjustments = 12;     ///< scale changes after the first round
    /// Fine-tuning (planFineTune): once a round is within this relative distance of the target,
    /// the next round sets the population directly instead of only changing the scale.
    double fineTuneRange = 0.2;
    /// Largest population change of one fine-tuning step (share of the count), and the
    /// iterations at the fixed population between two steps.
    double fineTuneStep = 0.05;
    int fineTuneRelax = 10;
    /// Iteration cap of every round after the first (the free run keeps maxIterations).
    int roundIterations = 150;
    /// A round at a new scale whose mesh lost the first round's topology or leaves out more
    /// than this share of the particles starts again from the seeds at that scale (a fresh run,
    /// up to maxIterations) instead. The redistribution can fail on large jumps of the scale:
    /// deaths outrun the growth of the survivors' radii, and the particles left alone in the
    /// holes, their radius at the cap (maxRadiusRatio) with too little energy to split (W&H's
    /// fission test), keep them open, with most particles in no triangle. A fresh run at that
    /// scale does not leave such holes.
    double restartLeftOut = 0.01;
    /// A floor of the count: when a round at a coarser scale than the last (both with too many
    /// vertices) lowered the count by less than scale^-floorExponent (the free count falls about
    /// as scale^-2), the next round fine-tunes to the target whatever the distance. The feature
    /// bound (ParticleSettings::featureCap) keeps particles around every hole, neck and small
    /// component at any scale, so a coarse budget meets a count that coarser scales no longer
    /// lower; a search by the scale alone would go on to ever coarser scales and miss it.
    double floorExponent = 0.5;
    /// A coarse first round: when the seeds predict (ParticleSystem::seedCountMeasure) that the
    /// caller's scale would give more than target / coarseStart vertices, the first round is at
    /// the scale they predict for the target instead, or at the coarsest one toward it down to
    /// which their count still falls at least as scale^-1.75 (no feature bound holding much of
    /// the surface), and the search goes on from there; a first round that fails the output
    /// contract starts the search again at the caller's scale. Only from 50,000 seeds on. The
    /// full-detail round it saves is most of a large budget's time. 0: always at the caller's
    /// scale.
    double coarseStart = 0.75;
};

/// One run of the particle system and the triangulation at one scale.
struct BudgetRound
{
    double scale = 0.0;
    std::size_t vertices = 0;    ///< the mesh's vertex count (vertices of some triangle)
    int iterations = 0;          ///< particle-system iterations of this round
    std::string stopReason;      ///< of this round's particle run
    long populationChange = 0;   ///< forced births (> 0) or deaths (< 0) before the run
    /// The mesh has the first round's topology (per component: closed, genus, boundary loops)
    /// and, when the first round's mesh met the output contract (self_check.h), meets it too.
    /// A round that lost either is returned only when no round kept them.
    bool topologyKept = true;
    /// The redistribution failed (VertexBudget::restartLeftOut) and the round started again from
    /// the seeds.
    bool restarted = false;
    double seconds = 0.0;        ///< particles + triangulation of this round
};

struct BudgetStats
{
    std::size_t target = 0;
    std::vector<BudgetRound> rounds;   ///< rounds.size() - 1 adjustments were made
    int chosenRound = 0;               ///< the round whose mesh is returned: the closest
    bool reached = false;              ///< the chosen round is within the tolerance
    int adjustments() const { return rounds.empty() ? 0 : int(rounds.size()) - 1; }
};

/// @throw vpi::Error (InvalidSetting) naming the member for a zero target, a tolerance outside
///        (0, 1) or a negative maxAdjustments.
void validate(const VertexBudget& budget);

bool withinBudget(std::size_t vertices, const VertexBudget& budget);

/// The scale for the next round from the rounds so far (at least one): see the header comment.
double nextScale(const std::vector<BudgetRound>& rounds, const VertexBudget& budget);

struct BudgetResult
{
    Particles particles;
    /// Without unreferenced vertices: vertex k is particle particleOfVertex[k].
    TriangleMesh mesh;
    std::vector<std::uint32_t> particleOfVertex;
    TriangulationStats triangulationStats;   ///< of the last round
    ParticleStats particleStats;             ///< the particle system's, over all rounds
    BudgetStats budget;
};

/// Run a particle system on @a seeds of @a field (first round at particles.scale, with the
/// limits @a firstRound: a warm start's) and triangulate, adjusting the scale until the mesh's
/// vertex count is within the budget, the adjustments are used up, or the next scale would
/// differ by less than 0.1%. Returns the mesh of the round closest to the target
/// (budget.reached false when even that one misses).
/// @throw vpi::Error (InvalidSetting) for bad settings; (Cancelled) from @a progress.
BudgetResult meshToBudget(const Field& field, const Seeds& seeds, const ParticleSettings& particles,
                          const TriangulationSettings& triangulation, const VertexBudget& budget,
                          const Progress& progress = {}, const RunLimits& firstRound = {});

} // namespace vpi
