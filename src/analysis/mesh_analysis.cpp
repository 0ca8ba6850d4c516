// mesh_analysis.cpp — topology, self-intersections and triangle quality of a triangle mesh.
//
// Everything is built from flat arrays with counting sorts filled in triangle order, so that
// every id (edge, component, fan) is a function of the input alone; the parallel loops only
// write to slots they own, and their per-thread lists are merged by sorting or by order-free
// operations (union-find partitions, integer counts).
#include "vdb_particle_iso/mesh_analysis.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/geometry.h"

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

inline bool finite(const Vec3d& v)
{
    return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

/// Collinear within kZeroAreaTolerance (relative to the longest edge), or not finite.
inline bool zeroArea(const Vec3d& a, const Vec3d& b, const Vec3d& c)
{
    if (!finite(a) || !finite(b) || !finite(c)) return true;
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

namespace {

struct Vec2 { double x, y; };
inline Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
inline double cross2(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }

/// Clips convex polygon @a poly by the triangle @a c (counter-clockwise) grown by @a grow
/// (each edge moved outward by that distance). Sutherland-Hodgman.
int clipByTriangle(const Vec2 c[3], double grow, Vec2* poly, int n)
{
    Vec2 tmp[12];
    for (int k = 0; k < 3 && n > 0; ++k) {
        const Vec2 p = c[k], q = c[(k + 1) % 3];
        const Vec2 d = q - p;
        const double len = std::sqrt(d.x * d.x + d.y * d.y);
        double dist[12];
        for (int i = 0; i < n; ++i) dist[i] = cross2(d, poly[i] - p) / len + grow;
        int m = 0;
        for (int i = 0; i < n; ++i) {
            const int j = (i + 1) % n;
            const bool inI = dist[i] >= 0.0, inJ = dist[j] >= 0.0;
            if (inI) tmp[m++] = poly[i];
            if (inI != inJ) {
                const double s = dist[i] / (dist[i] - dist[j]);
                tmp[m++] = {poly[i].x + s * (poly[j].x - poly[i].x), poly[i].y + s * (poly[j].y - poly[i].y)};
            }
        }
        n = m;
        std::copy(tmp, tmp + m, poly);
    }
    return n;
}

/// The narrow phase, see findSelfIntersections in the header for the rules.
/// @a a, @a b: the corners; @a ia, @a ib: their vertex indices. Both triangles non-degenerate.
bool trianglesIntersect(const Vec3d a0[3], const std::uint32_t ia0[3], const Vec3d b0[3],
                        const std::uint32_t ib0[3])
{
    // Reorder so that shared vertices come first, in matching order.
    Vec3d a[3], b[3];
    int s = 0;
    int amap[3] = {-1, -1, -1}, bused[3] = {0, 0, 0};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            if (ia0[i] == ib0[j]) { amap[i] = j; bused[j] = 1; }
    for (int i = 0; i < 3; ++i)
        if (amap[i] >= 0) { a[s] = a0[i]; b[s] = b0[amap[i]]; ++s; }
    if (s == 3) return true; // the same three vertices: full overlap
    {
        int ka = s, kb = s;
        for (int i = 0; i < 3; ++i) if (amap[i] < 0) a[ka++] = a0[i];
        for (int j = 0; j < 3; ++j) if (!bused[j]) b[kb++] = b0[j];
    }
    // Local coordinates around a[0] (exact differences for nearby points).
    const Vec3d o = a[0];
    for (int i = 0; i < 3; ++i) { a[i] -= o; b[i] -= o; }
    if (s >= 1) b[0] = a[0];
    if (s >= 2) b[1] = a[1];

    double L2 = 0.0;
    for (int i = 0; i < 3; ++i) {
        L2 = std::max(L2, (a[(i + 1) % 3] - a[i]).lengthSqr());
        L2 = std::max(L2, (b[(i + 1) % 3] - b[i]).lengthSqr());
    }
    const double eps = kIntersectionTolerance * std::sqrt(L2);

    Vec3d nA = (a[1] - a[0]).cross(a[2] - a[0]);
    Vec3d nB = (b[1] - b[0]).cross(b[2] - b[0]);
    // Not Vec3d::normalize(): it leaves vectors shorter than 1e-7 unchanged (small meshes).
    nA /= nA.length();
    nB /= nB.length();

    double dA[3], dB[3]; // distances of A's corners to plane B, and of B's corners to plane A
    for (int i = 0; i < 3; ++i) {
        dA[i] = i < s ? 0.0 : nB.dot(a[i] - b[0]);
        dB[i] = i < s ? 0.0 : nA.dot(b[i] - a[0]);
        if (std::abs(dA[i]) <= eps) dA[i] = 0.0;
        if (std::abs(dB[i]) <= eps) dB[i] = 0.0;
    }
    auto oneSide = [](const double d[3]) {
        return (d[0] > 0 && d[1] > 0 && d[2] > 0) || (d[0] < 0 && d[1] < 0 && d[2] < 0);
    };
    if (oneSide(dA) || oneSide(dB)) return false;
    const bool aInB = dA[0] == 0 && dA[1] == 0 && dA[2] == 0;
    const bool bInA = dB[0] == 0 && dB[1] == 0 && dB[2] == 0;
    // Planes within 1e-6 radians of parallel that cross each other's triangles are nearly
    // coplanar: every corner lies within 1e-6 of the longest edge of the other's plane. Their
    // common line is ill-conditioned, and the corners snapped onto it (within eps of the other's
    // plane) may lie far from it, so the pieces below would overlap where the triangles do not
    // (coplanar neighbours around a vertex on a flat face); they are judged in the plane.
    const bool nearlyCoplanar = nA.cross(nB).length() < 1e-6;

    if (aInB || bInA || nearlyCoplanar) {
        // Coplanar: clip the other triangle by the one whose plane is used, in that plane.
        const Vec3d n = aInB ? nB : nA;
        const Vec3d* clipper = aInB ? b : a;
        const Vec3d* other = aInB ? a : b;
        Vec3d u = std::abs(n[0]) < 0.6 ? Vec3d(1, 0, 0).cross(n) : Vec3d(0, 1, 0).cross(n);
        u /= u.length();
        const Vec3d w = n.cross(u);
        Vec2 c[3], poly[12];
        for (int i = 0; i < 3; ++i) {
            c[i] = {u.dot(clipper[i]), w.dot(clipper[i])};
            poly[i] = {u.dot(other[i]), w.dot(other[i])};
        }
        if (cross2(c[1] - c[0], c[2] - c[0]) < 0) std::swap(c[1], c[2]);
        // Shared vertices (indices < s) have identical 2D coordinates in both.
        if (s == 0) return clipByTriangle(c, eps, poly, 3) > 0; // touching within eps counts
        const int m = clipByTriangle(c, 0.0, poly, 3);
        double reach = 0.0; // how far the overlap gets from the shared vertex / edge
        const Vec2 p0 = {u.dot(a[0]), w.dot(a[0])};
        if (s == 1) {
            for (int i = 0; i < m; ++i) {
                const Vec2 d = poly[i] - p0;
                reach = std::max(reach, std::sqrt(d.x * d.x + d.y * d.y));
            }
        } else {
            const Vec2 p1 = {u.dot(a[1]), w.dot(a[1])};
            const Vec2 e = p1 - p0;
            const double len = std::sqrt(e.x * e.x + e.y * e.y);
            for (int i = 0; i < m; ++i)
                reach = std::max(reach, std::abs(cross2(e, poly[i] - p0)) / len);
        }
        return reach > eps;
    }

    // Non-coplanar. Triangles on a common edge meet in that edge only.
    if (s == 2) return false;
    // One shared vertex and the other two corners of A (or of B) strictly on one side of the
    // other's plane: that triangle's piece below is the shared vertex alone, so the overlap
    // computed below is exactly 0 (both intervals hold the same projected point) or both pieces
    // are points; either way not an intersection. Decided here without the pieces.
    if (s == 1 && (dA[1] * dA[2] > 0.0 || dB[1] * dB[2] > 0.0)) return false;

    // The pieces of each triangle in the other's plane: segments on the planes' common line.
    auto piece = [](const Vec3d t[3], const double d[3], Vec3d out[3]) {
        int m = 0;
        for (int i = 0; i < 3; ++i) {
            const int j = (i + 1) % 3;
            if (d[i] == 0.0) out[m++] = t[i];
            if ((d[i] < 0 && d[j] > 0) || (d[i] > 0 && d[j] < 0))
                out[m++] = t[i] + (t[j] - t[i]) * (d[i] / (d[i] - d[j]));
        }
        return m;
    };
    Vec3d pa[3], pb[3];
    const int ma = piece(a, dA, pa), mb = piece(b, dB, pb);
    if (ma == 0 || mb == 0) return false;
    // Direction of the common line: the longer piece, else the planes' cross product.
    Vec3d dir = nA.cross(nB);
    double best = 0.0;
    for (int i = 1; i < ma; ++i) {
        const double l = (pa[i] - pa[0]).lengthSqr();
        if (l > best) { best = l; dir = pa[i] - pa[0]; }
    }
    for (int i = 1; i < mb; ++i) {
        const double l = (pb[i] - pb[0]).lengthSqr();
        if (l > best) { best = l; dir = pb[i] - pb[0]; }
    }
    if (best <= eps * eps) {
        // Both pieces are (nearly) points.
        if (s == 1) return false; // both are the shared vertex
        return (pa[0] - pb[0]).length() <= eps;
    }
    dir /= dir.length();
    double loA = std::numeric_limits<double>::max(), hiA = -loA, loB = loA, hiB = -loA;
    for (int i = 0; i < ma; ++i) { const double t = dir.dot(pa[i]); loA = std::min(loA, t); hiA = std::max(hiA, t); }
    for (int i = 0; i < mb; ++i) { const double t = dir.dot(pb[i]); loB = std::min(loB, t); hiB = std::max(hiB, t); }
    const double overlap = std::min(hiA, hiB) - std::max(loA, loB);
    return s == 0 ? overlap >= -eps : overlap > eps;
}

/// A usable triangle's box (padded by the tolerance) and the grid cells it covers.
struct Box
{
    Vec3d lo, hi;
    std::int32_t cell[6]; ///< lo x, y, z, hi x, y, z (inclusive)
};

} // namespace

std::vector<std::pair<std::uint32_t, std::uint32_t>>
findSelfIntersections(const TriangleMesh& mesh, std::size_t maxPairs)
{
    validate(mesh);
    using Pair = std::pair<std::uint32_t, std::uint32_t>;
    std::vector<Pair> result;
    const std::size_t nt = mesh.triangles.size();
    if (nt < 2 || maxPairs == 0) return result;
    const auto& T = mesh.triangles;
    const auto& P = mesh.vertices;

    // Usable triangles (ids, ascending) and their boxes, padded by the tolerance.
    const std::vector<std::uint8_t> degen = degeneracyFlags(mesh);
    std::vector<std::uint32_t> ids;
    ids.reserve(nt);
    for (std::size_t t = 0; t < nt; ++t)
        if (!degen[t]) ids.push_back(std::uint32_t(t));
    if (ids.size() < 2) return result;
    const std::size_t n = ids.size();
    std::vector<Box> box(n); // indexed like ids
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 12),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                              const Tri& tri = T[ids[i]];
                              const Vec3d &a = P[tri[0]], &b = P[tri[1]], &c = P[tri[2]];
                              Box& bx = box[i];
                              for (int k = 0; k < 3; ++k) {
                                  bx.lo[k] = std::min({a[k], b[k], c[k]});
                                  bx.hi[k] = std::max({a[k], b[k], c[k]});
                              }
                              const double L = std::sqrt(std::max(
                                  {(b - a).lengthSqr(), (c - a).lengthSqr(), (c - b).lengthSqr()}));
                              const double pad = kIntersectionTolerance * L;
                              bx.lo -= Vec3d(pad);
                              bx.hi += Vec3d(pad);
                          }
                      });
    Vec3d glo(std::numeric_limits<double>::max()), ghi(-std::numeric_limits<double>::max());
    double sumExtent = 0.0; // serial: the same sum at any thread count
    for (const Box& bx : box) {
        for (int k = 0; k < 3; ++k) {
            glo[k] = std::min(glo[k], bx.lo[k]);
            ghi[k] = std::max(ghi[k], bx.hi[k]);
        }
        const Vec3d ext = bx.hi - bx.lo;
        sumExtent += std::max({ext[0], ext[1], ext[2]});
    }

    // Grid: cells of twice the mean box extent (fastest on dense marching-cubes meshes),
    // coarsened while the boxes would cover too many cells (a few huge triangles), and at most
    // 2^21 cells per axis.
    constexpr std::int32_t kMaxDim = (1 << 21) - 1;
    double h = 2.0 * sumExtent / double(n);
    const double span = std::max({ghi[0] - glo[0], ghi[1] - glo[1], ghi[2] - glo[2]});
    h = std::max({h, span / double(kMaxDim - 1), std::numeric_limits<double>::min()});
    std::int32_t dim[3] = {1, 1, 1};
    for (int attempt = 0;; ++attempt) {
        auto cellOf = [&](double x, int k) {
            const double c = std::floor((x - glo[k]) / h);
            return std::int32_t(std::min(std::max(c, 0.0), double(kMaxDim)));
        };
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 12),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                              for (std::size_t i = r.begin(); i != r.end(); ++i)
                                  for (int k = 0; k < 3; ++k) {
                                      box[i].cell[k] = cellOf(box[i].lo[k], k);
                                      box[i].cell[k + 3] = cellOf(box[i].hi[k], k);
                                  }
                          });
        double total = 0.0; // cells covered; in double, no overflow for absurd boxes
        for (const Box& bx : box)
            total += double(bx.cell[3] - bx.cell[0] + 1) * double(bx.cell[4] - bx.cell[1] + 1) *
                     double(bx.cell[5] - bx.cell[2] + 1);
        for (int k = 0; k < 3; ++k) dim[k] = cellOf(ghi[k], k) + 1;
        if (total <= 16.0 * double(n) + double(1 << 20) || attempt > 64) break;
        h *= 2.0;
    }

    // Cell entries (cell key, position in ids), sorted. When the cell key fits in 32 bits the
    // pair is packed into one 64-bit integer (half the memory, a faster sort).
    int bits[3];
    for (int k = 0; k < 3; ++k) {
        bits[k] = 1;
        while ((std::int64_t(1) << bits[k]) < dim[k]) ++bits[k];
    }
    const int keyBits = bits[0] + bits[1] + bits[2];
    auto key = [&](std::int64_t x, std::int64_t y, std::int64_t z) {
        return (std::uint64_t(x) << (bits[1] + bits[2])) | (std::uint64_t(y) << bits[2]) | std::uint64_t(z);
    };
    std::vector<std::size_t> start(n + 1, 0);
    for (std::size_t i = 0; i < n; ++i) {
        const Box& bx = box[i];
        start[i + 1] = start[i] + std::size_t(bx.cell[3] - bx.cell[0] + 1) *
                                      std::size_t(bx.cell[4] - bx.cell[1] + 1) *
                                      std::size_t(bx.cell[5] - bx.cell[2] + 1);
    }
    const std::size_t nentries = start[n];
    std::vector<std::uint64_t> cellKey;        // sorted distinct keys
    std::vector<std::size_t> cellStart;        // into member, per cell, plus a sentinel
    std::vector<std::uint32_t> member;         // positions in ids, ascending within a cell
    {
        auto forEachCell = [&](std::size_t i, auto&& f) {
            const Box& bx = box[i];
            for (std::int64_t x = bx.cell[0]; x <= bx.cell[3]; ++x)
                for (std::int64_t y = bx.cell[1]; y <= bx.cell[4]; ++y)
                    for (std::int64_t z = bx.cell[2]; z <= bx.cell[5]; ++z) f(key(x, y, z));
        };
        std::vector<std::uint64_t> packed;
        std::vector<std::pair<std::uint64_t, std::uint32_t>> wide;
        const bool pack = keyBits <= 32;
        if (pack) packed.resize(nentries); else wide.resize(nentries);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 12),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                              for (std::size_t i = r.begin(); i != r.end(); ++i) {
                                  std::size_t p = start[i];
                                  forEachCell(i, [&](std::uint64_t k) {
                                      if (pack) packed[p++] = (k << 32) | i;
                                      else wide[p++] = {k, std::uint32_t(i)};
                                  });
                              }
                          });
        member.resize(nentries);
        auto emit = [&](std::size_t e, std::uint64_t k, std::uint32_t i) {
            if (e == 0 || cellKey.back() != k) {
                cellKey.push_back(k);
                cellStart.push_back(e);
            }
            member[e] = i;
        };
        if (pack) {
            tbb::parallel_sort(packed.begin(), packed.end());
            for (std::size_t e = 0; e < nentries; ++e)
                emit(e, packed[e] >> 32, std::uint32_t(packed[e] & 0xffffffffu));
        } else {
            tbb::parallel_sort(wide.begin(), wide.end());
            for (std::size_t e = 0; e < nentries; ++e) emit(e, wide[e].first, wide[e].second);
        }
        cellStart.push_back(nentries);
    }

    // Query the triangle at position i against those at positions j > i in its cells; a pair
    // is tested only in the lowest cell both boxes cover. Chunks in triangle order, so that the
    // search can stop once maxPairs pairs with a smaller first index are certain.
    auto overlaps = [&](const Box& p, const Box& q) {
        return p.lo[0] <= q.hi[0] && q.lo[0] <= p.hi[0] && p.lo[1] <= q.hi[1] &&
               q.lo[1] <= p.hi[1] && p.lo[2] <= q.hi[2] && q.lo[2] <= p.hi[2];
    };
    tbb::enumerable_thread_specific<std::vector<Pair>> found;
    const std::size_t chunk = std::size_t(1) << 16;
    for (std::size_t c0 = 0; c0 < n; c0 += chunk) {
        const std::size_t c1 = std::min(n, c0 + chunk);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(c0, c1, 256), [&](const tbb::blocked_range<std::size_t>& r) {
            auto& out = found.local();
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                const Box& bi = box[i];
                const std::uint32_t ti = ids[i];
                const Vec3d av[3] = {P[T[ti][0]], P[T[ti][1]], P[T[ti][2]]};
                for (std::int64_t x = bi.cell[0]; x <= bi.cell[3]; ++x)
                    for (std::int64_t y = bi.cell[1]; y <= bi.cell[4]; ++y) {
                        std::size_t ci = std::size_t(
                            std::lower_bound(cellKey.begin(), cellKey.end(), key(x, y, bi.cell[2])) -
                            cellKey.begin());
                        const std::uint64_t last = key(x, y, bi.cell[5]);
                        for (; ci < cellKey.size() && cellKey[ci] <= last; ++ci) {
                            const std::int64_t z = std::int64_t(cellKey[ci] & ((std::uint64_t(1) << bits[2]) - 1));
                            auto mb = member.begin() + std::ptrdiff_t(cellStart[ci]);
                            auto me = member.begin() + std::ptrdiff_t(cellStart[ci + 1]);
                            for (auto it = std::upper_bound(mb, me, std::uint32_t(i)); it != me; ++it) {
                                const Box& bj = box[*it];
                                if (std::max(bi.cell[0], bj.cell[0]) != x ||
                                    std::max(bi.cell[1], bj.cell[1]) != y ||
                                    std::max(bi.cell[2], bj.cell[2]) != z || !overlaps(bi, bj))
                                    continue;
                                const std::uint32_t tj = ids[*it];
                                const Vec3d bv[3] = {P[T[tj][0]], P[T[tj][1]], P[T[tj][2]]};
                                if (trianglesIntersect(av, T[ti].data(), bv, T[tj].data()))
                                    out.push_back({ti, tj});
                            }
                        }
                    }
            }
        });
        std::size_t total = 0;
        for (const auto& f : found) total += f.size();
        if (total >= maxPairs) break;
    }
    for (const auto& f : found) result.insert(result.end(), f.begin(), f.end());
    std::sort(result.begin(), result.end());
    if (result.size() > maxPairs) result.resize(maxPairs);
    return result;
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
