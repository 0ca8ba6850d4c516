// The peer meshers of vdb_iso_compare (tools/compare/peers.h, comparison.h): OpenVDB
// volumeToMesh with its adaptivity searched for a vertex count, marching cubes + CGAL quadric
// decimation, flying edges + VTK quadric decimation (when built with VTK), the topology check,
// and the vdb_iso_compare command run as a user runs it. Built only when CGAL is found (like the
// tool).
#include "compare/comparison.h"
#include "compare/peers.h"

#include "scratch_dir.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/mesh_analysis.h"
#include "vdb_particle_iso/quality_report.h"
#include "vdb_particle_iso/volume.h"

#include "samples/samples.h"

#include <nlohmann/json.hpp>
#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetUtil.h>
#include <tbb/global_control.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>

namespace fs = std::filesystem;
using vpi::TriangleMesh;

namespace {

// Sample volumes (voxel size 1): sphere of radius 20, torus R = 20, r = 8.
constexpr double kRadius = 20.0;

/// The grid @a makeGrid returns, as a volume named @a name (OpenVDB initialized first).
template<typename MakeGrid>
vpi::Volume sampleVolume(MakeGrid makeGrid, const char* name)
{
    vpi::initialize();
    return vpi::makeVolume(makeGrid(), name);
}

const vpi::Volume& sphereVolume()
{
    static const vpi::Volume v = sampleVolume([] { return vpi::samples::sphere(kRadius); }, "sphere");
    return v;
}

const vpi::Volume& torusVolume()
{
    static const vpi::Volume v = sampleVolume([] { return vpi::samples::torus(20.0, 8.0); }, "torus");
    return v;
}

const TriangleMesh& denseSphere()
{
    static const TriangleMesh m = vpi::compare::volumeToMeshTriangles(*sphereVolume().grid, 0.0, 0.0);
    return m;
}

const TriangleMesh& denseTorus()
{
    static const TriangleMesh m = vpi::compare::volumeToMeshTriangles(*torusVolume().grid, 0.0, 0.0);
    return m;
}

void expectClosedGenus(const TriangleMesh& mesh, int genus)
{
    const vpi::TopologyReport t = vpi::analyzeTopology(mesh);
    EXPECT_TRUE(t.closedManifold());
    ASSERT_EQ(t.components.size(), 1u);
    EXPECT_EQ(t.components[0].genus, genus);
    EXPECT_GT(t.components[0].signedVolume, 0.0) << "wound inward";
    EXPECT_EQ(t.unreferencedVertices, 0u);
}

std::size_t distance(std::size_t a, std::size_t b) { return a > b ? a - b : b - a; }

} // namespace

TEST(VolumeToMeshTriangles, DenseSphereIsClosedGenus0AndOutward)
{
    const TriangleMesh& m = denseSphere();
    ASSERT_GT(m.vertices.size(), 1000u);
    EXPECT_EQ(m.triangles.size(), 2 * m.vertices.size() - 4);   // Euler: closed genus 0
    expectClosedGenus(m, 0);
    // Flipped winding reads as outward to the judge too.
    const vpi::Field field(sphereVolume(), 0.0);
    const vpi::QualityReport r = vpi::judgeMesh(m, field, {4.0, false, false, 0});
    ASSERT_EQ(r.components.size(), 1u);
    EXPECT_EQ(r.components[0].orientation, vpi::ComponentOrientation::Outward);
}

TEST(VolumeToMeshTriangles, RefusesAdaptivityOutsideUnitInterval)
{
    EXPECT_THROW(vpi::compare::volumeToMeshTriangles(*sphereVolume().grid, 0.0, 1.5), vpi::Error);
    EXPECT_THROW(vpi::compare::volumeToMeshTriangles(*sphereVolume().grid, 0.0, -0.1), vpi::Error);
}

TEST(AdaptivitySearch, LandsWithinTwoPercentOfTheTarget)
{
    // Tolerance: 2% of the target. The count falls in steps of a few vertices near these
    // adaptivities (measured: a few tenths of a percent at 24 tries); 2% leaves room.
    struct Case { const vpi::Volume* volume; std::size_t dense; int genus; };
    for (const Case& c : {Case{&sphereVolume(), denseSphere().vertices.size(), 0},
                          Case{&torusVolume(), denseTorus().vertices.size(), 1}}) {
        for (const std::size_t target : {c.dense / 3, c.dense / 6}) {
            SCOPED_TRACE("target " + std::to_string(target));
            const auto s = vpi::compare::volumeToMeshAtCount(*c.volume->grid, 0.0, target);
            EXPECT_LE(static_cast<double>(distance(s.mesh.vertices.size(), target)), 0.02 * target);
            ASSERT_GE(s.tries.size(), 2u);
            EXPECT_LE(s.tries.size(), static_cast<std::size_t>(vpi::compare::AdaptivitySearchSettings{}.maxTries));
            EXPECT_EQ(s.tries[0].adaptivity, 0.0);
            EXPECT_EQ(s.tries[0].vertices, c.dense);
            EXPECT_EQ(s.tries[1].adaptivity, 1.0);
            EXPECT_GT(s.adaptivity, 0.0);
            EXPECT_LT(s.adaptivity, 1.0);
            // The chosen mesh is the closest of the tries.
            for (const auto& t : s.tries) {
                EXPECT_LE(distance(s.mesh.vertices.size(), target), distance(t.vertices, target));
            }
            EXPECT_LE(s.finalSeconds, s.totalSeconds);
            // Topology survives the cell merging on these smooth shapes.
            const vpi::TopologyReport t = vpi::analyzeTopology(s.mesh);
            ASSERT_EQ(t.components.size(), 1u);
            EXPECT_EQ(t.components[0].genus, c.genus);
        }
    }
}

TEST(AdaptivitySearch, ClampsToTheEndsAndIsDeterministic)
{
    const auto& grid = *sphereVolume().grid;
    const auto above = vpi::compare::volumeToMeshAtCount(grid, 0.0, 10 * denseSphere().vertices.size());
    EXPECT_EQ(above.tries.size(), 1u);
    EXPECT_EQ(above.adaptivity, 0.0);
    EXPECT_EQ(above.mesh.vertices.size(), denseSphere().vertices.size());
    const auto below = vpi::compare::volumeToMeshAtCount(grid, 0.0, 1);
    EXPECT_EQ(below.tries.size(), 2u);
    EXPECT_EQ(below.adaptivity, 1.0);

    const std::size_t target = denseSphere().vertices.size() / 4;
    const auto two = vpi::compare::volumeToMeshAtCount(grid, 0.0, target);
    vpi::compare::AdaptivitySearchResult one;
    {
        tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
        one = vpi::compare::volumeToMeshAtCount(grid, 0.0, target);
    }
    EXPECT_EQ(one.adaptivity, two.adaptivity);
    EXPECT_EQ(one.tries.size(), two.tries.size());
    EXPECT_EQ(one.mesh.vertices, two.mesh.vertices);
    EXPECT_EQ(one.mesh.triangles, two.mesh.triangles);

    EXPECT_THROW(vpi::compare::volumeToMeshAtCount(grid, 0.0, 0), vpi::Error);
    vpi::compare::AdaptivitySearchSettings bad;
    bad.maxTries = 1;
    EXPECT_THROW(vpi::compare::volumeToMeshAtCount(grid, 0.0, 100, bad), vpi::Error);
}

TEST(DecimateQuadric, SphereReachesTheExactCountStaysClosedGenus0AndOnTheSurface)
{
    const TriangleMesh& dense = denseSphere();
    constexpr std::size_t kTarget = 500;
    const vpi::compare::DecimationResult d = vpi::compare::decimateQuadric(dense, kTarget);
    EXPECT_FALSE(d.inputRepaired);
    EXPECT_EQ(d.mesh.vertices.size(), kTarget);   // exact: one vertex per collapse
    EXPECT_EQ(d.collapses, dense.vertices.size() - kTarget);
    EXPECT_EQ(d.mesh.triangles.size(), 2 * kTarget - 4);
    expectClosedGenus(d.mesh, 0);
    // Quadric placement keeps vertices near the input surface: within 0.25 voxels of the
    // analytic sphere (the dense mesh itself is within ~0.05).
    double worst = 0.0;
    for (const auto& p : d.mesh.vertices) worst = std::max(worst, std::abs(p.length() - kRadius));
    EXPECT_LT(worst, 0.25);
    EXPECT_EQ(vpi::findSelfIntersections(d.mesh, 1).size(), 0u);
}

TEST(DecimateQuadric, TorusKeepsGenus1AndIsDeterministic)
{
    const vpi::compare::DecimationResult a = vpi::compare::decimateQuadric(denseTorus(), 600);
    EXPECT_EQ(a.mesh.vertices.size(), 600u);
    expectClosedGenus(a.mesh, 1);
    const vpi::compare::DecimationResult b = vpi::compare::decimateQuadric(denseTorus(), 600);
    EXPECT_EQ(a.mesh.vertices, b.mesh.vertices);
    EXPECT_EQ(a.mesh.triangles, b.mesh.triangles);
}

TEST(DecimateQuadric, BudgetAboveTheCountKeepsTheMeshAndBadInputThrows)
{
    const TriangleMesh& dense = denseSphere();
    const auto same = vpi::compare::decimateQuadric(dense, dense.vertices.size() + 10);
    EXPECT_EQ(same.mesh.vertices.size(), dense.vertices.size());
    EXPECT_EQ(same.mesh.triangles.size(), dense.triangles.size());
    EXPECT_EQ(same.collapses, 0u);
    try {
        vpi::compare::decimateQuadric(dense, 0);
        ADD_FAILURE() << "no throw";
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidSetting);
    }
    try {
        vpi::compare::decimateQuadric(TriangleMesh{}, 10);
        ADD_FAILURE() << "no throw";
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidInput);
    }
}

TEST(TopologyCheck, MatchesSameTopologyAndNamesTheDifference)
{
    const vpi::TopologyReport sphere = vpi::analyzeTopology(denseSphere());
    const vpi::TopologyReport torus = vpi::analyzeTopology(denseTorus());
    std::string why = "x";
    EXPECT_TRUE(vpi::compare::topologyMatches(sphere, sphere, &why));
    EXPECT_EQ(why, "");
    EXPECT_FALSE(vpi::compare::topologyMatches(sphere, torus, &why));
    EXPECT_NE(why.find("genus 1"), std::string::npos) << why;
    EXPECT_EQ(vpi::compare::topologySummary(torus), "1 closed genus 1");

    // A hole: one triangle removed makes it open, so not a closed manifold.
    TriangleMesh holed = denseSphere();
    holed.triangles.pop_back();
    EXPECT_FALSE(vpi::compare::topologyMatches(sphere, vpi::analyzeTopology(holed), &why));
}

TEST(TopologyCheck, HyperboloidReferenceIsTwoOpenSheetsInsideTheDomain)
{
    vpi::initialize();
    const vpi::Volume v = vpi::makeVolume(vpi::samples::hyperboloid(), "hyperboloid");
    const vpi::Field field(v, vpi::samples::kHyperboloidIso);
    const vpi::compare::ReferenceTopology ref = vpi::compare::referenceTopology(field);
    EXPECT_TRUE(ref.computed);
    // volumeToMesh closes the two caps against the inactive background...
    EXPECT_EQ(vpi::compare::topologySummary(ref.rawTopology), "2 closed genus 0,0");
    // ...the isosurface inside the field's domain is two open disks.
    EXPECT_GT(ref.droppedTriangles, 0u);
    EXPECT_EQ(vpi::compare::topologySummary(ref.topology), "2 open genus 0,0");
    for (const auto& c : ref.topology.components) {
        EXPECT_TRUE(c.manifold);
        EXPECT_EQ(c.boundaryLoops, 1u);
    }
}

#ifdef VPI_HAVE_VTK
// ---- flying edges + VTK quadric decimation ----------------------------------------------------

namespace {

// R^2 is no integer, so no voxel centre lies on the sphere and no sample is exactly the
// isovalue: flying edges would put coincident points (zero-area triangles) on such a voxel.
constexpr double kVtkRadius = 20.3;

const vpi::Volume& vtkSphereVolume()
{
    static const vpi::Volume v = sampleVolume([] { return vpi::samples::sphere(kVtkRadius); }, "sphere");
    return v;
}

/// The sphere as a fog volume (inside positive, vdb_tool -ls2fog): 0 outside, 1 at three voxels
/// in, so its 0.5 isosurface is a sphere 1.5 voxels inside the level set's.
const vpi::Volume& vtkFogVolume()
{
    static const vpi::Volume v = sampleVolume(
        [] {
            openvdb::FloatGrid::Ptr g = vpi::samples::sphere(kVtkRadius);
            openvdb::tools::sdfToFogVolume(*g);
            return g;
        },
        "fog");
    return v;
}

double rmsRadiusError(const TriangleMesh& m, double radius)
{
    double sum = 0.0;
    for (const auto& p : m.vertices) sum += (p.length() - radius) * (p.length() - radius);
    return std::sqrt(sum / static_cast<double>(m.vertices.size()));
}

/// Closed, manifold, genus 0, outward to the judge, @a budget vertices within 2%, vertices
/// within 0.1 voxel (RMS) of the sphere of @a radius.
void expectGoodSphere(const vpi::Volume& volume, double iso, double radius, std::size_t budget)
{
    const vpi::compare::VtkDecimationResult r =
        vpi::compare::flyingEdgesQuadric(*volume.grid, iso, volume.levelSet, budget);
    ASSERT_GT(r.denseVertices, budget);
    ASSERT_FALSE(r.reductions.empty());
    EXPECT_LE(static_cast<double>(distance(r.mesh.vertices.size(), budget)), 0.02 * budget)
        << r.mesh.vertices.size();
    expectClosedGenus(r.mesh, 0);
    EXPECT_EQ(vpi::analyzeTopology(r.mesh).degenerateTriangles, 0u);
    EXPECT_LT(rmsRadiusError(r.mesh, radius), 0.1);
    const vpi::Field field(volume, iso);
    const vpi::QualityReport q = vpi::judgeMesh(r.mesh, field, {4.0, false, false, 0});
    ASSERT_EQ(q.components.size(), 1u);
    EXPECT_EQ(q.components[0].orientation, vpi::ComponentOrientation::Outward);
}

} // namespace

TEST(FlyingEdgesQuadric, LevelSetSphereIsClosedOutwardAtTheBudgetAndOnTheSphere)
{
    expectGoodSphere(vtkSphereVolume(), 0.0, kVtkRadius, 1000);
    expectGoodSphere(vtkSphereVolume(), 0.0, kVtkRadius, 300);
}

TEST(FlyingEdgesQuadric, FogSphereIsOutwardToo)
{
    ASSERT_FALSE(vtkFogVolume().levelSet);
    expectGoodSphere(vtkFogVolume(), 0.5, kVtkRadius - 1.5, 1000);
}

TEST(FlyingEdgesQuadric, SamplesAtTheIsovalueLeaveNoZeroAreaTriangles)
{
    // The torus R = 20, r = 8 has samples exactly at 0 (e.g. (28, 0, 0)); flying edges puts
    // coincident points there, which the peer merges before decimating.
    const auto& grid = *torusVolume().grid;
    ASSERT_EQ(grid.tree().getValue(openvdb::Coord(28, 0, 0)), 0.f);
    for (const std::size_t budget : {std::size_t(1u << 30), std::size_t(900)}) {
        SCOPED_TRACE("budget " + std::to_string(budget));
        const auto r = vpi::compare::flyingEdgesQuadric(grid, 0.0, true, budget);
        if (budget < r.denseVertices) {
            EXPECT_LE(static_cast<double>(distance(r.mesh.vertices.size(), budget)), 0.02 * budget);
        }
        expectClosedGenus(r.mesh, 1);
        EXPECT_EQ(vpi::analyzeTopology(r.mesh).degenerateTriangles, 0u);
        EXPECT_EQ(vpi::findSelfIntersections(r.mesh, 1).size(), 0u);
    }
}

TEST(FlyingEdgesQuadric, DenseSurfaceMatchesMarchingCubesAndWorldTransformApplies)
{
    // A budget above the dense count: flying edges' surface as it is, no decimation, with one
    // vertex per grid edge whose ends lie on either side of the isovalue (marching cubes).
    const auto& grid = *vtkSphereVolume().grid;
    const auto dense = vpi::compare::flyingEdgesQuadric(grid, 0.0, true, 1u << 30);
    EXPECT_TRUE(dense.reductions.empty());
    std::size_t crossed = 0;
    openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox();
    box.expand(1);
    const auto acc = grid.getConstAccessor();
    for (auto it = box.beginXYZ(); it; ++it) {
        const openvdb::Coord c = *it;
        for (int axis = 0; axis < 3; ++axis) {
            openvdb::Coord n = c;
            n[axis] += 1;
            if (n[axis] > box.max()[axis]) continue;
            crossed += (acc.getValue(c) < 0.f) != (acc.getValue(n) < 0.f) ? 1 : 0;
        }
    }
    EXPECT_EQ(dense.denseVertices, crossed);
    EXPECT_EQ(dense.mesh.vertices.size(), crossed);
    EXPECT_EQ(dense.mesh.triangles.size(), 2 * dense.mesh.vertices.size() - 4);
    expectClosedGenus(dense.mesh, 0);

    // Voxel size 0.5 and a translation: the same surface, scaled and moved, still outward; a
    // mirrored transform (x -> -x) keeps it outward as well.
    for (const bool mirror : {false, true}) {
        SCOPED_TRACE(mirror ? "mirrored" : "scaled");
        openvdb::FloatGrid::Ptr g = grid.deepCopy();
        auto xform = openvdb::math::Transform::createLinearTransform(0.5);
        if (mirror) xform->preScale(openvdb::Vec3d(-1.0, 1.0, 1.0));
        xform->postTranslate(openvdb::Vec3d(3.0, 0.0, 0.0));
        g->setTransform(xform);
        const auto moved = vpi::compare::flyingEdgesQuadric(*g, 0.0, true, 1u << 30);
        ASSERT_EQ(moved.mesh.vertices.size(), dense.mesh.vertices.size());
        double worst = 0.0;
        for (const auto& p : moved.mesh.vertices) {
            worst = std::max(worst, std::abs((p - openvdb::Vec3d(3.0, 0.0, 0.0)).length() - 0.5 * kVtkRadius));
        }
        EXPECT_LT(worst, 0.5 * 0.1);
        expectClosedGenus(moved.mesh, 0);
    }
}

TEST(FlyingEdgesQuadric, IsDeterministicAtAnyThreadCount)
{
    const auto& grid = *vtkSphereVolume().grid;
    const auto a = vpi::compare::flyingEdgesQuadric(grid, 0.0, true, 700);
    vpi::compare::VtkDecimationResult b;
    {
        tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
        b = vpi::compare::flyingEdgesQuadric(grid, 0.0, true, 700);
    }
    EXPECT_EQ(a.reductions, b.reductions);
    EXPECT_EQ(a.mesh.vertices, b.mesh.vertices);
    EXPECT_EQ(a.mesh.triangles, b.mesh.triangles);
}

TEST(FlyingEdgesQuadric, BadBudgetEmptyGridAndNoSurfaceThrow)
{
    auto kindOf = [](auto&& f) {
        try {
            f();
        } catch (const vpi::Error& e) {
            return e.kind();
        }
        ADD_FAILURE() << "no throw";
        return vpi::Error::Kind::Internal;
    };
    const auto& grid = *vtkSphereVolume().grid;
    EXPECT_EQ(kindOf([&] { vpi::compare::flyingEdgesQuadric(grid, 0.0, true, 0); }),
              vpi::Error::Kind::InvalidSetting);
    EXPECT_EQ(kindOf([&] { vpi::compare::flyingEdgesQuadric(*openvdb::FloatGrid::create(), 0.0, true, 10); }),
              vpi::Error::Kind::InvalidInput);
    EXPECT_EQ(kindOf([&] { vpi::compare::flyingEdgesQuadric(grid, 100.0, true, 10); }),
              vpi::Error::Kind::InvalidInput);
}
#endif

// ---- the command ------------------------------------------------------------------------------

namespace {

struct CommandResult
{
    int status = -1;
    std::string err;
};

std::string slurp(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

CommandResult runCompare(const vpi_test::ScratchDir& dir, const std::string& args)
{
    const std::string err = dir.path("stderr.txt");
    const std::string cmd = std::string(VPI_ISO_COMPARE_PATH) + " " + args + " >" +
                            dir.path("stdout.txt") + " 2>" + err + " </dev/null";
    CommandResult r;
    const int raw = std::system(cmd.c_str());
    r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    r.err = slurp(err);
    return r;
}

std::string writeSmallSphere(const vpi_test::ScratchDir& dir)
{
    vpi::initialize();
    const std::string path = dir.path("ball.vdb");
    auto grid = vpi::samples::sphere(10.0);
    openvdb::io::File f(path);
    f.write({grid});
    f.close();
    return path;
}

#ifdef VPI_HAVE_VTK
constexpr std::size_t kVtkRows = 1;
#else
constexpr std::size_t kVtkRows = 0;
#endif
constexpr std::size_t kMethods = 3 + kVtkRows;   // ours, volumeToMesh, mc+decimation[, vtk]

std::size_t countLines(const std::string& text, const std::string& prefix)
{
    std::istringstream in(text);
    std::size_t n = 0;
    for (std::string line; std::getline(in, line);) n += line.rfind(prefix, 0) == 0 ? 1 : 0;
    return n;
}

} // namespace

TEST(IsoCompareCli, WritesTableJsonAndMeshes)
{
    const vpi_test::ScratchDir dir("peers");
    const std::string vdb = writeSmallSphere(dir);
    const CommandResult r = runCompare(dir, vdb + " -q --table " + dir.path("t.md") + " --json " +
                                                dir.path("t.json") + " --meshes " + dir.path("meshes"));
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.err, "");

    const std::string md = slurp(dir.path("t.md"));
    EXPECT_EQ(countLines(md, "| method | vertices | triangles |"), 1u) << md;
    EXPECT_EQ(countLines(md, "| --- |"), 1u);
    EXPECT_EQ(countLines(md, "| ours |"), 1u);
    EXPECT_EQ(countLines(md, "| volumeToMesh |"), 1u);
    EXPECT_EQ(countLines(md, "| mc+decimation |"), 1u);
    EXPECT_EQ(countLines(md, "| vtk-fe+decimation |"), kVtkRows);
    EXPECT_EQ(countLines(md, "| "), 2u + kMethods);   // header, separator, one row per method

    const nlohmann::json j = nlohmann::json::parse(slurp(dir.path("t.json")));
    EXPECT_EQ(j.at("schema"), "vdb_iso_compare/1");
    EXPECT_EQ(j.at("reference").at("topology"), "1 closed genus 0");
    ASSERT_EQ(j.at("groups").size(), 1u);
    const auto& g = j["groups"][0];
    ASSERT_EQ(g.at("methods").size(), kMethods);
    const std::size_t n = g.at("vertex_budget");
    EXPECT_EQ(g["methods"][0].at("method"), "ours");
    EXPECT_EQ(g["methods"][0].at("vertices"), n);
    EXPECT_EQ(g["methods"][1].at("method"), "volumeToMesh");
    EXPECT_EQ(g["methods"][2].at("method"), "mc+decimation");
    EXPECT_EQ(g["methods"][2].at("vertices"), n);
#ifdef VPI_HAVE_VTK
    const auto& vtk = g["methods"][3];
    EXPECT_EQ(vtk.at("method"), "vtk-fe+decimation");
    EXPECT_LE(std::abs(vtk.at("vertices").get<double>() - double(n)), 0.02 * double(n));
    EXPECT_GT(vtk.at("details").at("dense_vertices").get<std::size_t>(), n);
    EXPECT_EQ(vtk.at("report").at("topology").at("component_list").at(0).at("orientation"), "outward");
#endif
    for (const auto& m : g["methods"]) {
        EXPECT_TRUE(m.at("topology_correct").get<bool>()) << m.at("method") << ": " << m.at("topology_why");
        EXPECT_TRUE(m.at("surface_rms").is_number());
        EXPECT_GT(m.at("seconds").get<double>(), 0.0);
        // vertices counts the referenced ones; the report counts all.
        EXPECT_EQ(m.at("report").at("vertices").get<std::size_t>(),
                  m.at("vertices").get<std::size_t>() + m.at("unreferenced_vertices").get<std::size_t>());
        EXPECT_EQ(m.at("report").at("topology").at("unreferenced_vertices"), m.at("unreferenced_vertices"));
    }
    const std::string stem = "ball_";
    std::vector<std::string> methods{"ours", "volumetomesh", "mcdecimation"};
    if (kVtkRows) methods.push_back("vtkdecimation");
    for (const std::string& method : methods) {
        EXPECT_TRUE(fs::exists(dir.path("meshes/" + stem + method + "_" + std::to_string(n) + ".ply")))
            << method;
    }
}

TEST(IsoCompareCli, BadOptionsAndInputsAreOneLineErrors)
{
    const vpi_test::ScratchDir dir("peers");
    const std::string vdb = writeSmallSphere(dir);
    CommandResult r = runCompare(dir, vdb + " --table " + dir.path("t.txt"));
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("--table"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;

    r = runCompare(dir, vdb + " --scale -1");
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("--scale"), std::string::npos) << r.err;

    r = runCompare(dir, dir.path("missing.vdb") + " --json " + dir.path("t.json"));
    EXPECT_EQ(r.status, 3);
    EXPECT_NE(r.err.find("missing.vdb"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(dir.path("t.json")));

    r = runCompare(dir, vdb + " --json " + dir.path("no/such/dir/t.json"));
    EXPECT_EQ(r.status, 4);
    EXPECT_NE(r.err.find("t.json"), std::string::npos) << r.err;

    r = runCompare(dir, vdb + " --target-verts 300,0");
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("--target-verts"), std::string::npos) << r.err;
}

TEST(IsoCompareCli, SeveralBudgetsGiveOneRowGroupEach)
{
    const vpi_test::ScratchDir dir("peers");
    const std::string vdb = writeSmallSphere(dir);
    const std::size_t groups = 4;
    const CommandResult r =
        runCompare(dir, vdb + " -q --scale 1 1.5 --target-verts 150,300 --json " + dir.path("t.json"));
    ASSERT_EQ(r.status, 0) << r.err;
    const nlohmann::json j = nlohmann::json::parse(slurp(dir.path("t.json")));
    ASSERT_EQ(j.at("groups").size(), groups);
    EXPECT_EQ(j["groups"][0]["budget"]["label"], "scale 1");
    EXPECT_EQ(j["groups"][1]["budget"]["label"], "scale 1.5");
    // A coarser scale gives fewer vertices, and the peers follow the budget.
    EXPECT_LT(j["groups"][1]["vertex_budget"].get<std::size_t>(), j["groups"][0]["vertex_budget"].get<std::size_t>());
    for (const auto& g : j["groups"]) {
        ASSERT_EQ(g.at("methods").size(), kMethods);
        EXPECT_EQ(g["methods"][2]["vertices"], g["vertex_budget"]);
    }
    EXPECT_EQ(j["groups"][2]["budget"]["target_vertices"], 150);
    EXPECT_EQ(j["groups"][3]["budget"]["target_vertices"], 300);
    EXPECT_EQ(j["groups"][2]["budget"]["label"], "target 150 vertices");
    EXPECT_FALSE(j["groups"][2]["methods"][0]["details"]["scale_rounds"].empty());
}
