// comparison.cpp — running and judging the meshers (comparison.h).
#include "compare/comparison.h"
#include "compare/measure.h"

#include "vdb_particle_iso/error.h"

#include <algorithm>
#include <chrono>
#include <sstream>
#include <utility>

namespace vpi {
namespace compare {

namespace {

std::string formatNumber(double x)
{
    std::ostringstream os;
    os << x;
    return os.str();
}

/// (closed, genus) per component, sorted.
std::vector<std::pair<bool, int>> componentKeys(const TopologyReport& t)
{
    std::vector<std::pair<bool, int>> keys;
    keys.reserve(t.components.size());
    for (const auto& c : t.components) keys.emplace_back(c.closed, c.genus);
    std::sort(keys.begin(), keys.end());
    return keys;
}

} // namespace

std::string Budget::label() const
{
    if (targetVertices) return "target " + std::to_string(*targetVertices) + " vertices";
    return "scale " + formatNumber(scale);
}

ExtractSettings withBudget(const ExtractSettings& base, const Budget& budget)
{
    ExtractSettings s = base;
    s.particles.scale = budget.scale;
    s.targetVertices = budget.targetVertices;
    validate(s);
    return s;
}

ReferenceTopology referenceTopology(const Field& field)
{
    const TriangleMesh dense = volumeToMeshTriangles(field.grid(), field.isovalue(), 0.0);
    ReferenceTopology ref;
    ref.computed = true;
    ref.vertices = dense.vertices.size();
    ref.triangles = dense.triangles.size();
    ref.rawTopology = analyzeTopology(dense);

    TriangleMesh inside;
    inside.vertices = dense.vertices;
    inside.triangles.reserve(dense.triangles.size());
    Field::Sampler sampler(field);
    for (const auto& t : dense.triangles) {
        const Field::Vec3d c = (dense.vertices[t[0]] + dense.vertices[t[1]] + dense.vertices[t[2]]) / 3.0;
        if (sampler.inDomain(c)) inside.triangles.push_back(t);
    }
    ref.droppedTriangles = dense.triangles.size() - inside.triangles.size();
    ref.topology = ref.droppedTriangles == 0 ? ref.rawTopology : analyzeTopology(inside);
    return ref;
}

bool topologyMatches(const TopologyReport& reference, const TopologyReport& mesh, std::string* why)
{
    auto fail = [&](const std::string& reason) {
        if (why) *why = reason;
        return false;
    };
    if (mesh.components.size() != reference.components.size() ||
        componentKeys(mesh) != componentKeys(reference)) {
        return fail(topologySummary(mesh) + " vs reference " + topologySummary(reference));
    }
    for (const auto& c : mesh.components) {
        if (!c.manifold) return fail(topologySummary(mesh) + ", a component is not manifold");
    }
    if (reference.closedManifold() && !mesh.closedManifold()) {
        std::string what;
        auto count = [&](std::size_t n, const char* name) {
            if (n) what += (what.empty() ? "" : ", ") + std::to_string(n) + " " + name;
        };
        count(mesh.boundaryEdges, "boundary edges");
        count(mesh.nonManifoldEdges, "non-manifold edges");
        count(mesh.nonManifoldVertices, "non-manifold vertices");
        count(mesh.misorientedEdges, "misoriented edges");
        count(mesh.duplicateTriangles, "duplicate triangles");
        count(mesh.degenerateTriangles, "degenerate triangles");
        return fail(topologySummary(mesh) + ", not a closed manifold (" + what + ")");
    }
    if (why) why->clear();
    return true;
}

std::string topologySummary(const TopologyReport& topology)
{
    const auto keys = componentKeys(topology);
    std::size_t closed = 0;
    for (const auto& k : keys) closed += k.first ? 1 : 0;
    std::string s = std::to_string(keys.size()) + " ";
    if (closed == keys.size()) s += "closed";
    else if (closed == 0) s += "open";
    else s += std::to_string(closed) + " closed";
    s += " genus ";
    for (std::size_t i = 0; i < keys.size(); ++i) {
        if (i) s += ",";
        s += std::to_string(keys[i].second);
    }
    if (keys.empty()) s += "-";
    return s;
}

ComparisonGroup compareAtBudget(const Volume& volume, const Budget& budget,
                                const CompareSettings& settings, ReferenceTopology& reference,
                                const Progress& progress, const MethodCallback& onMethod)
{
    ComparisonGroup group;
    group.budget = budget;
    auto announce = [&](const char* method) {
        if (onMethod) onMethod(method);
    };

    // 1. Ours.
    announce("ours");
    const ExtractSettings oursSettings = withBudget(settings.ours, budget);
    auto t0 = std::chrono::steady_clock::now();
    ExtractResult ours = extractIsosurface(volume, oursSettings, progress);
    const double oursSeconds = secondsSince(t0);
    const Field& field = *ours.field;
    const double iso = ours.isovalue;
    // The budget counts the surface's vertices: particles left in no triangle do not count.
    group.vertexBudget = analyzeTopology(ours.mesh).vertices;
    if (group.vertexBudget == 0) {
        throw Error(Error::Kind::InvalidInput, "our method produced an empty mesh at " + budget.label() +
                                            ": nothing to compare");
    }
    {
        MethodRow row;
        row.method = "ours";
        row.mesh = std::move(ours.mesh);
        row.seconds = oursSeconds;
        row.particles = ours.particles.size();
        row.iterations = ours.particleStats.iterations;
        row.stopReason = ours.particleStats.stopReason;
        for (const auto& round : ours.budget.rounds) row.scaleRounds.push_back({round.scale, round.vertices});
        group.rows.push_back(std::move(row));
    }

    // 2. volumeToMesh at the same vertex count.
    announce("volumeToMesh");
    {
        AdaptivitySearchResult s =
            volumeToMeshAtCount(*volume.grid, iso, group.vertexBudget, settings.search);
        MethodRow row;
        row.method = "volumeToMesh";
        row.mesh = std::move(s.mesh);
        row.seconds = s.finalSeconds;
        row.adaptivity = s.adaptivity;
        row.tries = std::move(s.tries);
        row.searchSeconds = s.totalSeconds;
        group.rows.push_back(std::move(row));
    }

    // 3. Marching cubes + quadric decimation.
    announce("mc+decimation");
    {
        MethodRow row;
        row.method = "mc+decimation";
        t0 = std::chrono::steady_clock::now();
        const TriangleMesh dense = volumeToMeshTriangles(*volume.grid, iso, 0.0);
        row.denseSeconds = secondsSince(t0);
        row.denseVertices = dense.vertices.size();
        t0 = std::chrono::steady_clock::now();
        DecimationResult d = decimateQuadric(dense, group.vertexBudget);
        row.decimationSeconds = secondsSince(t0);
        row.seconds = row.denseSeconds + row.decimationSeconds;
        row.mesh = std::move(d.mesh);
        row.collapses = d.collapses;
        row.removedEdges = d.removedEdges;
        row.inputRepaired = d.inputRepaired;
        group.rows.push_back(std::move(row));
    }

#ifdef VPI_HAVE_VTK
    // 4. Flying edges + VTK's quadric decimation.
    announce("vtk-fe+decimation");
    {
        VtkDecimationResult v =
            flyingEdgesQuadric(*volume.grid, iso, field.outsideSign() > 0.0, group.vertexBudget);
        MethodRow row;
        row.method = "vtk-fe+decimation";
        row.mesh = std::move(v.mesh);
        row.seconds = v.totalSeconds;
        row.denseVertices = v.denseVertices;
        row.denseTriangles = v.denseTriangles;
        row.denseSeconds = v.samplingSeconds + v.contourSeconds;
        row.decimationSeconds = v.decimationSeconds;
        row.conversionSeconds = v.conversionSeconds;
        row.reductions = std::move(v.reductions);
        group.rows.push_back(std::move(row));
    }
#endif

    if (!reference.computed) reference = referenceTopology(field);

    // The same judge for all.
    for (MethodRow& row : group.rows) {
        announce(("judging " + row.method).c_str());
        row.report = judgeMesh(row.mesh, field, settings.report);
        row.topologyCorrect = topologyMatches(reference.topology, row.report.topology, &row.topologyWhy);
    }
    return group;
}

} // namespace compare
} // namespace vpi
