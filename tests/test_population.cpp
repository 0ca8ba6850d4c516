// Radii and population (paper, section 4; W&H eq. 10 and the fission / death tests).
#include "particles/population.h"

#include <gtest/gtest.h>

#include <cmath>

namespace {

TEST(Population, AdaptiveRadiusFollowsWitkinHeckbert)
{
    vpi::ParticleSettings s;   // rho 15, beta 10, E-hat 0.8 alpha, dt 0.2
    // Isolated particle (E = 0): grows by dt * rho * E_hat / beta = 0.2 * 15 * 0.8 / 10.
    EXPECT_NEAR(vpi::detail::adaptRadius(1.0, 0.0, 0.0, s, 100.0), 1.0 + 0.2 * 1.2, 1e-12);
    // Over-energized: shrinks.
    EXPECT_LT(vpi::detail::adaptRadius(1.0, 2.0, 1.0, s, 100.0), 1.0);
    // At the desired energy: unchanged.
    EXPECT_DOUBLE_EQ(vpi::detail::adaptRadius(1.0, 0.8, 1.0, s, 100.0), 1.0);
    // Capped.
    EXPECT_DOUBLE_EQ(vpi::detail::adaptRadius(1.0, 0.0, 0.0, s, 1.1), 1.1);
}

TEST(Population, DesiredRadiusEulerStepWithMinimum)
{
    EXPECT_DOUBLE_EQ(vpi::detail::relaxDesiredRadius(1.0, 2.0, 0.5, 0.25), 1.25);
    EXPECT_DOUBLE_EQ(vpi::detail::relaxDesiredRadius(1.0, 0.0, 0.9, 0.25), 1.0);   // update skipped
    EXPECT_DOUBLE_EQ(vpi::detail::relaxDesiredRadius(1.0, 0.0, 0.5, 0.25), 0.75);
    // Below the minimum (a seed radius smaller than it) a growing step is taken, not skipped.
    EXPECT_DOUBLE_EQ(vpi::detail::relaxDesiredRadius(0.5, 2.5, 1.0, 0.25), 1.0);
    EXPECT_DOUBLE_EQ(vpi::detail::relaxDesiredRadius(0.5, 0.0, 1.0, 0.25), 0.5);   // shrinking: skipped
}

TEST(Population, FateRules)
{
    vpi::ParticleSettings s;
    EXPECT_EQ(vpi::detail::decideFate(7, 3, false, 3.0, 1.0, 0.8, s), vpi::detail::Fate::Live);   // not near equilibrium
    EXPECT_EQ(vpi::detail::decideFate(7, 3, true, 1.01, 1.0, 0.8, s), vpi::detail::Fate::Split);
    // W&H's energy test: a particle still growing with almost no energy does not split.
    EXPECT_EQ(vpi::detail::decideFate(7, 3, true, 1.5, 1.0, 0.05, s), vpi::detail::Fate::Live);
    EXPECT_EQ(vpi::detail::decideFate(7, 3, true, 0.9, 1.0, 0.8, s), vpi::detail::Fate::Live);
    // Death probability 1 - sigma / (delta sigma-hat): with sigma -> 0 almost surely.
    int died = 0;
    for (std::uint64_t id = 0; id < 1000; ++id)
        died += vpi::detail::decideFate(id, 5, true, 0.35, 1.0, 0.8, s) == vpi::detail::Fate::Die;   // p = 0.5
    EXPECT_GT(died, 440);
    EXPECT_LT(died, 560);
    // Deterministic.
    EXPECT_EQ(vpi::detail::decideFate(11, 5, true, 0.35, 1.0, 0.8, s), vpi::detail::decideFate(11, 5, true, 0.35, 1.0, 0.8, s));
}

TEST(Population, HashIsUniformAndDeterministic)
{
    double sum = 0.0;
    for (std::uint64_t i = 0; i < 10000; ++i) {
        const double u = vpi::detail::unitHash(i, 42);
        ASSERT_GE(u, 0.0);
        ASSERT_LT(u, 1.0);
        sum += u;
    }
    EXPECT_NEAR(sum / 10000.0, 0.5, 0.02);
    EXPECT_EQ(vpi::detail::unitHash(3, 4), vpi::detail::unitHash(3, 4));
    EXPECT_NE(vpi::detail::unitHash(3, 4), vpi::detail::unitHash(4, 3));
}

TEST(Population, FissionDirectionIsTangent)
{
    const openvdb::math::Vec3d n(0, 0.6, 0.8);
    for (std::uint64_t i = 0; i < 20; ++i) {
        const auto d = vpi::detail::fissionDirection(i, 1, n);
        EXPECT_NEAR(d.length(), 1.0, 1e-12);
        EXPECT_NEAR(d.dot(n), 0.0, 1e-12);
    }
}

} // namespace
