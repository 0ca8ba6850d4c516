// self_check.cpp — see self_check.h.
#include "vdb_particle_iso/self_check.h"

#include "analysis/quality_internal.h"
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/mesh_analysis.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <limits>
#include <utility>

namespace vpi {

namespace {

using Vec3d = openvdb::Vec3d;
using Tri = std::array<std::uint32_t, 3>;
constexpr std::uint32_t kNone = detail::kNoComponent;

void requirePositive(double value, const char* name)
{
    if (!(value > 0.0) || !std::isfinite(value)) {
        throw Error(Error::Kind::InvalidSetting, std::string("self-check: SelfCheckSettings::") + name +
                                               " must be a positive number, not " +
                                               std::to_string(value));
    }
}

bool indexDegenerate(const Tri& t) { return t[0] == t[1] || t[1] == t[2] || t[0] == t[2]; }

/// Mean edge length over the triangles that repeat no vertex index (0 when there are none).
double meanEdgeLength(const TriangleMesh& mesh)
{
    double sum = 0.0;
    std::size_t n = 0;
    for (const Tri& t : mesh.triangles) {
        if (indexDegenerate(t)) continue;
        const Vec3d &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
        const double s = (b - a).length() + (c - b).length() + (a - c).length();
        if (!std::isfinite(s)) continue;
        sum += s;
        n += 3;
    }
    return n > 0 ? sum / static_cast<double>(n) : 0.0;
}

/// Boundary edges (one triangle) of @a mesh, with that triangle, in ascending vertex order.
std::vector<std::pair<std::array<std::uint32_t, 2>, std::uint32_t>>
boundaryEdges(const TriangleMesh& mesh)
{
    std::vector<std::pair<std::uint64_t, std::uint32_t>> edges;
    edges.reserve(3 * mesh.triangles.size());
    for (std::uint32_t t = 0; t < mesh.triangles.size(); ++t) {
        const Tri& tri = mesh.triangles[t];
        if (indexDegenerate(tri)) continue;
        for (int k = 0; k < 3; ++k) {
            const std::uint64_t u = std::min(tri[k], tri[(k + 1) % 3]);
            const std::uint64_t v = std::max(tri[k], tri[(k + 1) % 3]);
            edges.emplace_back((u << 32) | v, t);
        }
    }
    std::sort(edges.begin(), edges.end());
    std::vector<std::pair<std::array<std::uint32_t, 2>, std::uint32_t>> result;
    for (std::size_t i = 0; i < edges.size();) {
        std::size_t j = i + 1;
        while (j < edges.size() && edges[j].first == edges[i].first) ++j;
        if (j - i == 1) {
            const std::uint64_t key = edges[i].first;
            result.push_back({{std::uint32_t(key >> 32), std::uint32_t(key & 0xffffffffu)},
                              edges[i].second});
        }
        i = j;
    }
    return result;
}

/// The reference surface without its caps: triangles whose centroid is out of the domain.
TriangleMesh isosurfaceReference(const Field& field)
{
    TriangleMesh ref = detail::referenceSurface(field);
    if (!field.hasEdge()) return ref;
    std::vector<char> keep(ref.triangles.size(), 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, ref.triangles.size(), 1024),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          Field::Sampler s(field);
                          for (std::size_t t = r.begin(); t != r.end(); ++t) {
                              const Tri& tri = ref.triangles[t];
                              const Vec3d c = (ref.vertices[tri[0]] + ref.vertices[tri[1]] +
                                               ref.vertices[tri[2]]) / 3.0;
                              keep[t] = s.inDomain(c) ? 1 : 0;
                          }
                      });
    std::size_t n = 0;
    for (std::size_t t = 0; t < ref.triangles.size(); ++t)
        if (keep[t]) ref.triangles[n++] = ref.triangles[t];
    ref.triangles.resize(n);
    return ref;
}

std::string plural(std::size_t n, const char* one, const char* many)
{
    return std::to_string(n) + " " + (n == 1 ? one : many);
}

std::string genusList(const std::vector<int>& g)
{
    std::string s;
    for (std::size_t i = 0; i < g.size(); ++i) s += (i ? "," : "") + std::to_string(g[i]);
    return s;
}

std::string voxels(double v)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f", v);
    return buf;
}

std::string summarize(const SelfCheck& c, const std::vector<int>& wrongMesh,
                      const std::vector<int>& wrongIso)
{
    std::vector<std::string> parts;
    auto count = [&](std::size_t n, const char* one, const char* many) {
        if (n > 0) parts.push_back(plural(n, one, many));
    };
    if (c.openComponents > 0)
        parts.push_back(std::to_string(c.openComponents) + " of " + std::to_string(c.components) +
                        (c.components == 1 ? " component open" : " components open"));
    count(c.boundaryEdges, "boundary edge", "boundary edges");
    count(c.nonManifoldEdges, "non-manifold edge", "non-manifold edges");
    count(c.nonManifoldVertices, "non-manifold vertex", "non-manifold vertices");
    count(c.misorientedEdges, "misoriented edge", "misoriented edges");
    count(c.duplicateTriangles, "duplicate triangle", "duplicate triangles");
    count(c.degenerateTriangles, "degenerate triangle", "degenerate triangles");
    if (c.inwardComponents > 0)
        parts.push_back(std::to_string(c.inwardComponents) + " of " + std::to_string(c.components) +
                        (c.components == 1 ? " component" : " components") + " inside out");
    if (c.unorientedComponents > 0)
        parts.push_back(std::to_string(c.unorientedComponents) + " of " +
                        std::to_string(c.components) +
                        (c.components == 1 ? " component" : " components") +
                        " not oriented by the field");
    if (c.intersectingPairs > 0)
        parts.push_back(std::to_string(c.intersectingPairs) + (c.intersectionsCapped ? "+" : "") +
                        (c.intersectingPairs == 1 ? " intersecting pair" : " intersecting pairs"));
    const std::size_t expected = c.isosurfaceComponents - c.leftOut.size();
    if (c.missingComponents > 0)
        parts.push_back(std::to_string(c.missingComponents) + " of " + std::to_string(expected) +
                        (expected == 1 ? " isosurface component" : " isosurface components") +
                        " missing (" + (c.missingComponents == 1 ? "" : "largest ") +
                        voxels(c.largestMissingVoxels) + " voxels across)");
    if (c.mergedComponents > 0)
        parts.push_back(plural(c.mergedComponents, "isosurface component",
                               "isosurface components") +
                        " joined to another in one mesh component");
    if (c.unmatchedComponents > 0)
        parts.push_back(plural(c.components, "component", "components") +
                        " where the isosurface has " + std::to_string(expected));
    if (c.genusMismatches > 0)
        parts.push_back("genus " + genusList(wrongMesh) + " where the isosurface has genus " +
                        genusList(wrongIso));
    if (c.coverageVoxels > c.coverageLimitVoxels)
        parts.push_back("isosurface " + voxels(c.coverageVoxels) +
                        " voxels from the mesh (at most " + voxels(c.coverageLimitVoxels) + ")");
    if (!c.leftOut.empty()) {
        double largest = 0.0;
        for (const LeftOutComponent& l : c.leftOut) largest = std::max(largest, l.sizeVoxels);
        parts.push_back("left out " +
                        plural(c.leftOut.size(), "isosurface component", "isosurface components") +
                        " too small for the level of detail (" +
                        (c.leftOut.size() == 1 ? "" : "largest ") + voxels(largest) +
                        " voxels across)");
    }
    std::string s;
    for (const std::string& p : parts) s += (s.empty() ? "" : ", ") + p;
    return s;
}


void validate(const SelfCheckSettings& settings)
{
    requirePositive(settings.coverageVoxels, "coverageVoxels");
    if (!(settings.coverageEdges >= 0.0) || !std::isfinite(settings.coverageEdges)) {
        throw Error(Error::Kind::InvalidSetting,
                    "self-check: SelfCheckSettings::coverageEdges must be a number >= 0, not " +
                        std::to_string(settings.coverageEdges));
    }
    requirePositive(settings.smallComponentEdges, "smallComponentEdges");
    requirePositive(settings.edgeRadiusVoxels, "edgeRadiusVoxels");
}

/// The check; @a getReference returns the reference, waiting for it if it is still being built.
template<typename GetReference>
SelfCheck judge(const TriangleMesh& mesh, const Field& field, const SelfCheckSettings& settings,
                GetReference&& getReference)
{
    const double voxel = field.voxelLength();
    SelfCheck sc;
    std::vector<std::uint32_t> comp;
    const TopologyReport topo = analyzeTopology(mesh, &comp); // validates the indices
    sc.components = topo.components.size();
    sc.nonManifoldEdges = topo.nonManifoldEdges;
    sc.nonManifoldVertices = topo.nonManifoldVertices;
    sc.misorientedEdges = topo.misorientedEdges;
    sc.duplicateTriangles = topo.duplicateTriangles;
    sc.degenerateTriangles = topo.degenerateTriangles;

    // Closed, except at the domain's edge.
    if (topo.boundaryEdges > 0) {
        std::vector<char> open(topo.components.size(), 0);
        if (!field.hasEdge()) {
            sc.boundaryEdges = topo.boundaryEdges;
            for (std::size_t c = 0; c < open.size(); ++c) open[c] = !topo.components[c].closed;
        } else {
            const auto edges = boundaryEdges(mesh);
            std::vector<char> inside(edges.size(), 0);
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, edges.size(), 256),
                              [&](const tbb::blocked_range<std::size_t>& r) {
                                  Field::Sampler s(field);
                                  for (std::size_t i = r.begin(); i != r.end(); ++i) {
                                      const Vec3d& a = mesh.vertices[edges[i].first[0]];
                                      const Vec3d& b = mesh.vertices[edges[i].first[1]];
                                      const double radius = settings.edgeRadiusVoxels * voxel +
                                                            0.5 * (b - a).length();
                                      inside[i] = s.edgeNear(0.5 * (a + b), radius) ? 0 : 1;
                                  }
                              });
            for (std::size_t i = 0; i < edges.size(); ++i) {
                if (!inside[i]) continue;
                ++sc.boundaryEdges;
                open[comp[edges[i].second]] = 1;
            }
        }
        for (char o : open) sc.openComponents += o ? 1 : 0;
    }

    // Outward.
    for (const ComponentReport& cr : detail::judgeComponents(mesh, field, topo, comp)) {
        if (cr.orientation == ComponentOrientation::Inward) ++sc.inwardComponents;
        else if (cr.orientation == ComponentOrientation::Mixed && cr.topology.manifold)
            ++sc.unorientedComponents;
    }

    // No intersecting pairs.
    const std::size_t cap = std::max<std::size_t>(settings.maxIntersectionPairs, 1);
    sc.intersectingPairs = findSelfIntersections(mesh, cap).size();
    sc.intersectionsCapped = sc.intersectingPairs >= cap;

    // The isosurface's components: reference vertices, their component and their distance to
    // the mesh (and the mesh component of the nearest triangle).
    const ContractReference& reference = getReference();
    const TriangleMesh& ref = reference.mesh;
    const TopologyReport& refTopo = reference.topology;
    const std::vector<std::uint32_t>& refComp = reference.triangleComponent;
    const std::size_t nRef = refTopo.components.size();
    std::vector<std::uint32_t> vertexComp(ref.vertices.size(), kNone);
    for (std::size_t t = 0; t < ref.triangles.size(); ++t) {
        if (refComp[t] == kNone) continue;
        for (std::uint32_t v : ref.triangles[t])
            if (vertexComp[v] == kNone) vertexComp[v] = refComp[t];
    }
    const detail::NearestTriangle nearest(mesh, voxel);
    std::vector<double> dist(ref.vertices.size(), 0.0);
    std::vector<std::uint32_t> nearComp(ref.vertices.size(), kNone);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, ref.vertices.size(), 256),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          Field::Sampler s(field);
                          for (std::size_t v = r.begin(); v != r.end(); ++v) {
                              if (vertexComp[v] == kNone) continue;
                              if (field.hasEdge() && !s.inDomain(ref.vertices[v])) {
                                  vertexComp[v] = kNone; // a cap's rim: not the isosurface
                                  continue;
                              }
                              std::uint32_t tri = kNone;
                              dist[v] = nearest.distance(ref.vertices[v], &tri) / voxel;
                              if (tri != kNone) nearComp[v] = comp[tri];
                          }
                      });

    const double meanEdge = meanEdgeLength(mesh);
    sc.meanEdgeVoxels = meanEdge / voxel;
    sc.coverageLimitVoxels =
        std::max(settings.coverageVoxels, settings.coverageEdges * sc.meanEdgeVoxels);
    const double limit = sc.coverageLimitVoxels;

    // Per reference component: its size and the mesh component nearest the most of its covered
    // vertices (ties: the smaller index).
    std::vector<openvdb::BBoxd> box(nRef);
    std::vector<std::pair<std::uint32_t, std::uint32_t>> votes; // (reference, mesh component)
    for (std::size_t v = 0; v < ref.vertices.size(); ++v) {
        if (vertexComp[v] == kNone) continue;
        box[vertexComp[v]].expand(ref.vertices[v]);
        if (nearComp[v] != kNone && dist[v] <= limit)
            votes.emplace_back(vertexComp[v], nearComp[v]);
    }
    std::sort(votes.begin(), votes.end());
    std::vector<std::uint32_t> match(nRef, kNone);
    std::vector<std::size_t> best(nRef, 0);
    for (std::size_t i = 0; i < votes.size();) {
        std::size_t j = i + 1;
        while (j < votes.size() && votes[j] == votes[i]) ++j;
        const std::uint32_t r = votes[i].first;
        if (j - i > best[r]) {
            best[r] = j - i;
            match[r] = votes[i].second;
        }
        i = j;
    }

    // Assign: the components the level of detail can hold first, then the small ones.
    const double small = settings.smallComponentEdges * meanEdge;
    std::vector<char> isSmall(nRef, 0), counted(nRef, 0);
    std::vector<char> present(nRef, 0); // with a vertex in the domain: isosurface, not cap
    for (std::size_t r = 0; r < nRef; ++r) {
        present[r] = box[r].isSorted() ? 1 : 0;
        isSmall[r] = present[r] && (box[r].max() - box[r].min()).length() < small;
    }
    sc.isosurfaceComponents = std::size_t(std::count(present.begin(), present.end(), 1));
    std::vector<std::uint32_t> owner(sc.components, kNone);
    std::vector<int> wrongMesh, wrongIso;
    auto pair = [&](std::size_t r) {
        owner[match[r]] = std::uint32_t(r);
        counted[r] = 1;
        const int gi = refTopo.components[r].genus, gm = topo.components[match[r]].genus;
        sc.isosurfaceGenera.push_back(gi);
        sc.meshGenera.push_back(gm);
        if (gi != gm) {
            ++sc.genusMismatches;
            wrongIso.push_back(gi);
            wrongMesh.push_back(gm);
        }
    };
    for (int pass = 0; pass < 2; ++pass) {
        for (std::size_t r = 0; r < nRef; ++r) {
            if (!present[r] || isSmall[r] != (pass == 1)) continue;
            const bool taken = match[r] != kNone && owner[match[r]] != kNone;
            if (match[r] != kNone && !taken) {
                pair(r);
            } else if (isSmall[r]) {
                const openvdb::BBoxd& b = box[r];
                sc.leftOut.push_back({b.getCenter(), (b.max() - b.min()).length() / voxel,
                                      refTopo.components[r].genus});
            } else if (taken) {
                ++sc.mergedComponents;
                counted[r] = 1;
            } else {
                ++sc.missingComponents;
                sc.largestMissingVoxels = std::max(sc.largestMissingVoxels,
                                                   (box[r].max() - box[r].min()).length() / voxel);
            }
        }
    }
    for (std::uint32_t o : owner) sc.unmatchedComponents += o == kNone ? 1 : 0;
    std::sort(sc.isosurfaceGenera.begin(), sc.isosurfaceGenera.end());
    std::sort(sc.meshGenera.begin(), sc.meshGenera.end());
    std::sort(wrongIso.begin(), wrongIso.end());
    std::sort(wrongMesh.begin(), wrongMesh.end());

    // Coverage over the components the mesh holds.
    for (std::size_t v = 0; v < ref.vertices.size(); ++v)
        if (vertexComp[v] != kNone && counted[vertexComp[v]])
            sc.coverageVoxels = std::max(sc.coverageVoxels, dist[v]);

    sc.ok = sc.openComponents == 0 && sc.boundaryEdges == 0 && sc.nonManifoldEdges == 0 &&
            sc.nonManifoldVertices == 0 && sc.misorientedEdges == 0 &&
            sc.duplicateTriangles == 0 && sc.degenerateTriangles == 0 &&
            sc.inwardComponents == 0 && sc.unorientedComponents == 0 &&
            sc.intersectingPairs == 0 && sc.missingComponents == 0 &&
            sc.mergedComponents == 0 && sc.unmatchedComponents == 0 &&
            sc.genusMismatches == 0 && !(sc.coverageVoxels > limit);
    sc.summary = summarize(sc, wrongMesh, wrongIso);
    return sc;
}

} // namespace

ContractReference makeContractReference(const Field& field)
{
    ContractReference r;
    r.mesh = isosurfaceReference(field);
    r.topology = analyzeTopology(r.mesh, &r.triangleComponent);
    return r;
}

SelfCheck checkOutputContract(const TriangleMesh& mesh, const Field& field,
                              const SelfCheckSettings& settings)
{
    validate(settings);
    ContractReference reference;
    std::exception_ptr failed;
    tbb::task_group building;
    building.run([&] {
        try {
            reference = makeContractReference(field);
        } catch (...) {
            failed = std::current_exception();
        }
    });
    // The task must be waited for also when judging the mesh throws.
    struct Join { tbb::task_group& g; ~Join() { g.wait(); } } join{building};
    return judge(mesh, field, settings, [&]() -> const ContractReference& {
        building.wait();
        if (failed) std::rethrow_exception(failed);
        return reference;
    });
}

SelfCheck checkOutputContract(const TriangleMesh& mesh, const Field& field,
                              const ContractReference& reference,
                              const SelfCheckSettings& settings)
{
    validate(settings);
    return judge(mesh, field, settings, [&]() -> const ContractReference& { return reference; });
}

} // namespace vpi
