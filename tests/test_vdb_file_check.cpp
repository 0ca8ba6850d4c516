// The structure check of .vdb files: valid files pass, a corrupt length, count, offset or type
// anywhere in the headers is refused in one short line before OpenVDB allocates for it.
#include "field/vdb_file_check.h"
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/volume.h"

#include <openvdb/tools/LevelSetSphere.h>

#include "scratch_dir.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include <fcntl.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace {

class VdbFileCheckTest : public ::testing::Test
{
protected:
    void SetUp() override { vpi::initialize(); }

    std::string path(const std::string& name) const { return scratch.path(name); }

    /// A level set sphere with a string in the grid's and in the file's metadata.
    std::string writeSphere(const std::string& name)
    {
        auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(6.f, openvdb::Vec3f(0.f),
                                                                         1.f);
        g->setName("ball");
        g->insertMeta("vpi_label", openvdb::StringMetadata("XYZW"));
        openvdb::MetaMap fileMeta;
        fileMeta.insertMeta("vpi_note", openvdb::StringMetadata("note"));
        const std::string file = path(name);
        openvdb::io::File f(file);
        f.write({g}, fileMeta);
        f.close();
        return file;
    }

    static std::string bytes(const std::string& file)
    {
        std::ifstream in(file, std::ios::binary);
        return std::string(std::istreambuf_iterator<char>(in), {});
    }

    /// Offset of the first @a what in @a data (fails the test when absent).
    static std::size_t find(const std::string& data, const std::string& what)
    {
        const std::size_t at = data.find(what);
        EXPECT_NE(at, std::string::npos) << "no " << what << " in the file";
        return at;
    }

    /// A copy of @a file with @a value (its bytes) at offset @a at.
    template<typename T>
    std::string patched(const std::string& file, std::size_t at, T value)
    {
        std::string data = bytes(file);
        std::memcpy(&data[at], &value, sizeof(T));
        const std::string out = path("patched.vdb");
        std::ofstream(out, std::ios::binary).write(data.data(), std::streamsize(data.size()));
        return out;
    }

    /// Expect checkVdbFile and loadVolume to refuse @a file: an Input error of one line, under
    /// 300 characters, naming the file and containing @a part.
    static void expectRefused(const std::string& file, const std::string& part)
    {
        for (int viaLoad = 0; viaLoad < 2; ++viaLoad) {
            try {
                if (viaLoad) vpi::loadVolume(file);
                else vpi::detail::checkVdbFile(file);
                ADD_FAILURE() << "no error for " << file << (viaLoad ? " (loadVolume)" : "");
            } catch (const vpi::Error& e) {
                const std::string msg = e.what();
                EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidInput) << msg;
                EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
                EXPECT_LT(msg.size(), 300u) << msg;
                EXPECT_NE(msg.find(file), std::string::npos) << msg;
                EXPECT_NE(msg.find(part), std::string::npos) << msg << " lacks " << part;
            }
        }
    }

    vpi_test::ScratchDir scratch{"vdb_file_check"};
};

TEST_F(VdbFileCheckTest, ValidFilesPass)
{
    EXPECT_NO_THROW(vpi::detail::checkVdbFile(writeSphere("a.vdb")));
    // Several grids of several types, a half-float grid, an instance, an affine transform.
    auto f = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(4.f, openvdb::Vec3f(0.f),
                                                                     0.5f);
    f->setName("half");
    f->setSaveFloatAsHalf(true);
    auto d = openvdb::DoubleGrid::create(0.0);
    d->setName("density");
    d->tree().setValue(openvdb::Coord(1, 2, 3), 0.5);
    openvdb::Mat4d m = openvdb::Mat4d::identity();
    m.setToRotation(openvdb::Vec3d(1, 1, 0).unit(), 0.3);
    d->setTransform(openvdb::math::Transform::createLinearTransform(m));
    auto v = openvdb::Vec3SGrid::create();
    v->setName("velocity");
    v->tree().setValue(openvdb::Coord(0), openvdb::Vec3s(1.f));
    auto instance = f->copyGrid();
    instance->setName("copy");
    const std::string file = path("many.vdb");
    openvdb::io::File out(file);
    out.write({f, d, v, instance});
    out.close();
    EXPECT_NO_THROW(vpi::detail::checkVdbFile(file));
    for (const char* sample : {"torus.vdb", "hydrogen.vdb", "sphere.vdb", "hyperboloid.vdb"})
        EXPECT_NO_THROW(vpi::detail::checkVdbFile(std::string(VPI_SOURCE_DIR) + "/samples/" + sample))
            << sample;
}

TEST_F(VdbFileCheckTest, FileMetadataStringLength)
{
    const std::string file = writeSphere("a.vdb");
    const std::string data = bytes(file);
    // The item's name length, then its value's length.
    expectRefused(patched(file, find(data, "vpi_note") - 4, std::uint32_t(0x7fffffff)),
                  "file metadata name");
    const std::size_t size =
        data.find(std::string("\x04\x00\x00\x00note", 8), find(data, "vpi_note") + 8);
    ASSERT_NE(size, std::string::npos);
    expectRefused(patched(file, size, std::uint32_t(0xfffffff0)), "'vpi_note'");
}

TEST_F(VdbFileCheckTest, LengthsBeyondTheFile)
{
    // The 32-bit length before the grid's type name, the grid metadata string's value size, the
    // length before the transform's type name.
    const std::string file = writeSphere("a.vdb");
    const std::string data = bytes(file);
    const struct { std::size_t at; std::uint32_t value; const char* part; } cases[] = {
        {find(data, "Tree_float_5_4_3") - 4, 0x40000000u, "type name"},
        {find(data, std::string("\x04\x00\x00\x00XYZW", 8)), 0x50000000u, "'vpi_label'"},
        {find(data, "UniformScaleMap") - 4, 0x20000000u, "transform type"},
    };
    for (const auto& c : cases) expectRefused(patched(file, c.at, c.value), c.part);
}

TEST_F(VdbFileCheckTest, UnknownGridTypeIsQuotedShortAndEscaped)
{
    const std::string file = writeSphere("a.vdb");
    expectRefused(patched(file, find(bytes(file), "Tree_float_5_4_3") + 5, '\x01'),
                  "unknown type 'Tree_\\x01loat_5_4_3'");
}

TEST_F(VdbFileCheckTest, TransformWhoseInverseDisagrees)
{
    const std::string file = writeSphere("a.vdb");
    // UniformScaleMap: scale, voxel size, inverse scale, ... (three doubles each).
    expectRefused(patched(file, find(bytes(file), "UniformScaleMap") + 15 + 6 * 8, 1e30),
                  "scale, voxel size and inverse disagree");
}

TEST_F(VdbFileCheckTest, RootCounts)
{
    const std::string file = writeSphere("a.vdb");
    // After the map: the buffer count, the background, the tile count, the child count.
    const std::size_t tree = find(bytes(file), "UniformScaleMap") + 15 + 5 * 3 * 8;
    expectRefused(patched(file, tree, std::int32_t(7)), "7 buffers");
    expectRefused(patched(file, tree + 8, std::uint32_t(0xffffff00)), "root of 4294967040 tiles");
    expectRefused(patched(file, tree + 12, std::uint32_t(100000)), "100000 children");
}

TEST_F(VdbFileCheckTest, CountsAndOffsets)
{
    const std::string file = writeSphere("a.vdb");
    const std::string data = bytes(file);
    // The grid count precedes the first descriptor's name ("ball").
    const std::size_t name = find(data, std::string("\x04\x00\x00\x00" "ball", 8));
    expectRefused(patched(file, name - 4, std::uint32_t(0x7fffffff)), "grid count");
    // The descriptor's three offsets follow its empty instance parent name.
    const std::size_t offsets = find(data, "Tree_float_5_4_3") + 16 + 4;
    expectRefused(patched(file, offsets + 16, std::uint32_t(0x7fffffff)), "has offsets");
}

TEST_F(VdbFileCheckTest, LeafValueChunkSizes)
{
    // OpenVDB reads an uncompressed chunk of the size the file states into the leaf's buffer
    // before comparing it with the buffer's size (a heap overflow), and trusts Blosc's header.
    const std::string file = writeSphere("a.vdb");
    const std::string data = bytes(file);
    // The descriptor's offsets follow its empty instance parent name; the first leaf's buffer
    // starts at the block offset: its value mask, its flags, then what they announce.
    std::int64_t blockPos = 0;
    std::memcpy(&blockPos, &data[find(data, "Tree_float_5_4_3") + 16 + 4 + 8], 8);
    std::size_t at = std::size_t(blockPos) + 64;
    const int flags = data[at++];
    if (flags == 2 || flags == 4 || flags == 5) at += 4;
    if (flags == 5) at += 4;
    if (flags == 3 || flags == 4 || flags == 5) at += 64;
    std::int64_t size = 0;
    std::memcpy(&size, &data[at], 8);
    ASSERT_GT(size, 16) << "the sphere's first leaf is not Blosc-compressed";
    expectRefused(patched(file, at, std::int64_t(-4096)), "a chunk of 4096 bytes of values where");
    std::ostringstream claim;
    claim << "a compressed chunk of " << size << " bytes whose header claims 1073741824";
    expectRefused(patched(file, at + 8 + 12, std::uint32_t(1u << 30)), claim.str());
}

TEST_F(VdbFileCheckTest, TruncatedAnywhere)
{
    const std::string file = writeSphere("a.vdb");
    const auto size = fs::file_size(file);
    for (int k = 0; k < 16; ++k) {
        const std::string cut = path("cut.vdb");
        fs::copy_file(file, cut, fs::copy_options::overwrite_existing);
        fs::resize_file(cut, size * k / 16);
        expectRefused(cut, "not a readable VDB file");
    }
}

TEST_F(VdbFileCheckTest, NewerFormatIsRefusedAndOpenVdbLogsNothingOnStdout)
{
    const std::string file = writeSphere("a.vdb");
    const std::string newer = patched(file, 8, std::uint32_t(openvdb::OPENVDB_FILE_VERSION + 1));
    expectRefused(newer, "file format version 225");
    // OpenVDB itself warns about such a file; the check has sent its log to stderr.
    std::fflush(stdout);
    const std::string captured = path("stdout.txt");
    const int saved = dup(1);
    const int fd = open(captured.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ASSERT_GE(fd, 0);
    dup2(fd, 1);
    close(fd);
    try {
        openvdb::io::File f(newer);
        f.open(false);
        f.close();
    } catch (const std::exception&) {
    }
    std::cout.flush();
    std::fflush(stdout);
    dup2(saved, 1);
    close(saved);
    EXPECT_EQ(bytes(captured), "");
}

} // namespace
