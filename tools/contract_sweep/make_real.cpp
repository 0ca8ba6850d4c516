// make_real [--across N] OUTDIR MEMBER... — real inputs for the contract sweep: meshes from the
// CGAL data archive (samples::kModelArchive, Debian package libcgal-demo) turned into level sets
// N voxels across (default 200; levelSetFromMesh), written as OUTDIR/NAME.vdb, and the topology
// of each level set's isosurface (OpenVDB volumeToMesh at adaptivity 0, components and genera)
// as OUTDIR/NAME.expect ("components genus genus ..."), which check.py expects of our mesh.
#include "vdb_particle_iso/mesh_analysis.h"
#include "vdb_particle_iso/mesh_io.h"
#include "vdb_particle_iso/mesh_to_volume.h"
#include "vdb_particle_iso/volume.h"

#include "compare/peers.h"
#include "samples/samples.h"

#include <openvdb/openvdb.h>

#include <algorithm>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

int main(int argc, char** argv)
{
    double across = 200.0;
    int first = 1;
    if (argc > 2 && std::string(argv[1]) == "--across") {
        across = std::atof(argv[2]);
        first = 3;
    }
    if (argc < first + 2 || !(across >= 8.0)) {
        std::cerr << "usage: make_real [--across N>=8] OUTDIR MEMBER...\n";
        return 2;
    }
    const std::string dir = argv[first];
    try {
        vpi::initialize();
        for (int a = first + 1; a < argc; ++a) {
            const std::string member = argv[a];
            std::string name = member.substr(member.find_last_of('/') + 1);
            name = name.substr(0, name.find_last_of('.'));
            std::istringstream bytes(vpi::samples::readTarGzMember(vpi::samples::kModelArchive, member));
            const vpi::TriangleMesh mesh = vpi::readMesh(bytes, vpi::MeshFormat::Off, member);
            openvdb::FloatGrid::Ptr grid = vpi::levelSetFromMesh(mesh, across);
            grid->setName(name);
            openvdb::io::File file(dir + "/" + name + ".vdb");
            file.write({grid});
            file.close();
            const vpi::TopologyReport topo =
                vpi::analyzeTopology(vpi::compare::volumeToMeshTriangles(*grid, 0.0, 0.0));
            std::vector<int> genus;
            for (const auto& c : topo.components) genus.push_back(c.genus);
            std::sort(genus.begin(), genus.end());
            std::ofstream expect(dir + "/" + name + ".expect");
            expect << topo.components.size();
            for (int g : genus) expect << " " << g;
            expect << "\n";
            std::cerr << name << ": " << topo.components.size() << " components, closed "
                      << topo.closedManifold() << "\n";
        }
    } catch (const std::exception& e) {
        std::cerr << "make_real: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
