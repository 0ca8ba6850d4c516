// make_extra OUTDIR — the contract sweep's inputs made with the library: genus2.vdb, neck15.vdb
// and thintorus.vdb (vpi::samples level sets), and the volumes pipelines hand over that are not
// level sets: binary and smoothed masks with anisotropic voxels and the outside inactive, an
// Int32 label volume, a Bool occupancy grid, and a level set without its class metadata. Each
// of the latter gets OUTDIR/NAME.expect ("components genus genus ..."), which check.py expects
// of the mesh. make_inputs.sh builds it against the build tree's core library.
#include "vdb_particle_iso/volume.h"

#include "samples/samples.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetSphere.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <fstream>
#include <functional>
#include <iostream>
#include <string>
#include <tuple>

namespace {

using Vec3d = openvdb::Vec3d;

void writeGrid(const std::string& path, openvdb::GridBase::Ptr grid, const char* expect = nullptr)
{
    openvdb::io::File file(path);
    file.setCompression(openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK);
    file.write({grid});
    file.close();
    if (expect) {
        const std::string base = path.substr(0, path.size() - 4);
        std::ofstream(base + ".expect") << expect << "\n";
    }
    std::cerr << "wrote " << path << " (grid '" << grid->getName() << "', "
              << grid->activeVoxelCount() << " active voxels)\n";
}

void writeLevelSet(const std::string& path, openvdb::FloatGrid::Ptr grid)
{
    grid->insertMeta("vpi_isovalue", openvdb::DoubleMetadata(0.0));
    writeGrid(path, grid);
}

/// A grid of @a GridT over the index box @a box with voxel sizes @a voxel: value(d) at every
/// voxel whose signed distance d to @a sdf's surface (world, negative inside) gives a non-zero
/// value, active; the outside inactive at the background.
template<typename GridT, typename Value>
typename GridT::Ptr maskGrid(const std::string& name, const openvdb::CoordBBox& box,
                             const Vec3d& voxel, const std::function<double(const Vec3d&)>& sdf,
                             Value value)
{
    auto g = GridT::create();
    g->setName(name);
    openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
    m.preScale(voxel);
    g->setTransform(openvdb::math::Transform::createLinearTransform(m));
    auto acc = g->getAccessor();
    for (auto ijk = box.begin(); ijk; ++ijk) {
        const auto v = value(sdf(g->transform().indexToWorld(*ijk)));
        if (v != decltype(v)(0)) acc.setValueOn(*ijk, v);
    }
    return g;
}

double sphere(const Vec3d& x, const Vec3d& c, double r) { return (x - c).length() - r; }

double torus(const Vec3d& x, double R, double r)
{
    const double q = std::sqrt(x[0] * x[0] + x[1] * x[1]) - R;
    return std::sqrt(q * q + x[2] * x[2]) - r;
}

} // namespace

int main(int argc, char** argv)
{
    const std::string dir = argc > 1 ? argv[1] : ".";
    try {
        vpi::initialize();
        namespace s = vpi::samples;
        writeLevelSet(dir + "/genus2.vdb", s::genus2());
        writeLevelSet(dir + "/neck15.vdb", s::thinNeck(1.5));
        writeLevelSet(dir + "/thintorus.vdb", s::torus(20.0, 3.0));

        const Vec3d aniso(0.7, 0.7, 1.6);
        const openvdb::CoordBBox box(openvdb::Coord(-40, -40, -20), openvdb::Coord(40, 40, 20));
        const auto binary = [](double d) { return d < 0.0 ? 255.f : 0.f; };
        const auto ball = [](const Vec3d& x) { return sphere(x, Vec3d(0.0), 14.0); };
        const auto ring = [](const Vec3d& x) { return torus(x, 15.0, 6.5); };
        // Binary masks, 255 inside (as segmentation tools write uint8 masks), isovalue half way.
        for (auto [name, sdf, expect] : {std::tuple{"mask_sphere", std::function<double(const Vec3d&)>(ball), "1 0"},
                                         std::tuple{"mask_torus", std::function<double(const Vec3d&)>(ring), "1 1"}}) {
            auto g = maskGrid<openvdb::FloatGrid>(name, box, aniso, sdf, binary);
            g->insertMeta("vpi_isovalue", openvdb::DoubleMetadata(127.5));
            writeGrid(dir + "/" + name + ".vdb", g, expect);
        }
        // A smoothed mask of three overlapping blobs (a ramp 1.2 world units to either side,
        // under the z voxel), outside inactive at 0: one closed genus-0 organ.
        const auto blobs = [](const Vec3d& x) {
            return std::min({sphere(x, Vec3d(-14, -4, 0), 20.0), sphere(x, Vec3d(12, 0, -2), 17.0),
                             sphere(x, Vec3d(0, 20, 8), 14.0)});
        };
        const auto ramp = [](double d) { return float(255.0 * std::clamp(0.5 - d / 2.4, 0.0, 1.0)); };
        auto organ = maskGrid<openvdb::FloatGrid>(
            "organ", openvdb::CoordBBox(openvdb::Coord(-60, -40, -20), openvdb::Coord(50, 60, 25)),
            aniso, blobs, ramp);
        organ->insertMeta("vpi_isovalue", openvdb::DoubleMetadata(127.5));
        writeGrid(dir + "/mask_blobs.vdb", organ, "1 0");
        // A label volume: Int32 labels 1 and 2 for two touching organs, 0 outside (inactive); the
        // default isovalue 0.5 meshes their union.
        const auto labels = [](double d) { return d < 0.0 ? 1 : 0; };
        auto lab = maskGrid<openvdb::Int32Grid>("labels", box, aniso, ball, labels);
        for (auto it = lab->tree().beginValueOn(); it; ++it)
            if (lab->transform().indexToWorld(it.getCoord())[0] > 0.0) it.setValue(2);
        writeGrid(dir + "/labels_sphere.vdb", lab, "1 0");
        // A Bool occupancy grid of the torus.
        auto occ = maskGrid<openvdb::BoolGrid>("occupancy", box, aniso, ring,
                                               [](double d) { return d < 0.0; });
        writeGrid(dir + "/bool_torus.vdb", occ, "1 1");
        // A level set without class metadata (lost in a round trip through another tool).
        auto classless = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(10.f, openvdb::Vec3f(0.f), 1.f);
        classless->setGridClass(openvdb::GRID_UNKNOWN);
        classless->setName("surface");
        writeGrid(dir + "/classless_sphere.vdb", classless, "1 0");
    } catch (const std::exception& e) {
        std::cerr << "make_extra: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
