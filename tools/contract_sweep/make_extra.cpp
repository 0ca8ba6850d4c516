// make_extra OUTDIR — write genus2.vdb, neck15.vdb and thintorus.vdb (vpi::samples level sets)
// for the contract sweep; make_inputs.sh builds it against the build tree's core library.
#include "vdb_particle_iso/samples.h"
#include "vdb_particle_iso/volume.h"

#include <openvdb/openvdb.h>

#include <exception>
#include <iostream>
#include <string>

static void writeGrid(const std::string& path, openvdb::FloatGrid::Ptr grid)
{
    grid->insertMeta("vpi_isovalue", openvdb::DoubleMetadata(0.0));
    openvdb::io::File file(path);
    file.setCompression(openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK);
    file.write({grid});
    file.close();
    std::cerr << "wrote " << path << " (grid '" << grid->getName() << "', "
              << grid->activeVoxelCount() << " active voxels)\n";
}

int main(int argc, char** argv)
{
    const std::string dir = argc > 1 ? argv[1] : ".";
    try {
        vpi::initialize();
        namespace s = vpi::samples;
        writeGrid(dir + "/genus2.vdb", s::genus2());
        writeGrid(dir + "/neck15.vdb", s::thinNeck(1.5));
        writeGrid(dir + "/thintorus.vdb", s::torus(20.0, 3.0));
    } catch (const std::exception& e) {
        std::cerr << "make_extra: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
