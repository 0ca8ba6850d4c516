// triangle_intersection.cpp — the triangle-triangle test (Möller's plane-distance intervals,
// with clipping in the common plane for coplanar pairs) and the grid search over a mesh.
#include "geometry/triangle_intersection.h"

#include "vdb_particle_iso/mesh_analysis.h"   // kIntersectionTolerance

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace vpi {
namespace detail {

using Vec3d = openvdb::math::Vec3d;
using Tri = std::array<std::uint32_t, 3>;
using Pair = std::pair<std::uint32_t, std::uint32_t>;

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

} // namespace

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
    const double lA = nA.length(), lB = nB.length();
    if (!(lA > 0.0) || !(lB > 0.0)) return false;   // zero area (or not finite)
    // Not Vec3d::normalize(): it leaves vectors shorter than 1e-7 unchanged (small meshes).
    nA /= lA;
    nB /= lB;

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


bool trianglesIntersect(const std::vector<Vec3d>& X, const Tri& a, const Tri& b)
{
    const Vec3d av[3] = {X[a[0]], X[a[1]], X[a[2]]};
    const Vec3d bv[3] = {X[b[0]], X[b[1]], X[b[2]]};
    return trianglesIntersect(av, a.data(), bv, b.data());
}

namespace {


/// Keeps the first @a maxPairs pairs of @a pairs in lexicographic order once it holds twice as
/// many (the search's memory stays bounded however many pairs a broken mesh has).
void bound(std::vector<Pair>& pairs, std::size_t maxPairs)
{
    if (maxPairs == SIZE_MAX || (pairs.size() / 2 < maxPairs + 512)) return;
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
    if (pairs.size() > maxPairs) pairs.resize(maxPairs);
}

} // namespace

/// Cells of four times the mean edge length hold the entered triangles' boxes. Parallel over
/// buckets of cells (a hash of the cell; counting sort); each bucket is sorted by cell, low x
/// and triangle and swept cell by cell: the partners of a box in a cell are the entries after
/// it up to its high x, and a pair is tested only in the cell holding the low corner of the two
/// boxes' overlap, so once. A box covering more than 125000 cells (an absurd triangle) is not
/// entered but tested against every box.
std::vector<Pair> intersectingPairs(const std::vector<Vec3d>& X, const std::vector<Tri>& tris,
                                    const PairSearch& search)
{
    std::vector<Pair> result;
    const std::size_t n = tris.size(), maxPairs = search.maxPairs;
    if (n < 2 || maxPairs == 0) return result;
    struct Box
    {
        Vec3d lo, hi;
    };
    // Boxes padded by the tolerance of the triangle's longest edge: a pair the test finds
    // touching has overlapping boxes. A skipped or non-finite triangle is not searched.
    std::vector<Box> box(n);
    std::vector<char> used(n, 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            if (search.skip && (*search.skip)[i]) continue;
            const Vec3d &a = X[tris[i][0]], &b = X[tris[i][1]], &c = X[tris[i][2]];
            if (!a.isFinite() || !b.isFinite() || !c.isFinite()) continue;
            const double L = std::sqrt(std::max({(b - a).lengthSqr(), (c - a).lengthSqr(), (c - b).lengthSqr()}));
            const Vec3d pad(kIntersectionTolerance * L);
            box[i] = {openvdb::math::minComponent(openvdb::math::minComponent(a, b), c) - pad,
                      openvdb::math::maxComponent(openvdb::math::maxComponent(a, b), c) + pad};
            used[i] = 1;
        }
    });
    double sum = 0.0;   // serial: the same cell size at any thread count
    std::size_t count = 0;
    for (std::size_t i = 0; i < n; ++i)
        if (used[i]) {
            sum += (X[tris[i][1]] - X[tris[i][0]]).length();
            ++count;
        }
    if (count < 2) return result;
    // Cells of 4 mean edges: fewer entries per box cost less than the longer sweeps.
    // (When every first edge has zero length, or the sum overflows, one cell holds everything.)
    const double cell = 4.0 * sum / double(count);
    const double inv = cell > 0.0 && std::isfinite(cell) ? 1.0 / cell : 0.0;
    // floor(x / cell), clamped so that far coordinates stay within the key; monotone in x, which
    // is all the owner-cell rule needs.
    auto key = [inv](double x) {
        return std::int64_t(std::min(std::max(std::floor(x * inv), -1e12), 1e12));
    };
    const auto shared = [&](std::uint32_t a, std::uint32_t b) {
        return !search.sharedVertices && shareVertex(tris[a], tris[b]);
    };
    const auto overlap = [&](const Box& p, const Box& q) {
        return p.lo[0] <= q.hi[0] && q.lo[0] <= p.hi[0] && p.lo[1] <= q.hi[1] && q.lo[1] <= p.hi[1] &&
               p.lo[2] <= q.hi[2] && q.lo[2] <= p.hi[2];
    };

    struct Entry
    {
        std::uint64_t cell;
        double lox;   // box[tri].lo.x()
        std::uint32_t tri;
        std::uint8_t low;   // bit k: the cell is the box's low cell on axis k
        bool operator<(const Entry& o) const
        {
            if (cell != o.cell) return cell < o.cell;
            return lox != o.lox ? lox < o.lox : tri < o.tri;
        }
    };
    const std::size_t chunk = 4096, chunks = (n + chunk - 1) / chunk;
    std::vector<std::array<std::int64_t, 6>> cells(n);   // low and high cell of the box
    std::vector<char> large(n, 0);
    std::vector<std::size_t> chunkStart(chunks + 1, 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, chunks, 1), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t b = r.begin(); b != r.end(); ++b) {
            std::size_t entries = 0;
            for (std::size_t i = b * chunk; i < std::min(n, (b + 1) * chunk); ++i) {
                if (!used[i]) continue;
                auto& c = cells[i];
                c = {key(box[i].lo.x()), key(box[i].lo.y()), key(box[i].lo.z()),
                     key(box[i].hi.x()), key(box[i].hi.y()), key(box[i].hi.z())};
                const double covered = double(c[3] - c[0] + 1) * double(c[4] - c[1] + 1) * double(c[5] - c[2] + 1);
                large[i] = covered > 125000.0;
                if (!large[i]) entries += std::size_t(covered);
            }
            chunkStart[b + 1] = entries;
        }
    });
    for (std::size_t b = 0; b < chunks; ++b) chunkStart[b + 1] += chunkStart[b];
    std::vector<Entry> entries(chunkStart[chunks]);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, chunks, 1), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t b = r.begin(); b != r.end(); ++b) {
            std::size_t at = chunkStart[b];
            for (std::size_t i = b * chunk; i < std::min(n, (b + 1) * chunk); ++i) {
                if (!used[i] || large[i]) continue;
                const auto& c = cells[i];
                for (std::int64_t x = c[0]; x <= c[3]; ++x)
                    for (std::int64_t y = c[1]; y <= c[4]; ++y)
                        for (std::int64_t z = c[2]; z <= c[5]; ++z)
                            entries[at++] = {gridCellKey(x, y, z), box[i].lo.x(), std::uint32_t(i),
                                             std::uint8_t((x == c[0]) | (y == c[1]) << 1 | (z == c[2]) << 2)};
            }
        }
    });
    // The entries by bucket (counting sort), then each bucket sorted and swept.
    const std::size_t m = entries.size();
    std::size_t buckets = 1;
    while (buckets * 32 < m) buckets <<= 1;
    auto bucketOf = [buckets](std::uint64_t h) {
        h ^= h >> 33;   // the finaliser of MurmurHash3: cells spread over the buckets
        h *= 0xff51afd7ed558ccdULL;
        h ^= h >> 33;
        return std::size_t(h & (buckets - 1));
    };
    std::vector<std::size_t> bucketStart(buckets + 1, 0);
    for (const Entry& e : entries) ++bucketStart[bucketOf(e.cell) + 1];
    for (std::size_t k = 0; k < buckets; ++k) bucketStart[k + 1] += bucketStart[k];
    std::vector<Entry> sorted(m);
    {
        std::vector<std::size_t> at(bucketStart.begin(), bucketStart.end() - 1);
        for (const Entry& e : entries) sorted[at[bucketOf(e.cell)]++] = e;
    }
    entries = {};
    // What the sweep reads of a cell's boxes, gathered in its order as arrays: no random access
    // inside, and the test of a box against the boxes after it runs without branches.
    struct CellBoxes
    {
        std::vector<double> lx, hx, ly, hy, lz, hz;
        std::vector<std::uint8_t> low;
        std::vector<std::uint32_t> tri, hits;
    };
    std::vector<std::vector<Pair>> found(buckets);
    tbb::enumerable_thread_specific<CellBoxes> scratch;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, buckets, 8), [&](const tbb::blocked_range<std::size_t>& r) {
        CellBoxes& cb = scratch.local();
        for (std::size_t bk = r.begin(); bk != r.end(); ++bk) {
            Entry* const first = sorted.data() + bucketStart[bk];
            Entry* const last = sorted.data() + bucketStart[bk + 1];
            std::sort(first, last);
            for (Entry* c0 = first; c0 != last;) {   // the cell [c0, c1)
                Entry* c1 = c0 + 1;
                while (c1 != last && c1->cell == c0->cell) ++c1;
                const std::size_t size = std::size_t(c1 - c0);
                for (auto* v : {&cb.lx, &cb.hx, &cb.ly, &cb.hy, &cb.lz, &cb.hz}) v->resize(size);
                cb.low.resize(size);
                cb.tri.resize(size);
                cb.hits.resize(size);
                for (std::size_t k = 0; k < size; ++k) {
                    const Box& B = box[c0[k].tri];
                    cb.lx[k] = B.lo.x();
                    cb.hx[k] = B.hi.x();
                    cb.ly[k] = B.lo.y();
                    cb.hy[k] = B.hi.y();
                    cb.lz[k] = B.lo.z();
                    cb.hz[k] = B.hi.z();
                    cb.low[k] = c0[k].low;
                    cb.tri[k] = c0[k].tri;
                }
                c0 = c1;
                for (std::size_t i = 0; i < size; ++i) {
                    // Along x: the boxes after i start at or after its low x, so they overlap
                    // it up to the first that starts beyond its high x.
                    const double ahx = cb.hx[i];
                    std::size_t end = i + 1;
                    while (end < size && cb.lx[end] <= ahx) ++end;
                    // Along y and z, and the owner cell: the one holding the low corner of the
                    // overlap (floor is monotone, so it is the larger of the two boxes' low
                    // cells on each axis: this one, where it is the low cell of either box).
                    const double aly = cb.ly[i], ahy = cb.hy[i], alz = cb.lz[i], ahz = cb.hz[i];
                    const unsigned alow = cb.low[i];
                    std::size_t nh = 0;
                    for (std::size_t j = i + 1; j < end; ++j) {
                        cb.hits[nh] = std::uint32_t(j);
                        nh += unsigned(aly <= cb.hy[j]) & unsigned(cb.ly[j] <= ahy) &
                              unsigned(alz <= cb.hz[j]) & unsigned(cb.lz[j] <= ahz) &
                              unsigned((alow | cb.low[j]) == 7u);
                    }
                    for (std::size_t h = 0; h < nh; ++h) {
                        const std::uint32_t ib = cb.tri[cb.hits[h]];
                        const std::uint32_t a = std::min(cb.tri[i], ib), b = std::max(cb.tri[i], ib);
                        if (!shared(a, b) && trianglesIntersect(X, tris[a], tris[b])) {
                            found[bk].push_back({a, b});
                            bound(found[bk], maxPairs);
                        }
                    }
                }
            }
        }
    });
    // The large boxes against every box (a large pair is met from both sides).
    std::vector<std::uint32_t> largeIds;
    for (std::size_t i = 0; i < n; ++i)
        if (used[i] && large[i]) largeIds.push_back(std::uint32_t(i));
    std::vector<std::vector<Pair>> foundLarge(largeIds.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, largeIds.size(), 1), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t k = r.begin(); k != r.end(); ++k) {
            const std::uint32_t l = largeIds[k];
            for (std::uint32_t i = 0; i < n; ++i) {
                if (i == l || !used[i] || !overlap(box[l], box[i])) continue;
                const std::uint32_t a = std::min(l, i), b = std::max(l, i);
                if (!shared(a, b) && trianglesIntersect(X, tris[a], tris[b])) {
                    foundLarge[k].push_back({a, b});
                    bound(foundLarge[k], maxPairs);
                }
            }
        }
    });
    for (auto* lists : {&found, &foundLarge})
        for (auto& f : *lists) {
            result.insert(result.end(), f.begin(), f.end());
            bound(result, maxPairs);
        }
    std::sort(result.begin(), result.end());
    result.erase(std::unique(result.begin(), result.end()), result.end());
    if (result.size() > maxPairs) result.resize(maxPairs);
    return result;
}

} // namespace detail
} // namespace vpi
