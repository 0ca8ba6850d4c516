// Tests for point_io.h: the PointDataGrid's attributes, values, order and file round trip.
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/geometry.h"
#include "vdb_particle_iso/point_io.h"

#include "scratch_dir.h"

#include <gtest/gtest.h>

#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>
#include <openvdb/points/PointCount.h>
#include <openvdb/points/PointDataGrid.h>

#include <tbb/global_control.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>


using vpi::Error;
using vpi::Particles;
using Vec3d = openvdb::math::Vec3d;

namespace {

/// @a n particles on a sphere (Fibonacci lattice) of radius 1 around (0.3, -0.2, 0.1), with
/// radii from 0.05 to 0.1 (median 0.075) and curvature varying by particle.
Particles sphereParticles(std::size_t n)
{
    Particles p;
    const Vec3d c(0.3, -0.2, 0.1);
    const double golden = vpi::kPi * (3.0 - std::sqrt(5.0));
    for (std::size_t i = 0; i < n; ++i) {
        const double z = 1.0 - (2.0 * double(i) + 1.0) / double(n);
        const double r = std::sqrt(1.0 - z * z);
        const Vec3d d(r * std::cos(golden * double(i)), r * std::sin(golden * double(i)), z);
        p.positions.push_back(c + d);
        p.normals.push_back(d);
        p.radius.push_back(0.05 + 0.05 * double(i) / double(n - 1));
        p.desiredRadius.push_back(0.075);
        p.curvature.push_back(-1.0 + 0.001 * double(i));
        p.onBoundary.push_back(0);
    }
    p.neighbors.resize(n);
    return p;
}

struct Point
{
    Vec3d position;
    openvdb::Vec3f normal;
    float pscale, curvature;
    openvdb::Coord voxel;
};

/// All points of @a grid in storage order (leaf, voxel, index).
std::vector<Point> readPoints(const openvdb::points::PointDataGrid& grid)
{
    using namespace openvdb;
    std::vector<Point> out;
    for (auto leaf = grid.tree().cbeginLeaf(); leaf; ++leaf) {
        points::AttributeHandle<Vec3f> P(leaf->constAttributeArray("P"));
        points::AttributeHandle<Vec3f> N(leaf->constAttributeArray("N"));
        points::AttributeHandle<float> S(leaf->constAttributeArray("pscale"));
        points::AttributeHandle<float> C(leaf->constAttributeArray("curvature"));
        for (auto idx = leaf->beginIndexOn(); idx; ++idx) {
            const Vec3d ijk = idx.getCoord().asVec3d();
            Point pt;
            pt.position = grid.transform().indexToWorld(ijk + Vec3d(P.get(*idx)));
            pt.normal = N.get(*idx);
            pt.pscale = S.get(*idx);
            pt.curvature = C.get(*idx);
            pt.voxel = idx.getCoord();
            out.push_back(pt);
        }
    }
    return out;
}

/// The particle nearest to @a x (brute force; the test sets are small).
std::size_t nearest(const Particles& p, const Vec3d& x)
{
    std::size_t best = 0;
    double bestD = 1e300;
    for (std::size_t i = 0; i < p.size(); ++i) {
        const double d = (p.positions[i] - x).lengthSqr();
        if (d < bestD) { bestD = d; best = i; }
    }
    return best;
}

openvdb::points::PointDataGrid::Ptr readBack(const std::string& path)
{
    openvdb::io::File file(path);
    file.open();
    openvdb::GridBase::Ptr base = file.readGrid("particles");
    file.close();
    return openvdb::gridPtrCast<openvdb::points::PointDataGrid>(base);
}

/// Check that @a pts are exactly the particles of @a p (same count, values, one point each)
/// and that inside each voxel the particle ids increase.
void expectSameParticles(const std::vector<Point>& pts, const Particles& p)
{
    ASSERT_EQ(pts.size(), p.size());
    std::vector<int> seen(p.size(), 0);
    std::size_t prevId = 0;
    openvdb::Coord prevVoxel(std::numeric_limits<int>::min());
    for (const Point& pt : pts) {
        const std::size_t i = nearest(p, pt.position);
        ++seen[i];
        // P is stored as a float offset from the voxel center: error ~ 1e-7 * voxel size
        EXPECT_LT((pt.position - p.positions[i]).length(), 1e-6);
        EXPECT_EQ(pt.normal, openvdb::Vec3f(p.normals[i]));
        EXPECT_EQ(pt.pscale, float(p.radius[i]));
        EXPECT_EQ(pt.curvature, float(p.curvature[i]));
        if (pt.voxel == prevVoxel) {
            EXPECT_GT(i, prevId) << "ids not increasing inside a voxel";
        }
        prevVoxel = pt.voxel;
        prevId = i;
    }
    for (std::size_t i = 0; i < p.size(); ++i) EXPECT_EQ(seen[i], 1) << "particle " << i;
}

class PointIo : public ::testing::Test
{
protected:
    static void SetUpTestSuite() { openvdb::initialize(); }
};

} // namespace

TEST_F(PointIo, GridHasTheAttributesAndValues)
{
    const Particles p = sphereParticles(700);
    const auto fieldXform = openvdb::math::Transform::createLinearTransform(0.05);
    const auto grid = vpi::makePointDataGrid(p, *fieldXform);
    ASSERT_TRUE(grid);
    EXPECT_EQ(grid->getName(), "particles");
    EXPECT_EQ(openvdb::points::pointCount(grid->tree()), p.size());

    auto leaf = grid->tree().cbeginLeaf();
    ASSERT_TRUE(leaf);
    const auto& desc = leaf->attributeSet().descriptor();
    using openvdb::points::TypedAttributeArray;
    EXPECT_EQ(desc.size(), 4u);
    EXPECT_EQ(desc.valueType(desc.find("P")), openvdb::typeNameAsString<openvdb::Vec3f>());
    EXPECT_EQ(desc.valueType(desc.find("N")), openvdb::typeNameAsString<openvdb::Vec3f>());
    EXPECT_EQ(desc.valueType(desc.find("pscale")), openvdb::typeNameAsString<float>());
    EXPECT_EQ(desc.valueType(desc.find("curvature")), openvdb::typeNameAsString<float>());

    expectSameParticles(readPoints(*grid), p);
}

TEST_F(PointIo, VoxelSizeIsAMultipleOfTheFieldVoxelNearFourMedianRadii)
{
    const Particles p = sphereParticles(701);   // median radius 0.075
    // 4 * 0.075 / 0.05 = 6 field voxels per point voxel
    auto xform = vpi::pointGridTransform(p, *openvdb::math::Transform::createLinearTransform(0.05));
    EXPECT_NEAR(xform->voxelSize()[0], 0.3, 1e-12);
    EXPECT_TRUE(xform->hasUniformScale());
    // field voxels coarser than the target: one field voxel per point voxel
    xform = vpi::pointGridTransform(p, *openvdb::math::Transform::createLinearTransform(0.5));
    EXPECT_NEAR(xform->voxelSize()[0], 0.5, 1e-12);
    // the field's translation is kept (point voxels are blocks of field voxels)
    auto shifted = openvdb::math::Transform::createLinearTransform(0.05);
    shifted->postTranslate(Vec3d(0.01, 0.02, 0.03));
    xform = vpi::pointGridTransform(p, *shifted);
    EXPECT_LT((xform->indexToWorld(Vec3d(0)) - Vec3d(0.01, 0.02, 0.03)).length(), 1e-12);
    EXPECT_LT((xform->indexToWorld(Vec3d(1, 0, 0)) - Vec3d(0.31, 0.02, 0.03)).length(), 1e-12);
    // seeds (radius = one voxel): 4 voxels
    Particles seeds = sphereParticles(50);
    for (auto& r : seeds.radius) r = 0.05;
    xform = vpi::pointGridTransform(seeds, *openvdb::math::Transform::createLinearTransform(0.05));
    EXPECT_NEAR(xform->voxelSize()[0], 0.2, 1e-12);
}

TEST_F(PointIo, OrderDoesNotDependOnTheThreadCount)
{
    const Particles p = sphereParticles(3000);
    const auto fieldXform = openvdb::math::Transform::createLinearTransform(0.02);
    std::vector<Point> one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = readPoints(*vpi::makePointDataGrid(p, *fieldXform));
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = readPoints(*vpi::makePointDataGrid(p, *fieldXform));
    }
    ASSERT_EQ(one.size(), two.size());
    for (std::size_t i = 0; i < one.size(); ++i) {
        EXPECT_EQ(one[i].position, two[i].position) << i;
        EXPECT_EQ(one[i].curvature, two[i].curvature) << i;
    }
}

TEST_F(PointIo, FileRoundTripThroughIoFile)
{
    const Particles p = sphereParticles(500);
    const auto fieldXform = openvdb::math::Transform::createLinearTransform(0.05);
    const vpi_test::ScratchDir scratch{"point_io"};
    const std::string path = scratch.path("round.vdb");
    vpi::writePoints(path, p, *fieldXform);
    const auto grid = readBack(path);
    ASSERT_TRUE(grid);
    EXPECT_EQ(openvdb::points::pointCount(grid->tree()), p.size());
    expectSameParticles(readPoints(*grid), p);
}

TEST_F(PointIo, EmptyParticleSetGivesAValidFileWithAnEmptyGrid)
{
    const vpi_test::ScratchDir scratch{"point_io"};
    const std::string path = scratch.path("empty.vdb");
    vpi::writePoints(path, Particles(), *openvdb::math::Transform::createLinearTransform(0.1));
    const auto grid = readBack(path);
    ASSERT_TRUE(grid);
    EXPECT_EQ(openvdb::points::pointCount(grid->tree()), 0u);
    EXPECT_TRUE(grid->empty());
}

TEST_F(PointIo, BadInputAndUnwritablePathAreReported)
{
    Particles p = sphereParticles(10);
    p.curvature.pop_back();
    const auto xform = openvdb::math::Transform::createLinearTransform(0.1);
    try {
        vpi::makePointDataGrid(p, *xform);
        ADD_FAILURE() << "no exception";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), Error::Kind::Internal);
    }
    const std::string bad = "/nonexistent/dir/points.vdb";
    try {
        vpi::writePoints(bad, sphereParticles(10), *xform);
        ADD_FAILURE() << "no exception";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), Error::Kind::IO);
        EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
}

TEST_F(PointIo, VdbPrintReadsTheFile)
{
    if (std::system("command -v vdb_print > /dev/null 2>&1") != 0) GTEST_SKIP() << "vdb_print not installed";
    const vpi_test::ScratchDir scratch{"point_io"};
    const std::string path = scratch.path("print.vdb"), out = scratch.path("print.txt");
    vpi::writePoints(path, sphereParticles(200), *openvdb::math::Transform::createLinearTransform(0.05));
    const int rc = std::system(("vdb_print -l " + path + " > " + out + " 2>&1").c_str());
    std::ifstream is(out);
    const std::string text((std::istreambuf_iterator<char>(is)), std::istreambuf_iterator<char>());
    EXPECT_EQ(rc, 0) << text;
    EXPECT_NE(text.find("particles"), std::string::npos) << text;
    EXPECT_NE(text.find("ptdataidx"), std::string::npos) << text;
}

TEST_F(PointIo, IdenticalParticlesGiveByteIdenticalFiles)
{
    // The archive's UUID is derived from the content, so reruns compare equal byte for byte.
    const vpi_test::ScratchDir scratch{"point_io"};
    const std::string a = scratch.path("a.vdb"), b = scratch.path("b.vdb"), c = scratch.path("c.vdb");
    const auto xform = openvdb::math::Transform::createLinearTransform(0.05);
    vpi::writePoints(a, sphereParticles(400), *xform);
    vpi::writePoints(b, sphereParticles(400), *xform);
    vpi::writePoints(c, sphereParticles(401), *xform);
    const auto slurp = [](const std::string& path) {
        std::ifstream is(path, std::ios::binary);
        return std::string((std::istreambuf_iterator<char>(is)), std::istreambuf_iterator<char>());
    };
    const std::string bytesA = slurp(a), bytesB = slurp(b), bytesC = slurp(c);
    ASSERT_GT(bytesA.size(), 57u);
    ASSERT_EQ(bytesA.size(), bytesB.size());
    const auto diff = std::mismatch(bytesA.begin(), bytesA.end(), bytesB.begin());
    EXPECT_TRUE(diff.first == bytesA.end()) << "first difference at byte " << (diff.first - bytesA.begin());
    // The UUID (bytes 21..56) is a well-formed version-8 UUID that differs with the content.
    const std::string uuidA = bytesA.substr(21, 36), uuidC = bytesC.substr(21, 36);
    EXPECT_NE(uuidA, uuidC);
    for (std::size_t k = 0; k < uuidA.size(); ++k) {
        if (k == 8 || k == 13 || k == 18 || k == 23) {
            EXPECT_EQ(uuidA[k], '-') << uuidA;
        } else {
            EXPECT_TRUE(std::isxdigit(static_cast<unsigned char>(uuidA[k]))) << uuidA;
        }
    }
    EXPECT_EQ(uuidA[14], '8') << uuidA;
    // OpenVDB reads the file and reports the UUID.
    openvdb::io::File file(a);
    file.open();
    EXPECT_EQ(file.getUniqueTag(), uuidA);
    file.close();
    const auto grid = readBack(a);
    ASSERT_TRUE(grid);
    expectSameParticles(readPoints(*grid), sphereParticles(400));
}

// Attributes become float and Vec3f point attributes of their names, each point keeping its
// particle's values; a name already taken is refused.
TEST_F(PointIo, AttributesAreWrittenWithTheirParticles)
{
    const Particles p = sphereParticles(300);
    const auto fieldXform = openvdb::math::Transform::createLinearTransform(0.05);
    vpi::VertexAttribute temp{"temperature", 1, {}}, vel{"v", 3, {}};
    for (std::size_t i = 0; i < p.size(); ++i) {
        temp.values.push_back(float(p.positions[i].z()));
        for (int c = 0; c < 3; ++c) vel.values.push_back(float(p.positions[i][c]) * 2.0f);
    }
    const auto grid = vpi::makePointDataGrid(p, *fieldXform, {temp, vel});
    std::size_t seen = 0;
    for (auto leaf = grid->tree().cbeginLeaf(); leaf; ++leaf) {
        openvdb::points::AttributeHandle<openvdb::Vec3f> P(leaf->constAttributeArray("P"));
        openvdb::points::AttributeHandle<float> T(leaf->constAttributeArray("temperature"));
        openvdb::points::AttributeHandle<openvdb::Vec3f> V(leaf->constAttributeArray("v"));
        for (auto idx = leaf->beginIndexOn(); idx; ++idx, ++seen) {
            const Vec3d x = grid->transform().indexToWorld(idx.getCoord().asVec3d() + Vec3d(P.get(*idx)));
            const std::size_t i = nearest(p, x);
            EXPECT_EQ(T.get(*idx), temp.values[i]);
            for (int c = 0; c < 3; ++c) EXPECT_EQ(V.get(*idx)[c], vel.values[3 * i + std::size_t(c)]);
        }
    }
    EXPECT_EQ(seen, p.size());
    vpi::VertexAttribute taken{"pscale", 1, std::vector<float>(p.size(), 0.0f)};
    try {
        vpi::makePointDataGrid(p, *fieldXform, {taken});
        ADD_FAILURE() << "a second pscale accepted";
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidSetting);
    }
}
