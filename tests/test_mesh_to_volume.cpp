// Meshes to level sets: a cube read from each format (through mesh_io's readMesh; the readers
// themselves are tested in test_mesh_io.cpp) gives the same level set, distances against the
// exact box distance, and refusals of bad settings and of meshes that cannot make a level set.
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/mesh_io.h"
#include "vdb_particle_iso/mesh_to_volume.h"
#include "vdb_particle_iso/volume.h"

#include "scratch_dir.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>

namespace fs = std::filesystem;
using openvdb::Vec3d;

namespace {

class MeshToVolumeTest : public ::testing::Test
{
protected:
    void SetUp() override { vpi::initialize(); }

    std::string write(const std::string& name, const std::string& text) const
    {
        const std::string p = scratch.path(name);
        std::ofstream(p, std::ios::binary) << text;
        return p;
    }

    vpi_test::ScratchDir scratch{"mesh"};
};

// The cube [-1,1]^3: 8 corners, 6 outward quads.
const double kCorners[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1},
                               {-1, -1, 1},  {1, -1, 1},  {1, 1, 1},  {-1, 1, 1}};
const int kQuads[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {2, 3, 7, 6}, {1, 2, 6, 5}, {0, 4, 7, 3}};

std::string cubeOff()
{
    std::string s = "OFF\n# a cube\n8 6 0\n";
    for (const auto& c : kCorners) s += std::to_string(c[0]) + " " + std::to_string(c[1]) + " " + std::to_string(c[2]) + "\n";
    for (const auto& q : kQuads) s += "4 " + std::to_string(q[0]) + " " + std::to_string(q[1]) + " " + std::to_string(q[2]) + " " + std::to_string(q[3]) + "\n";
    return s;
}

/// The same cube as OBJ, with negative (relative) indices and v/vt/vn forms, as triangles.
std::string cubeObj()
{
    std::string s = "# cube\no cube\n";
    for (const auto& c : kCorners) s += "v " + std::to_string(c[0]) + " " + std::to_string(c[1]) + " " + std::to_string(c[2]) + "\n";
    s += "vn 0 0 1\n";
    for (const auto& q : kQuads) {
        auto rel = [](int i) { return std::to_string(i - 8); };   // -8 .. -1
        s += "f " + rel(q[0]) + "/1/1 " + std::to_string(q[1] + 1) + "//1 " + std::to_string(q[2] + 1) + "\n";
        s += "f " + std::to_string(q[0] + 1) + " " + std::to_string(q[2] + 1) + " " + std::to_string(q[3] + 1) + "\n";
    }
    return s;
}

std::string cubeStlBinary()
{
    std::string s(80, ' ');
    const uint32_t n = 12;
    s.append(reinterpret_cast<const char*>(&n), 4);
    for (const auto& q : kQuads) {
        for (const auto& tri : {std::array<int, 3>{q[0], q[1], q[2]}, std::array<int, 3>{q[0], q[2], q[3]}}) {
            float rec[12] = {0};
            for (int c = 0; c < 3; ++c)
                for (int a = 0; a < 3; ++a) rec[3 + 3 * c + a] = float(kCorners[tri[c]][a]);
            s.append(reinterpret_cast<const char*>(rec), 48);
            s.append(2, '\0');
        }
    }
    return s;
}

std::string cubeStlAscii()
{
    std::string s = "solid cube\n";
    for (const auto& q : kQuads)
        for (const auto& tri : {std::array<int, 3>{q[0], q[1], q[2]}, std::array<int, 3>{q[0], q[2], q[3]}}) {
            s += " facet normal 0 0 0\n  outer loop\n";
            for (int c : tri)
                s += "   vertex " + std::to_string(kCorners[c][0]) + " " + std::to_string(kCorners[c][1]) + " " + std::to_string(kCorners[c][2]) + "\n";
            s += "  endloop\n endfacet\n";
        }
    return s + "endsolid cube\n";
}

double boxSdf(const Vec3d& p)
{
    const Vec3d q(std::abs(p.x()) - 1, std::abs(p.y()) - 1, std::abs(p.z()) - 1);
    const Vec3d outside(std::max(q.x(), 0.0), std::max(q.y(), 0.0), std::max(q.z(), 0.0));
    return outside.length() + std::min(std::max(q.x(), std::max(q.y(), q.z())), 0.0);
}

void expectCubeLevelSet(const openvdb::FloatGrid& g, double voxelsAcross)
{
    EXPECT_EQ(g.getGridClass(), openvdb::GRID_LEVEL_SET);
    EXPECT_EQ(g.getName(), "surface");
    const double h = 2.0 / voxelsAcross;
    EXPECT_NEAR(g.voxelSize()[0], h, 1e-12);
    EXPECT_FLOAT_EQ(g.background(), float(3 * h));
    size_t n = 0;
    double worst = 0;
    for (auto it = g.cbeginValueOn(); it; ++it) {
        if (!it.isVoxelValue()) continue;
        worst = std::max(worst, std::abs(double(*it) - boxSdf(g.indexToWorld(it.getCoord()))));
        ++n;
    }
    EXPECT_GT(n, size_t(6 * voxelsAcross * voxelsAcross * 4));   // six faces, a band ~6 voxels thick
    EXPECT_LT(worst, 1e-3 * h) << "distances are exact to the triangles (float)";
    EXPECT_LT(g.tree().getValue(g.transform().worldToIndexCellCentered(Vec3d(0.0))), 0.f);
}

TEST_F(MeshToVolumeTest, OffCubeGivesExactBoxDistance)
{
    const auto mesh = vpi::readMesh(write("cube.off", cubeOff()));
    EXPECT_EQ(mesh.vertices.size(), 8u);
    EXPECT_EQ(mesh.triangles.size(), 12u);   // 6 quads, fanned
    expectCubeLevelSet(*vpi::levelSetFromMesh(mesh, 20.0), 20.0);
}

TEST_F(MeshToVolumeTest, AllFormatsGiveTheSameLevelSet)
{
    auto ref = vpi::levelSetFromMesh(write("cube.off", cubeOff()), 16.0);
    for (auto [name, text] : {std::pair{"cube.obj", cubeObj()}, std::pair{"cube.STL", cubeStlBinary()},
                              std::pair{"ascii.stl", cubeStlAscii()}}) {
        const auto mesh = vpi::readMesh(write(name, text));
        EXPECT_EQ(mesh.triangles.size(), 12u) << name;
        auto g = vpi::levelSetFromMesh(mesh, 16.0);
        expectCubeLevelSet(*g, 16.0);
        EXPECT_EQ(g->activeVoxelCount(), ref->activeVoxelCount()) << name;
        auto acc = ref->getConstAccessor();
        for (auto it = g->cbeginValueOn(); it; ++it)
            ASSERT_NEAR(*it, acc.getValue(it.getCoord()), 1e-6) << name;
    }
}

TEST_F(MeshToVolumeTest, RefusalsNameTheProblem)
{
    auto expectError = [](const std::function<void()>& f, vpi::Error::Kind kind, std::initializer_list<std::string> parts) {
        try {
            f();
            FAIL() << "no error";
        } catch (const vpi::Error& e) {
            const std::string msg = e.what();
            EXPECT_EQ(e.kind(), kind) << msg;
            EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
            for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << msg << " lacks " << p;
        }
    };
    // reading errors are mesh_io's (test_mesh_io.cpp); the path overload passes them through
    const std::string bad = write("bad.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
    expectError([&] { vpi::levelSetFromMesh(bad, 10.0); }, vpi::Error::Kind::InvalidInput, {bad, "line 6", "out of range"});
    const std::string noFaces = write("nofaces.obj", "v 0 0 0\n");
    expectError([&] { vpi::levelSetFromMesh(noFaces, 10.0); }, vpi::Error::Kind::InvalidInput, {noFaces, "no faces"});
    const std::string flat = write("point.off", "OFF\n3 1 0\n1 1 1\n1 1 1\n1 1 1\n3 0 1 2\n");
    expectError([&] { vpi::levelSetFromMesh(flat, 10.0); }, vpi::Error::Kind::InvalidInput, {flat, "zero-size"});
    vpi::TriangleMesh broken;
    broken.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    broken.triangles = {{0, 1, 3}};
    expectError([&] { vpi::levelSetFromMesh(broken, 10.0); }, vpi::Error::Kind::InvalidInput, {"vertex 3 of 3"});
    const auto cube = vpi::readMesh(write("cube.off", cubeOff()));
    expectError([&] { vpi::levelSetFromMesh(cube, 0.0); }, vpi::Error::Kind::InvalidSetting, {"voxelsAcross"});
    expectError([&] { vpi::levelSetFromMesh(cube, 10.0, 0.5); }, vpi::Error::Kind::InvalidSetting, {"halfWidth"});
}

} // namespace
