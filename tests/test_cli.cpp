// The command: every bad input gives one line on stderr naming the file, grid or option, a
// non-zero exit, and no output file; good runs keep stdout clean.
#include "vdb_particle_iso/mesh_analysis.h"
#include "vdb_particle_iso/mesh_io.h"
#include "vdb_particle_iso/volume.h"

#include <openvdb/tools/LevelSetPlatonic.h>
#include <openvdb/tools/LevelSetSphere.h>

#include "scratch_dir.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <sys/wait.h>

namespace fs = std::filesystem;

namespace {

struct RunResult
{
    int status = -1;
    std::string out, err;
};

std::string slurp(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    std::ostringstream os;
    os << in.rdbuf();
    return os.str();
}

class CliTest : public ::testing::Test
{
protected:
    void SetUp() override
    {
        vpi::initialize();
        sphere = path("sphere.vdb");
        auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(6.f, openvdb::Vec3f(0.f), 0.5f);
        g->setName("surface");
        write(sphere, {g});
    }

    std::string path(const std::string& name) const { return scratch.path(name); }

    static void write(const std::string& file, openvdb::GridPtrVec grids)
    {
        openvdb::io::File f(file);
        f.write(grids);
        f.close();
    }

    RunResult run(const std::string& args) const
    {
        const fs::path out = scratch.dir / "stdout.txt", err = scratch.dir / "stderr.txt";
        const std::string cmd = std::string(VPI_CLI_PATH) + " " + args + " >" + out.string() +
                                " 2>" + err.string() + " </dev/null";
        RunResult r;
        const int raw = std::system(cmd.c_str());
        r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
        r.out = slurp(out);
        r.err = slurp(err);
        return r;
    }

    /// A refused run: non-zero exit (not a crash), stdout empty, exactly one line on stderr
    /// containing every one of @a parts, and no file at any of @a outputs.
    void expectRefused(const std::string& args, std::initializer_list<std::string> parts,
                       std::initializer_list<std::string> outputs = {})
    {
        const RunResult r = run(args);
        EXPECT_GT(r.status, 0) << args;
        EXPECT_LT(r.status, 128) << "crashed: " << args;
        EXPECT_TRUE(r.out.empty()) << r.out;
        ASSERT_FALSE(r.err.empty()) << args;
        EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line:\n" << r.err;
        for (const auto& p : parts) EXPECT_NE(r.err.find(p), std::string::npos) << r.err << " lacks '" << p << "'";
        for (const auto& o : outputs) EXPECT_FALSE(fs::exists(o)) << o << " was written";
    }

    vpi_test::ScratchDir scratch{"cli"};
    std::string sphere;
};

TEST_F(CliTest, HelpAndVersion)
{
    RunResult r = run("--help");
    EXPECT_EQ(r.status, 0);
    for (const char* opt : {"--grid", "--iso", "--scale", "--points", "--stats", "--threads", "--quiet", "--verbose"}) {
        EXPECT_NE(r.out.find(opt), std::string::npos) << opt;
    }
    r = run("--version");
    EXPECT_EQ(r.status, 0);
    EXPECT_NE(r.out.find("vdb_particle_iso"), std::string::npos);
}

TEST_F(CliTest, MissingFile)
{
    const std::string pts = path("p.vdb");
    expectRefused(path("missing.vdb") + " --points " + pts, {"missing.vdb", "cannot open"}, {pts});
}

TEST_F(CliTest, NotAVdb)
{
    const std::string bad = path("bad.vdb"), pts = path("p.vdb");
    std::ofstream(bad) << "hello\n";
    expectRefused(bad + " --points " + pts, {"bad.vdb", "not a readable VDB"}, {pts});
}

TEST_F(CliTest, TruncatedVdb)
{
    const std::string cut = path("cut.vdb"), pts = path("p.vdb");
    fs::copy_file(sphere, cut);
    fs::resize_file(cut, fs::file_size(sphere) * 2 / 3);
    expectRefused(cut + " --points " + pts, {"cut.vdb"}, {pts});
}

TEST_F(CliTest, NoScalarGrid)
{
    auto vec = openvdb::Vec3SGrid::create();
    vec->setName("vel");
    vec->tree().setValue(openvdb::Coord(0), openvdb::Vec3s(1.f));
    const std::string file = path("vec.vdb"), pts = path("p.vdb");
    write(file, {vec});
    expectRefused(file + " --points " + pts, {"vec.vdb", "no scalar", "vel"}, {pts});
}

TEST_F(CliTest, UnknownGridName)
{
    const std::string pts = path("p.vdb");
    expectRefused(sphere + " --grid density --points " + pts, {"sphere.vdb", "density", "surface"}, {pts});
}

TEST_F(CliTest, IsovalueWithoutCrossingGivesTheRange)
{
    const std::string pts = path("p.vdb");
    expectRefused(sphere + " --iso 40 --points " + pts, {"surface", "--iso 40", "range"}, {pts});
}

TEST_F(CliTest, NonFiniteVoxel)
{
    auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(6.f, openvdb::Vec3f(0.f), 0.5f);
    g->setName("surface");
    g->tree().setValue(openvdb::Coord(12, 0, 0), std::nanf(""));
    const std::string file = path("nan.vdb"), pts = path("p.vdb");
    write(file, {g});
    expectRefused(file + " --points " + pts, {"nan.vdb", "non-finite", "[12, 0, 0]"}, {pts});
}

TEST_F(CliTest, EmptyGrid)
{
    auto g = openvdb::FloatGrid::create();
    g->setName("nothing");
    const std::string file = path("empty.vdb"), pts = path("p.vdb");
    write(file, {g});
    expectRefused(file + " --points " + pts, {"empty.vdb", "nothing", "empty"}, {pts});
}

TEST_F(CliTest, UnknownOutputExtension)
{
    const std::string out = path("mesh.xyz");
    expectRefused(sphere + " -o " + out, {"mesh.xyz"}, {out});
}

TEST_F(CliTest, UnwritableOutputPath)
{
    const std::string notDir = path("file.txt");
    std::ofstream(notDir) << "x";
    expectRefused(sphere + " --points " + notDir + "/p.vdb", {"file.txt/p.vdb"});
    expectRefused(sphere + " -o /nonexistent-dir/x.obj", {"/nonexistent-dir/x.obj"});
}

TEST_F(CliTest, NonsenseOptionValues)
{
    const std::string pts = path("p.vdb");
    expectRefused(sphere + " --scale -1 --points " + pts, {"--scale"}, {pts});
    expectRefused(sphere + " --scale 0 --points " + pts, {"--scale"}, {pts});
    expectRefused(sphere + " --threads 0 --points " + pts, {"--threads"}, {pts});
    expectRefused(sphere + " --iso banana --points " + pts, {"--iso"}, {pts});
    expectRefused(sphere + " --target-verts 0 --points " + pts, {"--target-verts"}, {pts});
    expectRefused(sphere + " --target-verts -5 --points " + pts, {"--target-verts"}, {pts});
    expectRefused(sphere + " --points " + path("p.txt"), {"--points", "p.txt"});
    expectRefused(sphere, {"nothing to write"});
    // So coarse that the particles make no triangle: refused, not an empty mesh. A flat sheet
    // (a fog ramp across a 24-voxel box), since a closed surface keeps a dozen particles at any
    // scale (ParticleSettings::featureCap): the sphere at scale 30 is meshed.
    const std::string ramp = path("ramp.vdb");
    {
        auto g = openvdb::FloatGrid::create(0.f);
        auto acc = g->getAccessor();
        for (int i = 0; i < 24; ++i)
            for (int j = 0; j < 24; ++j)
                for (int k = 0; k < 24; ++k)
                    acc.setValue(openvdb::Coord(i, j, k), std::clamp(0.5f + (float(i) - 11.5f) / 20.f, 0.f, 1.f));
        g->setGridClass(openvdb::GRID_FOG_VOLUME);
        g->setName("ramp");
        write(ramp, {g});
    }
    const std::string obj = path("coarse.obj");
    expectRefused(ramp + " --scale 30 -o " + obj, {"--scale 30", "too few", "ramp"}, {obj});
    // Enough particles for a closed surface but too far apart for any triangle the rules allow:
    // OpenVDB's icosahedron at scale 10 keeps 10 (its flat faces and creases are not bounded;
    // sigma-hat is about as large as the solid; at scale 8 it keeps 76 and is meshed).
    const std::string ico = path("ico.vdb");
    {
        auto g = openvdb::tools::createLevelSetIcosahedron<openvdb::FloatGrid>(30.f, openvdb::Vec3f(0.f), 1.f, 3.f);
        g->setName("ico");
        write(ico, {g});
    }
    expectRefused(ico + " --scale 10 -o " + obj, {"--scale 10", "too sparse", "ico"}, {obj});
    const RunResult coarse = run(sphere + " --scale 30 -q -o " + obj);
    ASSERT_EQ(coarse.status, 0) << coarse.err;
    const vpi::TopologyReport topo = vpi::analyzeTopology(vpi::readMesh(obj));
    EXPECT_TRUE(topo.closedManifold());
    ASSERT_EQ(topo.components.size(), 1u);
    EXPECT_EQ(topo.components[0].genus, 0);
}

TEST_F(CliTest, PointsRunKeepsStdoutCleanAndWritesStats)
{
    const std::string pts = path("p.vdb"), stats = path("s.json");
    const RunResult r = run(sphere + " --points " + pts + " --stats " + stats + " -q");
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(r.out.empty());
    EXPECT_TRUE(r.err.empty()) << r.err;
    EXPECT_TRUE(fs::exists(pts));
    const std::string json = slurp(stats);
    for (const char* key : {"\"input\"", "\"grid\"", "\"isovalue\"", "\"seeds\"", "\"stages\""}) {
        EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
    }
}

TEST_F(CliTest, TargetVertsEndsWithinFivePercentAndSaysHowManyAdjustments)
{
    const std::string mesh = path("b.obj"), stats = path("b.json");
    const RunResult r = run(sphere + " -o " + mesh + " --target-verts 150 --stats " + stats + " -q");
    ASSERT_EQ(r.status, 0) << r.err;
    const std::size_t v = vpi::readMesh(mesh).vertices.size();
    EXPECT_LE(std::abs(double(v) - 150.0), 0.05 * 150.0) << v << " vertices";
    const std::string json = slurp(stats);
    for (const char* key : {"\"budget\"", "\"adjustments\"", "\"reached\": true", "\"rounds\""}) {
        EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
    }
}

TEST_F(CliTest, MeshesAClosedSurfaceIdenticallyAtAnyThreadCount)
{
    const std::string one = path("one.ply"), two = path("two.ply"), png = path("p.png");
    RunResult r = run(sphere + " -o " + one + " --threads 1 -q");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(r.out.empty());
    r = run(sphere + " -o " + two + " --threads 2 --preview " + png + " -q");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(slurp(one), slurp(two)) << "output depends on the thread count";
    EXPECT_EQ(slurp(png).substr(1, 3), "PNG");

    const vpi::TriangleMesh mesh = vpi::readMesh(one);
    const vpi::TopologyReport topo = vpi::analyzeTopology(mesh);
    EXPECT_GT(mesh.vertices.size(), 50u);
    EXPECT_TRUE(topo.closedManifold());
    ASSERT_EQ(topo.components.size(), 1u);
    EXPECT_EQ(topo.components[0].genus, 0);
    EXPECT_GT(topo.components[0].signedVolume, 0.0);   // wound outward
    EXPECT_EQ(mesh.normals.size(), mesh.vertices.size());
}

TEST_F(CliTest, ReadmeListsExactlyTheOptionsOfHelp)
{
    // One table of options (CLI11) drives parsing, --help and the README's option list.
    const RunResult r = run("--help");
    ASSERT_EQ(r.status, 0);
    const std::string readme = slurp(fs::path(VPI_SOURCE_DIR) / "README.md");
    std::istringstream lines(r.out);
    std::string line;
    while (std::getline(lines, line)) {
        if (line.empty()) continue;
        EXPECT_NE(readme.find("    " + line + "\n"), std::string::npos)
            << "README.md lacks the --help line (indented by 4):\n" << line;
    }
}

TEST_F(CliTest, FailedRunDoesNotClobberAnExistingFile)
{
    const std::string pts = path("p.vdb");
    std::ofstream(pts) << "precious";
    expectRefused(sphere + " --iso 40 --points " + pts, {"--iso 40"});
    EXPECT_EQ(slurp(pts), "precious");
}

TEST_F(CliTest, MeshFailingItsSelfCheckExitsSevenAndIsNotWritten)
{
    // VPI_DEBUG_DROP_TRIANGLES (a test hook of the command) drops a triangle before the check.
    struct Env
    {
        Env() { ::setenv("VPI_DEBUG_DROP_TRIANGLES", "1", 1); }
        ~Env() { ::unsetenv("VPI_DEBUG_DROP_TRIANGLES"); }
    } env;
    const std::string mesh = path("m.ply"), pts = path("p.vdb"), png = path("p.png");
    const std::string stats = path("s.json"), report = path("r.json");
    const std::string outputs = " -o " + mesh + " --points " + pts + " --preview " + png +
                                " --stats " + stats + " --report " + report;
    RunResult r = run(sphere + outputs + " -q");
    EXPECT_EQ(r.status, 7) << r.err;
    EXPECT_TRUE(r.out.empty());
    EXPECT_EQ(r.err, "vdb_particle_iso: error: " + sphere + ": the mesh fails its self-check: " +
                         "1 of 1 component open, 3 boundary edges\n");
    for (const auto& f : {mesh, pts, png}) EXPECT_FALSE(fs::exists(f)) << f << " was written";
    EXPECT_NE(slurp(stats).find("\"summary\": \"1 of 1 component open, 3 boundary edges\""),
              std::string::npos) << slurp(stats);
    EXPECT_NE(slurp(report).find("\"boundary_edges\": 3"), std::string::npos);

    // --keep-failed writes them all, and the status still says the mesh failed.
    r = run(sphere + outputs + " -q --keep-failed");
    EXPECT_EQ(r.status, 7) << r.err;
    for (const auto& f : {mesh, pts, png}) EXPECT_TRUE(fs::exists(f)) << f << " not written";
    EXPECT_EQ(vpi::analyzeTopology(vpi::readMesh(mesh)).boundaryEdges, 3u);
}

TEST_F(CliTest, EveryWrittenMeshPassedItsSelfCheck)
{
    const std::string mesh = path("m.ply"), stats = path("s.json");
    const RunResult r = run(sphere + " -o " + mesh + " --stats " + stats + " -q");
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_TRUE(r.err.empty()) << r.err;
    const std::string json = slurp(stats);
    for (const char* key :
         {"\"self_check\"", "\"ok\": true", "\"summary\": \"\"", "\"left_out\": []"})
        EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
}

} // namespace
