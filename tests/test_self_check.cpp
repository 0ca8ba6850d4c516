// Self-check: good meshes (the library's own output on a sphere, a torus and the hyperboloid's
// open sheets; OpenVDB's dense surface; an analytic icosphere) pass; each way of breaking one
// (a hole, inside out, a missing or tiny component, another genus) fails naming it.
#include "analysis/report_json.h"
#include "samples/samples.h"
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/extract.h"
#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/mesh_analysis.h"
#include "vdb_particle_iso/self_check.h"
#include "vdb_particle_iso/volume.h"

#include <openvdb/tools/Composite.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/MeshToVolume.h>

#include "mesh_fixtures.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

using openvdb::Vec3d;

namespace {

bool contains(const std::string& s, const std::string& part)
{
    return s.find(part) != std::string::npos;
}

/// OpenVDB's dense surface of @a grid, wound outward unless @a inward.
vpi::TriangleMesh denseMesh(const openvdb::FloatGrid& grid, bool inward = false)
{
    return vpi_test::denseMesh(grid, !inward);
}

using vpi_test::icosphere;

struct Case
{
    explicit Case(openvdb::FloatGrid::Ptr grid, std::optional<double> iso = std::nullopt)
        : volume(vpi::makeVolume(grid, grid->getName())),
          field(std::make_unique<vpi::Field>(volume, iso ? *iso : volume.defaultIsovalue()))
    {
    }
    vpi::Volume volume;
    std::unique_ptr<vpi::Field> field;
};

openvdb::FloatGrid::Ptr sphereGrid(float radius, const openvdb::Vec3f& center, float voxel = 1.f)
{
    vpi::initialize();
    auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(radius, center, voxel);
    g->setName("sphere");
    return g;
}

vpi::TriangleMesh extracted(const Case& c)
{
    vpi::ExtractSettings s;
    s.isovalue = c.field->isovalue();
    return vpi::extractIsosurface(c.volume, s).mesh;
}

void expectPasses(const vpi::SelfCheck& r)
{
    EXPECT_TRUE(r.ok) << r.summary;
    EXPECT_EQ(r.summary, "");
    EXPECT_TRUE(r.leftOut.empty());
    EXPECT_EQ(r.boundaryEdges, 0u);
    EXPECT_EQ(r.intersectingPairs, 0u);
    EXPECT_EQ(r.isosurfaceGenera, r.meshGenera);
    EXPECT_LE(r.coverageVoxels, r.coverageLimitVoxels);
}

/// @a v with one decimal, as the summaries write it.
std::string voxels(double v)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f", v);
    return buf;
}

/// A failed verdict whose summary is exactly @a summary.
void expectFails(const vpi::SelfCheck& r, const std::string& summary)
{
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(r.summary, summary);
}

} // namespace

TEST(SelfCheck, ExtractedSphereAndTorusPass)
{
    vpi::initialize();
    const Case sphere(vpi::samples::sphere(12.0));
    vpi::SelfCheck r = vpi::checkOutputContract(extracted(sphere), *sphere.field);
    expectPasses(r);
    EXPECT_EQ(r.isosurfaceComponents, 1u);
    EXPECT_EQ(r.meshGenera, std::vector<int>{0});

    const Case torus(vpi::samples::torus(16.0, 6.0));
    r = vpi::checkOutputContract(extracted(torus), *torus.field);
    expectPasses(r);
    EXPECT_EQ(r.isosurfaceComponents, 1u);
    EXPECT_EQ(r.meshGenera, std::vector<int>{1});
}

TEST(SelfCheck, DenseSurfaceAndIcospherePass)
{
    const Case c(sphereGrid(30.f, openvdb::Vec3f(0.5f, -1.f, 2.f)));
    expectPasses(vpi::checkOutputContract(denseMesh(*c.volume.grid), *c.field));
    // Edges of about 4 voxels: the chords' sag (0.07 voxel) is well within the coverage.
    expectPasses(vpi::checkOutputContract(icosphere(3, Vec3d(0.5, -1.0, 2.0), 30.0), *c.field));
}

TEST(SelfCheck, HoleFailsNamingBoundaryEdges)
{
    const Case c(sphereGrid(20.f, openvdb::Vec3f(0.f)));
    vpi::TriangleMesh m = icosphere(3, Vec3d(0.0), 20.0);
    m.triangles.erase(m.triangles.begin(), m.triangles.begin() + 4); // one subdivided face: 6 edges
    const vpi::SelfCheck r = vpi::checkOutputContract(m, *c.field);
    expectFails(r, "1 of 1 component open, 6 boundary edges");
    EXPECT_EQ(r.boundaryEdges, 6u);
    EXPECT_EQ(r.openComponents, 1u);
}

TEST(SelfCheck, OneReferenceJudgesSeveralMeshesAlike)
{
    const Case c(sphereGrid(20.f, openvdb::Vec3f(0.f)));
    const vpi::ContractReference reference = vpi::makeContractReference(*c.field);
    EXPECT_FALSE(reference.mesh.triangles.empty());
    ASSERT_EQ(reference.topology.components.size(), 1u);
    vpi::TriangleMesh holed = icosphere(3, Vec3d(0.0), 20.0);
    holed.triangles.erase(holed.triangles.begin(), holed.triangles.begin() + 4);
    for (const vpi::TriangleMesh& m : {icosphere(3, Vec3d(0.0), 20.0), holed,
                                       icosphere(3, Vec3d(0.0), 15.0)}) {
        const vpi::SelfCheck alone = vpi::checkOutputContract(m, *c.field);
        const vpi::SelfCheck shared = vpi::checkOutputContract(m, *c.field, reference);
        EXPECT_EQ(shared.ok, alone.ok);
        EXPECT_EQ(shared.summary, alone.summary);
        EXPECT_EQ(vpi::selfCheckJson(shared), vpi::selfCheckJson(alone));
    }
    // The smaller sphere lies 5 voxels inside the isosurface: a failure either way.
    EXPECT_FALSE(vpi::checkOutputContract(icosphere(3, Vec3d(0.0), 15.0), *c.field, reference).ok);
}

TEST(SelfCheck, InsideOutFailsNamingOrientation)
{
    const Case c(sphereGrid(20.f, openvdb::Vec3f(0.f)));
    const vpi::SelfCheck r = vpi::checkOutputContract(denseMesh(*c.volume.grid, true), *c.field);
    expectFails(r, "1 of 1 component inside out");
    EXPECT_EQ(r.inwardComponents, 1u);
}

TEST(SelfCheck, MissingSphereFailsNamingTheComponent)
{
    vpi::initialize();
    const Case pair(vpi::samples::twoSpheres(12.0, 2.0));
    // Only the sphere at +x: the dense surface of the pair without the component at -x.
    const vpi::TriangleMesh both = denseMesh(*pair.volume.grid);
    vpi::TriangleMesh one;
    one.vertices = both.vertices;
    for (const auto& t : both.triangles)
        if (both.vertices[t[0]].x() > 0.0) one.triangles.push_back(t);
    ASSERT_LT(one.triangles.size(), both.triangles.size());
    expectPasses(vpi::checkOutputContract(both, *pair.field));
    const vpi::SelfCheck r = vpi::checkOutputContract(one, *pair.field);
    expectFails(r, "1 of 2 isosurface components missing (" + voxels(r.largestMissingVoxels) +
                       " voxels across)");
    EXPECT_NEAR(r.largestMissingVoxels, 24.0 * std::sqrt(3.0), 2.0); // a sphere of radius 12
    EXPECT_EQ(r.isosurfaceComponents, 2u);
    EXPECT_EQ(r.missingComponents, 1u);
}

TEST(SelfCheck, TinySphereIsLeftOutAndSaid)
{
    // A sphere of 30 voxels and one of 2 voxels; the mesh (edges about 4 voxels) holds the big
    // one only: the small one is under two mean edge lengths across.
    auto big = sphereGrid(30.f, openvdb::Vec3f(0.f));
    auto tiny = sphereGrid(2.f, openvdb::Vec3f(45.f, 0.f, 0.f));
    openvdb::tools::csgUnion(*big, *tiny);
    const Case c(big);
    const vpi::SelfCheck r = vpi::checkOutputContract(icosphere(3, Vec3d(0.0), 30.0), *c.field);
    EXPECT_TRUE(r.ok) << r.summary;
    EXPECT_EQ(r.isosurfaceComponents, 2u);
    ASSERT_EQ(r.leftOut.size(), 1u);
    EXPECT_NEAR(r.leftOut[0].center.x(), 45.0, 0.5);
    EXPECT_LT(r.leftOut[0].sizeVoxels, 8.0);
    EXPECT_EQ(r.leftOut[0].genus, 0);
    EXPECT_TRUE(contains(r.summary,
                         "left out 1 isosurface component too small for the level of detail ("))
        << r.summary;
    EXPECT_TRUE(contains(r.summary, " voxels across)")) << r.summary;

    // At the level of detail of OpenVDB's dense surface the same sphere is not small: missing.
    const vpi::TriangleMesh dense = denseMesh(*sphereGrid(30.f, openvdb::Vec3f(0.f)));
    const vpi::SelfCheck fine = vpi::checkOutputContract(dense, *c.field);
    expectFails(fine, "1 of 2 isosurface components missing (" +
                          voxels(fine.largestMissingVoxels) + " voxels across)");
    EXPECT_LT(fine.largestMissingVoxels, 8.0);
    EXPECT_TRUE(fine.leftOut.empty());
}

TEST(SelfCheck, SurfaceFarFromTheMeshFailsNamingCoverage)
{
    // A sphere of 30 voxels with a bump (a sphere of 8 centred on its surface); the mesh is the
    // sphere without the bump, edges of about 4 voxels: the limit is 0.75 of them.
    auto bumped = sphereGrid(30.f, openvdb::Vec3f(0.f));
    openvdb::tools::csgUnion(*bumped, *sphereGrid(8.f, openvdb::Vec3f(30.f, 0.f, 0.f)));
    const Case c(bumped);
    const vpi::SelfCheck r = vpi::checkOutputContract(icosphere(3, Vec3d(0.0), 30.0), *c.field);
    EXPECT_FALSE(r.ok);
    EXPECT_NEAR(r.coverageLimitVoxels, 0.75 * r.meanEdgeVoxels, 1e-12);
    EXPECT_GT(r.coverageVoxels, 6.0);
    EXPECT_TRUE(contains(r.summary, "isosurface ")) << r.summary;
    EXPECT_TRUE(contains(r.summary, " voxels from the mesh (at most ")) << r.summary;
    EXPECT_EQ(r.meshGenera, std::vector<int>{0});   // matched: only the coverage fails
    EXPECT_EQ(r.summary.find(','), std::string::npos) << r.summary;
}

TEST(SelfCheck, GenusMismatchFails)
{
    // The torus's hole filled by a plate: a closed, outward genus-0 surface lying on the torus
    // except across the hole.
    vpi::initialize();
    auto filled = vpi::samples::torus(20.0, 8.0);
    const Case torus(vpi::samples::torus(20.0, 8.0));
    auto plate = openvdb::tools::createLevelSetBox<openvdb::FloatGrid>(
        openvdb::BBoxd(Vec3d(-14, -14, -2), Vec3d(14, 14, 2)), filled->transform());
    openvdb::tools::csgUnion(*filled, *plate);
    const vpi::SelfCheck r = vpi::checkOutputContract(denseMesh(*filled), *torus.field);
    expectFails(r, "genus 0 where the isosurface has genus 1");
    EXPECT_EQ(r.genusMismatches, 1u);
}

TEST(SelfCheck, HyperboloidSheetsOpenAtTheDataEdgePass)
{
    vpi::initialize();
    const Case c(vpi::samples::hyperboloid(), vpi::samples::kHyperboloidIso);
    ASSERT_TRUE(c.field->hasEdge());
    vpi::TriangleMesh m = extracted(c);
    ASSERT_GT(vpi::analyzeTopology(m).boundaryEdges, 0u); // the sheets end at the data's edge
    vpi::SelfCheck r = vpi::checkOutputContract(m, *c.field);
    expectPasses(r);
    EXPECT_EQ(r.isosurfaceComponents, 2u);
    EXPECT_EQ(r.meshGenera, (std::vector<int>{0, 0}));

    // A hole away from the data's edge is not excused: the triangles nearest the z axis.
    std::size_t nearest = 0;
    double best = 1e30;
    for (std::size_t t = 0; t < m.triangles.size(); ++t) {
        const Vec3d p = m.vertices[m.triangles[t][0]];
        const double d = p.x() * p.x() + p.y() * p.y();
        if (d < best) best = d, nearest = t;
    }
    m.triangles.erase(m.triangles.begin() + std::ptrdiff_t(nearest));
    r = vpi::checkOutputContract(m, *c.field);
    EXPECT_FALSE(r.ok);
    EXPECT_EQ(r.boundaryEdges, 3u);
    EXPECT_TRUE(contains(r.summary, "1 of 2 components open, 3 boundary edges")) << r.summary;
}

TEST(SelfCheck, RefusesNonsenseSettings)
{
    const Case c(sphereGrid(5.f, openvdb::Vec3f(0.f)));
    vpi::SelfCheckSettings s;
    s.coverageVoxels = 0.0;
    try {
        vpi::checkOutputContract(denseMesh(*c.volume.grid), *c.field, s);
        FAIL() << "no throw";
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidSetting);
        EXPECT_TRUE(contains(e.what(), "SelfCheckSettings::coverageVoxels")) << e.what();
    }
}

TEST(SelfCheck, JsonCarriesTheVerdict)
{
    const Case c(sphereGrid(20.f, openvdb::Vec3f(0.f)));
    const std::string j = vpi::selfCheckJson(
        vpi::checkOutputContract(denseMesh(*c.volume.grid, true), *c.field));
    EXPECT_TRUE(contains(j, "\"ok\":false")) << j;
    EXPECT_TRUE(contains(j, "\"summary\":\"1 of 1 component inside out\"")) << j;
    EXPECT_TRUE(contains(j, "\"inward_components\":1")) << j;
    EXPECT_TRUE(contains(j, "\"left_out\":[]")) << j;
}
