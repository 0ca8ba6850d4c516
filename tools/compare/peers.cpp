// peers.cpp — OpenVDB volumeToMesh as a peer mesher and its adaptivity search (peers.h).
#include "compare/peers.h"
#include "compare/measure.h"

#include "vdb_particle_iso/error.h"

#include <openvdb/tools/VolumeToMesh.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

namespace vpi {
namespace compare {

TriangleMesh volumeToMeshTriangles(const openvdb::FloatGrid& grid, double isovalue, double adaptivity)
{
    if (!(adaptivity >= 0.0 && adaptivity <= 1.0)) {
        throw Error(Error::Kind::InvalidSetting,
                    "volumeToMesh adaptivity " + std::to_string(adaptivity) + " is outside [0, 1]");
    }
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(grid, points, tris, quads, isovalue, adaptivity);

    // Keep the referenced points only, in their order.
    constexpr std::uint32_t kUnused = std::numeric_limits<std::uint32_t>::max();
    std::vector<std::uint32_t> remap(points.size(), kUnused);
    for (const auto& t : tris) for (int i = 0; i < 3; ++i) remap[t[i]] = 0;
    for (const auto& q : quads) for (int i = 0; i < 4; ++i) remap[q[i]] = 0;
    TriangleMesh mesh;
    for (std::size_t i = 0; i < points.size(); ++i) {
        if (remap[i] == kUnused) continue;
        remap[i] = static_cast<std::uint32_t>(mesh.vertices.size());
        mesh.vertices.emplace_back(points[i]);
    }
    mesh.triangles.reserve(tris.size() + 2 * quads.size());
    // Reversed winding: OpenVDB's clockwise-from-outside becomes counter-clockwise.
    auto add = [&](unsigned a, unsigned b, unsigned c) {
        mesh.triangles.push_back({remap[a], remap[c], remap[b]});
    };
    for (const auto& t : tris) add(t[0], t[1], t[2]);
    for (const auto& q : quads) {
        add(q[0], q[1], q[2]);
        add(q[0], q[2], q[3]);
    }
    return mesh;
}

AdaptivitySearchResult volumeToMeshAtCount(const openvdb::FloatGrid& grid, double isovalue,
                                           std::size_t targetVertices,
                                           const AdaptivitySearchSettings& settings)
{
    if (targetVertices == 0) {
        throw Error(Error::Kind::InvalidSetting, "volumeToMesh vertex budget must be positive");
    }
    if (settings.maxTries < 2) {
        throw Error(Error::Kind::InvalidSetting, "adaptivity search needs at least 2 tries, got " +
                                               std::to_string(settings.maxTries));
    }
    const auto tStart = std::chrono::steady_clock::now();
    const double tolerance =
        std::max(0.5, settings.relativeTolerance * static_cast<double>(targetVertices));

    AdaptivitySearchResult result;
    std::size_t bestVertices = 0;
    bool haveBest = false;

    // One call; remembers the closest count (earlier try wins ties).
    auto attempt = [&](double adaptivity) -> std::size_t {
        const auto t0 = std::chrono::steady_clock::now();
        TriangleMesh mesh = volumeToMeshTriangles(grid, isovalue, adaptivity);
        const double seconds = secondsSince(t0);
        const std::size_t n = mesh.vertices.size();
        result.tries.push_back({adaptivity, n});
        if (!haveBest || countDistance(n, targetVertices) < countDistance(bestVertices, targetVertices)) {
            haveBest = true;
            bestVertices = n;
            result.mesh = std::move(mesh);
            result.adaptivity = adaptivity;
            result.finalSeconds = seconds;
        }
        return n;
    };
    auto closeEnough = [&] {
        return static_cast<double>(countDistance(bestVertices, targetVertices)) <= tolerance;
    };

    const std::size_t dense = attempt(0.0);
    if (dense == 0) {
        throw Error(Error::Kind::InvalidInput,
                    "volumeToMesh finds no surface at isovalue " + std::to_string(isovalue));
    }
    if (!closeEnough() && dense > targetVertices) {
        const std::size_t sparse = attempt(1.0);
        if (sparse < targetVertices) {
            double lo = 0.0, hi = 1.0;   // count(lo) > target > count(hi)
            while (!closeEnough() && static_cast<int>(result.tries.size()) < settings.maxTries &&
                   hi - lo > 1e-7) {
                const double mid = 0.5 * (lo + hi);
                const std::size_t n = attempt(mid);
                if (n > targetVertices) lo = mid;
                else if (n < targetVertices) hi = mid;
                else break;
            }
        }
    }
    result.totalSeconds = secondsSince(tStart);
    return result;
}

} // namespace compare
} // namespace vpi
