// mesh.h — the triangle mesh the library produces and the analysis code judges.
//
// Plain arrays, libigl style: #V vertices and normals (world space), #F triangles of vertex
// indices, wound counter-clockwise seen from outside (outside: F > 0 for a level set, value
// below the isovalue for a fog volume).
#pragma once

#include <openvdb/math/Vec3.h>

#include <array>
#include <cstdint>
#include <vector>

namespace vpi {

struct TriangleMesh
{
    std::vector<openvdb::math::Vec3d> vertices;         ///< #V positions, world space
    std::vector<openvdb::math::Vec3d> normals;          ///< #V outward unit normals, or empty
    std::vector<std::array<std::uint32_t, 3>> triangles; ///< #F, counter-clockwise from outside
};

/// Removes the vertices (and their normals) that no triangle references, renumbering the
/// triangles; the kept vertices stay in their order. @return for each remaining vertex its index
/// before the call. Triangles must reference vertices < #V.
inline std::vector<std::uint32_t> dropUnreferencedVertices(TriangleMesh& mesh)
{
    std::vector<std::uint32_t> newIndex(mesh.vertices.size(), ~0u), oldIndex;
    for (const auto& t : mesh.triangles)
        for (std::uint32_t v : t) newIndex[v] = 0;
    for (std::size_t v = 0; v < newIndex.size(); ++v) {
        if (newIndex[v] == ~0u) continue;
        newIndex[v] = std::uint32_t(oldIndex.size());
        oldIndex.push_back(std::uint32_t(v));
    }
    const bool withNormals = mesh.normals.size() == mesh.vertices.size();
    for (std::size_t k = 0; k < oldIndex.size(); ++k) {
        mesh.vertices[k] = mesh.vertices[oldIndex[k]];
        if (withNormals) mesh.normals[k] = mesh.normals[oldIndex[k]];
    }
    mesh.vertices.resize(oldIndex.size());
    if (withNormals) mesh.normals.resize(oldIndex.size());
    for (auto& t : mesh.triangles)
        for (std::uint32_t& v : t) v = newIndex[v];
    return oldIndex;
}

} // namespace vpi
