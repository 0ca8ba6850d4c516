// Tests for triangulate.h: the output contract of paper section 6 on particle sets with a web
// (tests/particle_fixtures.h), judged by mesh_analysis.h.
#include "particle_fixtures.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/geometry.h"
#include "vdb_particle_iso/mesh_analysis.h"
#include "vdb_particle_iso/triangulate.h"
#include "vdb_particle_iso/volume.h"

#include "particles/neighbor_web.h"
#include "triangulate/triangulate_internal.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cstring>
#include <iostream>
#include <map>
#include <random>

using namespace vpi;
using vpi::detail::Bins;
namespace fx = vpi::fixtures;
using Vec3d = openvdb::math::Vec3d;

namespace {

struct Expected
{
    std::size_t components;
    std::vector<int> genus;            // per component, any order
    std::vector<std::size_t> loops;    // boundary loops per component, any order
    bool checkQuality = true;
    /// Particles the quality repair may take out of the mesh (TriangulationStats::
    /// removedVertices); no other particle may be left unreferenced.
    std::size_t maxRemoved = 0;
};

/// Asserts every point of the contract; prints the numbers for the report.
void checkContract(const std::string& name, const Particles& P, const TriangleMesh& M,
                   const TriangulationStats& st, const Expected& e)
{
    ASSERT_EQ(M.vertices.size(), P.size());
    ASSERT_EQ(M.normals.size(), P.size());
    for (std::size_t i = 0; i < P.size(); ++i) {
        ASSERT_EQ(M.vertices[i], P.positions[i]);
        ASSERT_EQ(M.normals[i], P.normals[i]);
    }
    const TopologyReport topo = analyzeTopology(M);
    const TriangleQuality q = triangleQuality(M);
    const auto pairs = findSelfIntersections(M, 100);

    // Outward winding, triangle by triangle: the face normal agrees with its particles' normals.
    std::size_t inverted = 0;
    for (const auto& t : M.triangles) {
        const Vec3d a = M.vertices[t[0]], b = M.vertices[t[1]], c = M.vertices[t[2]];
        const Vec3d n = (b - a).cross(c - a);
        if (!(n.dot(M.normals[t[0]] + M.normals[t[1]] + M.normals[t[2]]) > 0.0)) ++inverted;
    }
    // Boundary edges only between onBoundary particles (the volume's faces).
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
    for (const auto& t : M.triangles)
        for (int i = 0; i < 3; ++i) {
            auto a = t[i], b = t[(i + 1) % 3];
            ++edges[{std::min(a, b), std::max(a, b)}];
        }
    std::size_t strayBoundary = 0;
    for (const auto& [ed, count] : edges)
        if (count == 1 && !(P.onBoundary[ed.first] && P.onBoundary[ed.second])) ++strayBoundary;

    std::cout << "[" << name << "] particles " << P.size() << " triangles " << M.triangles.size()
              << " components " << topo.components.size() << " genus";
    for (const auto& c : topo.components) std::cout << " " << c.genus;
    std::cout << " boundaryEdges " << topo.boundaryEdges << " boundaryLoops " << topo.boundaryLoops
              << " nonManifoldE/V " << topo.nonManifoldEdges << "/" << topo.nonManifoldVertices
              << " misoriented " << topo.misorientedEdges << " unreferenced "
              << topo.unreferencedVertices << " selfIntersections " << pairs.size()
              << " | minAngle " << q.minAngleDeg << " p5 " << q.p5MinAngleDeg << " under30 "
              << 100.0 * q.fractionUnder30 << "% under20 " << 100.0 * q.fractionUnder20
              << "% | flips " << st.flips << " removed " << st.removedVertices
              << " | unanimous " << st.unanimous << " majority " << st.majority << " rejected "
              << st.rejected << " holesFilled " << st.holesFilled << " (" << st.holeTriangles
              << " tris) leftOpen " << st.holesLeftOpen << " | stars " << st.secondsStars
              << " s merge " << st.secondsMerge << " s repair " << st.secondsRepair << " s\n";

    EXPECT_EQ(topo.nonManifoldEdges, 0u);
    EXPECT_EQ(topo.nonManifoldVertices, 0u);
    EXPECT_EQ(topo.misorientedEdges, 0u);
    EXPECT_EQ(topo.duplicateTriangles, 0u);
    EXPECT_EQ(topo.degenerateTriangles, 0u);
    EXPECT_EQ(topo.unreferencedVertices, st.removedVertices);
    EXPECT_EQ(st.unreferencedVertices, topo.unreferencedVertices);
    EXPECT_LE(st.removedVertices, e.maxRemoved);
    EXPECT_EQ(inverted, 0u);
    EXPECT_EQ(strayBoundary, 0u);
    EXPECT_EQ(st.holesLeftOpen, 0u);
    EXPECT_TRUE(pairs.empty());

    ASSERT_EQ(topo.components.size(), e.components);
    std::vector<int> genus;
    std::vector<std::size_t> loops;
    for (const auto& c : topo.components) {
        genus.push_back(c.genus);
        loops.push_back(c.boundaryLoops);
        if (c.boundaryLoops == 0) {
            EXPECT_TRUE(c.closed);
            EXPECT_GT(c.signedVolume, 0.0);   // outward
        }
    }
    std::sort(genus.begin(), genus.end());
    std::sort(loops.begin(), loops.end());
    auto eg = e.genus;
    auto el = e.loops;
    std::sort(eg.begin(), eg.end());
    std::sort(el.begin(), el.end());
    EXPECT_EQ(genus, eg);
    EXPECT_EQ(loops, el);
    if (std::all_of(el.begin(), el.end(), [](std::size_t l) { return l == 0; })) {
        EXPECT_TRUE(topo.closedManifold());
        EXPECT_EQ(topo.boundaryEdges, 0u);
    }

    if (e.checkQuality) {
        EXPECT_GE(q.minAngleDeg, 20.0);
        EXPECT_LE(q.fractionUnder30, 0.02);
    }
}

const Particles& cached(const std::string& name)
{
    static std::map<std::string, Particles> cache;
    auto it = cache.find(name);
    if (it != cache.end()) return it->second;
    fx::SampleOptions o;
    fx::Surface s;
    if (name == "sphere") { s = fx::sphere(); o.spacing = 0.1; }
    else if (name == "torus") { s = fx::torus(); o.spacing = 0.08; }
    else if (name == "torusNarrowWeb") { s = fx::torus(); o.spacing = 0.08; o.sigmaFactor = 0.75; }
    else if (name == "twoSpheres") { s = fx::twoSpheres(0.02); o.spacing = 0.1; }
    else if (name == "genus2") { s = fx::genus2(); o.spacing = 0.07; }
    else if (name == "neck") { s = fx::peanut(0.04); o.spacing = 0.045; }
    else if (name == "hyperboloid2") { s = fx::hyperboloidTwoSheets(); o.spacing = 0.08; }
    else if (name == "hyperboloid1") { s = fx::hyperboloidOneSheet(); o.spacing = 0.08; }
    else if (name == "jitteredSphere") { s = fx::sphere(); o.spacing = 0.1; o.jitter = 0.3; }
    else if (name == "heavyJitterTorus") { s = fx::torus(); o.spacing = 0.08; o.jitter = 0.5; o.sigmaFactor = 0.8; }
    else if (name == "adaptiveSphere") {
        // Spacing from 0.05 (z = -1) to 0.15 (z = 1): a curvature-adaptive-like packing.
        s = fx::sphere();
        o.spacing = 0.05;
        o.maxSpacing = 0.15;
        o.spacingAt = [](const Vec3d& x) { return 0.1 + 0.05 * std::clamp(x.z(), -1.0, 1.0); };
    }
    else if (name == "sphereWithGaps") {
        // 10% of the particles removed at random: holes wider than a ring.
        std::mt19937_64 rng(7);
        const Particles& full = cached("sphere");
        std::vector<char> drop(full.size());
        for (auto& d : drop) d = (rng() % 10) == 0;
        return cache.emplace(name, fx::removeParticles(full, [&](std::size_t i) { return drop[i] != 0; }))
            .first->second;
    }
    else if (name == "torusOneSidedWeb") {
        // Every web entry after the sixth dropped with probability 1/2: an asymmetric web.
        Particles P = cached("torus");
        std::mt19937_64 rng(11);
        for (auto& list : P.neighbors) {
            std::vector<std::uint32_t> kept;
            for (std::size_t k = 0; k < list.size(); ++k)
                if (k < 6 || rng() % 2) kept.push_back(list[k]);
            list = kept;
        }
        return cache.emplace(name, P).first->second;
    }
    else throw std::logic_error(name);
    return cache.emplace(name, fx::sample(s, o)).first->second;
}

void run(const std::string& name, const Expected& e, const TriangulationSettings& s = {})
{
    const Particles& P = cached(name);
    TriangulationStats st;
    const TriangleMesh M = triangulate(P, s, &st);
    checkContract(name, P, M, st, e);
}

/// The settings without the quality repair (step 4): steps 1-3 alone.
TriangulationSettings withoutQualityRepair()
{
    TriangulationSettings s;
    s.qualityTargetDeg = 0.0;
    s.removeBelowDeg = 0.0;
    return s;
}

} // namespace

TEST(Triangulate, Sphere) { run("sphere", {1, {0}, {0}}); }
TEST(Triangulate, Torus) { run("torus", {1, {1}, {0}}); }
TEST(Triangulate, TorusNarrowWeb) { run("torusNarrowWeb", {1, {1}, {0}}); }
TEST(Triangulate, TwoSpheresUnderOneVoxelApart) { run("twoSpheres", {2, {0, 0}, {0, 0}}); }
TEST(Triangulate, Genus2) { run("genus2", {1, {2}, {0}}); }
TEST(Triangulate, ThinNeck) { run("neck", {1, {0}, {0}}); }
TEST(Triangulate, HyperboloidTwoSheetsStayOpen) { run("hyperboloid2", {2, {0, 0}, {1, 1}}); }
TEST(Triangulate, HyperboloidOneSheetStaysOpen) { run("hyperboloid1", {1, {0}, {2}}); }

// Badly packed input: the greedy stars disagree a lot; the repair must still close the surface.
// Steps 1-3 alone (the quality repair, which may leave particles out, is tested below).
TEST(Triangulate, JitteredSphereIsStillClosed)
{
    Expected e{1, {0}, {0}};
    e.checkQuality = false;
    run("jitteredSphere", e, withoutQualityRepair());
}

TEST(Triangulate, HeavilyJitteredTorusIsStillClosed)
{
    Expected e{1, {1}, {0}};
    e.checkQuality = false;
    run("heavyJitterTorus", e, withoutQualityRepair());
}

TEST(Triangulate, AdaptiveSpacingSphere) { run("adaptiveSphere", {1, {0}, {0}}); }

TEST(Triangulate, HolesInThePackingAreRepaired)
{
    Expected e{1, {0}, {0}};
    e.checkQuality = false;
    run("sphereWithGaps", e, withoutQualityRepair());
}

TEST(Triangulate, AsymmetricWeb) { run("torusOneSidedWeb", {1, {1}, {0}}); }

// The particle system flags onBoundary only where it clamped a velocity; the field overload
// recognises the volume's faces itself. Half the border particles lose their flag here.
TEST(Triangulate, FieldRecognisesTheVolumesFaces)
{
    const Particles& full = cached("hyperboloid2");
    Particles P = full;
    std::size_t k = 0;
    for (auto& b : P.onBoundary)
        if (b && (k++ % 2)) b = 0;
    // A fog volume G = -f on the fixture's box (inside: G > 0), isovalue 0.
    const fx::Surface surf = fx::hyperboloidTwoSheets();
    const double vox = 0.025;
    auto grid = openvdb::FloatGrid::create(0.0f);
    grid->setTransform(openvdb::math::Transform::createLinearTransform(vox));
    grid->setGridClass(openvdb::GRID_FOG_VOLUME);
    auto acc = grid->getAccessor();
    for (int i = -48; i <= 48; ++i)
        for (int j = -48; j <= 48; ++j)
            for (int l = -40; l <= 40; ++l)
                acc.setValue(openvdb::Coord(i, j, l), float(-surf.f(Vec3d(i * vox, j * vox, l * vox))));
    const Volume volume = makeVolume(grid, "hyperboloid");
    const Field field(volume, 0.0);

    TriangulationStats st;
    const TriangleMesh M = triangulate(P, field, {}, &st);
    checkContract("hyperboloid2+field", full, M, st, {2, {0, 0}, {1, 1}});

    // Without the field nothing is capped either: still two open sheets, one loop each.
    const TriangleMesh M2 = triangulate(P);
    const TopologyReport topo = analyzeTopology(M2);
    ASSERT_EQ(topo.components.size(), 2u);
    for (const auto& c : topo.components) EXPECT_EQ(c.boundaryLoops, 1u);
    EXPECT_EQ(topo.nonManifoldEdges + topo.nonManifoldVertices + topo.misorientedEdges, 0u);
}

TEST(Triangulate, ByteIdenticalForAnyThreadCount)
{
    const Particles& P = cached("genus2");
    TriangulationSettings s;
    s.grainSize = 64;   // many tasks
    std::vector<std::array<std::uint32_t, 3>> one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = triangulate(P, s).triangles;
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = triangulate(P, s).triangles;
    }
    ASSERT_FALSE(one.empty());
    ASSERT_EQ(one.size(), two.size());
    EXPECT_EQ(0, std::memcmp(one.data(), two.data(), one.size() * sizeof(one[0])));
    // The block size is not part of the result either.
    s.grainSize = 1000;
    EXPECT_EQ(triangulate(P, s).triangles, one);
}

TEST(Triangulate, EmptyInputGivesEmptyMesh)
{
    Particles P;
    const TriangleMesh M = triangulate(P);
    EXPECT_TRUE(M.vertices.empty());
    EXPECT_TRUE(M.triangles.empty());
}

TEST(Triangulate, RejectsInconsistentInput)
{
    Particles P = cached("sphere");
    Particles a = P;
    a.normals.pop_back();
    try {
        triangulate(a);
        FAIL() << "no throw";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), Error::Kind::InvalidInput);
    }
    Particles b = P;
    b.neighbors[3].push_back(std::uint32_t(P.size()));
    EXPECT_THROW(triangulate(b), Error);
    Particles c = P;
    c.normals[0] = Vec3d(0.0);
    EXPECT_THROW(triangulate(c), Error);
    TriangulationSettings s;
    s.maxCircumradiusFactor = 0.0;
    try {
        triangulate(P, s);
        FAIL() << "no throw";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), Error::Kind::InvalidSetting);
    }
}

// ---- Step 4: the quality repair ---------------------------------------------------------------

namespace {

/// The sphere packing with one extra particle at 12% of the way from particle @a k to its
/// nearest neighbor (on the sphere): a pair much closer than the rest, which no triangulation
/// keeping both particles can mesh without a sliver.
Particles sphereWithClosePair(std::uint32_t k)
{
    Particles P = cached("sphere");
    const std::uint32_t j = P.neighbors[k].front();   // nearest first
    Vec3d x = P.positions[k] + (P.positions[j] - P.positions[k]) * 0.12;
    x.normalize();   // onto the unit sphere
    P.positions.push_back(x);
    P.normals.push_back(x);
    P.radius.push_back(P.radius[k]);
    P.desiredRadius.push_back(P.desiredRadius[k]);
    P.curvature.push_back(P.curvature[k]);
    P.onBoundary.push_back(0);
    fx::buildWeb(P);
    return P;
}

} // namespace

TEST(Triangulate, QualityRepairMendsACloseParticlePair)
{
    for (std::uint32_t k : {0u, 100u, 500u}) {
        const Particles P = sphereWithClosePair(k);
        // Without the repair the pair gives a sliver (the fixture is what it claims to be).
        const TriangleMesh raw = triangulate(P, withoutQualityRepair());
        EXPECT_LT(triangleQuality(raw).minAngleDeg, 20.0);
        TriangulationStats st;
        const TriangleMesh M = triangulate(P, {}, &st);
        Expected e{1, {0}, {0}};
        e.maxRemoved = 1;   // one of the pair, nothing else
        checkContract("sphereWithClosePair" + std::to_string(k), P, M, st, e);
        EXPECT_EQ(st.removedVertices, 1u);
    }
}

TEST(Triangulate, QualityRepairImprovesBadPackingsAndKeepsTheContract)
{
    struct Case
    {
        const char* name;
        Expected e;
    };
    for (Case c : {Case{"jitteredSphere", {1, {0}, {0}}}, Case{"heavyJitterTorus", {1, {1}, {0}}},
                   Case{"sphereWithGaps", {1, {0}, {0}}}}) {
        const Particles& P = cached(c.name);
        const TriangleQuality before = triangleQuality(triangulate(P, withoutQualityRepair()));
        TriangulationSettings s;
        TriangulationStats st;
        const TriangleMesh M = triangulate(P, s, &st);
        c.e.checkQuality = false;   // a badly packed input: not every triangle can be mended
        c.e.maxRemoved = std::size_t(s.maxRemovedFraction * double(P.size()));
        checkContract(std::string(c.name) + "+quality", P, M, st, c.e);
        const TriangleQuality after = triangleQuality(M);
        std::cout << "  before: minAngle " << before.minAngleDeg << " under20 "
                  << 100.0 * before.fractionUnder20 << "% under30 " << 100.0 * before.fractionUnder30
                  << "%\n";
        EXPECT_GT(st.flips + st.removedVertices, 0u) << c.name;
        EXPECT_GE(after.minAngleDeg, before.minAngleDeg) << c.name;
        EXPECT_LT(after.fractionUnder30, before.fractionUnder30) << c.name;
        EXPECT_LE(after.fractionUnder20, before.fractionUnder20) << c.name;
    }
}

TEST(Triangulate, QualityRepairByteIdenticalForAnyThreadCount)
{
    const Particles& P = cached("heavyJitterTorus");   // many flips and removals
    TriangulationSettings s;
    s.grainSize = 64;
    std::vector<std::array<std::uint32_t, 3>> one, two;
    TriangulationStats st1, st2;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = triangulate(P, s, &st1).triangles;
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = triangulate(P, s, &st2).triangles;
    }
    ASSERT_GT(st1.flips, 0u);
    ASSERT_GT(st1.removedVertices, 0u);
    ASSERT_EQ(one.size(), two.size());
    EXPECT_EQ(0, std::memcmp(one.data(), two.data(), one.size() * sizeof(one[0])));
    EXPECT_EQ(st1.flips, st2.flips);
    EXPECT_EQ(st1.removedVertices, st2.removedVertices);
}

TEST(Triangulate, RejectsBadQualitySettings)
{
    const Particles& P = cached("sphere");
    auto expectSettingsError = [&](const TriangulationSettings& s) {
        try {
            triangulate(P, s);
            ADD_FAILURE() << "no throw";
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), Error::Kind::InvalidSetting);
        }
    };
    TriangulationSettings s;
    s.qualityTargetDeg = 60.0;
    expectSettingsError(s);
    s = {};
    s.removeBelowDeg = s.qualityTargetDeg + 1.0;
    expectSettingsError(s);
    s = {};
    s.maxFractionUnderTarget = -0.1;
    expectSettingsError(s);
    s = {};
    s.maxRemovedFraction = 1.5;
    expectSettingsError(s);
}

// ---- The front method (TriangulationMethod::Front): the paper's edge-list advance ------------

namespace {

TriangulationSettings withMethod(TriangulationMethod m, TriangulationSettings s = {})
{
    s.method = m;
    return s;
}

/// The primary pass alone: what the fronts (and the stitch) produce before any repair.
struct PrimaryOnly
{
    std::size_t triangles = 0;
    std::size_t expected = 0;       // 2V - 2 chi of the closed surface
    std::size_t referenced = 0;     // particles in some triangle
    std::size_t outwardFailures = 0;
    TopologyReport topo;
    TriangulationStats st;
};

PrimaryOnly primaryOnly(const std::string& name, TriangulationMethod m, int genus)
{
    const Particles& P = cached(name);
    TriangulationSettings s = withMethod(m);
    s.repair = false;
    PrimaryOnly r;
    const TriangleMesh M = triangulate(P, s, &r.st);
    r.triangles = M.triangles.size();
    r.expected = 2 * P.size() + 4 * std::size_t(genus) - 4;
    std::vector<char> used(P.size(), 0);
    for (const auto& t : M.triangles) {
        used[t[0]] = used[t[1]] = used[t[2]] = 1;
        const Vec3d n = (M.vertices[t[1]] - M.vertices[t[0]]).cross(M.vertices[t[2]] - M.vertices[t[0]]);
        if (!(n.dot(M.normals[t[0]] + M.normals[t[1]] + M.normals[t[2]]) > 0.0)) ++r.outwardFailures;
    }
    for (char u : used) r.referenced += u != 0;
    r.topo = analyzeTopology(M);
    std::cout << "[" << name << " primary " << (m == TriangulationMethod::Front ? "front" : "consensus")
              << "] triangles " << r.triangles << " of " << r.expected << " referenced "
              << r.referenced << " of " << P.size() << " boundaryEdges " << r.topo.boundaryEdges
              << " blocks " << r.st.frontBlocks << " seeds " << r.st.frontSeeds << " inBlock "
              << r.st.frontTriangles << " seam " << r.st.frontSeamTriangles << " rejected "
              << r.st.rejected << "\n";
    return r;
}

} // namespace

// Before any repair the fronts already cover most of a closed surface with consistently wound
// triangles (each edge at most twice, in opposite directions; every face outward).
TEST(TriangulateFront, FrontPassAloneCoversMostOfTheSurface)
{
    for (const auto& [name, genus] : {std::pair<const char*, int>{"sphere", 0}, {"torus", 1}}) {
        const PrimaryOnly r = primaryOnly(name, TriangulationMethod::Front, genus);
        EXPECT_GT(r.st.frontSeeds, 0u);
        EXPECT_GE(double(r.triangles), 0.9 * double(r.expected)) << name;
        EXPECT_LE(r.triangles, r.expected) << name;
        EXPECT_GE(double(r.referenced), 0.97 * double(cached(name).size())) << name;
        EXPECT_EQ(r.outwardFailures, 0u) << name;
        EXPECT_EQ(r.topo.misorientedEdges, 0u) << name;
        EXPECT_EQ(r.topo.nonManifoldEdges, 0u) << name;
        EXPECT_EQ(r.topo.duplicateTriangles, 0u) << name;
        EXPECT_EQ(r.topo.degenerateTriangles, 0u) << name;
        // The most the stitch and the hole repair have left to do: a few per cent.
        EXPECT_LE(double(r.topo.boundaryEdges), 0.1 * double(cached(name).size())) << name;
    }
}

// The full contract with the consensus as the primary pass (the repairs are shared; the
// Triangulate suite above runs the default, the front).
TEST(TriangulateConsensus, Sphere) { run("sphere", {1, {0}, {0}}, withMethod(TriangulationMethod::Consensus)); }
TEST(TriangulateConsensus, Torus) { run("torus", {1, {1}, {0}}, withMethod(TriangulationMethod::Consensus)); }
TEST(TriangulateConsensus, TorusNarrowWeb)
{
    run("torusNarrowWeb", {1, {1}, {0}}, withMethod(TriangulationMethod::Consensus));
}
TEST(TriangulateConsensus, TwoSpheresUnderOneVoxelApart)
{
    run("twoSpheres", {2, {0, 0}, {0, 0}}, withMethod(TriangulationMethod::Consensus));
}
TEST(TriangulateConsensus, Genus2) { run("genus2", {1, {2}, {0}}, withMethod(TriangulationMethod::Consensus)); }
TEST(TriangulateConsensus, ThinNeck) { run("neck", {1, {0}, {0}}, withMethod(TriangulationMethod::Consensus)); }
TEST(TriangulateConsensus, HyperboloidTwoSheetsStayOpen)
{
    run("hyperboloid2", {2, {0, 0}, {1, 1}}, withMethod(TriangulationMethod::Consensus));
}
TEST(TriangulateConsensus, HyperboloidOneSheetStaysOpen)
{
    run("hyperboloid1", {1, {0}, {2}}, withMethod(TriangulationMethod::Consensus));
}
TEST(TriangulateConsensus, AdaptiveSpacingSphere)
{
    run("adaptiveSphere", {1, {0}, {0}}, withMethod(TriangulationMethod::Consensus));
}
TEST(TriangulateConsensus, AsymmetricWeb)
{
    run("torusOneSidedWeb", {1, {1}, {0}}, withMethod(TriangulationMethod::Consensus));
}
// Badly packed input (tangential noise 0.3 spacing, tight clusters): the fronts leave more to
// the repair than on a good packing, and the repair must still close the surface and keep every
// particle in the mesh (steps 1-3 alone: maxRemoved = 0, no particle may be unreferenced).
TEST(TriangulateFront, JitteredSphereIsStillClosedAndKeepsEveryParticle)
{
    const PrimaryOnly r = primaryOnly("jitteredSphere", TriangulationMethod::Front, 0);
    EXPECT_EQ(r.outwardFailures, 0u);
    EXPECT_EQ(r.topo.misorientedEdges, 0u);
    EXPECT_EQ(r.topo.nonManifoldEdges, 0u);
    Expected e{1, {0}, {0}};
    e.checkQuality = false;
    TriangulationStats st;
    const Particles& P = cached("jitteredSphere");
    const TriangleMesh M =
        triangulate(P, withMethod(TriangulationMethod::Front, withoutQualityRepair()), &st);
    checkContract("jitteredSphere front", P, M, st, e);
    EXPECT_EQ(st.unreferencedVertices, 0u);
}
TEST(TriangulateConsensus, JitteredSphereIsStillClosed)
{
    Expected e{1, {0}, {0}};
    e.checkQuality = false;
    run("jitteredSphere", e, withMethod(TriangulationMethod::Consensus, withoutQualityRepair()));
}
TEST(TriangulateConsensus, HeavilyJitteredTorusIsStillClosed)
{
    Expected e{1, {1}, {0}};
    e.checkQuality = false;
    run("heavyJitterTorus", e, withMethod(TriangulationMethod::Consensus, withoutQualityRepair()));
}
TEST(TriangulateConsensus, HolesInThePackingAreRepaired)
{
    Expected e{1, {0}, {0}};
    e.checkQuality = false;
    run("sphereWithGaps", e, withMethod(TriangulationMethod::Consensus, withoutQualityRepair()));
}

// Blocks and seams: the result depends neither on the thread count nor on the scheduling; with
// small blocks (many seams) the contract still holds.
TEST(TriangulateFront, ByteIdenticalForAnyThreadCount)
{
    const Particles& P = cached("genus2");
    TriangulationSettings s = withMethod(TriangulationMethod::Front);
    s.frontBlockSize = 6.0;   // many blocks, many seams
    std::vector<std::array<std::uint32_t, 3>> one, two;
    TriangulationStats st;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = triangulate(P, s, &st).triangles;
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = triangulate(P, s).triangles;
    }
    EXPECT_GT(st.frontBlocks, 8u);
    ASSERT_FALSE(one.empty());
    ASSERT_EQ(one.size(), two.size());
    EXPECT_EQ(0, std::memcmp(one.data(), two.data(), one.size() * sizeof(one[0])));
    run("genus2", {1, {2}, {0}}, s);
}

TEST(TriangulateFront, RejectsABadBlockSize)
{
    TriangulationSettings s = withMethod(TriangulationMethod::Front);
    s.frontBlockSize = 0.0;
    EXPECT_THROW(triangulate(cached("sphere"), s), Error);
}

// The front's blocks are the leaves of vpi::detail::Bins (detail::leafBlocks finds them by a sort,
// without building the point grid): the same particles in the same order, leaves in the
// grid's tree order, on points around the origin (negative coordinates, several root
// nodes) at several bin sizes.
TEST(TriangulateFront, LeafBlocksAreTheLeavesOfTheBins)
{
    std::mt19937 rng(7);
    for (double binSize : {0.37, 1.0, 3.0}) {
        std::uniform_real_distribution<double> u(-5000.0 * binSize, 3000.0 * binSize);
        std::normal_distribution<double> g(0.0, 20.0 * binSize);
        std::vector<Vec3d> X;
        for (int i = 0; i < 3000; ++i) X.emplace_back(u(rng), u(rng), u(rng));
        for (int i = 0; i < 3000; ++i) X.emplace_back(g(rng), g(rng), g(rng));   // shared voxels
        for (int i = 0; i < 50; ++i) X.push_back(X[std::size_t(i) * 7]);          // duplicates
        Bins bins;
        bins.build(X, binSize);
        std::vector<std::vector<std::uint32_t>> expected;
        for (std::size_t leaf = 0; leaf < bins.leafCount(); ++leaf) {
            std::size_t count = 0;
            const std::uint32_t* ids = bins.leafIds(leaf, count);
            if (count) expected.emplace_back(ids, ids + count);
        }
        EXPECT_EQ(expected, detail::leafBlocks(X, binSize)) << "bin size " << binSize;
    }
}

// The rules of step 2 read angles through detail::pseudoAngle: it must order directions as
// atan2 does, agree with it at the quarter turns and put opposite directions half a turn
// apart, so that sectors, their widths under a half turn and the arcs between them are kept.
TEST(TriangulateRules, PseudoAngleOrdersDirectionsAsTheAngleDoes)
{
    const double pi = vpi::kPi;
    auto angle = [pi](double x, double y) {   // atan2 in [0, 2 pi)
        const double a = std::atan2(y, x);
        return a < 0.0 ? a + 2.0 * pi : a;
    };
    EXPECT_EQ(0.0, detail::pseudoAngle(0.0, 0.0));
    EXPECT_DOUBLE_EQ(0.0, detail::pseudoAngle(3.0, 0.0));
    EXPECT_DOUBLE_EQ(0.5 * pi, detail::pseudoAngle(0.0, 2.0));
    EXPECT_DOUBLE_EQ(pi, detail::pseudoAngle(-1.0, 0.0));
    EXPECT_DOUBLE_EQ(1.5 * pi, detail::pseudoAngle(0.0, -5.0));
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<std::pair<double, double>> dirs;   // (atan2, pseudo-angle)
    for (int i = 0; i < 20000; ++i) {
        const double x = u(rng), y = u(rng);
        const double p = detail::pseudoAngle(x, y);
        ASSERT_GE(p, 0.0);
        ASSERT_LT(p, 2.0 * pi);
        // The opposite direction: half a turn on.
        const double q = detail::pseudoAngle(-x, -y);
        EXPECT_NEAR(std::fmod(p + pi, 2.0 * pi), q, 1e-12) << x << ", " << y;
        dirs.emplace_back(angle(x, y), p);
    }
    std::sort(dirs.begin(), dirs.end());
    for (std::size_t i = 1; i < dirs.size(); ++i)
        EXPECT_LE(dirs[i - 1].second, dirs[i].second) << "angles " << dirs[i - 1].first << ", " << dirs[i].first;
}

// A closed sheet covered by separate patches, their rims bounding one hole together: a sphere
// of 30 particles, the cube's six face centres and around each four particles towards its
// edges, meshed as six caps of four triangles (what both primary passes leave of a fog blob of
// radius 1.25 voxels). No rim can be filled alone; the repair joins them by bridges and closes
// the sphere with every particle in it (eroding every rim instead leaves no triangle).
TEST(TriangulateRepair, PatchesWhoseRimsBoundOneHoleAreJoinedAndClosed)
{
    const double R = 1.25, t = 0.63;
    Particles P;
    std::vector<detail::Tri> caps;
    for (int axis = 0; axis < 3; ++axis)
        for (double s : {-1.0, 1.0}) {
            // Face centre c, then four directions around it, counter-clockwise about c.
            Vec3d c(0, 0, 0), u(0, 0, 0), v(0, 0, 0);
            c[axis] = s;
            u[(axis + 1) % 3] = 1.0;
            v[(axis + 2) % 3] = s;   // (u, v, c) right-handed for either sign
            const auto pole = std::uint32_t(P.size());
            for (const Vec3d& d : {c, c + u * t, c + v * t, c - u * t, c - v * t}) {
                const Vec3d n = d.unit();
                P.positions.push_back(n * R);
                P.normals.push_back(n);
                P.radius.push_back(0.39);
            }
            for (std::uint32_t k = 0; k < 4; ++k)
                caps.push_back({pole, pole + 1 + k, pole + 1 + (k + 1) % 4});
        }
    // The web: every pair closer than 1 (a cap's pole and rim, its rim neighbours, the rim
    // particles of the neighbouring caps across the cube's edges), nearest first.
    const std::size_t n = P.size();
    P.onBoundary.assign(n, 0);
    P.neighbors.resize(n);
    detail::Web web;
    web.mStart.push_back(0);
    for (std::uint32_t i = 0; i < n; ++i) {
        std::vector<std::pair<double, std::uint32_t>> near;
        for (std::uint32_t j = 0; j < n; ++j) {
            const double d = (P.positions[j] - P.positions[i]).length();
            if (j != i && d < 1.0) near.emplace_back(d, j);
        }
        std::sort(near.begin(), near.end());
        for (const auto& [d, j] : near) {
            P.neighbors[i].push_back(j);
            web.mIds.push_back(j);
        }
        web.mCount.push_back(std::uint32_t(near.size()));
        web.mStart.push_back(web.mIds.size());
    }
    std::vector<detail::Frame> frames;
    for (const Vec3d& nrm : P.normals) frames.push_back(detail::makeFrame(nrm));
    detail::MeshBuilder mesh(P, frames);
    for (const detail::Tri& c : caps) {
        ASSERT_TRUE(detail::facesOutward(P, c));
        ASSERT_TRUE(mesh.canAdd(c));
        mesh.add(c);
    }
    const TriangulationSettings settings;
    TriangulationStats st;
    detail::repairHoles(P, web, P.onBoundary, {}, mesh, settings, st);

    TriangleMesh M;
    M.vertices = P.positions;
    M.normals = P.normals;
    M.triangles = mesh.compacted();
    const TopologyReport topo = analyzeTopology(M);
    std::cout << "[six caps] triangles " << M.triangles.size() << " holesFilled " << st.holesFilled
              << " (" << st.holeTriangles << " tris) leftOpen " << st.holesLeftOpen << "\n";
    ASSERT_EQ(topo.components.size(), 1u);
    EXPECT_TRUE(topo.closedManifold());
    EXPECT_EQ(topo.components[0].genus, 0);
    EXPECT_GT(topo.components[0].signedVolume, 0.0);
    EXPECT_EQ(topo.unreferencedVertices, 0u);
    EXPECT_EQ(M.triangles.size(), 2 * n - 4);
    EXPECT_EQ(st.holesLeftOpen, 0u);
    EXPECT_TRUE(findSelfIntersections(M, 10).empty());
}
