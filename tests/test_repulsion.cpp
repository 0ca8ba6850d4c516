// Repulsion (paper, section 3; W&H eqs. 8-9) against hand-computed values.
#include "vdb_particle_iso/repulsion.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

namespace {

using openvdb::math::Vec3d;

TEST(Repulsion, TwoEqualParticles)
{
    const std::vector<Vec3d> p = {Vec3d(0, 0, 0), Vec3d(1.5, 0, 0)};
    const std::vector<double> sigma = {1.0, 1.0};
    const std::uint32_t nb[] = {1};
    const vpi::Repulsion r = vpi::computeRepulsion(0, p.data(), sigma.data(), nb, 1, 2.0);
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
    const vpi::Repulsion r = vpi::computeRepulsion(0, p.data(), sigma.data(), nb, 1, 1.0);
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
    const vpi::Repulsion r = vpi::computeRepulsion(0, p.data(), sigma.data(), nb, 2, 1.0);
    EXPECT_NEAR(r.force.length(), 0.0, 1e-15);
    EXPECT_NEAR(r.energy, 2 * std::exp(-0.5), 1e-14);
}

TEST(Repulsion, NoNeighborsNoForce)
{
    const std::vector<Vec3d> p = {Vec3d(0, 0, 0)};
    const std::vector<double> sigma = {1.0};
    const vpi::Repulsion r = vpi::computeRepulsion(0, p.data(), sigma.data(), nullptr, 0, 1.0);
    EXPECT_EQ(r.energy, 0.0);
    EXPECT_EQ(r.force, Vec3d(0.0));
}

TEST(Repulsion, SharedTermsGiveTheSameBits)
{
    // A web of random particles whose lists are not all symmetric (each keeps only its nearest
    // few, and some drop one member): the two passes (E_ji taken from j's terms where i is in j's
    // list) must give computeRepulsion's force, energy and dE/dsigma bit for bit.
    constexpr int n = 60, stride = 8;
    std::vector<Vec3d> p(n);
    std::vector<double> sigma(n);
    std::uint64_t x = 12345;
    auto uniform = [&x] {
        x = x * 6364136223846793005ull + 1442695040888963407ull;
        return double(x >> 11) / double(1ull << 53);
    };
    for (int i = 0; i < n; ++i) {
        p[i] = Vec3d(4.0 * uniform(), 4.0 * uniform(), 0.3 * uniform());
        sigma[i] = 0.5 + uniform();
    }
    std::vector<std::uint32_t> ids(n * stride, 0);
    std::vector<std::uint8_t> count(n, 0);
    int asymmetric = 0;
    for (int i = 0; i < n; ++i) {
        std::vector<std::pair<double, std::uint32_t>> near;
        for (int j = 0; j < n; ++j)
            if (j != i) near.emplace_back((p[i] - p[j]).lengthSqr(), std::uint32_t(j));
        std::sort(near.begin(), near.end());
        const int c = 3 + i % 6;   // 3..8 neighbours, some below the stride's multiple of 4
        for (int k = 0; k < c; ++k) ids[i * stride + k] = near[k].second;
        count[i] = std::uint8_t(c);
    }
    for (int i = 0; i < n; ++i)
        for (int k = 0; k < count[i]; ++k) {
            const std::uint32_t j = ids[i * stride + k];
            const auto* theirs = &ids[j * stride];
            asymmetric += std::find(theirs, theirs + count[j], std::uint32_t(i)) == theirs + count[j];
        }
    ASSERT_GT(asymmetric, 0);
    std::vector<double> terms(n * stride, 0.0);
    std::vector<vpi::Repulsion> energy(n);
    for (int i = 0; i < n; ++i)
        energy[i] = vpi::repulsionEnergy(std::uint32_t(i), p.data(), sigma.data(), &ids[i * stride],
                                         count[i], 1.5, &terms[i * stride]);
    const vpi::RepulsionTerms web{ids.data(), count.data(), terms.data(), stride};
    for (int i = 0; i < n; ++i) {
        const vpi::Repulsion ref = vpi::computeRepulsion(std::uint32_t(i), p.data(), sigma.data(),
                                                         &ids[i * stride], count[i], 1.5);
        const Vec3d f = vpi::repulsionForce(std::uint32_t(i), p.data(), sigma.data(), 1.5, web);
        EXPECT_EQ(energy[i].energy, ref.energy) << i;
        EXPECT_EQ(energy[i].dEnergy, ref.dEnergy) << i;
        for (int a = 0; a < 3; ++a) EXPECT_EQ(f[a], ref.force[a]) << i;
    }
}

} // namespace
