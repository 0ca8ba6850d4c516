// The bundled sample volumes: exact layouts and values where the math gives them, and the
// topology each sample is meant to have (components, Euler characteristic of volumeToMesh).
#include "samples/samples.h"
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/volume.h"

#include <openvdb/tools/VolumeToMesh.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <functional>
#include <map>
#include <numeric>
#include <set>
#include <unistd.h>
#include <vector>

namespace fs = std::filesystem;
namespace s = vpi::samples;
using openvdb::Coord;
using openvdb::Vec3d;

namespace {

struct Topology
{
    size_t vertices = 0, edges = 0, faces = 0, components = 0;
    long euler() const { return long(vertices) - long(edges) + long(faces); }
};

/// volumeToMesh at adaptivity 0, quads split into two triangles; V counts used points only.
Topology meshTopology(const openvdb::FloatGrid& grid, double isovalue)
{
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(grid, points, tris, quads, isovalue, 0.0);
    std::vector<std::array<uint32_t, 3>> faces;
    for (const auto& t : tris) faces.push_back({t[0], t[1], t[2]});
    for (const auto& q : quads) {
        faces.push_back({q[0], q[1], q[2]});
        faces.push_back({q[0], q[2], q[3]});
    }
    std::vector<uint32_t> parent(points.size());
    std::iota(parent.begin(), parent.end(), 0u);
    std::function<uint32_t(uint32_t)> find = [&](uint32_t a) {
        while (parent[a] != a) a = parent[a] = parent[parent[a]];
        return a;
    };
    std::set<std::pair<uint32_t, uint32_t>> edges;
    std::set<uint32_t> used;
    for (const auto& f : faces) {
        for (int k = 0; k < 3; ++k) {
            const uint32_t a = f[k], b = f[(k + 1) % 3];
            edges.emplace(std::min(a, b), std::max(a, b));
            used.insert(a);
            parent[find(a)] = find(b);
        }
    }
    Topology t;
    t.vertices = used.size();
    t.edges = edges.size();
    t.faces = faces.size();
    std::set<uint32_t> roots;
    for (uint32_t v : used) roots.insert(find(v));
    t.components = roots.size();
    return t;
}

/// Connected components (6-neighbourhood) of the active voxels whose value is above @a s.
size_t componentsAbove(const openvdb::FloatGrid& grid, float s)
{
    std::set<Coord> todo;
    for (auto it = grid.cbeginValueOn(); it; ++it)
        if (*it > s) todo.insert(it.getCoord());
    size_t count = 0;
    while (!todo.empty()) {
        ++count;
        std::vector<Coord> stack{*todo.begin()};
        todo.erase(todo.begin());
        while (!stack.empty()) {
            const Coord c = stack.back();
            stack.pop_back();
            for (int axis = 0; axis < 3; ++axis)
                for (int d : {-1, 1}) {
                    Coord n = c;
                    n[axis] += d;
                    auto found = todo.find(n);
                    if (found != todo.end()) { stack.push_back(n); todo.erase(found); }
                }
        }
    }
    return count;
}

/// Largest |sdf(p)| / voxelSize over the zero crossings p of the grid's samples along every
/// grid edge between two active voxels of opposite sign (linear interpolation); also counts them.
double worstCrossing(const openvdb::FloatGrid& grid, const std::function<double(const Vec3d&)>& sdf,
                     size_t& crossings)
{
    const double h = grid.voxelSize()[0];
    auto acc = grid.getConstAccessor();
    double worst = 0.0;
    crossings = 0;
    for (auto it = grid.cbeginValueOn(); it; ++it) {
        if (!it.isVoxelValue()) continue;
        const Coord c = it.getCoord();
        const float v0 = *it;
        for (int axis = 0; axis < 3; ++axis) {
            Coord n = c;
            n[axis] += 1;
            float v1;
            if (!acc.probeValue(n, v1)) continue;
            if ((v0 < 0.f) == (v1 < 0.f)) continue;
            const double t = double(v0) / (double(v0) - double(v1));
            const Vec3d p = grid.indexToWorld(c.asVec3d() + (n - c).asVec3d() * t);
            worst = std::max(worst, std::abs(sdf(p)) / h);
            ++crossings;
        }
    }
    return worst;
}

double coordinate(int i, double lo, double hi, int n) { return lo + (hi - lo) * i / double(n - 1); }

// ---------------------------------------------------------------------------------------------

TEST(Hyperboloid, DenseBoxAndTransform)
{
    auto g = s::hyperboloid();
    EXPECT_EQ(g->getGridClass(), openvdb::GRID_FOG_VOLUME);
    EXPECT_EQ(g->getName(), "hyperboloid");
    EXPECT_EQ(g->activeVoxelCount(), openvdb::Index64(32 * 32 * 32));
    EXPECT_EQ(g->evalActiveVoxelBoundingBox(), openvdb::CoordBBox(Coord(0), Coord(31)));
    EXPECT_EQ(g->tree().activeTileCount(), openvdb::Index64(0));
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(g->voxelSize()[a], 2.0 / 31.0, 1e-15);
    EXPECT_TRUE(g->transform().isLinear());
    const Vec3d lo = g->indexToWorld(Coord(0)), hi = g->indexToWorld(Coord(31));
    for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(lo[a], -1.0, 1e-12);
        EXPECT_NEAR(hi[a], 1.0, 1e-12);
    }
    // Figure 4's point: the sheets are closer than a cell (2 sqrt(s) on the z axis).
    EXPECT_LT(2.0 * std::sqrt(s::kHyperboloidIso), g->voxelSize()[0]);
    EXPECT_NEAR(2.0 * std::sqrt(s::kHyperboloidIso), 0.0447, 1e-4);
}

TEST(Hyperboloid, ValuesAreTheFormula)
{
    auto g = s::hyperboloid();
    auto acc = g->getConstAccessor();
    size_t checked = 0;
    for (int i = 0; i < 32; ++i)
        for (int j = 0; j < 32; ++j)
            for (int k = 0; k < 32; ++k) {
                const double x = coordinate(i, -1, 1, 32), y = coordinate(j, -1, 1, 32), z = coordinate(k, -1, 1, 32);
                ASSERT_TRUE(acc.isValueOn(Coord(i, j, k)));
                ASSERT_EQ(acc.getValue(Coord(i, j, k)), float(z * z - x * x - y * y)) << i << " " << j << " " << k;
                ++checked;
            }
    EXPECT_EQ(checked, 32768u);
    // Spot checks written out: corners and the two samples nearest the apex.
    EXPECT_EQ(acc.getValue(Coord(0, 0, 0)), -1.f);
    EXPECT_EQ(acc.getValue(Coord(31, 31, 31)), -1.f);
    EXPECT_EQ(acc.getValue(Coord(0, 0, 31)), -1.f);
    EXPECT_FLOAT_EQ(acc.getValue(Coord(15, 15, 0)), float(1.0 - 2.0 * (1.0 / 31) * (1.0 / 31)));
    // The surface is open: inside (F > s) and outside samples both touch the box's faces.
    EXPECT_GT(acc.getValue(Coord(15, 15, 31)), s::kHyperboloidIso);
    EXPECT_LT(acc.getValue(Coord(0, 15, 15)), s::kHyperboloidIso);
    EXPECT_EQ(componentsAbove(*g, float(s::kHyperboloidIso)), 2u);
}

TEST(Hyperboloid, FileKeepsEveryVoxelActive)
{
    vpi::initialize();
    const fs::path file = fs::temp_directory_path() / ("vpi_test_samples_" + std::to_string(::getpid()) + ".vdb");
    auto g = s::hyperboloid();
    {
        openvdb::io::File f(file.string());
        f.setCompression(openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK);
        f.write({g});
        f.close();
    }
    const vpi::Volume v = vpi::loadVolume(file.string());
    fs::remove(file);
    EXPECT_FALSE(v.levelSet);
    EXPECT_EQ(v.gridName, "hyperboloid");
    EXPECT_EQ(v.grid->activeVoxelCount(), openvdb::Index64(32768));
    // Extremes at the samples nearest x = y = +-1, z = 0 and z = +-1, x = y = 0.
    const double d = 1.0 / 31.0;
    EXPECT_NEAR(v.minValue, d * d - 2.0, 1e-6);
    EXPECT_NEAR(v.maxValue, 1.0 - 2.0 * d * d, 1e-6);
    auto a = g->getConstAccessor();
    for (auto it = v.grid->cbeginValueOn(); it; ++it) ASSERT_EQ(*it, a.getValue(it.getCoord()));
}

TEST(Hydrogen, DenseNormalisedThreeComponents)
{
    auto g = s::hydrogen();
    EXPECT_EQ(g->getGridClass(), openvdb::GRID_FOG_VOLUME);
    EXPECT_EQ(g->activeVoxelCount(), openvdb::Index64(64 * 64 * 64));
    EXPECT_EQ(g->evalActiveVoxelBoundingBox(), openvdb::CoordBBox(Coord(0), Coord(63)));
    EXPECT_NEAR(g->voxelSize()[0], 48.0 / 63.0, 1e-15);
    EXPECT_NEAR(g->indexToWorld(Coord(0))[0], -24.0, 1e-12);
    EXPECT_NEAR(g->indexToWorld(Coord(63))[2], 24.0, 1e-12);
    float lo = 1e30f, hi = -1e30f, boundaryMax = 0.f;
    for (auto it = g->cbeginValueOn(); it; ++it) {
        lo = std::min(lo, *it);
        hi = std::max(hi, *it);
        const Coord c = it.getCoord();
        if (std::min({c.x(), c.y(), c.z()}) == 0 || std::max({c.x(), c.y(), c.z()}) == 63) boundaryMax = std::max(boundaryMax, *it);
    }
    EXPECT_EQ(hi, 1.f);
    EXPECT_GE(lo, 0.f);
    EXPECT_LT(boundaryMax, 0.2f * float(s::kHydrogenIso));   // the isosurface is closed, well inside
    // psi^2 at one sample, by the formula.
    const double x = coordinate(40, -24, 24, 64), y = coordinate(31, -24, 24, 64), z = coordinate(45, -24, 24, 64);
    const double r = std::sqrt(x * x + y * y + z * z);
    const double psi = (3 * z * z - r * r) * std::exp(-r / 3);
    double maxPsi2 = 0;   // the normalisation: largest psi^2 over the samples
    for (int i = 0; i < 64; ++i)
        for (int k = 0; k < 64; ++k) {
            const double xi = coordinate(i, -24, 24, 64), zk = coordinate(k, -24, 24, 64);
            for (int j = 0; j < 64; ++j) {
                const double yj = coordinate(j, -24, 24, 64), r2 = xi * xi + yj * yj + zk * zk;
                const double p = (3 * zk * zk - r2) * std::exp(-std::sqrt(r2) / 3);
                maxPsi2 = std::max(maxPsi2, p * p);
            }
        }
    EXPECT_FLOAT_EQ(g->tree().getValue(Coord(40, 31, 45)), float(psi * psi / maxPsi2));

    EXPECT_EQ(componentsAbove(*g, float(s::kHydrogenIso)), 3u);
    const Topology t = meshTopology(*g, s::kHydrogenIso);
    EXPECT_EQ(t.components, 3u);
    EXPECT_EQ(t.euler(), 2 + 2 + 0) << "two spheres and a torus";
}

TEST(LevelSets, SphereCrossingsOnTheRadius)
{
    for (double voxel : {1.0, 0.5}) {
        auto g = s::sphere(20.0, voxel, 3.0);
        EXPECT_EQ(g->getGridClass(), openvdb::GRID_LEVEL_SET);
        EXPECT_FLOAT_EQ(g->background(), float(3.0 * voxel));
        size_t n = 0;
        const double worst = worstCrossing(*g, [](const Vec3d& p) { return p.length() - 20.0; }, n);
        EXPECT_GT(n, 1000u);
        EXPECT_LT(worst, 0.05) << "voxel " << voxel;
        EXPECT_LT(g->tree().getValue(Coord(0)), 0.f);   // inside filled negative
        const Topology t = meshTopology(*g, 0.0);
        EXPECT_EQ(t.components, 1u);
        EXPECT_EQ(t.euler(), 2);
    }
}

TEST(LevelSets, TorusCrossingsOnTheSurface)
{
    const double R = 20, r = 8;
    auto g = s::torus(R, r, 1.0, 3.0);
    EXPECT_EQ(g->getGridClass(), openvdb::GRID_LEVEL_SET);
    EXPECT_EQ(g->getName(), "torus");
    EXPECT_FLOAT_EQ(g->background(), 3.f);
    size_t n = 0;
    const double worst = worstCrossing(
        *g,
        [&](const Vec3d& p) {
            const double q = std::sqrt(p.x() * p.x() + p.y() * p.y()) - R;
            return std::sqrt(q * q + p.z() * p.z()) - r;
        },
        n);
    EXPECT_GT(n, 1000u);
    EXPECT_LT(worst, 0.05);
    EXPECT_LT(g->tree().getValue(Coord(20, 0, 0)), 0.f);   // inside the tube
    EXPECT_GT(g->tree().getValue(Coord(0, 0, 0)), 0.f);    // the hole
    const Topology t = meshTopology(*g, 0.0);
    EXPECT_EQ(t.components, 1u);
    EXPECT_EQ(t.euler(), 0);
}

TEST(LevelSets, TwoSpheresStaySeparate)
{
    for (double gap : {0.6, 0.2}) {
        auto g = s::twoSpheres(12.0, gap, 1.0, 3.0);
        EXPECT_EQ(g->getGridClass(), openvdb::GRID_LEVEL_SET);
        // The samples in the gap are outside, the nearest ones beside them inside.
        EXPECT_NEAR(g->tree().getValue(Coord(0, 0, 0)), 0.5 * gap, 1e-6);
        EXPECT_LT(g->tree().getValue(Coord(1, 0, 0)), 0.f);
        EXPECT_LT(g->tree().getValue(Coord(-1, 0, 0)), 0.f);
        const Topology t = meshTopology(*g, 0.0);
        EXPECT_EQ(t.components, 2u) << "gap " << gap;
        EXPECT_EQ(t.euler(), 4) << "gap " << gap;
    }
}

TEST(LevelSets, Genus2HasEulerCharacteristicMinus2)
{
    auto g = s::genus2(1.0, 3.0);
    EXPECT_EQ(g->getGridClass(), openvdb::GRID_LEVEL_SET);
    EXPECT_EQ(g->getName(), "genus2");
    const Topology t = meshTopology(*g, 0.0);
    EXPECT_EQ(t.components, 1u);
    EXPECT_EQ(t.euler(), -2);
    // The two holes are outside, the tubes inside.
    EXPECT_GT(g->tree().getValue(Coord(-9, 0, 0)), 0.f);
    EXPECT_GT(g->tree().getValue(Coord(9, 0, 0)), 0.f);
    EXPECT_LT(g->tree().getValue(Coord(-19, 0, 0)), 0.f);
    EXPECT_LT(g->tree().getValue(Coord(0, 0, 0)), 0.f);
}

TEST(LevelSets, ThinNeckIsOneGenus0Surface)
{
    auto g = s::thinNeck(2.5, 1.0, 3.0);
    EXPECT_EQ(g->getGridClass(), openvdb::GRID_LEVEL_SET);
    const Topology t = meshTopology(*g, 0.0);
    EXPECT_EQ(t.components, 1u);
    EXPECT_EQ(t.euler(), 2);
    EXPECT_LT(g->tree().getValue(Coord(0, 0, 0)), 0.f);   // the neck is inside
    EXPECT_GT(g->tree().getValue(Coord(0, 4, 0)), 0.f);   // beside it outside
    // The re-distancing keeps the surface: crossings on the neck's cylinder (|x| < 3) and on the
    // balls away from the fillets (|x| > 16) lie on the analytic surface; the fillets (blend
    // width 1 voxel) are not checked.
    auto field = [](const Vec3d& p) {
        if (std::abs(p.x()) < 3.0) return std::sqrt(p.y() * p.y() + p.z() * p.z()) - 2.5;
        if (std::abs(p.x()) > 16.0) return (p - Vec3d(p.x() < 0 ? -14.0 : 14.0, 0, 0)).length() - 10.0;
        return 0.0;
    };
    size_t n = 0;
    EXPECT_LT(worstCrossing(*g, field, n), 0.05);
    EXPECT_GT(n, 1000u);
    // A true distance: the neck axis sits at -neckRadius.
    EXPECT_NEAR(g->tree().getValue(Coord(0, 0, 0)), -2.5, 0.05);
}

TEST(LevelSets, BadArgumentsThrowSettings)
{
    auto expectSettings = [](const std::function<void()>& f) {
        try {
            f();
            FAIL() << "no error";
        } catch (const vpi::Error& e) {
            EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidSetting) << e.what();
        }
    };
    expectSettings([] { s::sphere(-1.0); });
    expectSettings([] { s::sphere(10.0, 0.0); });
    expectSettings([] { s::torus(5.0, 8.0); });
    expectSettings([] { s::twoSpheres(12.0, 0.0); });
    expectSettings([] { s::thinNeck(10.0); });
    expectSettings([] { s::genus2(1.0, 0.5); });
}

TEST(Model, RealModelIsOneClosedSurface)
{
    if (!s::modelAvailable())
        GTEST_SKIP() << "real model not installed (Debian package " << s::kModelPackage << ")";
    auto g = s::model(100.0);
    EXPECT_EQ(g->getGridClass(), openvdb::GRID_LEVEL_SET);
    EXPECT_EQ(g->getName(), "model");
    const auto box = g->evalActiveVoxelBoundingBox();
    const int across = std::max({box.dim().x(), box.dim().y(), box.dim().z()});
    EXPECT_GE(across, 100);        // 100 voxels plus the band on both sides
    EXPECT_LE(across, 100 + 2 * 3 + 3);
    const Topology t = meshTopology(*g, 0.0);
    EXPECT_EQ(t.components, 1u);
    EXPECT_EQ(t.euler(), 2) << "the bunny (hole-filled) is a sphere topologically";
    // The inside beyond the band is filled with -background.
    size_t insideOff = 0;
    for (auto it = g->cbeginValueOff(); it; ++it)
        if (*it < 0.f) ++insideOff;
    EXPECT_GT(insideOff, 0u);
    // The archive reader names what is missing.
    try {
        s::readTarGzMember(s::kModelArchive, "no/such/member.off");
        FAIL() << "no error";
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidInput);
        EXPECT_NE(std::string(e.what()).find("no/such/member.off"), std::string::npos) << e.what();
    }
}

TEST(Model, MissingArchiveIsAnInputError)
{
    try {
        s::readTarGzMember("/nonexistent/vpi/data.tar.gz", "x.off");
        FAIL() << "no error";
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidInput);
        EXPECT_NE(std::string(e.what()).find("/nonexistent/vpi/data.tar.gz"), std::string::npos) << e.what();
    }
}

} // namespace
