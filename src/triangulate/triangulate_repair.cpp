// triangulate_repair.cpp — steps 3-4, common to both primary passes: the local repair that
// makes the contract of triangulate.h hold (holes, pockets, uncovered particles, crossings) and
// the quality repair (flips, vertex removal).
//
//   3. Repair, in rounds until nothing changes (at most 16), each round:
//      a. Uncover: a particle in no triangle (its star was outvoted, or its neighbors'
//         triangles were accepted over it) is inserted where it projects into the mesh: the
//         triangles it projects into, grown Bowyer-Watson style by the neighbors whose
//         circumscribed (diametral) ball holds it, are replaced by a fan around it — the
//         paper's star — if every fan triangle passes the rules of step 2; else with only
//         the covering triangles; else those are removed and step b closes the hole. A
//         particle that nothing covers but that lies beside the mesh's open border (an
//         onBoundary particle no front reached) is joined to it by a fan over one or two
//         border edges between its web neighbors (HoleRepair::attach).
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
//         Holes left open that bound one region together (a closed sheet the primary pass
//         covered with separate patches: each loop is a patch's rim) are joined into one
//         polygon by bridges, web edges between their corners that run into the gap at both
//         ends, and that polygon is filled the same way (HoleRepair::bridgeHoles).
//      c. Erode: a loop that could not be closed (an island inside a hole, a polygon no
//         triangulation fits) loses every triangle touching its vertices, and the larger hole
//         is tried again next round.
//      After a round that uncovered or filled something, while an unreferenced particle is
//      next to the mesh, another round follows (a fill around one of the particles an erosion
//      freed covers the others, which the next round inserts).
//      d. When a round leaves no open hole and inserts nothing, crossing triangle pairs are
//         searched (detail::intersectingPairs, the output contract's own test; only pairs
//         without a common vertex, as the sector rule keeps the others apart: see
//         removeIntersections); both
//         triangles of each pair are removed and the next round closes the holes. The last
//         round only fills.
//   4. Quality (class QualityRepair): Lawson flips of the edges of triangles under
//      qualityTargetDeg that raise the pair's smallest angle, then removal of vertices whose
//      link, re-triangulated by the max-min-angle fill, beats their fan (slivers between two
//      particles much closer to each other than to the rest, which no flip can mend), or of a
//      pair of vertices when no single removal mends a triangle under removeBelowDeg; each
//      change is checked like the repair's (step-2 rules, outward, no duplicate, no crossing)
//      and taken back otherwise, so the guarantees of steps 2-3 survive. Removed particles stay
//      in the vertex array, unreferenced (TriangulationStats::removedVertices).
//
#include "vdb_particle_iso/geometry.h"
#include "vdb_particle_iso/mesh.h"

#include "geometry/triangle_intersection.h"
#include "triangulate/triangulate_internal.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <tuple>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

namespace vpi {
namespace detail {

namespace {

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

inline std::uint64_t edgeKey(std::uint32_t a, std::uint32_t b)
{
    return (std::uint64_t(a) << 32) | b;
}

} // namespace

namespace {

/// Step 3: trace the boundary loops of the mesh and close holes and pockets.
class HoleRepair
{
public:
    HoleRepair(const Particles& P, const Web& web, const std::vector<std::uint8_t>& border,
               const std::vector<std::uint8_t>& onFace, MeshBuilder& mesh,
               const TriangulationSettings& s, TriangulationStats& stats)
        : mP(P), mWeb(web), mBorder(border), mOnFace(onFace), mMesh(mesh), mSettings(s),
          mStats(stats)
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
            mFailedHole.clear();
            const std::size_t filled = traceAndFill();
            if (last) break;
            if (!mFailed.empty()) {
                erode();
                continue;
            }
            if ((uncovered > 0 || filled > 0) && anyUnreferencedNearMesh()) continue;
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
    /// Returns the number of pairs. Pairs that share a vertex are not searched: the sector rule
    /// of step 2 (MeshBuilder::canAdd), which every triangle of the mesh passed and every
    /// triangle tested against it (the quality repair's candidates) passes, keeps them apart.
    /// At a shared vertex p the two triangles' sectors in p's tangent plane are disjoint (they
    /// may share a boundary ray, overlapping by at most kAngleEps), and each is narrower than
    /// pi, so each triangle's projection onto that plane lies in its own wedge from p; a common
    /// point x != p would project into both wedges, hence onto p itself or into their common
    /// ray, and a triangle whose sector is wider than kAngleEps meets the normal line through p
    /// only at p. What is left is two triangles touching along a sliver of kAngleEps at p,
    /// which no test in floating point resolves either. (A shared edge is the same argument at
    /// both of its ends.)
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
        PairSearch search;
        search.sharedVertices = false;   // the sector rule keeps those apart (trianglesIntersect)
        const auto pairs = intersectingPairs(mP.positions, live, search);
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
            if (it != grid.end()) {
                cand = it->second;
                if (uncoverOne(p, cand)) {
                    ++changed;
                    continue;
                }
            }
            if (attach(p)) ++changed;
        }
        return changed;
    }

    /// Particle p lies outside the mesh, beside its open border (nothing covers it; typically
    /// an onBoundary particle the front never reached, in a pocket too wide to be closed by a
    /// chord): it is joined to the mesh by a fan over one or two consecutive border edges
    /// between its web neighbors (hole edges b -> a, a -> c: the triangles (b, a, p) and
    /// (a, c, p)), the best-shaped fan whose triangles pass the rules of step 2 and face
    /// outward (ties by vertex ids). The next fill closes what is left around it. False when
    /// no such fan fits.
    bool attach(std::uint32_t p)
    {
        const auto inWeb = [&](std::uint32_t q) {
            return q != p && std::find(mWeb[p].begin(), mWeb[p].end(), q) != mWeb[p].end();
        };
        // Hole edges (the reverses of half-edges without twin) between web neighbors of p.
        std::vector<std::pair<std::uint32_t, std::uint32_t>> hole;
        for (std::uint32_t a : mWeb[p])
            for (std::uint32_t id : mMesh.incident(a)) {
                const Tri& t = mMesh.triangles()[id];
                const int i = t[0] == a ? 0 : (t[1] == a ? 1 : 2);
                const std::uint32_t b = t[(i + 1) % 3];
                if (mMesh.edgeFree(b, a) && inWeb(b)) hole.emplace_back(b, a);
            }
        std::sort(hole.begin(), hole.end());
        std::vector<Tri> best;
        double bestQ = -1.0;
        const auto consider = [&](std::vector<Tri> fan) {
            double q = kPi;
            for (const Tri& t : fan)
                q = std::min(q, smallestAngle(mP.positions[t[0]], mP.positions[t[1]], mP.positions[t[2]]));
            if (!(q > bestQ || (q == bestQ && fan < best))) return;
            if (!addAll(fan, /*checkFacing=*/true)) return;
            mMesh.removeLast(fan.size());
            bestQ = q;
            best = std::move(fan);
        };
        for (const auto& [b, a] : hole) {
            consider({{b, a, p}});
            for (const auto& [a2, c] : hole)
                if (a2 == a && c != b) consider({{b, a, p}, {a, c, p}});
        }
        if (bestQ < 0.0 || !addAll(best, /*checkFacing=*/true)) return false;
        mStats.holeTriangles += best.size();
        return true;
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
        // Found in parallel (reads only), then sorted: the same list in any order of finding.
        using Edge = std::pair<std::uint32_t, std::uint32_t>;
        const auto& tris = mMesh.triangles();
        std::vector<std::vector<Edge>> parts((tris.size() + 4095) / 4096);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, parts.size(), 1),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                              for (std::size_t c = r.begin(); c != r.end(); ++c) {
                                  const std::size_t end = std::min(tris.size(), (c + 1) * 4096);
                                  for (std::size_t id = c * 4096; id < end; ++id) {
                                      if (!mMesh.alive(std::uint32_t(id))) continue;
                                      const Tri& t = tris[id];
                                      for (int i = 0; i < 3; ++i) {
                                          const std::uint32_t a = t[i], b = t[(i + 1) % 3];
                                          if (mMesh.edgeFree(b, a)) parts[c].emplace_back(b, a);
                                      }
                                  }
                              }
                          });
        std::vector<Edge> holeEdges;
        for (const auto& part : parts) holeEdges.insert(holeEdges.end(), part.begin(), part.end());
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
                mFailedHole.push_back(0);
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
                } else if (thinPocket(poly) || notch(poly)) {
                    fill(poly, true);
                } else {
                    ++mStats.domainBoundaryLoops;   // a wide run: the border itself
                }
            }
        }
        bridgeHoles();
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

    /// A pocket wider than a sliver is the surface's own border only where it runs along the
    /// volume's faces: when the faces are known (mOnFace) and a vertex of the run lies farther
    /// than its repulsion radius from them, the run is a notch the front cut into the sheet (at
    /// a coarse packing the particles one or two rows in from the faces, whose stars were too
    /// large for the front's size limit) and is closed like a pocket.
    bool notch(const std::vector<std::uint32_t>& poly) const
    {
        if (mOnFace.empty()) return false;
        for (std::size_t i = 1; i + 1 < poly.size(); ++i)
            if (!mOnFace[poly[i]]) return true;
        return false;
    }

    /// Triangulate the polygon (hole on its left) maximising the smallest angle. With
    /// @a chord the closing edge back->front is new (a pocket at the boundary).
    void fill(const std::vector<std::uint32_t>& poly, bool chord)
    {
        if (fan(poly, chord)) return;
        if (!fillPolygon(poly, chord, nullptr)) failed(poly, chord);
    }

    /// The dynamic-programming fill of fill(), inserted with the checks of step 2; false (the
    /// mesh unchanged) when none passes. @a sides (or null): the polygon's sides as undirected
    /// edgeKey(min, max), for a polygon that visits a vertex twice (bridgeHoles), whose
    /// diagonals may not repeat a side.
    bool fillPolygon(const std::vector<std::uint32_t>& poly, bool chord,
                     const std::unordered_set<std::uint64_t>* sides)
    {
        const std::size_t m = poly.size();
        if (m < 3 || m > mSettings.maxHoleVertices) return false;
        std::vector<Tri> tris;
        const auto scoreOf = [&](std::size_t i, std::size_t k, std::size_t j) {
            if (sides) {
                const auto isSide = [&](std::size_t a, std::size_t b) {
                    if (b == a + 1 || (a == 0 && b == m - 1)) return false;   // a side itself
                    const std::uint32_t x = poly[a], y = poly[b];
                    return sides->count(edgeKey(std::min(x, y), std::max(x, y))) != 0;
                };
                if (isSide(i, k) || isSide(k, j) || isSide(i, j)) return -1.0;
            }
            return triangleScore(poly, i, k, j, chord);
        };
        if (maxMinAngleFill(poly, scoreOf, tris) < 0.0) return false;
        if (!addAll(tris, /*checkFacing=*/false)) return false;   // the scores checked the facing
        ++mStats.holesFilled;
        mStats.holeTriangles += tris.size();
        return true;
    }

    /// True when the direction from poly[i] to particle @a q lies in the hole's gap at that
    /// corner: clockwise from the predecessor to the successor (the hole lies on the left).
    bool inGap(const std::vector<std::uint32_t>& poly, std::size_t i, std::uint32_t q) const
    {
        const std::size_t m = poly.size();
        const std::uint32_t v = poly[i], prev = poly[(i + m - 1) % m], next = poly[(i + 1) % m];
        if (q == prev || q == next || q == v) return false;
        const double tn = mMesh.angle(v, next);
        auto ccw = [&](std::uint32_t w) {
            double d = std::fmod(mMesh.angle(v, w) - tn, kTwoPi);
            return d < 0.0 ? d + kTwoPi : d;
        };
        const double d = ccw(q);
        return d > kAngleEps && d < ccw(prev) - kAngleEps;
    }

    /// Holes whose fill failed because they bound one region together (islands of mesh in it:
    /// a closed sheet that the primary pass covered with separate patches, each loop the rim
    /// of one) are joined into one polygon by bridges, web edges between two of their corners
    /// that run into the gap at both ends (the keyhole: ... a, b, the other loop once round
    /// from b, b, a, ...), and that polygon is filled by fillPolygon. Loops are added to a
    /// polygon one at a time by the shortest such bridge (ties: the first met along the
    /// polygon) while the polygon keeps within maxHoleVertices, starting from each loop not yet
    /// taken in the order of mFailed; loops whose polygon takes no other loop, or whose fill
    /// fails, stay failed (and are eroded).
    void bridgeHoles()
    {
        std::vector<std::size_t> holes;   // indices into mFailed
        for (std::size_t k = 0; k < mFailed.size(); ++k)
            if (mFailedHole[k]) holes.push_back(k);
        if (holes.size() < 2) return;
        // Corner -> (hole, position) of the failed holes, for the bridges' far ends.
        std::unordered_map<std::uint32_t, std::vector<std::pair<std::size_t, std::size_t>>> at;
        for (std::size_t h = 0; h < holes.size(); ++h)
            for (std::size_t j = 0; j < mFailed[holes[h]].size(); ++j)
                at[mFailed[holes[h]][j]].emplace_back(h, j);
        std::vector<char> taken(holes.size(), 0), closed(mFailed.size(), 0);
        for (std::size_t h0 = 0; h0 < holes.size(); ++h0) {
            if (taken[h0]) continue;
            taken[h0] = 1;
            std::vector<std::uint32_t> poly = mFailed[holes[h0]];
            std::vector<std::size_t> group{h0};
            std::unordered_set<std::uint64_t> sides;
            for (;;) {
                // The shortest bridge poly[i] -> loop h at position j.
                double best = std::numeric_limits<double>::infinity();
                std::size_t bi = 0, bh = 0, bj = 0;
                for (std::size_t i = 0; i < poly.size(); ++i)
                    for (std::uint32_t q : mWeb[poly[i]]) {
                        const auto it = at.find(q);
                        if (it == at.end()) continue;
                        for (const auto& [h, j] : it->second) {
                            if (taken[h] || poly.size() + mFailed[holes[h]].size() + 2 >
                                                mSettings.maxHoleVertices)
                                continue;
                            const double d = (mP.positions[q] - mP.positions[poly[i]]).lengthSqr();
                            if (!(d < best)) continue;
                            if (!inGap(poly, i, q) || !inGap(mFailed[holes[h]], j, poly[i]))
                                continue;
                            best = d;
                            bi = i;
                            bh = h;
                            bj = j;
                        }
                    }
                if (!std::isfinite(best)) break;
                const std::vector<std::uint32_t>& loop = mFailed[holes[bh]];
                const std::uint32_t a = poly[bi], b = loop[bj];
                std::vector<std::uint32_t> joined(poly.begin(),
                                                  poly.begin() + std::ptrdiff_t(bi) + 1);
                for (std::size_t k = 0; k <= loop.size(); ++k)
                    joined.push_back(loop[(bj + k) % loop.size()]);
                joined.push_back(a);
                joined.insert(joined.end(), poly.begin() + std::ptrdiff_t(bi) + 1, poly.end());
                poly = std::move(joined);
                sides.insert(edgeKey(std::min(a, b), std::max(a, b)));
                taken[bh] = 1;
                group.push_back(bh);
            }
            if (group.size() < 2) continue;
            for (std::size_t i = 0; i < poly.size(); ++i) {
                const std::uint32_t x = poly[i], y = poly[(i + 1) % poly.size()];
                sides.insert(edgeKey(std::min(x, y), std::max(x, y)));
            }
            if (!fillPolygon(poly, /*chord=*/false, &sides)) continue;
            mStats.holesFilled += group.size() - 1;   // every loop of the group is closed
            mStats.holesLeftOpen -= group.size();
            for (std::size_t h : group) closed[holes[h]] = 1;
        }
        std::size_t kept = 0;
        for (std::size_t k = 0; k < mFailed.size(); ++k)
            if (!closed[k]) {
                if (kept != k) {
                    mFailedHole[kept] = mFailedHole[k];
                    mFailed[kept] = std::move(mFailed[k]);
                }
                ++kept;
            }
        mFailed.resize(kept);
        mFailedHole.resize(kept);
    }

    /// A loop left open; holes (not pockets, which touch the border) are eroded next round.
    void failed(const std::vector<std::uint32_t>& poly, bool pocket)
    {
        ++mStats.holesLeftOpen;
        if (pocket) return;
        mFailed.push_back(poly);
        mFailedHole.push_back(1);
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
        return smallestAngle(a, b, c);
    }

    const Particles& mP;
    const Web& mWeb;
    const std::vector<std::uint8_t>& mBorder;   // per particle: on the volume's boundary
    const std::vector<std::uint8_t>& mOnFace;   // per particle: near the faces (or empty)
    MeshBuilder& mMesh;
    const TriangulationSettings& mSettings;
    TriangulationStats& mStats;
    std::vector<std::vector<std::uint32_t>> mFailed;   // loops left open this round
    std::vector<char> mFailedHole;   // per loop of mFailed: 1 a hole whose fill failed, 0 a trace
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
///      A vertex on the volume's boundary is tried too when its triangles are one open fan
///      whose two border edges lead to boundary particles l0 and lk (a sliver at the border
///      between two face particles much closer to each other than to the row inside): its
///      link chain l0 .. lk is filled with the new edge lk -> l0 as the border there (k - 1
///      triangles for k; k = 1: the ear is removed and the edge across it becomes the border,
///      if a triangle stays on its other side). V -1, E -(k + 1) + (k - 2) + 1 = -2, F -1:
///      V - E + F unchanged, one border loop as before, and it still runs between boundary
///      particles.
///      A triangle under removeBelowDeg that no single removal mends (two particles much
///      closer to each other than to the ends of the long edge between them: every fill of
///      either link keeps that edge) has the two vertices opposite its longest edge removed
///      together: their two fans are one disk, whose border is filled the same way (V -2,
///      E -6, F -4 on a disk of m border vertices: m + 2 triangles become m - 2; V - E + F
///      unchanged).
///   c. Budget. Removing vertices trades detail for angles, so beyond the triangles under
///      removeBelowDeg (which are always worked on: the contract allows none) the triangles
///      under qualityTargetDeg are worked on, worst first, only while more than
///      maxFractionUnderTarget of all triangles are under it; and no more than
///      maxRemovedFraction of the particles are ever removed (on a badly packed input the
///      worst triangles get the removals, the rest keeps its vertices). Since these removals
///      are spent on the count, the vertex removed for a triangle is the one whose removal
///      takes the most triangles out of those under qualityTargetDeg (then the best fill), and
///      none that takes out none (in a crowded band, such as two surfaces under a voxel apart,
///      the removals then go where they lower the count most).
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
        return smallestAngle(mP.positions[t[0]], mP.positions[t[1]], mP.positions[t[2]]);
    }

    /// Live triangles under @a below, worst first (ties by vertex ids): the work list of a
    /// pass. Triangles are named by their vertices: a trial that is taken back restores them
    /// under new ids.
    std::vector<Tri> badTriangles(double below)
    {
        std::vector<std::pair<double, Tri>> bad;
        const auto& tris = mMesh.triangles();
        // Most triangles are far above @a below: the sine of the smallest angle (twice the area
        // over the two longest sides) decides them without the atan2 of smallestAngle. The
        // threshold sits 1e-6 (relative) above the cache's threshold, far beyond the rounding
        // of either computation, so a triangle that passes it has quality() >= that threshold.
        // The verdict is kept per triangle id (a triangle id names the same triangle until
        // addChecked's removeLast takes it back, which drops its entry): a pass over an
        // unchanged mesh, and the passes below it (removeBelowDeg <= qualityTargetDeg, one cache
        // for both), read it instead of recomputing. Exactly the triangles with quality() <
        // below are kept, as without the cache.
        if (!(below <= mCacheBelow)) {   // a higher threshold than the cache's: start over
            mCacheBelow = below;
            mCache.clear();
        }
        if (mCache.size() < tris.size()) mCache.resize(tris.size(), kUnknown);
        const double s = std::sin(std::min(mCacheBelow * (1.0 + 1e-6), kPi / 3.0));
        const double s2 = mCacheBelow > 0.0 ? s * s : 0.0;
        // The verdicts missing (all of them on the first call) in parallel: each depends on its
        // triangle alone.
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, tris.size(), 4096),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                              for (std::size_t id = r.begin(); id != r.end(); ++id) {
                                  double& q = mCache[id];
                                  if (q != kUnknown || !mMesh.alive(std::uint32_t(id))) continue;
                                  const Tri& t = tris[id];
                                  const Vec3d &a = mP.positions[t[0]], &b = mP.positions[t[1]],
                                              &c = mP.positions[t[2]];
                                  q = smallestAngleSineAtLeast(a, b, c, (b - a).cross(c - a), s2)
                                          ? kGood : quality(t);
                              }
                          });
        for (std::uint32_t id = 0; id < tris.size(); ++id)
            if (mMesh.alive(id) && mCache[id] < below) bad.emplace_back(mCache[id], tris[id]);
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
                for (std::int64_t k = c[2]; k <= c[5]; ++k) mGrid[gridCellKey(i, j, k)].push_back(id);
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
                        auto it = mGrid.find(gridCellKey(i, j, k));
                        if (it != mGrid.end()) mIds.insert(mIds.end(), it->second.begin(), it->second.end());
                    }
        }
        std::sort(mIds.begin(), mIds.end());
        mIds.erase(std::unique(mIds.begin(), mIds.end()), mIds.end());
        for (std::uint32_t id : mIds)
            if (mMesh.alive(id) && !shareVertex(t, mMesh.triangles()[id]) &&
                detail::trianglesIntersect(mP.positions, t, mMesh.triangles()[id]))
                return true;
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
                // Their ids are free again: badTriangles' verdicts on them go too.
                if (mCache.size() > mMesh.triangles().size()) mCache.resize(mMesh.triangles().size());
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

    /// The link of vertex v in counter-clockwise order: for an interior vertex the border of its
    /// fan (one closed fan); for a vertex on the volume's boundary whose triangles are one open
    /// fan (v, l0, l1), ..., (v, l(k-1), lk) between two boundary particles l0 and lk, the chain
    /// l0 .. lk, and @a open is set (removing v then makes lk -> l0 the border there: it stays on
    /// the faces). Empty otherwise.
    std::vector<std::uint32_t> link(std::uint32_t v, bool& open) const
    {
        std::vector<std::uint32_t> poly;
        open = false;
        const auto& inc = mMesh.incident(v);
        if (inc.empty() || (!mBorder[v] && inc.size() < 3)) return poly;
        std::unordered_map<std::uint32_t, std::uint32_t> next;   // a -> b for triangles (v, a, b)
        for (std::uint32_t id : inc) {
            const Tri& t = mMesh.triangles()[id];
            const int i = t[0] == v ? 0 : (t[1] == v ? 1 : 2);
            if (!next.emplace(t[(i + 1) % 3], t[(i + 2) % 3]).second) return {};
        }
        const Tri& t0 = mMesh.triangles()[inc.front()];
        const int i0 = t0[0] == v ? 0 : (t0[1] == v ? 1 : 2);
        std::uint32_t start = t0[(i0 + 1) % 3];
        if (mBorder[v]) {
            // The chain's start is the one link vertex that follows no other.
            std::unordered_set<std::uint32_t> targets;
            for (const auto& ab : next) targets.insert(ab.second);
            std::size_t starts = 0;
            for (const auto& ab : next)
                if (!targets.count(ab.first)) {
                    ++starts;
                    start = ab.first;
                }
            if (starts != 1) return {};
            open = true;
        }
        std::uint32_t x = start;
        do {
            poly.push_back(x);
            auto it = next.find(x);
            if (it == next.end()) {
                if (!open) return {};
                break;   // the chain's end
            }
            if (poly.size() > inc.size()) return {};
            x = it->second;
        } while (x != start);
        if (poly.size() != inc.size() + (open ? 1 : 0)) return {};
        if (open && !(mBorder[poly.front()] && mBorder[poly.back()])) return {};
        return poly;
    }

    /// Max-min-angle triangulation of the closed polygon @a poly (hole on its left, i.e. the
    /// link of a removed vertex) under the rules of the hole fill; score -1 when none. With
    /// @a open the closing side poly[m-1] -> poly[0] is a new edge (the link of a vertex on the
    /// volume's boundary); two vertices then need no triangle (score pi) if the edge between
    /// them keeps a triangle on its other side.
    double bestFill(const std::vector<std::uint32_t>& poly, bool open, std::vector<Tri>& out) const
    {
        const std::size_t m = poly.size();
        out.clear();
        if (open && m == 2) return mMesh.edgeFree(poly[1], poly[0]) ? -1.0 : kPi;
        if (m < 3 || m > mSettings.maxHoleVertices) return -1.0;
        if (open && mMesh.edgeExists(poly[0], poly[m - 1])) return -1.0;
        // Diagonals must be new edges; the polygon's sides (closing side included) exist.
        auto side = [m, open](std::size_t x, std::size_t y) {
            return y == x + 1 || (!open && x == 0 && y == m - 1);
        };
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

    /// The smallest angle of the best re-triangulation of vertex v's link (with v removed) when
    /// it beats the smallest angle of v's fan, else -1; @a gain: how many fewer triangles under
    /// @a target the fill has than the fan. The mesh is unchanged.
    double removalScore(std::uint32_t v, double target, int& gain)
    {
        gain = 0;
        bool open = false;
        const std::vector<std::uint32_t> poly = link(v, open);
        if (poly.empty()) return -1.0;
        const std::vector<std::uint32_t> inc(mMesh.incident(v).begin(), mMesh.incident(v).end());
        std::vector<Tri> old;
        double oldQ = kPi;
        for (std::uint32_t id : inc) {
            old.push_back(mMesh.triangles()[id]);
            oldQ = std::min(oldQ, quality(old.back()));
        }
        for (std::uint32_t id : inc) mMesh.remove(id);
        std::vector<Tri> fill;
        const double q = bestFill(poly, open, fill);
        for (const Tri& t : old) add(t);   // restored under new ids
        for (const Tri& t : old) gain += quality(t) < target;
        for (const Tri& t : fill) gain -= quality(t) < target;
        return q > oldQ + kAngleEps ? q : -1.0;
    }

    /// Removes vertex v and fills its link, if the fill passes every rule; else the mesh is left
    /// as it was. @a underTarget is updated by the change in the number of triangles under
    /// @a target.
    bool remove(std::uint32_t v, double target, std::size_t& underTarget, std::size_t& live)
    {
        bool open = false;
        const std::vector<std::uint32_t> poly = link(v, open);
        if (poly.empty()) return false;
        const std::vector<std::uint32_t> inc(mMesh.incident(v).begin(), mMesh.incident(v).end());
        std::vector<Tri> old;
        for (std::uint32_t id : inc) old.push_back(mMesh.triangles()[id]);
        for (std::uint32_t id : inc) mMesh.remove(id);
        std::vector<Tri> fill;
        if (bestFill(poly, open, fill) >= 0.0 && addChecked(fill)) {
            for (const Tri& t : old) underTarget -= quality(t) < target;
            for (const Tri& t : fill) underTarget += quality(t) < target;
            live = live + fill.size() - old.size();   // k triangles become k - 2 (k - 1: open)
            return true;
        }
        for (const Tri& t : old) add(t);
        return false;
    }

    /// Removes the interior vertices c and d opposite the longest edge of @a t and of the
    /// triangle across it, and fills the border of their two fans together (one disk: the
    /// longest edge goes with them), when that fill beats the smallest angle of the two fans
    /// and passes every rule; else the mesh is left as it was. For two particles much closer to
    /// each other than to the ends of the edge between them, where every fill of one link keeps
    /// the edge. @return true when removed.
    bool removePair(const Tri& t, double target, std::size_t& underTarget, std::size_t& live)
    {
        int e = 0;   // the longest edge t[e] -> t[e + 1]
        for (int k = 1; k < 3; ++k)
            if ((mP.positions[t[(k + 1) % 3]] - mP.positions[t[k]]).lengthSqr() >
                (mP.positions[t[(e + 1) % 3]] - mP.positions[t[e]]).lengthSqr())
                e = k;
        const std::uint32_t a = t[e], b = t[(e + 1) % 3], c = t[(e + 2) % 3];
        const std::int64_t across = mMesh.triangleWith(b, a);
        if (across < 0) return false;
        const Tri& u = mMesh.triangles()[std::size_t(across)];
        const std::uint32_t d = u[0] != a && u[0] != b ? u[0] : u[1] != a && u[1] != b ? u[1] : u[2];
        if (mBorder[c] || mBorder[d] || c == d || mMesh.edgeExists(c, d)) return false;
        // The two fans and the border of their union, counter-clockwise as a link is.
        std::vector<std::uint32_t> ids(mMesh.incident(c).begin(), mMesh.incident(c).end());
        ids.insert(ids.end(), mMesh.incident(d).begin(), mMesh.incident(d).end());
        std::sort(ids.begin(), ids.end());
        ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
        std::unordered_map<std::uint32_t, std::uint32_t> next;
        double oldQ = kPi;
        for (std::uint32_t id : ids) {
            const Tri& x = mMesh.triangles()[id];
            oldQ = std::min(oldQ, quality(x));
            for (int k = 0; k < 3; ++k) {
                const std::uint32_t p = x[k], q = x[(k + 1) % 3];
                const std::int64_t twin = mMesh.triangleWith(q, p);
                if (twin < 0) return false;
                if (std::binary_search(ids.begin(), ids.end(), std::uint32_t(twin))) continue;
                if (p == c || p == d || q == c || q == d || !next.emplace(p, q).second) return false;
            }
        }
        if (next.empty()) return false;
        std::vector<std::uint32_t> poly;
        std::uint32_t x = std::min_element(next.begin(), next.end())->first;   // a fixed start
        const std::uint32_t start = x;
        do {
            poly.push_back(x);
            const auto it = next.find(x);
            if (it == next.end() || poly.size() > next.size()) return false;
            x = it->second;
        } while (x != start);
        if (poly.size() != next.size()) return false;   // not one loop: not a disk
        std::vector<Tri> old;
        for (std::uint32_t id : ids) old.push_back(mMesh.triangles()[id]);
        for (std::uint32_t id : ids) mMesh.remove(id);
        std::vector<Tri> fill;
        const double q = bestFill(poly, false, fill);
        if (q > oldQ + kAngleEps && addChecked(fill)) {
            for (const Tri& o : old) underTarget -= quality(o) < target;
            for (const Tri& f : fill) underTarget += quality(f) < target;
            live = live + fill.size() - old.size();
            return true;
        }
        for (const Tri& o : old) add(o);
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
            // Best fill first; in the budget pass the largest gain first (see c. above).
            std::array<std::tuple<int, double, int>, 3> order;
            for (int i = 0; i < 3; ++i) {
                int gain = 0;
                const double q = removalScore(t[i], target, gain);
                order[std::size_t(i)] = {budget ? -gain : 0, -q, i};
            }
            std::sort(order.begin(), order.end());
            bool done = false;
            for (const auto& [negGain, negQ, i] : order) {
                if (negQ > 0.0) continue;               // no fill beats the fan
                if (budget && negGain >= 0) continue;   // takes no triangle out of the count
                if (remove(t[std::size_t(i)], target, under, live)) {
                    ++removed;
                    done = true;
                    break;
                }
            }
            // A triangle the contract allows none of that no single removal mends: the pair
            // of vertices opposite its longest edge.
            if (!done && !budget && mStats.removedVertices + removed + 2 <= cap &&
                removePair(t, target, under, live))
                removed += 2;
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
    // badTriangles' cache per triangle id: quality(), kGood when the sine test at mCacheBelow
    // passed (quality() >= mCacheBelow), kUnknown when not computed yet.
    static constexpr double kGood = std::numeric_limits<double>::infinity();
    static constexpr double kUnknown = -1.0;
    double mCacheBelow = -1.0;
    std::vector<double> mCache;
    double mCell = 0.0;
    std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> mGrid;   // cell -> triangle ids
    std::vector<std::uint32_t> mLarge, mIds;
};

} // namespace

void repairHoles(const Particles& P, const Web& web, const std::vector<std::uint8_t>& border,
                 const std::vector<std::uint8_t>& onFace, MeshBuilder& mesh,
                 const TriangulationSettings& settings, TriangulationStats& stats)
{
    HoleRepair(P, web, border, onFace, mesh, settings, stats).run();
}

void repairQuality(const Particles& P, const std::vector<std::uint8_t>& border, MeshBuilder& mesh,
                   const TriangulationSettings& settings, TriangulationStats& stats)
{
    QualityRepair(P, border, mesh, settings, stats).run();
}

} // namespace detail
} // namespace vpi
