// mesh.h — the triangle mesh the library produces and the analysis code judges.
//
// Plain arrays, libigl style: #V vertices and normals (world space), #F triangles of vertex
// indices, wound counter-clockwise seen from outside (outside: F > 0 for a level set, value
// below the isovalue for a fog volume).
#pragma once

#include <openvdb/math/Vec3.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

namespace vpi {

/// Smallest interior angle of triangle (a, b, c), in radians: at each corner atan2(|u x v|, u.v)
/// of its two edges; 0 for a degenerate triangle.
inline double smallestAngle(const openvdb::math::Vec3d& a, const openvdb::math::Vec3d& b,
                            const openvdb::math::Vec3d& c)
{
    const openvdb::math::Vec3d p[3] = {a, b, c};
    double m = 3.14159265358979323846;
    for (int k = 0; k < 3; ++k) {
        const openvdb::math::Vec3d u = p[(k + 1) % 3] - p[k], v = p[(k + 2) % 3] - p[k];
        const double angle = std::atan2(u.cross(v).length(), u.dot(v));
        if (angle < m) m = angle;
    }
    return m;
}

/// True when the smallest angle of triangle (a, b, c) has a sine of at least sqrt(@a sin2):
/// that sine is twice the area, |@a cross| with cross = (b - a) x (c - a), over the product of
/// the two longest sides. A cheap pre-check before smallestAngle's three atan2; false for a
/// degenerate triangle.
inline bool smallestAngleSineAtLeast(const openvdb::math::Vec3d& a, const openvdb::math::Vec3d& b,
                                     const openvdb::math::Vec3d& c,
                                     const openvdb::math::Vec3d& cross, double sin2)
{
    const double la = (b - c).lengthSqr(), lb = (c - a).lengthSqr(), lc = (a - b).lengthSqr();
    const double longest2 = std::max({la * lb, lb * lc, lc * la});   // the two longest sides
    return longest2 > 0.0 && cross.lengthSqr() >= sin2 * longest2;
}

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
