// Quality report: accuracy, coverage, topology and orientation on meshes whose answers are known
// (a level-set sphere's own dense volumeToMesh surface, with a hole, offset, or inward-wound),
// and the vdb_mesh_report command run as a user runs it.
#include "analysis/report_json.h"
#include "samples/samples.h"
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/mesh_io.h"
#include "vdb_particle_iso/quality_report.h"
#include "vdb_particle_iso/volume.h"

#include <nlohmann/json.hpp>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/LevelSetUtil.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <tbb/global_control.h>

#include "mesh_fixtures.h"
#include "scratch_dir.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <sys/wait.h>
#include <unistd.h>

namespace fs = std::filesystem;
using openvdb::Vec3d;

namespace {

constexpr double kVoxel = 0.5;
constexpr double kRadius = 10.0; // 20 voxels

using vpi_test::denseMesh;

openvdb::FloatGrid::Ptr sphereGrid(float halfWidth = 3.f)
{
    vpi::initialize();
    auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(
        static_cast<float>(kRadius), openvdb::Vec3f(1.f, -2.f, 0.5f), static_cast<float>(kVoxel), halfWidth);
    g->setName("surface");
    return g;
}

struct Sphere
{
    vpi::Volume volume = vpi::makeVolume(sphereGrid(), "surface");
    vpi::Field field{volume, 0.0};
    vpi::TriangleMesh mesh = denseMesh(*volume.grid, true);
};

const Sphere& sphere()
{
    static const Sphere s;
    return s;
}

} // namespace

TEST(QualityReport, DenseSphereIsAccurateClosedAndOutward)
{
    const Sphere& s = sphere();
    const vpi::QualityReport r = vpi::judgeMesh(s.mesh, s.field);
    EXPECT_EQ(r.vertices, s.mesh.vertices.size());
    EXPECT_EQ(r.triangles, s.mesh.triangles.size());
    EXPECT_DOUBLE_EQ(r.voxelLength, kVoxel);
    // Tolerances: the dual marching-cubes vertices of a 20-voxel sphere sit within a few
    // hundredths of a voxel of the trilinear isosurface.
    EXPECT_EQ(r.vertexAccuracy.samples, s.mesh.vertices.size());
    EXPECT_EQ(r.vertexAccuracy.outOfDomain, 0u);
    EXPECT_LT(r.vertexAccuracy.rms, 0.05);
    EXPECT_LT(r.vertexAccuracy.max, 0.2);
    EXPECT_GE(r.surfaceAccuracy.samples, s.mesh.triangles.size());
    EXPECT_LT(r.surfaceAccuracy.rms, 0.05);
    EXPECT_LE(r.surfaceAccuracy.p99, r.surfaceAccuracy.max);
    EXPECT_LE(r.vertexAccuracy.rms, r.vertexAccuracy.max);
    // Coverage against the very same reference surface.
    ASSERT_TRUE(r.coverageComputed);
    EXPECT_EQ(r.referenceTriangles, s.mesh.triangles.size());
    EXPECT_LT(r.coverage.max, 1.0);
    EXPECT_LT(r.coverage.p99, 0.01);
    // Topology.
    ASSERT_EQ(r.topology.components.size(), 1u);
    ASSERT_EQ(r.components.size(), 1u);
    EXPECT_TRUE(r.components[0].topology.closed);
    EXPECT_EQ(r.components[0].topology.genus, 0);
    EXPECT_EQ(r.components[0].orientation, vpi::ComponentOrientation::Outward);
    EXPECT_GT(r.components[0].outwardAreaFraction, 0.999);
    EXPECT_GT(r.components[0].topology.signedVolume, 0.0);
    EXPECT_TRUE(r.topology.closedManifold());
    ASSERT_TRUE(r.intersectionsComputed);
    EXPECT_EQ(r.intersectingPairs, 0u);
    // Quality comes from triangleQuality(): sane ranges.
    EXPECT_GT(r.quality.meanRadiusRatio, 0.3);
    EXPECT_LE(r.quality.meanRadiusRatio, 1.0);
    EXPECT_LE(r.quality.minAngleDeg, r.quality.p5MinAngleDeg);
}

TEST(QualityReport, OpenVdbWindingIsReportedInward)
{
    const Sphere& s = sphere();
    vpi::ReportSettings rs;
    rs.coverage = false;
    rs.intersections = false;
    const vpi::QualityReport r = vpi::judgeMesh(denseMesh(*s.volume.grid, false), s.field, rs);
    ASSERT_EQ(r.components.size(), 1u);
    EXPECT_EQ(r.components[0].orientation, vpi::ComponentOrientation::Inward);
    EXPECT_LT(r.components[0].outwardAreaFraction, 0.001);
    EXPECT_LT(r.components[0].topology.signedVolume, 0.0);
    EXPECT_EQ(r.topology.misorientedEdges, 0u);
    EXPECT_FALSE(r.coverageComputed);
    EXPECT_FALSE(r.intersectionsComputed);
}

TEST(QualityReport, MixedWindingIsReportedMixed)
{
    const Sphere& s = sphere();
    vpi::TriangleMesh m = s.mesh;
    for (std::size_t t = 0; t < m.triangles.size(); t += 2) std::swap(m.triangles[t][1], m.triangles[t][2]);
    vpi::ReportSettings rs;
    rs.coverage = false;
    rs.intersections = false;
    const vpi::QualityReport r = vpi::judgeMesh(m, s.field, rs);
    EXPECT_GT(r.topology.misorientedEdges, 0u);
    ASSERT_EQ(r.components.size(), 1u);
    EXPECT_EQ(r.components[0].orientation, vpi::ComponentOrientation::Mixed);
}

TEST(QualityReport, FogVolumeUsesItsOutsideSign)
{
    // A fog volume is inside where the value is above the isovalue: the report must judge the
    // winding by that, and the sign of the signed volume tells the truth for a sphere.
    // Band of 6 voxels: the 0.5 surface lies 3 voxels inside, where all cell corners are active
    // (the field's fog domain).
    openvdb::FloatGrid::Ptr fog = sphereGrid(6.f);
    openvdb::tools::sdfToFogVolume(*fog);
    const vpi::Volume volume = vpi::makeVolume(fog, "density");
    ASSERT_FALSE(volume.levelSet);
    const vpi::Field field(volume, 0.5);
    for (bool ccw : {false, true}) {
        const vpi::TriangleMesh m = denseMesh(*fog, ccw, 0.5);
        const vpi::QualityReport r = vpi::judgeMesh(m, field);
        ASSERT_EQ(r.components.size(), 1u);
        const auto& c = r.components[0];
        EXPECT_TRUE(c.topology.closed);
        EXPECT_EQ(c.orientation, c.topology.signedVolume > 0.0 ? vpi::ComponentOrientation::Outward
                                                               : vpi::ComponentOrientation::Inward)
            << "ccw " << ccw;
        EXPECT_EQ(r.vertexAccuracy.outOfDomain, 0u);
        EXPECT_LT(r.vertexAccuracy.rms, 0.05);
        EXPECT_LT(r.coverage.max, 1.0);
    }
}

TEST(QualityReport, HoleShowsInCoverageAndBoundary)
{
    const Sphere& s = sphere();
    vpi::TriangleMesh m = s.mesh;
    const Vec3d center(1.0 + kRadius, -2.0, 0.5); // a point of the sphere
    const double holeRadius = 3.0;                // world units = 6 voxels
    std::vector<std::array<std::uint32_t, 3>> kept;
    for (const auto& t : m.triangles) {
        const Vec3d c = (m.vertices[t[0]] + m.vertices[t[1]] + m.vertices[t[2]]) / 3.0;
        if ((c - center).length() > holeRadius) kept.push_back(t);
    }
    ASSERT_LT(kept.size(), m.triangles.size());
    m.triangles = kept;
    const vpi::QualityReport r = vpi::judgeMesh(m, s.field);
    EXPECT_GT(r.coverage.max, 2.0);
    // The farthest reference point from the rim is the hole's centre: about 6 voxels.
    EXPECT_LT(r.coverage.max, 7.0);
    EXPECT_GT(r.topology.boundaryEdges, 0u);
    EXPECT_EQ(r.topology.boundaryLoops, 1u);
    ASSERT_EQ(r.components.size(), 1u);
    EXPECT_FALSE(r.components[0].topology.closed);
    EXPECT_EQ(r.components[0].topology.genus, 0);
    EXPECT_EQ(r.components[0].orientation, vpi::ComponentOrientation::Outward);
    EXPECT_LT(r.vertexAccuracy.rms, 0.05); // what is there is still accurate
}

TEST(QualityReport, OpenFogSurfaceCoverageIgnoresTheCapsAtTheDataBox)
{
    // The hyperboloid's sheets run into the faces of its dense 32^3 box; volumeToMesh closes
    // them there along the faces. A mesh of the sheets alone (the reference without the cap
    // triangles, i.e. those with a vertex outside the field's domain) covers the isosurface:
    // its coverage must stay under a voxel, the cap samples being left out, not counted as holes.
    vpi::initialize();
    const vpi::Volume volume = vpi::makeVolume(vpi::samples::hyperboloid(), "hyperboloid");
    const vpi::Field field(volume, vpi::samples::kHyperboloidIso);
    const vpi::TriangleMesh dense = denseMesh(*volume.grid, true, field.isovalue());
    vpi::Field::Sampler smp = field.sampler();
    vpi::TriangleMesh sheets = dense;
    sheets.triangles.clear();
    for (const auto& t : dense.triangles) {
        if (smp.inDomain(dense.vertices[t[0]]) && smp.inDomain(dense.vertices[t[1]]) &&
            smp.inDomain(dense.vertices[t[2]]))
            sheets.triangles.push_back(t);
    }
    ASSERT_LT(sheets.triangles.size(), dense.triangles.size()) << "no cap to drop";
    const vpi::QualityReport r = vpi::judgeMesh(sheets, field);
    ASSERT_TRUE(r.coverageComputed);
    EXPECT_GT(r.coverage.outOfDomain, 0u);
    EXPECT_GT(r.coverage.samples, r.coverage.outOfDomain);
    EXPECT_LT(r.coverage.max, 1.0);
    EXPECT_EQ(r.components.size(), 2u);   // the two sheets
}

TEST(QualityReport, OffsetByHalfAVoxelMeasuresHalfAVoxel)
{
    const Sphere& s = sphere();
    vpi::TriangleMesh m = s.mesh;
    vpi::Field::Sampler smp = s.field.sampler();
    for (auto& v : m.vertices) {
        double F = 0.0;
        Vec3d g;
        ASSERT_TRUE(smp.sample(v, F, g));
        v += 0.5 * kVoxel * g.unitSafe();
    }
    const vpi::QualityReport r = vpi::judgeMesh(m, s.field);
    EXPECT_NEAR(r.vertexAccuracy.rms, 0.5, 0.05);
    EXPECT_NEAR(r.surfaceAccuracy.rms, 0.5, 0.05);
    EXPECT_NEAR(r.vertexAccuracy.max, 0.5, 0.15);
    EXPECT_NEAR(r.coverage.max, 0.5, 0.15);
    EXPECT_EQ(r.components[0].orientation, vpi::ComponentOrientation::Outward);
}

TEST(QualityReport, SameResultAtAnyThreadCount)
{
    const Sphere& s = sphere();
    std::string one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = vpi::reportJson(vpi::judgeMesh(s.mesh, s.field));
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = vpi::reportJson(vpi::judgeMesh(s.mesh, s.field));
    }
    EXPECT_EQ(one, two);
}

TEST(QualityReport, JsonHasTheKeys)
{
    const Sphere& s = sphere();
    const vpi::QualityReport r = vpi::judgeMesh(s.mesh, s.field);
    const auto j = nlohmann::json::parse(vpi::reportJson(r));
    EXPECT_EQ(j.at("vertices").get<std::size_t>(), s.mesh.vertices.size());
    EXPECT_EQ(j.at("triangles").get<std::size_t>(), s.mesh.triangles.size());
    for (const char* k : {"min_angle_deg", "p5_min_angle_deg", "percent_under_20", "percent_under_30",
                          "mean_radius_ratio"})
        EXPECT_TRUE(j.at("quality").contains(k)) << k;
    for (const char* where : {"vertices", "surface"})
        for (const char* k : {"rms", "p99", "max", "samples", "out_of_domain"})
            EXPECT_TRUE(j.at("accuracy").at(where).contains(k)) << where << "." << k;
    EXPECT_NEAR(j["accuracy"]["vertices"]["rms"].get<double>(), r.vertexAccuracy.rms, 1e-12);
    for (const char* k : {"p99", "max", "samples"}) EXPECT_TRUE(j.at("coverage").contains(k)) << k;
    const auto& t = j.at("topology");
    for (const char* k : {"components", "closed_components", "boundary_edges", "non_manifold_edges",
                          "misoriented_edges", "intersecting_pairs", "component_list"})
        EXPECT_TRUE(t.contains(k)) << k;
    ASSERT_EQ(t["component_list"].size(), 1u);
    EXPECT_EQ(t["component_list"][0]["genus"].get<int>(), 0);
    EXPECT_EQ(t["component_list"][0]["orientation"].get<std::string>(), "outward");
    EXPECT_EQ(t["intersecting_pairs"].get<int>(), 0);
    // One line when asked.
    EXPECT_EQ(vpi::reportJson(r, -1).find('\n'), std::string::npos);
}

TEST(QualityReport, BadSettingsAndBadMeshThrow)
{
    const Sphere& s = sphere();
    vpi::ReportSettings rs;
    rs.samplesPerVoxelArea = 0.0;
    try {
        vpi::judgeMesh(s.mesh, s.field, rs);
        FAIL() << "no throw";
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidSetting);
    }
    vpi::TriangleMesh bad = s.mesh;
    bad.triangles.push_back({0, 1, static_cast<std::uint32_t>(bad.vertices.size())});
    try {
        vpi::judgeMesh(bad, s.field);
        FAIL() << "no throw";
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidInput);
    }
}

// ---- the command --------------------------------------------------------------------------

namespace {

std::string slurp(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    std::ostringstream os;
    os << in.rdbuf();
    return os.str();
}

struct CommandResult
{
    int status = -1;
    std::string out, err;
};

CommandResult runReport(const fs::path& dir, const std::string& args)
{
    const fs::path out = dir / "stdout.txt", err = dir / "stderr.txt";
    const std::string cmd = std::string(VPI_MESH_REPORT_PATH) + " " + args + " >" + out.string() +
                            " 2>" + err.string() + " </dev/null";
    CommandResult r;
    const int raw = std::system(cmd.c_str());
    r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
}

class MeshReportCli : public ::testing::Test
{
protected:
    void SetUp() override
    {
        vdb = (dir / "sphere.vdb").string();
        obj = (dir / "sphere.obj").string();
        openvdb::io::File f(vdb);
        f.write({sphere().volume.grid});
        f.close();
        vpi::writeMesh(obj, sphere().mesh);
    }
    vpi_test::ScratchDir scratch{"quality_report"};
    const fs::path& dir = scratch.dir;
    std::string vdb, obj;
};

} // namespace

TEST_F(MeshReportCli, PrintsJson)
{
    const CommandResult r = runReport(dir, obj + " " + vdb + " --grid surface");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(r.err.empty()) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j.at("triangles").get<std::size_t>(), sphere().mesh.triangles.size());
    EXPECT_LT(j["accuracy"]["vertices"]["rms"].get<double>(), 0.05);
    EXPECT_LT(j["coverage"]["max"].get<double>(), 1.0);
    EXPECT_EQ(j["topology"]["component_list"][0]["orientation"].get<std::string>(), "outward");

    const std::string out = (dir / "report.json").string();
    const CommandResult w = runReport(dir, obj + " " + vdb + " -o " + out);
    ASSERT_EQ(w.status, 0) << w.err;
    EXPECT_TRUE(w.out.empty());
    EXPECT_EQ(nlohmann::json::parse(slurp(out)), j);
}

TEST_F(MeshReportCli, PreviewIsAPngOfTheGivenSize)
{
    const std::string png = (dir / "sphere.png").string();
    const CommandResult r = runReport(dir, obj + " " + vdb + " --no-coverage --preview " + png +
                                               " --size 120 50 --view 10 20 --pink");
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string bytes = slurp(png);
    ASSERT_GT(bytes.size(), 24u);
    EXPECT_EQ(bytes.substr(1, 3), "PNG");
    // IHDR: width and height, big-endian, at bytes 16-23.
    auto be32 = [&](std::size_t o) {
        return (unsigned(std::uint8_t(bytes[o])) << 24) | (unsigned(std::uint8_t(bytes[o + 1])) << 16) |
               (unsigned(std::uint8_t(bytes[o + 2])) << 8) | unsigned(std::uint8_t(bytes[o + 3]));
    };
    EXPECT_EQ(be32(16), 120u);
    EXPECT_EQ(be32(20), 50u);

    const std::string jpg = (dir / "sphere.jpg").string();
    const CommandResult bad = runReport(dir, obj + " " + vdb + " --preview " + jpg);
    EXPECT_EQ(bad.status, 2);
    EXPECT_NE(bad.err.find("--preview"), std::string::npos) << bad.err;
    EXPECT_FALSE(fs::exists(jpg));
}

TEST_F(MeshReportCli, BadMeshPathIsOneLineError)
{
    const std::string missing = (dir / "missing.obj").string();
    const CommandResult r = runReport(dir, missing + " " + vdb);
    EXPECT_GT(r.status, 0);
    EXPECT_LT(r.status, 128);
    EXPECT_TRUE(r.out.empty()) << r.out;
    ASSERT_FALSE(r.err.empty());
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
    EXPECT_NE(r.err.find("missing.obj"), std::string::npos) << r.err;
}

TEST_F(MeshReportCli, BadGridIsOneLineError)
{
    const CommandResult r = runReport(dir, obj + " " + vdb + " --grid nosuchgrid");
    EXPECT_GT(r.status, 0);
    EXPECT_LT(r.status, 128);
    EXPECT_TRUE(r.out.empty()) << r.out;
    EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
    EXPECT_NE(r.err.find("nosuchgrid"), std::string::npos) << r.err;
}
