// triangulate.cpp — paper, section 6, made parallel and repaired so that the contract in
// triangulate.h holds on every input.
//
// Two primary passes propose the triangles (TriangulationSettings::method); steps 3-4 below
// (the repairs) are common to both.
//
// Front (class FrontBlock, function frontPass): the paper's own algorithm, per block of
// particles (cubes of frontBlockSize median radii, one TBB task each, in a fixed order): from a
// seed particle and its nearest neighbor, pivots advance an edge list, each one sorting its
// neighbors by angle into a ring between the edges to and from it, dropping ring vertices by
// the paper's rule and triangulating the ring as a star whose outer edges replace the pivot's
// two edges; boundary-kind edges stay until the rest is gone; an exhausted list is freed and a
// new one begun from an unused particle. The seams between blocks are stitched in a fixed order
// (see frontPass). The rest of this comment describes the consensus pass.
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
//   3. Repair, in rounds until nothing changes (at most 16), each round:
//      a. Uncover: a particle in no triangle (its star was outvoted, or its neighbors'
//         triangles were accepted over it) is inserted where it projects into the mesh: the
//         triangles it projects into, grown Bowyer-Watson style by the neighbors whose
//         circumscribed (diametral) ball holds it, are replaced by a fan around it — the
//         paper's star — if every fan triangle passes the rules of step 2; else with only
//         the covering triangles; else those are removed and step b closes the hole.
//      b. Holes: boundary loops are traced (at a vertex with several gaps the loop turns into
//         the gap it arrived in, found by angle). An edge between two onBoundary particles is
//         the paper's boundary edge kind: loops made only of those are the surface's border on
//         the volume's faces and stay open; a loop with none is a hole and is closed; in a loop
//         with both, each run of interior edges between two boundary particles is a pocket,
//         closed by the chord between them. A hole or pocket is closed by a fan around an
//         unreferenced particle of its web if one fits, else triangulated by dynamic
//         programming over its polygon maximising the smallest angle, using only triangles
//         that pass the rules of step 2 and face outward (normal agrees with the particle
//         normals); the fill is inserted with the same checks, and rolled back if one fails.
//      c. Erode: a loop that could not be closed (an island inside a hole, a polygon no
//         triangulation fits) loses every triangle touching its vertices, and the larger hole
//         is tried again next round.
//      d. When a round leaves no open hole and inserts nothing, crossing triangle pairs are
//         searched (uniform grid of boxes, segment-triangle tests); both triangles of each pair
//         are removed and the next round closes the holes. The last round only fills.
//   4. Quality (class QualityRepair): Lawson flips of the edges of triangles under
//      qualityTargetDeg that raise the pair's smallest angle, then removal of vertices whose
//      link, re-triangulated by the max-min-angle fill, beats their fan (slivers between two
//      particles much closer to each other than to the rest, which no flip can mend); each
//      change is checked like the repair's (step-2 rules, outward, no duplicate, no crossing)
//      and taken back otherwise, so the guarantees of steps 2-3 survive. Removed particles stay
//      in the vertex array, unreferenced (TriangulationStats::removedVertices).
//
// Steps 2 and 3 are sequential but touch each candidate once (a sort and a linear scan), so
// they cost a small share of step 1; the whole is O(particles * web size).
#include "vdb_particle_iso/triangulate.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/field.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

namespace vpi {

namespace {

using Vec3d = openvdb::math::Vec3d;
using Tri = std::array<std::uint32_t, 3>;
using Web = std::vector<std::vector<std::uint32_t>>;

constexpr double kTwoPi = 6.283185307179586476925286766559;
constexpr double kPi = 3.1415926535897932384626433832795;
constexpr double kAngleEps = 1e-9;

double seconds(std::chrono::steady_clock::time_point t0)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Tangent frame (u, v, n), right-handed, from the unit normal (paper, section 4, figure 1).
struct Frame
{
    Vec3d u, v, n;
};

Frame makeFrame(const Vec3d& n)
{
    Frame f;
    f.n = n;
    const Vec3d a = std::abs(n.x()) < 0.6 ? Vec3d(1, 0, 0)
                    : (std::abs(n.y()) < 0.6 ? Vec3d(0, 1, 0) : Vec3d(0, 0, 1));
    f.u = a - n * a.dot(n);
    f.u.normalize();
    f.v = n.cross(f.u);
    return f;
}

/// Smallest angle (radians) of the 3D triangle; 0 when degenerate.
double minAngle(const Vec3d& a, const Vec3d& b, const Vec3d& c)
{
    const double la = (b - c).lengthSqr(), lb = (c - a).lengthSqr(), lc = (a - b).lengthSqr();
    const double area2 = (b - a).cross(c - a).length();   // twice the area
    if (!(area2 > 0.0)) return 0.0;
    // Angle opposite side s0: |s1||s2| sin = 2 area, |s1||s2| cos = (s1^2 + s2^2 - s0^2) / 2.
    double best = kPi;
    const double sides[3][3] = {{la, lb, lc}, {lb, lc, la}, {lc, la, lb}};
    for (const auto& s : sides) best = std::min(best, std::atan2(area2, (s[1] + s[2] - s[0]) * 0.5));
    return best;
}

/// Winding normal of triangle @a t (not normalised): (b - a) x (c - a).
Vec3d faceNormal(const Particles& P, const Tri& t)
{
    const Vec3d& a = P.positions[t[0]];
    return (P.positions[t[1]] - a).cross(P.positions[t[2]] - a);
}

/// True when @a t is wound counter-clockwise about its vertices' (outward) normals.
bool facesOutward(const Particles& P, const Tri& t)
{
    return faceNormal(P, t).dot(P.normals[t[0]] + P.normals[t[1]] + P.normals[t[2]]) > 0.0;
}

/// Max-min-angle triangulation of the polygon @a poly (m vertices, in order) by dynamic
/// programming over its sub-chains: score(i, j) is the best smallest angle of poly[i..j] closed
/// by the edge (i, j), split at the k that maximises min(score(i, k), score(k, j),
/// triangleScore(i, k, j)); triangleScore returns -1 for a triangle that may not be used.
/// Ties go to the smallest k. @return the best smallest angle and its triangles in @a out
/// (sorted), or -1 (and @a out empty) when no triangulation passes.
template<typename TriangleScore>
double maxMinAngleFill(const std::vector<std::uint32_t>& poly, const TriangleScore& triangleScore,
                       std::vector<Tri>& out)
{
    const std::size_t m = poly.size();
    out.clear();
    std::vector<double> score(m * m, -1.0);
    std::vector<std::uint32_t> split(m * m, 0);
    auto at = [m](std::size_t i, std::size_t j) { return i * m + j; };
    for (std::size_t i = 0; i + 1 < m; ++i) score[at(i, i + 1)] = kPi;   // an edge: no cost
    for (std::size_t len = 2; len < m; ++len)
        for (std::size_t i = 0; i + len < m; ++i) {
            const std::size_t j = i + len;
            for (std::size_t k = i + 1; k < j; ++k) {
                const double s1 = score[at(i, k)], s2 = score[at(k, j)];
                if (s1 < 0.0 || s2 < 0.0) continue;
                const double q = std::min(std::min(s1, s2), triangleScore(i, k, j));
                if (q > score[at(i, j)]) {
                    score[at(i, j)] = q;
                    split[at(i, j)] = std::uint32_t(k);
                }
            }
        }
    if (score[at(0, m - 1)] < 0.0) return -1.0;
    std::vector<std::pair<std::size_t, std::size_t>> stack{{0, m - 1}};
    while (!stack.empty()) {
        const auto [i, j] = stack.back();
        stack.pop_back();
        if (j - i < 2) continue;
        const std::size_t k = split[at(i, j)];
        out.push_back({poly[i], poly[k], poly[j]});
        stack.push_back({i, k});
        stack.push_back({k, j});
    }
    std::sort(out.begin(), out.end());
    return score[at(0, m - 1)];
}

/// The web made symmetric (j in web[i] iff i in web[j]), each list nearest first, ties by id:
/// the paper's lists are kept per particle and need not agree.
Web symmetricWeb(const Particles& P, std::size_t grain)
{
    const std::size_t n = P.size();
    Web web(n);
    std::vector<std::uint32_t> extra(n, 0);
    for (std::size_t i = 0; i < n; ++i)
        for (std::uint32_t j : P.neighbors[i]) ++extra[j];
    for (std::size_t i = 0; i < n; ++i) web[i].reserve(P.neighbors[i].size() + extra[i]);
    for (std::uint32_t i = 0; i < n; ++i)
        for (std::uint32_t j : P.neighbors[i]) {
            if (j == i) continue;
            web[i].push_back(j);
            web[j].push_back(i);
        }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          std::vector<std::pair<double, std::uint32_t>> tmp;
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                              tmp.clear();
                              for (std::uint32_t j : web[i])
                                  tmp.emplace_back((P.positions[j] - P.positions[i]).lengthSqr(), j);
                              std::sort(tmp.begin(), tmp.end());
                              tmp.erase(std::unique(tmp.begin(), tmp.end()), tmp.end());
                              web[i].clear();
                              for (const auto& dj : tmp) web[i].push_back(dj.second);
                          }
                      });
    return web;
}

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

inline std::uint64_t edgeKey(std::uint32_t a, std::uint32_t b)
{
    return (std::uint64_t(a) << 32) | b;
}

/// Does segment pq cross triangle abc? Möller-Trumbore; a segment in the triangle's plane is
/// not counted (curved sheets make that case vanishingly rare). With @a skipP a hit at p
/// itself (a shared vertex) is ignored.
bool segmentHitsTriangle(const Vec3d& p, const Vec3d& q, const Vec3d& a, const Vec3d& b,
                         const Vec3d& c, bool skipP)
{
    const Vec3d e1 = b - a, e2 = c - a, d = q - p;
    const Vec3d h = d.cross(e2);
    const double det = e1.dot(h);
    if (!(std::abs(det) > 1e-12 * e1.length() * e2.length() * d.length())) return false;
    const double inv = 1.0 / det;
    const Vec3d s = p - a;
    const double u = s.dot(h) * inv;
    if (u < 0.0 || u > 1.0) return false;
    const Vec3d qv = s.cross(e1);
    const double v = d.dot(qv) * inv;
    if (v < 0.0 || u + v > 1.0) return false;
    const double t = e2.dot(qv) * inv;
    return t >= (skipP ? 1e-9 : 0.0) && t <= 1.0;
}

/// Triangles i, j cross each other (beyond a shared vertex). Pairs sharing an edge are never
/// reported: the sector rule keeps them on opposite sides of it.
bool trianglesCross(const std::vector<Vec3d>& X, const Tri& A, const Tri& B)
{
    int shared = 0;
    std::uint32_t sv = 0;
    for (std::uint32_t a : A)
        for (std::uint32_t b : B)
            if (a == b) { ++shared; sv = a; }
    if (shared >= 2) return false;
    for (int k = 0; k < 2; ++k) {
        const Tri& S = k ? B : A;
        const Tri& T = k ? A : B;
        for (int i = 0; i < 3; ++i) {
            std::uint32_t p = S[i], q = S[(i + 1) % 3];
            if (shared && q == sv) std::swap(p, q);   // the shared vertex first
            if (segmentHitsTriangle(X[p], X[q], X[T[0]], X[T[1]], X[T[2]], shared && p == sv))
                return true;
        }
    }
    return false;
}

/// All crossing pairs (indices into @a tris, sorted), through a uniform grid of triangle boxes
/// (cell: twice the mean edge length). Parallel over cells; the sorted result is deterministic.
std::vector<std::pair<std::uint32_t, std::uint32_t>>
crossingPairs(const std::vector<Vec3d>& X, const std::vector<Tri>& tris)
{
    using Pair = std::pair<std::uint32_t, std::uint32_t>;
    std::vector<Pair> result;
    if (tris.size() < 2) return result;
    double sum = 0.0;
    for (const Tri& t : tris) sum += (X[t[1]] - X[t[0]]).length();
    const double cell = 2.0 * sum / double(tris.size());
    if (!(cell > 0.0)) return result;
    auto key = [cell](double x) { return std::int64_t(std::floor(x / cell)); };
    struct Entry
    {
        std::uint64_t cell;
        std::uint32_t tri;
        bool operator<(const Entry& o) const { return cell != o.cell ? cell < o.cell : tri < o.tri; }
    };
    std::vector<Vec3d> blo(tris.size()), bhi(tris.size());
    std::vector<std::vector<Entry>> parts((tris.size() + 4095) / 4096);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, parts.size(), 1),
                      [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t b = r.begin(); b != r.end(); ++b) {
            const std::size_t end = std::min(tris.size(), (b + 1) * 4096);
            for (std::size_t i = b * 4096; i < end; ++i) {
                Vec3d lo = X[tris[i][0]], hi = lo;
                for (int k = 1; k < 3; ++k) {
                    lo = openvdb::math::minComponent(lo, X[tris[i][k]]);
                    hi = openvdb::math::maxComponent(hi, X[tris[i][k]]);
                }
                blo[i] = lo;
                bhi[i] = hi;
                const std::int64_t x0 = key(lo.x()), x1 = key(hi.x()), y0 = key(lo.y()),
                                   y1 = key(hi.y()), z0 = key(lo.z()), z1 = key(hi.z());
                if ((x1 - x0 + 1) * (y1 - y0 + 1) * (z1 - z0 + 1) > 1000000) continue;
                for (std::int64_t x = x0; x <= x1; ++x)
                    for (std::int64_t y = y0; y <= y1; ++y)
                        for (std::int64_t z = z0; z <= z1; ++z) {
                            const std::uint64_t h = (std::uint64_t(x + (1 << 20)) << 42) ^
                                                    (std::uint64_t(y + (1 << 20)) << 21) ^
                                                    std::uint64_t(z + (1 << 20));
                            parts[b].push_back({h, std::uint32_t(i)});
                        }
            }
        }
    });
    std::vector<Entry> entries;
    for (auto& p : parts) entries.insert(entries.end(), p.begin(), p.end());
    tbb::parallel_sort(entries.begin(), entries.end());
    std::vector<std::size_t> starts;
    for (std::size_t i = 0; i < entries.size(); ++i)
        if (i == 0 || entries[i].cell != entries[i - 1].cell) starts.push_back(i);
    starts.push_back(entries.size());
    std::vector<std::vector<Pair>> found(starts.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, starts.size() - 1, 256),
                      [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t c = r.begin(); c != r.end(); ++c)
            for (std::size_t i = starts[c]; i < starts[c + 1]; ++i)
                for (std::size_t j = i + 1; j < starts[c + 1]; ++j) {
                    const std::uint32_t a = entries[i].tri, b = entries[j].tri;
                    // Boxes must overlap; the pair is tested only in the cell holding the
                    // low corner of the overlap, so each pair once.
                    const Vec3d lo = openvdb::math::maxComponent(blo[a], blo[b]), hi = openvdb::math::minComponent(bhi[a], bhi[b]);
                    if (lo.x() > hi.x() || lo.y() > hi.y() || lo.z() > hi.z()) continue;
                    const std::uint64_t h = (std::uint64_t(key(lo.x()) + (1 << 20)) << 42) ^
                                            (std::uint64_t(key(lo.y()) + (1 << 20)) << 21) ^
                                            std::uint64_t(key(lo.z()) + (1 << 20));
                    if (h != entries[i].cell) continue;
                    if (trianglesCross(X, tris[a], tris[b])) found[c].push_back({std::min(a, b), std::max(a, b)});
                }
    });
    for (auto& f : found) result.insert(result.end(), f.begin(), f.end());
    std::sort(result.begin(), result.end());
    result.erase(std::unique(result.begin(), result.end()), result.end());
    return result;
}

/// The mesh under construction with the acceptance rules of step 2. Triangles can be removed
/// (repair); removed ones stay in the array as dead entries until compacted().
class MeshBuilder
{
public:
    MeshBuilder(const Particles& P, const std::vector<Frame>& frames)
        : mP(P), mFrames(frames), mSectors(P.size()), mIncident(P.size())
    {
    }

    void reserve(std::size_t triangles)
    {
        mTris.reserve(triangles);
        mAlive.reserve(triangles);
    }

    /// Angle of particle b around particle a, in a's tangent frame.
    double angle(std::uint32_t a, std::uint32_t b) const
    {
        const Vec3d d = mP.positions[b] - mP.positions[a];
        return std::atan2(d.dot(mFrames[a].v), d.dot(mFrames[a].u));
    }

    /// Sector (start, width) of triangle (a, b, c) at a; width <= 0 when not CCW about a.
    std::pair<double, double> sector(std::uint32_t a, std::uint32_t b, std::uint32_t c) const
    {
        const double tb = angle(a, b), tc = angle(a, c);
        double w = tc - tb;
        if (w <= -kPi) w += kTwoPi;
        if (w > kPi) w -= kTwoPi;
        return {tb, w};
    }

    bool sectorFree(std::uint32_t a, double s, double w) const
    {
        for (const auto& sw : mSectors[a]) {
            double d = s - sw.first;   // start of the new sector relative to the old one
            d = std::fmod(d, kTwoPi);
            if (d < 0.0) d += kTwoPi;
            // Open arcs [0, sw.second] and [d, d + w] on the circle.
            if (d < sw.second - kAngleEps) return false;
            if (d + w > kTwoPi + kAngleEps) return false;
        }
        return true;
    }

    bool edgeFree(std::uint32_t a, std::uint32_t b) const { return triangleWith(a, b) < 0; }
    bool edgeExists(std::uint32_t a, std::uint32_t b) const
    {
        return !edgeFree(a, b) || !edgeFree(b, a);
    }

    /// All rules of step 2 for triangle t (CCW about the outward normal).
    using Sectors = std::array<std::pair<double, double>, 3>;

    /// All rules of step 2 for triangle t (CCW about the outward normal); on success the
    /// sectors at its corners are in @a sw (for add()).
    bool canAdd(const Tri& t, Sectors* swOut = nullptr) const
    {
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) return false;
        for (int i = 0; i < 3; ++i)
            if (!edgeFree(t[i], t[(i + 1) % 3])) return false;
        Sectors sw;
        for (int i = 0; i < 3; ++i) {
            sw[i] = sector(t[i], t[(i + 1) % 3], t[(i + 2) % 3]);
            if (!(sw[i].second > kAngleEps) || sw[i].second >= kPi - kAngleEps) return false;
            if (!sectorFree(t[i], sw[i].first, sw[i].second)) return false;
        }
        if (swOut) *swOut = sw;
        return true;
    }

    void add(const Tri& t, const Sectors* sw = nullptr)
    {
        const auto id = std::uint32_t(mTris.size());
        mTris.push_back(t);
        mAlive.push_back(1);
        for (int i = 0; i < 3; ++i) {
            mSectors[t[i]].push_back(sw ? (*sw)[i] : sector(t[i], t[(i + 1) % 3], t[(i + 2) % 3]));
            mIncident[t[i]].push_back(id);
        }
    }

    void remove(std::uint32_t id)
    {
        if (!mAlive[id]) return;
        mAlive[id] = 0;
        const Tri& t = mTris[id];
        for (int i = 0; i < 3; ++i) {
            auto& inc = mIncident[t[i]];
            for (std::size_t k = 0; k < inc.size(); ++k)
                if (inc[k] == id) {
                    inc.erase(inc.begin() + std::ptrdiff_t(k));
                    mSectors[t[i]].erase(mSectors[t[i]].begin() + std::ptrdiff_t(k));
                    break;
                }
        }
    }

    /// Undo the last @a n additions.
    void removeLast(std::size_t n)
    {
        for (std::size_t k = 0; k < n; ++k) {
            remove(std::uint32_t(mTris.size() - 1));
            mTris.pop_back();
            mAlive.pop_back();
        }
    }

    bool alive(std::uint32_t id) const { return mAlive[id] != 0; }
    const std::vector<Tri>& triangles() const { return mTris; }   // dead entries included
    const std::vector<std::uint32_t>& incident(std::uint32_t v) const { return mIncident[v]; }
    bool referenced(std::uint32_t v) const { return !mIncident[v].empty(); }
    /// The live triangle holding half-edge a->b, or -1 (a scan of a's few triangles).
    std::int64_t triangleWith(std::uint32_t a, std::uint32_t b) const
    {
        for (std::uint32_t id : mIncident[a]) {
            const Tri& t = mTris[id];
            const int i = t[0] == a ? 0 : (t[1] == a ? 1 : 2);
            if (t[(i + 1) % 3] == b) return std::int64_t(id);
        }
        return -1;
    }

    /// The live triangles, in order of acceptance.
    std::vector<Tri> compacted() const
    {
        std::vector<Tri> out;
        out.reserve(mTris.size());
        for (std::size_t i = 0; i < mTris.size(); ++i)
            if (mAlive[i]) out.push_back(mTris[i]);
        return out;
    }

private:
    const Particles& mP;
    const std::vector<Frame>& mFrames;
    std::vector<Tri> mTris;
    std::vector<char> mAlive;
    std::vector<std::vector<std::pair<double, double>>> mSectors;   // per vertex, aligned with
    std::vector<std::vector<std::uint32_t>> mIncident;              // its incident triangles
};

/// Step 3: trace the boundary loops of the mesh and close holes and pockets.
class HoleRepair
{
public:
    HoleRepair(const Particles& P, const Web& web, const std::vector<std::uint8_t>& border,
               MeshBuilder& mesh, const TriangulationSettings& s, TriangulationStats& stats)
        : mP(P), mWeb(web), mBorder(border), mMesh(mesh), mSettings(s), mStats(stats)
    {
    }

    /// Rounds of: uncover unreferenced particles, trace loops, fill them. A particle left in no
    /// triangle (its star was outvoted, or neighbors' triangles were accepted over it) first has
    /// the triangles covering it removed, so that it lies inside a hole; a hole that encloses
    /// such a particle is closed by a fan around it (the paper's star), others by the DP fill.
    void run()
    {
        const std::size_t maxRounds = 16;
        for (std::size_t round = 0; round < maxRounds; ++round) {
            const bool last = round + 1 == maxRounds;
            const std::size_t uncovered = last ? 0 : uncover();
            mStats.holesLeftOpen = 0;
            mStats.domainBoundaryLoops = 0;
            mFailed.clear();
            traceAndFill();
            if (last) break;
            if (!mFailed.empty()) {
                erode();
                continue;
            }
            if (uncovered > 0 && anyUnreferencedNearMesh()) continue;
            if (removeIntersections() == 0) break;
        }
    }

private:
    /// Loops that could not be closed get room: every triangle touching one of their vertices
    /// is removed, and the larger hole is tried again in the next round (this also dissolves
    /// small islands inside a hole, whose two loops no polygon fill can join).
    void erode()
    {
        std::vector<std::uint32_t> ids;
        for (const auto& loop : mFailed)
            for (std::uint32_t v : loop)
                for (std::uint32_t id : mMesh.incident(v)) ids.push_back(id);
        std::sort(ids.begin(), ids.end());
        ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
        for (std::uint32_t id : ids) mMesh.remove(id);
    }

    /// Removes both triangles of every crossing pair; the holes are closed in the next round.
    /// Returns the number of pairs.
    std::size_t removeIntersections()
    {
        std::vector<Tri> live;
        std::vector<std::uint32_t> ids;
        const auto& tris = mMesh.triangles();
        for (std::uint32_t id = 0; id < tris.size(); ++id)
            if (mMesh.alive(id)) {
                live.push_back(tris[id]);
                ids.push_back(id);
            }
        const auto pairs = crossingPairs(mP.positions, live);
        for (const auto& pr : pairs) {
            mMesh.remove(ids[pr.first]);
            mMesh.remove(ids[pr.second]);
        }
        mStats.intersectionsRemoved += pairs.size();
        return pairs.size();
    }

    bool anyUnreferencedNearMesh() const
    {
        for (std::uint32_t p = 0; p < mP.size(); ++p)
            if (!mMesh.referenced(p))
                for (std::uint32_t q : mWeb[p])
                    if (mMesh.referenced(q)) return true;
        return false;
    }

    /// True when particle p projects into triangle id along its normal (within 2 sigma_p, on the
    /// same side of the sheet).
    bool covers(std::uint32_t id, std::uint32_t p) const
    {
        const Tri& t = mMesh.triangles()[id];
        const Vec3d& x = mP.positions[p];
        const Vec3d& a = mP.positions[t[0]];
        const Vec3d& b = mP.positions[t[1]];
        const Vec3d& c = mP.positions[t[2]];
        Vec3d n = (b - a).cross(c - a);
        const double area2 = n.length();
        if (!(area2 > 0.0)) return false;
        n /= area2;
        if (n.dot(mP.normals[p]) <= 0.0) return false;
        const double dist = (x - a).dot(n);
        if (std::abs(dist) > 2.0 * mP.radius[p]) return false;
        const Vec3d y = x - n * dist;
        const double wa = (b - y).cross(c - y).dot(n), wb = (c - y).cross(a - y).dot(n),
                     wc = (a - y).cross(b - y).dot(n);
        const double tol = -1e-9 * area2;
        return wa >= tol && wb >= tol && wc >= tol;
    }

    /// Adds every triangle of @a tris in order, or none: stops at the first that breaks the
    /// mesh's rules (or, with @a checkFacing, faces inward) and takes back what it added.
    bool addAll(const std::vector<Tri>& tris, bool checkFacing)
    {
        std::size_t added = 0;
        for (const Tri& t : tris) {
            if ((checkFacing && !facesOutward(mP, t)) || !mMesh.canAdd(t)) {
                mMesh.removeLast(added);
                return false;
            }
            mMesh.add(t);
            ++added;
        }
        return true;
    }

    /// Replaces the triangles @a cavity by a fan around particle p over the cavity's border, if
    /// every fan triangle passes the rules; otherwise leaves the mesh as it was.
    /// On failure the triangles are restored under new ids, written back into @a cavity.
    bool insert(std::uint32_t p, std::vector<std::uint32_t>& cavity)
    {
        std::vector<Tri> old;
        for (std::uint32_t id : cavity) old.push_back(mMesh.triangles()[id]);
        std::vector<std::pair<std::uint32_t, std::uint32_t>> border;
        for (const Tri& t : old)
            for (int i = 0; i < 3; ++i) {
                const std::uint32_t a = t[i], b = t[(i + 1) % 3];
                const std::int64_t nb = mMesh.triangleWith(b, a);
                if (nb < 0 || std::find(cavity.begin(), cavity.end(), std::uint32_t(nb)) == cavity.end())
                    border.emplace_back(a, b);
            }
        for (std::uint32_t id : cavity) mMesh.remove(id);
        std::vector<Tri> fanTris;
        for (const auto& e : border) fanTris.push_back({p, e.first, e.second});
        if (addAll(fanTris, /*checkFacing=*/true)) {
            mStats.holeTriangles += fanTris.size();
            return true;
        }
        for (std::size_t k = 0; k < old.size(); ++k) {
            cavity[k] = std::uint32_t(mMesh.triangles().size());
            mMesh.add(old[k]);
        }
        return false;
    }

    /// Removes the triangles that cover unreferenced particles (p projects into the triangle
    /// along its normal, within 2 sigma_p, same side). Returns the number removed.
    std::size_t uncover()
    {
        std::size_t changed = 0;
        std::vector<std::uint32_t> cand, lonely;
        for (std::uint32_t p = 0; p < mP.size(); ++p) {
            if (mMesh.referenced(p)) continue;
            cand.clear();
            for (std::uint32_t q : mWeb[p]) {   // triangles within two web steps
                for (std::uint32_t id : mMesh.incident(q)) cand.push_back(id);
                for (std::uint32_t r : mWeb[q])
                    for (std::uint32_t id : mMesh.incident(r)) cand.push_back(id);
            }
            if (uncoverOne(p, cand)) ++changed;
            else lonely.push_back(p);
        }
        if (lonely.empty()) return changed;
        // Particles whose web does not reach the triangles over them (a void bridged by the
        // hole fill): look the triangles up in a grid of their bounding boxes.
        double cell = 0.0;
        for (std::uint32_t p : lonely) cell = std::max(cell, 2.0 * mP.radius[p]);
        auto key = [cell](const Vec3d& x, int k) { return std::int64_t(std::floor(x[k] / cell)); };
        std::unordered_map<std::int64_t, std::vector<std::uint32_t>> grid;
        auto hash = [](std::int64_t i, std::int64_t j, std::int64_t k) {
            return (i * 73856093) ^ (j * 19349663) ^ (k * 83492791);
        };
        const auto& tris = mMesh.triangles();
        for (std::uint32_t id = 0; id < tris.size(); ++id) {
            if (!mMesh.alive(id)) continue;
            Vec3d lo = mP.positions[tris[id][0]], hi = lo;
            for (int i = 1; i < 3; ++i) {
                lo = openvdb::math::minComponent(lo, mP.positions[tris[id][i]]);
                hi = openvdb::math::maxComponent(hi, mP.positions[tris[id][i]]);
            }
            const std::int64_t span = (key(hi, 0) - key(lo, 0) + 1) * (key(hi, 1) - key(lo, 1) + 1) *
                                      (key(hi, 2) - key(lo, 2) + 1);
            if (span > 4096) continue;   // absurdly large triangle: skip
            for (std::int64_t i = key(lo, 0); i <= key(hi, 0); ++i)
                for (std::int64_t j = key(lo, 1); j <= key(hi, 1); ++j)
                    for (std::int64_t k = key(lo, 2); k <= key(hi, 2); ++k) grid[hash(i, j, k)].push_back(id);
        }
        for (std::uint32_t p : lonely) {
            const Vec3d& x = mP.positions[p];
            auto it = grid.find(hash(key(x, 0), key(x, 1), key(x, 2)));
            if (it == grid.end()) continue;
            cand = it->second;
            if (uncoverOne(p, cand)) ++changed;
        }
        return changed;
    }

    /// Finds the triangles among @a cand covering unreferenced particle p; inserts p into
    /// them (grown to a Bowyer-Watson cavity if possible) or removes them. False if none.
    bool uncoverOne(std::uint32_t p, std::vector<std::uint32_t>& cand)
    {
        std::sort(cand.begin(), cand.end());
        cand.erase(std::unique(cand.begin(), cand.end()), cand.end());
        const Vec3d& x = mP.positions[p];
        std::vector<std::uint32_t> cavity;
        for (std::uint32_t id : cand)
            if (mMesh.alive(id) && covers(id, p)) cavity.push_back(id);
        if (cavity.empty()) return false;
        // Grow the cavity (Bowyer-Watson): neighbors across an edge whose circumscribed
        // (diametral) ball holds p, so that the hole around p is star-shaped from it.
        for (std::size_t k = 0; k < cavity.size() && cavity.size() < 64; ++k) {
            const Tri t = mMesh.triangles()[cavity[k]];
            for (int i = 0; i < 3; ++i) {
                const std::int64_t nb = mMesh.triangleWith(t[(i + 1) % 3], t[i]);
                if (nb < 0 || std::find(cavity.begin(), cavity.end(), std::uint32_t(nb)) != cavity.end())
                    continue;
                const Tri& u = mMesh.triangles()[std::size_t(nb)];
                const Vec3d& a = mP.positions[u[0]];
                const Vec3d ab = mP.positions[u[1]] - a, ac = mP.positions[u[2]] - a;
                const Vec3d n = ab.cross(ac);
                const double n2 = n.lengthSqr();
                if (!(n2 > 0.0) || n.dot(mP.normals[p]) <= 0.0) continue;
                const Vec3d cc = a + (n.cross(ab) * ac.lengthSqr() + ac.cross(n) * ab.lengthSqr()) / (2.0 * n2);
                if ((x - cc).lengthSqr() < (a - cc).lengthSqr()) cavity.push_back(std::uint32_t(nb));
            }
        }
        std::vector<std::size_t> seedAt;   // positions in cavity (ids change on restore)
        for (std::size_t k = 0; k < cavity.size(); ++k)
            if (covers(cavity[k], p)) seedAt.push_back(k);
        if (insert(p, cavity)) return true;
        std::vector<std::uint32_t> seeds;
        for (std::size_t k : seedAt) seeds.push_back(cavity[k]);
        if (insert(p, seeds)) return true;
        for (std::uint32_t id : seeds) mMesh.remove(id);   // left to the hole fill
        return true;
    }

    /// Traces the loops and closes holes and pockets; returns the number closed.
    std::size_t traceAndFill()
    {
        std::size_t filledBefore = mStats.holesFilled;
        // Hole edges: reverses of half-edges without a twin; the hole lies on their left.
        std::vector<std::pair<std::uint32_t, std::uint32_t>> holeEdges;
        const auto& tris = mMesh.triangles();
        for (std::uint32_t id = 0; id < tris.size(); ++id) {
            if (!mMesh.alive(id)) continue;
            const Tri& t = tris[id];
            for (int i = 0; i < 3; ++i) {
                const std::uint32_t a = t[i], b = t[(i + 1) % 3];
                if (mMesh.edgeFree(b, a)) holeEdges.emplace_back(b, a);
            }
        }
        std::sort(holeEdges.begin(), holeEdges.end());
        if (holeEdges.empty()) return 0;
        std::unordered_map<std::uint32_t, std::vector<std::uint32_t>> out;   // from -> tos
        for (const auto& e : holeEdges) out[e.first].push_back(e.second);
        std::unordered_set<std::uint64_t> visited;

        std::vector<std::vector<std::uint32_t>> loops;
        for (const auto& e0 : holeEdges) {
            if (visited.count(edgeKey(e0.first, e0.second))) continue;
            std::vector<std::uint32_t> loop;
            std::uint32_t u = e0.first, v = e0.second;
            visited.insert(edgeKey(u, v));
            loop.push_back(u);
            bool closed = false;
            for (std::size_t guard = 0; guard <= holeEdges.size(); ++guard) {
                loop.push_back(v);
                // At v the mesh turns counter-clockwise from u; the gap is clockwise from u.
                const double tu = mMesh.angle(v, u);
                std::uint32_t best = 0;
                double bestTurn = std::numeric_limits<double>::infinity();
                bool found = false;
                for (std::uint32_t w : out[v]) {
                    double turn = std::fmod(tu - mMesh.angle(v, w), kTwoPi);
                    if (turn <= 0.0) turn += kTwoPi;
                    if (turn < bestTurn || (turn == bestTurn && w < best)) {
                        bestTurn = turn;
                        best = w;
                        found = true;
                    }
                }
                if (!found) break;
                const std::uint64_t k = edgeKey(v, best);
                if (k == edgeKey(e0.first, e0.second)) { closed = true; break; }
                if (visited.count(k)) break;
                visited.insert(k);
                u = v;
                v = best;
            }
            loop.pop_back();   // the start vertex, reached again
            if (!closed || loop.size() < 3) {
                ++mStats.holesLeftOpen;
                mFailed.push_back(loop);
                continue;
            }
            loops.push_back(std::move(loop));
        }

        for (const auto& loop : loops) {
            const std::size_t m = loop.size();
            std::vector<char> kind(m);   // 1: boundary kind (both ends onBoundary)
            std::size_t nBoundary = 0;
            for (std::size_t i = 0; i < m; ++i) {
                kind[i] = onBoundary(loop[i]) && onBoundary(loop[(i + 1) % m]);
                nBoundary += kind[i];
            }
            if (nBoundary == m) {
                ++mStats.domainBoundaryLoops;
                continue;
            }
            if (nBoundary == 0) {
                fill(loop, false);
                continue;
            }
            // Pockets: maximal runs of interior edges between boundary-kind edges.
            std::size_t start = 0;
            while (!kind[start]) ++start;   // a boundary-kind edge; runs begin after it
            for (std::size_t k = 1; k <= m; ++k) {
                const std::size_t i = (start + k) % m;
                if (kind[i] || !kind[(i + m - 1) % m]) continue;   // i: first edge of a run
                std::vector<std::uint32_t> poly{loop[i]};
                std::size_t j = i;
                while (!kind[j]) {
                    j = (j + 1) % m;
                    poly.push_back(loop[j]);
                }
                if (poly.front() == poly.back()) {
                    poly.pop_back();
                    fill(poly, false);
                } else if (thinPocket(poly)) {
                    fill(poly, true);
                } else {
                    ++mStats.domainBoundaryLoops;   // a wide run: the border itself
                }
            }
        }
        return mStats.holesFilled - filledBefore;
    }

    bool onBoundary(std::uint32_t i) const { return mBorder[i] != 0; }

    /// A pocket is closed only when it is a sliver along the border: at most 8 edges, every
    /// vertex within 2 sigma of the chord (one particle spacing: a particle that the
    /// repulsion from its border neighbors pushed one row inward, about 1.25 sigma from the
    /// face, lies up to ~1.8 sigma from the chord). Anything wider is taken to be the surface's
    /// own border (never capped).
    bool thinPocket(const std::vector<std::uint32_t>& poly) const
    {
        if (poly.size() > 9) return false;
        const Vec3d& a = mP.positions[poly.front()];
        const Vec3d ab = mP.positions[poly.back()] - a;
        const double l2 = ab.lengthSqr();
        for (std::size_t i = 1; i + 1 < poly.size(); ++i) {
            const Vec3d ap = mP.positions[poly[i]] - a;
            const double t = l2 > 0.0 ? std::clamp(ap.dot(ab) / l2, 0.0, 1.0) : 0.0;
            if ((ap - ab * t).length() > 2.0 * mP.radius[poly[i]]) return false;
        }
        return true;
    }

    /// Triangulate the polygon (hole on its left) maximising the smallest angle. With
    /// @a chord the closing edge back->front is new (a pocket at the boundary).
    void fill(const std::vector<std::uint32_t>& poly, bool chord)
    {
        const std::size_t m = poly.size();
        if (fan(poly, chord)) return;
        if (m < 3 || m > mSettings.maxHoleVertices) {
            failed(poly, chord);
            return;
        }
        std::vector<Tri> tris;
        const auto scoreOf = [&](std::size_t i, std::size_t k, std::size_t j) {
            return triangleScore(poly, i, k, j, chord);
        };
        if (maxMinAngleFill(poly, scoreOf, tris) < 0.0) {
            failed(poly, chord);
            return;
        }
        if (!addAll(tris, /*checkFacing=*/false)) {   // the split scores checked the facing
            failed(poly, chord);
            return;
        }
        ++mStats.holesFilled;
        mStats.holeTriangles += tris.size();
    }

    /// A loop left open; holes (not pockets, which touch the border) are eroded next round.
    void failed(const std::vector<std::uint32_t>& poly, bool pocket)
    {
        ++mStats.holesLeftOpen;
        if (!pocket) mFailed.push_back(poly);
    }

    /// Closes the polygon with a star around an unreferenced web neighbor of its vertices, the
    /// first (by id) for which every triangle passes the rules. With @a chord (a pocket) and an
    /// onBoundary center the chord is not closed: the center joins the border instead.
    bool fan(const std::vector<std::uint32_t>& poly, bool chord)
    {
        std::vector<std::uint32_t> centers;
        for (std::uint32_t v : poly)
            for (std::uint32_t q : mWeb[v])
                if (!mMesh.referenced(q)) centers.push_back(q);
        std::sort(centers.begin(), centers.end());
        centers.erase(std::unique(centers.begin(), centers.end()), centers.end());
        const std::size_t m = poly.size();
        for (std::uint32_t p : centers) {
            std::vector<Tri> tris;
            for (std::size_t i = 0; i + 1 < m; ++i) tris.push_back({p, poly[i], poly[i + 1]});
            if (!chord || !onBoundary(p)) tris.push_back({p, poly[m - 1], poly[0]});
            if (addAll(tris, /*checkFacing=*/true)) {
                ++mStats.holesFilled;
                mStats.holeTriangles += tris.size();
                return true;
            }
        }
        return false;
    }

    /// Smallest angle of triangle (poly[i], poly[k], poly[j]), or -1 when it may not be used.
    double triangleScore(const std::vector<std::uint32_t>& poly, std::size_t i, std::size_t k,
                         std::size_t j, bool chord) const
    {
        const std::size_t m = poly.size();
        const Tri t{poly[i], poly[k], poly[j]};
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) return -1.0;
        // Diagonals (and a pocket's chord) must be new edges.
        auto isSide = [&](std::size_t a, std::size_t b) {
            return b == a + 1 || (!chord && a == 0 && b == m - 1);
        };
        if (!isSide(i, k) && mMesh.edgeExists(t[0], t[1])) return -1.0;
        if (!isSide(k, j) && mMesh.edgeExists(t[1], t[2])) return -1.0;
        if (!isSide(i, j) && mMesh.edgeExists(t[0], t[2])) return -1.0;
        const Vec3d& a = mP.positions[t[0]];
        const Vec3d& b = mP.positions[t[1]];
        const Vec3d& c = mP.positions[t[2]];
        if (!facesOutward(mP, t) || !mMesh.canAdd(t)) return -1.0;
        return minAngle(a, b, c);
    }

    const Particles& mP;
    const Web& mWeb;
    const std::vector<std::uint8_t>& mBorder;   // per particle: on the volume's boundary
    MeshBuilder& mMesh;
    const TriangulationSettings& mSettings;
    TriangulationStats& mStats;
    std::vector<std::vector<std::uint32_t>> mFailed;   // loops left open this round
};

/// Step 4: triangle quality. The mesh from steps 2-3 is manifold, outward and free of crossings
/// but keeps the shape of the particle packing: where the particle system has not settled (a
/// particle much closer to one neighbor than to the others, a thin gap) some triangles are
/// needles or caps. Two local, deterministic operations raise the smallest angle; both keep
/// the vertices where they are (the particles lie on the isosurface) and both are taken back
/// unless every rule below holds, so the contract of steps 2-3 is kept:
///
///   a. Flip. For a bad triangle (a, b, c) and the triangle (b, a, d) across one of its edges,
///      the pair is replaced by (a, d, c), (d, b, c) when that raises the smaller of the two
///      triangles' smallest angles (Lawson's max-min rule, which on a plane converges to the
///      Delaunay triangulation; each accepted flip raises the pair's minimum, so the sorted
///      angle list grows lexicographically and the flipping terminates). A flip is accepted
///      only if: a and b keep at least three triangles each and c-d is not yet an edge (no
///      duplicate or non-manifold edge, no two-triangle pinch); both new triangles pass the
///      rules of step 2 (free directed edges, counter-clockwise non-overlapping sectors in the
///      tangent plane of each of their vertices: no fold at a vertex); both face outward
///      (normal agrees with their particles' normals) and are not folded against each other
///      more than the old pair (normals at most 90 degrees apart, or no worse than before);
///      neither crosses a triangle of the mesh (segment-triangle tests against the triangles
///      of the particles near it, from a grid of the particles; the two triangles lie inside the
///      old pair's neighbourhood so nothing farther can be hit).
///   b. Remove a vertex. Flips cannot mend a triangle whose two vertices are much closer to
///      each other than to the rest (any triangulation keeping both has a sliver). For a
///      triangle still under TriangulationSettings::removeBelowDeg after flipping, each of its
///      vertices that is interior (not on the volume's boundary, its triangles one closed fan)
///      is tried: its triangles are removed and its link polygon is re-triangulated by the
///      max-min-angle dynamic programme of the hole fill, under the same rules as a flip
///      (diagonals new, step-2 rules, outward, no duplicate, no crossing). The candidate with
///      the largest smallest angle is kept if it beats the smallest angle of the vertex's old
///      fan; the particle is then left out of the mesh (TriangulationStats::removedVertices).
///      Replacing a closed disk (the fan of k triangles) by a triangulated disk with the same
///      border (k - 2 triangles, k - 3 new diagonals) keeps the surface closed and manifold and
///      its topology: V changes by -1, E by -k + (k - 3) = -3 (spokes out, diagonals in), F by
///      -k + (k - 2) = -2, so V - E + F by -1 + 3 - 2 = 0, and the component stays connected
///      through the border.
///   c. Budget. Removing vertices trades detail for angles, so beyond the triangles under
///      removeBelowDeg (which are always worked on: the contract allows none) the triangles
///      under qualityTargetDeg are worked on, worst first, only while more than
///      maxFractionUnderTarget of all triangles are under it; and no more than
///      maxRemovedFraction of the particles are ever removed (on a badly packed input the
///      worst triangles get the removals, the rest keeps its vertices).
/// Rounds of flipping and removal alternate until a round changes nothing (at most 8). Every
/// step is sequential over a list sorted by (angle, vertex ids): the result does not depend on
/// the thread count.
class QualityRepair
{
public:
    QualityRepair(const Particles& P, const std::vector<std::uint8_t>& border, MeshBuilder& mesh,
                  const TriangulationSettings& s, TriangulationStats& stats)
        : mP(P), mBorder(border), mMesh(mesh), mSettings(s), mStats(stats)
    {
    }

    void run()
    {
        const double target = mSettings.qualityTargetDeg * kPi / 180.0;
        const double removeBelow = mSettings.removeBelowDeg * kPi / 180.0;
        if (!(target > 0.0) || badTriangles(target).empty()) return;   // nothing to mend
        for (int round = 0; round < 8; ++round) {
            std::size_t changed = 0;
            for (int pass = 0; pass < 32; ++pass) {
                const std::size_t f = flipPass(target);
                changed += f;
                if (f == 0) break;
            }
            if (removeBelow > 0.0) changed += removalPass(removeBelow, target, /*budget=*/false);
            if (removeBelow > 0.0 && mSettings.maxFractionUnderTarget < 1.0)
                changed += removalPass(target, target, /*budget=*/true);
            if (changed == 0) break;
        }
    }

private:
    double quality(const Tri& t) const
    {
        return minAngle(mP.positions[t[0]], mP.positions[t[1]], mP.positions[t[2]]);
    }

    /// Live triangles under @a below, worst first (ties by vertex ids): the work list of a
    /// pass. Triangles are named by their vertices: a trial that is taken back restores them
    /// under new ids.
    std::vector<Tri> badTriangles(double below) const
    {
        std::vector<std::pair<double, Tri>> bad;
        const auto& tris = mMesh.triangles();
        for (std::uint32_t id = 0; id < tris.size(); ++id)
            if (mMesh.alive(id)) {
                const double q = quality(tris[id]);
                if (q < below) bad.emplace_back(q, tris[id]);
            }
        std::sort(bad.begin(), bad.end());
        std::vector<Tri> out;
        for (const auto& b : bad) out.push_back(b.second);
        return out;
    }

    /// The id of live triangle @a t, or -1 when it is no longer in the mesh.
    std::int64_t find(const Tri& t) const
    {
        const std::int64_t id = mMesh.triangleWith(t[0], t[1]);   // the half-edge t0 -> t1
        if (id < 0) return -1;
        const Tri& u = mMesh.triangles()[std::size_t(id)];
        return (u[0] == t[2] || u[1] == t[2] || u[2] == t[2]) ? id : -1;
    }

    std::size_t liveTriangles() const
    {
        std::size_t n = 0;
        for (std::uint32_t id = 0; id < mMesh.triangles().size(); ++id) n += mMesh.alive(id);
        return n;
    }

    /// Grid of the live triangles' bounding boxes (cell: twice the mean edge length); triangles
    /// added later are entered by add(), dead ones are skipped when found.
    void buildGrid()
    {
        double sum = 0.0;
        std::size_t count = 0;
        const auto& tris = mMesh.triangles();
        for (std::uint32_t id = 0; id < tris.size(); ++id)
            if (mMesh.alive(id)) {
                sum += (mP.positions[tris[id][1]] - mP.positions[tris[id][0]]).length();
                ++count;
            }
        mCell = count ? 2.0 * sum / double(count) : 0.0;
        if (!(mCell > 0.0)) return;
        for (std::uint32_t id = 0; id < tris.size(); ++id)
            if (mMesh.alive(id)) enter(id);
    }

    /// Cell range of the bounding box of @a t.
    std::array<std::int64_t, 6> cells(const Tri& t) const
    {
        Vec3d lo = mP.positions[t[0]], hi = lo;
        for (int i = 1; i < 3; ++i) {
            lo = openvdb::math::minComponent(lo, mP.positions[t[i]]);
            hi = openvdb::math::maxComponent(hi, mP.positions[t[i]]);
        }
        auto key = [this](double x) { return std::int64_t(std::floor(x / mCell)); };
        return {key(lo.x()), key(lo.y()), key(lo.z()), key(hi.x()), key(hi.y()), key(hi.z())};
    }

    static std::uint64_t hashCell(std::int64_t i, std::int64_t j, std::int64_t k)
    {
        return (std::uint64_t(i + (1 << 20)) << 42) ^ (std::uint64_t(j + (1 << 20)) << 21) ^
               std::uint64_t(k + (1 << 20));
    }

    static std::int64_t span(const std::array<std::int64_t, 6>& c)
    {
        return (c[3] - c[0] + 1) * (c[4] - c[1] + 1) * (c[5] - c[2] + 1);
    }

    void enter(std::uint32_t id)
    {
        const auto c = cells(mMesh.triangles()[id]);
        if (span(c) > 512) {   // a huge triangle (a bridged void): checked against everything
            mLarge.push_back(id);
            return;
        }
        for (std::int64_t i = c[0]; i <= c[3]; ++i)
            for (std::int64_t j = c[1]; j <= c[4]; ++j)
                for (std::int64_t k = c[2]; k <= c[5]; ++k) mGrid[hashCell(i, j, k)].push_back(id);
    }

    /// Adds @a t to the mesh and to the grid.
    void add(const Tri& t, const MeshBuilder::Sectors* sw = nullptr)
    {
        mMesh.add(t, sw);
        if (mGridBuilt && mCell > 0.0) enter(std::uint32_t(mMesh.triangles().size() - 1));
    }

    /// True when triangle @a t (not in the mesh) crosses a live triangle of the mesh.
    bool crossesMesh(const Tri& t)
    {
        if (!mGridBuilt) {   // built on first use: most meshes need few or no changes
            buildGrid();
            mGridBuilt = true;
        }
        if (!(mCell > 0.0)) return true;   // all triangles degenerate: change nothing
        const auto c = cells(t);
        mIds = mLarge;
        if (span(c) > 512) {
            for (std::uint32_t id = 0; id < mMesh.triangles().size(); ++id) mIds.push_back(id);
        } else {
            for (std::int64_t i = c[0]; i <= c[3]; ++i)
                for (std::int64_t j = c[1]; j <= c[4]; ++j)
                    for (std::int64_t k = c[2]; k <= c[5]; ++k) {
                        auto it = mGrid.find(hashCell(i, j, k));
                        if (it != mGrid.end()) mIds.insert(mIds.end(), it->second.begin(), it->second.end());
                    }
        }
        std::sort(mIds.begin(), mIds.end());
        mIds.erase(std::unique(mIds.begin(), mIds.end()), mIds.end());
        for (std::uint32_t id : mIds)
            if (mMesh.alive(id) && trianglesCross(mP.positions, t, mMesh.triangles()[id])) return true;
        return false;
    }

    /// A triangle with the same three vertices is already in the mesh (either orientation).
    bool duplicate(const Tri& t) const
    {
        for (std::uint32_t id : mMesh.incident(t[0])) {
            const Tri& u = mMesh.triangles()[id];
            int same = 0;
            for (std::uint32_t a : u) same += (a == t[1] || a == t[2]);
            if (same == 2) return true;
        }
        return false;
    }

    /// Adds @a tris in order if every one passes the rules (step 2, outward, no duplicate, no
    /// crossing); otherwise adds none.
    bool addChecked(const std::vector<Tri>& tris)
    {
        std::size_t added = 0;
        for (const Tri& t : tris) {
            MeshBuilder::Sectors sw;
            if (!facesOutward(mP, t) || duplicate(t) || !mMesh.canAdd(t, &sw) || crossesMesh(t)) {
                mMesh.removeLast(added);
                return false;
            }
            add(t, &sw);
            ++added;
        }
        return true;
    }

    std::size_t valence(std::uint32_t v) const { return mMesh.incident(v).size(); }

    /// One pass of step a over the bad triangles; returns the number of flips.
    std::size_t flipPass(double target)
    {
        std::size_t flips = 0;
        for (const Tri& bad : badTriangles(target)) {
            const std::int64_t found = find(bad);
            if (found < 0) continue;
            const auto id = std::uint32_t(found);
            const Tri t = mMesh.triangles()[id];
            // The best of the three flips by the max-min rule.
            double bestGain = 0.0;
            int bestEdge = -1;
            for (int e = 0; e < 3; ++e) {
                const std::uint32_t a = t[e], b = t[(e + 1) % 3], c = t[(e + 2) % 3];
                const std::int64_t nb = mMesh.triangleWith(b, a);
                if (nb < 0) continue;
                const Tri& u = mMesh.triangles()[std::size_t(nb)];
                const int ia = u[0] == a ? 0 : (u[1] == a ? 1 : 2);
                const std::uint32_t d = u[(ia + 1) % 3];
                if (d == c || valence(a) <= 3 || valence(b) <= 3 || mMesh.edgeExists(c, d)) continue;
                const double before = std::min(quality(t), quality(u));
                const double after = std::min(quality({a, d, c}), quality({d, b, c}));
                if (after > before + kAngleEps && after - before > bestGain) {
                    bestGain = after - before;
                    bestEdge = e;
                }
            }
            if (bestEdge < 0) continue;
            if (flip(id, bestEdge)) ++flips;
        }
        mStats.flips += flips;
        return flips;
    }

    /// Flips edge @a e of triangle @a id if every rule holds; else leaves the mesh as it was.
    bool flip(std::uint32_t id, int e)
    {
        const Tri t = mMesh.triangles()[id];
        const std::uint32_t a = t[e], b = t[(e + 1) % 3], c = t[(e + 2) % 3];
        const auto nb = std::uint32_t(mMesh.triangleWith(b, a));
        const Tri u = mMesh.triangles()[nb];
        const int ia = u[0] == a ? 0 : (u[1] == a ? 1 : 2);
        const std::uint32_t d = u[(ia + 1) % 3];
        const Tri n1{a, d, c}, n2{d, b, c};
        // Not folded against each other more than the old pair (nor beyond 90 degrees).
        Vec3d o1 = faceNormal(mP, t), o2 = faceNormal(mP, u), f1 = faceNormal(mP, n1),
              f2 = faceNormal(mP, n2);
        const double lo1 = o1.length(), lo2 = o2.length(), lf1 = f1.length(), lf2 = f2.length();
        if (!(lf1 > 0.0 && lf2 > 0.0 && lo1 > 0.0 && lo2 > 0.0)) return false;
        const double oldDot = o1.dot(o2) / (lo1 * lo2), newDot = f1.dot(f2) / (lf1 * lf2);
        if (newDot < std::min(oldDot, 0.0)) return false;
        mMesh.remove(id);
        mMesh.remove(nb);
        if (addChecked({n1, n2})) return true;
        add(t);   // restored under new ids
        add(u);
        return false;
    }

    /// The link of interior vertex v in counter-clockwise order (the border of its fan), or
    /// empty when v is on the volume's boundary or its triangles are not one closed fan.
    std::vector<std::uint32_t> link(std::uint32_t v) const
    {
        std::vector<std::uint32_t> poly;
        if (mBorder[v]) return poly;
        const auto& inc = mMesh.incident(v);
        if (inc.size() < 3) return poly;
        std::unordered_map<std::uint32_t, std::uint32_t> next;   // a -> b for triangles (v, a, b)
        for (std::uint32_t id : inc) {
            const Tri& t = mMesh.triangles()[id];
            const int i = t[0] == v ? 0 : (t[1] == v ? 1 : 2);
            if (!next.emplace(t[(i + 1) % 3], t[(i + 2) % 3]).second) return {};
        }
        const Tri& t0 = mMesh.triangles()[inc.front()];
        const int i0 = t0[0] == v ? 0 : (t0[1] == v ? 1 : 2);
        const std::uint32_t start = t0[(i0 + 1) % 3];
        std::uint32_t x = start;
        do {
            poly.push_back(x);
            auto it = next.find(x);
            if (it == next.end() || poly.size() > inc.size()) return {};
            x = it->second;
        } while (x != start);
        if (poly.size() != inc.size()) return {};
        return poly;
    }

    /// Max-min-angle triangulation of the closed polygon @a poly (hole on its left, i.e. the
    /// link of a removed vertex) under the rules of the hole fill; score -1 when none.
    double bestFill(const std::vector<std::uint32_t>& poly, std::vector<Tri>& out) const
    {
        const std::size_t m = poly.size();
        out.clear();
        if (m < 3 || m > mSettings.maxHoleVertices) return -1.0;
        // Diagonals must be new edges; the polygon's sides (closing side included) exist.
        auto side = [m](std::size_t x, std::size_t y) { return y == x + 1 || (x == 0 && y == m - 1); };
        const auto scoreOf = [&](std::size_t i, std::size_t k, std::size_t j) {
            const Tri t{poly[i], poly[k], poly[j]};
            if ((!side(i, k) && mMesh.edgeExists(t[0], t[1])) ||
                (!side(k, j) && mMesh.edgeExists(t[1], t[2])) ||
                (!side(i, j) && mMesh.edgeExists(t[0], t[2])))
                return -1.0;
            if (!facesOutward(mP, t) || !mMesh.canAdd(t)) return -1.0;
            return quality(t);
        };
        return maxMinAngleFill(poly, scoreOf, out);
    }

    /// The smallest angle of the best re-triangulation of interior vertex v's link (with v
    /// removed) when it beats the smallest angle of v's fan, else -1. The mesh is unchanged.
    double removalScore(std::uint32_t v)
    {
        const std::vector<std::uint32_t> poly = link(v);
        if (poly.empty()) return -1.0;
        const std::vector<std::uint32_t> inc = mMesh.incident(v);
        std::vector<Tri> old;
        double oldQ = kPi;
        for (std::uint32_t id : inc) {
            old.push_back(mMesh.triangles()[id]);
            oldQ = std::min(oldQ, quality(old.back()));
        }
        for (std::uint32_t id : inc) mMesh.remove(id);
        std::vector<Tri> fill;
        const double q = bestFill(poly, fill);
        for (const Tri& t : old) add(t);   // restored under new ids
        return q > oldQ + kAngleEps ? q : -1.0;
    }

    /// Removes interior vertex v and fills its link, if the fill passes every rule; else the
    /// mesh is left as it was. @a underTarget is updated by the change in the number of
    /// triangles under @a target.
    bool remove(std::uint32_t v, double target, std::size_t& underTarget)
    {
        const std::vector<std::uint32_t> poly = link(v);
        if (poly.empty()) return false;
        const std::vector<std::uint32_t> inc = mMesh.incident(v);
        std::vector<Tri> old;
        for (std::uint32_t id : inc) old.push_back(mMesh.triangles()[id]);
        for (std::uint32_t id : inc) mMesh.remove(id);
        std::vector<Tri> fill;
        if (bestFill(poly, fill) >= 0.0 && addChecked(fill)) {
            for (const Tri& t : old) underTarget -= quality(t) < target;
            for (const Tri& t : fill) underTarget += quality(t) < target;
            return true;
        }
        for (const Tri& t : old) add(t);
        return false;
    }

    /// One pass of step b over the triangles under @a below, worst first; with @a budget, only
    /// while more than maxFractionUnderTarget of the triangles are under @a target. Returns the
    /// number of vertices removed.
    std::size_t removalPass(double below, double target, bool budget)
    {
        std::size_t removed = 0;
        std::size_t live = liveTriangles(), under = badTriangles(target).size();
        const double allowed = mSettings.maxFractionUnderTarget;
        const auto cap = std::size_t(mSettings.maxRemovedFraction * double(mP.size()));
        for (const Tri& bad : badTriangles(below)) {
            if (budget && double(under) <= allowed * double(live)) break;
            if (mStats.removedVertices + removed >= cap) break;
            const std::int64_t found = find(bad);
            if (found < 0) continue;
            const Tri t = mMesh.triangles()[std::size_t(found)];
            std::array<std::pair<double, int>, 3> order;
            for (int i = 0; i < 3; ++i) order[std::size_t(i)] = {-removalScore(t[i]), i};
            std::sort(order.begin(), order.end());   // best fill first
            for (const auto& o : order) {
                if (o.first > 0.0) break;   // no fill beats the fan
                if (remove(t[std::size_t(o.second)], target, under)) {
                    ++removed;
                    live -= 2;   // a fan of k triangles becomes a fill of k - 2
                    break;
                }
            }
        }
        mStats.removedVertices += removed;
        return removed;
    }

    const Particles& mP;
    const std::vector<std::uint8_t>& mBorder;
    MeshBuilder& mMesh;
    const TriangulationSettings& mSettings;
    TriangulationStats& mStats;
    bool mGridBuilt = false;
    double mCell = 0.0;
    std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> mGrid;   // cell -> triangle ids
    std::vector<std::uint32_t> mLarge, mIds;
};

void validate(const Particles& P, const TriangulationSettings& s)
{
    const std::size_t n = P.positions.size();
    auto bad = [](const std::string& m) { throw Error(Error::Kind::Input, "triangulate: " + m); };
    if (P.normals.size() != n) bad("particles.normals has " + std::to_string(P.normals.size()) +
                                   " entries for " + std::to_string(n) + " positions");
    if (P.radius.size() != n) bad("particles.radius has " + std::to_string(P.radius.size()) +
                                  " entries for " + std::to_string(n) + " positions");
    if (P.neighbors.size() != n) bad("particles.neighbors has " + std::to_string(P.neighbors.size()) +
                                     " entries for " + std::to_string(n) + " positions");
    if (!P.onBoundary.empty() && P.onBoundary.size() != n)
        bad("particles.onBoundary has " + std::to_string(P.onBoundary.size()) + " entries for " +
            std::to_string(n) + " positions");
    if (n >= std::numeric_limits<std::uint32_t>::max()) bad("too many particles");
    for (std::size_t i = 0; i < n; ++i) {
        const Vec3d& x = P.normals[i];
        const double l = x.length();
        if (!std::isfinite(l) || std::abs(l - 1.0) > 1e-3)
            bad("normal of particle " + std::to_string(i) + " is not a unit vector");
        if (!std::isfinite(P.positions[i].x()) || !std::isfinite(P.positions[i].y()) ||
            !std::isfinite(P.positions[i].z()))
            bad("position of particle " + std::to_string(i) + " is not finite");
        if (!(P.radius[i] > 0.0) || !std::isfinite(P.radius[i]))
            bad("radius of particle " + std::to_string(i) + " is not positive");
        for (std::uint32_t q : P.neighbors[i])
            if (q >= n) bad("neighbor " + std::to_string(q) + " of particle " + std::to_string(i) +
                            " is out of range");
    }
    auto badS = [](const std::string& m) { throw Error(Error::Kind::Settings, "triangulate: " + m); };
    if (!(s.maxCircumradiusFactor > 0.0) || !std::isfinite(s.maxCircumradiusFactor))
        badS("maxCircumradiusFactor must be > 0");
    if (s.maxHoleVertices < 3) badS("maxHoleVertices must be >= 3");
    if (s.grainSize < 1) badS("grainSize must be >= 1");
    if (!(s.frontBlockSize > 0.0) || !std::isfinite(s.frontBlockSize))
        badS("frontBlockSize must be > 0");
    if (!(s.qualityTargetDeg >= 0.0 && s.qualityTargetDeg < 60.0))
        badS("qualityTargetDeg must be in [0, 60)");
    if (!(s.removeBelowDeg >= 0.0 && s.removeBelowDeg <= s.qualityTargetDeg))
        badS("removeBelowDeg must be in [0, qualityTargetDeg]");
    if (!(s.maxFractionUnderTarget >= 0.0 && s.maxFractionUnderTarget <= 1.0))
        badS("maxFractionUnderTarget must be in [0, 1]");
    if (!(s.maxRemovedFraction >= 0.0 && s.maxRemovedFraction <= 1.0))
        badS("maxRemovedFraction must be in [0, 1]");
}

struct Candidate
{
    Tri t;              // rotated so that t[0] is the smallest id (orientation kept)
    std::uint8_t votes;
    double quality;     // smallest angle
};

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
/// else the ring vertex it failed on is dropped (and, for (p, a, b) alone, the pivot fails). The star's outer edges replace a->p->b; a ring particle
/// that was already on a front gets a second node, and the two nodes exchange successors, so
/// that each keeps the free sector on its side (this splits or joins loops where fronts meet);
/// spikes u->v->u (both sides of an edge triangulated) are cancelled. Particles are "used" once
/// in a ring and "done" once on no loop. The next pivot is the successor b (counter-clockwise
/// along the list). Edges between two onBoundary particles are the boundary kind: a node
/// between two of them is never a pivot, so they stay in the list until the rest of it is
/// gone. A loop on which every node failed since the last change is freed (its edges are left
/// to the hole repair), and a new list is begun from the next unused owned particle in id
/// order.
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
        for (std::uint32_t s = 0; s < m; ++s) {
            if (!mOwned[s] || mUsed[s] || mBorder[s]) continue;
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
        if (mBorder[p] && mBorder[a] && mBorder[b]) return false;   // boundary edges: last
        const auto [ta, W] = wedge(n);
        std::vector<std::pair<double, std::uint32_t>> cands;
        for (std::uint32_t q : mWeb[p]) {   // nearest first: ties in angle keep the nearer
            if (q == a || q == b || q == p) continue;
            const double phi = wrap(mMesh->angle(p, q) - ta);
            if (!(phi > kAngleEps && phi < W - kAngleEps)) continue;
            if (mUsed[q] && facing(q, p) < 0) continue;   // done, or its front faces away
            cands.emplace_back(phi, q);
        }
        std::stable_sort(cands.begin(), cands.end(),
                         [](const auto& x, const auto& y) { return x.first < y.first; });
        std::vector<std::uint32_t> ring{a};
        for (const auto& c : cands) ring.push_back(c.second);
        ring.push_back(b);
        dropRing(p, ring);

        const double maxR = mFactor * mLP.radius[p];
        for (;;) {
            std::size_t added = 0, failedAt = ring.size();
            for (std::size_t i = 0; i + 1 < ring.size(); ++i) {
                const Tri t{p, ring[i], ring[i + 1]};
                MeshBuilder::Sectors sw;
                // The size limit keeps stars from bridging gaps. At the volume's boundary,
                // (p, a, b) alone between two onBoundary particles closes the pocket of a
                // particle one row inward (no gap: the border), unless it is a sliver.
                const bool closing = ring.size() == 2 && mBorder[a] && mBorder[b] &&
                                     quality(p, a, b) >= kPi / 6.0;
                if (!facesOutward(mLP, t) || (!closing && circumradius(t) > maxR) ||
                    !mMesh->canAdd(t, &sw)) {
                    failedAt = i;
                    break;
                }
                mMesh->add(t, &sw);
                ++added;
            }
            if (failedAt == ring.size()) break;
            mMesh->removeLast(added);
            if (ring.size() <= 2) return false;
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
        std::vector<int> touched{A, B};
        deleteNode(n);
        int prevNode = A;
        for (std::size_t i = 1; i + 1 < ring.size(); ++i) {
            const std::uint32_t x = ring[i];
            const int old = mUsed[x] ? facing(x, p) : -1;
            mUsed[x] = 1;
            const int m = newNode(x);
            link(prevNode, m);
            prevNode = m;
            touched.push_back(m);
            if (old >= 0) swaps.emplace_back(old, m);
        }
        link(prevNode, B);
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
    Web mWeb;                              // owned particles only, local ids
    std::unique_ptr<MeshBuilder> mMesh;
    std::vector<Node> mNodes;
    std::vector<std::vector<int>> mNodesOf;
    std::vector<int> mPending;
    std::uint64_t mVersion = 1;
    int mNext = -1;
    std::size_t mBudget = 0;
};

/// Step 1-2 of the front method: blocks of frontBlockSize median radii (the spirit of a VDB
/// leaf of the particle bins), one TBB task each, then the seams stitched in a fixed order.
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
    const double edge = settings.frontBlockSize * r[n / 2];
    using Key = std::array<std::int64_t, 3>;
    std::vector<std::pair<Key, std::uint32_t>> keyed(n);
    for (std::uint32_t i = 0; i < n; ++i) {
        Key k;
        for (int a = 0; a < 3; ++a) k[std::size_t(a)] = std::int64_t(std::floor(P.positions[i][a] / edge));
        keyed[i] = {k, i};
    }
    std::sort(keyed.begin(), keyed.end());
    std::vector<std::vector<std::uint32_t>> blocks;
    std::vector<std::uint32_t> blockOf(n);
    for (std::size_t i = 0; i < n; ++i) {
        if (i == 0 || keyed[i].first != keyed[i - 1].first) blocks.emplace_back();
        blocks.back().push_back(keyed[i].second);
        blockOf[keyed[i].second] = std::uint32_t(blocks.size() - 1);
    }
    for (auto& b : blocks) std::sort(b.begin(), b.end());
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

} // namespace

namespace {

TriangleMesh triangulateImpl(const Particles& P, const std::vector<std::uint8_t>& border,
                             const TriangulationSettings& settings, TriangulationStats* statsOut)
{
    TriangulationStats stats;
    const std::size_t n = P.size();
    stats.particles = n;
    stats.method = settings.method;

    auto t0 = std::chrono::steady_clock::now();
    const Web web = symmetricWeb(P, settings.grainSize);
    std::vector<Frame> frames(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, settings.grainSize),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i)
                              frames[i] = makeFrame(P.normals[i]);
                      });
    MeshBuilder mesh(P, frames);
    if (settings.method == TriangulationMethod::Front) {
        // Steps 1-2 of the front method: the paper's edge-list advance per block, stitched.
        frontPass(P, web, frames, border, settings, mesh, stats);
        stats.secondsStars = seconds(t0);
    } else {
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
                                  cands[i].quality = minAngle(P.positions[t[0]], P.positions[t[1]],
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

    // Step 3: repair.
    t0 = std::chrono::steady_clock::now();
    if (settings.repair) HoleRepair(P, web, border, mesh, settings, stats).run();
    stats.secondsRepair = seconds(t0);

    // Step 4: quality.
    t0 = std::chrono::steady_clock::now();
    if (settings.repair) QualityRepair(P, border, mesh, settings, stats).run();
    stats.secondsQuality = seconds(t0);

    TriangleMesh result;
    result.vertices = P.positions;
    result.normals = P.normals;
    result.triangles = mesh.compacted();
    std::vector<char> used(n, 0);
    for (const Tri& t : result.triangles) used[t[0]] = used[t[1]] = used[t[2]] = 1;
    for (char u : used) stats.unreferencedVertices += !u;
    stats.triangles = result.triangles.size();
    if (statsOut) *statsOut = stats;
    return result;
}

} // namespace

TriangleMesh triangulate(const Particles& P, const TriangulationSettings& settings,
                         TriangulationStats* stats)
{
    validate(P, settings);
    std::vector<std::uint8_t> border(P.size(), 0);
    if (!P.onBoundary.empty()) border = P.onBoundary;
    return triangulateImpl(P, border, settings, stats);
}

TriangleMesh triangulate(const Particles& P, const Field& field,
                         const TriangulationSettings& settings, TriangulationStats* stats)
{
    validate(P, settings);
    const std::size_t n = P.size();
    std::vector<std::uint8_t> border(n, 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, settings.grainSize),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          Field::Sampler sampler = field.sampler();
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                              bool b = !P.onBoundary.empty() && P.onBoundary[i];
                              const double d = 0.5 * P.radius[i];
                              for (int k = 0; k < 6 && !b; ++k) {
                                  Vec3d x = P.positions[i];
                                  x[k / 2] += (k % 2 ? d : -d);
                                  b = !sampler.inDomain(x);
                              }
                              border[i] = b ? 1 : 0;
                          }
                      });
    return triangulateImpl(P, border, settings, stats);
}

} // namespace vpi
