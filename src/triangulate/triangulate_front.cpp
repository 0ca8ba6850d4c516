// triangulate_front.cpp — steps 1-2 of the front method (TriangulationMethod::Front).
//
// Front (class FrontBlock, function frontPass): the paper's own algorithm, per block of
// particles (those in one VDB leaf of the bin lattice of vpi::detail::Bins, spanning frontBlockSize
// median radii, found by leafBlocks without building the point grid; one TBB task each, in the
// grid's leaf order): from a
// seed particle and its nearest neighbor, pivots advance an edge list, each one sorting its
// neighbors by angle into a ring between the edges to and from it, dropping ring vertices by
// the paper's rule and triangulating the ring as a star whose outer edges replace the pivot's
// two edges; boundary-kind edges stay until the rest is gone; an exhausted list is freed and a
// new one begun from an unused particle. The seams between blocks are stitched in a fixed order
// (see frontPass).
#include "triangulate/triangulate_internal.h"

#include <openvdb/math/Transform.h>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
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
///
/// One FrontBlock serves a thread's blocks one after the other (reset() keeps its allocations);
/// a block's result depends on that block alone.
class FrontBlock
{
public:
    FrontBlock(const Particles& P, const Web& web, const std::vector<Frame>& frames,
               const std::vector<std::uint8_t>& border, double maxCircumradiusFactor)
        : mP(P), mWebAll(web), mFramesAll(frames), mBorderAll(border),
          mFactor(maxCircumradiusFactor), mMesh(std::make_unique<MeshBuilder>(mLP, mFrames))
    {
    }

    /// Runs the advance over the particles @a owned (the block); returns the triangles (global
    /// ids, in order of creation) with their sectors (MeshBuilder::sector, the same values the
    /// whole mesh computes) in @a sectors, and counts the lists begun in @a seeds.
    std::vector<Tri> run(const std::vector<std::uint32_t>& owned, std::size_t& seeds,
                         std::vector<MeshBuilder::Sectors>& sectors)
    {
        reset(owned);
        return advance(seeds, sectors);
    }

private:
    /// The block's local state for the particles @a owned, from scratch (the vectors keep
    /// their capacity).
    void reset(const std::vector<std::uint32_t>& owned)
    {
        const Particles& P = mP;
        const Web& web = mWebAll;
        // Local set: the owned particles and their web neighbors, by global id.
        // Each particle once (a stamp per global id), then sorted.
        if (mLocalStamp.size() != P.size()) {
            mLocalStamp.assign(P.size(), 0);
            mLocalOf.resize(P.size());
            mSetStamp = 0;
        }
        ++mSetStamp;
        mGlobal.clear();
        const auto include = [&](std::uint32_t g) {
            if (mLocalStamp[g] == mSetStamp) return;
            mLocalStamp[g] = mSetStamp;
            mGlobal.push_back(g);
        };
        for (std::uint32_t i : owned) {
            include(i);
            for (std::uint32_t q : web[i]) include(q);
        }
        std::sort(mGlobal.begin(), mGlobal.end());
        const std::size_t m = mGlobal.size();
        for (std::size_t k = 0; k < m; ++k) mLocalOf[mGlobal[k]] = std::uint32_t(k);
        mLP.positions.resize(m);
        mLP.normals.resize(m);
        mLP.radius.resize(m);
        mFrames.resize(m);
        mBorder.resize(m);
        mOwned.assign(m, 0);
        mUsed.assign(m, 0);
        for (auto& l : mNodesOf) l.clear();
        mNodesOf.resize(m);
        for (auto& l : mWeb) l.clear();
        mWeb.resize(m);
        for (auto& l : mWebAngle) l.clear();
        mWebAngle.resize(m);
        mFrom.resize(m);
        mFromStamp.assign(m, 0);
        mTo.resize(m);
        mToStamp.assign(m, 0);
        mStamp = 0;
        mPairStamp = 0;
        mPairs.clear();
        mSeedOrder.clear();
        mNodes.clear();
        mPending.clear();
        mVersion = 1;
        mNext = -1;
        mBudget = 0;
        for (std::size_t k = 0; k < m; ++k) {
            const std::uint32_t g = mGlobal[k];
            mLP.positions[k] = P.positions[g];
            mLP.normals[k] = P.normals[g];
            mLP.radius[k] = P.radius[g];
            mFrames[k] = mFramesAll[g];
            mBorder[k] = mBorderAll[g];
        }
        for (std::uint32_t g : owned) {
            const std::uint32_t k = local(g);
            mOwned[k] = 1;
            mSeedOrder.push_back(k);
            for (std::uint32_t q : web[g]) mWeb[k].push_back(local(q));
            mWebAngle[k].assign(mWeb[k].size(), kNoAngle);
        }
        mMesh->clear();
    }

    /// The advance over the block set up by reset() (see run()).
    std::vector<Tri> advance(std::size_t& seeds, std::vector<MeshBuilder::Sectors>& sectors)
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
        sectors.clear();
        const std::vector<Tri>& tris = mMesh->triangles();
        for (std::uint32_t id = 0; id < tris.size(); ++id) {
            if (!mMesh->alive(id)) continue;
            const Tri& t = tris[id];
            out.push_back({mGlobal[t[0]], mGlobal[t[1]], mGlobal[t[2]]});
            sectors.push_back(mMesh->sectorsOf(id));
        }
        return out;
    }

    struct Node
    {
        std::uint32_t v;
        int prev, next;
        bool alive;
        std::uint64_t failedAt;
        // angle(v, prev's particle), angle(v, next's particle), valid while anglesKnown
        // (link() clears it): wedge() without recomputing them.
        bool anglesKnown;
        double toPrev, toNext;
    };

    /// Local id of global id @a g (a particle of the block's local set).
    std::uint32_t local(std::uint32_t g) const { return mLocalOf[g]; }

    int newNode(std::uint32_t v)
    {
        mNodes.push_back({v, -1, -1, true, 0, false, 0.0, 0.0});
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
        mNodes[a].anglesKnown = mNodes[b].anglesKnown = false;
    }

    static double wrap(double x)
    {
        // x is a difference of angle() values (|x| <= 2 pi): fmod is exact, the identity below
        // 2 pi, so it is needed only at 2 pi itself.
        if (!(std::abs(x) < kTwoPi)) x = std::fmod(x, kTwoPi);
        return x < 0.0 ? x + kTwoPi : x;
    }

    /// Free sector of node n: start angle (towards its predecessor) and width in (0, 2 pi].
    std::pair<double, double> wedge(int n)
    {
        Node& x = mNodes[n];
        const std::uint32_t a = mNodes[x.prev].v, b = mNodes[x.next].v;
        if (!x.anglesKnown) {
            x.toPrev = webAngle(x.v, a);
            x.toNext = a == b ? x.toPrev : webAngle(x.v, b);
            x.anglesKnown = true;
        }
        const double ta = x.toPrev;
        if (a == b) return {ta, kTwoPi};
        double w = wrap(x.toNext - ta);
        if (w <= 0.0) w = kTwoPi;
        return {ta, w};
    }

    /// The live node of particle q whose free sector holds the direction to p, or -1.
    int facing(std::uint32_t q, std::uint32_t p)
    {
        const double t = angleTo(q, p);
        for (int n : mNodesOf[q]) {
            const auto [s, w] = wedge(n);
            const double d = wrap(t - s);
            if (d > kAngleEps && d < w - kAngleEps) return n;
        }
        return -1;
    }

    /// Stores @a value for particle @a q in a per-pivot cache.
    void remember(std::vector<double>& cache, std::vector<std::uint32_t>& stamp, std::uint32_t q,
                  double value)
    {
        cache[q] = value;
        stamp[q] = mStamp;
    }

    /// angle(x, y) (MeshBuilder::angle): for an owned x and y in its web computed once per
    /// block (mWebAngle), else each time. The same angle of the same numbers either way.
    double webAngle(std::uint32_t x, std::uint32_t y)
    {
        if (mOwned[x]) {
            const std::vector<std::uint32_t>& w = mWeb[x];
            for (std::size_t j = 0; j < w.size(); ++j)
                if (w[j] == y) {
                    double& cached = mWebAngle[x][j];
                    if (std::isnan(cached)) cached = mMesh->angle(x, y);
                    return cached;
                }
        }
        return mMesh->angle(x, y);
    }

    /// angle(p, q) for the pivot p of the current step, cached for the step.
    double angleFrom(std::uint32_t p, std::uint32_t q)
    {
        if (mFromStamp[q] != mStamp) remember(mFrom, mFromStamp, q, webAngle(p, q));
        return mFrom[q];
    }

    /// angle(q, p) for the pivot p of the current step, cached for the step.
    double angleTo(std::uint32_t q, std::uint32_t p)
    {
        if (mToStamp[q] != mStamp) remember(mTo, mToStamp, q, webAngle(q, p));
        return mTo[q];
    }

    /// angle(x, y) (MeshBuilder::angle), through the caches of the step (the pairs without
    /// the pivot, the few between ring vertices, in a short list).
    double angleAt(std::uint32_t x, std::uint32_t y)
    {
        if (x == mPivot) return angleFrom(x, y);
        if (y == mPivot) return angleTo(x, y);
        if (mPairStamp != mStamp) {
            mPairs.clear();
            mPairStamp = mStamp;
        }
        for (const PairAngle& e : mPairs)
            if (e.x == x && e.y == y) return e.angle;
        mPairs.push_back({x, y, webAngle(x, y)});
        return mPairs.back().angle;
    }

    /// A triangle's quality for the front's choices: the tan of its smallest angle
    /// (smallestAngleTan), which orders triangles as the angle does.
    double quality(std::uint32_t a, std::uint32_t b, std::uint32_t c) const
    {
        return smallestAngleTan(mLP.positions[a], mLP.positions[b], mLP.positions[c]);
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
    void dropRing(std::uint32_t p, std::vector<std::uint32_t>& ring)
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
        // quality(p, ring[j], ring[j + 1]), computed once (-1: not yet).
        std::vector<double>& fan = mFanQuality;
        fan.assign(ring.size() - 1, -1.0);
        const auto fanQuality = [&](std::size_t j) {
            if (fan[j] < 0.0) fan[j] = quality(p, ring[j], ring[j + 1]);
            return fan[j];
        };
        // One sweep that steps back after a drop: the rule at i reads ring[i - 1 .. i + 1]
        // only, so after ring[i] is dropped the places before i - 1 answer as they did (keep),
        // and the sweep meets what a restart from the beginning would meet, in the same order.
        for (std::size_t i = 1; i + 1 < ring.size();) {
            const std::uint32_t u = ring[i - 1], v = ring[i], w = ring[i + 1];
            const auto U = xy(u), V = xy(v), W = xy(w);
            // v inside (p, u, w), or the quad not convex: v must be kept.
            if (u == w || !(orient(o, U, V) > 0.0 && orient(U, V, W) > 0.0 &&
                            orient(V, W, o) > 0.0 && orient(W, o, U) > 0.0)) {
                ++i;
                continue;
            }
            const double with = std::min(fanQuality(i - 1), fanQuality(i));
            const double joined = quality(p, u, w);
            const double without = std::min(joined, quality(u, v, w));
            if (without > with + kAngleEps) {
                ring.erase(ring.begin() + std::ptrdiff_t(i));
                fan.erase(fan.begin() + std::ptrdiff_t(i));
                fan[i - 1] = joined;
                i = std::max<std::size_t>(1, i - 1);
            } else {
                ++i;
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
        if (notch && !(quality(p, a, b) >= kTan30)) return false;
        const auto [ta, W] = wedge(n);
        if (notch && !(W < kPi)) return false;
        // The angles around p met in this step are cached (angleFrom, angleTo; an owned
        // particle's angles to its web neighbours for the block, in mWebAngle): each is the
        // same angle of the same numbers, so the answers are those without the cache.
        ++mStamp;
        mPivot = p;
        remember(mFrom, mFromStamp, a, mNodes[n].toPrev);
        remember(mFrom, mFromStamp, b, mNodes[n].toNext);
        const std::vector<std::uint32_t>& around = mWeb[p];
        std::vector<double>& aroundAngle = mWebAngle[p];
        for (std::size_t j = 0; j < around.size(); ++j)
            if (std::isnan(aroundAngle[j])) aroundAngle[j] = mMesh->angle(p, around[j]);
        auto& cands = mCands;
        cands.clear();
        for (std::size_t j = 0; j < around.size(); ++j) {   // nearest first: ties in angle
            const std::uint32_t q = around[j];                 // keep the nearer
            if (q == a || q == b || q == p) continue;
            remember(mFrom, mFromStamp, q, aroundAngle[j]);
            const double phi = wrap(aroundAngle[j] - ta);
            if (!(phi > kAngleEps && phi < W - kAngleEps)) continue;
            if (mUsed[q] && facing(q, p) < 0) continue;   // done, or its front faces away
            cands.emplace_back(phi, q);
        }
        if (notch && !cands.empty()) return false;
        // By angle, stable (an insertion sort: the few candidates of a ring, no allocation).
        for (std::size_t i = 1; i < cands.size(); ++i) {
            const auto c = cands[i];
            std::size_t j = i;
            for (; j > 0 && c.first < cands[j - 1].first; --j) cands[j] = cands[j - 1];
            cands[j] = c;
        }
        auto& ring = mRing;
        ring.assign(1, a);
        for (const auto& c : cands) ring.push_back(c.second);
        ring.push_back(b);
        dropRing(p, ring);

        const double maxR = mFactor * mLP.radius[p];
        auto& full = mFull;
        full = ring;
        const auto angleOf = [this](std::uint32_t x, std::uint32_t y) { return angleAt(x, y); };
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
                                     quality(p, a, b) >= kTan30;
                if (!facesOutward(mLP, t) || (!closing && circumradius(t) > maxR) ||
                    !mMesh->canAddWith(t, angleOf, &sw))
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
        auto& swaps = mSwaps;   // (old node, new node) of particles on a front
        swaps.clear();
        // A partial fan keeps p: a -> r1 -> ... -> rk -> p -> b.
        auto& touched = mTouched;
        touched.assign({A, B});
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
        mQueue = touched;
        cancelSpikes(mQueue);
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
    void cancelSpikes(std::vector<int>& queue)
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

    const Particles& mP;                   // all particles, their web, frames, border flags
    const Web& mWebAll;
    const std::vector<Frame>& mFramesAll;
    const std::vector<std::uint8_t>& mBorderAll;
    double mFactor;
    std::vector<std::uint32_t> mGlobal;   // local id -> global id (sorted)
    std::vector<std::uint32_t> mLocalOf;  // global id -> local id, for the local set: those
    std::vector<std::uint32_t> mLocalStamp;   // whose stamp is mSetStamp
    std::uint32_t mSetStamp = 0;
    Particles mLP;                         // the local particles
    std::vector<Frame> mFrames;
    std::vector<std::uint8_t> mBorder, mOwned, mUsed;
    std::vector<std::uint32_t> mSeedOrder;   // owned particles (local ids) in the leaf's order
    std::vector<std::vector<std::uint32_t>> mWeb;   // owned particles only, local ids
    std::unique_ptr<MeshBuilder> mMesh;    // on mLP and mFrames
    std::vector<Node> mNodes;
    std::vector<std::vector<int>> mNodesOf;
    std::vector<int> mPending;
    // Angle caches (see pivot, webAngle): an owned particle's angles to its web neighbours
    // (kNoAngle until computed), and per step angle(pivot, q), angle(q, pivot) (valid when
    // the stamp of q is mStamp).
    static constexpr double kNoAngle = std::numeric_limits<double>::quiet_NaN();
    std::vector<std::vector<double>> mWebAngle;
    std::vector<double> mFrom, mTo;
    std::vector<std::uint32_t> mFromStamp, mToStamp;
    std::uint32_t mStamp = 0;
    std::uint32_t mPivot = 0;
    struct PairAngle
    {
        std::uint32_t x, y;
        double angle;
    };
    std::vector<PairAngle> mPairs;   // angle(x, y) of this step (mPairStamp == mStamp)
    std::uint32_t mPairStamp = 0;
    // Scratch of pivot(), kept to save allocations.
    std::vector<std::pair<double, std::uint32_t>> mCands;
    std::vector<std::uint32_t> mRing, mFull;
    std::vector<double> mFanQuality;
    std::vector<std::pair<int, int>> mSwaps;
    std::vector<int> mTouched, mQueue;
    std::uint64_t mVersion = 1;
    int mNext = -1;
    std::size_t mBudget = 0;
};

} // namespace

std::vector<std::vector<std::uint32_t>> leafBlocks(const std::vector<Vec3d>& X, double binSize)
{
    // The bin of a point as vpi::detail::Bins has it (cell-centered, the same transform), then the
    // order of the point grid's tree: the root's table (leaf origins & ~4095, lexicographic),
    // the offsets in the two internal nodes (5 and 4 bits per axis), the voxel in the leaf
    // (3 bits per axis), the index.
    const openvdb::math::Transform::Ptr xform =
        openvdb::math::Transform::createLinearTransform(binSize);
    struct Key
    {
        std::int32_t root[3];
        std::uint64_t sub;   // internal offsets and voxel: the leaf is sub >> 9
        std::uint32_t id;
        bool operator<(const Key& o) const
        {
            if (root[0] != o.root[0]) return root[0] < o.root[0];
            if (root[1] != o.root[1]) return root[1] < o.root[1];
            if (root[2] != o.root[2]) return root[2] < o.root[2];
            return sub != o.sub ? sub < o.sub : id < o.id;
        }
    };
    // The keys in parallel (each from its point alone), the non-finite points dropped after.
    std::vector<Key> keys(X.size());
    std::vector<char> finite(X.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, X.size(), 4096),
                      [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const Vec3d& p = X[i];
            finite[i] = std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
            if (!finite[i]) continue;
            const openvdb::Coord c = xform->worldToIndexCellCentered(p);
            Key k{{c[0] & ~4095, c[1] & ~4095, c[2] & ~4095}, 0, std::uint32_t(i)};
            for (int a = 0; a < 3; ++a) {
                const auto u = std::uint64_t(std::uint32_t(c[a]));
                k.sub |= ((u >> 7) & 31u) << (31 - 5 * a);   // upper internal node: bits 21..35
                k.sub |= ((u >> 3) & 15u) << (17 - 4 * a);   // lower internal node: bits 9..20
                k.sub |= (u & 7u) << (6 - 3 * a);            // voxel: bits 0..8
            }
            keys[i] = k;
        }
    });
    if (std::find(finite.begin(), finite.end(), 0) != finite.end()) {
        std::size_t kept = 0;
        for (std::size_t i = 0; i < X.size(); ++i)
            if (finite[i]) keys[kept++] = keys[i];
        keys.resize(kept);
    }
    tbb::parallel_sort(keys.begin(), keys.end());   // a total order: the same as std::sort
    std::vector<std::vector<std::uint32_t>> blocks;
    for (std::size_t i = 0; i < keys.size(); ++i) {
        const Key& k = keys[i];
        if (i == 0 || std::memcmp(k.root, keys[i - 1].root, sizeof k.root) != 0 ||
            (k.sub >> 9) != (keys[i - 1].sub >> 9))
            blocks.emplace_back();
        blocks.back().push_back(k.id);
    }
    return blocks;
}

/// Step 1-2 of the front method: one block per VDB leaf of the particle system's bin lattice
/// (vpi::detail::Bins' PointDataGrid; a leaf is 8^3 bins of frontBlockSize / 8
/// median radii, so it spans frontBlockSize median radii; leafBlocks finds the leaves without
/// building the grid), one TBB task each, the seeds taken by walking the leaf's points; then
/// the seams stitched in a fixed order. The stitch reuses the sectors the blocks computed.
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
    const std::vector<std::vector<std::uint32_t>> blocks =
        leafBlocks(P.positions, settings.frontBlockSize * r[n / 2] / 8.0);
    std::vector<std::uint32_t> blockOf(n);
    for (std::size_t b = 0; b < blocks.size(); ++b)
        for (std::uint32_t i : blocks[b]) blockOf[i] = std::uint32_t(b);
    std::vector<std::vector<Tri>> blockTris(blocks.size());
    std::vector<std::vector<MeshBuilder::Sectors>> blockSectors(blocks.size());
    std::vector<std::size_t> blockSeeds(blocks.size(), 0);
    // Per block: its interior triangles (the three vertices its own) come first in its output
    // order, counted in blockInterior; the seam triangles, rotated to start at their smallest
    // id with their sectors, in blockSeam.
    struct Seam
    {
        Tri t;
        MeshBuilder::Sectors sw;
        bool operator<(const Seam& o) const { return t < o.t; }
    };
    std::vector<std::vector<Seam>> blockSeam(blocks.size());
    std::vector<std::size_t> blockInterior(blocks.size() + 1, 0);
    tbb::enumerable_thread_specific<std::unique_ptr<FrontBlock>> workers;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks.size(), 1),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                          std::unique_ptr<FrontBlock>& fb = workers.local();
                          if (!fb)
                              fb = std::make_unique<FrontBlock>(P, web, frames, border,
                                                                settings.maxCircumradiusFactor);
                          for (std::size_t b = range.begin(); b != range.end(); ++b) {
                              std::vector<Tri>& tris = blockTris[b];
                              std::vector<MeshBuilder::Sectors>& sw = blockSectors[b];
                              tris = fb->run(blocks[b], blockSeeds[b], sw);
                              // Interior ones to the front (stable), seams out.
                              std::size_t interior = 0;
                              for (std::size_t k = 0; k < tris.size(); ++k) {
                                  Tri t = tris[k];
                                  if (blockOf[t[0]] == b && blockOf[t[1]] == b && blockOf[t[2]] == b) {
                                      tris[interior] = t;
                                      sw[interior] = sw[k];
                                      ++interior;
                                      continue;
                                  }
                                  MeshBuilder::Sectors s = sw[k];
                                  while (t[0] > t[1] || t[0] > t[2]) {
                                      t = {t[1], t[2], t[0]};
                                      s = {s[1], s[2], s[0]};
                                  }
                                  blockSeam[b].push_back({t, s});
                              }
                              blockInterior[b] = interior;
                          }
                      });
    stats.frontBlocks = blocks.size();
    // The interior triangles of every block, in block order, with the sectors their block
    // computed (from the same positions and frames). Each passes the rules of step 2 here, so
    // they are added without asking (canAddKnown): it was accepted by its block's mesh, which
    // then held every earlier interior triangle of the block (a triangle alive at the end was
    // never removed) and checked it against them with these same sector values, in the same
    // order; here a vertex of block b holds only b's earlier interior triangles (the other
    // blocks' interior triangles have none of b's vertices; seams come later), a subset of
    // those. Having disjoint vertices, the blocks are placed in parallel, each under the ids
    // that adding them in block order gives (an exclusive prefix sum of the counts), so the
    // mesh is the one of adding them one by one.
    std::size_t interiorTotal = 0;
    for (std::size_t b = 0; b < blocks.size(); ++b) {
        const std::size_t c = blockInterior[b];
        blockInterior[b] = interiorTotal;
        interiorTotal += c;
    }
    blockInterior[blocks.size()] = interiorTotal;
    const std::uint32_t firstId = mesh.reserveIds(interiorTotal);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks.size(), 1),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                          for (std::size_t b = range.begin(); b != range.end(); ++b) {
                              const std::size_t count = blockInterior[b + 1] - blockInterior[b];
                              for (std::size_t k = 0; k < count; ++k)
                                  mesh.place(firstId + std::uint32_t(blockInterior[b] + k),
                                             blockTris[b][k], blockSectors[b][k]);
                          }
                      });
    stats.frontTriangles = interiorTotal;
    std::vector<Seam> seam;
    for (std::size_t b = 0; b < blocks.size(); ++b) {
        stats.frontSeeds += blockSeeds[b];
        stats.starTriangles += blockInterior[b + 1] - blockInterior[b] + blockSeam[b].size();
        seam.insert(seam.end(), blockSeam[b].begin(), blockSeam[b].end());
    }
    // Equal triangles carry equal sectors, so any sort gives the same sequence.
    tbb::parallel_sort(seam.begin(), seam.end());
    struct SeamCandidate
    {
        Candidate c;
        MeshBuilder::Sectors sw;
    };
    std::vector<SeamCandidate> cands;
    for (std::size_t i = 0; i < seam.size();) {
        std::size_t j = i + 1;
        while (j < seam.size() && seam[j].t == seam[i].t) ++j;
        cands.push_back({{seam[i].t, std::uint8_t(std::min<std::size_t>(j - i, 3)), 0.0}, seam[i].sw});
        i = j;
    }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cands.size(), 1024),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t k = r.begin(); k != r.end(); ++k) {
                              const Tri& t = cands[k].c.t;
                              cands[k].c.quality = smallestAngleTan(P.positions[t[0]], P.positions[t[1]],
                                                               P.positions[t[2]]);
                          }
                      });
    // A total order (the triangles are distinct): the same as std::sort.
    tbb::parallel_sort(cands.begin(), cands.end(), [](const SeamCandidate& x, const SeamCandidate& y) {
        const Candidate &a = x.c, &b = y.c;
        if (a.votes != b.votes) return a.votes > b.votes;
        if (a.quality != b.quality) return a.quality > b.quality;
        return a.t < b.t;
    });
    stats.candidates = cands.size();
    for (const SeamCandidate& sc : cands) {
        const Candidate& c = sc.c;
        if (facesOutward(P, c.t) && mesh.canAddKnown(c.t, sc.sw)) {
            mesh.add(c.t, &sc.sw);
            ++stats.frontSeamTriangles;
        } else {
            ++stats.rejected;
        }
    }
}

} // namespace detail
} // namespace vpi
