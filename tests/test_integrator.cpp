// Motion (paper, section 5): the velocity equation and the Cash-Karp step, including the
// domain boundary of a fog volume.
#include "particles/integrator.h"

#include "samples/samples.h"

#include <gtest/gtest.h>

#include <cmath>

namespace {

using openvdb::Vec3d;

TEST(Integrator, VelocityIsTangentialPlusFeedback)
{
    const Vec3d g(0, 0, 2), P(1, 2, 3);
    // F = 0: the normal component of P is removed.
    const Vec3d v0 = vpi::detail::surfaceVelocity(P, 0.0, g, 5.0);
    EXPECT_NEAR(v0[2], 0.0, 1e-15);
    EXPECT_NEAR(v0[0], 1.0, 1e-15);
    EXPECT_NEAR(v0[1], 2.0, 1e-15);
    // F != 0: pulled back along -phi F g / |g|^2.
    const Vec3d v1 = vpi::detail::surfaceVelocity(Vec3d(0.0), 0.5, g, 3.0);
    EXPECT_NEAR(v1[2], -3.0 * 0.5 * 2.0 / 4.0, 1e-15);
    EXPECT_EQ(vpi::detail::surfaceVelocity(P, 1.0, Vec3d(0.0), 1.0), Vec3d(0.0));
}

TEST(Integrator, ConvergesToTheSurfaceAndRespectsTolerance)
{
    vpi::initialize();
    const vpi::Volume vol = vpi::makeVolume(vpi::samples::sphere(10.0), "sphere");
    const vpi::Field field(vol, 0.0);
    auto sampler = field.sampler();
    vpi::detail::StepRequest req;
    req.position = Vec3d(10.6, 0.0, 0.0);   // 0.6 voxel outside
    req.phi = 2.0;
    req.step = 0.1;
    req.tolerance = 1e-4;
    req.maxDisplacement = 1.0;
    double F0;
    ASSERT_TRUE(sampler.value(req.position, F0));
    for (int k = 0; k < 40; ++k) {
        const vpi::detail::StepResult r = vpi::detail::cashKarpStep(sampler, req);
        ASSERT_TRUE(r.valid);
        if (r.accepted) {
            EXPECT_LE((r.position - req.position).length(), req.maxDisplacement);
        }
        req.position = r.position;
        req.step = r.nextStep;
    }
    double F1;
    ASSERT_TRUE(sampler.value(req.position, F1));
    EXPECT_LT(std::abs(F1), 1e-3);
    EXPECT_GT(std::abs(F0), 0.5);
    EXPECT_NEAR(req.position[1], 0.0, 1e-9);   // no tangential force, no tangential motion
}

TEST(Integrator, DisplacementCapIsHonoured)
{
    vpi::initialize();
    const vpi::Volume vol = vpi::makeVolume(vpi::samples::sphere(10.0), "sphere");
    const vpi::Field field(vol, 0.0);
    auto sampler = field.sampler();
    vpi::detail::StepRequest req;
    req.position = Vec3d(10.0, 0.0, 0.0);
    req.force = Vec3d(0.0, 50.0, 0.0);   // a huge tangential push
    req.step = 1.0;
    req.maxDisplacement = 0.3;
    const vpi::detail::StepResult r = vpi::detail::cashKarpStep(sampler, req);
    ASSERT_TRUE(r.accepted);
    EXPECT_LE((r.position - req.position).length(), 0.3 + 1e-12);
    EXPECT_GT(r.position[1], 0.1);
}

TEST(Integrator, BoundaryComponentsAreZeroed)
{
    vpi::initialize();
    // The hyperboloid is a dense fog volume over [-1,1]^3: push a particle out through x = 1.
    const vpi::Volume vol = vpi::makeVolume(vpi::samples::hyperboloid(), "hyperboloid");
    const vpi::Field field(vol, vpi::samples::kHyperboloidIso);
    auto sampler = field.sampler();
    vpi::detail::StepRequest req;
    req.position = Vec3d(0.99, 0.0, std::sqrt(0.99 * 0.99 + vpi::samples::kHyperboloidIso));
    req.force = Vec3d(1.0, 0.2, 0.0);
    req.phi = 1.0;
    req.step = 0.5;
    req.tolerance = 1e-3;
    req.maxDisplacement = 0.5;
    bool boundary = false;
    for (int k = 0; k < 10; ++k) {
        const vpi::detail::StepResult r = vpi::detail::cashKarpStep(sampler, req);
        ASSERT_TRUE(r.valid);
        ASSERT_TRUE(sampler.inDomain(r.position));
        boundary = boundary || r.onBoundary;
        req.position = r.position;
        req.step = r.nextStep;
    }
    EXPECT_TRUE(boundary);
    EXPECT_LE(req.position[0], 1.0 + 1e-9);
    EXPECT_GT(req.position[1], 0.01);    // the tangential push still slides it along the face
    // ... and the blocked component did not stop the normal correction: it stays on the surface.
    double F = 0.0;
    Vec3d g(0.0);
    ASSERT_TRUE(sampler.sample(req.position, F, g));
    EXPECT_LT(std::abs(F) / g.length(), 1e-3);
}

void expectSameStep(const vpi::detail::StepResult& a, const vpi::detail::StepResult& b)
{
    EXPECT_EQ(a.position, b.position);
    EXPECT_EQ(a.F, b.F);
    EXPECT_EQ(a.gradient, b.gradient);
    EXPECT_EQ(a.stepUsed, b.stepUsed);
    EXPECT_EQ(a.nextStep, b.nextStep);
    EXPECT_EQ(a.speed, b.speed);
    EXPECT_EQ(a.rejected, b.rejected);
    EXPECT_EQ(a.accepted, b.accepted);
    EXPECT_EQ(a.onBoundary, b.onBoundary);
    EXPECT_EQ(a.valid, b.valid);
}

TEST(Integrator, KnownStartSampleGivesTheSameStep)
{
    // On a level set and on a fog volume's boundary, with rejected trials (a large first step
    // and a tight tolerance): passing F and grad F at the start changes nothing.
    vpi::initialize();
    const vpi::Volume sphere = vpi::makeVolume(vpi::samples::sphere(10.0), "sphere");
    const vpi::Volume fog = vpi::makeVolume(vpi::samples::hyperboloid(), "hyperboloid");
    const vpi::Field fields[2] = {vpi::Field(sphere, 0.0), vpi::Field(fog, vpi::samples::kHyperboloidIso)};
    const Vec3d starts[2] = {Vec3d(10.4, 1.0, -0.5),
                             Vec3d(0.99, 0.0, std::sqrt(0.99 * 0.99 + vpi::samples::kHyperboloidIso))};
    const Vec3d forces[2] = {Vec3d(0.0, 3.0, 1.0), Vec3d(1.0, 0.2, 0.0)};
    for (int f = 0; f < 2; ++f) {
        auto plain = fields[f].sampler();
        auto known = fields[f].sampler();
        vpi::detail::StepRequest req;
        req.position = starts[f];
        req.force = forces[f];
        req.phi = 1.0;
        req.step = 1.0;
        req.tolerance = f == 0 ? 1e-5 : 1e-9;   // world units: the fog volume spans [-1,1]^3
        req.maxDisplacement = 0.5;
        int rejected = 0;
        for (int k = 0; k < 12; ++k) {
            const vpi::detail::StepResult a = vpi::detail::cashKarpStep(plain, req);
            vpi::detail::StepRequest reqKnown = req;
            reqKnown.startKnown = true;
            ASSERT_TRUE(known.sample(req.position, reqKnown.startF, reqKnown.startGradient));
            const vpi::detail::StepResult b = vpi::detail::cashKarpStep(known, reqKnown);
            expectSameStep(a, b);
            ASSERT_TRUE(a.valid);
            rejected += a.rejected;
            req.position = a.position;
            req.step = a.nextStep;
        }
        EXPECT_GT(rejected, 0) << "field " << f << ": no trial was rejected, the test is too easy";
    }
}

} // namespace
