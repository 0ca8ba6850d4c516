// Curvature estimate (paper, section 4) on spheres of known radius and on a plane.

#include "particles/curvature.h"
#include "vdb_particle_iso/geometry.h"

#include "samples/samples.h"

#include <gtest/gtest.h>
#include <openvdb/tools/LevelSetPlatonic.h>

#include <cmath>

namespace {

using openvdb::Vec3d;

TEST(Curvature, FormulaFromAngle)
{
    // r = eps / |tan theta| + e, c = ln r - 1
    const vpi::detail::CurvatureEstimate a = vpi::detail::curvatureFromAngle(0.1, 2.0, 1000.0);
    EXPECT_NEAR(a.r, 2.0 / std::tan(0.1) + vpi::kE, 1e-12);
    EXPECT_NEAR(a.c, std::log(2.0 / std::tan(0.1) + vpi::kE) - 1.0, 1e-12);
    // flat: capped at rMax
    EXPECT_NEAR(vpi::detail::curvatureFromAngle(0.0, 2.0, 50.0).r, 50.0 + vpi::kE, 1e-12);
    // a fold sharper than 90 degrees: the smallest sphere, c = 0
    EXPECT_NEAR(vpi::detail::curvatureFromAngle(2.0, 2.0, 50.0).c, 0.0, 1e-12);
    // monotone: more bending, smaller radius
    EXPECT_GT(vpi::detail::curvatureFromAngle(0.05, 2.0, 1e3).c, vpi::detail::curvatureFromAngle(0.2, 2.0, 1e3).c);
}

/// estimateCurvature at @a p with the particle system's arguments (epsilon 2 voxels, voxel 1,
/// rMax 1000, probes from @a reach voxels, the level-set gradient floor of half |grad F|, the
/// value test when @a valueTest); false
/// when the field cannot be sampled at @a p.
bool estimateAt(vpi::Field::Sampler& sampler, const Vec3d& p, double reach,
                vpi::detail::CurvatureEstimate& out, bool valueTest = false)
{
    double F;
    Vec3d g;
    if (!sampler.sample(p, F, g)) return false;
    out = vpi::detail::estimateCurvature(sampler, p, g / g.length(), 2.0, 1.0, 1000.0, reach,
                                 0.5 * g.length(), valueTest);
    return true;
}

TEST(Curvature, SphereRadiusRecovered)
{
    vpi::initialize();
    for (double R : {8.0, 16.0, 32.0}) {
        const vpi::Volume vol = vpi::makeVolume(vpi::samples::sphere(R, 1.0, 3.0), "sphere");
        const vpi::Field field(vol, 0.0);
        auto sampler = field.sampler();
        const Vec3d dirs[] = {Vec3d(1, 0, 0), Vec3d(0.3, 0.5, -0.8), Vec3d(-0.6, 0.6, 0.5)};
        for (Vec3d d : dirs) {
            d.normalize();
            vpi::detail::CurvatureEstimate c;
            ASSERT_TRUE(estimateAt(sampler, d * R, 0.0, c));   // at epsilon only
            // r - e is the sphere radius within 15% (trilinear gradients)
            EXPECT_NEAR(c.r - vpi::kE, R, 0.15 * R) << "R = " << R;
            EXPECT_GT(c.c, 0.0);
        }
    }
}

/// The surface point along @a d from the origin (bisection on the sign of F).
Vec3d surfacePoint(vpi::Field::Sampler& sampler, Vec3d d, double far)
{
    d.normalize();
    double lo = 0.0, hi = far;
    for (int i = 0; i < 60; ++i) {
        const double m = 0.5 * (lo + hi);
        double F;
        Vec3d g;
        if (!sampler.sample(d * m, F, g) || F > 0.0) hi = m; else lo = m;
    }
    return d * lo;
}

TEST(Curvature, ReachBeyondTheBandHalvesTheProbes)
{
    // A narrow band of 3 voxels: probes 24 voxels out in the tangent plane of a sphere of radius
    // 16 are 7 voxels off the surface, outside the band; halved to 12 and 6 they are inside.
    vpi::initialize();
    const vpi::Volume vol = vpi::makeVolume(vpi::samples::sphere(16.0, 1.0, 3.0), "sphere");
    const vpi::Field field(vol, 0.0);
    auto sampler = field.sampler();
    const Vec3d p = surfacePoint(sampler, Vec3d(0.3, 0.5, -0.8), 40.0);
    vpi::detail::CurvatureEstimate c;
    ASSERT_TRUE(estimateAt(sampler, p, 24.0, c));
    EXPECT_NEAR(c.r - vpi::kE, 16.0, 0.15 * 16.0);
    // Normals diverge all round (convex along grad F): both extremes positive, about 1/R.
    EXPECT_GT(c.kLow, 0.5 / 16.0);
    EXPECT_LT(c.kHigh, 1.5 / 16.0);
    EXPECT_NEAR(vpi::detail::featureRadius(c, 0.25, 1000.0), 16.0, 0.15 * 16.0);
}

TEST(Curvature, ValueTestLeavesOutProbesPastAUnionsMedialPlane)
{
    // Two spheres of radius 8 with a 0.3-voxel gap: from a point 3.4 voxels from the medial plane
    // (x = 0), probes 4.8 voxels out cross it and land on the other sphere's sheet, where the
    // value still rises but the normal turns the other way: a saddle of radius about 1. With the
    // value test the point sees its own sphere, convex all round, as the point mirrored away
    // from the gap does with or without it.
    vpi::initialize();
    const vpi::Volume vol = vpi::makeVolume(vpi::samples::twoSpheres(8.0, 0.3), "two_spheres");
    const vpi::Field field(vol, 0.0);
    auto sampler = field.sampler();
    const Vec3d centre(-8.15, 0.0, 0.0), d = Vec3d(4.72, -5.98, -2.35).unit();
    const Vec3d nearGap = centre + d * 8.0, away = centre + Vec3d(-d[0], d[1], d[2]) * 8.0;
    vpi::detail::CurvatureEstimate crossed, c, mirrored, mirroredTested;
    ASSERT_TRUE(estimateAt(sampler, nearGap, 4.84, crossed));
    ASSERT_TRUE(estimateAt(sampler, nearGap, 4.84, c, true));
    ASSERT_TRUE(estimateAt(sampler, away, 4.84, mirrored));
    ASSERT_TRUE(estimateAt(sampler, away, 4.84, mirroredTested, true));
    EXPECT_LT(crossed.kLow, 0.0);
    EXPECT_LT(vpi::detail::featureRadius(crossed, 0.15, 1000.0), 2.0);
    EXPECT_GT(c.kLow, 0.0);
    EXPECT_NEAR(vpi::detail::featureRadius(c, 0.15, 1000.0), 8.0, 0.15 * 8.0);
    EXPECT_NEAR(c.r, mirrored.r, 0.05 * mirrored.r);
    EXPECT_EQ(mirroredTested.r, mirrored.r);
}

TEST(Curvature, FeatureRadiusOfASaddleACapAndACrease)
{
    vpi::initialize();
    // The torus's inner equator (R = 12, r = 5: 7 voxels from the axis) is a saddle: the tube
    // bends one way (radius 5), the hole the other (radius 7).
    {
        const vpi::Volume vol = vpi::makeVolume(vpi::samples::torus(12.0, 5.0), "torus");
        const vpi::Field field(vol, 0.0);
        auto sampler = field.sampler();
        vpi::detail::CurvatureEstimate c;
        ASSERT_TRUE(estimateAt(sampler, Vec3d(7.0, 0.0, 0.0), 4.0, c));
        EXPECT_LT(c.kLow, 0.0);
        EXPECT_GT(c.kHigh, 0.0);
        const double f = vpi::detail::featureRadius(c, 0.25, 1000.0);
        EXPECT_GT(f, 3.0);
        EXPECT_LT(f, 7.0);
    }
    // A cube's face beside an edge: sharp across the edge, straight along it; and the middle of
    // a face: flat. Neither is a feature (rMax).
    {
        auto cube =
            openvdb::tools::createLevelSetCube<openvdb::FloatGrid>(30.f, openvdb::Vec3f(0.f), 1.f, 3.f);
        const vpi::Volume vol = vpi::makeVolume(cube, "cube");
        const vpi::Field field(vol, 0.0);
        auto sampler = field.sampler();
        for (const Vec3d& p : {Vec3d(15.0, 13.5, 0.0), Vec3d(15.0, 2.0, 3.0)}) {
            vpi::detail::CurvatureEstimate c;
            ASSERT_TRUE(estimateAt(sampler, p, 8.0, c)) << p;
            EXPECT_EQ(vpi::detail::featureRadius(c, 0.25, 1000.0), 1000.0) << p;
        }
    }
    // Formula cases: no usable probe; a crease; a cap; a saddle.
    vpi::detail::CurvatureEstimate e = vpi::detail::curvatureFromAngle(0.5, 2.0, 1000.0);
    EXPECT_EQ(vpi::detail::featureRadius(e, 0.25, 1000.0), 1000.0);
    e.kLow = 0.01;
    e.kHigh = 0.2;
    EXPECT_EQ(vpi::detail::featureRadius(e, 0.25, 1000.0), 1000.0);
    e.kLow = 0.1;
    EXPECT_NEAR(vpi::detail::featureRadius(e, 0.25, 1000.0), e.r - vpi::kE, 1e-12);
    e.kLow = -0.1;
    EXPECT_NEAR(vpi::detail::featureRadius(e, 0.25, 1000.0), e.r - vpi::kE, 1e-12);
}

TEST(Curvature, TangentFrameIsOrthonormal)
{
    for (Vec3d n : {Vec3d(0, 0, 1), Vec3d(1, 1, 1), Vec3d(-0.2, 0.9, 0.1)}) {
        n.normalize();
        Vec3d u, v;
        vpi::detail::tangentFrame(n, u, v);
        EXPECT_NEAR(u.length(), 1.0, 1e-12);
        EXPECT_NEAR(v.length(), 1.0, 1e-12);
        EXPECT_NEAR(u.dot(n), 0.0, 1e-12);
        EXPECT_NEAR(v.dot(n), 0.0, 1e-12);
        EXPECT_NEAR(u.dot(v), 0.0, 1e-12);
    }
}

} // namespace
