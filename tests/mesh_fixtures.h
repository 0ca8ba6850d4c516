// mesh_fixtures.h — test support: meshes whose answers are known (an icosphere, OpenVDB's dense
// surface of a grid).
#pragma once

#include "vdb_particle_iso/mesh.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/VolumeToMesh.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <map>
#include <utility>
#include <vector>

namespace vpi_test {

/// Icosahedron subdivided @a levels times, projected onto the sphere; outward CCW winding.
inline vpi::TriangleMesh icosphere(int levels, const openvdb::math::Vec3d& center, double radius)
{
    const double t = (1.0 + std::sqrt(5.0)) / 2.0;
    std::vector<openvdb::math::Vec3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                           {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                           {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
    for (auto& p : v) p.normalize();
    std::vector<std::array<std::uint32_t, 3>> f = {
        {0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
        {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
        {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
    for (int l = 0; l < levels; ++l) {
        std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
        auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
            const auto key = std::minmax(a, b);
            auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            v.push_back((v[a] + v[b]).unit());
            const auto id = static_cast<std::uint32_t>(v.size() - 1);
            mid.emplace(key, id);
            return id;
        };
        std::vector<std::array<std::uint32_t, 3>> g;
        for (const auto& tri : f) {
            const auto a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]),
                       c = midpoint(tri[2], tri[0]);
            g.push_back({tri[0], a, c});
            g.push_back({tri[1], b, a});
            g.push_back({tri[2], c, b});
            g.push_back({a, b, c});
        }
        f.swap(g);
    }
    vpi::TriangleMesh m;
    for (const auto& p : v) {
        m.vertices.push_back(center + p * radius);
        m.normals.push_back(p);
    }
    m.triangles = f;
    return m;
}

/// OpenVDB's dense surface of @a grid, quads split; wound as OpenVDB winds it (clockwise seen
/// from outside) unless @a ccw.
inline vpi::TriangleMesh denseMesh(const openvdb::FloatGrid& grid, bool ccw, double iso = 0.0)
{
    std::vector<openvdb::Vec3s> p;
    std::vector<openvdb::Vec3I> t;
    std::vector<openvdb::Vec4I> q;
    openvdb::tools::volumeToMesh(grid, p, t, q, iso, 0.0);
    vpi::TriangleMesh m;
    for (const auto& v : p) m.vertices.emplace_back(v);
    auto add = [&](unsigned a, unsigned b, unsigned c) {
        if (ccw) m.triangles.push_back({a, c, b});
        else m.triangles.push_back({a, b, c});
    };
    for (const auto& x : t) add(x[0], x[1], x[2]);
    for (const auto& x : q) {
        add(x[0], x[1], x[2]);
        add(x[0], x[2], x[3]);
    }
    return m;
}

} // namespace vpi_test
