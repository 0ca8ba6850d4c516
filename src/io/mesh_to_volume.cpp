// mesh_to_volume.cpp — see mesh_to_volume.h. Reading is mesh_io's (readMesh).
#include "vdb_particle_iso/mesh_to_volume.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/mesh_io.h"

#include <openvdb/tools/MeshToVolume.h>

#include <cmath>
#include <vector>

namespace vpi {

namespace {

Error inputError(const std::string& msg) { return Error(Error::Kind::InvalidInput, msg); }

} // namespace

openvdb::FloatGrid::Ptr levelSetFromMesh(const TriangleMesh& mesh, double voxelsAcross, double halfWidth)
{
    if (!(voxelsAcross > 0.0) || !std::isfinite(voxelsAcross))
        throw Error(Error::Kind::InvalidSetting, "voxelsAcross must be positive, got " + std::to_string(voxelsAcross));
    if (!(halfWidth >= 1.0) || !std::isfinite(halfWidth))
        throw Error(Error::Kind::InvalidSetting, "halfWidth must be at least 1 voxel, got " + std::to_string(halfWidth));
    if (mesh.triangles.empty()) throw inputError("mesh has no faces");
    std::vector<openvdb::Vec3s> points;
    points.reserve(mesh.vertices.size());
    openvdb::BBoxd box;   // of the float positions meshToLevelSet sees
    for (const auto& v : mesh.vertices) {
        points.emplace_back(float(v[0]), float(v[1]), float(v[2]));
        box.expand(openvdb::Vec3d(points.back()));
    }
    std::vector<openvdb::Vec3I> triangles;
    triangles.reserve(mesh.triangles.size());
    for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
        const auto& t = mesh.triangles[f];
        for (auto v : t) {
            if (v >= points.size())
                throw inputError("mesh triangle " + std::to_string(f) + " uses vertex " + std::to_string(v) + " of " +
                                 std::to_string(points.size()));
        }
        triangles.emplace_back(t[0], t[1], t[2]);
    }
    const double extent = box.extents()[box.maxExtent()];
    if (!(extent > 0.0)) throw inputError("mesh has a degenerate (zero-size) bounding box");
    const double voxelSize = extent / voxelsAcross;
    auto xform = openvdb::math::Transform::createLinearTransform(voxelSize);
    const std::vector<openvdb::Vec4I> quads;
    auto grid = openvdb::tools::meshToLevelSet<openvdb::FloatGrid>(*xform, points, triangles, quads,
                                                                   float(halfWidth));
    grid->setName("surface");
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    return grid;
}

openvdb::FloatGrid::Ptr levelSetFromMesh(const std::string& meshFile, double voxelsAcross, double halfWidth)
{
    const TriangleMesh mesh = readMesh(meshFile);
    try {
        return levelSetFromMesh(mesh, voxelsAcross, halfWidth);
    } catch (const Error& e) {
        if (e.kind() != Error::Kind::InvalidInput) throw;
        throw Error(Error::Kind::InvalidInput, meshFile + ": " + e.what());
    }
}

} // namespace vpi
