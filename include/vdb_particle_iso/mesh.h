// mesh.h — the triangle mesh the library produces and the analysis code judges.
//
// Plain arrays, libigl style: #V vertices and normals (world space), #F triangles of vertex
// indices, wound counter-clockwise seen from outside (outside: F > 0 for a level set, value
// below the isovalue for a fog volume).
#pragma once

#include <openvdb/math/Vec3.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace vpi {

/// A value per vertex (or per particle) beside the positions: a scalar or a 3-vector, such as a
/// velocity sampled from another grid (sample_grids.h).
struct VertexAttribute
{
    std::string name;            ///< PLY property name (vectors: name + x, y, z), point attribute name
    int components = 1;          ///< 1 or 3
    std::vector<float> values;   ///< #V * components, vertex after vertex

    /// One or three components, and a value of each for @a n vertices.
    bool fits(std::size_t n) const
    {
        return (components == 1 || components == 3) && values.size() == n * std::size_t(components);
    }
};

/// A name a PLY property and a point attribute can carry: letters, digits and _, not empty.
inline bool isAttributeName(const std::string& name)
{
    if (name.empty()) return false;
    for (const char c : name)
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_'))
            return false;
    return true;
}

struct TriangleMesh
{
    std::vector<openvdb::math::Vec3d> vertices;         ///< #V positions, world space
    std::vector<openvdb::math::Vec3d> normals;          ///< #V outward unit normals, or empty
    std::vector<std::array<std::uint32_t, 3>> triangles; ///< #F, counter-clockwise from outside
    std::vector<VertexAttribute> attributes;            ///< #V values each (PLY only)
};

/// Removes the vertices (and their normals and attributes) that no triangle references,
/// renumbering the triangles; the kept vertices stay in their order. @return for each remaining
/// vertex its index before the call. Triangles must reference vertices < #V.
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
        for (VertexAttribute& a : mesh.attributes)
            for (int c = 0; c < a.components; ++c)
                a.values[k * std::size_t(a.components) + std::size_t(c)] =
                    a.values[oldIndex[k] * std::size_t(a.components) + std::size_t(c)];
    }
    mesh.vertices.resize(oldIndex.size());
    if (withNormals) mesh.normals.resize(oldIndex.size());
    for (VertexAttribute& a : mesh.attributes) a.values.resize(oldIndex.size() * std::size_t(a.components));
    for (auto& t : mesh.triangles)
        for (std::uint32_t& v : t) v = newIndex[v];
    return oldIndex;
}

} // namespace vpi
