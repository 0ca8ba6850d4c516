// consumer.cpp — a sphere level set in, a mesh file out, through the installed headers only.
#include <vdb_particle_iso/mesh_io.h>
#include <vdb_particle_iso/vdb_particle_iso.h>

#include <openvdb/tools/LevelSetSphere.h>

#include <iostream>

int main(int argc, char** argv)
{
    if (argc != 2) {
        std::cerr << "usage: consumer OUT.ply\n";
        return 2;
    }
    openvdb::initialize();
    const openvdb::FloatGrid::Ptr sphere =
        openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(10.f, openvdb::Vec3f(0.f), 1.f);
    try {
        const vpi::ExtractResult r = vpi::extractIsosurface(*sphere);
        vpi::writeMesh(argv[1], r.mesh);
        const vpi::TopologyReport t = vpi::analyzeTopology(r.mesh);
        std::cout << vpi::version() << ": " << r.mesh.vertices.size() << " vertices, "
                  << r.mesh.triangles.size() << " triangles, "
                  << (t.closedManifold() ? "closed" : "open") << ", genus "
                  << (t.components.empty() ? -1 : t.components[0].genus) << "\n";
        return t.closedManifold() && t.components.size() == 1 ? 0 : 1;
    } catch (const vpi::Error& e) {
        std::cerr << "consumer: " << e.what() << "\n";
        return 1;
    }
}
