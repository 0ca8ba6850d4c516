// triangulate.cpp — paper, section 6, made parallel and repaired so that the contract in
// triangulate.h holds on every input.
//
// Two primary passes propose the triangles (TriangulationSettings::method); steps 3-4 below
// (the repairs) are common to both.
//
// The stages live in their own files (shared declarations: detail/triangulate_internal.h):
//   steps 1-2, front method:     triangulate_front.cpp (FrontBlock, frontPass);
//   steps 1-2, consensus method: triangulate_consensus.cpp (StarBuilder, agreement);
//   steps 3-4, both:             triangulate_repair.cpp (HoleRepair, crossings, QualityRepair);
// this file validates the input, builds the symmetric web and the tangent frames, runs the
// stages in order and assembles the result.
//
// Steps 2 and 3 are sequential but touch each candidate once (a sort and a linear scan), so
// they cost a small share of step 1; the whole is O(particles * web size).
#include "vdb_particle_iso/triangulate.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/field.h"

#include "triangulate/triangulate_internal.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace vpi {

namespace {

using namespace detail;

/// The web made symmetric (j in web[i] iff i in web[j]), each list nearest first, ties by id:
/// the paper's lists are kept per particle and need not agree.
Web symmetricWeb(const Particles& P, std::size_t grain)
{
    const std::size_t n = P.size();
    Web web;
    // Room for each list: its own entries and those naming it; filled both ways, then each list
    // sorted and its repeats dropped (mCount).
    web.mCount.assign(n, 0);
    for (std::size_t i = 0; i < n; ++i)
        for (std::uint32_t j : P.neighbors[i])
            if (j != i) {
                ++web.mCount[i];
                ++web.mCount[j];
            }
    web.mStart.resize(n + 1);
    web.mStart[0] = 0;
    for (std::size_t i = 0; i < n; ++i) web.mStart[i + 1] = web.mStart[i] + web.mCount[i];
    web.mIds.resize(web.mStart[n]);
    std::fill(web.mCount.begin(), web.mCount.end(), 0u);
    for (std::uint32_t i = 0; i < n; ++i)
        for (std::uint32_t j : P.neighbors[i]) {
            if (j == i) continue;
            web.mIds[web.mStart[i] + web.mCount[i]++] = j;
            web.mIds[web.mStart[j] + web.mCount[j]++] = i;
        }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          std::vector<std::pair<double, std::uint32_t>> tmp;
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                              tmp.clear();
                              std::uint32_t* list = web.mIds.data() + web.mStart[i];
                              for (std::uint32_t k = 0; k < web.mCount[i]; ++k) {
                                  const std::uint32_t j = list[k];
                                  tmp.emplace_back((P.positions[j] - P.positions[i]).lengthSqr(), j);
                              }
                              std::sort(tmp.begin(), tmp.end());
                              tmp.erase(std::unique(tmp.begin(), tmp.end()), tmp.end());
                              web.mCount[i] = std::uint32_t(tmp.size());
                              for (std::size_t k = 0; k < tmp.size(); ++k) list[k] = tmp[k].second;
                          }
                      });
    return web;
}

void validate(const Particles& P, const TriangulationSettings& s)
{
    const std::size_t n = P.positions.size();
    auto bad = [](const std::string& m) { throw Error(Error::Kind::InvalidInput, "triangulate: " + m); };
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
    auto badS = [](const std::string& m) { throw Error(Error::Kind::InvalidSetting, "triangulate: " + m); };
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

TriangleMesh triangulateImpl(const Particles& P, const std::vector<std::uint8_t>& border,
                             const std::vector<std::uint8_t>& onFace,
                             const TriangulationSettings& settings, TriangulationStats* statsOut,
                             const Progress& progress)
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
    const double secondsSetup = seconds(t0);   // web and frames
    poll(progress, "triangulation", 0.1);
    MeshBuilder mesh(P, frames);
    if (settings.method == TriangulationMethod::Front) {
        // Steps 1-2 of the front method: the paper's edge-list advance per block, stitched.
        t0 = std::chrono::steady_clock::now();
        frontPass(P, web, frames, border, settings, mesh, stats);
        stats.secondsStars = seconds(t0);
    } else {
        // Steps 1-2 of the consensus method: every star at once, then their agreement.
        consensusPass(P, web, frames, settings, mesh, stats);
    }
    stats.secondsStars += secondsSetup;
    poll(progress, "triangulation", 0.6);

    // Step 3: repair.
    t0 = std::chrono::steady_clock::now();
    if (settings.repair) repairHoles(P, web, border, onFace, mesh, settings, stats);
    stats.secondsRepair = seconds(t0);
    poll(progress, "triangulation", 0.8);

    // Step 4: quality.
    t0 = std::chrono::steady_clock::now();
    if (settings.repair) repairQuality(P, border, mesh, settings, stats);
    stats.secondsQuality = seconds(t0);
    poll(progress, "triangulation", 1.0);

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
                         TriangulationStats* stats, const Progress& progress)
{
    validate(P, settings);
    std::vector<std::uint8_t> border(P.size(), 0);
    if (!P.onBoundary.empty()) border = P.onBoundary;
    return triangulateImpl(P, border, {}, settings, stats, progress);
}

TriangleMesh triangulate(const Particles& P, const Field& field,
                         const TriangulationSettings& settings, TriangulationStats* stats,
                         const Progress& progress)
{
    validate(P, settings);
    const std::size_t n = P.size();
    // border: flagged, or the domain ends within half the radius along an axis; onFace: the
    // domain ends within the radius (where the surface's border may run, see repairHoles).
    // "Ends" is tested along the whole segment, every half voxel (the cells out of a fog
    // volume's domain are the thin band around its edge voxels: the end point alone may jump
    // across it), and only near an edge voxel (Sampler::edgeNear): a level set, a sparse fog
    // volume and a dense one whose surface keeps inside the box have none.
    std::vector<std::uint8_t> border(n, 0), onFace(n, 0);
    const double probeStep = 0.5 * [&] {
        const Vec3d vs = field.transform().voxelSize();
        return std::min({vs[0], vs[1], vs[2]});
    }();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, settings.grainSize),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          Field::Sampler sampler = field.sampler();
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                              bool b = !P.onBoundary.empty() && P.onBoundary[i];
                              bool f = b;
                              const double full = P.radius[i];
                              if (!b && sampler.edgeNear(P.positions[i], full)) {
                                  // m probes per direction at full * j / m, j = 1..m; m even, so
                                  // that j = m / 2 is half the radius.
                                  const int m = 2 * std::max(1, int(std::ceil(0.5 * full / probeStep)));
                                  for (int k = 0; k < 6 && !b; ++k)
                                      for (int j = 1; j <= m; ++j) {
                                          Vec3d x = P.positions[i];
                                          const double d = full * j / m;
                                          x[k / 2] += (k % 2 ? d : -d);
                                          if (sampler.inDomain(x)) continue;
                                          b = 2 * j <= m;
                                          f = true;
                                          break;
                                      }
                              }
                              border[i] = b ? 1 : 0;
                              onFace[i] = b || f ? 1 : 0;
                          }
                      });
    return triangulateImpl(P, border, onFace, settings, stats, progress);
}

} // namespace vpi
