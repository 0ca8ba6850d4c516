// Tests for mesh_io.h and atomic_file.h: round trips, byte-identical output, error messages,
// atomic replacement (no partial file, no clobbering), readers for the variants of each format.
#include "vdb_particle_iso/atomic_file.h"
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/geometry.h"
#include "vdb_particle_iso/mesh_io.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <dirent.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

using vpi::Error;
using vpi::TriangleMesh;
using Vec3d = openvdb::math::Vec3d;

namespace {

/// A fresh empty directory under /tmp, removed (with its files) at the end of the test.
class TempDir
{
public:
    TempDir()
    {
        char tmpl[] = "/tmp/vpi_test_mesh_io_XXXXXX";
        const char* d = ::mkdtemp(tmpl);
        if (!d) throw std::runtime_error("mkdtemp failed");
        mPath = d;
    }
    ~TempDir()
    {
        for (const auto& f : files()) std::remove((mPath + "/" + f).c_str());
        ::rmdir(mPath.c_str());
    }
    std::string file(const std::string& name) const { return mPath + "/" + name; }
    const std::string& path() const { return mPath; }
    std::vector<std::string> files() const
    {
        std::vector<std::string> out;
        if (DIR* d = ::opendir(mPath.c_str())) {
            while (dirent* e = ::readdir(d)) {
                const std::string n = e->d_name;
                if (n != "." && n != "..") out.push_back(n);
            }
            ::closedir(d);
        }
        std::sort(out.begin(), out.end());
        return out;
    }

private:
    std::string mPath;
};

std::string slurp(const std::string& path)
{
    std::ifstream is(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(is), std::istreambuf_iterator<char>());
}

void spit(const std::string& path, const std::string& data)
{
    std::ofstream os(path, std::ios::binary);
    os << data;
}

/// A closed UV-sphere-like mesh with awkward coordinates: #V = 2 + rings*segs, all distinct,
/// normals = unit radial vectors, triangles counter-clockwise from outside.
TriangleMesh testMesh(int rings = 7, int segs = 11)
{
    TriangleMesh m;
    const Vec3d c(0.123456789012, -3.3333333333, 1.0e3 / 7.0);
    const double r = 2.718281828459;
    const double pi = vpi::kPi;
    m.vertices.push_back(c + Vec3d(0, 0, r));
    for (int i = 1; i <= rings; ++i) {
        const double th = pi * i / (rings + 1);
        for (int j = 0; j < segs; ++j) {
            const double ph = 2.0 * pi * j / segs;
            m.vertices.push_back(c + r * Vec3d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)));
        }
    }
    m.vertices.push_back(c + Vec3d(0, 0, -r));
    for (const auto& v : m.vertices) m.normals.push_back((v - c).unitSafe());
    auto id = [&](int ring, int j) { return std::uint32_t(1 + (ring - 1) * segs + (j % segs)); };
    const std::uint32_t south = std::uint32_t(m.vertices.size() - 1);
    for (int j = 0; j < segs; ++j) m.triangles.push_back({0, id(1, j), id(1, j + 1)});
    for (int i = 1; i < rings; ++i) {
        for (int j = 0; j < segs; ++j) {
            m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
    }
    for (int j = 0; j < segs; ++j) m.triangles.push_back({id(rings, j), south, id(rings, j + 1)});
    return m;
}

double asFloat(double x) { return double(float(x)); }

template <typename F>
Error expectError(F&& f)
{
    try {
        f();
    } catch (const Error& e) {
        return e;
    } catch (const std::exception& e) {
        ADD_FAILURE() << "unexpected exception type: " << e.what();
        return Error(Error::Kind::Internal, "wrong type");
    }
    ADD_FAILURE() << "no exception thrown";
    return Error(Error::Kind::Internal, "none");
}

bool contains(const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; }

} // namespace

TEST(mesh_io, FormatFromExtensionIsCaseInsensitive)
{
    EXPECT_EQ(vpi::meshFormatFromPath("a/b.obj"), vpi::MeshFormat::Obj);
    EXPECT_EQ(vpi::meshFormatFromPath("b.OBJ"), vpi::MeshFormat::Obj);
    EXPECT_EQ(vpi::meshFormatFromPath("x.y/b.Ply"), vpi::MeshFormat::Ply);
    EXPECT_EQ(vpi::meshFormatFromPath("b.sTl"), vpi::MeshFormat::Stl);
}

TEST(mesh_io, UnknownExtensionIsRefusedNamingPathAndKnownExtensions)
{
    TempDir dir;
    const TriangleMesh m = testMesh();
    for (const std::string& path : {dir.file("mesh.xyz"), dir.file("mesh"), dir.file("dot.obj/mesh")}) {
        const Error e = expectError([&] { vpi::writeMesh(path, m); });
        EXPECT_EQ(e.kind(), Error::Kind::InvalidSetting);
        const std::string msg = e.what();
        EXPECT_TRUE(contains(msg, path)) << msg;
        EXPECT_TRUE(contains(msg, ".obj") && contains(msg, ".ply") && contains(msg, ".stl")) << msg;
        EXPECT_FALSE(contains(msg, "\n")) << msg;
    }
    EXPECT_TRUE(dir.files().empty());
}

TEST(mesh_io, ObjRoundTripKeepsNormalsAndNineDigits)
{
    TempDir dir;
    const TriangleMesh m = testMesh();
    const std::string path = dir.file("m.obj");
    vpi::writeMesh(path, m);
    const TriangleMesh r = vpi::readMesh(path);
    ASSERT_EQ(r.vertices.size(), m.vertices.size());
    ASSERT_EQ(r.normals.size(), m.normals.size());
    ASSERT_EQ(r.triangles.size(), m.triangles.size());
    for (std::size_t i = 0; i < m.vertices.size(); ++i) {
        for (int k = 0; k < 3; ++k) {
            // %.9g: relative error at most 5e-9 (half a unit in the 9th significant digit)
            EXPECT_LE(std::abs(r.vertices[i][k] - m.vertices[i][k]), 5e-9 * std::abs(m.vertices[i][k]));
            EXPECT_LE(std::abs(r.normals[i][k] - m.normals[i][k]), 5e-9 * std::abs(m.normals[i][k]) + 1e-300);
            // and float values round-trip exactly
            EXPECT_EQ(float(r.vertices[i][k]), float(m.vertices[i][k]));
        }
    }
    EXPECT_EQ(r.triangles, m.triangles);
    const std::string text = slurp(path);
    EXPECT_TRUE(contains(text, "\nf 1//1 2//2 3//3\n")) << text.substr(0, 200);
}

TEST(mesh_io, ObjWithoutNormalsWritesPlainFaces)
{
    TempDir dir;
    TriangleMesh m = testMesh();
    m.normals.clear();
    const std::string path = dir.file("m.obj");
    vpi::writeMesh(path, m);
    const std::string text = slurp(path);
    EXPECT_FALSE(contains(text, "vn "));
    EXPECT_TRUE(contains(text, "\nf 1 2 3\n"));
    const TriangleMesh r = vpi::readMesh(path);
    EXPECT_TRUE(r.normals.empty());
    EXPECT_EQ(r.triangles, m.triangles);
}

TEST(mesh_io, PlyRoundTripIsExactInFloat)
{
    TempDir dir;
    const TriangleMesh m = testMesh();
    const std::string path = dir.file("m.PLY");
    vpi::writeMesh(path, m);
    const std::string data = slurp(path);
    const std::string expectHeader = "ply\nformat binary_little_endian 1.0\ncomment vdb_particle_iso\n"
        "element vertex " + std::to_string(m.vertices.size()) + "\nproperty float x\nproperty float y\n"
        "property float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face "
        + std::to_string(m.triangles.size()) + "\nproperty list uchar int vertex_indices\nend_header\n";
    ASSERT_EQ(data.substr(0, expectHeader.size()), expectHeader);
    EXPECT_EQ(data.size(), expectHeader.size() + 24 * m.vertices.size() + 13 * m.triangles.size());

    const TriangleMesh r = vpi::readMesh(path);
    ASSERT_EQ(r.vertices.size(), m.vertices.size());
    ASSERT_EQ(r.normals.size(), m.normals.size());
    for (std::size_t i = 0; i < m.vertices.size(); ++i) {
        for (int k = 0; k < 3; ++k) {
            EXPECT_EQ(r.vertices[i][k], asFloat(m.vertices[i][k]));
            EXPECT_EQ(r.normals[i][k], asFloat(m.normals[i][k]));
        }
    }
    EXPECT_EQ(r.triangles, m.triangles);
}

// Attributes follow the normals in each PLY vertex, a vector as NAMEx NAMEy NAMEz; the
// reader, which skips properties it does not know, still reads the mesh.
TEST(mesh_io, PlyCarriesVertexAttributes)
{
    TempDir dir;
    TriangleMesh m = testMesh();
    const std::size_t n = m.vertices.size();
    vpi::VertexAttribute t{"temperature", 1, {}}, v{"v", 3, {}};
    for (std::size_t i = 0; i < n; ++i) {
        t.values.push_back(float(i) * 0.5f);
        for (int c = 0; c < 3; ++c) v.values.push_back(float(i) + 0.25f * float(c));
    }
    m.attributes = {t, v};
    const std::string path = dir.file("a.ply");
    vpi::writeMesh(path, m);
    const std::string data = slurp(path);
    const std::string props = "property float nx\nproperty float ny\nproperty float nz\n"
                              "property float temperature\nproperty float vx\nproperty float vy\n"
                              "property float vz\nelement face";
    ASSERT_TRUE(contains(data, props)) << data.substr(0, 400);
    const std::size_t body = data.find("end_header\n") + 11;
    ASSERT_EQ(data.size(), body + 40 * n + 13 * m.triangles.size());
    for (std::size_t i : {std::size_t(0), n / 2, n - 1}) {
        float rec[10];
        std::memcpy(rec, data.data() + body + 40 * i, sizeof(rec));
        EXPECT_EQ(rec[6], t.values[i]);
        for (int c = 0; c < 3; ++c) EXPECT_EQ(rec[7 + c], v.values[3 * i + std::size_t(c)]);
    }
    const TriangleMesh r = vpi::readMesh(path);
    EXPECT_EQ(r.vertices.size(), n);
    EXPECT_EQ(r.triangles, m.triangles);

    // Dropping unreferenced vertices keeps each attribute with its vertex.
    TriangleMesh d = m;
    d.vertices.insert(d.vertices.begin(), Vec3d(9, 9, 9));
    d.normals.insert(d.normals.begin(), Vec3d(1, 0, 0));
    for (auto& a : d.attributes) a.values.insert(a.values.begin(), std::size_t(a.components), -7.0f);
    for (auto& tri : d.triangles)
        for (auto& i : tri) ++i;
    vpi::dropUnreferencedVertices(d);
    EXPECT_EQ(d.attributes[0].values, t.values);
    EXPECT_EQ(d.attributes[1].values, v.values);
}

// OBJ and STL cannot carry attributes: writing one there is refused, naming them and PLY, and
// so are names PLY cannot hold and attributes of the wrong size.
TEST(mesh_io, AttributesOutsidePlyAreRefused)
{
    TempDir dir;
    TriangleMesh m = testMesh();
    m.attributes = {{"vel", 3, std::vector<float>(3 * m.vertices.size(), 1.0f)}};
    for (const char* name : {"m.obj", "m.stl"}) {
        const Error e = expectError([&] { vpi::writeMesh(dir.file(name), m); });
        EXPECT_EQ(e.kind(), Error::Kind::InvalidSetting);
        EXPECT_TRUE(contains(e.what(), "vel") && contains(e.what(), "PLY")) << e.what();
        EXPECT_FALSE(std::filesystem::exists(dir.file(name)));
    }
    TriangleMesh bad = m;
    bad.attributes[0].name = "n";   // nx ny nz twice
    EXPECT_EQ(expectError([&] { vpi::writeMesh(dir.file("b.ply"), bad); }).kind(), Error::Kind::InvalidSetting);
    bad.attributes[0].name = "my vel";
    EXPECT_EQ(expectError([&] { vpi::writeMesh(dir.file("b.ply"), bad); }).kind(), Error::Kind::InvalidSetting);
    bad.attributes[0].name = "vel";
    bad.attributes[0].values.pop_back();
    EXPECT_EQ(expectError([&] { vpi::writeMesh(dir.file("b.ply"), bad); }).kind(), Error::Kind::Internal);
    EXPECT_FALSE(std::filesystem::exists(dir.file("b.ply")));
}

TEST(mesh_io, StlRoundTripMergesVerticesAndRecoversTopology)
{
    TempDir dir;
    const TriangleMesh m = testMesh();
    const std::string path = dir.file("m.stl");
    vpi::writeMesh(path, m);
    const std::string data = slurp(path);
    ASSERT_EQ(data.size(), 84 + 50 * m.triangles.size());
    EXPECT_EQ(data.substr(0, 16), "vdb_particle_iso");

    // facet normal: the normalized cross product of the triangle (float)
    for (std::size_t f = 0; f < m.triangles.size(); ++f) {
        const auto& t = m.triangles[f];
        const Vec3d n = (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]).unitSafe();
        float stored[3];
        std::memcpy(stored, data.data() + 84 + 50 * f, 12);
        for (int k = 0; k < 3; ++k) EXPECT_EQ(stored[k], float(n[k]));
        // outward: the mesh is wound counter-clockwise from outside
        EXPECT_GT(n.dot(m.normals[t[0]]), 0.0);
    }

    const TriangleMesh r = vpi::readMesh(path);
    EXPECT_EQ(r.vertices.size(), m.vertices.size());   // every position shared -> merged
    ASSERT_EQ(r.triangles.size(), m.triangles.size());
    EXPECT_TRUE(r.normals.empty());
    for (std::size_t f = 0; f < m.triangles.size(); ++f) {
        for (int k = 0; k < 3; ++k) {
            const Vec3d& a = r.vertices[r.triangles[f][k]];
            const Vec3d& b = m.vertices[m.triangles[f][k]];
            for (int c = 0; c < 3; ++c) EXPECT_EQ(a[c], asFloat(b[c]));
        }
    }
    // topology: each undirected edge of the closed mesh is used by exactly two triangles
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
    for (const auto& t : r.triangles) {
        for (int k = 0; k < 3; ++k) {
            const auto a = t[k], b = t[(k + 1) % 3];
            ++edges[{std::min(a, b), std::max(a, b)}];
        }
    }
    for (const auto& e : edges) EXPECT_EQ(e.second, 2);
    EXPECT_EQ(long(r.vertices.size()) - long(edges.size()) + long(r.triangles.size()), 2);   // sphere
}

TEST(mesh_io, OutputIsByteIdenticalWhenWrittenTwice)
{
    TempDir dir;
    const TriangleMesh m = testMesh(13, 17);
    for (const std::string ext : {".obj", ".ply", ".stl"}) {
        vpi::writeMesh(dir.file("a" + ext), m);
        vpi::writeMesh(dir.file("b" + ext), m);
        const std::string a = slurp(dir.file("a" + ext)), b = slurp(dir.file("b" + ext));
        EXPECT_FALSE(a.empty());
        EXPECT_EQ(a, b) << ext;
        std::ostringstream os;
        vpi::writeMesh(os, m, vpi::meshFormatFromPath(ext));
        EXPECT_EQ(os.str(), a) << ext;
    }
}

TEST(mesh_io, EmptyMeshRoundTrips)
{
    TempDir dir;
    const TriangleMesh m;
    for (const std::string ext : {".obj", ".ply", ".stl"}) {
        vpi::writeMesh(dir.file("e" + ext), m);
        const TriangleMesh r = vpi::readMesh(dir.file("e" + ext));
        EXPECT_TRUE(r.vertices.empty()) << ext;
        EXPECT_TRUE(r.triangles.empty()) << ext;
    }
}

TEST(mesh_io, InconsistentMeshIsAnInternalError)
{
    TempDir dir;
    TriangleMesh m = testMesh();
    m.normals.pop_back();
    EXPECT_EQ(expectError([&] { vpi::writeMesh(dir.file("m.obj"), m); }).kind(), Error::Kind::Internal);
    m = testMesh();
    m.triangles.push_back({0, 1, std::uint32_t(m.vertices.size())});
    EXPECT_EQ(expectError([&] { vpi::writeMesh(dir.file("m.ply"), m); }).kind(), Error::Kind::Internal);
    EXPECT_TRUE(dir.files().empty());
}

TEST(atomic_file, UnwritableDirectoryIsReportedBeforeAndDuringWriting)
{
    TempDir dir;
    spit(dir.file("somefile.txt"), "not a directory\n");
    const TriangleMesh m = testMesh();
    for (const std::string& path : {std::string("/nonexistent/dir/x.obj"), dir.file("somefile.txt/x.obj"),
             std::string("/proc/vpi_test_x.obj")}) {
        const Error e1 = expectError([&] { vpi::checkWritable(path); });
        EXPECT_EQ(e1.kind(), Error::Kind::IO) << path;
        EXPECT_TRUE(contains(e1.what(), path)) << e1.what();
        EXPECT_FALSE(contains(e1.what(), "\n"));
        const Error e2 = expectError([&] { vpi::writeMesh(path, m); });
        EXPECT_EQ(e2.kind(), Error::Kind::IO) << path;
        EXPECT_TRUE(contains(e2.what(), path)) << e2.what();
    }
    EXPECT_TRUE(contains(expectError([&] { vpi::checkWritable("/nonexistent/dir/x.obj"); }).what(),
        "does not exist"));
    // a directory is not a file
    EXPECT_EQ(expectError([&] { vpi::checkWritable(dir.path()); }).kind(), Error::Kind::IO);
    EXPECT_EQ(dir.files(), std::vector<std::string>{"somefile.txt"});
}

TEST(atomic_file, CheckWritableLeavesNothingBehind)
{
    TempDir dir;
    EXPECT_NO_THROW(vpi::checkWritable(dir.file("new.obj")));
    EXPECT_TRUE(dir.files().empty());
    spit(dir.file("old.obj"), "good\n");
    EXPECT_NO_THROW(vpi::checkWritable(dir.file("old.obj")));
    EXPECT_EQ(dir.files(), std::vector<std::string>{"old.obj"});
    EXPECT_EQ(slurp(dir.file("old.obj")), "good\n");
    // relative path in the current directory
    char cwd[4096];
    ASSERT_NE(::getcwd(cwd, sizeof(cwd)), nullptr);
    ASSERT_EQ(::chdir(dir.path().c_str()), 0);
    EXPECT_NO_THROW(vpi::checkWritable("rel.ply"));
    EXPECT_NO_THROW(vpi::writeMesh("rel.ply", testMesh()));
    ASSERT_EQ(::chdir(cwd), 0);
    EXPECT_EQ(dir.files(), (std::vector<std::string>{"old.obj", "rel.ply"}));
}

TEST(atomic_file, TemporaryNameIsHiddenInTheSameDirectory)
{
    vpi::AtomicFile a("/some/dir/out.obj"), b("/some/dir/out.obj");
    const std::string prefix = "/some/dir/.vpi-" + std::to_string(::getpid()) + "-";
    EXPECT_EQ(a.tempPath().substr(0, prefix.size()), prefix);
    EXPECT_NE(a.tempPath(), b.tempPath());
    vpi::AtomicFile c("out.obj");
    EXPECT_EQ(c.tempPath().substr(0, 5), ".vpi-");
}

TEST(atomic_file, FailingWriterLeavesNoPartialFileAndKeepsTheOldOne)
{
    TempDir dir;
    const std::string fresh = dir.file("fresh.obj"), good = dir.file("good.obj");
    spit(good, "good content\n");
    for (const std::string& path : {fresh, good}) {
        EXPECT_THROW(vpi::writeFileAtomically(path, [](std::ostream& os) {
            os << std::string(100000, 'x');
            throw std::runtime_error("simulated failure in the middle");
        }), std::runtime_error);
    }
    EXPECT_EQ(dir.files(), std::vector<std::string>{"good.obj"});
    EXPECT_EQ(slurp(good), "good content\n");
    // a successful write replaces it
    vpi::writeFileAtomically(good, [](std::ostream& os) { os << "new\n"; });
    EXPECT_EQ(slurp(good), "new\n");
    EXPECT_EQ(dir.files(), std::vector<std::string>{"good.obj"});
}

TEST(atomic_file, FullDiskIsDetectedFromTheStreamState)
{
    TempDir dir;
    const std::string good = dir.file("good.stl");
    spit(good, "good content\n");
    const TriangleMesh big = testMesh(60, 80);   // ~470 KB as STL

    // Simulate a full disk with the file-size limit: writes past 64 KiB fail with EFBIG.
    struct rlimit old;
    ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
    const auto oldHandler = std::signal(SIGXFSZ, SIG_IGN);
    struct rlimit lim = old;
    lim.rlim_cur = 64 * 1024;
    ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &lim), 0);
    Error e(Error::Kind::Internal, "");
    bool threw = false;
    try {
        vpi::writeMesh(good, big);
    } catch (const Error& err) {
        e = err;
        threw = true;
    }
    ::setrlimit(RLIMIT_FSIZE, &old);
    std::signal(SIGXFSZ, oldHandler);

    ASSERT_TRUE(threw);
    EXPECT_EQ(e.kind(), Error::Kind::IO);
    EXPECT_TRUE(contains(e.what(), good)) << e.what();
    EXPECT_EQ(slurp(good), "good content\n");
    EXPECT_EQ(dir.files(), std::vector<std::string>{"good.stl"});

    // /dev/full: a device is written in place (never renamed over), ENOSPC is reported
    struct stat st;
    if (::stat("/dev/full", &st) == 0 && S_ISCHR(st.st_mode)) {
        const Error f = expectError([&] {
            vpi::writeFileAtomically("/dev/full", [](std::ostream& os) { os << std::string(1 << 16, 'x'); });
        });
        EXPECT_EQ(f.kind(), Error::Kind::IO);
        EXPECT_TRUE(contains(f.what(), "/dev/full")) << f.what();
        ASSERT_EQ(::stat("/dev/full", &st), 0);
        EXPECT_TRUE(S_ISCHR(st.st_mode));
    }
}

TEST(mesh_io, ReadsObjVariants)
{
    TempDir dir;
    const std::string path = dir.file("variants.obj");
    spit(path,
        "# comment\r\n"
        "mtllib x.mtl\r\n"
        "o thing\n"
        "v 0 0 0\n"
        "v 1 0 0 1.0\n"
        "v 1 1 0\n"
        "v 0 1 0\n"
        "v +2 -0.5e0 3.25\n"
        "vt 0 0\nvt 1 0\nvt 1 1\n"
        "vn 0 0 1\n"
        "vn 0 0 -1\n"
        "g group\n"
        "usemtl m\n"
        "s off\n"
        "f 1/1/1 2/2/1 3/3/1 4/1/1\n"      // quad, a/b/c -> fan (0,1,2), (0,2,3)
        "f -5//2 -3//2 -1//2\n"            // negative a//c: vertices 0, 2, 4
        "f 1/1 2/2 5/3\n"                  // a/b
        "f 2 3 5\n"                        // a
        "l 1 2\n");
    const TriangleMesh m = vpi::readMesh(path);
    ASSERT_EQ(m.vertices.size(), 5u);
    EXPECT_EQ(m.vertices[4], Vec3d(2, -0.5, 3.25));
    const std::vector<std::array<std::uint32_t, 3>> expect{{0, 1, 2}, {0, 2, 3}, {0, 2, 4}, {0, 1, 4}, {1, 2, 4}};
    EXPECT_EQ(m.triangles, expect);
    // normals: first corner reference wins; every vertex got one
    ASSERT_EQ(m.normals.size(), 5u);
    EXPECT_EQ(m.normals[0], Vec3d(0, 0, 1));
    EXPECT_EQ(m.normals[3], Vec3d(0, 0, 1));
    EXPECT_EQ(m.normals[4], Vec3d(0, 0, -1));
}

TEST(mesh_io, ReadsPlyVariants)
{
    TempDir dir;
    // ascii, double positions, int list, a quad, an extra property and an extra element
    const std::string ascii = dir.file("a.ply");
    spit(ascii,
        "ply\r\nformat ascii 1.0\ncomment made by hand\n"
        "element vertex 4\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\n"
        "element face 1\nproperty list int int vertex_indices\nproperty float quality\n"
        "element edge 1\nproperty int vertex1\nproperty int vertex2\n"
        "end_header\n"
        "0 0 0 255\n1 0 0 0\n1 1 0.123456789012345 7\n0 1 0 1\n"
        "4 0 1 2 3 0.5\n"
        "0 1\n");
    TriangleMesh m = vpi::readMesh(ascii);
    ASSERT_EQ(m.vertices.size(), 4u);
    EXPECT_EQ(m.vertices[2][2], 0.123456789012345);   // doubles kept
    EXPECT_TRUE(m.normals.empty());
    EXPECT_EQ(m.triangles, (std::vector<std::array<std::uint32_t, 3>>{{0, 1, 2}, {0, 2, 3}}));

    // binary big endian, uint8 count + uint32 index, double vertices with normals
    std::string be = "ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty double x\n"
        "property double y\nproperty double z\nproperty float nx\nproperty float ny\nproperty float nz\n"
        "element face 1\nproperty list uchar uint vertex_index\nend_header\n";
    auto putBE = [&](const void* p, std::size_t n) {
        const unsigned char* b = static_cast<const unsigned char*>(p);
        for (std::size_t i = n; i-- > 0;) be.push_back(char(b[i]));
    };
    const double pos[3][3] = {{0.1, 0.2, 0.3}, {1, 0, 0}, {0, 1, 0}};
    for (const auto& v : pos) {
        for (double d : v) putBE(&d, 8);
        for (float f : {0.f, 0.f, 1.f}) putBE(&f, 4);
    }
    be.push_back(3);
    for (std::uint32_t i : {2u, 1u, 0u}) putBE(&i, 4);
    spit(dir.file("be.ply"), be);
    m = vpi::readMesh(dir.file("be.ply"));
    ASSERT_EQ(m.vertices.size(), 3u);
    EXPECT_EQ(m.vertices[0], Vec3d(0.1, 0.2, 0.3));
    ASSERT_EQ(m.normals.size(), 3u);
    EXPECT_EQ(m.normals[1], Vec3d(0, 0, 1));
    EXPECT_EQ(m.triangles, (std::vector<std::array<std::uint32_t, 3>>{{2, 1, 0}}));
}

TEST(mesh_io, ReadsAsciiStlAndMergesVertices)
{
    TempDir dir;
    const std::string path = dir.file("a.stl");
    spit(path,
        "solid tetra\n"
        " facet normal 0 0 -1\n  outer loop\n   vertex 0 0 0\n   vertex 0 1 0\n   vertex 1 0 0\n  endloop\n endfacet\n"
        " facet normal 0 -1 0\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 0 1\n  endloop\n endfacet\n"
        " facet normal -1 0 0\n  outer loop\n   vertex -0 0 0\n   vertex 0 0 1\n   vertex 0 1 0\n  endloop\n endfacet\n"
        " facet normal 1 1 1\n  outer loop\n   vertex 1 0 0\n   vertex 0 1 0\n   vertex 0 0 1e0\n  endloop\n endfacet\n"
        "endsolid tetra\n");
    const TriangleMesh m = vpi::readMesh(path);
    EXPECT_EQ(m.vertices.size(), 4u);   // -0 == 0 and 1e0 == 1 merge
    EXPECT_EQ(m.triangles, (std::vector<std::array<std::uint32_t, 3>>{{0, 1, 2}, {0, 2, 3}, {0, 3, 1}, {2, 1, 3}}));
}

TEST(mesh_io, BadFilesNameThePathAndWhere)
{
    TempDir dir;
    struct Case { std::string name, content, where; };
    std::string shortBinaryPly = "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\n"
        "property float y\nproperty float z\nend_header\n";
    const std::size_t bodyStart = shortBinaryPly.size();
    shortBinaryPly += std::string(13, '\0');   // 2 vertices need 24 bytes
    std::string badStl(80, ' ');
    badStl += std::string("\x02\0\0\0", 4) + std::string(60, '\0');   // 2 facets need 184 bytes
    const std::vector<Case> cases{
        {"range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 9\n", "line 5"},
        {"zero.obj", "v 0 0 0\nf 0 1 2\n", "line 2"},
        {"neg.obj", "v 0 0 0\nf -1 -2 -3\n", "line 2"},
        {"num.obj", "v 0 0 0\nv 1 x 0\n", "line 2"},
        {"notply.ply", "hello\n", "line 1"},
        {"asc.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                    "property float z\nend_header\n0 0\n", "line 8"},
        {"idx.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                    "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                    "0 0 0\n3 0 0 5\n", "face"},
        {"short.ply", shortBinaryPly, "byte offset " + std::to_string(bodyStart + 12)},
        {"bad.stl", badStl, "byte offset 80"},
        {"asc.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0\nendloop\n", "line 6"},
        // moved from test_mesh_to_volume.cpp (the reader it had is gone); messages in mesh_io's form
        {"bad.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "(line 6): face index 7 out of range"},
        {"short.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n", "2 of 3 vertices"},
        {"bad3.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3\n", "(line 3): vertex index 3 out of range"},
        {"x.ply", "ply\n", "PLY header without end_header"},
        {"junk.stl", "hello", "not an ASCII STL"},
        // OFF refusals
        {"fewidx.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n", "line 6"},
        {"twocorner.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", "line 6"},
        {"coord.off", "# c\nOFF\n3 1 0\n0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n", "line 5"},
        {"faces.off", "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "1 of 2 faces"},
        {"variant.off", "4OFF\n1 0 0\n0 0 0 1\n", "unsupported OFF variant '4OFF'"},
        {"binary.off", "OFF BINARY\n", "binary OFF"},
        {"counts.off", "OFF\n3\n", "bad vertex/face counts"},
        {"notoff.off", "hello 3 1\n", "not an OFF file"},
        {"empty.off", "# nothing\n\n", "empty OFF file"},
    };
    for (const Case& c : cases) {
        const std::string path = dir.file(c.name);
        spit(path, c.content);
        const Error e = expectError([&] { vpi::readMesh(path); });
        EXPECT_EQ(e.kind(), Error::Kind::InvalidInput) << c.name;
        const std::string msg = e.what();
        EXPECT_TRUE(contains(msg, path)) << msg;
        EXPECT_TRUE(contains(msg, c.where)) << c.name << ": " << msg;
        EXPECT_FALSE(contains(msg, "\n")) << msg;
    }
    const Error missing = expectError([&] { vpi::readMesh(dir.file("missing.obj")); });
    EXPECT_EQ(missing.kind(), Error::Kind::InvalidInput);
    EXPECT_TRUE(contains(missing.what(), dir.file("missing.obj")));
    const Error ext = expectError([&] { vpi::readMesh(dir.file("x.off")); });   // .off is read: missing file
    EXPECT_EQ(ext.kind(), Error::Kind::InvalidInput);
    EXPECT_TRUE(contains(ext.what(), "x.off"));
    const Error unknown = expectError([&] { vpi::readMesh(dir.file("x.xyz")); });
    EXPECT_EQ(unknown.kind(), Error::Kind::InvalidInput);
    EXPECT_TRUE(contains(unknown.what(), "x.xyz") && contains(unknown.what(), ".off")) << unknown.what();
}

TEST(mesh_io, TruncatedFilesFailCleanly)
{
    TempDir dir;
    const TriangleMesh m = testMesh(3, 5);
    for (const std::string ext : {".obj", ".ply", ".stl"}) {
        vpi::writeMesh(dir.file("full" + ext), m);
        const std::string full = slurp(dir.file("full" + ext));
        int errors = 0;
        for (std::size_t cut = 0; cut < full.size(); cut += 11) {
            const std::string path = dir.file("cut" + ext);
            spit(path, full.substr(0, cut));
            try {
                const TriangleMesh r = vpi::readMesh(path);
                // a cut OBJ may still be a valid (smaller) file; its indices must be in range
                EXPECT_EQ(ext, ".obj") << "cut at " << cut;
                for (const auto& t : r.triangles) {
                    for (auto v : t) EXPECT_LT(v, r.vertices.size());
                }
            } catch (const Error& e) {
                ++errors;
                EXPECT_EQ(e.kind(), Error::Kind::InvalidInput);
                EXPECT_TRUE(contains(e.what(), path)) << e.what();
            }
        }
        EXPECT_GT(errors, 0) << ext;
    }
}

TEST(mesh_io, ReadsOffVariants)
{
    TempDir dir;
    // the cube [-1,1]^3 as 6 quads, with comments, blank lines and CRLF; counts on their own line
    const std::string cube = "# a cube\r\nOFF\r\n\r\n# counts next\n8 6 12\n"
        "-1 -1 -1\n1 -1 -1\n1 1 -1\n-1 1 -1  # corner 3\n-1 -1 1\n1 -1 1\n1 1 1\n-1 1 1\n"
        "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 2 3 7 6\n4 1 2 6 5\n4 0 4 7 3\n";
    spit(dir.file("cube.off"), cube);
    const TriangleMesh m = vpi::readMesh(dir.file("cube.off"));
    ASSERT_EQ(m.vertices.size(), 8u);
    EXPECT_EQ(m.vertices[0], Vec3d(-1, -1, -1));
    EXPECT_EQ(m.vertices[6], Vec3d(1, 1, 1));
    ASSERT_EQ(m.triangles.size(), 12u);
    EXPECT_EQ(m.triangles[0], (std::array<std::uint32_t, 3>{0, 3, 2}));
    EXPECT_EQ(m.triangles[1], (std::array<std::uint32_t, 3>{0, 2, 1}));
    EXPECT_TRUE(m.normals.empty());
    Vec3d lo(1e9), hi(-1e9);
    for (const auto& v : m.vertices) { lo = minComponent(lo, v); hi = maxComponent(hi, v); }
    EXPECT_EQ(lo, Vec3d(-1));
    EXPECT_EQ(hi, Vec3d(1));

    // moved from test_mesh_to_volume.cpp: a pentagon is fanned into 3 triangles; the counts may
    // follow the header on the same line
    spit(dir.file("p.off"), "OFF 5 1 0\n0 0 0\n1 0 0\n1 1 0\n0.5 2 0\n0 1 0\n5 0 1 2 3 4\n");
    const TriangleMesh p = vpi::readMesh(dir.file("p.off"));
    ASSERT_EQ(p.triangles.size(), 3u);
    EXPECT_EQ(p.triangles[2], (std::array<std::uint32_t, 3>{0, 3, 4}));

    // COFF (vertex and face colours), NOFF (normals after the position), no header, .OFF case:
    // all give the same triangle
    const std::vector<std::array<std::uint32_t, 3>> tri{{2, 1, 0}};
    for (const auto& [name, text] : std::vector<std::pair<std::string, std::string>>{
             {"c.off", "COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0.5 0 0 255 255\n3 2 1 0 0.5 0.5 0.5\n"},
             {"n.off", "NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0.5 0 0 1\n3 2 1 0\n"},
             {"cn.off", "CNOFF 3 1 0\n0 0 0 0 0 1 1 1 1\n1 0 0 0 0 1 1 1 1\n0 1 0.5 0 0 1 1 1 1\n3 2 1 0\n"},
             {"bare.OFF", "3 1 0\n0 0 0\n1 0 0\n0 1 0.5\n3 2 1 0\n"}}) {
        spit(dir.file(name), text);
        const TriangleMesh c = vpi::readMesh(dir.file(name));
        ASSERT_EQ(c.vertices.size(), 3u) << name;
        EXPECT_EQ(c.vertices[2], Vec3d(0, 1, 0.5)) << name;
        EXPECT_EQ(c.triangles, tri) << name;
        EXPECT_TRUE(c.normals.empty()) << name;
    }

    // no faces: an empty mesh, not an error (as for the other formats)
    spit(dir.file("nofaces.off"), "OFF\n1 0 0\n0 0 0\n");
    EXPECT_TRUE(vpi::readMesh(dir.file("nofaces.off")).triangles.empty());
}

TEST(mesh_io, ReadsFromAStreamNamingTheSourceInErrors)
{
    TempDir dir;
    const TriangleMesh m = testMesh(3, 5);
    for (const std::string ext : {".obj", ".ply", ".stl"}) {
        vpi::writeMesh(dir.file("m" + ext), m);
        std::istringstream in(slurp(dir.file("m" + ext)), std::ios::in | std::ios::binary);
        const TriangleMesh fromStream = vpi::readMesh(in, vpi::meshFormatFromPath(dir.file("m" + ext)), "buffer");
        const TriangleMesh fromFile = vpi::readMesh(dir.file("m" + ext));
        EXPECT_EQ(fromStream.vertices, fromFile.vertices) << ext;
        EXPECT_EQ(fromStream.triangles, fromFile.triangles) << ext;
        EXPECT_EQ(fromStream.normals, fromFile.normals) << ext;
    }
    std::istringstream off("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    EXPECT_EQ(vpi::readMesh(off, vpi::MeshFormat::Off, "archive.tar.gz:m.off").triangles.size(), 1u);
    std::istringstream bad("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
    const Error e = expectError([&] { vpi::readMesh(bad, vpi::MeshFormat::Off, "archive.tar.gz:m.off"); });
    EXPECT_EQ(e.kind(), Error::Kind::InvalidInput);
    EXPECT_TRUE(contains(e.what(), "archive.tar.gz:m.off") && contains(e.what(), "line 6")) << e.what();
}

TEST(mesh_io, OffIsReadOnly)
{
    TempDir dir;
    const TriangleMesh m = testMesh(3, 5);
    const Error e = expectError([&] { vpi::writeMesh(dir.file("m.off"), m); });
    EXPECT_EQ(e.kind(), Error::Kind::InvalidSetting);
    EXPECT_TRUE(contains(e.what(), "m.off")) << e.what();
    std::ostringstream os;
    EXPECT_EQ(expectError([&] { vpi::writeMesh(os, m, vpi::MeshFormat::Off); }).kind(), Error::Kind::InvalidSetting);
    EXPECT_TRUE(dir.files().empty());
}
