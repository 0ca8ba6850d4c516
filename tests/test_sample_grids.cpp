// Tests of sampling other grids at points (sample_grids.h): exact on linear fields, through any
// transform, vectors and staggered vectors, the spec list, and the errors naming file and grid.
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/sample_grids.h"

#include "scratch_dir.h"

#include <gtest/gtest.h>
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>
#include <tbb/global_control.h>

#include <random>

using Vec3d = openvdb::math::Vec3d;
using vpi::SampleSpec;

namespace {

/// World-space linear function the grids hold: trilinear sampling reproduces it exactly.
double linear(const Vec3d& w) { return 0.5 + 2.0 * w.x() - 1.5 * w.y() + 0.25 * w.z(); }

/// A grid of @a GridT holding f(world position of each voxel) over a block around the origin,
/// with a rotated, scaled and offset transform.
template<typename GridT, typename F>
typename GridT::Ptr filledGrid(F f, const std::string& name)
{
    auto xform = openvdb::math::Transform::createLinearTransform(0.3);
    xform->postRotate(0.4, openvdb::math::Z_AXIS);
    xform->postTranslate(Vec3d(0.1, -0.2, 0.05));
    auto grid = GridT::create();
    grid->setTransform(xform);
    grid->setName(name);
    auto acc = grid->getAccessor();
    for (int i = -20; i <= 20; ++i)
        for (int j = -20; j <= 20; ++j)
            for (int k = -20; k <= 20; ++k) {
                const openvdb::Coord c(i, j, k);
                acc.setValue(c, f(xform->indexToWorld(c)));
            }
    return grid;
}

std::vector<Vec3d> randomPoints(std::size_t n)
{
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-3.0, 3.0);
    std::vector<Vec3d> p;
    for (std::size_t i = 0; i < n; ++i) p.emplace_back(u(rng), u(rng), u(rng));
    return p;
}

class SampleGrids : public ::testing::Test
{
protected:
    static void SetUpTestSuite() { openvdb::initialize(); }
};

} // namespace

TEST_F(SampleGrids, ScalarGridsReproduceALinearFieldAtAnyPoint)
{
    const auto points = randomPoints(2000);
    const auto f = filledGrid<openvdb::FloatGrid>([](const Vec3d& w) { return float(linear(w)); }, "temperature");
    const auto d = filledGrid<openvdb::DoubleGrid>([](const Vec3d& w) { return linear(w); }, "density");
    for (const openvdb::GridBase* g : {static_cast<const openvdb::GridBase*>(f.get()),
                                       static_cast<const openvdb::GridBase*>(d.get())}) {
        const vpi::VertexAttribute a = vpi::sampleGrid(*g, points, "t");
        ASSERT_EQ(a.components, 1);
        ASSERT_EQ(a.values.size(), points.size());
        for (std::size_t i = 0; i < points.size(); ++i)
            ASSERT_NEAR(a.values[i], linear(points[i]), 2e-5) << g->getName() << " at point " << i;
    }
}

TEST_F(SampleGrids, VectorGridsGiveThreeComponentsAndStaggeredOnesAreReadAtTheirFaces)
{
    const auto points = randomPoints(500);
    auto vec = [](const Vec3d& w) { return openvdb::Vec3f(float(linear(w)), float(2.0 * w.x()), -1.0f); };
    const auto v = filledGrid<openvdb::Vec3SGrid>(vec, "vel");
    const vpi::VertexAttribute a = vpi::sampleGrid(*v, points, "v");
    ASSERT_EQ(a.components, 3);
    ASSERT_EQ(a.values.size(), 3 * points.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
        ASSERT_NEAR(a.values[3 * i], linear(points[i]), 2e-5);
        ASSERT_NEAR(a.values[3 * i + 1], 2.0 * points[i].x(), 2e-5);
        ASSERT_NEAR(a.values[3 * i + 2], -1.0, 1e-6);
    }
    // A MAC grid: component c of voxel ijk lives at the face centre ijk - e_c / 2. Filled so
    // that every component is the linear function at its face, the staggered sampler is exact.
    auto mac = openvdb::Vec3DGrid::create();
    mac->setTransform(openvdb::math::Transform::createLinearTransform(0.25));
    mac->setGridClass(openvdb::GRID_STAGGERED);
    auto acc = mac->getAccessor();
    for (int i = -16; i <= 16; ++i)
        for (int j = -16; j <= 16; ++j)
            for (int k = -16; k <= 16; ++k) {
                const Vec3d c(i, j, k);
                Vec3d value;
                for (int axis = 0; axis < 3; ++axis) {
                    Vec3d face = c;
                    face[axis] -= 0.5;
                    value[axis] = linear(mac->transform().indexToWorld(face)) + axis;
                }
                acc.setValue(openvdb::Coord(i, j, k), value);
            }
    const vpi::VertexAttribute s = vpi::sampleGrid(*mac, points, "vel");
    for (std::size_t i = 0; i < points.size(); ++i)
        for (int axis = 0; axis < 3; ++axis)
            ASSERT_NEAR(s.values[3 * i + std::size_t(axis)], linear(points[i]) + axis, 1e-5)
                << "point " << i << ", component " << axis;
}

TEST_F(SampleGrids, SameValuesAtAnyThreadCount)
{
    const auto points = randomPoints(20000);
    const auto f = filledGrid<openvdb::FloatGrid>([](const Vec3d& w) { return float(std::sin(w.x()) * w.y()); }, "t");
    std::vector<float> one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = vpi::sampleGrid(*f, points, "t").values;
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = vpi::sampleGrid(*f, points, "t").values;
    }
    EXPECT_EQ(one, two);
}

TEST_F(SampleGrids, SpecListsNameGridAndAttribute)
{
    const auto specs = vpi::parseSampleSpecs("vel:v,temperature");
    ASSERT_EQ(specs.size(), 2u);
    EXPECT_EQ(specs[0].grid, "vel");
    EXPECT_EQ(specs[0].name, "v");
    EXPECT_EQ(specs[1].grid, "temperature");
    EXPECT_EQ(specs[1].name, "temperature");
    for (const char* bad : {"", "vel,", ",vel", "vel:", "vel:v v", "vel,vel", "a:t,t"}) {
        try {
            vpi::parseSampleSpecs(bad);
            ADD_FAILURE() << "'" << bad << "' accepted";
        } catch (const vpi::Error& e) {
            EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidSetting) << bad;
        }
    }
}

TEST_F(SampleGrids, FilesGiveTheirGridsOrAnErrorNamingFileAndGrid)
{
    vpi_test::ScratchDir dir("sample_grids");
    const std::string path = dir.path("sim.vdb");
    const auto t = filledGrid<openvdb::FloatGrid>([](const Vec3d& w) { return float(linear(w)); }, "temperature");
    auto flags = openvdb::Int32Grid::create();
    flags->setName("flags");
    openvdb::io::File(path).write({t, flags});

    const auto points = randomPoints(10);
    const auto specs = vpi::parseSampleSpecs("temperature:temp");
    const auto attrs = vpi::sampleGrids(vpi::loadSampleGrids(path, specs), specs, points);
    ASSERT_EQ(attrs.size(), 1u);
    EXPECT_EQ(attrs[0].name, "temp");
    EXPECT_NEAR(attrs[0].values[3], linear(points[3]), 2e-5);

    auto message = [&](const std::string& list) {
        try {
            vpi::loadSampleGrids(path, vpi::parseSampleSpecs(list));
        } catch (const vpi::Error& e) {
            EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidInput);
            return std::string(e.what());
        }
        return std::string("no error");
    };
    const std::string missing = message("vel");
    EXPECT_NE(missing.find(path), std::string::npos) << missing;
    EXPECT_NE(missing.find("'vel'"), std::string::npos) << missing;
    EXPECT_NE(missing.find("'temperature' (float)"), std::string::npos) << missing;
    const std::string type = message("flags");
    EXPECT_NE(type.find("'flags'"), std::string::npos) << type;
    EXPECT_NE(type.find("int32"), std::string::npos) << type;
    EXPECT_NE(message("x").find("no grid"), std::string::npos);
    const std::string none = [&] {
        try {
            vpi::loadSampleGrids(dir.path("absent.vdb"), specs);
        } catch (const vpi::Error& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    }();
    EXPECT_NE(none.find("absent.vdb"), std::string::npos) << none;
}
