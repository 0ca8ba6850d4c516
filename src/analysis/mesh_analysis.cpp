// mesh_analysis.cpp — topology, self-intersections and triangle quality of a triangle mesh.
//
// Everything is built from flat arrays with counting sorts filled in triangle order, so that
// every id (edge, component, fan) is a function of the input alone; the parallel loops only
// write to slots they own, and their per-thread lists are merged by sorting or by order-free
// operations (union-find partitions, integer counts).
#include "vdb_particle_iso/mesh_analysis.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/geometry.h"

#include "geometry/triangle_intersection.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

namespace vpi {

namespace {

using Vec3d = openvdb::math::Vec3d;
using Tri = std::array<std::uint32_t, 3>;

constexpr double kZeroAreaTolerance = 1e-12;
constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

void validate(const TriangleMesh& mesh)
{
    const std::size_t nv = mesh.vertices.size();
    const std::size_t nt = mesh.triangles.size();
    if (nt > std::size_t(std::numeric_limits<std::uint32_t>::max() / 3))
        throw Error(Error::Kind::InvalidInput, "mesh has " + std::to_string(nt) +
                                            " triangles, more than the analysis supports (2^32/3)");
    // Find the first bad triangle deterministically: per-range minimum.
    std::size_t firstBad = nt;
    tbb::enumerable_thread_specific<std::size_t> bad(nt);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nt, 1 << 14),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          std::size_t& b = bad.local();
                          for (std::size_t t = r.begin(); t != r.end() && t < b; ++t) {
                              const Tri& tri = mesh.triangles[t];
                              if (tri[0] >= nv || tri[1] >= nv || tri[2] >= nv) {
                                  b = t;
                                  break;
                              }
                          }
                      });
    for (std::size_t b : bad) firstBad = std::min(firstBad, b);
    if (firstBad < nt) {
        const Tri& tri = mesh.triangles[firstBad];
        throw Error(Error::Kind::InvalidInput,
                    "mesh triangle " + std::to_string(firstBad) + " (" + std::to_string(tri[0]) +
                        ", " + std::to_string(tri[1]) + ", " + std::to_string(tri[2]) +
                        ") references a vertex beyond the " + std::to_string(nv) + " vertices");
    }
}

inline bool indexDegenerate(const Tri& t) { return t[0] == t[1] || t[1] == t[2] || t[0] == t[2]; }


/// Collinear within kZeroAreaTolerance (relative to the longest edge), or not finite.
inline bool zeroArea(const Vec3d& a, const Vec3d& b, const Vec3d& c)
{
    if (!a.isFinite() || !b.isFinite() || !c.isFinite()) return true;
    const Vec3d e0 = b - a, e1 = c - a, e2 = c - b;
    const double longest2 = std::max({e0.lengthSqr(), e1.lengthSqr(), e2.lengthSqr()});
    const double cross = e0.cross(e1).length();
    return !(cross > kZeroAreaTolerance * longest2); // also true for longest2 == 0 and NaN
}

/// Per-triangle flags: bit 0 index-degenerate, bit 1 zero-area (only set when bit 0 is not).
std::vector<std::uint8_t> degeneracyFlags(const TriangleMesh& mesh)
{
    const std::size_t nt = mesh.triangles.size();
    std::vector<std::uint8_t> flags(nt, 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nt, 1 << 12),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t t = r.begin(); t != r.end(); ++t) {
                              const Tri& tri = mesh.triangles[t];
                              if (indexDegenerate(tri))
                                  flags[t] = 1;
                              else if (zeroArea(mesh.vertices[tri[0]], mesh.vertices[tri[1]],
                                                mesh.vertices[tri[2]]))
                                  flags[t] = 2;
                          }
                      });
    return flags;
}

/// Union-find with path halving; the root of a set is its smallest element (deterministic).
struct UnionFind
{
    std::vector<std::uint32_t> parent;
    explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
    std::uint32_t find(std::uint32_t x)
    {
        while (parent[x] != x) {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        return x;
    }
    void unite(std::uint32_t a, std::uint32_t b)
    {
        a = find(a);
        b = find(b);
        if (a == b) return;
        if (a < b) parent[b] = a; else parent[a] = b;
    }
};

/// Compressed rows: items of row r are data[offset[r] .. offset[r + 1]).
template<typename T>
struct Rows
{
    std::vector<std::size_t> offset;
    std::vector<T> data;
};

double det3(const Vec3d& a, const Vec3d& b, const Vec3d& c) { return a.dot(b.cross(c)); }

} // namespace

// ------------------------------------------------------------------------------------------------
// Topology
// ------------------------------------------------------------------------------------------------

TopologyReport analyzeTopology(const TriangleMesh& mesh, std::vector<std::uint32_t>* componentOf)
{
    validate(mesh);
    const std::size_t nv = mesh.vertices.size();
    const std::size_t nt = mesh.triangles.size();
    const auto& T = mesh.triangles;

    TopologyReport rep;
    rep.triangles = nt;

    const std::vector<std::uint8_t> degen = degeneracyFlags(mesh);
    for (std::uint8_t f : degen) rep.degenerateTriangles += (f != 0);
    auto valid = [&](std::size_t t) { return degen[t] != 1; }; // has three distinct indices

    {   // Referenced vertices (by any triangle).
        std::vector<std::uint8_t> ref(nv, 0);
        for (const Tri& tri : T) ref[tri[0]] = ref[tri[1]] = ref[tri[2]] = 1;
        for (std::uint8_t r : ref) rep.vertices += r;
        rep.unreferencedVertices = nv - rep.vertices;
    }

    // --- Duplicate triangles: bucket the sorted triples by their smallest index. -------------
    {
        Rows<std::array<std::uint32_t, 3>> rows; // (mid, max, triangle)
        rows.offset.assign(nv + 1, 0);
        std::vector<Tri> sorted(nt);
        for (std::size_t t = 0; t < nt; ++t) {
            Tri s = T[t];
            std::sort(s.begin(), s.end());
            sorted[t] = s;
            ++rows.offset[s[0] + 1];
        }
        for (std::size_t v = 0; v < nv; ++v) rows.offset[v + 1] += rows.offset[v];
        rows.data.resize(nt);
        std::vector<std::size_t> fill(rows.offset.begin(), rows.offset.end() - 1);
        for (std::size_t t = 0; t < nt; ++t)
            rows.data[fill[sorted[t][0]]++] = {sorted[t][1], sorted[t][2], std::uint32_t(t)};
        std::vector<std::size_t> dupPerRow(nv, 0);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 1 << 12),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                              for (std::size_t v = r.begin(); v != r.end(); ++v) {
                                  auto b = rows.data.begin() + rows.offset[v];
                                  auto e = rows.data.begin() + rows.offset[v + 1];
                                  if (e - b < 2) continue;
                                  std::sort(b, e);
                                  for (auto it = b + 1; it < e; ++it)
                                      dupPerRow[v] += ((*it)[0] == (*(it - 1))[0] &&
                                                       (*it)[1] == (*(it - 1))[1]);
                              }
                          });
        for (std::size_t d : dupPerRow) rep.duplicateTriangles += d;
    }

    // --- Edges: half-edges h = 3t + k (from T[t][k] to T[t][k+1]) bucketed by smaller index. --
    // Edge ids follow (smaller index, larger index) order; edgeOf[h] is the edge of half-edge h.
    std::vector<std::uint32_t> edgeOf(3 * nt, kNone);
    std::vector<std::uint32_t> edgeBegin; // into `he`, plus a final sentinel
    std::vector<std::uint32_t> he;        // half-edges grouped by edge, ascending within an edge
    {
        std::vector<std::size_t> offset(nv + 1, 0);
        for (std::size_t t = 0; t < nt; ++t) {
            if (!valid(t)) continue;
            for (int k = 0; k < 3; ++k)
                ++offset[std::min(T[t][k], T[t][(k + 1) % 3]) + 1];
        }
        for (std::size_t v = 0; v < nv; ++v) offset[v + 1] += offset[v];
        std::vector<std::pair<std::uint32_t, std::uint32_t>> rec(offset[nv]); // (other, h)
        {
            std::vector<std::size_t> fill(offset.begin(), offset.end() - 1);
            for (std::size_t t = 0; t < nt; ++t) {
                if (!valid(t)) continue;
                for (int k = 0; k < 3; ++k) {
                    const std::uint32_t a = T[t][k], b = T[t][(k + 1) % 3];
                    rec[fill[std::min(a, b)]++] = {std::max(a, b), std::uint32_t(3 * t + k)};
                }
            }
        }
        std::vector<std::uint32_t> edgesPerRow(nv, 0);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 1 << 12),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                              for (std::size_t v = r.begin(); v != r.end(); ++v) {
                                  auto b = rec.begin() + offset[v], e = rec.begin() + offset[v + 1];
                                  if (b == e) continue;
                                  std::sort(b, e);
                                  std::uint32_t n = 1;
                                  for (auto it = b + 1; it < e; ++it) n += (it->first != (it - 1)->first);
                                  edgesPerRow[v] = n;
                              }
                          });
        std::size_t ne = 0;
        for (std::uint32_t n : edgesPerRow) ne += n;
        edgeBegin.resize(ne + 1);
        he.resize(rec.size());
        std::size_t e = 0;
        for (std::size_t v = 0; v < nv; ++v)
            for (std::size_t i = offset[v]; i < offset[v + 1]; ++i) {
                if (i == offset[v] || rec[i].first != rec[i - 1].first) edgeBegin[e++] = std::uint32_t(i);
                he[i] = rec[i].second;
                edgeOf[rec[i].second] = std::uint32_t(e - 1);
            }
        edgeBegin[ne] = std::uint32_t(rec.size());
        rep.edges = ne;
    }
    const std::size_t ne = rep.edges;
    auto edgeCount = [&](std::uint32_t e) { return edgeBegin[e + 1] - edgeBegin[e]; };

    // Edge classes.
    std::vector<std::uint8_t> edgeMisoriented(ne, 0);
    for (std::size_t e = 0; e < ne; ++e) {
        const std::uint32_t n = edgeCount(std::uint32_t(e));
        if (n == 1) ++rep.boundaryEdges;
        else if (n > 2) ++rep.nonManifoldEdges;
        else {
            auto forward = [&](std::uint32_t h) {
                const Tri& tri = T[h / 3];
                return tri[h % 3] < tri[(h % 3 + 1) % 3];
            };
            if (forward(he[edgeBegin[e]]) == forward(he[edgeBegin[e] + 1])) {
                edgeMisoriented[e] = 1;
                ++rep.misorientedEdges;
            }
        }
    }

    // --- Components through shared edges. ---------------------------------------------------
    std::vector<std::uint32_t> comp(nt, kNone);
    std::size_t ncomp = 0;
    {
        UnionFind uf(nt);
        for (std::size_t e = 0; e < ne; ++e)
            for (std::uint32_t i = edgeBegin[e] + 1; i < edgeBegin[e + 1]; ++i)
                uf.unite(he[edgeBegin[e]] / 3, he[i] / 3);
        std::vector<std::uint32_t> label(nt, kNone);
        std::vector<std::uint32_t> size, first;
        for (std::size_t t = 0; t < nt; ++t) {
            if (!valid(t)) continue;
            const std::uint32_t r = uf.find(std::uint32_t(t));
            if (label[r] == kNone) {
                label[r] = std::uint32_t(size.size());
                size.push_back(0);
                first.push_back(std::uint32_t(t));
            }
            comp[t] = label[r];
            ++size[label[r]];
        }
        ncomp = size.size();
        std::vector<std::uint32_t> order(ncomp);
        std::iota(order.begin(), order.end(), 0u);
        std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
            return size[a] != size[b] ? size[a] > size[b] : first[a] < first[b];
        });
        std::vector<std::uint32_t> rank(ncomp);
        for (std::size_t i = 0; i < ncomp; ++i) rank[order[i]] = std::uint32_t(i);
        for (std::size_t t = 0; t < nt; ++t)
            if (comp[t] != kNone) comp[t] = rank[comp[t]];
        rep.components.resize(ncomp);
        for (std::size_t i = 0; i < ncomp; ++i) {
            rep.components[i].triangles = size[order[i]];
            rep.components[i].firstTriangle = first[order[i]];
        }
    }
    std::vector<std::uint8_t> compBad(ncomp, 0); // not manifold on its own

    // --- Vertex stars: corners h = 3t + k of valid triangles, per vertex, in triangle order. ---
    Rows<std::uint32_t> star;
    star.offset.assign(nv + 1, 0);
    for (std::size_t t = 0; t < nt; ++t)
        if (valid(t))
            for (int k = 0; k < 3; ++k) ++star.offset[T[t][k] + 1];
    for (std::size_t v = 0; v < nv; ++v) star.offset[v + 1] += star.offset[v];
    star.data.resize(star.offset[nv]);
    {
        std::vector<std::size_t> fill(star.offset.begin(), star.offset.end() - 1);
        for (std::size_t t = 0; t < nt; ++t)
            if (valid(t))
                for (int k = 0; k < 3; ++k) star.data[fill[T[t][k]]++] = std::uint32_t(3 * t + k);
    }

    // Per star position: bit 0 = first corner of a fan, bit 1 = first corner of its component
    // in this star, bit 2 = the component is not a single valid fan here.
    std::vector<std::uint8_t> mark(star.data.size(), 0);
    std::vector<std::uint8_t> vertexBad(nv, 0);
    // Boundary edges paired at a vertex (consecutive boundary spokes of one fan): the loops.
    tbb::enumerable_thread_specific<std::vector<std::pair<std::uint32_t, std::uint32_t>>> pairsTls;
    struct Scratch
    {
        std::vector<std::pair<std::uint32_t, std::uint32_t>> spokes; // (edge, local triangle)
        std::vector<std::uint32_t> parent;
        std::vector<std::array<std::uint32_t, 3>> fans; // (component, fan root, position)
        std::vector<std::uint32_t> fanBoundary;         // per local root: boundary spoke count
        std::vector<std::uint8_t> fanNonManifold;
        std::vector<std::uint32_t> boundary;            // (root-sorted) boundary spokes
    };
    tbb::enumerable_thread_specific<Scratch> scratchTls;
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, nv, 1 << 10), [&](const tbb::blocked_range<std::size_t>& r) {
            Scratch& s = scratchTls.local();
            auto& pairs = pairsTls.local();
            for (std::size_t v = r.begin(); v != r.end(); ++v) {
                const std::size_t b = star.offset[v], n = star.offset[v + 1] - b;
                if (n == 0) continue;
                s.spokes.clear();
                for (std::uint32_t i = 0; i < n; ++i) {
                    const std::uint32_t h = star.data[b + i], t = h / 3, k = h % 3;
                    s.spokes.push_back({edgeOf[3 * t + k], i});             // v -> next
                    s.spokes.push_back({edgeOf[3 * t + (k + 2) % 3], i});   // prev -> v
                }
                std::sort(s.spokes.begin(), s.spokes.end());
                s.parent.resize(n);
                std::iota(s.parent.begin(), s.parent.end(), 0u);
                auto find = [&](std::uint32_t x) {
                    while (s.parent[x] != x) x = s.parent[x] = s.parent[s.parent[x]];
                    return x;
                };
                for (std::size_t i = 0; i < s.spokes.size();) {
                    std::size_t j = i + 1;
                    while (j < s.spokes.size() && s.spokes[j].first == s.spokes[i].first) ++j;
                    for (std::size_t q = i + 1; q < j; ++q) {
                        std::uint32_t x = find(s.spokes[i].second), y = find(s.spokes[q].second);
                        if (x != y) { if (x < y) s.parent[y] = x; else s.parent[x] = y; }
                    }
                    i = j;
                }
                s.fanBoundary.assign(n, 0);
                s.fanNonManifold.assign(n, 0);
                s.boundary.clear();
                for (std::size_t i = 0; i < s.spokes.size();) {
                    std::size_t j = i + 1;
                    while (j < s.spokes.size() && s.spokes[j].first == s.spokes[i].first) ++j;
                    const std::uint32_t root = find(s.spokes[i].second);
                    if (j - i == 1) {
                        ++s.fanBoundary[root];
                        s.boundary.push_back(root);
                        s.boundary.push_back(s.spokes[i].first);
                    } else if (j - i > 2) {
                        s.fanNonManifold[root] = 1;
                    }
                    i = j;
                }
                // Pair the boundary spokes of each fan in ascending edge order.
                {
                    const std::size_t nb = s.boundary.size() / 2;
                    std::vector<std::pair<std::uint32_t, std::uint32_t>>& byFan = s.spokes; // reuse
                    byFan.clear();
                    for (std::size_t q = 0; q < nb; ++q)
                        byFan.push_back({s.boundary[2 * q], s.boundary[2 * q + 1]});
                    std::sort(byFan.begin(), byFan.end());
                    for (std::size_t q = 0; q + 1 < byFan.size(); ++q)
                        if (byFan[q].first == byFan[q + 1].first) {
                            pairs.push_back({byFan[q].second, byFan[q + 1].second});
                            ++q;
                        }
                }
                s.fans.clear();
                for (std::uint32_t i = 0; i < n; ++i) {
                    const std::uint32_t root = find(i);
                    const std::uint32_t c = comp[star.data[b + i] / 3];
                    s.fans.push_back({c, root, i});
                    if (root == i) mark[b + i] |= 1;
                }
                std::size_t nfans = 0;
                bool bad = false;
                for (std::uint32_t i = 0; i < n; ++i)
                    if (find(i) == i) {
                        ++nfans;
                        if (s.fanNonManifold[i] || (s.fanBoundary[i] != 0 && s.fanBoundary[i] != 2))
                            bad = true;
                    }
                if (nfans > 1 || bad) vertexBad[v] = 1;
                // Per component: the first position, and whether it has more than one fan here
                // or a bad one.
                std::sort(s.fans.begin(), s.fans.end());
                for (std::size_t i = 0; i < s.fans.size();) {
                    std::size_t j = i + 1;
                    bool compFanBad = false;
                    while (j < s.fans.size() && s.fans[j][0] == s.fans[i][0]) {
                        if (s.fans[j][1] != s.fans[i][1]) compFanBad = true;
                        ++j;
                    }
                    const std::uint32_t root = s.fans[i][1];
                    if (s.fanNonManifold[root] || (s.fanBoundary[root] != 0 && s.fanBoundary[root] != 2))
                        compFanBad = true;
                    // Sorted by (component, root, position) and a root is its fan's smallest
                    // position: s.fans[i] is the component's first position in this star.
                    const std::uint32_t pos = s.fans[i][2];
                    mark[b + pos] |= 2;
                    if (compFanBad) mark[b + pos] |= 4;
                    i = j;
                }
            }
        });
    for (std::uint8_t b : vertexBad) rep.nonManifoldVertices += b;

    // Per-component vertex and fan counts from the marks.
    std::vector<std::size_t> compFans(ncomp, 0);
    for (std::size_t p = 0; p < star.data.size(); ++p) {
        if (!mark[p]) continue;
        const std::uint32_t c = comp[star.data[p] / 3];
        if (mark[p] & 1) ++compFans[c];
        if (mark[p] & 2) ++rep.components[c].vertices;
        if (mark[p] & 4) compBad[c] = 1;
    }

    // Per-component edges, boundary edges, bad edges.
    std::vector<std::uint32_t> boundaryIndex(ne, kNone);
    std::uint32_t nb = 0;
    for (std::size_t e = 0; e < ne; ++e) {
        const std::uint32_t n = edgeCount(std::uint32_t(e));
        const std::uint32_t c = comp[he[edgeBegin[e]] / 3];
        ++rep.components[c].edges;
        if (n == 1) {
            ++rep.components[c].boundaryEdges;
            boundaryIndex[e] = nb++;
        }
        if (n > 2 || edgeMisoriented[e]) compBad[c] = 1;
    }

    // Boundary loops: boundary edges joined at the vertices where one fan pairs them.
    {
        UnionFind uf(nb);
        for (const auto& pairs : pairsTls)
            for (const auto& pr : pairs) uf.unite(boundaryIndex[pr.first], boundaryIndex[pr.second]);
        for (std::size_t e = 0; e < ne; ++e) {
            const std::uint32_t i = boundaryIndex[e];
            if (i != kNone && uf.find(i) == i) ++rep.components[comp[he[edgeBegin[e]] / 3]].boundaryLoops;
        }
    }

    // Signed volumes, in triangle order.
    for (std::size_t t = 0; t < nt; ++t) {
        if (comp[t] == kNone) continue;
        const Tri& tri = T[t];
        rep.components[comp[t]].signedVolume +=
            det3(mesh.vertices[tri[0]], mesh.vertices[tri[1]], mesh.vertices[tri[2]]) / 6.0;
    }

    for (std::size_t c = 0; c < ncomp; ++c) {
        auto& C = rep.components[c];
        C.euler = long(C.vertices) - long(C.edges) + long(C.triangles);
        const long chi = long(compFans[c]) - long(C.edges) + long(C.triangles);
        C.genus = int((2 - chi - long(C.boundaryLoops)) / 2);
        C.closed = C.boundaryEdges == 0;
        C.manifold = !compBad[c];
        rep.boundaryLoops += C.boundaryLoops;
    }
    if (componentOf) *componentOf = std::move(comp);
    return rep;
}

// ------------------------------------------------------------------------------------------------
// Self-intersections
// ------------------------------------------------------------------------------------------------

std::vector<std::pair<std::uint32_t, std::uint32_t>>
findSelfIntersections(const TriangleMesh& mesh, std::size_t maxPairs)
{
    validate(mesh);
    const std::vector<std::uint8_t> skip = degeneracyFlags(mesh);
    detail::PairSearch search;
    search.skip = &skip;
    search.maxPairs = maxPairs;
    return detail::intersectingPairs(mesh.vertices, mesh.triangles, search);
}

// ------------------------------------------------------------------------------------------------
// Triangle quality
// ------------------------------------------------------------------------------------------------

TriangleQuality triangleQuality(const TriangleMesh& mesh)
{
    validate(mesh);
    TriangleQuality q;
    const std::size_t nt = mesh.triangles.size();
    if (nt == 0) return q;
    const std::vector<std::uint8_t> degen = degeneracyFlags(mesh);
    std::vector<double> minAngle(nt, 0.0), ratio(nt, 0.0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nt, 1 << 12),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t t = r.begin(); t != r.end(); ++t) {
                              if (degen[t]) continue;
                              const Tri& tri = mesh.triangles[t];
                              const Vec3d p[3] = {mesh.vertices[tri[0]], mesh.vertices[tri[1]],
                                                  mesh.vertices[tri[2]]};
                              minAngle[t] = smallestAngle(p[0], p[1], p[2]) * (180.0 / kPi);
                              const double la = (p[1] - p[0]).length(), lb = (p[2] - p[1]).length(),
                                           lc = (p[0] - p[2]).length();
                              const double area2 = (p[1] - p[0]).cross(p[2] - p[0]).lengthSqr() / 4.0;
                              // 2r/R = 16 A^2 / ((a + b + c) a b c)
                              ratio[t] = 16.0 * area2 / ((la + lb + lc) * la * lb * lc);
                          }
                      });
    double sumRatio = 0.0;
    std::size_t under20 = 0, under30 = 0;
    q.minAngleDeg = minAngle[0];
    for (std::size_t t = 0; t < nt; ++t) {
        sumRatio += ratio[t];
        under20 += minAngle[t] < 20.0;
        under30 += minAngle[t] < 30.0;
        q.minAngleDeg = std::min(q.minAngleDeg, minAngle[t]);
    }
    q.meanRadiusRatio = sumRatio / double(nt);
    q.fractionUnder20 = double(under20) / double(nt);
    q.fractionUnder30 = double(under30) / double(nt);
    const std::size_t k = std::size_t(std::floor(0.05 * double(nt - 1)));
    std::nth_element(minAngle.begin(), minAngle.begin() + std::ptrdiff_t(k), minAngle.end());
    q.p5MinAngleDeg = minAngle[k];
    return q;
}

} // namespace vpi
