// Reading volumes: grid choice, conversions, and every refusal names the file or grid.
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/volume.h"

#include <openvdb/tools/LevelSetSphere.h>

#include "mask_fixtures.h"
#include "scratch_dir.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <cstring>
#include <fstream>
#include <iterator>


namespace fs = std::filesystem;

namespace {

class VolumeTest : public ::testing::Test
{
protected:
    void SetUp() override { vpi::initialize(); }

    std::string path(const std::string& name) const { return scratch.path(name); }

    static void write(const std::string& file, openvdb::GridPtrVec grids)
    {
        openvdb::io::File f(file);
        f.write(grids);
        f.close();
    }

    static openvdb::FloatGrid::Ptr sphere()
    {
        auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(10.f, openvdb::Vec3f(0.f), 1.f);
        g->setName("surface");
        return g;
    }

    /// Expect loadVolume to throw vpi::Error whose message contains every one of @a parts.
    static void expectError(const std::string& file, const std::string& grid,
                            std::initializer_list<std::string> parts)
    {
        try {
            vpi::loadVolume(file, grid);
            FAIL() << "no error for " << file;
        } catch (const vpi::Error& e) {
            const std::string msg = e.what();
            EXPECT_EQ(msg.find('\n'), std::string::npos) << "not one line: " << msg;
            for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << msg << " lacks " << p;
            EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidInput);
        }
    }

    vpi_test::ScratchDir scratch{"volume"};
};

TEST_F(VolumeTest, ReadsFirstScalarGridAndItsClass)
{
    auto vec = openvdb::Vec3SGrid::create();
    vec->setName("velocity");
    vec->tree().setValue(openvdb::Coord(0), openvdb::Vec3s(1.f));
    const std::string file = path("a.vdb");
    write(file, {vec, sphere()});
    const vpi::Volume v = vpi::loadVolume(file);
    EXPECT_EQ(v.gridName, "surface");
    EXPECT_TRUE(v.levelSet);
    EXPECT_DOUBLE_EQ(v.defaultIsovalue(), 0.0);
    EXPECT_EQ(v.file, file);
    EXPECT_LT(v.minValue, 0.f);
    EXPECT_GT(v.maxValue, 0.f);
}

TEST_F(VolumeTest, DoubleGridIsReadAsFloatWithTransformAndClass)
{
    auto d = openvdb::DoubleGrid::create(0.0);
    d->setName("density");
    d->setGridClass(openvdb::GRID_FOG_VOLUME);
    d->setTransform(openvdb::math::Transform::createLinearTransform(0.25));
    d->tree().setValue(openvdb::Coord(1, 2, 3), 0.75);
    d->tree().setValue(openvdb::Coord(1, 2, 4), 0.125);
    const std::string file = path("d.vdb");
    write(file, {d});
    const vpi::Volume v = vpi::loadVolume(file, "density");
    EXPECT_FALSE(v.levelSet);
    EXPECT_DOUBLE_EQ(v.defaultIsovalue(), 0.5);
    EXPECT_EQ(v.grid->tree().activeVoxelCount(), 2u);
    EXPECT_FLOAT_EQ(v.grid->tree().getValue(openvdb::Coord(1, 2, 3)), 0.75f);
    EXPECT_DOUBLE_EQ(v.grid->voxelSize()[0], 0.25);
    EXPECT_FLOAT_EQ(v.minValue, 0.125f);
    EXPECT_FLOAT_EQ(v.maxValue, 0.75f);
}

TEST_F(VolumeTest, MissingFile)
{
    expectError(path("nope.vdb"), "", {"nope.vdb", "cannot open"});
}

TEST_F(VolumeTest, NotAVdb)
{
    const std::string file = path("text.vdb");
    std::ofstream(file) << "this is not a volume\n";
    expectError(file, "", {"text.vdb", "not a readable VDB"});
}

TEST_F(VolumeTest, TruncatedVdb)
{
    const std::string file = path("trunc.vdb");
    write(file, {sphere()});
    const auto size = fs::file_size(file);
    for (double keep : {0.1, 0.5, 0.9}) {
        const std::string cut = path("cut.vdb");
        fs::copy_file(file, cut, fs::copy_options::overwrite_existing);
        fs::resize_file(cut, static_cast<std::uintmax_t>(size * keep));
        expectError(cut, "", {"cut.vdb"});
    }
}

TEST_F(VolumeTest, NoScalarGrid)
{
    auto vec = openvdb::Vec3SGrid::create();
    vec->setName("velocity");
    vec->tree().setValue(openvdb::Coord(0), openvdb::Vec3s(1.f));
    const std::string file = path("vec.vdb");
    write(file, {vec});
    expectError(file, "", {"vec.vdb", "no scalar", "velocity"});
}

TEST_F(VolumeTest, UnknownGridNameListsTheGrids)
{
    const std::string file = path("s.vdb");
    write(file, {sphere()});
    expectError(file, "density", {"s.vdb", "'density'", "'surface'"});
}

TEST_F(VolumeTest, NonScalarGridByName)
{
    auto vec = openvdb::Vec3SGrid::create();
    vec->setName("velocity");
    vec->tree().setValue(openvdb::Coord(0), openvdb::Vec3s(1.f));
    const std::string file = path("v.vdb");
    write(file, {vec, sphere()});
    expectError(file, "velocity", {"v.vdb", "velocity", "not a scalar", "scalar grids: 'surface' (float)"});
}

TEST_F(VolumeTest, NonFiniteVoxelIsNamed)
{
    for (float bad : {std::nanf(""), INFINITY}) {
        auto g = sphere();
        g->tree().setValue(openvdb::Coord(3, -2, 10), bad);
        const std::string file = path("nan.vdb");
        write(file, {g});
        expectError(file, "", {"nan.vdb", "surface", "non-finite", "[3, -2, 10]"});
    }
}

TEST_F(VolumeTest, EmptyGrid)
{
    auto g = openvdb::FloatGrid::create(0.f);
    g->setName("empty");
    const std::string file = path("e.vdb");
    write(file, {g});
    expectError(file, "", {"e.vdb", "empty", "no active voxels"});
    // Read when asked to (a frame of a sequence without a surface): its values the background.
    vpi::GridInterpretation how;
    how.allowEmpty = true;
    auto ls = openvdb::FloatGrid::create(2.f);
    ls->setName("empty");
    ls->setGridClass(openvdb::GRID_LEVEL_SET);
    write(file, {ls});
    const vpi::Volume vol = vpi::loadVolume(file, "", how);
    EXPECT_EQ(vol.grid->activeVoxelCount(), 0u);
    EXPECT_TRUE(vol.levelSet);
    EXPECT_EQ(vol.minValue, 2.f);
    EXPECT_EQ(vol.maxValue, 2.f);
}

/// A ball of radius @a r voxels, @a inside on and active, the outside inactive.
template<typename GridT>
typename GridT::Ptr ballMask(int r, typename GridT::ValueType inside, const std::string& name)
{
    return vpi_test::ballMask<GridT>(r, [inside](int, int, int) { return inside; }, name);
}

TEST_F(VolumeTest, IntegerBoolAndMaskGridsAreMasksWithIsovalueHalf)
{
    const std::string file = path("masks.vdb");
    write(file, {ballMask<openvdb::Int32Grid>(3, 7, "labels32"),
                 ballMask<openvdb::Int64Grid>(3, 1, "labels64"),
                 ballMask<openvdb::BoolGrid>(3, true, "occupancy"),
                 ballMask<openvdb::MaskGrid>(3, true, "mask")});
    for (const char* name : {"labels32", "labels64", "occupancy", "mask"}) {
        const vpi::Volume v = vpi::loadVolume(file, name);
        EXPECT_TRUE(v.mask) << name;
        EXPECT_FALSE(v.levelSet) << name;
        EXPECT_EQ(v.classSource, vpi::Volume::ClassSource::Inferred) << name;
        EXPECT_DOUBLE_EQ(v.defaultIsovalue(), 0.5) << name;
        EXPECT_FALSE(v.dense) << name;
        EXPECT_EQ(v.grid->activeVoxelCount(), ballMask<openvdb::MaskGrid>(3, true, "")->activeVoxelCount());
        const float inside = std::string(name) == "labels32" ? 7.f : 1.f;
        EXPECT_EQ(v.grid->tree().getValue(openvdb::Coord(0)), inside) << name;
        EXPECT_EQ(v.grid->tree().getValue(openvdb::Coord(5, 0, 0)), 0.f) << name;
        EXPECT_FALSE(v.grid->tree().isValueOn(openvdb::Coord(5, 0, 0))) << name;
    }
    // The first scalar grid, when none is named, may be an integer one.
    EXPECT_EQ(vpi::loadVolume(file).gridName, "labels32");
    EXPECT_EQ(vpi::loadVolume(file).valueType, "int32");
}

TEST_F(VolumeTest, BoolGridFalseVoxelsAreOutside)
{
    auto b = ballMask<openvdb::BoolGrid>(2, true, "occupancy");
    b->tree().setValueOn(openvdb::Coord(0), false);
    const std::string file = path("bool.vdb");
    write(file, {b});
    const vpi::Volume v = vpi::loadVolume(file);
    EXPECT_EQ(v.grid->tree().getValue(openvdb::Coord(0)), 0.f);
    EXPECT_EQ(v.grid->tree().getValue(openvdb::Coord(1, 0, 0)), 1.f);
}

TEST_F(VolumeTest, IsovalueFromTheGridsMetadata)
{
    auto g = ballMask<openvdb::FloatGrid>(3, 2.f, "density");
    g->insertMeta("vpi_isovalue", openvdb::DoubleMetadata(0.25));
    const std::string file = path("iso.vdb");
    write(file, {g});
    const vpi::Volume v = vpi::loadVolume(file);
    ASSERT_TRUE(v.metadataIsovalue);
    EXPECT_DOUBLE_EQ(*v.metadataIsovalue, 0.25);
    EXPECT_EQ(v.metadataIsovalueKey, "vpi_isovalue");
    EXPECT_DOUBLE_EQ(v.defaultIsovalue(), 0.25);
    // Kept through the conversion of a double grid; "isovalue" (float) is read too.
    auto d = openvdb::DoubleGrid::create(0.0);
    d->setName("d");
    d->tree().setValue(openvdb::Coord(0), 1.0);
    d->insertMeta("isovalue", openvdb::FloatMetadata(0.75f));
    write(file, {d});
    EXPECT_DOUBLE_EQ(vpi::loadVolume(file).defaultIsovalue(), 0.75);
}

TEST_F(VolumeTest, ClasslessNarrowBandIsALevelSet)
{
    auto g = sphere();   // background 3 (voxels), values in [-3, 3]
    g->setGridClass(openvdb::GRID_UNKNOWN);
    const std::string file = path("classless.vdb");
    write(file, {g});
    const vpi::Volume v = vpi::loadVolume(file);
    EXPECT_TRUE(v.levelSet);
    EXPECT_EQ(v.classSource, vpi::Volume::ClassSource::Inferred);
    EXPECT_DOUBLE_EQ(v.defaultIsovalue(), 0.0);
    // The user's class wins over the rule and over metadata.
    vpi::GridInterpretation fog;
    fog.gridClass = vpi::GridClass::Fog;
    const vpi::Volume f = vpi::loadVolume(file, "", fog);
    EXPECT_FALSE(f.levelSet);
    EXPECT_EQ(f.classSource, vpi::Volume::ClassSource::Given);
    EXPECT_FALSE(vpi::loadVolume(path("classless.vdb"), "", {vpi::GridClass::Fog, false}).levelSet);
}

TEST_F(VolumeTest, ClasslessGridWithNegativeValuesButNoBandIsRefusedNamingClass)
{
    // Values straddle 0 but not within the background's band: neither class can be told.
    auto g = openvdb::FloatGrid::create(0.f);
    g->setName("mystery");
    g->tree().setValue(openvdb::Coord(0), -5.f);
    g->tree().setValue(openvdb::Coord(1, 0, 0), 2.f);
    const std::string file = path("mystery.vdb");
    write(file, {g});
    expectError(file, "", {"mystery.vdb", "'mystery'", "no class metadata",
                          "give its class (GridInterpretation::gridClass)"});
    // With the class given it reads.
    vpi::GridInterpretation ls;
    ls.gridClass = vpi::GridClass::LevelSet;
    EXPECT_TRUE(vpi::loadVolume(file, "", ls).levelSet);
}

TEST_F(VolumeTest, DenseMeansTheActiveVoxelsFillTheirBox)
{
    auto g = openvdb::FloatGrid::create(0.f);
    g->setName("block");
    g->tree().fill(openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(9, 4, 19)), 1.f, true);
    const std::string file = path("block.vdb");
    write(file, {g});
    EXPECT_TRUE(vpi::loadVolume(file).dense);
    g->tree().setValueOff(openvdb::Coord(3, 3, 3));
    write(file, {g});
    EXPECT_FALSE(vpi::loadVolume(file).dense);
}

/// @a grid (with a uniform scale map) written to @a file with the map's stored values (scale,
/// voxel size, inverse, inverse squared, half inverse) made those of @a scale, as a corrupt or
/// hostile file may hold them: OpenVDB refuses to build such maps, but reads them.
std::string withScale(const std::string& file, openvdb::FloatGrid::Ptr grid,
                      const openvdb::Vec3d& scale)
{
    {
        openvdb::io::File f(file);
        f.write({grid});
        f.close();
    }
    std::ifstream in(file, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    const openvdb::Vec3d inv(1.0 / scale[0], 1.0 / scale[1], 1.0 / scale[2]);
    const openvdb::Vec3d values[5] = {scale, openvdb::math::Abs(scale), inv, inv * inv, inv * 0.5};
    std::memcpy(&bytes[bytes.find("UniformScaleMap") + 15], values, sizeof values);
    std::ofstream(file, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
    return file;
}

TEST_F(VolumeTest, VoxelSizesTheMesherCannotUseAreNamed)
{
    auto sphereWithScale = [](const std::string& file, const openvdb::Vec3d& scale) {
        return withScale(file, sphere(), scale);
    };
    expectError(sphereWithScale(path("a.vdb"), openvdb::Vec3d(1e-10)), "",
                {"a.vdb", "grid 'surface' has voxels of [1e-10, 1e-10, 1e-10] world units",
                 "under 6e-5"});
    expectError(sphereWithScale(path("b.vdb"), openvdb::Vec3d(1e-30)), "", {"under 6e-5"});
    expectError(sphereWithScale(path("c.vdb"), openvdb::Vec3d(1, 1, 2000)), "",
                {"over 1000 times longer on one axis"});
    expectError(sphereWithScale(path("d.vdb"), openvdb::Vec3d(1e-30, 1, 1e30)), "",
                {"[1e-30, 1, 1e+30]"});
    expectError(sphereWithScale(path("e.vdb"), openvdb::Vec3d(0)), "", {"transform"});
    expectError(sphereWithScale(path("f.vdb"), openvdb::Vec3d(std::nan(""))), "", {"transform"});
    auto huge = sphere();
    huge->setTransform(openvdb::math::Transform::createLinearTransform(1e150));
    EXPECT_THROW(vpi::makeVolume(huge), vpi::Error);
    // Absurd but usable, and mirrored: read as they are.
    EXPECT_DOUBLE_EQ(vpi::loadVolume(sphereWithScale(path("g.vdb"), openvdb::Vec3d(1e30)))
                         .grid->voxelSize()[0], 1e30);
    EXPECT_NO_THROW(vpi::loadVolume(sphereWithScale(path("h.vdb"), openvdb::Vec3d(-1, 1, 1))));
}

} // namespace
