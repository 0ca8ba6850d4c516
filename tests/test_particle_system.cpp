// The particle system as a whole (paper, sections 3-5): the properties the issue asks for, on
// the bundled samples. Each test states what it measures and its tolerance.
#include "vdb_particle_iso/particle_system.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/seeding.h"

#include "samples/samples.h"

#include <openvdb/tools/LevelSetPlatonic.h>

#include <tbb/global_control.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <iostream>
#include <memory>

namespace {

using openvdb::Vec3d;

struct Outcome
{
    std::unique_ptr<vpi::Field> field;
    vpi::Particles particles;
    vpi::ParticleStats stats;
};

Outcome run(openvdb::FloatGrid::Ptr grid, double iso, const vpi::ParticleSettings& s = {})
{
    vpi::initialize();
    Outcome r;
    const vpi::Volume vol = vpi::makeVolume(grid, "test");
    r.field = std::make_unique<vpi::Field>(vol, iso);
    const vpi::Seeds seeds = vpi::seedParticles(*r.field);
    r.particles = vpi::runParticleSystem(*r.field, seeds, s, &r.stats);
    std::cout << "  seeds " << r.stats.initialCount << " -> " << r.stats.finalCount
              << " particles, " << r.stats.iterations << " iterations (" << r.stats.stopReason
              << "), births " << r.stats.births << ", deaths " << r.stats.deaths << ", "
              << r.stats.particleSteps << " steps, " << r.stats.secondsTotal << " s (population "
              << r.stats.secondsPopulation << ", bins " << r.stats.secondsBins << " in "
              << r.stats.binRebuilds << " rebuilds, web+forces " << r.stats.secondsWebForces
              << ", motion " << r.stats.secondsMotion << ")\n";
    return r;
}

/// RMS over the particles of |F| / |grad F|, in voxels.
double rmsSurfaceDistance(const Outcome& r)
{
    auto sampler = r.field->sampler();
    double sum = 0.0;
    for (const Vec3d& p : r.particles.positions) {
        double F;
        Vec3d g;
        EXPECT_TRUE(sampler.sample(p, F, g));
        const double d = std::abs(F) / g.length() / r.field->voxelLength();
        sum += d * d;
    }
    return std::sqrt(sum / double(r.particles.size()));
}

/// Coefficient of variation of the nearest-neighbor distance (brute force).
double nearestNeighborCV(const vpi::Particles& p)
{
    const std::size_t n = p.size();
    double sum = 0.0, sum2 = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        double best = 1e300;
        for (std::size_t j = 0; j < n; ++j)
            if (j != i) best = std::min(best, (p.positions[i] - p.positions[j]).lengthSqr());
        const double d = std::sqrt(best);
        sum += d;
        sum2 += d * d;
    }
    const double mean = sum / double(n);
    return std::sqrt(std::max(0.0, sum2 / double(n) - mean * mean)) / mean;
}

TEST(ParticleSystem, SphereParticlesOnSurfaceAndEvenlySpaced)
{
    const Outcome r = run(vpi::samples::sphere(16.0), 0.0);
    ASSERT_GT(r.particles.size(), 50u);
    const double rms = rmsSurfaceDistance(r);
    const double cv = nearestNeighborCV(r.particles);
    std::cout << "  RMS |F|/|grad F| = " << rms << " voxels, nearest-neighbor CV = " << cv << "\n";
    EXPECT_LT(rms, 0.01);
    EXPECT_LT(cv, 0.15);
    EXPECT_EQ(r.stats.stopReason, "equilibrium");
}

} // namespace

namespace {

TEST(ParticleSystem, HydrogenRingDenserThanLobes)
{
    // The ring/lobe contrast is established long before the (slow) equilibrium of this 64^3
    // sample with its kinked field: cap the iterations to keep the test fast.
    vpi::ParticleSettings s;
    s.maxIterations = 200;
    const Outcome r = run(vpi::samples::hydrogen(), vpi::samples::kHydrogenIso, s);
    ASSERT_GT(r.particles.size(), 50u);
    // The ring lies around z = 0, the lobes at large |z|: compare the mean repulsion radius
    // (the local spacing) of the particles near the equator with those far from it.
    double ringSum = 0.0, lobeSum = 0.0;
    int ring = 0, lobe = 0;
    double zmax = 0.0;
    for (const Vec3d& p : r.particles.positions) zmax = std::max(zmax, std::abs(p[2]));
    for (std::size_t i = 0; i < r.particles.size(); ++i) {
        const double z = std::abs(r.particles.positions[i][2]);
        if (z < 0.15 * zmax) { ringSum += r.particles.radius[i]; ++ring; }
        else if (z > 0.5 * zmax) { lobeSum += r.particles.radius[i]; ++lobe; }
    }
    ASSERT_GT(ring, 10);
    ASSERT_GT(lobe, 10);
    const double ringRadius = ringSum / ring, lobeRadius = lobeSum / lobe;
    std::cout << "  ring: " << ring << " particles, mean sigma " << ringRadius << "; lobes: " << lobe
              << " particles, mean sigma " << lobeRadius << "\n";
    // Denser ring = smaller spacing: at least 20% smaller radii than on the lobes.
    EXPECT_LT(ringRadius, 0.8 * lobeRadius);
}

TEST(ParticleSystem, HyperboloidSheetsApartReachFacesAndCount)
{
    const Outcome r = run(vpi::samples::hyperboloid(), vpi::samples::kHyperboloidIso);
    const vpi::Particles& p = r.particles;
    ASSERT_GT(p.size(), 20u);
    // No particle of one sheet (sign of z) has a web neighbor on the other.
    std::size_t links = 0;
    for (std::size_t i = 0; i < p.size(); ++i)
        for (std::uint32_t j : p.neighbors[i]) {
            ++links;
            EXPECT_EQ(p.positions[i][2] > 0.0, p.positions[j][2] > 0.0) << i << " - " << j;
        }
    EXPECT_GT(links, 2 * p.size());
    // The particles reach the box's faces: some within 0.5 voxel of |x|, |y| or |z| = 1.
    const double near = 1.0 - 0.5 * (2.0 / 31.0);
    int atFace = 0, flagged = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        const Vec3d& x = p.positions[i];
        if (std::max({std::abs(x[0]), std::abs(x[1]), std::abs(x[2])}) > near) ++atFace;
        flagged += p.onBoundary[i];
    }
    std::cout << "  " << atFace << " particles at a face, " << flagged << " flagged on the boundary\n";
    EXPECT_GT(atFace, 10);
    EXPECT_GT(flagged, 0);
    // The paper's Table 1: 354 vertices for this case; accept a factor of two.
    EXPECT_GT(p.size(), 354u / 2);
    EXPECT_LT(p.size(), 354u * 2);
}

// settings.populationDeadline: births and deaths stop after that share of maxIterations at the
// latest. The hyperboloid at scale 8 churns (45-63 particles, births and deaths to the cap);
// with populationSettle 0 only the deadline stops them. The system is deterministic: a run
// with the deadline at iteration 100 and a run that ends there have made the same births and
// deaths.
TEST(ParticleSystem, BirthsAndDeathsStopAtTheDeadline)
{
    vpi::ParticleSettings s;
    s.scale = 8.0;
    s.populationSettle = 0;
    s.populationDeadline = 1.0;   // none
    s.maxIterations = 100;
    const Outcome first = run(vpi::samples::hyperboloid(), vpi::samples::kHyperboloidIso, s);
    s.maxIterations = 200;
    const Outcome free = run(vpi::samples::hyperboloid(), vpi::samples::kHyperboloidIso, s);
    s.populationDeadline = 0.5;
    const Outcome stopped = run(vpi::samples::hyperboloid(), vpi::samples::kHyperboloidIso, s);
    // Without the deadline the churn goes on after iteration 100 ...
    ASSERT_GT(free.stats.births + free.stats.deaths, first.stats.births + first.stats.deaths);
    // ... with it, nothing is born or dies from there on.
    EXPECT_EQ(stopped.stats.births, first.stats.births);
    EXPECT_EQ(stopped.stats.deaths, first.stats.deaths);
    EXPECT_EQ(stopped.particles.size(), first.particles.size());
}

TEST(ParticleSystem, DoublingTheScaleQuartersTheCount)
{
    vpi::ParticleSettings s;
    s.scale = 1.0;
    const Outcome a = run(vpi::samples::sphere(24.0), 0.0, s);
    s.scale = 2.0;
    const Outcome b = run(vpi::samples::sphere(24.0), 0.0, s);
    const double ratio = double(a.particles.size()) / double(b.particles.size());
    std::cout << "  scale 1: " << a.particles.size() << ", scale 2: " << b.particles.size()
              << ", ratio " << ratio << "\n";
    EXPECT_GT(ratio, 2.5);
    EXPECT_LT(ratio, 6.0);
}

// ParticleSystem::predictCount: the current count at the current scale, falling with the scale;
// a quarter of it at twice the scale on a sphere (one curvature everywhere, no bound reached);
// close to the count a run at a coarser scale settles at on the hydrogen atom, whose curvature
// goes from the ring's hole to the flat lobes (the count does not follow scale^-2 there).
TEST(ParticleSystem, PredictedCountFollowsTheScale)
{
    vpi::initialize();
    struct Case { openvdb::FloatGrid::Ptr grid; double iso; };
    for (const Case& c : {Case{vpi::samples::sphere(24.0), 0.0},
                          Case{vpi::samples::hydrogen(), vpi::samples::kHydrogenIso}}) {
        const vpi::Volume vol = vpi::makeVolume(c.grid, "test");
        const vpi::Field field(vol, c.iso);
        const vpi::Seeds seeds = vpi::seedParticles(field);
        vpi::ParticleSystem system(field, seeds);
        system.run();
        const double n = double(system.size());
        EXPECT_DOUBLE_EQ(system.predictCount(1.0), n);
        double last = n;
        for (double scale = 1.25; scale < 20.0; scale *= 1.25) {
            const double p = system.predictCount(scale);
            EXPECT_LE(p, last) << "scale " << scale;
            last = p;
        }
        EXPECT_GT(system.predictCount(0.5), n);
        EXPECT_THROW(system.predictCount(0.0), vpi::Error);
        if (c.iso == 0.0) {
            EXPECT_NEAR(system.predictCount(2.0), 0.25 * n, 1e-6 * n);
            continue;
        }
        vpi::ParticleSettings coarse;
        coarse.scale = 1.5;
        const double settled = double(vpi::runParticleSystem(field, seeds, coarse).size());
        const double predicted = system.predictCount(coarse.scale);
        std::cout << "  hydrogen: " << n << " particles at scale 1; at 1.5 predicted " << predicted
                  << " (square law " << n / 2.25 << "), a run settles at " << settled << "\n";
        EXPECT_NEAR(predicted / settled, 1.0, 0.15);
    }
}

// At coarse scales about 1% of the particles split or die every iteration around a steady
// count, so the population never keeps quiet for populationSettle iterations: the hydrogen
// sample at scale 3 churned up to the deadline (iteration 300, 387 iterations in all). The
// count that has stopped moving now settles it: long before the deadline, at about the count
// the deadline would have frozen.
TEST(ParticleSystem, SteadyChurnSettlesBeforeTheDeadline)
{
    vpi::ParticleSettings s;
    s.scale = 3.0;
    const Outcome steady = run(vpi::samples::hydrogen(), vpi::samples::kHydrogenIso, s);
    s.populationSettle = 0;   // only the deadline
    const Outcome deadline = run(vpi::samples::hydrogen(), vpi::samples::kHydrogenIso, s);
    const int deadlineIteration = int(s.populationDeadline * s.maxIterations);
    EXPECT_EQ(steady.stats.stopReason, "equilibrium");
    EXPECT_LT(steady.stats.iterations, deadlineIteration);
    EXPECT_GT(deadline.stats.iterations, deadlineIteration);
    EXPECT_NEAR(double(steady.particles.size()) / double(deadline.particles.size()), 1.0, 0.05);
}

// Near creases the web's harmonic mean of the targets moves by a tenth whenever a neighbour
// enters or leaves the web's range, and sigma-hat of a tenth of the particles never stops
// changing: OpenVDB's tetrahedron at scale 2 ran into the iteration cap (600). Once births
// and deaths have stopped, sigma-hat steers nothing and its changes no longer hold the stop.
TEST(ParticleSystem, CreasesReachEquilibriumOnceThePopulationSettled)
{
    vpi::ParticleSettings s;
    s.scale = 2.0;
    const Outcome r = run(openvdb::tools::createLevelSetPlatonic<openvdb::FloatGrid>(
                              4, 30.0f, openvdb::Vec3f(0.0f), 1.0f),
                          0.0, s);
    EXPECT_EQ(r.stats.stopReason, "equilibrium");
    EXPECT_LT(r.stats.iterations, s.maxIterations);
}

// Two spheres 0.3 voxel apart: by the gap the curvature probes read the other sphere's field and
// the estimate falls far under the minimum radius at every scale (a kink), while scale * c grows
// away from it. Before the estimate was clamped to the minimum, the harmonic smoothing
// dragged radii of the whole of each sphere down by ragged amounts at scale 3 (neighbouring
// desired radii up to 1.9x apart, 600 iterations of splitting and dying, 260 particles against
// 46 with a 6-voxel gap) and the mesh had 5% of its triangles under 30 degrees. Clamped to the
// minimum radius (System::motion), the gap costs a few particles and neighbouring sigma-hats
// stay within 1.5x.
TEST(ParticleSystem, DesiredRadiusEvenAroundAGapKink)
{
    vpi::ParticleSettings s;
    s.scale = 3.0;
    const Outcome kink = run(vpi::samples::twoSpheres(8.0, 0.3), 0.0, s);
    const Outcome apart = run(vpi::samples::twoSpheres(8.0, 6.0), 0.0, s);
    const vpi::Particles& p = kink.particles;
    // Web neighbours closer than twice the larger repulsion radius (the mesh's edges).
    double worst = 1.0;
    for (std::size_t i = 0; i < p.size(); ++i)
        for (std::uint32_t j : p.neighbors[i]) {
            if ((p.positions[i] - p.positions[j]).length() > 2.0 * std::max(p.radius[i], p.radius[j]))
                continue;
            worst = std::max(worst, p.desiredRadius[j] / p.desiredRadius[i]);
        }
    std::cout << "  gap 0.3: " << p.size() << " particles, largest neighbouring sigma-hat ratio "
              << worst << "; gap 6: " << apart.particles.size() << " particles\n";
    EXPECT_LT(worst, 1.5);
    // The particles a neighbour's distance from the gap see it too (ParticleSettings::probeReach)
    // and are smaller, but the count stays within 2x of the spheres' apart.
    EXPECT_LT(double(p.size()), 2.0 * double(apart.particles.size()));
}

// ParticleSettings::settleSpacing (the default): the seeds thinned to a Poisson-disk subset at
// their first desired radii, against the paper's start (0). On the sphere and the torus the start is within 2x of the paper's start's final
// count and a little above it (the surplus dies), the final count within 10% of the paper's,
// every particle on the surface, bit-identical at 1 and 2 threads, and fewer particle steps.
TEST(ParticleSystem, SettledStartBeginsNearTheFinalCount)
{
    struct Case { const char* name; openvdb::FloatGrid::Ptr grid; };
    for (const Case& c : {Case{"sphere", vpi::samples::sphere(24.0)}, Case{"torus", vpi::samples::torus()}}) {
        vpi::ParticleSettings s;
        s.settleSpacing = 0.0;
        const Outcome paper = run(c.grid, 0.0, s);
        s.settleSpacing = vpi::kSettledStartSpacing;
        const Outcome settled = run(c.grid, 0.0, s);
        const double start = double(settled.stats.finalCount) - double(settled.stats.births) +
                             double(settled.stats.deaths);
        const double n = double(settled.particles.size()), nPaper = double(paper.particles.size());
        std::cout << "  " << c.name << ": " << settled.stats.initialCount << " seeds, settled start "
                  << start << " -> " << n << " particles in " << settled.stats.particleSteps
                  << " steps; paper's start " << nPaper << " in " << paper.stats.particleSteps << "\n";
        EXPECT_EQ(settled.stats.initialCount, paper.stats.initialCount) << c.name;
        EXPECT_GT(start, nPaper) << c.name;
        EXPECT_LT(start, 2.0 * nPaper) << c.name;
        EXPECT_NEAR(n / nPaper, 1.0, 0.1) << c.name;
        EXPECT_LT(settled.stats.particleSteps, paper.stats.particleSteps) << c.name;
        vpi::Field::Sampler sampler(*settled.field);
        for (const Vec3d& p : settled.particles.positions) {
            double F;
            Vec3d g;
            ASSERT_TRUE(sampler.sample(p, F, g));
            EXPECT_LT(std::abs(F), 0.05) << c.name;
        }
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        const Outcome serial = run(c.grid, 0.0, s);
        EXPECT_EQ(serial.particles.positions, settled.particles.positions) << c.name;
    }
}

TEST(ParticleSystem, BitIdenticalForOneAndTwoThreads)
{
    auto once = [](int threads) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
        vpi::ParticleSettings s;
        s.maxIterations = 150;   // births and deaths included; equality is what is tested
        return run(vpi::samples::twoSpheres(8.0, 0.6), 0.0, s);
    };
    const Outcome a = once(1);
    const Outcome b = once(2);
    ASSERT_EQ(a.particles.size(), b.particles.size());
    EXPECT_EQ(a.stats.iterations, b.stats.iterations);
    for (std::size_t i = 0; i < a.particles.size(); ++i) {
        ASSERT_EQ(a.particles.positions[i], b.particles.positions[i]) << i;   // exact
        ASSERT_EQ(a.particles.radius[i], b.particles.radius[i]) << i;
        ASSERT_EQ(a.particles.desiredRadius[i], b.particles.desiredRadius[i]) << i;
        ASSERT_EQ(a.particles.neighbors[i], b.particles.neighbors[i]) << i;
    }
}

TEST(ParticleSystem, WebListsAreSortedAndSymmetricEnough)
{
    vpi::ParticleSettings s;
    s.maxIterations = 200;   // the kink between the spheres keeps a few particles churning
    const Outcome r = run(vpi::samples::twoSpheres(8.0, 0.6), 0.0, s);
    const vpi::Particles& p = r.particles;
    for (std::size_t i = 0; i < p.size(); ++i) {
        double last = 0.0;
        for (std::uint32_t j : p.neighbors[i]) {
            ASSERT_NE(j, i);
            const double d = (p.positions[i] - p.positions[j]).length();
            EXPECT_GE(d, last);
            last = d;
            // the two spheres are separate sheets: no link across the gap (x sign)
            EXPECT_EQ(p.positions[i][0] > 0.0, p.positions[j][0] > 0.0);
            EXPECT_GT(p.normals[i].dot(p.normals[j]), 0.0);
        }
        EXPECT_GE(p.neighbors[i].size(), 3u) << "particle " << i;
    }
}

TEST(ParticleSystem, CancelledByProgress)
{
    vpi::initialize();
    const vpi::Volume vol = vpi::makeVolume(vpi::samples::sphere(8.0), "sphere");
    const vpi::Field field(vol, 0.0);
    const vpi::Seeds seeds = vpi::seedParticles(field);
    int calls = 0;
    try {
        vpi::runParticleSystem(field, seeds, {}, nullptr, [&](const char*, double) { return ++calls < 5; });
        FAIL() << "not cancelled";
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::Cancelled);
    }
    EXPECT_EQ(calls, 5);
}

TEST(ParticleSystem, BadSettingsRefused)
{
    vpi::initialize();
    const vpi::Volume vol = vpi::makeVolume(vpi::samples::sphere(8.0), "sphere");
    const vpi::Field field(vol, 0.0);
    const vpi::Seeds seeds = vpi::seedParticles(field);
    vpi::ParticleSettings s;
    s.scale = 0.0;
    EXPECT_THROW(vpi::runParticleSystem(field, seeds, s), vpi::Error);
    s = {};
    s.epsilon = 500.0;
    try {
        vpi::runParticleSystem(field, seeds, s);
        FAIL() << "accepted epsilon = 500";
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidSetting);
        EXPECT_NE(std::string(e.what()).find("ParticleSettings::epsilon"), std::string::npos);
    }
    for (const double bad : {-0.1, std::numeric_limits<double>::quiet_NaN()}) {
        s = {};
        s.maxError = bad;
        try {
            vpi::runParticleSystem(field, seeds, s);
            FAIL() << "accepted maxError = " << bad;
        } catch (const vpi::Error& e) {
            EXPECT_NE(std::string(e.what()).find("ParticleSettings::maxError"), std::string::npos);
        }
    }
}

} // namespace
