// surface_fit.cpp — least-squares fit of the mesh's vertices to the isosurface; see surface_fit.h.
#include "vdb_particle_iso/surface_fit.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/geometry.h"
#include "vdb_particle_iso/mesh_analysis.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

namespace vpi {
namespace {

using Vec3d = openvdb::Vec3d;

// Dunavant's degree-5 rule on a triangle: barycentric points and weights (summing to 1).
constexpr int kPoints = 7;
constexpr double kA1 = 0.0597158717, kB1 = 0.4701420641, kW1 = 0.1323941527;
constexpr double kA2 = 0.7974269853, kB2 = 0.1012865073, kW2 = 0.1259391805;
constexpr std::array<std::array<double, 3>, kPoints> kBary = {{{1.0 / 3, 1.0 / 3, 1.0 / 3},
                                                               {kA1, kB1, kB1},
                                                               {kB1, kA1, kB1},
                                                               {kB1, kB1, kA1},
                                                               {kA2, kB2, kB2},
                                                               {kB2, kA2, kB2},
                                                               {kB2, kB2, kA2}}};
constexpr std::array<double, kPoints> kWeight = {0.225, kW1, kW1, kW1, kW2, kW2, kW2};

/// Triangles of each vertex, in index order (compressed rows).
struct VertexTriangles
{
    std::vector<std::size_t> start;      // #V + 1
    std::vector<std::uint32_t> triangle; // 3 #F
};

VertexTriangles vertexTriangles(const TriangleMesh& mesh)
{
    VertexTriangles vt;
    vt.start.assign(mesh.vertices.size() + 1, 0);
    for (const auto& t : mesh.triangles)
        for (std::uint32_t v : t) ++vt.start[v + 1];
    for (std::size_t v = 0; v < mesh.vertices.size(); ++v) vt.start[v + 1] += vt.start[v];
    vt.triangle.resize(vt.start.back());
    std::vector<std::size_t> fill(vt.start.begin(), vt.start.end() - 1);
    for (std::size_t f = 0; f < mesh.triangles.size(); ++f)
        for (std::uint32_t v : mesh.triangles[f]) vt.triangle[fill[v]++] = std::uint32_t(f);
    return vt;
}

/// Per triangle and corner k: integral of b_k d dA and of b_k dA over the triangle (samples
/// outside the domain are left out of both).
struct CornerMoments
{
    std::array<double, 3> bd{0.0, 0.0, 0.0};
    std::array<double, 3> b{0.0, 0.0, 0.0};
};

Vec3d triangleNormal(const TriangleMesh& m, const std::array<std::uint32_t, 3>& t)
{
    return (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]);
}

} // namespace

void validate(const SurfaceFitSettings& s)
{
    auto bad = [](const std::string& m) { throw Error(Error::Kind::InvalidSetting, "surface fit: " + m); };
    if (s.iterations < 0 || s.iterations > 100)
        bad("iterations must be in [0, 100], got " + std::to_string(s.iterations));
    if (!(s.maxOffset > 0.0 && s.maxOffset <= 0.5))
        bad("maxOffset must be in (0, 0.5], got " + std::to_string(s.maxOffset));
    if (!(s.keepAngleDeg >= 0.0 && s.keepAngleDeg < 60.0))
        bad("keepAngleDeg must be in [0, 60), got " + std::to_string(s.keepAngleDeg));
}

SurfaceFitStats fitToSurface(TriangleMesh& mesh, const Field& field,
                             const SurfaceFitSettings& settings, const Progress& progress)
{
    validate(settings);
    SurfaceFitStats stats;
    const std::size_t nV = mesh.vertices.size(), nF = mesh.triangles.size();
    if (mesh.normals.size() != nV)
        throw Error(Error::Kind::InvalidInput, "surface fit: the mesh has " + std::to_string(mesh.normals.size())
                                            + " normals for " + std::to_string(nV) + " vertices");
    for (const auto& t : mesh.triangles)
        for (std::uint32_t v : t)
            if (v >= nV) throw Error(Error::Kind::InvalidInput, "surface fit: a triangle names vertex "
                                                             + std::to_string(v) + " of "
                                                             + std::to_string(nV));
    if (settings.iterations == 0 || nF == 0) return stats;
    stats.iterations = settings.iterations;

    const VertexTriangles vt = vertexTriangles(mesh);
    const std::vector<Vec3d> origin = mesh.vertices;

    // The largest move of each vertex: a fraction of its shortest edge.
    std::vector<double> limit(nV, 0.0);
    for (std::size_t v = 0; v < nV; ++v) {
        double shortest = std::numeric_limits<double>::infinity();
        for (std::size_t k = vt.start[v]; k < vt.start[v + 1]; ++k)
            for (std::uint32_t w : mesh.triangles[vt.triangle[k]])
                if (w != v) shortest = std::min(shortest, (mesh.vertices[w] - mesh.vertices[v]).length());
        if (std::isfinite(shortest)) limit[v] = settings.maxOffset * shortest;
    }

    // The angle each triangle must keep, and its normal before the fit.
    const double keep = settings.keepAngleDeg * kPi / 180.0;
    std::vector<double> floorAngle(nF), floorSin2(nF);
    std::vector<Vec3d> normal0(nF);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nF, 1024),
                      [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t f = r.begin(); f != r.end(); ++f) {
            const auto& t = mesh.triangles[f];
            floorAngle[f] = std::min(keep, smallestAngle(mesh.vertices[t[0]], mesh.vertices[t[1]],
                                                         mesh.vertices[t[2]]));
            normal0[f] = triangleNormal(mesh, t);
            // sin^2 of an angle 1e-6 (relative) above the floor: a triangle whose smallest angle
            // has at least this sine is not worse than its floor (the margin dwarfs the
            // rounding of both computations), decided without the three atan2.
            const double s = std::sin(std::min(floorAngle[f] * (1.0 + 1e-6), kPi / 3.0));
            floorSin2[f] = s * s;
        }
    });

    std::vector<double> offset(nV, 0.0), next(nV, 0.0);
    std::vector<char> clamped(nV, 0), reverted(nV, 0), crossReverted(nV, 0), back(nV, 0);
    // Sets mesh.vertices to the offsets @a want, then takes back (to @a fallback, by default
    // @a accepted) the moves of every triangle changed since @a accepted that is worse than its
    // floor angle or turned over, until none is; marks the vertices taken back in @a marks.
    auto keepAngles = [&](std::vector<double>& want, const std::vector<double>& accepted,
                          std::vector<char>& marks, const std::vector<double>* fallback = nullptr) {
        const std::vector<double>& to = fallback ? *fallback : accepted;
        for (int round = 0;; ++round) {
            for (std::size_t v = 0; v < nV; ++v) mesh.vertices[v] = origin[v] + mesh.normals[v] * want[v];
            std::fill(back.begin(), back.end(), 0);
            bool any = false;
            for (std::size_t f = 0; f < nF; ++f) {
                const auto& t = mesh.triangles[f];
                if (want[t[0]] == accepted[t[0]] && want[t[1]] == accepted[t[1]]
                    && want[t[2]] == accepted[t[2]])
                    continue;   // unchanged since the last accepted state
                const Vec3d n = triangleNormal(mesh, t);
                const Vec3d &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
                const bool clear = smallestAngleSineAtLeast(a, b, c, n, floorSin2[f]);
                const bool worse = (!clear && smallestAngle(a, b, c) < floorAngle[f] - 1e-12) ||
                                   !(n.dot(normal0[f]) > 0.0);
                if (!worse) continue;
                for (std::uint32_t v : t) back[v] = 1;
                any = true;
            }
            if (!any) break;
            for (std::size_t v = 0; v < nV; ++v)
                if (back[v] || round >= 20) {
                    if (want[v] != to[v]) marks[v] = 1;
                    want[v] = to[v];
                }
        }
    };
    std::vector<CornerMoments> moments(nF);
    const double sign = field.outsideSign();
    for (int it = 0; it < settings.iterations; ++it) {
        poll(progress, "surface fit", double(it) / double(settings.iterations));
        // Moments of the signed distance (positive outside) over every triangle.
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nF, 256),
                          [&](const tbb::blocked_range<std::size_t>& r) {
            Field::Sampler sampler = field.sampler();
            for (std::size_t f = r.begin(); f != r.end(); ++f) {
                const auto& t = mesh.triangles[f];
                const Vec3d &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]],
                            &c = mesh.vertices[t[2]];
                const double area = 0.5 * (b - a).cross(c - a).length();
                CornerMoments m;
                for (int q = 0; q < kPoints; ++q) {
                    const auto& w = kBary[q];
                    double F = 0.0;
                    Vec3d g;
                    if (!sampler.sample(a * w[0] + b * w[1] + c * w[2], F, g)) continue;
                    const double gl = g.length();
                    if (!(gl > 0.0)) continue;
                    const double d = sign * F / gl;
                    for (int k = 0; k < 3; ++k) {
                        m.bd[k] += area * kWeight[q] * w[k] * d;
                        m.b[k] += area * kWeight[q] * w[k];
                    }
                }
                moments[f] = m;
            }
        });
        // Richardson step with the lumped mass, then the guards.
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nV, 1024),
                          [&](const tbb::blocked_range<std::size_t>& r) {
            Field::Sampler sampler = field.sampler();
            for (std::size_t v = r.begin(); v != r.end(); ++v) {
                double bd = 0.0, b = 0.0;
                for (std::size_t k = vt.start[v]; k < vt.start[v + 1]; ++k) {
                    const std::uint32_t f = vt.triangle[k];
                    const auto& t = mesh.triangles[f];
                    const int corner = t[0] == v ? 0 : (t[1] == v ? 1 : 2);
                    bd += moments[f].bd[corner];
                    b += moments[f].b[corner];
                }
                if (!(b > 0.0)) continue;
                double wanted = offset[v] - bd / b;
                if (std::abs(wanted) > limit[v]) {
                    wanted = std::copysign(limit[v], wanted);
                    clamped[v] = 1;
                }
                // Stay in the domain (a fog volume's faces): halve the move until inside.
                double t = wanted;
                for (int tries = 0; tries < 8 && t != offset[v]; ++tries) {
                    if (sampler.inDomain(origin[v] + mesh.normals[v] * t)) break;
                    t = 0.5 * (t + offset[v]);
                    clamped[v] = 1;
                }
                if (!sampler.inDomain(origin[v] + mesh.normals[v] * t)) t = offset[v];
                next[v] = t;
            }
        });
        // Keep the triangles' angles and orientation: take moves back until no triangle is worse
        // than its floor (the previous offsets are such a state, so this ends).
        keepAngles(next, offset, reverted);
        offset.swap(next);
        next = offset;
    }

    // No two triangles intersect. A pair that crosses now but did not before the fit
    // (the triangulator's own pairs are neither blamed nor hidden) sends the vertices of both
    // triangles back to their particles (offset 0), all at once, in index order; the angle rule
    // is then checked again around them. The particles' positions satisfy both rules and every
    // round takes back at least one move, so this ends; after 20 rounds every move is taken back.
    const std::vector<double> none(nV, 0.0);
    std::vector<std::pair<std::uint32_t, std::uint32_t>> crossedBefore;
    bool haveBefore = false;
    for (int round = 0;; ++round) {
        std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs = findSelfIntersections(mesh);
        if (pairs.empty()) break;
        if (!haveBefore) {
            TriangleMesh atParticles;
            atParticles.vertices = origin;
            atParticles.triangles = mesh.triangles;
            crossedBefore = findSelfIntersections(atParticles);
            haveBefore = true;
        }
        std::vector<std::pair<std::uint32_t, std::uint32_t>> fresh;
        std::set_difference(pairs.begin(), pairs.end(), crossedBefore.begin(), crossedBefore.end(),
                            std::back_inserter(fresh));
        if (fresh.empty()) break;
        stats.crossingPairs += fresh.size();
        next = offset;
        for (const auto& pr : fresh)
            for (std::uint32_t f : {pr.first, pr.second})
                for (std::uint32_t v : mesh.triangles[f]) next[v] = 0.0;
        if (round >= 20) next = none;
        for (std::size_t v = 0; v < nV; ++v)
            if (next[v] != offset[v]) crossReverted[v] = 1;
        keepAngles(next, offset, crossReverted, &none);
        offset.swap(next);
    }

    double sum2 = 0.0;
    std::size_t referenced = 0;
    for (std::size_t v = 0; v < nV; ++v) {
        if (vt.start[v + 1] == vt.start[v]) continue;
        ++referenced;
        sum2 += offset[v] * offset[v];
        stats.maxOffsetVoxels = std::max(stats.maxOffsetVoxels, std::abs(offset[v]));
        if (offset[v] != 0.0) ++stats.movedVertices;
        if (clamped[v]) ++stats.clampedMoves;
        if (reverted[v]) ++stats.revertedMoves;
        if (crossReverted[v]) ++stats.crossingReverts;
    }
    const double voxel = field.voxelLength();
    stats.maxOffsetVoxels /= voxel;
    stats.rmsOffsetVoxels = referenced ? std::sqrt(sum2 / double(referenced)) / voxel : 0.0;
    return stats;
}

} // namespace vpi
