// Tests of the triangle-triangle test and its search over a mesh (geometry/triangle_intersection.h).
// The rules of the test itself are tested through findSelfIntersections in test_mesh_analysis.cpp.
#include "geometry/triangle_intersection.h"

#include "vdb_particle_iso/geometry.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <random>

using Vec3d = openvdb::math::Vec3d;
using Tri = std::array<std::uint32_t, 3>;
using Pairs = std::vector<std::pair<std::uint32_t, std::uint32_t>>;
namespace detail = vpi::detail;

namespace {

struct Soup
{
    std::vector<Vec3d> X;
    std::vector<Tri> tris;
};

/// 600 triangles of mixed sizes in a 16-unit cube, one vertex in five an earlier one (shared
/// vertices, fans), every 50th ten times larger, and three whose boxes span the whole soup
/// many times over (the search's large boxes).
Soup makeSoup(int seed)
{
    std::mt19937 rng{unsigned(seed)};
    std::uniform_real_distribution<double> u(-8.0, 8.0), small(-1.0, 1.0);
    Soup s;
    for (int i = 0; i < 603; ++i) {
        const double size = i >= 600 ? 400.0 : i % 50 == 0 ? 12.0 : 1.0 + seed;
        Tri t;
        const Vec3d c(u(rng), u(rng), u(rng));
        for (int k = 0; k < 3; ++k) {
            if (!s.X.empty() && rng() % 5 == 0) {
                t[k] = std::uint32_t(rng() % s.X.size());
            } else {
                s.X.push_back(c + size * Vec3d(small(rng), small(rng), small(rng)));
                t[k] = std::uint32_t(s.X.size() - 1);
            }
        }
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
        s.tris.push_back(t);
    }
    return s;
}

Pairs everyPair(const Soup& s, const detail::PairSearch& search)
{
    Pairs out;
    for (std::uint32_t i = 0; i < s.tris.size(); ++i)
        for (std::uint32_t j = i + 1; j < s.tris.size(); ++j) {
            if (search.skip && ((*search.skip)[i] || (*search.skip)[j])) continue;
            if (!search.sharedVertices && detail::shareVertex(s.tris[i], s.tris[j])) continue;
            if (detail::trianglesIntersect(s.X, s.tris[i], s.tris[j])) out.emplace_back(i, j);
        }
    if (out.size() > search.maxPairs) out.resize(search.maxPairs);
    return out;
}

} // namespace

// The grid search finds exactly the pairs that testing every pair finds, with and without the
// pairs that share a vertex, with skipped triangles and with a cap on the count, at every
// thread count: the grid changes only which cells a pair is met in.
TEST(TriangleIntersection, SearchFindsWhatTestingEveryPairFinds)
{
    for (int seed = 0; seed < 3; ++seed) {
        const Soup s = makeSoup(seed);
        std::vector<std::uint8_t> skip(s.tris.size(), 0);
        for (std::size_t i = 0; i < skip.size(); i += 7) skip[i] = 1;
        for (int variant = 0; variant < 4; ++variant) {
            detail::PairSearch search;
            search.sharedVertices = variant != 1;
            if (variant == 2) search.skip = &skip;
            if (variant == 3) search.maxPairs = 37;
            const Pairs expected = everyPair(s, search);
            ASSERT_GT(expected.size(), 30u) << "seed " << seed << ": too few intersections to test";
            for (int threads : {1, 2}) {
                tbb::global_control c(tbb::global_control::max_allowed_parallelism, threads);
                EXPECT_EQ(expected, detail::intersectingPairs(s.X, s.tris, search))
                    << "seed " << seed << ", variant " << variant << ", " << threads << " threads";
            }
        }
    }
}

// The soups hold pairs the search meets only through its large boxes (the three giant
// triangles) and pairs that share a vertex (left out when sharedVertices is false).
TEST(TriangleIntersection, SoupsExerciseLargeBoxesAndSharedVertices)
{
    const Soup s = makeSoup(1);
    const Pairs all = everyPair(s, {});
    detail::PairSearch apart;
    apart.sharedVertices = false;
    const Pairs disjoint = everyPair(s, apart);
    EXPECT_LT(disjoint.size(), all.size());
    const std::uint32_t firstGiant = std::uint32_t(s.tris.size() - 3);
    std::size_t giant = 0;
    for (const auto& p : all) giant += p.second >= firstGiant;
    EXPECT_GT(giant, 0u);
}

// The per-pair test: an edge through the other triangle intersects it; so does one through it
// from a common vertex; a triangle above the other does not; a zero-area triangle meets
// nothing.
TEST(TriangleIntersection, EdgesThroughTheOtherTriangleIntersectIt)
{
    const std::vector<Vec3d> X{{0, 0, 0}, {2, 0, 0}, {0, 2, 0},        // a, in z = 0
                               {0.5, 0.5, -1}, {0.5, 0.5, 1}, {3, 3, 0},   // b pierces a
                               {0.5, 0.5, 0.1}, {1, 0.5, 1}, {0.5, 1, 1},  // c above a
                               {1, 1, -1}, {5.5, 5.5, -1}};
    EXPECT_TRUE(detail::trianglesIntersect(X, {0, 1, 2}, {3, 4, 5}));
    EXPECT_TRUE(detail::trianglesIntersect(X, {3, 4, 5}, {0, 1, 2}));
    EXPECT_FALSE(detail::trianglesIntersect(X, {0, 1, 2}, {6, 7, 8}));
    EXPECT_TRUE(detail::trianglesIntersect(X, {0, 1, 2}, {0, 4, 9}));   // from a's corner through a
    EXPECT_FALSE(detail::trianglesIntersect(X, {0, 1, 2}, {4, 5, 10}));   // b's edge, collinear corners
    EXPECT_FALSE(detail::trianglesIntersect(X, {4, 5, 10}, {0, 1, 2}));
}
