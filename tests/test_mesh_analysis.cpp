// The mesh checker: topology counts on meshes whose Euler characteristic, genus and defects are
// known by construction, self-intersections on hand-made pairs (including the shared-edge and
// shared-vertex exclusions) and on a real volumeToMesh sphere, and triangle quality on
// triangles whose angles are known.
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/geometry.h"
#include "vdb_particle_iso/mesh_analysis.h"

#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/VolumeToMesh.h>

#include <tbb/global_control.h>

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>
#include <tuple>

namespace {

using openvdb::Vec3d;
using vpi::TriangleMesh;
using Pairs = std::vector<std::pair<std::uint32_t, std::uint32_t>>;
using vpi::kPi;

TriangleMesh makeMesh(std::vector<Vec3d> v, std::vector<std::array<std::uint32_t, 3>> t)
{
    TriangleMesh m;
    m.vertices = std::move(v);
    m.triangles = std::move(t);
    return m;
}

/// The unit tetrahedron, wound outward (volume +1/6).
TriangleMesh tetrahedron(const Vec3d& offset = Vec3d(0.0))
{
    return makeMesh({offset + Vec3d(0, 0, 0), offset + Vec3d(1, 0, 0), offset + Vec3d(0, 1, 0),
                     offset + Vec3d(0, 0, 1)},
                    {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}});
}

/// Appends @a b to @a a (indices shifted).
void append(TriangleMesh& a, const TriangleMesh& b)
{
    const auto n = std::uint32_t(a.vertices.size());
    a.vertices.insert(a.vertices.end(), b.vertices.begin(), b.vertices.end());
    for (auto t : b.triangles) a.triangles.push_back({t[0] + n, t[1] + n, t[2] + n});
}

/// The boundary of a union of unit voxels: one quad per face between a filled and an empty
/// cell, wound outward, split into two triangles; vertices are shared lattice points.
TriangleMesh voxelSurface(const std::set<std::array<int, 3>>& cells)
{
    TriangleMesh m;
    std::map<std::array<int, 3>, std::uint32_t> index;
    auto vid = [&](std::array<int, 3> p) {
        auto it = index.find(p);
        if (it != index.end()) return it->second;
        const auto i = std::uint32_t(m.vertices.size());
        m.vertices.push_back(Vec3d(p[0], p[1], p[2]));
        index[p] = i;
        return i;
    };
    for (const auto& c : cells)
        for (int a = 0; a < 3; ++a)
            for (int sign : {1, -1}) {
                auto n = c;
                n[a] += sign;
                if (cells.count(n)) continue;
                const int u = (a + 1) % 3, w = (a + 2) % 3;
                std::array<int, 3> p0 = c;
                if (sign > 0) p0[a] += 1;
                auto p1 = p0, p2 = p0, p3 = p0;
                p1[u] += 1;
                p2[u] += 1;
                p2[w] += 1;
                p3[w] += 1;
                std::array<std::uint32_t, 4> q = {vid(p0), vid(p1), vid(p2), vid(p3)};
                if (sign < 0) std::swap(q[1], q[3]); // e_u x e_w = +e_a: reverse for -a
                m.triangles.push_back({q[0], q[1], q[2]});
                m.triangles.push_back({q[0], q[2], q[3]});
            }
    return m;
}

/// A torus as an n x m parametric grid, wound outward.
TriangleMesh torus(int n, int m, double R, double r)
{
    TriangleMesh mesh;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < m; ++j) {
            const double u = 2 * kPi * i / n, v = 2 * kPi * j / m;
            mesh.vertices.push_back(
                Vec3d((R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u), r * std::sin(v)));
        }
    auto id = [&](int i, int j) { return std::uint32_t(((i + n) % n) * m + (j + m) % m); };
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < m; ++j) {
            mesh.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            mesh.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    return mesh;
}

/// An n x n grid of unit squares in z = 0, wound +z, optionally without the cells listed.
TriangleMesh planeGrid(int n, const std::set<std::pair<int, int>>& holes = {})
{
    TriangleMesh mesh;
    for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= n; ++j) mesh.vertices.push_back(Vec3d(i, j, 0));
    auto id = [&](int i, int j) { return std::uint32_t(i * (n + 1) + j); };
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            if (holes.count({i, j})) continue;
            mesh.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            mesh.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    return mesh;
}

/// openvdb::tools::volumeToMesh of a level-set sphere at adaptivity 0, quads split.
TriangleMesh vdbSphere(float radius, float voxelSize, const openvdb::Vec3f& center)
{
    openvdb::initialize();
    auto grid = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(radius, center, voxelSize, 3.f);
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(*grid, points, tris, quads, 0.0, 0.0);
    TriangleMesh m;
    for (const auto& p : points) m.vertices.push_back(Vec3d(p[0], p[1], p[2]));
    for (const auto& t : tris) m.triangles.push_back({t[0], t[1], t[2]});
    for (const auto& q : quads) {
        m.triangles.push_back({q[0], q[1], q[2]});
        m.triangles.push_back({q[0], q[2], q[3]});
    }
    return m;
}

void flip(TriangleMesh& m, std::size_t t) { std::swap(m.triangles[t][1], m.triangles[t][2]); }

// --------------------------------------------------------------------------------------------
// Topology
// --------------------------------------------------------------------------------------------

TEST(MeshTopology, TetrahedronIsClosedGenusZeroWithPositiveVolume)
{
    const auto r = vpi::analyzeTopology(tetrahedron());
    EXPECT_TRUE(r.closedManifold());
    EXPECT_EQ(r.vertices, 4u);
    EXPECT_EQ(r.edges, 6u);
    EXPECT_EQ(r.triangles, 4u);
    EXPECT_EQ(r.boundaryLoops, 0u);
    ASSERT_EQ(r.components.size(), 1u);
    const auto& c = r.components[0];
    EXPECT_EQ(c.euler, 2);
    EXPECT_EQ(c.genus, 0);
    EXPECT_TRUE(c.closed);
    EXPECT_TRUE(c.manifold);
    EXPECT_NEAR(c.signedVolume, 1.0 / 6.0, 1e-15);
}

TEST(MeshTopology, FlippedTrianglesAreMisorientedAndFlipAllNegatesVolume)
{
    auto one = tetrahedron();
    flip(one, 3);
    const auto r1 = vpi::analyzeTopology(one);
    EXPECT_EQ(r1.misorientedEdges, 3u);
    EXPECT_EQ(r1.boundaryEdges, 0u);
    EXPECT_EQ(r1.nonManifoldVertices, 0u);
    EXPECT_FALSE(r1.closedManifold());
    EXPECT_FALSE(r1.components.at(0).manifold);

    auto all = tetrahedron();
    for (std::size_t t = 0; t < 4; ++t) flip(all, t);
    const auto r2 = vpi::analyzeTopology(all);
    EXPECT_EQ(r2.misorientedEdges, 0u);
    EXPECT_TRUE(r2.closedManifold());
    EXPECT_NEAR(r2.components.at(0).signedVolume, -1.0 / 6.0, 1e-15);
}

TEST(MeshTopology, CubeOfTwelveTriangles)
{
    const auto m = voxelSurface({{0, 0, 0}});
    ASSERT_EQ(m.triangles.size(), 12u);
    const auto r = vpi::analyzeTopology(m);
    EXPECT_TRUE(r.closedManifold());
    EXPECT_EQ(r.vertices, 8u);
    EXPECT_EQ(r.edges, 18u);
    ASSERT_EQ(r.components.size(), 1u);
    EXPECT_EQ(r.components[0].euler, 2);
    EXPECT_EQ(r.components[0].genus, 0);
    EXPECT_NEAR(r.components[0].signedVolume, 1.0, 1e-14);
}

TEST(MeshTopology, OpenSquareHasOneBoundaryLoop)
{
    const auto m = makeMesh({Vec3d(0, 0, 0), Vec3d(1, 0, 0), Vec3d(1, 1, 0), Vec3d(0, 1, 0)},
                            {{0, 1, 2}, {0, 2, 3}});
    const auto r = vpi::analyzeTopology(m);
    EXPECT_EQ(r.boundaryEdges, 4u);
    EXPECT_EQ(r.boundaryLoops, 1u);
    EXPECT_EQ(r.nonManifoldVertices, 0u);
    EXPECT_EQ(r.misorientedEdges, 0u);
    EXPECT_FALSE(r.closedManifold());
    ASSERT_EQ(r.components.size(), 1u);
    const auto& c = r.components[0];
    EXPECT_EQ(c.euler, 1);
    EXPECT_EQ(c.genus, 0);
    EXPECT_FALSE(c.closed);
    EXPECT_TRUE(c.manifold);
    EXPECT_EQ(c.boundaryEdges, 4u);
}

TEST(MeshTopology, AnnulusHasTwoBoundaryLoops)
{
    const auto m = planeGrid(3, {{1, 1}});
    const auto r = vpi::analyzeTopology(m);
    EXPECT_EQ(r.boundaryEdges, 16u);
    EXPECT_EQ(r.boundaryLoops, 2u);
    ASSERT_EQ(r.components.size(), 1u);
    EXPECT_EQ(r.components[0].euler, 0);
    EXPECT_EQ(r.components[0].genus, 0);
    EXPECT_EQ(r.nonManifoldVertices, 0u);
}

TEST(MeshTopology, PinchedHolesAreTwoLoopsAtANonManifoldVertex)
{
    // Two holes of a plane grid touching at the corner (2, 2): the vertex there has two fans.
    const auto m = planeGrid(4, {{1, 1}, {2, 2}});
    const auto r = vpi::analyzeTopology(m);
    EXPECT_EQ(r.nonManifoldVertices, 1u);
    ASSERT_EQ(r.components.size(), 1u);
    // The boundary walk stays within a fan, so the two holes pinched at a corner are one
    // figure-eight curve: the outer rim and that curve.
    EXPECT_EQ(r.components[0].boundaryEdges, 24u);
    EXPECT_EQ(r.components[0].boundaryLoops, 2u);
    EXPECT_FALSE(r.components[0].manifold);
    // V - E + F as given: 25 - 54 + 28. With the pinch vertex counted once per fan (chi 0) the
    // surface is an annulus: genus 0.
    EXPECT_EQ(r.components[0].euler, -1);
    EXPECT_EQ(r.components[0].genus, 0);
}

TEST(MeshTopology, PinchedTubeCountsEachFanOnce)
{
    // An open tube (an annulus: chi 0, two boundary circles) with two vertices of one end
    // glued to two vertices of the other end: V - E + F drops to -2, but walking the boundary
    // and splitting the two pinch vertices into their fans still finds an annulus.
    const int n = 8, len = 4;
    TriangleMesh m;
    for (int j = 0; j <= len; ++j)
        for (int i = 0; i < n; ++i)
            m.vertices.push_back(Vec3d(std::cos(2 * kPi * i / n), std::sin(2 * kPi * i / n), j));
    auto id = [&](int i, int j) {
        i = (i + n) % n;
        if (j == len && (i == 0 || i == n / 2)) j = 0; // the glue
        return std::uint32_t(j * n + i);
    };
    for (int j = 0; j < len; ++j)
        for (int i = 0; i < n; ++i) {
            m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    const auto r = vpi::analyzeTopology(m);
    EXPECT_EQ(r.unreferencedVertices, 2u);
    EXPECT_EQ(r.nonManifoldVertices, 2u);
    EXPECT_EQ(r.nonManifoldEdges, 0u);
    EXPECT_EQ(r.boundaryEdges, 2u * n);
    EXPECT_EQ(r.boundaryLoops, 2u);
    ASSERT_EQ(r.components.size(), 1u);
    EXPECT_EQ(r.components[0].euler, -2);
    EXPECT_EQ(r.components[0].genus, 0);
    EXPECT_FALSE(r.components[0].manifold);
}

TEST(MeshTopology, TorusHasGenusOne)
{
    const auto m = torus(24, 12, 2.0, 0.5);
    const auto r = vpi::analyzeTopology(m);
    EXPECT_TRUE(r.closedManifold());
    ASSERT_EQ(r.components.size(), 1u);
    EXPECT_EQ(r.components[0].euler, 0);
    EXPECT_EQ(r.components[0].genus, 1);
    const double exact = 2 * kPi * kPi * 2.0 * 0.25;
    EXPECT_GT(r.components[0].signedVolume, 0.9 * exact);
    EXPECT_LT(r.components[0].signedVolume, exact);
}

TEST(MeshTopology, SlabWithTwoHolesHasGenusTwo)
{
    std::set<std::array<int, 3>> cells;
    for (int i = 0; i < 5; ++i)
        for (int j = 0; j < 3; ++j)
            if (!(j == 1 && (i == 1 || i == 3))) cells.insert({i, j, 0});
    const auto m = voxelSurface(cells);
    const auto r = vpi::analyzeTopology(m);
    EXPECT_TRUE(r.closedManifold());
    ASSERT_EQ(r.components.size(), 1u);
    EXPECT_EQ(r.components[0].euler, -2);
    EXPECT_EQ(r.components[0].genus, 2);
    EXPECT_NEAR(r.components[0].signedVolume, 13.0, 1e-12);
}

TEST(MeshTopology, TwoDisjointTetrahedraAreTwoComponentsLargestFirst)
{
    auto m = tetrahedron();
    auto big = tetrahedron(Vec3d(5, 0, 0));
    // The second one gets an extra subdivided face so it has more triangles: it must come first.
    big.vertices.push_back(Vec3d(5 + 1.0 / 3, 1.0 / 3, 1.0 / 3));
    big.triangles[3] = {1, 2, 4};
    big.triangles.push_back({2, 3, 4});
    big.triangles.push_back({3, 1, 4});
    append(m, big);
    const auto r = vpi::analyzeTopology(m);
    EXPECT_TRUE(r.closedManifold());
    ASSERT_EQ(r.components.size(), 2u);
    EXPECT_EQ(r.components[0].triangles, 6u);
    EXPECT_EQ(r.components[0].firstTriangle, 4u);
    EXPECT_EQ(r.components[1].triangles, 4u);
    EXPECT_EQ(r.components[1].firstTriangle, 0u);
    for (const auto& c : r.components) {
        EXPECT_EQ(c.euler, 2);
        EXPECT_EQ(c.genus, 0);
        EXPECT_GT(c.signedVolume, 0.0);
    }
    EXPECT_NEAR(r.components[0].signedVolume, 1.0 / 6.0, 1e-14);
}

TEST(MeshTopology, BowTieVertexIsNonManifold)
{
    const auto m = makeMesh({Vec3d(0, 0, 0), Vec3d(1, 0, 0), Vec3d(1, 1, 0), Vec3d(-1, 0, 0), Vec3d(-1, -1, 0)},
                            {{0, 1, 2}, {0, 3, 4}});
    const auto r = vpi::analyzeTopology(m);
    EXPECT_EQ(r.nonManifoldVertices, 1u);
    EXPECT_EQ(r.nonManifoldEdges, 0u);
    EXPECT_EQ(r.boundaryLoops, 2u);
    ASSERT_EQ(r.components.size(), 2u);
    // Each wing on its own is a manifold disk.
    EXPECT_TRUE(r.components[0].manifold);
    EXPECT_TRUE(r.components[1].manifold);
    EXPECT_EQ(r.components[0].vertices + r.components[1].vertices, 6u);

    // Two cubes touching at a corner: a closed surface with one non-manifold vertex.
    const auto cubes = vpi::analyzeTopology(voxelSurface({{0, 0, 0}, {1, 1, 1}}));
    EXPECT_EQ(cubes.nonManifoldVertices, 1u);
    EXPECT_EQ(cubes.nonManifoldEdges, 0u);
    EXPECT_EQ(cubes.boundaryEdges, 0u);
    EXPECT_EQ(cubes.components.size(), 2u);
}

TEST(MeshTopology, ThreeTrianglesOnOneEdgeAreANonManifoldEdge)
{
    const auto m = makeMesh({Vec3d(0, 0, 0), Vec3d(1, 0, 0), Vec3d(0.5, 1, 0), Vec3d(0.5, -1, 0), Vec3d(0.5, 0, 1)},
                            {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}});
    const auto r = vpi::analyzeTopology(m);
    EXPECT_EQ(r.nonManifoldEdges, 1u);
    EXPECT_EQ(r.misorientedEdges, 0u);
    EXPECT_EQ(r.boundaryEdges, 6u);
    EXPECT_EQ(r.nonManifoldVertices, 2u);
    ASSERT_EQ(r.components.size(), 1u);
    EXPECT_FALSE(r.components[0].manifold);

    // Two cubes sharing only an edge: that edge has four triangles.
    const auto cubes = vpi::analyzeTopology(voxelSurface({{0, 0, 0}, {1, 1, 0}}));
    EXPECT_EQ(cubes.nonManifoldEdges, 1u);
    EXPECT_EQ(cubes.nonManifoldVertices, 2u);
    EXPECT_EQ(cubes.components.size(), 1u);
}

TEST(MeshTopology, DuplicateDegenerateAndUnreferenced)
{
    auto m = tetrahedron();
    m.triangles.push_back({2, 1, 0});                // same vertex set as triangle 0, flipped
    m.triangles.push_back({1, 3, 0});                // same as triangle 1, rotated
    m.vertices.push_back(Vec3d(0.5, 0, 0));          // 4: midpoint of edge 0-1
    m.vertices.push_back(Vec3d(9, 9, 9));            // 5: never used
    m.triangles.push_back({0, 4, 1});                // collinear: zero area
    m.triangles.push_back({2, 2, 3});                // repeated index
    const auto r = vpi::analyzeTopology(m);
    EXPECT_EQ(r.triangles, 8u);
    EXPECT_EQ(r.duplicateTriangles, 2u);
    EXPECT_EQ(r.degenerateTriangles, 2u);
    EXPECT_EQ(r.vertices, 5u);
    EXPECT_EQ(r.unreferencedVertices, 1u);
    EXPECT_FALSE(r.closedManifold());
    EXPECT_GE(r.nonManifoldEdges, 2u);

    const auto q = vpi::triangleQuality(m);
    EXPECT_EQ(q.minAngleDeg, 0.0);
}

TEST(MeshTopology, BadIndexThrows)
{
    auto m = tetrahedron();
    m.triangles.push_back({0, 1, 4});
    try {
        vpi::analyzeTopology(m);
        FAIL() << "no exception";
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidInput);
        EXPECT_NE(std::string(e.what()).find("triangle 4"), std::string::npos) << e.what();
    }
    EXPECT_THROW(vpi::findSelfIntersections(m), vpi::Error);
    EXPECT_THROW(vpi::triangleQuality(m), vpi::Error);
}

TEST(MeshTopology, EmptyMesh)
{
    const TriangleMesh m;
    const auto r = vpi::analyzeTopology(m);
    EXPECT_TRUE(r.closedManifold());
    EXPECT_TRUE(r.components.empty());
    EXPECT_TRUE(vpi::findSelfIntersections(m).empty());
    EXPECT_EQ(vpi::triangleQuality(m).meanRadiusRatio, 0.0);
}

// --------------------------------------------------------------------------------------------
// Self-intersections
// --------------------------------------------------------------------------------------------

TEST(MeshIntersections, ClosedMeshesHaveNone)
{
    EXPECT_TRUE(vpi::findSelfIntersections(tetrahedron()).empty());
    EXPECT_TRUE(vpi::findSelfIntersections(voxelSurface({{0, 0, 0}})).empty());
    EXPECT_TRUE(vpi::findSelfIntersections(torus(24, 12, 2.0, 0.5)).empty());
    // Many coplanar neighbours sharing edges and vertices.
    std::set<std::array<int, 3>> cells;
    for (int i = 0; i < 5; ++i)
        for (int j = 0; j < 3; ++j)
            if (!(j == 1 && (i == 1 || i == 3))) cells.insert({i, j, 0});
    EXPECT_TRUE(vpi::findSelfIntersections(voxelSurface(cells)).empty());
    EXPECT_TRUE(vpi::findSelfIntersections(planeGrid(6)).empty());
}

TEST(MeshIntersections, InterpenetratingTetrahedra)
{
    auto m = tetrahedron();
    append(m, tetrahedron(Vec3d(0.2, 0.2, 0.2)));
    const Pairs p = vpi::findSelfIntersections(m);
    EXPECT_GT(p.size(), 0u);
    for (const auto& [i, j] : p) {
        EXPECT_LT(i, 4u) << "pairs are sorted and mix the two tetrahedra";
        EXPECT_GE(j, 4u);
    }
    EXPECT_TRUE(std::is_sorted(p.begin(), p.end()));
    // The second tetrahedron lies in x, y, z >= 0.2: only the first one's slanted face
    // (x + y + z = 1) meets it, cutting its three axis faces (triangles 4, 5, 6).
    const Pairs expected = {{3, 4}, {3, 5}, {3, 6}};
    EXPECT_EQ(p, expected);

    // Far apart: nothing.
    auto apart = tetrahedron();
    append(apart, tetrahedron(Vec3d(1.01, 0, 0)));
    EXPECT_TRUE(vpi::findSelfIntersections(apart).empty());
}

TEST(MeshIntersections, IndependentOfScaleAndOffset)
{
    // The tolerance is relative: the same answers for a mesh a millionth the size (triangle
    // normals far below 1e-7) and for one far from the origin.
    auto transformed = [](TriangleMesh m, double scale, const Vec3d& offset) {
        for (auto& v : m.vertices) v = v * scale + offset;
        return m;
    };
    auto crossing = tetrahedron();
    append(crossing, tetrahedron(Vec3d(0.2, 0.2, 0.2)));
    const Pairs expected = {{3, 4}, {3, 5}, {3, 6}};
    const auto t = torus(24, 12, 2.0, 0.5);
    for (double scale : {1e-6, 1.0, 1e4})
        for (const Vec3d& offset : {Vec3d(0.0), Vec3d(1e4, -3e3, 7e3)}) {
            SCOPED_TRACE(testing::Message() << "scale " << scale << " offset " << offset);
            EXPECT_EQ(vpi::findSelfIntersections(transformed(crossing, scale, offset * scale)), expected);
            EXPECT_TRUE(vpi::findSelfIntersections(transformed(t, scale, offset * scale)).empty());
            const auto r = vpi::analyzeTopology(transformed(t, scale, offset * scale));
            EXPECT_TRUE(r.closedManifold());
            EXPECT_EQ(r.degenerateTriangles, 0u);
        }
}

TEST(MeshIntersections, SharedEdgeOnlyWhenFoldedOver)
{
    const Vec3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
    // Coplanar, third vertices on the same side: fold-over.
    EXPECT_EQ(vpi::findSelfIntersections(makeMesh({a, b, c, Vec3d(0.5, 0.5, 0)}, {{0, 1, 2}, {1, 0, 3}})).size(), 1u);
    // Coplanar, opposite sides: a flat mesh.
    EXPECT_TRUE(vpi::findSelfIntersections(makeMesh({a, b, c, Vec3d(0.5, -1, 0)}, {{0, 1, 2}, {1, 0, 3}})).empty());
    // Folded at a sharp but real angle (about 6 degrees): meet in the edge only.
    EXPECT_TRUE(vpi::findSelfIntersections(makeMesh({a, b, c, Vec3d(0.5, 1, 0.1)}, {{0, 1, 2}, {1, 0, 3}})).empty());
    // Folded within the tolerance (1e-12 off the plane): a fold-over.
    EXPECT_EQ(vpi::findSelfIntersections(makeMesh({a, b, c, Vec3d(0.5, 1, 1e-12)}, {{0, 1, 2}, {1, 0, 3}})).size(), 1u);
    // The same three vertices: reported.
    EXPECT_EQ(vpi::findSelfIntersections(makeMesh({a, b, c}, {{0, 1, 2}, {0, 2, 1}})).size(), 1u);
}

TEST(MeshIntersections, SharedVertexOnlyWhenCrossingAwayFromIt)
{
    const Vec3d p(0, 0, 0), a1(1, 0, 0), a2(0, 1, 0);
    auto pair = [&](Vec3d b1, Vec3d b2) {
        return vpi::findSelfIntersections(makeMesh({p, a1, a2, b1, b2}, {{0, 1, 2}, {0, 3, 4}})).size();
    };
    // B in the plane x = y pierces A along the segment from P to (0.3, 0.3, 0).
    EXPECT_EQ(pair(Vec3d(0.3, 0.3, 1), Vec3d(0.3, 0.3, -1)), 1u);
    // Mirrored: B meets A's plane on the far side of P only.
    EXPECT_EQ(pair(Vec3d(-0.3, -0.3, 1), Vec3d(-0.3, -0.3, -1)), 0u);
    // B above A, touching at P only.
    EXPECT_EQ(pair(Vec3d(0.3, 0.3, 1), Vec3d(0.5, 0.1, 1)), 0u);
    // B's opposite edge pierces A's interior.
    EXPECT_EQ(pair(Vec3d(0.2, 0.2, 1), Vec3d(0.4, 0.1, -1)), 1u);
    // Coplanar, overlapping.
    EXPECT_EQ(pair(Vec3d(0.5, 0.2, 0), Vec3d(0.2, 0.5, 0)), 1u);
    // Coplanar, in the opposite quadrant: touching at P only.
    EXPECT_EQ(pair(Vec3d(-1, 0, 0), Vec3d(0, -1, 0)), 0u);
    // Coplanar, adjacent sectors that meet along a ray from P (a T-junction: touching along a
    // segment away from P).
    EXPECT_EQ(pair(Vec3d(0.5, 0, 0), Vec3d(0.5, -1, 0)), 1u);
}

// Nearly coplanar pairs: two triangles around a vertex of a flat face of OpenVDB's octahedron
// level set (vdb_tool -platonic faces=8 scale=30 voxel=1, the particles at scale 1), coplanar
// up to rounding: of each, one corner lies a little more than the tolerance off the other's
// plane, the other within it. Their common line is ill-conditioned; judged in the plane they
// touch at the shared vertex only (their sectors there are 120 degrees apart). Before, the
// pieces snapped onto the common line reported them; 218 such pairs on that mesh.
TEST(MeshIntersections, NearlyCoplanarPairsAreJudgedInThePlane)
{
    const std::vector<Vec3d> X{{-24.519754579771615, -2.7515182728004137, -2.7287274310770089},
                               {-23.093634707919051, -3.3096575011153524, -3.596708076397741},
                               {-23.680745731191703, -3.7419822308217441, -2.5772723212068596},
                               {-21.662556429022644, -3.6992072143851713, -4.6382366395738881},
                               {-22.206574148916086, -4.302921853223534, -3.4905042816271785}};
    EXPECT_TRUE(vpi::findSelfIntersections(makeMesh(X, {{0, 1, 2}, {1, 3, 4}})).empty());
    // B's far corners moved into A's sector (B folded over A, as nearly coplanar): reported.
    std::vector<Vec3d> folded = X;
    folded[3] = X[1] + 0.5 * (X[0] - X[1]) + 0.3 * (X[2] - X[1]);
    folded[4] = X[1] + 0.3 * (X[0] - X[1]) + 0.5 * (X[2] - X[1]);
    EXPECT_EQ(vpi::findSelfIntersections(makeMesh(folded, {{0, 1, 2}, {1, 3, 4}})).size(), 1u);
}

TEST(MeshIntersections, NoSharedVertex)
{
    const Vec3d a0(0, 0, 0), a1(1, 0, 0), a2(0, 1, 0);
    auto pair = [&](Vec3d b0, Vec3d b1, Vec3d b2) {
        return vpi::findSelfIntersections(makeMesh({a0, a1, a2, b0, b1, b2}, {{0, 1, 2}, {3, 4, 5}})).size();
    };
    EXPECT_EQ(pair(Vec3d(0.2, 0.2, -1), Vec3d(0.2, 0.2, 1), Vec3d(0.3, 0.25, 1)), 1u); // piercing
    EXPECT_EQ(pair(Vec3d(0.2, 0.2, 0), Vec3d(0.2, 0.2, 1), Vec3d(0.3, 0.25, 1)), 1u);  // touching
    EXPECT_EQ(pair(Vec3d(0.2, 0.2, 1e-6), Vec3d(0.2, 0.2, 1), Vec3d(0.3, 0.25, 1)), 0u); // just above
    EXPECT_EQ(pair(Vec3d(0, 0, 1), Vec3d(1, 0, 1), Vec3d(0, 1, 1)), 0u);               // parallel
    EXPECT_EQ(pair(Vec3d(0.1, 0.1, 0), Vec3d(0.3, 0.1, 0), Vec3d(0.1, 0.3, 0)), 1u);   // coplanar inside
    EXPECT_EQ(pair(Vec3d(0.6, 0.6, 0), Vec3d(2, 0.6, 0), Vec3d(0.6, 2, 0)), 0u);       // coplanar apart
    EXPECT_EQ(pair(Vec3d(0.5, 0.5, 0), Vec3d(2, 0.5, 0), Vec3d(0.5, 2, 0)), 1u);       // coplanar touching
    EXPECT_EQ(pair(Vec3d(-1, 0.5, 0), Vec3d(2, 0.5, 0.1), Vec3d(2, 0.5, -0.1)), 1u);   // edge crossing
    // Degenerate triangles are skipped.
    EXPECT_EQ(pair(Vec3d(0.2, 0.2, -1), Vec3d(0.2, 0.2, 1), Vec3d(0.2, 0.2, 0)), 0u);
}

TEST(MeshIntersections, VolumeToMeshSphereIsCleanAndClosed)
{
    const double radius = 10.0;
    const auto m = vdbSphere(float(radius), 0.5f, openvdb::Vec3f(0.3f, -0.2f, 0.1f));
    ASSERT_GT(m.triangles.size(), 10000u);
    const auto r = vpi::analyzeTopology(m);
    EXPECT_TRUE(r.closedManifold());
    ASSERT_EQ(r.components.size(), 1u);
    EXPECT_EQ(r.components[0].euler, 2);
    EXPECT_EQ(r.components[0].genus, 0);
    EXPECT_EQ(r.unreferencedVertices, 0u);
    // |volume| within 1% of the ball's; OpenVDB winds its polygons clockwise seen from outside
    // (the opposite of this library's convention), so the signed volume is negative.
    const double exact = 4.0 / 3.0 * kPi * radius * radius * radius;
    EXPECT_NEAR(std::abs(r.components[0].signedVolume), exact, 0.01 * exact);
    EXPECT_LT(r.components[0].signedVolume, 0.0);
    EXPECT_TRUE(vpi::findSelfIntersections(m).empty());
}

TEST(MeshIntersections, CappedSortedAndThreadCountIndependent)
{
    // A sphere and a shifted copy: many crossing pairs.
    auto m = vdbSphere(6.f, 0.5f, openvdb::Vec3f(0.f));
    append(m, vdbSphere(6.f, 0.5f, openvdb::Vec3f(3.1f, 0.2f, 0.1f)));
    Pairs all, capped, serial;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        serial = vpi::findSelfIntersections(m);
    }
    all = vpi::findSelfIntersections(m);
    capped = vpi::findSelfIntersections(m, 17);
    ASSERT_GT(all.size(), 100u);
    EXPECT_EQ(all, serial);
    EXPECT_TRUE(std::is_sorted(all.begin(), all.end()));
    EXPECT_EQ(std::adjacent_find(all.begin(), all.end()), all.end());
    ASSERT_EQ(capped.size(), 17u);
    EXPECT_TRUE(std::equal(capped.begin(), capped.end(), all.begin()));
    // Every reported pair is between the two spheres: each one alone is clean.
    const auto split = std::uint32_t(m.triangles.size() / 2);
    for (const auto& [i, j] : all) {
        EXPECT_LT(i, split);
        EXPECT_GE(j, split);
    }

    vpi::TopologyReport r1, r2;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        r1 = vpi::analyzeTopology(m);
    }
    r2 = vpi::analyzeTopology(m);
    ASSERT_EQ(r1.components.size(), 2u);
    ASSERT_EQ(r2.components.size(), 2u);
    for (int c = 0; c < 2; ++c) {
        EXPECT_EQ(r1.components[c].signedVolume, r2.components[c].signedVolume);
        EXPECT_EQ(r1.components[c].vertices, r2.components[c].vertices);
        EXPECT_EQ(r1.components[c].firstTriangle, r2.components[c].firstTriangle);
    }
}

// --------------------------------------------------------------------------------------------
// Quality
// --------------------------------------------------------------------------------------------

TEST(MeshQuality, EquilateralAndRightIsosceles)
{
    const auto eq = vpi::triangleQuality(
        makeMesh({Vec3d(0, 0, 0), Vec3d(1, 0, 0), Vec3d(0.5, std::sqrt(3.0) / 2, 0)}, {{0, 1, 2}}));
    EXPECT_NEAR(eq.minAngleDeg, 60.0, 1e-9);
    EXPECT_NEAR(eq.p5MinAngleDeg, 60.0, 1e-9);
    EXPECT_NEAR(eq.meanRadiusRatio, 1.0, 1e-12);
    EXPECT_EQ(eq.fractionUnder20, 0.0);
    EXPECT_EQ(eq.fractionUnder30, 0.0);

    const auto ri = vpi::triangleQuality(makeMesh({Vec3d(0, 0, 0), Vec3d(1, 0, 0), Vec3d(0, 1, 0)}, {{0, 1, 2}}));
    EXPECT_NEAR(ri.minAngleDeg, 45.0, 1e-9);
    EXPECT_NEAR(ri.meanRadiusRatio, 2.0 * (std::sqrt(2.0) - 1.0), 1e-12);
}

TEST(MeshQuality, DegenerateCountsAsZeroAndFractions)
{
    // Triangle 0 equilateral, 1 a right triangle with legs 1 and 0.3, 2 collinear, 3 a
    // repeated index, 4 a right triangle with legs 1 and 0.5.
    const double s3 = std::sqrt(3.0) / 2;
    const auto m = makeMesh({Vec3d(0, 0, 0), Vec3d(1, 0, 0), Vec3d(0.5, s3, 0), Vec3d(0, 0.3, 0),
                             Vec3d(2, 0, 0), Vec3d(0, 0.5, 0)},
                            {{0, 1, 2}, {0, 1, 3}, {0, 1, 4}, {0, 0, 1}, {0, 1, 5}});
    const auto q = vpi::triangleQuality(m);
    EXPECT_EQ(q.minAngleDeg, 0.0);
    EXPECT_EQ(q.p5MinAngleDeg, 0.0);
    // Smallest angles: 60, atan(0.3)=16.70, 0, 0, atan(0.5)=26.57.
    EXPECT_DOUBLE_EQ(q.fractionUnder20, 3.0 / 5.0);
    EXPECT_DOUBLE_EQ(q.fractionUnder30, 4.0 / 5.0);
    auto ratio = [](double a, double b, double c) {
        const double s = (a + b + c) / 2, A2 = s * (s - a) * (s - b) * (s - c);
        return 16 * A2 / ((a + b + c) * a * b * c);
    };
    const double expected =
        (1.0 + ratio(1, 0.3, std::hypot(1, 0.3)) + ratio(1, 0.5, std::hypot(1, 0.5))) / 5.0;
    EXPECT_NEAR(q.meanRadiusRatio, expected, 1e-12);
}

} // namespace
