// The vertex budget (vertex_budget.h): the scale search on synthetic count laws, and the real
// thing on a level-set torus, where the existing particles redistribute after each scale change.
#include "vdb_particle_iso/vertex_budget.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/extract.h"
#include "vdb_particle_iso/mesh_analysis.h"
#include "vdb_particle_iso/seeding.h"
#include "vdb_particle_iso/self_check.h"

#include "samples/samples.h"

#include "scratch_dir.h"

#include <openvdb/openvdb.h>
#include <tbb/global_control.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>
#include <optional>
#include <string>

namespace {

vpi::BudgetRound round(double scale, std::size_t vertices)
{
    vpi::BudgetRound r;
    r.scale = scale;
    r.vertices = vertices;
    return r;
}

/// Runs nextScale() against a count law until the budget is met; returns the adjustments used,
/// or -1 when maxAdjustments did not suffice.
int search(const std::function<std::size_t(double)>& law, const vpi::VertexBudget& b, double s0)
{
    std::vector<vpi::BudgetRound> rounds{round(s0, law(s0))};
    while (!vpi::withinBudget(rounds.back().vertices, b)) {
        if (int(rounds.size()) - 1 >= b.maxAdjustments) return -1;
        const double s = vpi::nextScale(rounds, b);
        rounds.push_back(round(s, law(s)));
    }
    return int(rounds.size()) - 1;
}

TEST(VertexBudget, FirstAdjustmentAssumesTheSquareLaw)
{
    vpi::VertexBudget b;
    b.target = 250;
    // 1000 vertices at scale 1, a quarter wanted: twice the scale.
    EXPECT_NEAR(vpi::nextScale({round(1.0, 1000)}, b), 2.0, 1e-12);
    b.target = 4000;
    EXPECT_NEAR(vpi::nextScale({round(1.0, 1000)}, b), 0.5, 1e-12);
    // Never more than a factor 4 in count in one step.
    b.target = 10;
    EXPECT_NEAR(vpi::nextScale({round(1.0, 1000)}, b), 2.0, 1e-12);
}

TEST(VertexBudget, SecondAdjustmentFitsTheExponent)
{
    // count = 1000 s^-3: from (1, 1000) and (2, 125) the fit recovers k = 3 exactly.
    vpi::VertexBudget b;
    b.target = 100;   // not bracketed: both rounds have too many
    const double s = vpi::nextScale({round(1.0, 1000), round(2.0, 125)}, b);
    EXPECT_NEAR(s, std::pow(10.0, 1.0 / 3.0), 1e-9);
}

TEST(VertexBudget, InsideTheBracketTheNextScaleStaysInside)
{
    vpi::VertexBudget b;
    b.target = 300;
    const double s = vpi::nextScale({round(1.0, 1000), round(2.0, 100)}, b);
    EXPECT_GT(s, 1.0);
    EXPECT_LT(s, 2.0);
    // Log-log interpolation: t = ln(1000/300) / ln(10) = 0.523 of the way in log(scale).
    EXPECT_NEAR(s, std::pow(2.0, std::log(1000.0 / 300.0) / std::log(10.0)), 1e-9);
}

TEST(VertexBudget, ConvergesOnLawsThatAreNotPowerLaws)
{
    vpi::VertexBudget b;
    b.maxAdjustments = 12;
    // A steep floor (the desired radius hitting its minimum) and a plateau.
    const auto floorLaw = [](double s) {
        return std::size_t(9000.0 / (1.0 + 2.0 * std::pow(std::max(s - 0.3, 0.0) / 0.3, 2.5)));
    };
    const auto stepLaw = [](double s) { return std::size_t(2000.0 / (s * s) + (s < 0.8 ? 3000 : 0)); };
    for (std::size_t target : {200u, 1000u, 2500u, 5000u, 8000u}) {
        b.target = target;
        const int a = search(floorLaw, b, 1.0);
        EXPECT_GE(a, 0) << "floor law, target " << target;
        EXPECT_LE(a, 10) << "floor law, target " << target;
    }
    for (std::size_t target : {500u, 3000u, 6000u}) {
        b.target = target;
        EXPECT_GE(search(stepLaw, b, 1.0), 0) << "step law, target " << target;
    }
}

TEST(VertexBudget, BadBudgetsAreRefusedNamingTheSetting)
{
    vpi::VertexBudget b;
    b.target = 0;
    try {
        vpi::validate(b);
        FAIL() << "a zero target was accepted";
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidSetting);
        EXPECT_STREQ(e.what(), "VertexBudget::target must be a positive count");
    }
    b.target = 10;
    b.tolerance = 0.0;
    EXPECT_THROW(vpi::validate(b), vpi::Error);
}

vpi::ExtractResult extractTorus(std::optional<std::size_t> target, int threads = 0)
{
    vpi::initialize();
    std::optional<tbb::global_control> limit;
    if (threads > 0) limit.emplace(tbb::global_control::max_allowed_parallelism, threads);
    const vpi::Volume vol = vpi::makeVolume(vpi::samples::torus(14.0, 6.0), "torus");
    vpi::ExtractSettings s;
    s.targetVertices = target;
    return vpi::extractIsosurface(vol, s);
}

void printRounds(const vpi::ExtractResult& r)
{
    for (const vpi::BudgetRound& b : r.budget.rounds)
        std::cout << "  scale " << b.scale << ": " << b.vertices << " vertices, " << b.iterations
                  << " iterations (" << b.stopReason << "), population change "
                  << b.populationChange << (b.restarted ? ", restarted from the seeds" : "")
                  << (b.topologyKept ? "" : ", topology lost") << "\n";
}

/// @a grid meshed to @a target vertices (at @a isovalue when given), its rounds printed.
vpi::ExtractResult extractToBudget(openvdb::FloatGrid::Ptr grid, const std::string& name,
                                   std::size_t target, std::optional<double> isovalue = {})
{
    vpi::initialize();
    vpi::ExtractSettings s;
    s.targetVertices = target;
    s.isovalue = isovalue;
    vpi::ExtractResult r = vpi::extractIsosurface(vpi::makeVolume(grid, name), s);
    printRounds(r);
    return r;
}

TEST(VertexBudget, TorusReachesCoarserAndFinerBudgetsFromTheSameParticles)
{
    const vpi::ExtractResult free = extractTorus(std::nullopt);
    const std::size_t n = free.mesh.vertices.size();
    ASSERT_GT(n, 400u);
    ASSERT_EQ(free.budget.rounds.size(), 1u);
    for (const double share : {0.3, 1.6}) {
        const std::size_t target = std::size_t(share * double(n));
        const vpi::ExtractResult r = extractTorus(target);
        printRounds(r);
        ASSERT_TRUE(r.budget.reached) << "target " << target;
        const std::size_t v = r.mesh.vertices.size();
        EXPECT_LE(std::abs(double(v) - double(target)), 0.05 * double(target));
        EXPECT_GE(r.budget.adjustments(), 1);
        // The first round is the free run; the later ones continue from its particles: the
        // particle system's iterations add up over the rounds, its seed count is the one run's.
        EXPECT_EQ(r.budget.rounds.front().vertices, n);
        int iterations = 0;
        for (const auto& b : r.budget.rounds) iterations += b.iterations;
        EXPECT_EQ(r.particleStats.iterations, iterations);
        // Still the product's mesh: one closed genus-1 surface.
        const vpi::TopologyReport t = vpi::analyzeTopology(r.mesh);
        ASSERT_EQ(t.components.size(), 1u);
        EXPECT_TRUE(t.components[0].closed);
        EXPECT_EQ(t.components[0].genus, 1);
    }
}

TEST(VertexBudget, UnreachableBudgetReturnsTheClosestMeshNotAnEmptyOne)
{
    // Three vertices cannot close a sphere (a closed mesh has at least four): the scale search
    // goes into scales where the few particles left make no triangle; the result must be the
    // closest round that has a mesh.
    const vpi::ExtractResult r = extractToBudget(vpi::samples::sphere(8.0), "sphere", 3);
    EXPECT_FALSE(r.budget.reached);
    ASSERT_GE(r.budget.rounds.size(), 2u);
    const auto& chosen = r.budget.rounds[std::size_t(r.budget.chosenRound)];
    EXPECT_EQ(chosen.vertices, r.mesh.vertices.size());
    ASSERT_FALSE(r.mesh.triangles.empty());
    for (const auto& b : r.budget.rounds) {
        if (b.vertices == 0) continue;
        EXPECT_LE(std::abs(double(chosen.vertices) - 3.0), std::abs(double(b.vertices) - 3.0));
    }
    const vpi::TopologyReport t = vpi::analyzeTopology(r.mesh);
    EXPECT_TRUE(t.closedManifold());
    ASSERT_EQ(t.components.size(), 1u);
    EXPECT_EQ(t.components[0].genus, 0);
}

/// A large surface far from its budget (a sphere of radius 60 voxels, about 68k seeds, at 400
/// vertices): the first round runs at the scale the seeds predict (VertexBudget::coarseStart)
/// instead of at full detail, and the budget is reached in at most one more round, with under
/// half the particle steps of the search from the full-detail round; the mesh is the sphere.
TEST(VertexBudget, ALargeSurfaceFarFromItsBudgetStartsAtThePredictedScale)
{
    vpi::initialize();
    const vpi::Volume vol = vpi::makeVolume(vpi::samples::sphere(60.0), "sphere");
    const vpi::Field field(vol, 0.0);
    const vpi::Seeds seeds = vpi::seedParticles(field);
    ASSERT_GE(seeds.positions.size(), 50000u);
    vpi::VertexBudget budget;
    budget.target = 400;
    const vpi::BudgetResult coarse = vpi::meshToBudget(field, seeds, {}, {}, budget);
    budget.coarseStart = 0.0;
    const vpi::BudgetResult full = vpi::meshToBudget(field, seeds, {}, {}, budget);
    for (const auto* r : {&coarse, &full}) {
        for (const vpi::BudgetRound& b : r->budget.rounds)
            std::cout << "  scale " << b.scale << ": " << b.vertices << " vertices, " << b.iterations
                      << " iterations, population change " << b.populationChange << "\n";
        std::cout << "  " << r->particleStats.particleSteps << " particle steps\n";
    }
    EXPECT_EQ(full.budget.rounds.front().scale, 1.0);
    EXPECT_GT(coarse.budget.rounds.front().scale, 2.0);
    EXPECT_LE(coarse.budget.rounds.size(), 2u);
    EXPECT_TRUE(coarse.budget.reached);
    EXPECT_TRUE(full.budget.reached);
    EXPECT_LT(2 * coarse.particleStats.particleSteps, full.particleStats.particleSteps);
    const vpi::SelfCheck check = vpi::checkOutputContract(coarse.mesh, field);
    EXPECT_TRUE(check.ok) << check.summary;
    const vpi::TopologyReport t = vpi::analyzeTopology(coarse.mesh);
    EXPECT_TRUE(t.closedManifold());
    ASSERT_EQ(t.components.size(), 1u);
    EXPECT_EQ(t.components[0].genus, 0);
}

TEST(VertexBudget, AdjustPopulationMakesExactlyTheAskedChange)
{
    // Deterministic fine-tuning births and deaths (ParticleSystem::adjustPopulation), and a run
    // at a fixed population that keeps the count.
    vpi::initialize();
    const vpi::Volume vol = vpi::makeVolume(vpi::samples::torus(14.0, 6.0), "torus");
    const vpi::Field field(vol, 0.0);
    const vpi::Seeds seeds = vpi::seedParticles(field);
    vpi::ParticleSystem system(field, seeds);
    system.run();
    const std::size_t n = system.size();
    ASSERT_GT(n, 300u);
    const std::uint64_t births = system.stats().births, deaths = system.stats().deaths;
    EXPECT_EQ(system.adjustPopulation(25), 25);
    EXPECT_EQ(system.size(), n + 25);
    EXPECT_EQ(system.stats().births, births + 25);
    vpi::RunLimits fixed;
    fixed.fixedPopulation = true;
    fixed.maxIterations = 40;
    system.run({}, fixed);
    EXPECT_EQ(system.size(), n + 25);
    EXPECT_EQ(system.adjustPopulation(-40), -40);
    EXPECT_EQ(system.size(), n - 15);
    EXPECT_EQ(system.stats().deaths, deaths + 40);
    system.run({}, fixed);
    EXPECT_EQ(system.size(), n - 15);
    EXPECT_EQ(system.adjustPopulation(0), 0);
}

struct MissedBudget
{
    const char* name;
    std::size_t target;
    std::vector<int> genus;   ///< per component, in the analyzer's order (sorted here)
    bool closed;
};

/// The three budgets that the scale search alone missed (the count is a staircase of the scale;
/// README, comparison table): now reached by fine-tuning the population, with the contract kept.
TEST(VertexBudget, FineTuningReachesTheBudgetsTheStaircaseMissed)
{
    vpi::initialize();
    const MissedBudget cases[] = {
        {"hyperboloid", 125, {0, 0}, false},
        {"hydrogen", 425, {0, 0, 1}, true},
        {"torus", 450, {1}, true},
    };
    for (const MissedBudget& c : cases) {
        const std::string name = c.name;
        const vpi::ExtractResult r =
            name == "hyperboloid" ? extractToBudget(vpi::samples::hyperboloid(), name, c.target,
                                                    vpi::samples::kHyperboloidIso)
            : name == "hydrogen"  ? extractToBudget(vpi::samples::hydrogen(), name, c.target,
                                                    vpi::samples::kHydrogenIso)
                                  : extractToBudget(vpi::samples::torus(), name, c.target);
        EXPECT_TRUE(r.budget.reached) << name;
        EXPECT_TRUE(r.budget.rounds[std::size_t(r.budget.chosenRound)].topologyKept) << name;
        const double v = double(r.mesh.vertices.size());
        EXPECT_LE(std::abs(v - double(c.target)), 0.05 * double(c.target)) << name << ": " << v;
        const vpi::TopologyReport t = vpi::analyzeTopology(r.mesh);
        std::vector<int> genus;
        for (const auto& comp : t.components) {
            EXPECT_EQ(comp.closed, c.closed) << name;
            EXPECT_TRUE(comp.manifold) << name;
            if (!c.closed) {
                EXPECT_EQ(comp.boundaryLoops, 1u) << name;
            }
            genus.push_back(comp.genus);
        }
        std::sort(genus.begin(), genus.end());
        EXPECT_EQ(genus, c.genus) << name;
        const vpi::TriangleQuality q = vpi::triangleQuality(r.mesh);
        EXPECT_GE(q.minAngleDeg, 20.0) << name;
        EXPECT_LE(q.fractionUnder30, 0.02) << name;
    }
}

/// The scale search's first step is the particles' prediction (ParticleSystem::predictCount):
/// one redistribution at the predicted scale, and one fine-tuning of the population where that
/// missed, reach the budget, coarser and finer, on a torus, a sphere and the hydrogen atom (whose ring the
/// feature bound holds).
TEST(VertexBudget, OneRedistributionAndOneFineTuningReachTheBudget)
{
    struct Case { const char* name; openvdb::FloatGrid::Ptr grid; std::optional<double> iso; std::size_t target; };
    const Case cases[] = {{"torus", vpi::samples::torus(), {}, 450},
                          {"torus", vpi::samples::torus(), {}, 2500},
                          {"sphere", vpi::samples::sphere(12.0), {}, 200},
                          {"hydrogen", vpi::samples::hydrogen(), vpi::samples::kHydrogenIso, 1000}};
    for (const Case& c : cases) {
        const vpi::ExtractResult r = extractToBudget(c.grid, c.name, c.target, c.iso);
        const std::string what = std::string(c.name) + " at " + std::to_string(c.target);
        vpi::VertexBudget b;
        b.target = c.target;
        ASSERT_GE(r.budget.rounds.size(), 2u) << what;
        const vpi::BudgetRound& redistributed = r.budget.rounds[1];
        EXPECT_EQ(redistributed.populationChange, 0) << what;
        EXPECT_FALSE(redistributed.restarted) << what;
        EXPECT_TRUE(redistributed.topologyKept) << what;
        if (!vpi::withinBudget(redistributed.vertices, b)) {
            ASSERT_GE(r.budget.rounds.size(), 3u) << what;
            const vpi::BudgetRound& tuned = r.budget.rounds[2];
            EXPECT_NE(tuned.populationChange, 0) << what;
            EXPECT_EQ(tuned.scale, redistributed.scale) << what;
            EXPECT_TRUE(tuned.topologyKept) << what;
            EXPECT_TRUE(vpi::withinBudget(tuned.vertices, b)) << what << ": " << tuned.vertices;
        }
        EXPECT_TRUE(r.budget.reached) << what;
    }
}

/// Below the count that the feature bound keeps at every scale (hydrogen: about 600 vertices
/// from scale 3 on; ParticleSettings::featureCap): the scale search alone went on to scale 59
/// and missed the budget. Once a coarser scale no longer lowers the count
/// (VertexBudget::floorExponent) the rounds fine-tune. A large first fine-tuning can
/// close the ring's hole; the round after it regrows the population at that scale (here from
/// the seeds) and the next fine-tuning keeps the hole.
TEST(VertexBudget, BudgetBelowTheFeatureFloorIsReachedByFineTuning)
{
    vpi::initialize();
    const vpi::ExtractResult r =
        extractToBudget(vpi::samples::hydrogen(), "hydrogen", 200, vpi::samples::kHydrogenIso);
    EXPECT_TRUE(r.budget.reached);
    EXPECT_LE(std::abs(double(r.mesh.vertices.size()) - 200.0), 0.05 * 200.0);
    const vpi::BudgetRound& chosen = r.budget.rounds[std::size_t(r.budget.chosenRound)];
    EXPECT_TRUE(chosen.topologyKept);
    // Fine-tuned (forced deaths) at the scale where the floor was seen, not found by the scale.
    EXPECT_LT(chosen.populationChange, 0);
    EXPECT_LT(chosen.scale, 8.0);
    const vpi::TopologyReport t = vpi::analyzeTopology(r.mesh);
    EXPECT_TRUE(t.closedManifold());
    std::vector<int> genus;
    for (const auto& comp : t.components) genus.push_back(comp.genus);
    std::sort(genus.begin(), genus.end());
    EXPECT_EQ(genus, (std::vector<int>{0, 0, 1}));
    const vpi::TriangleQuality q = vpi::triangleQuality(r.mesh);
    EXPECT_GE(q.minAngleDeg, 20.0);
    EXPECT_LE(q.fractionUnder30, 0.02);
}

/// The real model at a budget far below the free run's count (17.6k vertices at scale 1): the
/// redistribution from scale 2 to ~3.3 once left 1188 of 1510 particles out of the mesh (holes,
/// 3 open pieces) and every later round inherited the holes (12 rounds, budget missed, min angle
/// 20.2 degrees). Such a round now starts again from the seeds; the mesh is the bunny's.
/// At 500, below the ~1600 the feature bound keeps, the forced deaths thinned a small feature
/// until no repair passed (min angle 19.7 degrees); they now take the bounded particles last.
/// The model as vdb_particle_iso_samples writes model.vdb (distances stored as half floats),
/// the input on which the 19.7 degrees were seen.
openvdb::FloatGrid::Ptr halfFloatModel()
{
    vpi::initialize();
    const vpi_test::ScratchDir dir("budget");
    openvdb::FloatGrid::Ptr model = vpi::samples::model(200.0);
    model->setSaveFloatAsHalf(true);
    openvdb::io::File out(dir.path("model.vdb"));
    out.write({model});
    out.close();
    openvdb::io::File in(dir.path("model.vdb"));
    in.open();
    openvdb::FloatGrid::Ptr grid = openvdb::gridPtrCast<openvdb::FloatGrid>(in.readGrid("model"));
    in.close();
    return grid;
}

TEST(VertexBudget, RealModelFarBelowTheFreeCountKeepsTheSurface)
{
    if (!vpi::samples::modelAvailable()) GTEST_SKIP() << "the real model's mesh is not installed";
    const openvdb::FloatGrid::Ptr grid = halfFloatModel();
    ASSERT_TRUE(grid);
    for (const double target : {1500.0, 500.0}) {
        SCOPED_TRACE(target);
        const vpi::ExtractResult r = extractToBudget(grid, "model", std::size_t(target));
        EXPECT_TRUE(r.budget.reached);
        EXPECT_LE(std::abs(double(r.mesh.vertices.size()) - target), 0.05 * target);
        const auto& chosen = r.budget.rounds[std::size_t(r.budget.chosenRound)];
        EXPECT_TRUE(chosen.topologyKept);
        // Every particle of the returned round is a vertex, but for a handful.
        EXPECT_LE(double(r.particles.positions.size() - r.mesh.vertices.size()),
                  0.01 * double(r.particles.positions.size()));
        const vpi::TopologyReport t = vpi::analyzeTopology(r.mesh);
        EXPECT_TRUE(t.closedManifold());
        ASSERT_EQ(t.components.size(), 1u);
        EXPECT_EQ(t.components[0].genus, 0);
        const vpi::TriangleQuality q = vpi::triangleQuality(r.mesh);
        EXPECT_GE(q.minAngleDeg, 20.0);
        EXPECT_LE(q.fractionUnder30, 0.02);
    }
}

/// The real model at 3000 vertices: its seeds' count follows the scale to about 2.6 and then
/// flattens (the ears' feature bound). The first round is at the coarsest scale short of that
/// instead of at full detail, and the budget is reached from there with the bunny's surface.
TEST(VertexBudget, TheRealModelFarAboveItsFloorStartsCoarse)
{
    if (!vpi::samples::modelAvailable()) GTEST_SKIP() << "the real model's mesh is not installed";
    const vpi::ExtractResult r = extractToBudget(vpi::samples::model(200.0), "model", 3000);
    ASSERT_FALSE(r.budget.rounds.empty());
    const vpi::BudgetRound& first = r.budget.rounds.front();
    EXPECT_GT(first.scale, 2.0);
    EXPECT_LT(first.scale, 3.0);
    EXPECT_TRUE(r.budget.reached);
    EXPECT_LE(r.budget.rounds.size(), 2u);
    const vpi::SelfCheck check = vpi::checkOutputContract(r.mesh, *r.field);
    EXPECT_TRUE(check.ok) << check.summary;
    const vpi::TopologyReport t = vpi::analyzeTopology(r.mesh);
    ASSERT_EQ(t.components.size(), 1u);
    EXPECT_EQ(t.components[0].genus, 0);
}

/// The real model at 300 vertices, below what its ears can be held with: the fine-tuning to
/// ~300 kept the genus and the one component but cut an ear off (the isosurface 70 voxels from
/// the mesh), and that mesh was returned and failed the self-check. Rounds that fail the output
/// contract the first round met are now not kept: the mesh returned meets it, and every round
/// closer to the target lost the surface. The search then stopped once a lost fine-tuning
/// would repeat and returned 1711 vertices (5.7 times the target), after three runs from the
/// seeds; it now bisects the count between the last fine-tuning that kept the surface and the
/// largest lost one, each try from the kept one's particles, and ends under twice the target
/// without a run from the seeds.
TEST(VertexBudget, BudgetTooCoarseForAThinPartReturnsACoveringMesh)
{
    if (!vpi::samples::modelAvailable()) GTEST_SKIP() << "the real model's mesh is not installed";
    const openvdb::FloatGrid::Ptr grid = halfFloatModel();
    ASSERT_TRUE(grid);
    const std::size_t target = 300;
    const vpi::ExtractResult r = extractToBudget(grid, "model", target);
    ASSERT_TRUE(r.field);
    const vpi::SelfCheck check = vpi::checkOutputContract(r.mesh, *r.field);
    EXPECT_TRUE(check.ok) << check.summary;
    const auto& chosen = r.budget.rounds[std::size_t(r.budget.chosenRound)];
    EXPECT_TRUE(chosen.topologyKept);
    EXPECT_LE(chosen.vertices, 2 * target);
    for (const vpi::BudgetRound& round : r.budget.rounds) EXPECT_FALSE(round.restarted);
    auto miss = [&](std::size_t v) { return std::abs(double(v) - double(target)); };
    for (const vpi::BudgetRound& round : r.budget.rounds) {
        if (miss(round.vertices) < miss(chosen.vertices)) {
            SCOPED_TRACE(round.vertices);
            EXPECT_FALSE(round.topologyKept);
        }
    }
}

TEST(VertexBudget, SameRoundsAndMeshAtOneAndTwoThreads)
{
    const vpi::ExtractResult a = extractTorus(300, 1);
    const vpi::ExtractResult b = extractTorus(300, 2);
    ASSERT_EQ(a.budget.rounds.size(), b.budget.rounds.size());
    for (std::size_t i = 0; i < a.budget.rounds.size(); ++i) {
        EXPECT_EQ(a.budget.rounds[i].scale, b.budget.rounds[i].scale);
        EXPECT_EQ(a.budget.rounds[i].vertices, b.budget.rounds[i].vertices);
    }
    ASSERT_EQ(a.mesh.vertices.size(), b.mesh.vertices.size());
    for (std::size_t i = 0; i < a.mesh.vertices.size(); ++i)
        ASSERT_EQ(a.mesh.vertices[i], b.mesh.vertices[i]) << "vertex " << i;
    EXPECT_EQ(a.mesh.triangles, b.mesh.triangles);
}

} // namespace
