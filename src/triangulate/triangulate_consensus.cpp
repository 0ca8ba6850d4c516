// triangulate_consensus.cpp — steps 1-2 of the consensus method (TriangulationMethod::Consensus):
// every particle's star at once (paper, section 6, per pivot) and their agreement.
//
// The paper grows one front (an edge list) from a seed particle: each pivot sorts its neighbors
// by angle into a ring, drops ring vertices that do not improve the triangles, triangulates the
// ring as a star and replaces its two edges in the list by the star's outer edges. That front
// is sequential and its result depends on where it starts. Here the same per-pivot step runs
// for every particle at once, and the fronts' bookkeeping ("used", "done", the edge list) is
// replaced by an agreement rule and a repair pass:
//
//   1. Stars (parallel, one TBB task per block of particles; each particle reads only the input,
//      so the stars do not depend on the thread count). For particle p: its web neighbors are
//      mapped into p's tangent plane (the paper's u, v frame of section 4; lengths preserved),
//      sorted by angle into the ring, and the ring is reduced to p's Delaunay neighbors. The
//      paper's dropping rule keeps a ring vertex that lies inside the triangle formed by its
//      ring neighbors and the pivot, and otherwise keeps whichever of the two alternative
//      triangulations has the better aspect ratio; for a convex quad the better-shaped (larger
//      smallest angle) alternative is the Delaunay one (Lawson), so the fixed point of that rule
//      is the Delaunay star, which we compute directly and exactly as p's Voronoi cell among its
//      neighbors (half-plane clipping, nearest neighbor first): a ring vertex survives when its
//      bisector cuts the cell. Consecutive surviving ring vertices a, b give the star triangle
//      (p, a, b), counter-clockwise about p's normal, unless the cell vertex between them (the
//      triangle's circumcenter) is farther than maxCircumradiusFactor * sigma_p, or is a corner
//      of the bounding square: that is an open side of the ring — the paper's begin/end angles
//      at a front edge, here at the volume's boundary or at a gap.
//   2. Agreement (the paper marks ring particles "used" so that later pivots do not triangulate
//      over them; here a triangle is accepted by the stars of its vertices). Identical oriented
//      triangles proposed by different stars are counted; triangles in all three stars are
//      accepted first, then those in two stars, best smallest angle first (ties by vertex ids).
//      A triangle is accepted only if its three directed edges are still free (so every edge has
//      at most two triangles, traversed in opposite directions) and, at each of its vertices,
//      its angular sector in that vertex's tangent plane is counter-clockwise and overlaps no
//      sector of an accepted triangle (no folds or overlaps at a vertex).
#include "triangulate/triangulate_internal.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

namespace vpi {
namespace detail {

namespace {

/// Step 1: the star of one particle (see the file comment). Appends triangles (p, a, b).
class StarBuilder
{
public:
    struct P2
    {
        double x, y;
    };

    void build(const Particles& P, const Web& web, const std::vector<Frame>& frames,
               std::uint32_t p, double maxCircumradius, std::vector<Tri>& out)
    {
        const Frame& f = frames[p];
        const Vec3d& x0 = P.positions[p];
        mPts.clear();
        mIds.clear();
        double maxD = 0.0;
        for (std::uint32_t q : web[p]) {
            if (q == p) continue;
            const Vec3d d = P.positions[q] - x0;
            const double len = d.length();
            double x = d.dot(f.u), y = d.dot(f.v);
            const double l2 = std::sqrt(x * x + y * y);
            if (!(l2 > 1e-12 * (len + 1e-300)) || !(len > 0.0)) continue;
            if (P.normals[q].dot(f.n) <= 0.0) continue;   // not on this sheet
            x *= len / l2;   // keep the 3D distance (the ring's radial order)
            y *= len / l2;
            bool dup = false;   // two neighbors mapped onto one point: keep the nearer
            for (const P2& o : mPts)
                if (std::abs(o.x - x) <= 1e-12 * len && std::abs(o.y - y) <= 1e-12 * len) dup = true;
            if (dup) continue;
            mPts.push_back({x, y});
            mIds.push_back(q);
            maxD = std::max(maxD, len);
        }
        if (mPts.size() < 2) return;

        // The Voronoi cell of p (at the origin), starting from a square around all neighbors.
        // Each edge carries the index of the neighbor whose bisector made it (-1: the square).
        const double B = 4.0 * maxD;
        mCell = {{-B, -B}, {B, -B}, {B, B}, {-B, B}};
        mLabel = {-1, -1, -1, -1};
        for (std::size_t k = 0; k < mPts.size(); ++k) clip(mPts[k], int(k));

        const std::size_t m = mCell.size();
        const double r2max = maxCircumradius * maxCircumradius;
        for (std::size_t i = 0; i < m; ++i) {
            const int g1 = mLabel[i], g2 = mLabel[(i + 1) % m];
            if (g1 < 0 || g2 < 0 || g1 == g2) continue;
            const P2& c = mCell[(i + 1) % m];   // circumcenter of (p, g1, g2)
            if (c.x * c.x + c.y * c.y > r2max) continue;
            out.push_back({p, mIds[g1], mIds[g2]});
        }
    }

private:
    // Keep the half plane {x : x . q <= |q|^2 / 2} (closer to the origin than to q).
    void clip(const P2& q, int label)
    {
        const double c = 0.5 * (q.x * q.x + q.y * q.y);
        const std::size_t m = mCell.size();
        bool anyOut = false;
        for (const P2& v : mCell)
            if (v.x * q.x + v.y * q.y > c) { anyOut = true; break; }
        if (!anyOut) return;   // bisector misses the cell: the ring vertex is dropped
        mNewCell.clear();
        mNewLabel.clear();
        for (std::size_t i = 0; i < m; ++i) {
            const P2& a = mCell[i];
            const P2& b = mCell[(i + 1) % m];
            const double sa = a.x * q.x + a.y * q.y - c, sb = b.x * q.x + b.y * q.y - c;
            const bool ina = sa <= 0.0, inb = sb <= 0.0;
            if (ina) {
                mNewCell.push_back(a);
                mNewLabel.push_back(mLabel[i]);
                if (!inb) {
                    const double t = sa / (sa - sb);
                    mNewCell.push_back({a.x + t * (b.x - a.x), a.y + t * (b.y - a.y)});
                    mNewLabel.push_back(label);
                }
            } else if (inb) {
                const double t = sa / (sa - sb);
                mNewCell.push_back({a.x + t * (b.x - a.x), a.y + t * (b.y - a.y)});
                mNewLabel.push_back(mLabel[i]);
            }
        }
        mCell.swap(mNewCell);
        mLabel.swap(mNewLabel);
    }

    std::vector<P2> mPts, mCell, mNewCell;
    std::vector<std::uint32_t> mIds;
    std::vector<int> mLabel, mNewLabel;
};

} // namespace

void consensusPass(const Particles& P, const Web& web, const std::vector<Frame>& frames,
                   const TriangulationSettings& settings, MeshBuilder& mesh,
                   TriangulationStats& stats)
{
    const std::size_t n = P.size();
    auto t0 = std::chrono::steady_clock::now();
    // Step 1: stars, in parallel over fixed blocks of particles (deterministic concatenation).
    const std::size_t grain = settings.grainSize;
    const std::size_t nBlocks = (n + grain - 1) / grain;
    std::vector<std::vector<Tri>> blockTris(nBlocks);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nBlocks, 1),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          StarBuilder star;
                          for (std::size_t b = r.begin(); b != r.end(); ++b) {
                              auto& out = blockTris[b];
                              const std::size_t end = std::min(n, (b + 1) * grain);
                              for (std::size_t i = b * grain; i < end; ++i) {
                                  star.build(P, web, frames, std::uint32_t(i),
                                             settings.maxCircumradiusFactor * P.radius[i], out);
                              }
                          }
                      });
    std::size_t total = 0;
    for (const auto& b : blockTris) total += b.size();
    std::vector<Tri> all;
    all.reserve(total);
    for (auto& b : blockTris) {
        for (Tri t : b) {
            // Canonical rotation: smallest id first, cyclic order (orientation) kept.
            while (t[0] > t[1] || t[0] > t[2]) t = {t[1], t[2], t[0]};
            all.push_back(t);
        }
        std::vector<Tri>().swap(b);
    }
    stats.starTriangles = all.size();
    stats.secondsStars = seconds(t0);

    // Step 2: agreement. Equal keys are identical, so the unstable parallel sort is
    // deterministic.
    t0 = std::chrono::steady_clock::now();
    tbb::parallel_sort(all.begin(), all.end());
    std::vector<Candidate> cands;
    cands.reserve(all.size() / 2 + 1);
    for (std::size_t i = 0; i < all.size();) {
        std::size_t j = i + 1;
        while (j < all.size() && all[j] == all[i]) ++j;
        cands.push_back({all[i], std::uint8_t(std::min<std::size_t>(j - i, 3)), 0.0});
        i = j;
    }
    std::vector<Tri>().swap(all);
    stats.candidates = cands.size();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cands.size(), 4096),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                              const Tri& t = cands[i].t;
                              cands[i].quality = smallestAngleTan(P.positions[t[0]], P.positions[t[1]],
                                                             P.positions[t[2]]);
                          }
                      });
    std::sort(cands.begin(), cands.end(), [](const Candidate& a, const Candidate& b) {
        if (a.votes != b.votes) return a.votes > b.votes;
        if (a.quality != b.quality) return a.quality > b.quality;
        return a.t < b.t;
    });
    mesh.reserve(cands.size());
    for (const Candidate& c : cands) {
        if (c.votes < 2) break;
        MeshBuilder::Sectors sw;
        if (mesh.canAdd(c.t, &sw)) {
            mesh.add(c.t, &sw);
            (c.votes == 3 ? stats.unanimous : stats.majority) += 1;
        } else {
            ++stats.rejected;
        }
    }
    std::vector<Candidate>().swap(cands);
    stats.secondsMerge = seconds(t0);
}

} // namespace detail
} // namespace vpi
