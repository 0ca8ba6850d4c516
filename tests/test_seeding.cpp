// Seeding: one seed per crossing edge, on the interpolated surface, in a fixed order.
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/seeding.h"

#include <openvdb/tools/LevelSetSphere.h>

#include <tbb/global_control.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>

namespace {

using openvdb::Coord;
using openvdb::Vec3d;

/// Dense fog volume over [0,n)^3 with values f(i,j,k).
vpi::Volume dense(int n, const std::function<double(const Vec3d&)>& f, double voxel = 1.0)
{
    auto g = openvdb::FloatGrid::create(0.f);
    g->setTransform(openvdb::math::Transform::createLinearTransform(voxel));
    g->setGridClass(openvdb::GRID_FOG_VOLUME);
    auto acc = g->getAccessor();
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
            for (int k = 0; k < n; ++k) acc.setValueOn(Coord(i, j, k), float(f(Vec3d(i, j, k))));
    return vpi::makeVolume(g, "dense");
}

/// Brute force over every lattice edge of the active bounding box (dilated by one voxel) with at
/// least one active end, both when the boundary is open (field.h, Domain).
size_t countCrossingEdges(const vpi::Volume& vol, double s, bool open)
{
    const auto& tree = vol.grid->tree();
    openvdb::CoordBBox box = vol.grid->evalActiveVoxelBoundingBox();
    box.expand(1);
    size_t n = 0;
    for (auto it = box.begin(); it; ++it) {
        const Coord a = *it;
        for (int axis = 0; axis < 3; ++axis) {
            Coord b = a;
            b[axis] += 1;
            const bool aOn = tree.isValueOn(a), bOn = tree.isValueOn(b);
            const bool inDomain = open ? (aOn && bOn) : (aOn || bOn);
            if (!inDomain) continue;
            if ((tree.getValue(a) < s) != (tree.getValue(b) < s)) ++n;
        }
    }
    return n;
}

void expectOnSurface(const vpi::Field& field, const vpi::Seeds& seeds)
{
    auto s = field.sampler();
    for (size_t i = 0; i < seeds.positions.size(); ++i) {
        double F;
        Vec3d g;
        ASSERT_TRUE(s.sample(seeds.positions[i], F, g));
        const Vec3d gIndex = g * field.voxelLength();   // gradient per voxel
        EXPECT_LT(std::abs(F) / gIndex.length(), 1e-5) << "seed " << i;
        EXPECT_NEAR(seeds.normals[i].length(), 1.0, 1e-9);
        EXPECT_GT(seeds.normals[i].dot(g) * field.outsideSign(), 0.0);
    }
}

TEST(Seeding, PlaneHasOneSeedPerColumnAtTheInterpolatedHeight)
{
    const int n = 10;
    const vpi::Volume vol = dense(n, [](const Vec3d& p) { return 6.3 - p.z(); }, 0.5);
    const vpi::Field field(vol, 2.0);   // crossing at z = 4.3 voxels
    const vpi::Seeds seeds = vpi::seedParticles(field);
    ASSERT_EQ(seeds.positions.size(), size_t(n * n));
    EXPECT_EQ(seeds.positions.size(), countCrossingEdges(vol, 2.0, field.openBoundary()));
    for (const Vec3d& p : seeds.positions) EXPECT_NEAR(p.z(), 4.3 * 0.5, 1e-5 * 0.5);
    // Fog: the inside is where the value is above s (low z), so the outward normal is +z.
    for (const Vec3d& nrm : seeds.normals) EXPECT_NEAR(nrm.z(), 1.0, 1e-9);
    expectOnSurface(field, seeds);
}

TEST(Seeding, AnalyticSphereMatchesTheCrossingEdgeCount)
{
    const vpi::Volume vol = dense(24, [](const Vec3d& p) { return (p - Vec3d(11.3, 12.1, 11.7)).length(); });
    const vpi::Field field(vol, 8.4);
    const vpi::Seeds seeds = vpi::seedParticles(field);
    EXPECT_GT(seeds.positions.size(), 1000u);
    EXPECT_EQ(seeds.positions.size(), countCrossingEdges(vol, 8.4, field.openBoundary()));
    expectOnSurface(field, seeds);
}

TEST(Seeding, LevelSetSphereMatchesTheCrossingEdgeCount)
{
    auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(9.7f, openvdb::Vec3f(0.3f, -0.2f, 0.1f), 0.5f);
    const vpi::Volume vol = vpi::makeVolume(g);
    const vpi::Field field(vol, 0.0);
    const vpi::Seeds seeds = vpi::seedParticles(field);
    EXPECT_EQ(seeds.positions.size(), countCrossingEdges(vol, 0.0, field.openBoundary()));
    expectOnSurface(field, seeds);
}

TEST(Seeding, SameSeedsAtAnyThreadCount)
{
    auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(30.f, openvdb::Vec3f(0.f), 0.5f);
    const vpi::Volume vol = vpi::makeVolume(g);
    const vpi::Field field(vol, 0.0);
    vpi::Seeds one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = vpi::seedParticles(field);
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = vpi::seedParticles(field);
    }
    ASSERT_EQ(one.positions.size(), two.positions.size());
    EXPECT_TRUE(one.positions == two.positions);
    EXPECT_TRUE(one.normals == two.normals);
}

TEST(Seeding, NoCrossingGivesNoSeeds)
{
    const vpi::Volume vol = dense(6, [](const Vec3d& p) { return p.x(); });
    const vpi::Field field(vol, 100.0);
    EXPECT_TRUE(vpi::seedParticles(field).positions.empty());
}

TEST(Seeding, SparseMaskIsSeededBetweenActiveAndInactiveVoxels)
{
    // A binary mask (255 inside and active, the outside inactive at 0): every crossing edge
    // has one inactive end, whose value is data (a closed boundary); told open, none is seeded.
    auto g = openvdb::FloatGrid::create(0.f);
    g->setGridClass(openvdb::GRID_FOG_VOLUME);
    auto acc = g->getAccessor();
    for (int i = -6; i <= 6; ++i)
        for (int j = -6; j <= 6; ++j)
            for (int k = -6; k <= 6; ++k)
                if (i * i + j * j + k * k <= 36) acc.setValueOn(Coord(i, j, k), 255.f);
    const vpi::Volume vol = vpi::makeVolume(g, "mask");
    const vpi::Field field(vol, 127.5);
    ASSERT_FALSE(field.openBoundary());
    const vpi::Seeds seeds = vpi::seedParticles(field);
    EXPECT_GT(seeds.positions.size(), 500u);
    EXPECT_EQ(seeds.positions.size(), countCrossingEdges(vol, 127.5, false));
    EXPECT_EQ(vpi::countSeeds(field), seeds.positions.size());
    expectOnSurface(field, seeds);
    const vpi::Field open(vol, 127.5, vpi::Boundary::Open);
    EXPECT_TRUE(vpi::seedParticles(open).positions.empty());
    EXPECT_EQ(vpi::countSeeds(open), 0u);
}

TEST(Seeding, CountEqualsTheSeeds)
{
    auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(12.f, openvdb::Vec3f(0.f), 0.5f);
    const vpi::Field field(vpi::makeVolume(g), 0.0);
    EXPECT_EQ(vpi::countSeeds(field), vpi::seedParticles(field).positions.size());
}

TEST(Seeding, ProgressIsToldAndCanCancel)
{
    auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(12.f, openvdb::Vec3f(0.f), 0.5f);
    std::vector<double> fractions;
    const vpi::Progress record = [&](const char* stage, double f) {
        EXPECT_STREQ(stage, "gradients");
        fractions.push_back(f);
        return true;
    };
    const vpi::Field field(vpi::makeVolume(g), 0.0, vpi::Boundary::Auto, record);
    ASSERT_FALSE(fractions.empty());
    EXPECT_DOUBLE_EQ(fractions.back(), 1.0);
    EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end()));
    fractions.clear();
    const vpi::Seeds seeds = vpi::seedParticles(field, [&](const char* stage, double f) {
        EXPECT_STREQ(stage, "seeding");
        fractions.push_back(f);
        return true;
    });
    EXPECT_FALSE(seeds.positions.empty());
    ASSERT_FALSE(fractions.empty());
    EXPECT_DOUBLE_EQ(fractions.back(), 1.0);
    const vpi::Progress cancel = [](const char*, double) { return false; };
    try {
        vpi::seedParticles(field, cancel);
        ADD_FAILURE() << "not cancelled";
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::Cancelled);
    }
    EXPECT_THROW(vpi::Field(vpi::makeVolume(g), 0.0, vpi::Boundary::Auto, cancel), vpi::Error);
}

} // namespace
