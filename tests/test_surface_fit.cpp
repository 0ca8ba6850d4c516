// Tests for surface_fit.h: on a sphere, a mesh whose vertices lie on the isosurface is a set of
// chords that cut under it; the fit moves every vertex outward along its normal, centres the
// signed error on zero and cuts the surface RMS error at least in half, without touching
// connectivity or normals. Same result at any thread count; vertices of a fog volume stay in
// its domain; moves that would make two triangles intersect are taken back (but pairs that
// intersected before the fit are not blamed); bad settings and inputs are refused.
#include "vdb_particle_iso/surface_fit.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/extract.h"
#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/geometry.h"
#include "vdb_particle_iso/mesh_analysis.h"
#include "vdb_particle_iso/quality_report.h"
#include "vdb_particle_iso/volume.h"

#include "samples/samples.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstring>
#include <iostream>
#include <map>
#include <optional>

using namespace vpi;
using Vec3d = openvdb::math::Vec3d;

namespace {

/// An icosahedron subdivided @a levels times, vertices on the unit sphere, outward winding.
TriangleMesh unitIcosphere(int levels)
{
    const double t = (1.0 + std::sqrt(5.0)) / 2.0;
    TriangleMesh m;
    for (const Vec3d& v : {Vec3d(-1, t, 0), Vec3d(1, t, 0), Vec3d(-1, -t, 0), Vec3d(1, -t, 0),
                           Vec3d(0, -1, t), Vec3d(0, 1, t), Vec3d(0, -1, -t), Vec3d(0, 1, -t),
                           Vec3d(t, 0, -1), Vec3d(t, 0, 1), Vec3d(-t, 0, -1), Vec3d(-t, 0, 1)})
        m.vertices.push_back(v.unitSafe());
    m.triangles = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                   {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                   {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                   {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
    for (int l = 0; l < levels; ++l) {
        std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
        auto middle = [&](std::uint32_t a, std::uint32_t b) {
            const auto key = std::make_pair(std::min(a, b), std::max(a, b));
            auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            m.vertices.push_back((m.vertices[a] + m.vertices[b]).unitSafe());
            return mid[key] = std::uint32_t(m.vertices.size() - 1);
        };
        std::vector<std::array<std::uint32_t, 3>> next;
        for (const auto& tr : m.triangles) {
            const std::uint32_t a = middle(tr[0], tr[1]), b = middle(tr[1], tr[2]),
                                c = middle(tr[2], tr[0]);
            next.push_back({tr[0], a, c});
            next.push_back({tr[1], b, a});
            next.push_back({tr[2], c, b});
            next.push_back({a, b, c});
        }
        m.triangles = std::move(next);
    }
    return m;
}

/// A mesh of the field's isosurface around the origin: an icosphere of radius @a radius whose
/// vertices are projected onto F = 0 by Newton steps; normals the outward gradient direction.
TriangleMesh sphereMeshOnSurface(const Field& field, double radius, int levels)
{
    TriangleMesh m = unitIcosphere(levels);
    Field::Sampler s = field.sampler();
    m.normals.resize(m.vertices.size());
    for (std::size_t v = 0; v < m.vertices.size(); ++v) {
        Vec3d x = m.vertices[v] * radius, g;
        double F = 0.0;
        for (int it = 0; it < 20; ++it) {
            EXPECT_TRUE(s.sample(x, F, g));
            x -= g * (F / g.lengthSqr());
        }
        EXPECT_TRUE(s.sample(x, F, g));
        EXPECT_LT(std::abs(F), 1e-6);
        m.vertices[v] = x;
        m.normals[v] = g.unitSafe() * field.outsideSign();
    }
    return m;
}

struct SignedError
{
    double mean = 0.0, rms = 0.0;
};

/// Area-weighted mean and RMS of the signed distance F / |grad F| (outside positive) at the
/// centroids of the triangles' 4^k sub-triangles, in voxels.
SignedError signedError(const TriangleMesh& m, const Field& field)
{
    Field::Sampler s = field.sampler();
    double sum = 0.0, sum2 = 0.0, area = 0.0;
    const int n = 8;
    for (const auto& t : m.triangles) {
        const Vec3d &a = m.vertices[t[0]], &b = m.vertices[t[1]], &c = m.vertices[t[2]];
        const double A = 0.5 * (b - a).cross(c - a).length();
        for (int i = 0; i < n; ++i)
            for (int j = 0; i + j < n; ++j) {
                const double u = (i + 1.0 / 3) / n, v = (j + 1.0 / 3) / n;
                double F = 0.0;
                Vec3d g;
                if (!s.sample(a + (b - a) * u + (c - a) * v, F, g)) continue;
                const double d = field.outsideSign() * F / g.length() / field.voxelLength();
                sum += A * d;
                sum2 += A * d * d;
                area += A;
            }
    }
    return {sum / area, std::sqrt(sum2 / area)};
}

Field sphereField()
{
    openvdb::initialize();
    static const Volume volume = makeVolume(samples::sphere(20.0), "sphere");
    return Field(volume, 0.0);
}

/// Two single-triangle sheets over the top of the sphere of radius @a R, one a voxel outside and
/// one a voxel inside, tilted opposite ways (z = R + 1 + s x and z = R - 1 - s x, footprints
/// overlapping over x = 0), all normals up; both triangles face up.
TriangleMesh twoTiltedSheets(double R, double s)
{
    TriangleMesh m;
    for (const Vec3d& p : {Vec3d(-4, -3, 0), Vec3d(4, -3, 0), Vec3d(0, 4, 0)})
        m.vertices.push_back(Vec3d(p.x(), p.y(), R + 1.0 + s * p.x()));
    for (const Vec3d& p : {Vec3d(-4, 3, 0), Vec3d(0, -4, 0), Vec3d(4, 3, 0)})
        m.vertices.push_back(Vec3d(p.x(), p.y(), R - 1.0 - s * p.x()));
    m.triangles = {{0, 1, 2}, {3, 4, 5}};
    m.normals.assign(6, Vec3d(0, 0, 1));
    return m;
}

} // namespace

TEST(SurfaceFit, SphereChordsMoveOutwardAndTheErrorHalves)
{
    const Field field = sphereField();
    const TriangleMesh before = sphereMeshOnSurface(field, 20.0, 3);   // 642 vertices, edge ~3.5
    TriangleMesh after = before;
    const SurfaceFitStats st = fitToSurface(after, field);

    ASSERT_EQ(after.triangles, before.triangles);
    ASSERT_EQ(after.normals, before.normals);
    std::size_t outward = 0;
    for (std::size_t v = 0; v < before.vertices.size(); ++v) {
        const Vec3d d = after.vertices[v] - before.vertices[v];
        const double along = d.dot(before.normals[v]);
        EXPECT_LT((d - before.normals[v] * along).length(), 1e-12);
        if (along > 0.0) ++outward;
    }
    EXPECT_EQ(outward, before.vertices.size()) << "chords of a convex surface lie inside it";
    EXPECT_EQ(st.movedVertices, before.vertices.size());
    EXPECT_EQ(st.clampedMoves, 0u);

    const SignedError e0 = signedError(before, field), e1 = signedError(after, field);
    std::cout << "sphere: signed error mean " << e0.mean << " -> " << e1.mean << ", rms " << e0.rms
              << " -> " << e1.rms << " voxel; offset rms " << st.rmsOffsetVoxels << " max "
              << st.maxOffsetVoxels << "\n";
    EXPECT_LT(e0.mean, -0.05);                           // the chords' sag, h^2/6R at h ~ 3.5
    EXPECT_LT(std::abs(e1.mean), 0.1 * std::abs(e0.mean)); // centred on the surface
    EXPECT_LT(e1.rms, 0.5 * e0.rms);
    // The offsets are a fraction of the sag, not more.
    EXPECT_GT(st.maxOffsetVoxels, 0.0);
    EXPECT_LT(st.maxOffsetVoxels, 2.0 * std::abs(e0.mean) + 0.05);

    // The quality report's surface error (unsigned, at its own sample points) agrees.
    ReportSettings rs;
    rs.coverage = false;
    rs.intersections = false;
    EXPECT_LT(judgeMesh(after, field, rs).surfaceAccuracy.rms,
              0.5 * judgeMesh(before, field, rs).surfaceAccuracy.rms);
}

TEST(SurfaceFit, NoTriangleLosesItsQuality)
{
    // An irregular, coarse mesh (edges ~7 voxels on a radius of 20, vertices jittered by up to a
    // quarter edge): offsets differ from vertex to vertex, which can close angles; none may fall
    // below min(its value before, keepAngleDeg), and no triangle may turn over.
    const Field field = sphereField();
    TriangleMesh m = unitIcosphere(2);
    std::uint32_t h = 12345;
    auto rnd = [&h] { h = h * 1664525u + 1013904223u; return double(h >> 8) / double(1u << 24) - 0.5; };
    for (Vec3d& v : m.vertices) v = (v + Vec3d(rnd(), rnd(), rnd()) * 0.14).unitSafe();
    Field::Sampler s = field.sampler();
    m.normals.resize(m.vertices.size());
    for (std::size_t v = 0; v < m.vertices.size(); ++v) {
        Vec3d x = m.vertices[v] * 20.0, g;
        double F = 0.0;
        for (int it = 0; it < 20; ++it) {
            ASSERT_TRUE(s.sample(x, F, g));
            x -= g * (F / g.lengthSqr());
        }
        m.vertices[v] = x;
        m.normals[v] = g.unitSafe();
    }
    const TriangleMesh before = m;
    const SurfaceFitSettings fs;
    const SurfaceFitStats st = fitToSurface(m, field, fs);
    auto minAngle = [](const TriangleMesh& mesh, const std::array<std::uint32_t, 3>& t) {
        return smallestAngle(mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]) * 180.0 / vpi::kPi;
    };
    std::size_t held = 0;
    for (const auto& t : m.triangles) {
        const double a0 = minAngle(before, t), a1 = minAngle(m, t);
        EXPECT_GE(a1, std::min(a0, fs.keepAngleDeg) - 1e-9);
        if (a1 <= a0) ++held;
        const Vec3d n0 = (before.vertices[t[1]] - before.vertices[t[0]]).cross(before.vertices[t[2]] - before.vertices[t[0]]);
        const Vec3d n1 = (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]);
        EXPECT_GT(n0.dot(n1), 0.0);
    }
    std::cout << "jittered sphere: " << st.movedVertices << " of " << m.vertices.size()
              << " vertices moved, " << st.revertedMoves << " moves taken back, " << held
              << " triangles at or below their angle\n";
    EXPECT_GT(st.revertedMoves, 0u);   // the guard had work to do
    EXPECT_GT(st.movedVertices, m.vertices.size() / 2);
    EXPECT_LT(signedError(m, field).rms, 0.75 * signedError(before, field).rms);
}

TEST(SurfaceFit, MovesThatWouldMakeTrianglesCrossAreTakenBack)
{
    // Two tilted sheets (s = 0.15): apart before the fit (gap 2 - 2 s |x| >= 0.8). The fit takes
    // out each sheet's constant offset in one iteration but only 1/4 of its tilt per iteration,
    // so both land on the surface still tilted opposite ways and would cross along x = 0.
    // The output contract: no two triangles intersect, so the fit must take those moves back.
    const Field field = sphereField();
    const TriangleMesh m = twoTiltedSheets(20.0, 0.15);
    ASSERT_GT(((m.vertices[1] - m.vertices[0]).cross(m.vertices[2] - m.vertices[0])).z(), 0.0);
    ASSERT_GT(((m.vertices[4] - m.vertices[3]).cross(m.vertices[5] - m.vertices[3])).z(), 0.0);
    ASSERT_TRUE(findSelfIntersections(m).empty());

    TriangleMesh fitted = m;
    const SurfaceFitStats st = fitToSurface(fitted, field);
    EXPECT_TRUE(findSelfIntersections(fitted).empty()) << "the fit made the sheets cross";
    EXPECT_GT(st.crossingPairs, 0u);        // without the guard the sheets would cross
    EXPECT_EQ(st.crossingReverts, 6u);      // both triangles went back to their particles
    EXPECT_EQ(fitted.vertices, m.vertices);
}

TEST(SurfaceFit, PairsThatCrossedBeforeTheFitAreNotBlamed)
{
    // The same two sheets, tilted so steeply that they already cross (along x = -2): the fit is not
    // the cause, so it neither takes moves back for them nor counts them.
    const Field field = sphereField();
    const TriangleMesh m = twoTiltedSheets(20.0, 0.5);
    ASSERT_EQ(findSelfIntersections(m).size(), 1u);
    TriangleMesh fitted = m;
    const SurfaceFitStats st = fitToSurface(fitted, field);
    EXPECT_EQ(st.crossingPairs, 0u);
    EXPECT_EQ(st.crossingReverts, 0u);
    EXPECT_GT(st.movedVertices, 0u);
}

TEST(SurfaceFit, ZeroIterationsLeaveTheMeshAlone)
{
    const Field field = sphereField();
    const TriangleMesh before = sphereMeshOnSurface(field, 20.0, 2);
    TriangleMesh after = before;
    SurfaceFitSettings s;
    s.iterations = 0;
    const SurfaceFitStats st = fitToSurface(after, field, s);
    EXPECT_EQ(after.vertices, before.vertices);
    EXPECT_EQ(st.movedVertices, 0u);
}

TEST(SurfaceFit, MovesAreLimitedByTheShortestEdge)
{
    const Field field = sphereField();
    TriangleMesh m = sphereMeshOnSurface(field, 20.0, 2);   // edge ~7: sag ~0.4 voxel
    const TriangleMesh before = m;
    SurfaceFitSettings s;
    s.maxOffset = 0.01;                                      // 0.07 voxel: below the sag
    const SurfaceFitStats st = fitToSurface(m, field, s);
    EXPECT_GT(st.clampedMoves, 0u);
    for (std::size_t v = 0; v < m.vertices.size(); ++v) {
        double shortest = 1e30;
        for (const auto& t : m.triangles)
            for (int i = 0; i < 3; ++i)
                if (t[i] == v)
                    for (int k = 1; k < 3; ++k)
                        shortest = std::min(shortest,
                                            (before.vertices[t[(i + k) % 3]] - before.vertices[v]).length());
        EXPECT_LE((m.vertices[v] - before.vertices[v]).length(), s.maxOffset * shortest * (1 + 1e-12));
    }
}

TEST(SurfaceFit, SameResultAtAnyThreadCount)
{
    const Field field = sphereField();
    const TriangleMesh start = sphereMeshOnSurface(field, 20.0, 4);   // 2562 vertices
    TriangleMesh one = start, two = start;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        fitToSurface(one, field);
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        fitToSurface(two, field);
    }
    ASSERT_EQ(one.vertices.size(), two.vertices.size());
    EXPECT_EQ(0, std::memcmp(one.vertices.data(), two.vertices.data(),
                             one.vertices.size() * sizeof(Vec3d)));
}

TEST(SurfaceFit, FogVolumeVerticesStayInTheDomain)
{
    // The hyperboloid's sheets run into the faces of the data: a boundary vertex moved along its
    // normal may leave the box, which the fit must not do.
    openvdb::initialize();
    const Volume volume = makeVolume(samples::hyperboloid(), "hyperboloid");
    ExtractSettings es;
    es.isovalue = samples::kHyperboloidIso;
    es.surfaceFit.iterations = 0;
    ExtractResult r = extractIsosurface(volume, es);
    const Field& field = *r.field;
    TriangleMesh fitted = r.mesh;
    const SurfaceFitStats st = fitToSurface(fitted, field);
    Field::Sampler s = field.sampler();
    std::size_t outside = 0;
    for (const Vec3d& x : fitted.vertices)
        if (!s.inDomain(x)) ++outside;
    EXPECT_EQ(outside, 0u);
    EXPECT_GT(st.movedVertices, fitted.vertices.size() / 2);
    ReportSettings rs;
    rs.coverage = false;
    rs.intersections = false;
    EXPECT_LT(judgeMesh(fitted, field, rs).surfaceAccuracy.rms,
              0.75 * judgeMesh(r.mesh, field, rs).surfaceAccuracy.rms);
}

TEST(SurfaceFit, RefusesBadSettingsAndInputs)
{
    const Field field = sphereField();
    TriangleMesh m = sphereMeshOnSurface(field, 20.0, 1);
    auto expectSettings = [&](SurfaceFitSettings s, const char* word) {
        try {
            fitToSurface(m, field, s);
            ADD_FAILURE() << "accepted " << word;
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), Error::Kind::InvalidSetting);
            EXPECT_NE(std::string(e.what()).find(word), std::string::npos) << e.what();
        }
    };
    SurfaceFitSettings s;
    s.iterations = -1;
    expectSettings(s, "iterations");
    s = {};
    s.maxOffset = 0.0;
    expectSettings(s, "maxOffset");
    s.maxOffset = 0.6;
    expectSettings(s, "maxOffset");
    s = {};
    s.keepAngleDeg = 60.0;
    expectSettings(s, "keepAngleDeg");

    TriangleMesh noNormals = m;
    noNormals.normals.clear();
    EXPECT_THROW(fitToSurface(noNormals, field), Error);
    TriangleMesh badIndex = m;
    badIndex.triangles[0][1] = std::uint32_t(m.vertices.size());
    EXPECT_THROW(fitToSurface(badIndex, field), Error);
}
