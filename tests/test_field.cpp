// The field F = G - s: exact on linear data under any linear transform, a sphere's gradient
// within tolerance, and the domain rules for fog volumes (dense ones whose surface runs into the
// data's edge, sparse ones whose inactive outside is known) and level sets.
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/geometry.h"

#include <openvdb/math/Maps.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/LevelSetUtil.h>

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>
#include <vector>

namespace {

using openvdb::Vec3d;

/// A dense fog volume over index box [0,n)^3 holding v(world) = a.x + d exactly at the samples.
vpi::Volume linearVolume(openvdb::math::Transform::Ptr xform, const Vec3d& a, double d, int n = 8)
{
    auto g = openvdb::FloatGrid::create(0.f);
    g->setTransform(xform);
    g->setGridClass(openvdb::GRID_FOG_VOLUME);
    auto acc = g->getAccessor();
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
            for (int k = 0; k < n; ++k) {
                const Vec3d w = xform->indexToWorld(openvdb::Coord(i, j, k));
                acc.setValueOn(openvdb::Coord(i, j, k), float(a.dot(w) + d));
            }
    return vpi::makeVolume(g, "linear");
}

std::vector<openvdb::math::Transform::Ptr> transforms()
{
    using openvdb::math::Transform;
    std::vector<Transform::Ptr> out;
    out.push_back(Transform::createLinearTransform(1.0));
    // Non-uniform voxels with an offset.
    openvdb::Mat4d scaled = openvdb::Mat4d::identity();
    scaled.preScale(Vec3d(0.5, 1.0, 2.0));
    scaled.postTranslate(Vec3d(-1.0, 3.0, 0.5));
    auto t = Transform::createLinearTransform(scaled);
    out.push_back(t);
    // Rotated and sheared (affine).
    openvdb::Mat4d m = openvdb::Mat4d::identity();
    m.preRotate(openvdb::math::Z_AXIS, 0.3);
    m.preRotate(openvdb::math::X_AXIS, -0.7);
    m.preScale(Vec3d(0.7, 1.3, 0.9));
    m.preShear(openvdb::math::X_AXIS, openvdb::math::Y_AXIS, 0.2);
    out.push_back(Transform::createLinearTransform(m));
    return out;
}

TEST(Field, ExactOnLinearDataUnderAnyLinearTransform)
{
    const Vec3d a(0.3, -1.25, 0.8);
    for (const auto& xform : transforms()) {
        const vpi::Volume vol = linearVolume(xform, a, 0.25);
        const vpi::Field field(vol, 0.5);
        auto sampler = field.sampler();
        std::mt19937 rng(7);
        std::uniform_real_distribution<double> u(0.0, 7.0);
        for (int n = 0; n < 200; ++n) {
            const Vec3d ijk(u(rng), u(rng), u(rng));
            const Vec3d w = xform->indexToWorld(ijk);
            double F;
            Vec3d g;
            ASSERT_TRUE(sampler.sample(w, F, g)) << ijk;
            const double scale = 1.0 + std::abs(a.dot(w));
            EXPECT_NEAR(F, a.dot(w) + 0.25 - 0.5, 2e-6 * scale);
            // Central differences, and one-sided ones at the box faces, are exact on linear data.
            EXPECT_NEAR(g[0], a[0], 2e-5);
            EXPECT_NEAR(g[1], a[1], 2e-5);
            EXPECT_NEAR(g[2], a[2], 2e-5);
        }
    }
}

TEST(Field, FogDomainIsTheActiveCells)
{
    const vpi::Volume vol = linearVolume(openvdb::math::Transform::createLinearTransform(1.0),
                                         Vec3d(1, 0, 0), 0.0, 4);
    const vpi::Field field(vol, 0.5);
    auto s = field.sampler();
    double F;
    EXPECT_TRUE(s.inDomain(Vec3d(0.0, 0.0, 0.0)));
    EXPECT_TRUE(s.inDomain(Vec3d(3.0, 3.0, 3.0)));   // exact upper face: weightless corners unread
    EXPECT_TRUE(s.value(Vec3d(3.0, 1.5, 2.5), F));
    EXPECT_NEAR(F, 2.5, 1e-6);
    EXPECT_FALSE(s.inDomain(Vec3d(3.01, 1.0, 1.0)));
    EXPECT_FALSE(s.inDomain(Vec3d(-0.01, 1.0, 1.0)));
    EXPECT_FALSE(s.value(Vec3d(1.0, 1.0, 3.5), F));
    EXPECT_DOUBLE_EQ(field.outsideSign(), -1.0);
}

TEST(Field, FogDomainEdgeIsTheCroppedShellAndBeyondItIsKnown)
{
    // The box of FogDomainIsTheActiveCells: its surface x = 0.5 runs into the faces y, z = 0, 3
    // (active voxels above s face the background below it), so the box is cropped data and its
    // whole shell (the inactive voxels sharing a cell with an active one, face x = 0 included)
    // is the edge; beyond the shell the data is the background, known.
    const vpi::Volume vol = linearVolume(openvdb::math::Transform::createLinearTransform(1.0),
                                         Vec3d(1, 0, 0), 0.0, 4);
    const vpi::Field field(vol, 0.5);
    EXPECT_TRUE(field.hasEdge());
    const auto edge = field.edgeMask().getConstAccessor();
    for (const openvdb::Coord c : {openvdb::Coord(4, 1, 1), openvdb::Coord(2, 1, -1),
                                   openvdb::Coord(-1, 1, 1), openvdb::Coord(-1, -1, -1),
                                   openvdb::Coord(4, 4, 4), openvdb::Coord(0, 1, -1)})
        EXPECT_TRUE(edge.isValueOn(c)) << c;
    for (const openvdb::Coord c : {openvdb::Coord(1, 1, 1), openvdb::Coord(5, 1, 1),
                                   openvdb::Coord(-2, 1, 1)})
        EXPECT_FALSE(edge.isValueOn(c)) << c;
    EXPECT_EQ(field.edgeMask().tree().activeVoxelCount(), 6u * 6u * 6u - 4u * 4u * 4u);   // all of it
    auto s = field.sampler();
    double F;
    ASSERT_TRUE(s.value(Vec3d(-2.5, 1.0, 1.0), F));
    EXPECT_DOUBLE_EQ(F, -0.5);
    ASSERT_TRUE(s.value(Vec3d(1.5, 1.5, 9.0), F));
    EXPECT_DOUBLE_EQ(F, -0.5);
    EXPECT_FALSE(s.inDomain(Vec3d(-1.5, 1.0, 1.0)));
    EXPECT_TRUE(s.edgeNear(Vec3d(2.0, 1.5, 1.5), 1.0));
    EXPECT_FALSE(s.edgeNear(Vec3d(-6.0, 1.5, 1.5), 1.0));
}

TEST(Field, FogCrossingOnlyAcrossACellDiagonalIsNoCrop)
{
    // A voxel above s whose face and edge neighbours are active (below s) and whose corner
    // neighbours are the inactive outside: the surface runs through the cells towards those
    // corners, as in a fog made from a level set wherever its 0.5 surface meets a cell's
    // diagonal (sdfToFogVolume of the 200-voxel bunny: 4441 such voxels). The outside is the
    // fog's own 0 there, not a crop: no edge, every cell in the domain.
    auto g = openvdb::FloatGrid::create(0.f);
    g->setGridClass(openvdb::GRID_FOG_VOLUME);
    auto acc = g->getAccessor();
    for (int i = -1; i <= 1; ++i)
        for (int j = -1; j <= 1; ++j)
            for (int k = -1; k <= 1; ++k) {
                const int far = std::abs(i) + std::abs(j) + std::abs(k);
                if (far < 3) acc.setValueOn(openvdb::Coord(i, j, k), far == 0 ? 0.9f : 0.3f);
            }
    const vpi::Field field(vpi::makeVolume(g, "corner"), 0.5);
    EXPECT_FALSE(field.hasEdge());
    auto s = field.sampler();
    double F;
    ASSERT_TRUE(s.value(Vec3d(0.5, 0.5, 0.5), F));   // the cell towards the inactive (1, 1, 1)
    EXPECT_NEAR(F, (0.9 + 6 * 0.3 + 0.0) / 8.0 - 0.5, 1e-6);
    // The same voxel with a face neighbour inactive: the surface runs into the inactive
    // background, which is data (a sparse volume's boundary is closed)...
    acc.setValueOff(openvdb::Coord(1, 0, 0), 0.f);
    const vpi::Field closed(vpi::makeVolume(g, "corner"), 0.5);
    EXPECT_FALSE(closed.openBoundary());
    EXPECT_FALSE(closed.hasEdge());
    EXPECT_TRUE(closed.sampler().inDomain(Vec3d(0.5, 0.25, 0.25)));
    // ...unless the user says the data ends there: then it is the edge.
    const vpi::Field cropped(vpi::makeVolume(g, "corner"), 0.5, vpi::Boundary::Open);
    EXPECT_TRUE(cropped.openBoundary());
    EXPECT_TRUE(cropped.hasEdge());
    EXPECT_TRUE(cropped.edgeMask().tree().isValueOn(openvdb::Coord(1, 0, 0)));
    EXPECT_FALSE(cropped.sampler().inDomain(Vec3d(0.5, 0.25, 0.25)));
}

TEST(Field, DenseBlockIsOpenUnlessToldClosed)
{
    // The box of FogDomainIsTheActiveCells fills its bounding box: its data ends at the faces
    // (Auto is open); told closed, the inactive background beyond the faces is data.
    const vpi::Volume vol = linearVolume(openvdb::math::Transform::createLinearTransform(1.0),
                                         Vec3d(1, 0, 0), 0.0, 4);
    ASSERT_TRUE(vol.dense);
    EXPECT_TRUE(vpi::Field(vol, 0.5).openBoundary());
    EXPECT_TRUE(vpi::Field(vol, 0.5, vpi::Boundary::Open).hasEdge());
    const vpi::Field closed(vol, 0.5, vpi::Boundary::Closed);
    EXPECT_FALSE(closed.openBoundary());
    EXPECT_FALSE(closed.hasEdge());
    auto s = closed.sampler();
    double F;
    ASSERT_TRUE(s.value(Vec3d(3.5, 1.0, 1.0), F));   // half way to the background 0
    EXPECT_NEAR(F, 0.5 * 3.0 - 0.5, 1e-6);
}

TEST(Field, BinaryMaskIsClosedAndItsGradientCrossesTheJump)
{
    // Inside 255 and active, outside inactive at the background 0 (an occupancy mask): the
    // 127.5 surface lies half way between the last active voxel and the first inactive one, the
    // domain is everywhere, and the gradient there points inwards along the jump.
    auto g = openvdb::FloatGrid::create(0.f);
    g->setGridClass(openvdb::GRID_FOG_VOLUME);
    g->tree().fill(openvdb::CoordBBox(openvdb::Coord(-5), openvdb::Coord(5)), 255.f, true);
    g->tree().voxelizeActiveTiles();
    g->tree().setValueOff(openvdb::Coord(-5), 0.f);   // not a dense block
    const vpi::Volume vol = vpi::makeVolume(g, "mask");
    ASSERT_FALSE(vol.dense);
    const vpi::Field field(vol, 127.5);
    EXPECT_FALSE(field.openBoundary());
    EXPECT_FALSE(field.hasEdge());
    auto s = field.sampler();
    double F;
    Vec3d grad;
    ASSERT_TRUE(s.sample(Vec3d(5.5, 0.0, 0.0), F, grad));
    EXPECT_NEAR(F, 0.0, 1e-9);
    EXPECT_NEAR(grad[0], -127.5, 1e-3);   // central differences at x = 5 and x = 6
    EXPECT_NEAR(grad[1], 0.0, 1e-3);
    EXPECT_NEAR(grad[2], 0.0, 1e-3);
    EXPECT_DOUBLE_EQ(field.outsideSign(), -1.0);
}

TEST(Field, InvertSwapsTheOutside)
{
    auto ls = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(5.f, openvdb::Vec3f(0.f), 1.f);
    vpi::GridInterpretation inverted;
    inverted.invert = true;
    EXPECT_DOUBLE_EQ(vpi::Field(vpi::makeVolume(ls, "ls"), 0.0).outsideSign(), 1.0);
    EXPECT_DOUBLE_EQ(vpi::Field(vpi::makeVolume(ls, "ls", inverted), 0.0).outsideSign(), -1.0);
    auto fog = ls->deepCopy();
    openvdb::tools::sdfToFogVolume(*fog);
    EXPECT_DOUBLE_EQ(vpi::Field(vpi::makeVolume(fog, "fog", inverted), 0.5).outsideSign(), 1.0);
}

TEST(Field, SparseFogDomainIsEverywhereWithTheGradientAcrossItsEdge)
{
    // OpenVDB's fog from a level set: the inside of a sphere of 10 voxels active (1 at 3 voxels
    // in, falling linearly to 0 at the surface), the outside inactive at the background 0. Its
    // 0.5 surface lies 1.5 voxels inside the active edge and never meets it: no edge, every
    // point in the domain, and the gradient in the cells across the active edge (corners
    // inactive) still points inwards, not pulled to 0.
    const double radius = 10.0;
    auto fog = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(float(radius), openvdb::Vec3f(0.f), 1.f, 3.f);
    openvdb::tools::sdfToFogVolume(*fog);
    const vpi::Field field(vpi::makeVolume(fog, "density"), 0.5);
    EXPECT_FALSE(field.hasEdge());
    EXPECT_TRUE(field.edgeMask().tree().empty());
    auto s = field.sampler();
    std::mt19937 rng(3);
    std::normal_distribution<double> nd;
    int checked = 0;
    double worstDeg = 0.0, weakest = 1.0;
    for (int n = 0; n < 500; ++n) {
        Vec3d dir(nd(rng), nd(rng), nd(rng));
        dir.normalize();
        for (double r : {radius - 1.5, radius - 0.5, radius + 0.4, 2.0 * radius}) {
            const Vec3d x = dir * r;
            double F;
            Vec3d g;
            ASSERT_TRUE(s.sample(x, F, g)) << x;
            if (r > radius + 1.0) {
                EXPECT_DOUBLE_EQ(F, -0.5);   // the background, known
                EXPECT_EQ(g, Vec3d(0.0));
                continue;
            }
            if (r < radius - 1.0) EXPECT_LT(std::abs(F), 0.05) << x;   // on the surface
            else EXPECT_LT(F, -0.25) << x;                               // outside it
            // F rises inwards, in the ramp and across the active edge.
            worstDeg = std::max(worstDeg, std::acos(std::min(1.0, -g.dot(dir) / g.length())) * 180.0 / vpi::kPi);
            weakest = std::min(weakest, g.length());
            ++checked;
        }
    }
    std::cout << "  worst angle to the inward radius " << worstDeg << " deg, weakest |grad F| "
              << weakest << " per voxel\n";
    // Stated tolerances: the ramp is 1/3 per voxel; across the active edge the corners' central
    // differences see the background's clamp (0 beyond the surface).
    EXPECT_LT(worstDeg, 45.0);
    EXPECT_GT(weakest, 0.01);
    EXPECT_EQ(checked, 3 * 500);
}

TEST(Field, SphereGradientIsTheUnitRadialDirection)
{
    const double radius = 20.0, voxel = 0.5;
    auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(float(radius), openvdb::Vec3f(1.f, 2.f, 3.f), float(voxel));
    const vpi::Volume vol = vpi::makeVolume(g, "sphere");
    const vpi::Field field(vol, 0.0);
    EXPECT_DOUBLE_EQ(field.outsideSign(), 1.0);
    EXPECT_DOUBLE_EQ(field.voxelLength(), voxel);
    auto s = field.sampler();
    std::mt19937 rng(3);
    std::normal_distribution<double> nd;
    double worstAngle = 0.0, worstLen = 0.0, worstF = 0.0;
    for (int n = 0; n < 500; ++n) {
        Vec3d dir(nd(rng), nd(rng), nd(rng));
        dir.normalize();
        const Vec3d p = Vec3d(1, 2, 3) + dir * radius;
        double F;
        Vec3d grad;
        ASSERT_TRUE(s.sample(p, F, grad));
        worstF = std::max(worstF, std::abs(F) / voxel);
        worstLen = std::max(worstLen, std::abs(grad.length() - 1.0));
        worstAngle = std::max(worstAngle, std::acos(std::min(1.0, grad.unitSafe().dot(dir))));
    }
    // Stated tolerances: a narrow-band SDF of a sphere of 40 voxels' radius, second-order
    // differences, trilinear interpolation.
    EXPECT_LT(worstAngle * 180.0 / vpi::kPi, 0.5);
    EXPECT_LT(worstLen, 0.01);
    EXPECT_LT(worstF, 0.02);   // voxels
    // A level set's domain is everywhere: the background carries the sign.
    double F;
    EXPECT_TRUE(s.value(Vec3d(500, 0, 0), F));
    EXPECT_GT(F, 0.0);
}

/// The sampler's contract without its cache: trilinear interpolation read corner by corner
/// through fresh accessors, as the sampler did before it cached cells and leaves.
bool referenceSample(const vpi::Field& field, const Vec3d& xyz, double& F, Vec3d& grad)
{
    auto values = field.grid().getConstAccessor();
    const Vec3d p = field.transform().worldToIndex(xyz);
    const openvdb::Coord i0(int(std::floor(p[0])), int(std::floor(p[1])), int(std::floor(p[2])));
    const double t[3] = {p[0] - i0[0], p[1] - i0[1], p[2] - i0[2]};
    double value = 0.0;
    Vec3d g(0.0);
    for (int corner = 0; corner < 8; ++corner) {
        const int dx = corner & 1, dy = (corner >> 1) & 1, dz = (corner >> 2) & 1;
        const double w = (dx ? t[0] : 1.0 - t[0]) * (dy ? t[1] : 1.0 - t[1]) * (dz ? t[2] : 1.0 - t[2]);
        if (w == 0.0) continue;
        const openvdb::Coord c = i0.offsetBy(dx, dy, dz);
        // The domain (field.h): no weighted corner is an edge voxel of a fog volume.
        if (field.edgeMask().tree().isValueOn(c)) return false;
        const float v = values.getValue(c);
        value += w * v;
        g += w * Vec3d(field.storedGradient(c));
    }
    F = value - field.isovalue();
    grad = g;
    return true;
}

/// Positions that revisit cells and leaves the way particles do: a random walk with steps from
/// a hundredth of a voxel to several voxels, so that consecutive queries fall in the same cell,
/// a neighbouring cell, across an 8^3 leaf face, or far away.
std::vector<Vec3d> walk(const Vec3d& start, double voxel, int n, unsigned seed, double reach = 30.0)
{
    std::mt19937 rng(seed);
    std::normal_distribution<double> nd;
    std::uniform_int_distribution<int> scale(0, 3);
    const double steps[4] = {0.01, 0.3, 1.5, 6.0};
    std::vector<Vec3d> out;
    Vec3d p = start;
    for (int k = 0; k < n; ++k) {
        out.push_back(p);
        const double h = steps[scale(rng)] * voxel;
        p += Vec3d(nd(rng), nd(rng), nd(rng)) * h;
        if ((p - start).length() > reach * voxel) p = start;
    }
    // Exact sample positions and leaf faces (weightless corners, cells straddling leaves).
    for (int k = -9; k <= 9; ++k) out.push_back(start + Vec3d(k, 0.5 * k, 7.0) * voxel);
    return out;
}

void expectSameAsReference(const vpi::Field& field, const std::vector<Vec3d>& points)
{
    auto s = field.sampler();
    int inside = 0;
    for (const Vec3d& x : points) {
        double F = 0.0, Fr = 0.0, Fv = 0.0;
        Vec3d g(0.0), gr(0.0);
        const bool ok = s.sample(x, F, g);
        ASSERT_EQ(ok, referenceSample(field, x, Fr, gr)) << x;
        // Mixing value-only queries in must not disturb the cached gradients.
        ASSERT_EQ(s.value(x + Vec3d(0.25 * field.voxelLength()), Fv),
                  s.inDomain(x + Vec3d(0.25 * field.voxelLength())));
        if (!ok) continue;
        ++inside;
        // Bit for bit: the cache changes where the numbers come from, not the arithmetic.
        EXPECT_EQ(F, Fr) << x;
        EXPECT_EQ(g, gr) << x;
        double F2;
        ASSERT_TRUE(s.value(x, F2));
        EXPECT_EQ(F2, Fr) << x;
    }
    EXPECT_GT(inside, int(points.size()) / 5);   // the comparison is not vacuous
}

TEST(Field, CachedSamplerEqualsUncachedEvaluation)
{
    // A level set (leaves of the narrow band, tiles and background beyond it) under a scale +
    // translate map.
    auto ls = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(6.f, openvdb::Vec3f(0.3f, -0.2f, 0.1f), 0.25f, 3.f);
    ls->transform().postTranslate(Vec3d(0.05, -0.1, 0.2));
    const vpi::Field lsField(vpi::makeVolume(ls, "sphere"), 0.0);
    expectSameAsReference(lsField, walk(Vec3d(6.0, 0.0, 0.0), 0.25, 4000, 11));

    // A fog volume spanning several leaves, with holes (inactive voxels) and an active tile,
    // under each kind of map (generic affine included).
    for (const auto& xform : transforms()) {
        auto fog = openvdb::FloatGrid::create(0.f);
        fog->setTransform(xform);
        fog->setGridClass(openvdb::GRID_FOG_VOLUME);
        auto acc = fog->getAccessor();
        std::mt19937 rng(5);
        std::uniform_real_distribution<float> u(0.f, 1.f);
        for (int i = -10; i < 14; ++i)
            for (int j = -10; j < 14; ++j)
                for (int k = -10; k < 14; ++k)
                    if (u(rng) > 0.03f) acc.setValueOn(openvdb::Coord(i, j, k), u(rng));
        fog->tree().addTile(1, openvdb::Coord(16, 0, 0), 0.75f, true);   // 8^3 active tile
        const vpi::Field fogField(vpi::makeVolume(fog, "fog"), 0.5);
        expectSameAsReference(fogField, walk(xform->indexToWorld(Vec3d(7.5, 2.0, 3.0)),
                                             xform->voxelSize()[0], 4000, 13, 12.0));
        expectSameAsReference(fogField, walk(xform->indexToWorld(Vec3d(17.0, 3.0, 4.0)),
                                             xform->voxelSize()[0], 1000, 17, 5.0));
    }
}

TEST(Field, RefusesNonFiniteIsovalue)
{
    const vpi::Volume vol = linearVolume(openvdb::math::Transform::createLinearTransform(1.0),
                                         Vec3d(1, 0, 0), 0.0, 4);
    EXPECT_THROW(vpi::Field(vol, std::nan("")), vpi::Error);
}

/// A level set sphere of radius 5 voxels, background 3.
vpi::Volume ball()
{
    using openvdb::tools::createLevelSetSphere;
    return vpi::makeVolume(createLevelSetSphere<openvdb::FloatGrid>(5.f, openvdb::Vec3f(0.f), 1.f),
                           "ball");
}

TEST(Field, RefusesTheEndOfALevelSetsBandAsIsovalue)
{
    try {
        EXPECT_THROW(vpi::Field(ball(), -3.0), vpi::Error);
        vpi::Field(ball(), 3.0);
        FAIL() << "no error";
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidInput);
        EXPECT_STREQ(e.what(), "level set 'ball' has no isosurface at ExtractSettings::isovalue 3: that "
                               "is the end of its narrow band, the value of its inactive voxels");
    }
}

TEST(Field, PositionsBeyondTheIndexRangeAreOutsideEveryDomain)
{
    // A level set's domain is everywhere the index coordinates fit (+-2^30): beyond, and at NaN,
    // every sampler call is false (a runaway step must not become a cell of overflowed ints).
    const vpi::Field field(ball(), 0.0);
    vpi::Field::Sampler s = field.sampler();
    double F = 0.0;
    Vec3d grad(0.0);
    EXPECT_TRUE(s.sample(Vec3d(1e9, 0, 0), F, grad));
    EXPECT_TRUE(s.inDomain(Vec3d(0, -1e9, 0)));
    for (const Vec3d& far : {Vec3d(1e300, 0, 0), Vec3d(0, -3e9, 0), Vec3d(0, 0, std::nan(""))}) {
        EXPECT_FALSE(s.sample(far, F, grad)) << far;
        EXPECT_FALSE(s.value(far, F)) << far;
        EXPECT_FALSE(s.gradient(far, grad)) << far;
        EXPECT_FALSE(s.inDomain(far)) << far;
        EXPECT_TRUE(s.edgeNear(far, 1.0)) << far;
    }
}

} // namespace
