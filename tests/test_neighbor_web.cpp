// The bins (a PointDataGrid) and the neighbor web (paper, section 3).
#include "particles/neighbor_web.h"

#include <gtest/gtest.h>

#include <limits>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace {

using openvdb::math::Vec3d;

/// Two facing sheets: a square lattice (spacing 1) at z = 0 with normal +z and one at z = 0.4
/// with normal -z (like the two sides of a thin gap).
struct Sheets
{
    std::vector<Vec3d> pos, nrm;
    std::vector<double> sigma;
    Sheets()
    {
        for (int s = 0; s < 2; ++s)
            for (int i = 0; i < 8; ++i)
                for (int j = 0; j < 8; ++j) {
                    pos.emplace_back(i, j, s ? 0.4 : 0.0);
                    nrm.emplace_back(0, 0, s ? -1.0 : 1.0);
                    sigma.push_back(0.6);
                }
    }
    vpi::detail::WebInput input() const { return {pos.data(), nrm.data(), sigma.data(), 0.6}; }
};

/// The sheets in bins of 1.2 with an empty web and its scratch.
struct SheetsInBins
{
    Sheets s;
    vpi::detail::Bins bins;
    vpi::detail::WebScratch scratch;
    vpi::detail::NeighborWeb web;
    SheetsInBins()
    {
        bins.build(s.pos, 1.2);
        web.resize(s.pos.size());
    }
};

TEST(NeighborWeb, BinsHoldEveryParticleOnce)
{
    Sheets s;
    vpi::detail::Bins bins;
    bins.build(s.pos, 1.2);
    std::vector<int> seen(s.pos.size(), 0);
    for (std::size_t l = 0; l < bins.leafCount(); ++l) {
        std::size_t n;
        const std::uint32_t* ids = bins.leafIds(l, n);
        for (std::size_t k = 0; k < n; ++k) ++seen[ids[k]];
    }
    for (int c : seen) EXPECT_EQ(c, 1);
}

TEST(NeighborWeb, GatherWithinReachKeepsEveryParticleInReach)
{
    // Random points, bins of 1.3: gathering 2 rings with a reach must leave out only particles
    // farther than the reach, and must leave out some (the corner bins are farther).
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-4.0, 4.0);
    std::vector<Vec3d> pos(600);
    for (Vec3d& p : pos) p = Vec3d(u(rng), u(rng), u(rng));
    vpi::detail::Bins bins;
    bins.build(pos, 1.3);
    const double reach = 1.7;
    std::size_t all = 0, kept = 0;
    for (std::size_t q = 0; q < 40; ++q) {
        const Vec3d p = pos[q] + Vec3d(0.31, -0.17, 0.05);
        std::vector<std::uint32_t> every, near;
        bins.gather(p, 2, every);
        bins.gather(p, 2, near, reach);
        all += every.size();
        kept += near.size();
        // The kept ones in the same order, and every one left out is beyond the reach.
        std::size_t k = 0;
        for (const std::uint32_t j : every) {
            if (k < near.size() && near[k] == j) { ++k; continue; }
            EXPECT_GE((pos[j] - p).length(), reach) << j;
        }
        EXPECT_EQ(k, near.size());
    }
    EXPECT_LT(kept, all);
}

TEST(NeighborWeb, BinsCanNumberTheParticlesInTheirOwnOrder)
{
    Sheets s;
    s.pos[5] = openvdb::math::Vec3d(std::numeric_limits<double>::quiet_NaN());   // left out of the bins
    vpi::detail::Bins bins;
    std::vector<std::uint32_t> newToOld;
    bins.build(s.pos, 1.2, &newToOld);
    ASSERT_EQ(newToOld.size(), s.pos.size());
    EXPECT_EQ(newToOld.back(), 5u);   // the unbinned one last
    std::vector<int> seen(s.pos.size(), 0);
    for (std::uint32_t old : newToOld) ++seen[old];
    for (int c : seen) EXPECT_EQ(c, 1);
    // The leaves list the new numbers 0, 1, 2, ... in order; positions() follows them.
    std::uint32_t next = 0;
    for (std::size_t l = 0; l < bins.leafCount(); ++l) {
        std::size_t n;
        const std::uint32_t* ids = bins.leafIds(l, n);
        for (std::size_t k = 0; k < n; ++k) EXPECT_EQ(ids[k], next++);
    }
    EXPECT_EQ(next, s.pos.size() - 1);
    for (std::size_t k = 0; k + 1 < s.pos.size(); ++k) EXPECT_EQ(bins.positions()[k], s.pos[newToOld[k]]);
}

TEST(NeighborWeb, SearchKeepsSheetsApartAndSortsByDistance)
{
    Sheets s;
    vpi::detail::Bins bins;
    bins.build(s.pos, 1.2);
    vpi::detail::WebScratch scratch;
    const vpi::detail::WebInput in = s.input();
    for (std::uint32_t i = 0; i < s.pos.size(); ++i) {
        std::uint32_t list[vpi::detail::kMaxNeighbors];
        const int n = vpi::detail::searchNeighbors(i, in, bins, scratch, list);
        // range 1.2: the 4-neighborhood on the same sheet (fewer at the border)
        EXPECT_GE(n, 2);
        EXPECT_LE(n, 4);
        double last = 0.0;
        for (int k = 0; k < n; ++k) {
            const std::uint32_t j = list[k];
            EXPECT_GT(s.nrm[i].dot(s.nrm[j]), 0.0) << "a neighbor on the other sheet";
            const double d = (s.pos[i] - s.pos[j]).length();
            EXPECT_LT(d, 1.2);
            EXPECT_GE(d, last);
            last = d;
        }
    }
}

TEST(NeighborWeb, UpdateFindsParticlesThatCameIntoRange)
{
    SheetsInBins w;
    auto& [s, bins, scratch, web] = w;
    vpi::detail::WebInput in = s.input();
    for (std::uint32_t i = 0; i < s.pos.size(); ++i)
        web.count[i] = std::uint8_t(vpi::detail::searchNeighbors(i, in, bins, scratch, web.list(i)));
    // Grow particle 9 (interior of sheet 0): its range now covers the diagonal and 2-ring.
    s.sigma[9] = 1.1;
    in = s.input();
    in.sigmaMax = 1.1;
    std::uint32_t list[vpi::detail::kMaxNeighbors];
    const int n = vpi::detail::updateNeighbors(9, in, web, bins, scratch, list);
    EXPECT_GT(n, 4);
    const std::uint32_t diagonal = 18;   // (2, 2, 0) vs 9 = (1, 1, 0)
    EXPECT_NE(std::find(list, list + n, diagonal), list + n);
    for (int k = 0; k < n; ++k) EXPECT_LT(list[k], 64u) << "a neighbor on the other sheet";
    // Members beyond the nearest six are dropped once out of range; the first six stay.
    s.sigma[9] = 0.6;
    in = s.input();
    vpi::detail::NeighborWeb web2 = web;
    std::copy(list, list + n, web2.list(9));
    web2.count[9] = std::uint8_t(n);
    std::uint32_t list2[vpi::detail::kMaxNeighbors];
    const int n2 = vpi::detail::updateNeighbors(9, in, web2, bins, scratch, list2);
    EXPECT_EQ(n2, std::max(4, std::min(n, vpi::detail::kKeepNeighbors)));
}

/// The web update by its definition (neighbor_web.h): every old neighbor on the same sheet and
/// every neighbors' neighbor in range and on the same sheet, sorted by (distance, id) with
/// duplicates merged; kept when in range, or when old and among the first kKeepNeighbors.
/// Under kSearchBelow old neighbors, also every particle in range on the same sheet (the bins);
/// else with in.label, every such particle with i's label. @a count: the particle count.
std::vector<std::uint32_t> referenceUpdate(std::uint32_t i, const vpi::detail::WebInput& in,
                                           const vpi::detail::NeighborWeb& old, std::size_t count = 0)
{
    struct C { double d2; std::uint32_t id; bool old; };
    std::vector<C> c;
    auto d2 = [&](std::uint32_t j) { return (in.positions[i] - in.positions[j]).lengthSqr(); };
    auto same = [&](std::uint32_t j) { return in.normals[i].dot(in.normals[j]) > 0.0; };
    for (int a = 0; a < old.count[i]; ++a) {
        const std::uint32_t j = old.list(i)[a];
        if (j != i && same(j)) c.push_back({d2(j), j, true});
        for (int b = 0; b < old.count[j]; ++b) {
            const std::uint32_t k = old.list(j)[b];
            if (k != i && vpi::detail::inWebRange(in, i, k, d2(k)) && same(k)) c.push_back({d2(k), k, false});
        }
    }
    const bool all = old.count[i] < vpi::detail::kSearchBelow;
    if (all || in.label)
        for (std::uint32_t k = 0; k < count; ++k)
            if (k != i && (all || in.label[k] == in.label[i]) && vpi::detail::inWebRange(in, i, k, d2(k)) &&
                same(k))
                c.push_back({d2(k), k, false});
    std::sort(c.begin(), c.end(), [](const C& a, const C& b) {
        return a.d2 < b.d2 || (a.d2 == b.d2 && a.id < b.id);
    });
    std::vector<std::uint32_t> out;
    for (std::size_t k = 0; k < c.size() && out.size() < std::size_t(vpi::detail::kMaxNeighbors);) {
        const std::uint32_t j = c[k].id;
        const double dj = c[k].d2;
        bool wasOld = false;
        for (; k < c.size() && c[k].id == j; ++k) wasOld = wasOld || c[k].old;
        if (vpi::detail::inWebRange(in, i, j, dj) || (wasOld && out.size() < std::size_t(vpi::detail::kKeepNeighbors)))
            out.push_back(j);
    }
    return out;
}

/// A crowded cloud with both normal orientations, varied radii, old lists that share most
/// members (each id reaches the update many times) and are sometimes full.
struct Crowd
{
    static constexpr int count = 400;
    std::vector<Vec3d> pos, nrm;
    std::vector<double> sigma;
    vpi::detail::NeighborWeb old;
    Crowd()
    {
        std::mt19937 rng(21);
        std::uniform_real_distribution<double> u(0.0, 1.0);
        for (int k = 0; k < count; ++k) {
            pos.emplace_back(4.0 * u(rng), 4.0 * u(rng), 0.5 * u(rng));
            nrm.emplace_back(0.3 * u(rng), 0.3 * u(rng), u(rng) < 0.8 ? 1.0 : -1.0);
            sigma.push_back(0.2 + 0.3 * u(rng));
        }
        old.resize(count);
        // One list in ten under kSearchBelow entries: those particles search all the bins.
        std::uniform_int_distribution<int> any(0, count - 1), len(vpi::detail::kSearchBelow, vpi::detail::kMaxNeighbors);
        std::uniform_int_distribution<int> few(0, vpi::detail::kSearchBelow - 1);
        for (int k = 0; k < count; ++k) {
            const int n = k % 10 == 0 ? few(rng) : len(rng);
            std::vector<std::uint32_t> l;
            while (int(l.size()) < n) {
                // Mostly near particles (a web), some far ones (stale members out of range).
                std::uint32_t j = std::uint32_t(any(rng));
                for (int t = 0; t < 20 && (pos[j] - pos[k]).length() > 0.8 && u(rng) < 0.9; ++t)
                    j = std::uint32_t(any(rng));
                if (j != std::uint32_t(k) && std::find(l.begin(), l.end(), j) == l.end()) l.push_back(j);
            }
            std::copy(l.begin(), l.end(), old.list(k));
            old.count[k] = std::uint8_t(n);
        }
    }
};

TEST(NeighborWeb, UpdateWithLabelsEqualsItsDefinition)
{
    // The same crowd, labelled in three arbitrary groups: the update adds every particle in
    // range of the particle's own group, and no other from the bins; the same with the bins'
    // largest radii (a search then reads fewer bins).
    const Crowd c;
    std::vector<std::uint32_t> label(Crowd::count);
    for (int k = 0; k < Crowd::count; ++k) label[k] = std::uint32_t(k % 3);
    vpi::detail::Bins bins;
    bins.build(c.pos, 0.5);
    std::vector<double> largest;
    bins.largestRadii(c.sigma.data(), largest);
    for (const bool radii : {false, true}) {
        vpi::detail::WebInput in{c.pos.data(), c.nrm.data(), c.sigma.data(), 0.5, 2.0, 0.0};
        in.label = label.data();
        in.binRadii = radii ? &largest : nullptr;
        vpi::detail::WebScratch scratch;
        int added = 0;
        for (std::uint32_t i = 0; i < std::uint32_t(Crowd::count); ++i) {
            std::uint32_t list[vpi::detail::kMaxNeighbors];
            const int n = vpi::detail::updateNeighbors(i, in, c.old, bins, scratch, list);
            ASSERT_EQ(std::vector<std::uint32_t>(list, list + n),
                      referenceUpdate(i, in, c.old, Crowd::count))
                << "particle " << i << (radii ? ", with the bins' radii" : "");
            vpi::detail::WebInput plain = in;
            plain.label = nullptr;
            added += n != int(referenceUpdate(i, plain, c.old, Crowd::count).size());
        }
        EXPECT_GT(added, 0)
            << "the labelled search found nothing the update had not: the test is too dense";
    }
}

TEST(NeighborWeb, BinRadiiLeaveOutOnlyBinsWithoutAParticleInRange)
{
    // The crowd's radii vary by 2.5x: with the bins' largest radii, a search around particle i
    // reaches range * max(sigma_i, sigma in the bin) instead of range * sigmaMax. It may leave
    // out only particles out of i's range, and must leave out some.
    const Crowd c;
    vpi::detail::Bins bins;
    bins.build(c.pos, 0.4);
    std::vector<double> largest;
    bins.largestRadii(c.sigma.data(), largest);
    const double range = 2.0, sigmaMax = *std::max_element(c.sigma.begin(), c.sigma.end());
    const double reach = range * sigmaMax;
    const int rings = int(std::ceil(reach / 0.4));
    std::size_t all = 0, kept = 0;
    for (std::uint32_t i = 0; i < std::uint32_t(Crowd::count); ++i) {
        std::vector<std::uint32_t> every, near;
        bins.gather(c.pos[i], rings, every, reach);
        bins.gather(c.pos[i], rings, near, reach, largest, range, c.sigma[i], 0.0);
        all += every.size();
        kept += near.size();
        std::size_t k = 0;
        for (const std::uint32_t j : every) {
            if (k < near.size() && near[k] == j) { ++k; continue; }
            EXPECT_GE((c.pos[j] - c.pos[i]).length(), range * std::max(c.sigma[i], c.sigma[j]))
                << i << " " << j;
        }
        EXPECT_EQ(k, near.size());
    }
    EXPECT_LT(kept, all);
}

TEST(NeighborWeb, ComponentsAreLabelledByTheirSmallestIndex)
{
    // Links 4-2, 2-7 and 5-1 (one direction only), 0, 3, 6 alone.
    vpi::detail::NeighborWeb web;
    web.resize(8);
    auto link = [&](std::uint32_t i, std::uint32_t j) { web.list(i)[web.count[i]++] = j; };
    link(7, 2);
    link(4, 2);
    link(1, 5);
    std::vector<std::uint32_t> label;
    vpi::detail::labelComponents(web, label);
    EXPECT_EQ(label, (std::vector<std::uint32_t>{0, 1, 2, 3, 2, 1, 6, 2}));
    // Sets of several members merged, a larger root under a smaller: 7-6, 5-4 (4 with 2 and 7
    // already), 6-4, 4-1: everything but 0 and 3 is one component, labelled 1.
    link(7, 6);
    link(5, 4);
    link(6, 4);
    link(4, 1);
    vpi::detail::labelComponents(web, label);
    EXPECT_EQ(label, (std::vector<std::uint32_t>{0, 1, 1, 3, 1, 1, 1, 1}));
}

TEST(NeighborWeb, LabelledSearchKeepsDisconnectedSheetsApart)
{
    // Two parallel sheets 0.4 apart with the same normal (a saddle-shaped gap, where the sheet
    // test cannot tell them apart), each with its own web: after a labelled update no list
    // crosses, and a particle missing from a list comes back.
    SheetsInBins w;
    auto& [s, bins, scratch, web] = w;
    for (Vec3d& n : s.nrm) n = Vec3d(0, 0, 1);
    vpi::detail::WebInput in = s.input();
    // Each sheet's web from a search of its own particles: the other sheet's moved far away.
    for (int sheet = 0; sheet < 2; ++sheet) {
        std::vector<Vec3d> apart = s.pos;
        for (std::size_t k = 0; k < apart.size(); ++k)
            if (int(k / 64) != sheet) apart[k][2] += 100.0;
        vpi::detail::Bins own;
        own.build(apart, 1.2);
        vpi::detail::WebInput oin = in;
        oin.positions = apart.data();
        for (std::uint32_t i = 64 * sheet; i < 64u * (sheet + 1); ++i)
            web.count[i] = std::uint8_t(vpi::detail::searchNeighbors(i, oin, own, scratch, web.list(i)));
    }
    // Particle 9 loses its neighbour 10.
    std::uint32_t* l9 = web.list(9);
    const int c9 = web.count[9];
    std::uint32_t* end = std::remove(l9, l9 + c9, 10u);
    web.count[9] = std::uint8_t(end - l9);
    std::vector<std::uint32_t> label;
    vpi::detail::labelComponents(web, label);
    ASSERT_EQ(label[0], 0u);
    ASSERT_EQ(label[64], 64u);
    in.label = label.data();
    // (The corners, with two neighbours, search all the bins: the paper's rule.)
    for (std::uint32_t i = 0; i < s.pos.size(); ++i) {
        if (web.count[i] < vpi::detail::kSearchBelow) continue;
        std::uint32_t list[vpi::detail::kMaxNeighbors];
        const int n = vpi::detail::updateNeighbors(i, in, web, bins, scratch, list);
        for (int k = 0; k < n; ++k) EXPECT_EQ(list[k] / 64, i / 64) << "particle " << i;
        if (i == 9) { EXPECT_NE(std::find(list, list + n, 10u), list + n); }
    }
    // Without labels 10 stays missing (no neighbour of 9 has it), and a particle with under
    // three neighbours takes the other sheet's.
    in.label = nullptr;
    std::uint32_t list[vpi::detail::kMaxNeighbors];
    int n = vpi::detail::updateNeighbors(9, in, web, bins, scratch, list);
    EXPECT_EQ(std::find(list, list + n, 10u), list + n);
    web.count[9] = 2;
    n = vpi::detail::updateNeighbors(9, in, web, bins, scratch, list);
    EXPECT_NE(std::find_if(list, list + n, [](std::uint32_t j) { return j >= 64; }), list + n);
}

TEST(NeighborWeb, UpdateEqualsItsDefinitionOnACrowdedWeb)
{
    const Crowd c;
    const std::vector<Vec3d>& pos = c.pos;
    const std::vector<Vec3d>& nrm = c.nrm;
    const std::vector<double>& sigma = c.sigma;
    const vpi::detail::NeighborWeb& old = c.old;
    const int count = Crowd::count;
    vpi::detail::Bins bins;
    bins.build(pos, 2.0);
    const vpi::detail::WebInput in{pos.data(), nrm.data(), sigma.data(), 0.5, 2.0, 0.0};
    vpi::detail::WebScratch scratch;
    scratch.stamp = ~0u - 150;   // the seen table's stamp wraps around during the loop
    int full = 0;
    for (std::uint32_t i = 0; i < std::uint32_t(count); ++i) {
        std::uint32_t list[vpi::detail::kMaxNeighbors];
        const int n = vpi::detail::updateNeighbors(i, in, old, bins, scratch, list);
        const std::vector<std::uint32_t> want = referenceUpdate(i, in, old, std::size_t(count));
        ASSERT_EQ(std::vector<std::uint32_t>(list, list + n), want) << "particle " << i;
        full += n == vpi::detail::kMaxNeighbors;
    }
    EXPECT_GT(full, 0) << "no list was truncated: the test is too sparse";
}

} // namespace
