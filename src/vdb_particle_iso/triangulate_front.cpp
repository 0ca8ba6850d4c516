// triangulate_front.cpp — steps 1-2 of the front method (TriangulationMethod::Front).
//
// Front (class FrontBlock, function frontPass): the paper's own algorithm, per block of
// particles (one VDB leaf of a PointDataGrid of the particles, vpi::Bins, spanning
// frontBlockSize median radii; one TBB task each, in the grid's leaf order): from a
// seed particle and its nearest neighbor, pivots advance an edge list, each one sorting its
// neighbors by angle into a ring between the edges to and from it, dropping ring vertices by
// the paper's rule and triangulating the ring as a star whose outer edges replace the pivot's
// two edges; boundary-kind edges stay until the rest is gone; an exhausted list is freed and a
// new one begun from an unused particle. The seams between blocks are stitched in a fixed order
// (see frontPass).
#include "vdb_particle_iso/detail/triangulate_internal.h"
#include "vdb_particle_iso/neighbor_web.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

namespace vpi {
namespace detail {

namespace {

/// Step 1 of the front method (TriangulationMethod::Front): the paper's edge-list advance
/// (section 6) over the particles owned by one block. The block sees its own particles and
/// their web neighbors (ghosts); only owned particles become pivots, so every triangle has an
/// owned vertex and the block's work reads nothing but the input (deterministic per block).
///
/// The edge list is a set of closed loops of front nodes (a node is one occurrence of a
/// particle on a loop; loops run counter-clockwise around the triangulated region, which lies
/// on the left of each edge). At a pivot node p with predecessor a and successor b the free
/// sector runs counter-clockwise from a to b (the paper's begin and end angles; the whole
/// circle for a seed, whose list is the edge to its nearest neighbor and back). The web
/// neighbors inside it that are unused, or on a front whose free sector faces p, are sorted by
/// angle into the ring [a, ..., b]; the paper's dropping rule removes a ring vertex v between
/// u and w unless it lies inside the triangle (p, u, w) (then the quad p, u, v, w is not
/// convex) or the alternative without it, (p, u, w) and (u, v, w), has the worse smallest
/// angle (our aspect ratio). The ring is triangulated as a star around p; each triangle must
/// pass the rules of step 2 (MeshBuilder::canAdd), face outward and have a circumradius of at
/// most maxCircumradiusFactor * sigma_p (not asked of (p, a, b) alone with a, b onBoundary and
/// no angle under 30 degrees: the pocket of a particle one row in from the volume's faces),
/// else the ring vertex it failed on is dropped. When no ring fits that way (down to
/// (p, a, b) alone), the pivot takes the fan over the longest start of its full ring that
/// passes and keeps p on the front with its free sector reduced (a -> r1 ... rk -> p -> b); it
/// fails only when not even the first triangle fits. The star's outer edges replace a->p->b;
/// a ring particle that was already on a front gets a second node, and the two nodes exchange
/// successors, so that each keeps the free sector on its side (this splits or joins loops where
/// fronts meet);
/// spikes u->v->u (both sides of an edge triangulated) are cancelled. Particles are "used" once
/// in a ring and "done" once on no loop. The next pivot is the successor b (counter-clockwise
/// along the list). Edges between two onBoundary particles are the boundary kind: a node
/// between two of them is a pivot only to close its notch (p, a, b) alone (its free sector
/// under pi, empty, no angle under 30 degrees: a particle within the border tolerance of the
/// face but one row in), so they stay in the list until the rest of it is gone. A loop on
/// which every node failed since the last change is freed (its edges are left to the hole
/// repair), and a new list is begun from the next unused owned particle, walking
/// the block's points in the point grid's order (frontPass).
class FrontBlock
{
public:
    FrontBlock(const Particles& P, const Web& web, const std::vector<Frame>& frames,
               const std::vector<std::uint8_t>& border, const std::vector<std::uint32_t>& owned,
               double maxCircumradiusFactor)
        : mFactor(maxCircumradiusFactor)
    {
        // Local set: the owned particles and their web neighbors, by global id.
        mGlobal = owned;
        for (std::uint32_t i : owned) mGlobal.insert(mGlobal.end(), web[i].begin(), web[i].end());
        std::sort(mGlobal.begin(), mGlobal.end());
        mGlobal.erase(std::unique(mGlobal.begin(), mGlobal.end()), mGlobal.end());
        const std::size_t m = mGlobal.size();
        mLP.positions.resize(m);
        mLP.normals.resize(m);
        mLP.radius.resize(m);
        mFrames.resize(m);
        mBorder.resize(m);
        mOwned.assign(m, 0);
        mUsed.assign(m, 0);
        mNodesOf.resize(m);
        mWeb.resize(m);
        for (std::size_t k = 0; k < m; ++k) {
            const std::uint32_t g = mGlobal[k];
            mLP.positions[k] = P.positions[g];
            mLP.normals[k] = P.normals[g];
            mLP.radius[k] = P.radius[g];
            mFrames[k] = frames[g];
            mBorder[k] = border[g];
        }
        for (std::uint32_t g : owned) {
            const std::uint32_t k = local(g);
            mOwned[k] = 1;
            mSeedOrder.push_back(k);
            for (std::uint32_t q : web[g]) mWeb[k].push_back(local(q));
        }
        mMesh = std::make_unique<MeshBuilder>(mLP, mFrames);
    }

    /// Runs the advance; returns the triangles (global ids, in order of creation) and counts
    /// the lists begun in @a seeds.
    std::vector<Tri> run(std::size_t& seeds)
    {
        const auto m = std::uint32_t(mGlobal.size());
        mBudget = 64 * std::size_t(m) + 1024;
        for (std::uint32_t s : mSeedOrder) {   // the leaf's points, in the point grid's order
            if (mUsed[s] || mBorder[s]) continue;
            std::uint32_t t = s;
            for (std::uint32_t q : mWeb[s])
                if (!mUsed[q]) { t = q; break; }   // nearest unused neighbor
            if (t == s) continue;
            const int ns = newNode(s), nt = newNode(t);
            link(ns, nt);
            link(nt, ns);
            mUsed[s] = mUsed[t] = 1;
            if (!pivot(ns)) {
                deleteNode(ns);
                deleteNode(nt);
                mUsed[s] = mUsed[t] = 0;
                continue;
            }
            ++seeds;
            if (mNext >= 0) mPending.push_back(mNext);   // continue at the successor first
            drain();
        }
        // Loops left behind by splits, after later changes.
        for (bool again = true; again && mBudget > 0;) {
            again = false;
            const std::uint64_t before = mVersion;
            for (int n = 0; n < int(mNodes.size()); ++n)
                if (mNodes[n].alive && mNodes[n].failedAt != mVersion) walk(n);
            mPending.clear();
            again = mVersion != before;
        }
        std::vector<Tri> out;
        for (const Tri& t : mMesh->compacted())
            out.push_back({mGlobal[t[0]], mGlobal[t[1]], mGlobal[t[2]]});
        return out;
    }

private:
    struct Node
    {
        std::uint32_t v;
        int prev, next;
        bool alive;
        std::uint64_t failedAt;
    };

    std::uint32_t local(std::uint32_t g) const
    {
        return std::uint32_t(std::lower_bound(mGlobal.begin(), mGlobal.end(), g) - mGlobal.begin());
    }

    int newNode(std::uint32_t v)
    {
        mNodes.push_back({v, -1, -1, true, 0});
        const int id = int(mNodes.size()) - 1;
        mNodesOf[v].push_back(id);
        return id;
    }

    void deleteNode(int n)
    {
        if (!mNodes[n].alive) return;
        mNodes[n].alive = false;
        auto& list = mNodesOf[mNodes[n].v];
        list.erase(std::find(list.begin(), list.end(), n));
    }

    void link(int a, int b)
    {
        mNodes[a].next = b;
        mNodes[b].prev = a;
    }

    static double wrap(double x)
    {
        x = std::fmod(x, kTwoPi);
        return x < 0.0 ? x + kTwoPi : x;
    }

    /// Free sector of node n: start angle (towards its predecessor) and width in (0, 2 pi].
    std::pair<double, double> wedge(int n) const
    {
        const Node& x = mNodes[n];
        const std::uint32_t a = mNodes[x.prev].v, b = mNodes[x.next].v;
        const double ta = mMesh->angle(x.v, a);
        if (a == b) return {ta, kTwoPi};
        double w = wrap(mMesh->angle(x.v, b) - ta);
        if (w <= 0.0) w = kTwoPi;
        return {ta, w};
    }

    /// The live node of particle q whose free sector holds the direction to p, or -1.
    int facing(std::uint32_t q, std::uint32_t p) const
    {
        const double t = mMesh->angle(q, p);
        for (int n : mNodesOf[q]) {
            const auto [s, w] = wedge(n);
            const double d = wrap(t - s);
            if (d > kAngleEps && d < w - kAngleEps) return n;
        }
        return -1;
    }

    double quality(std::uint32_t a, std::uint32_t b, std::uint32_t c) const
    {
        return minAngle(mLP.positions[a], mLP.positions[b], mLP.positions[c]);
    }

    /// Circumradius of the 3D triangle (infinite when degenerate).
    double circumradius(const Tri& t) const
    {
        const Vec3d& a = mLP.positions[t[0]];
        const Vec3d& b = mLP.positions[t[1]];
        const Vec3d& c = mLP.positions[t[2]];
        const double area2 = (b - a).cross(c - a).length();
        if (!(area2 > 0.0)) return std::numeric_limits<double>::infinity();
        return (b - a).length() * (c - b).length() * (a - c).length() / (2.0 * area2);
    }

    /// The paper's dropping rule over the interior of @a ring (pivot p), to a fixed point.
    void dropRing(std::uint32_t p, std::vector<std::uint32_t>& ring) const
    {
        const Frame& f = mFrames[p];
        auto xy = [&](std::uint32_t q) {
            const Vec3d d = mLP.positions[q] - mLP.positions[p];
            return std::array<double, 2>{d.dot(f.u), d.dot(f.v)};
        };
        auto orient = [](const std::array<double, 2>& a, const std::array<double, 2>& b,
                         const std::array<double, 2>& c) {
            return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        };
        const std::array<double, 2> o{0.0, 0.0};
        for (bool changed = true; changed;) {
            changed = false;
            for (std::size_t i = 1; i + 1 < ring.size(); ++i) {
                const std::uint32_t u = ring[i - 1], v = ring[i], w = ring[i + 1];
                if (u == w) continue;
                const auto U = xy(u), V = xy(v), W = xy(w);
                // v inside (p, u, w), or the quad not convex: v must be kept.
                if (!(orient(o, U, V) > 0.0 && orient(U, V, W) > 0.0 && orient(V, W, o) > 0.0 &&
                      orient(W, o, U) > 0.0))
                    continue;
                const double with = std::min(quality(p, u, v), quality(p, v, w));
                const double without = std::min(quality(p, u, w), quality(u, v, w));
                if (without > with + kAngleEps) {
                    ring.erase(ring.begin() + std::ptrdiff_t(i));
                    changed = true;
                    break;
                }
            }
        }
    }

    /// True when q lies inside triangle (p, a, b), all mapped into p's tangent plane.
    bool underTriangle(std::uint32_t p, std::uint32_t a, std::uint32_t b, std::uint32_t q) const
    {
        const Frame& f = mFrames[p];
        const Vec3d& x = mLP.positions[p];
        const Vec3d da = mLP.positions[a] - x, db = mLP.positions[b] - x, dq = mLP.positions[q] - x;
        const double ax = da.dot(f.u), ay = da.dot(f.v), bx = db.dot(f.u), by = db.dot(f.v);
        const double qx = dq.dot(f.u), qy = dq.dot(f.v);
        const double s0 = ax * qy - ay * qx;                               // (p, a, q)
        const double s1 = (bx - ax) * (qy - ay) - (by - ay) * (qx - ax);   // (a, b, q)
        const double s2 = -bx * (qy - by) + by * (qx - bx);                // (b, p, q)
        return s0 >= 0.0 && s1 >= 0.0 && s2 >= 0.0;
    }

    /// One pivot step at node n (see the class comment). True when the star was added.
    bool pivot(int n)
    {
        if (mBudget == 0) return false;
        --mBudget;
        const std::uint32_t p = mNodes[n].v;
        const int A = mNodes[n].prev, B = mNodes[n].next;
        const std::uint32_t a = mNodes[A].v, b = mNodes[B].v;
        if (!mOwned[p]) return false;
        // Boundary edges: last. Only a notch between them is closed: p's free sector under
        // pi (p lies inward of the chord a-b: a particle flagged within the border tolerance
        // of the face but one row in) and nothing in it; then (p, a, b) alone, if no sliver.
        const bool notch = mBorder[p] && mBorder[a] && mBorder[b];
        if (notch && !(quality(p, a, b) >= kPi / 6.0)) return false;
        const auto [ta, W] = wedge(n);
        if (notch && !(W < kPi)) return false;
        std::vector<std::pair<double, std::uint32_t>> cands;
        for (std::uint32_t q : mWeb[p]) {   // nearest first: ties in angle keep the nearer
            if (q == a || q == b || q == p) continue;
            const double phi = wrap(mMesh->angle(p, q) - ta);
            if (!(phi > kAngleEps && phi < W - kAngleEps)) continue;
            if (mUsed[q] && facing(q, p) < 0) continue;   // done, or its front faces away
            cands.emplace_back(phi, q);
        }
        if (notch && !cands.empty()) return false;
        std::stable_sort(cands.begin(), cands.end(),
                         [](const auto& x, const auto& y) { return x.first < y.first; });
        std::vector<std::uint32_t> ring{a};
        for (const auto& c : cands) ring.push_back(c.second);
        ring.push_back(b);
        dropRing(p, ring);

        const double maxR = mFactor * mLP.radius[p];
        const std::vector<std::uint32_t> full = ring;
        bool partial = false;   // only a fan over the start of the ring (see below)
        // Adds the fan (p, r0, r1), (p, r1, r2), ... up to the first triangle that does not fit;
        // returns how many were added. The size limit keeps stars from bridging gaps. At the
        // volume's boundary, (p, a, b) alone between two onBoundary particles closes the pocket
        // of a particle one row inward (no gap: the border), unless it is a sliver.
        const auto addFan = [&](const std::vector<std::uint32_t>& r) {
            std::size_t added = 0;
            for (; added + 1 < r.size(); ++added) {
                const Tri t{p, r[added], r[added + 1]};
                MeshBuilder::Sectors sw;
                const bool closing = r.size() == 2 && mBorder[a] && mBorder[b] &&
                                     quality(p, a, b) >= kPi / 6.0;
                if (!facesOutward(mLP, t) || (!closing && circumradius(t) > maxR) ||
                    !mMesh->canAdd(t, &sw))
                    break;
                mMesh->add(t, &sw);
            }
            return added;
        };
        for (;;) {
            const std::size_t added = addFan(ring);
            if (added + 1 == ring.size()) break;
            const std::size_t failedAt = added;
            mMesh->removeLast(added);
            if (ring.size() <= 2) {
                // Dropping ring vertices could not make the star fit (its triangles grow as
                // the ring thins: a coarse packing, a seed whose whole circle cannot close).
                // Instead of failing, the pivot takes the fan over the longest start of the
                // full ring that passes, (p, r0, r1), ..., (p, r(k-1), rk), and stays on the
                // front with its free sector reduced to rk .. b: the list advances where the
                // star fits and leaves the rest for later pivots (or, at last, the repair).
                ring = full;
                const std::size_t k = addFan(ring);
                if (k == 0) return false;
                ring.resize(k + 1);
                partial = true;
                break;
            }
            // Drop the interior ring vertex of the failed triangle (the farther one if both).
            std::size_t drop = failedAt + 1;
            if (failedAt == 0) drop = 1;
            else if (failedAt + 1 == ring.size() - 1) drop = failedAt;
            else {
                const Vec3d& x = mLP.positions[p];
                if ((mLP.positions[ring[failedAt]] - x).lengthSqr() >
                    (mLP.positions[ring[failedAt + 1]] - x).lengthSqr())
                    drop = failedAt;
            }
            ring.erase(ring.begin() + std::ptrdiff_t(drop));
        }

        // A candidate left out of the ring that lies under the star (possible after the
        // fallback above) may not be taken by a later ring: it is marked used (and, on no
        // front, done); the hole repair inserts it into the mesh.
        for (const auto& c : cands) {
            const std::uint32_t q = c.second;
            if (mUsed[q] || std::find(ring.begin(), ring.end(), q) != ring.end()) continue;
            for (std::size_t i = 0; i + 1 < ring.size(); ++i)
                if (underTriangle(p, ring[i], ring[i + 1], q)) {
                    mUsed[q] = 1;
                    break;
                }
        }

        // The star's outer edges replace a -> p -> b.
        std::vector<std::pair<int, int>> swaps;   // (old node, new node) of particles on a front
        // A partial fan keeps p: a -> r1 -> ... -> rk -> p -> b.
        std::vector<int> touched{A, B};
        if (partial) touched.push_back(n);
        else deleteNode(n);
        int prevNode = A;
        for (std::size_t i = 1; i + (partial ? 0 : 1) < ring.size(); ++i) {
            const std::uint32_t x = ring[i];
            const int old = mUsed[x] ? facing(x, p) : -1;
            mUsed[x] = 1;
            const int m = newNode(x);
            link(prevNode, m);
            prevNode = m;
            touched.push_back(m);
            if (old >= 0) swaps.emplace_back(old, m);
        }
        link(prevNode, partial ? n : B);
        for (const auto& [o, m] : swaps) {
            const int on = mNodes[o].next, mn = mNodes[m].next;
            link(o, mn);
            link(m, on);
            touched.push_back(o);
            touched.push_back(on);
        }
        cancelSpikes(touched);
        ++mVersion;
        // Continue at the successor (or wherever the list is still alive).
        mNext = -1;
        if (mNodes[B].alive) mNext = B;
        else
            for (int t : touched)
                if (mNodes[t].alive) { mNext = t; break; }
        for (int t : touched)
            if (mNodes[t].alive) mPending.push_back(t);
        return true;
    }

    /// Removes spikes u -> v -> u (both sides of the edge are triangulated) and empty loops.
    void cancelSpikes(std::vector<int> queue)
    {
        while (!queue.empty()) {
            const int m = queue.back();
            queue.pop_back();
            if (!mNodes[m].alive) continue;
            const int q = mNodes[m].prev, r = mNodes[m].next;
            if (r == m) {   // a loop of one node
                deleteNode(m);
                continue;
            }
            if (q == r) {   // a loop of two nodes: u -> v -> u
                deleteNode(m);
                deleteNode(q);
                continue;
            }
            if (mNodes[q].v != mNodes[r].v) continue;
            // q (u) -> m (v) -> r (u): drop m, merge r into q.
            const int rn = mNodes[r].next;
            deleteNode(m);
            if (rn == q) {   // the loop was u, v, u
                deleteNode(r);
                deleteNode(q);
                continue;
            }
            link(q, rn);
            deleteNode(r);
            queue.push_back(q);
            queue.push_back(rn);
            queue.push_back(mNodes[q].prev);
        }
    }

    /// Pivots along the loop through node n, counter-clockwise, until every node of it failed
    /// since the last change (the loop is freed) or it is gone.
    void walk(int n)
    {
        int cur = n;
        while (cur >= 0 && mNodes[cur].alive && mBudget > 0) {
            if (mNodes[cur].failedAt == mVersion) return;   // a whole round without progress
            if (pivot(cur)) {
                cur = mNext;
            } else {
                mNodes[cur].failedAt = mVersion;
                cur = mNodes[cur].next;
            }
        }
    }

    /// Walks every loop with work pending (splits leave loops behind).
    void drain()
    {
        while (!mPending.empty() && mBudget > 0) {
            const int n = mPending.back();
            mPending.pop_back();
            if (mNodes[n].alive && mNodes[n].failedAt != mVersion) walk(n);
        }
        mPending.clear();
    }

    double mFactor;
    std::vector<std::uint32_t> mGlobal;   // local id -> global id (sorted)
    Particles mLP;                         // the local particles
    std::vector<Frame> mFrames;
    std::vector<std::uint8_t> mBorder, mOwned, mUsed;
    std::vector<std::uint32_t> mSeedOrder;   // owned particles (local ids) in the leaf's order
    Web mWeb;                              // owned particles only, local ids
    std::unique_ptr<MeshBuilder> mMesh;
    std::vector<Node> mNodes;
    std::vector<std::vector<int>> mNodesOf;
    std::vector<int> mPending;
    std::uint64_t mVersion = 1;
    int mNext = -1;
    std::size_t mBudget = 0;
};

} // namespace

/// Step 1-2 of the front method: one block per VDB leaf of a PointDataGrid of the particles
/// (vpi::Bins, the particle system's bin lattice; a leaf is 8^3 bins of frontBlockSize / 8
/// median radii, so it spans frontBlockSize median radii), one TBB task each, the seeds taken
/// by walking the leaf's points; then the seams stitched in a fixed order.
/// Triangles whose three vertices belong to the block that made them are taken first (blocks
/// own disjoint particles, so they cannot conflict); the seam triangles (vertices in several
/// blocks, proposed by each block touching them) follow, those proposed by more than one block
/// first, then by smallest angle (ties by ids), each under the rules of step 2 and facing
/// outward. What the seams leave open is closed by the hole repair.
void frontPass(const Particles& P, const Web& web, const std::vector<Frame>& frames,
               const std::vector<std::uint8_t>& border, const TriangulationSettings& settings,
               MeshBuilder& mesh, TriangulationStats& stats)
{
    const std::size_t n = P.size();
    if (n == 0) return;
    std::vector<double> r = P.radius;
    std::nth_element(r.begin(), r.begin() + std::ptrdiff_t(n / 2), r.end());
    Bins bins;
    bins.build(P.positions, settings.frontBlockSize * r[n / 2] / 8.0);
    std::vector<std::vector<std::uint32_t>> blocks;
    std::vector<std::uint32_t> blockOf(n);
    for (std::size_t leaf = 0; leaf < bins.leafCount(); ++leaf) {
        std::size_t count = 0;
        const std::uint32_t* ids = bins.leafIds(leaf, count);
        if (count == 0) continue;
        blocks.emplace_back(ids, ids + count);
        for (std::uint32_t i : blocks.back()) blockOf[i] = std::uint32_t(blocks.size() - 1);
    }
    std::vector<std::vector<Tri>> blockTris(blocks.size());
    std::vector<std::size_t> blockSeeds(blocks.size(), 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks.size(), 1),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                          for (std::size_t b = range.begin(); b != range.end(); ++b) {
                              FrontBlock fb(P, web, frames, border, blocks[b],
                                            settings.maxCircumradiusFactor);
                              blockTris[b] = fb.run(blockSeeds[b]);
                          }
                      });
    stats.frontBlocks = blocks.size();
    std::vector<Tri> seam;
    for (std::size_t b = 0; b < blocks.size(); ++b) {
        stats.frontSeeds += blockSeeds[b];
        stats.starTriangles += blockTris[b].size();
        for (Tri t : blockTris[b]) {
            if (blockOf[t[0]] == b && blockOf[t[1]] == b && blockOf[t[2]] == b) {
                MeshBuilder::Sectors sw;
                if (mesh.canAdd(t, &sw)) {
                    mesh.add(t, &sw);
                    ++stats.frontTriangles;
                } else {
                    ++stats.rejected;
                }
                continue;
            }
            while (t[0] > t[1] || t[0] > t[2]) t = {t[1], t[2], t[0]};
            seam.push_back(t);
        }
    }
    std::sort(seam.begin(), seam.end());
    std::vector<Candidate> cands;
    for (std::size_t i = 0; i < seam.size();) {
        std::size_t j = i + 1;
        while (j < seam.size() && seam[j] == seam[i]) ++j;
        const Tri& t = seam[i];
        cands.push_back({t, std::uint8_t(std::min<std::size_t>(j - i, 3)),
                         minAngle(P.positions[t[0]], P.positions[t[1]], P.positions[t[2]])});
        i = j;
    }
    std::sort(cands.begin(), cands.end(), [](const Candidate& a, const Candidate& b) {
        if (a.votes != b.votes) return a.votes > b.votes;
        if (a.quality != b.quality) return a.quality > b.quality;
        return a.t < b.t;
    });
    stats.candidates = cands.size();
    for (const Candidate& c : cands) {
        MeshBuilder::Sectors sw;
        if (facesOutward(P, c.t) && mesh.canAdd(c.t, &sw)) {
            mesh.add(c.t, &sw);
            ++stats.frontSeamTriangles;
        } else {
            ++stats.rejected;
        }
    }
}

} // namespace detail
} // namespace vpi
