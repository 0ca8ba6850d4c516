// Repulsion (paper, section 3; W&H eqs. 8-9) against hand-computed values.
#include "particles/repulsion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace {

using openvdb::math::Vec3d;

TEST(Repulsion, TwoEqualParticles)
{
    const std::vector<Vec3d> p = {Vec3d(0, 0, 0), Vec3d(1.5, 0, 0)};
    const std::vector<double> sigma = {1.0, 1.0};
    const std::uint32_t nb[] = {1};
    const vpi::detail::Repulsion r = vpi::detail::computeRepulsion(0, p.data(), sigma.data(), nb, 1, 2.0);
    const double e = 2.0 * std::exp(-1.5 * 1.5 / 2.0);
    EXPECT_NEAR(r.energy, e, 1e-14);
    // P = sigma^2 (r/sigma^2 E_ij + r/sigma^2 E_ji) = 2 E r, r = p0 - p1 = (-1.5, 0, 0)
    EXPECT_NEAR(r.force[0], -1.5 * 2.0 * e, 1e-14);
    EXPECT_EQ(r.force[1], 0.0);
    EXPECT_EQ(r.force[2], 0.0);
    EXPECT_NEAR(r.dEnergy, 1.5 * 1.5 * e, 1e-14);   // |r|^2 / sigma^3 E
}

TEST(Repulsion, UnequalRadii)
{
    const std::vector<Vec3d> p = {Vec3d(0, 0, 0), Vec3d(0, 1, 0)};
    const std::vector<double> sigma = {0.5, 2.0};
    const std::uint32_t nb[] = {1};
    const vpi::detail::Repulsion r = vpi::detail::computeRepulsion(0, p.data(), sigma.data(), nb, 1, 1.0);
    const double eij = std::exp(-1.0 / (2 * 0.25)), eji = std::exp(-1.0 / (2 * 4.0));
    EXPECT_NEAR(r.energy, eij, 1e-14);
    EXPECT_NEAR(r.force[1], -(eij + (0.25 / 4.0) * eji), 1e-14);
    EXPECT_NEAR(r.dEnergy, 1.0 / (0.125) * eij, 1e-12);
}

TEST(Repulsion, SymmetricNeighborsCancel)
{
    const std::vector<Vec3d> p = {Vec3d(0, 0, 0), Vec3d(1, 0, 0), Vec3d(-1, 0, 0)};
    const std::vector<double> sigma = {1.0, 1.0, 1.0};
    const std::uint32_t nb[] = {1, 2};
    const vpi::detail::Repulsion r = vpi::detail::computeRepulsion(0, p.data(), sigma.data(), nb, 2, 1.0);
    EXPECT_NEAR(r.force.length(), 0.0, 1e-15);
    EXPECT_NEAR(r.energy, 2 * std::exp(-0.5), 1e-14);
}

TEST(Repulsion, NoNeighborsNoForce)
{
    const std::vector<Vec3d> p = {Vec3d(0, 0, 0)};
    const std::vector<double> sigma = {1.0};
    const vpi::detail::Repulsion r = vpi::detail::computeRepulsion(0, p.data(), sigma.data(), nullptr, 0, 1.0);
    EXPECT_EQ(r.energy, 0.0);
    EXPECT_EQ(r.force, Vec3d(0.0));
}

} // namespace
