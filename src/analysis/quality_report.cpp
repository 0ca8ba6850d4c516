// quality_report.cpp — see quality_report.h.
#include "vdb_particle_iso/quality_report.h"

#include "analysis/quality_internal.h"
#include "vdb_particle_iso/error.h"

#include <openvdb/math/Proximity.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <utility>

namespace vpi {

namespace {

using Vec3d = openvdb::Vec3d;
using Tri = std::array<std::uint32_t, 3>;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
constexpr int kMaxSubdivision = 64;


inline bool indexDegenerate(const Tri& t) { return t[0] == t[1] || t[1] == t[2] || t[0] == t[2]; }

/// |F| / |grad F| in voxels at @a p; NaN when the field cannot be evaluated there.
double pointError(Field::Sampler& s, const Vec3d& p, double invVoxel)
{
    if (!p.isFinite()) return kNaN;
    double F = 0.0;
    Vec3d g(0.0);
    if (!s.sample(p, F, g)) return kNaN;
    const double gl = g.length();
    if (!(gl > 0.0)) return F == 0.0 ? 0.0 : kInf;
    return std::abs(F) / gl * invVoxel;
}

/// Value at position floor(p * (n - 1)) of the ascending @a sorted list.
double percentile(const std::vector<double>& sorted, double p)
{
    if (sorted.empty()) return 0.0;
    const auto i = static_cast<std::size_t>(std::floor(p * static_cast<double>(sorted.size() - 1)));
    return sorted[std::min(i, sorted.size() - 1)];
}

/// Statistics of @a values, NaN entries counted as out of domain.
DistanceStats unweightedStats(const std::vector<double>& values)
{
    DistanceStats st;
    std::vector<double> v;
    v.reserve(values.size());
    for (double x : values) {
        if (std::isnan(x)) ++st.outOfDomain;
        else v.push_back(x);
    }
    st.samples = v.size();
    if (v.empty()) return st;
    double sum2 = 0.0;
    for (double x : v) sum2 += x * x; // fixed order: deterministic
    st.rms = std::sqrt(sum2 / static_cast<double>(v.size()));
    std::sort(v.begin(), v.end());
    st.p99 = percentile(v, 0.99);
    st.max = v.back();
    return st;
}

/// Area-weighted statistics; NaN values counted as out of domain.
DistanceStats weightedStats(const std::vector<double>& values, const std::vector<double>& weights)
{
    DistanceStats st;
    std::vector<std::pair<double, double>> v; // (value, weight)
    v.reserve(values.size());
    for (std::size_t i = 0; i < values.size(); ++i) {
        if (std::isnan(values[i])) ++st.outOfDomain;
        else v.emplace_back(values[i], weights[i]);
    }
    st.samples = v.size();
    if (v.empty()) return st;
    double sumW = 0.0, sumW2 = 0.0;
    for (const auto& [x, w] : v) {
        sumW += w;
        sumW2 += w * x * x;
    }
    st.rms = sumW > 0.0 ? std::sqrt(sumW2 / sumW) : 0.0;
    std::sort(v.begin(), v.end()); // ties broken by weight: a total order, deterministic
    st.max = v.back().first;
    st.p99 = st.max;
    const double target = 0.99 * sumW;
    double cum = 0.0;
    for (const auto& [x, w] : v) {
        cum += w;
        if (cum >= target) {
            st.p99 = x;
            break;
        }
    }
    return st;
}

/// Subdivision level of a triangle of area @a area (see the header).
int subdivision(double area, double density)
{
    if (!(area > 0.0) || !std::isfinite(area)) return 1;
    const double k = std::ceil(std::sqrt(area * density));
    return static_cast<int>(std::clamp(k, 1.0, static_cast<double>(kMaxSubdivision)));
}

/// Calls f(u, v) for the barycentric coordinates (of b and c) of the k*k sub-triangle centroids.
template<typename Fn>
void forEachSamplePoint(int k, Fn&& f)
{
    const double s = 1.0 / (3.0 * k);
    for (int i = 0; i < k; ++i) {
        for (int j = 0; i + j < k; ++j) {
            f((3 * i + 1) * s, (3 * j + 1) * s);                 // upward sub-triangle
            if (i + j < k - 1) f((3 * i + 2) * s, (3 * j + 2) * s); // downward one
        }
    }
}

void computeCoverage(const TriangleMesh& mesh, const Field& field, QualityReport& rep)
{
    const TriangleMesh ref = detail::referenceSurface(field);
    std::vector<Vec3d> samples(ref.vertices);
    samples.reserve(ref.vertices.size() + ref.triangles.size());
    for (const Tri& t : ref.triangles)
        samples.push_back((ref.vertices[t[0]] + ref.vertices[t[1]] + ref.vertices[t[2]]) / 3.0);
    rep.referenceVertices = ref.vertices.size();
    rep.referenceTriangles = ref.triangles.size();

    // For a fog volume, volumeToMesh also closes the surface where the active values meet the
    // inactive background (the faces of the data's box for the hyperboloid): those caps are not
    // part of the isosurface. Their samples lie in cells with an inactive corner, outside the
    // field's domain, and are left out (counted in outOfDomain), like the accuracy samples.
    const detail::NearestTriangle grid(mesh, field.voxelLength());
    const double invVoxel = 1.0 / field.voxelLength();
    const double excluded = std::numeric_limits<double>::quiet_NaN();
    std::vector<double> dist(samples.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, samples.size(), 256),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          Field::Sampler sampler(field);
                          for (std::size_t i = r.begin(); i != r.end(); ++i)
                              dist[i] = sampler.inDomain(samples[i])
                                            ? grid.distance(samples[i]) * invVoxel
                                            : excluded;
                      });
    rep.coverage = unweightedStats(dist);
    rep.coverage.rms = 0.0;
    rep.coverageComputed = true;
}

} // namespace

namespace detail {

TriangleMesh referenceSurface(const Field& field)
{
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(field.grid(), points, tris, quads, field.isovalue(), 0.0);
    TriangleMesh ref;
    ref.vertices.assign(points.begin(), points.end());
    ref.triangles.reserve(tris.size() + 2 * quads.size());
    for (const auto& t : tris) ref.triangles.push_back({t[0], t[1], t[2]});
    for (const auto& q : quads) {
        ref.triangles.push_back({q[0], q[1], q[2]});
        ref.triangles.push_back({q[0], q[2], q[3]});
    }
    return ref;
}

NearestTriangle::NearestTriangle(const TriangleMesh& mesh, double voxelLength)
    : mMesh(mesh), mBoxes(mesh.triangles.size())
{
    const auto& V = mesh.vertices;
    openvdb::BBoxd box;
    double edgeSum = 0.0;
    for (std::uint32_t t = 0; t < mesh.triangles.size(); ++t) {
        const Tri& tri = mesh.triangles[t];
        if (indexDegenerate(tri)) continue;
        const Vec3d &a = V[tri[0]], &b = V[tri[1]], &c = V[tri[2]];
        if (!a.isFinite() || !b.isFinite() || !c.isFinite()) continue;
        const double longest = std::max({(b - a).length(), (c - b).length(), (a - c).length()});
        if (!((b - a).cross(c - a).length() > 1e-12 * longest * longest)) continue; // zero area
        mTris.push_back(t);
        openvdb::BBoxd tb(a, a);
        tb.expand(b);
        tb.expand(c);
        mBoxes[t] = tb;
        edgeSum += (b - a).length() + (c - b).length() + (a - c).length();
        box.expand(a);
        box.expand(b);
        box.expand(c);
    }
    if (mTris.empty()) return;
    mH = std::max(voxelLength, edgeSum / (3.0 * static_cast<double>(mTris.size())));
    mOrigin = box.min();
    const Vec3d ext = box.extents();
    constexpr double kMaxCells = 4.0e6;
    for (;;) {
        double cells = 1.0;
        for (int i = 0; i < 3; ++i) {
            mDim[i] = static_cast<std::int64_t>(std::floor(ext[i] / mH)) + 1;
            cells *= static_cast<double>(mDim[i]);
        }
        if (cells <= kMaxCells) break;
        mH *= std::cbrt(cells / kMaxCells) * 1.01;
    }
    const std::size_t nCells = static_cast<std::size_t>(mDim[0] * mDim[1] * mDim[2]);
    mStart.assign(nCells + 1, 0);
    // Two passes: count, then fill (serial; the order of triangles in a cell is by index).
    for (int pass = 0; pass < 2; ++pass) {
        std::vector<std::uint32_t> fill;
        if (pass == 1) {
            for (std::size_t c = 0; c < nCells; ++c) mStart[c + 1] += mStart[c];
            mItems.resize(mStart[nCells]);
            fill.assign(mStart.begin(), mStart.end() - 1);
        }
        for (std::uint32_t t : mTris) {
            const openvdb::BBoxd& tb = mBoxes[t];
            std::array<std::int64_t, 3> lo, hi;
            for (int i = 0; i < 3; ++i) {
                lo[i] = clampCell(i, cellOf(tb.min()[i], i));
                hi[i] = clampCell(i, cellOf(tb.max()[i], i));
            }
            for (std::int64_t x = lo[0]; x <= hi[0]; ++x)
                for (std::int64_t y = lo[1]; y <= hi[1]; ++y)
                    for (std::int64_t z = lo[2]; z <= hi[2]; ++z) {
                        const std::size_t c = index(x, y, z);
                        if (pass == 0) ++mStart[c + 1];
                        else mItems[fill[c]++] = t;
                    }
        }
    }
}


double NearestTriangle::distance(const Vec3d& p, std::uint32_t* triangle) const
{
    if (mTris.empty() || !p.isFinite()) return kInf;
    std::array<std::int64_t, 3> c;
    std::int64_t r0 = 0, rMax = 0;
    double margin = mH; // distance from p to the faces of its cell
    for (int i = 0; i < 3; ++i) {
        const double f = std::floor((p[i] - mOrigin[i]) / mH);
        c[i] = static_cast<std::int64_t>(std::clamp(f, -1e15, 1e15));
        r0 = std::max({r0, -c[i], c[i] - (mDim[i] - 1)});
        rMax = std::max({rMax, c[i], mDim[i] - 1 - c[i]});
        const double lo = p[i] - (mOrigin[i] + static_cast<double>(c[i]) * mH);
        margin = std::min({margin, lo, mH - lo});
    }
    margin = std::max(margin, 0.0);
    double best2 = kInf;
    std::uint32_t bestTri = kNone;
    const auto& V = mMesh.vertices;
    for (std::int64_t r = r0; r <= rMax; ++r) {
        // A triangle outside the rings visited so far is farther than their margin from p.
        if (r > r0) {
            const double bound = static_cast<double>(r - 1) * mH + margin;
            if (best2 <= bound * bound) break;
        }
        const std::int64_t x0 = std::max(-r, -c[0]), x1 = std::min(r, mDim[0] - 1 - c[0]);
        const std::int64_t y0 = std::max(-r, -c[1]), y1 = std::min(r, mDim[1] - 1 - c[1]);
        for (std::int64_t dx = x0; dx <= x1; ++dx) {
            for (std::int64_t dy = y0; dy <= y1; ++dy) {
                const bool side = std::abs(dx) == r || std::abs(dy) == r;
                auto visit = [&](std::int64_t dz) {
                    const std::int64_t z = c[2] + dz;
                    if (z < 0 || z >= mDim[2]) return;
                    const std::size_t cell = index(c[0] + dx, c[1] + dy, z);
                    for (std::size_t k = mStart[cell]; k < mStart[cell + 1]; ++k) {
                        // Not nearer than its bounding box: skip it when that is too far.
                        const openvdb::BBoxd& tb = mBoxes[mItems[k]];
                        double box2 = 0.0;
                        for (int i = 0; i < 3; ++i) {
                            const double d =
                                std::max({tb.min()[i] - p[i], 0.0, p[i] - tb.max()[i]});
                            box2 += d * d;
                        }
                        if (box2 > best2) continue;
                        const Tri& tri = mMesh.triangles[mItems[k]];
                        Vec3d uvw;
                        const Vec3d q = openvdb::math::closestPointOnTriangleToPoint(
                            V[tri[0]], V[tri[1]], V[tri[2]], p, uvw);
                        const double d2 = (q - p).lengthSqr();
                        if (d2 < best2 || (d2 == best2 && mItems[k] < bestTri)) {
                            best2 = d2;
                            bestTri = mItems[k];
                        }
                    }
                };
                if (side) {
                    for (std::int64_t dz = -r; dz <= r; ++dz) visit(dz);
                } else {
                    visit(-r);
                    visit(r);
                }
            }
        }
    }
    if (triangle && bestTri != kNone) *triangle = bestTri;
    return std::sqrt(best2);
}


std::int64_t NearestTriangle::cellOf(double x, int axis) const
{
    return static_cast<std::int64_t>(std::floor((x - mOrigin[axis]) / mH));
}

std::int64_t NearestTriangle::clampCell(int axis, std::int64_t c) const
{
    return std::clamp<std::int64_t>(c, 0, mDim[axis] - 1);
}

std::size_t NearestTriangle::index(std::int64_t x, std::int64_t y, std::int64_t z) const
{
    return static_cast<std::size_t>((x * mDim[1] + y) * mDim[2] + z);
}

std::vector<ComponentReport> judgeComponents(const TriangleMesh& mesh, const Field& field,
                                             const TopologyReport& topo,
                                             const std::vector<std::uint32_t>& comp)
{
    // Each triangle votes with its area, by the field's gradient at its centroid.
    const auto& V = mesh.vertices;
    const auto& T = mesh.triangles;
    std::vector<double> outwardArea(T.size(), 0.0), votedArea(T.size(), 0.0);
    const double sign = field.outsideSign();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, T.size(), 256),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          Field::Sampler s = field.sampler();
                          for (std::size_t t = r.begin(); t != r.end(); ++t) {
                              const Vec3d &a = V[T[t][0]], &b = V[T[t][1]], &c = V[T[t][2]];
                              const double area = 0.5 * (b - a).cross(c - a).length();
                              if (!(area > 0.0) || !std::isfinite(area)) continue;
                              double F = 0.0;
                              Vec3d g(0.0);
                              if (s.sample((a + b + c) / 3.0, F, g)) {
                                  votedArea[t] = area;
                                  if (sign * g.dot((b - a).cross(c - a)) > 0.0)
                                      outwardArea[t] = area;
                              }
                          }
                      });
    std::vector<double> out(topo.components.size(), 0.0), voted(out.size(), 0.0);
    for (std::size_t t = 0; t < T.size(); ++t) { // serial, in triangle order: deterministic
        if (comp[t] == kNoComponent) continue;
        out[comp[t]] += outwardArea[t];
        voted[comp[t]] += votedArea[t];
    }
    std::vector<ComponentReport> reports(topo.components.size());
    for (std::size_t c = 0; c < reports.size(); ++c) {
        ComponentReport& cr = reports[c];
        cr.topology = topo.components[c];
        cr.outwardAreaFraction = voted[c] > 0.0 ? out[c] / voted[c] : 0.0;
        if (!cr.topology.manifold || voted[c] <= 0.0) cr.orientation = ComponentOrientation::Mixed;
        else if (cr.outwardAreaFraction >= 0.5) cr.orientation = ComponentOrientation::Outward;
        else cr.orientation = ComponentOrientation::Inward;
    }
    return reports;
}

} // namespace detail

const char* toString(ComponentOrientation o)
{
    switch (o) {
    case ComponentOrientation::Outward: return "outward";
    case ComponentOrientation::Inward: return "inward";
    case ComponentOrientation::Mixed: break;
    }
    return "mixed";
}

QualityReport judgeMesh(const TriangleMesh& mesh, const Field& field, const ReportSettings& settings)
{
    if (!(settings.samplesPerVoxelArea > 0.0) || !std::isfinite(settings.samplesPerVoxelArea)) {
        throw Error(Error::Kind::InvalidSetting, "quality report: samplesPerVoxelArea must be a positive number, not " +
                                               std::to_string(settings.samplesPerVoxelArea));
    }
    QualityReport rep;
    std::vector<std::uint32_t> comp;
    rep.topology = analyzeTopology(mesh, &comp); // validates the indices (throws Kind::InvalidInput)
    rep.vertices = mesh.vertices.size();
    rep.triangles = mesh.triangles.size();
    rep.voxelLength = field.voxelLength();
    rep.isovalue = field.isovalue();
    rep.quality = triangleQuality(mesh);

    const auto& V = mesh.vertices;
    const auto& T = mesh.triangles;
    const double invVoxel = 1.0 / field.voxelLength();
    const double density = settings.samplesPerVoxelArea * invVoxel * invVoxel;

    // Accuracy at the referenced vertices.
    {
        std::vector<char> referenced(V.size(), 0);
        for (const Tri& t : T)
            for (std::uint32_t i : t) referenced[i] = 1;
        std::vector<double> err(V.size(), kNaN);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, V.size(), 1024),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                              Field::Sampler s = field.sampler();
                              for (std::size_t i = r.begin(); i != r.end(); ++i)
                                  if (referenced[i]) err[i] = pointError(s, V[i], invVoxel);
                          });
        std::vector<double> used;
        used.reserve(V.size());
        for (std::size_t i = 0; i < V.size(); ++i)
            if (referenced[i]) used.push_back(err[i]);
        rep.vertexAccuracy = unweightedStats(used);
    }

    // Accuracy at the area-weighted interior samples.
    {
        std::vector<std::size_t> offset(T.size() + 1, 0);
        std::vector<double> area(T.size(), 0.0);
        for (std::size_t t = 0; t < T.size(); ++t) {
            const Vec3d &a = V[T[t][0]], &b = V[T[t][1]], &c = V[T[t][2]];
            area[t] = 0.5 * (b - a).cross(c - a).length();
            const int k = subdivision(area[t], density);
            offset[t + 1] = offset[t] + static_cast<std::size_t>(k) * static_cast<std::size_t>(k);
        }
        std::vector<double> err(offset.back(), kNaN), weight(offset.back(), 0.0);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, T.size(), 256),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                              Field::Sampler s = field.sampler();
                              for (std::size_t t = r.begin(); t != r.end(); ++t) {
                                  const Vec3d &a = V[T[t][0]], &b = V[T[t][1]], &c = V[T[t][2]];
                                  const std::size_t n = offset[t + 1] - offset[t];
                                  const double w = std::isfinite(area[t]) ? area[t] / static_cast<double>(n) : 0.0;
                                  const int k = static_cast<int>(std::lround(std::sqrt(static_cast<double>(n))));
                                  std::size_t i = offset[t];
                                  forEachSamplePoint(k, [&](double u, double v) {
                                      err[i] = pointError(s, a + u * (b - a) + v * (c - a), invVoxel);
                                      weight[i] = w;
                                      ++i;
                                  });
                              }
                          });
        rep.surfaceAccuracy = weightedStats(err, weight);
    }

    rep.components = detail::judgeComponents(mesh, field, rep.topology, comp);

    if (settings.coverage) computeCoverage(mesh, field, rep);

    if (settings.intersections) {
        const std::size_t cap = std::max<std::size_t>(settings.maxIntersectionPairs, 1);
        const auto pairs = findSelfIntersections(mesh, cap);
        rep.intersectingPairs = pairs.size();
        rep.intersectionsCapped = pairs.size() >= cap;
        rep.intersectionsComputed = true;
    }
    return rep;
}

} // namespace vpi
