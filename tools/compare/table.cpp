// table.cpp — Markdown and JSON output of the comparison (table.h).
#include "compare/table.h"

#include "analysis/report_json.h"
#include "vdb_particle_iso/quality_report.h"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>

namespace vpi {
namespace compare {

namespace {

std::string fixed(double x, int digits)
{
    if (!std::isfinite(x)) return "inf";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", digits, x);
    return buf;
}

/// Seconds with three significant digits at least, never in exponent form.
std::string seconds(double s)
{
    if (s >= 10.0) return fixed(s, 1);
    if (s >= 1.0) return fixed(s, 2);
    return fixed(s, 3);
}

nlohmann::json number(double x)
{
    return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr);
}

std::string gridClass(bool levelSet) { return levelSet ? "level set" : "fog volume"; }

std::string notes(const ComparisonGroup& g)
{
    std::string s;
    for (const MethodRow& r : g.rows) {
        if (r.method == "ours") {
            s += "ours: " + std::to_string(r.particles) + " particles, " +
                 std::to_string(r.iterations) + " iterations (" + r.stopReason + ")";
            if (r.report.topology.unreferencedVertices > 0) {
                s += ", " + std::to_string(r.report.topology.unreferencedVertices) +
                     " particles in no triangle (not counted as vertices)";
            }
            if (r.scaleRounds.size() > 1) {
                s += "; scale rounds";
                for (const auto& round : r.scaleRounds) {
                    s += " " + fixed(round.scale, 3) + " -> " + std::to_string(round.vertices) + ",";
                }
                s.pop_back();
            }
            s += ". ";
        } else if (r.method == "volumeToMesh") {
            s += "volumeToMesh: adaptivity " + fixed(r.adaptivity, 6) + " after " +
                 std::to_string(r.tries.size()) + " tries (search " + seconds(r.searchSeconds) +
                 " s), winding flipped to outward. ";
        } else if (r.method == "mc+decimation") {
            s += "mc+decimation: " + std::to_string(r.denseVertices) + " marching-cubes vertices (" +
                 seconds(r.denseSeconds) + " s), " + std::to_string(r.collapses) +
                 " Garland-Heckbert edge collapses (" + seconds(r.decimationSeconds) + " s)" +
                 (r.inputRepaired ? ", input soup repaired by CGAL" : "") + ". ";
        } else if (r.method == "vtk-fe+decimation") {
            s += "vtk-fe+decimation: " + std::to_string(r.denseVertices) + " flying-edges vertices (" +
                 seconds(r.denseSeconds) + " s with the sampling), vtkQuadricDecimation";
            for (std::size_t i = 0; i < r.reductions.size(); ++i) {
                s += std::string(i ? ", then" : "") + " target reduction " + fixed(r.reductions[i], 4);
            }
            if (r.reductions.empty()) s += " not needed";
            s += " (" + seconds(r.decimationSeconds) + " s).";
        }
    }
    while (!s.empty() && s.back() == ' ') s.pop_back();
    return s;
}

} // namespace

std::string markdownTable(const RunInfo& info, const std::vector<ComparisonGroup>& groups)
{
    std::ostringstream os;
    os << "## vdb_iso_compare: " << info.input << "\n\n";
    os << "Grid '" << info.grid << "' (" << gridClass(info.levelSet) << "), isovalue "
       << info.isovalue << ", threads " << info.threads << ". Reference (volumeToMesh, adaptivity 0): "
       << info.reference.vertices << " vertices, " << info.reference.triangles << " triangles, "
       << topologySummary(info.reference.topology);
    if (info.reference.droppedTriangles > 0) {
        os << " inside the field's domain (whole surface " << topologySummary(info.reference.rawTopology)
           << "; " << info.reference.droppedTriangles << " triangles outside the domain left out)";
    }
    os << ". Errors and coverage in voxels; all meshes judged by vpi::judgeMesh.\n";
    for (const ComparisonGroup& g : groups) {
        os << "\n### " << g.budget.label() << ", N = " << g.vertexBudget << " vertices\n\n";
        os << "| method | vertices | triangles | min angle | < 30° | surface RMS | surface max "
              "| coverage max | topology | intersecting pairs | seconds | ours / this |\n";
        os << "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: | ---: |\n";
        const double oursSeconds = g.rows.empty() ? 0.0 : g.rows.front().seconds;
        for (const MethodRow& r : g.rows) {
            const QualityReport& q = r.report;
            const std::string topo = r.topologyCorrect ? "yes: " + topologySummary(q.topology)
                                                       : "no: " + r.topologyWhy;
            os << "| " << r.method << " | " << q.topology.vertices << " | " << q.triangles << " | "
               << fixed(q.quality.minAngleDeg, 1) << "° | " << fixed(100.0 * q.quality.fractionUnder30, 2)
               << "% | " << fixed(q.surfaceAccuracy.rms, 3) << " | " << fixed(q.surfaceAccuracy.max, 3)
               << " | " << (q.coverageComputed ? fixed(q.coverage.max, 3) : std::string("-")) << " | "
               << topo << " | "
               << (q.intersectionsComputed ? std::to_string(q.intersectingPairs) +
                                                  (q.intersectionsCapped ? "+" : "")
                                            : std::string("-"))
               << " | " << seconds(r.seconds) << " | "
               << (r.seconds > 0.0 ? fixed(oursSeconds / r.seconds, 2) : std::string("-")) << " |\n";
        }
        os << "\n" << notes(g) << "\n";
    }
    return os.str();
}

nlohmann::json comparisonJson(const RunInfo& info, const std::vector<ComparisonGroup>& groups)
{
    nlohmann::json j;
    j["schema"] = "vdb_iso_compare/1";
    j["input"] = info.input;
    j["grid"] = info.grid;
    j["grid_class"] = gridClass(info.levelSet);
    j["isovalue"] = info.isovalue;
    j["threads"] = info.threads;
    j["reference"] = {{"vertices", info.reference.vertices},
                      {"triangles", info.reference.triangles},
                      {"triangles_outside_domain", info.reference.droppedTriangles},
                      {"topology", topologySummary(info.reference.topology)},
                      {"closed_manifold", info.reference.topology.closedManifold()},
                      {"whole_surface_topology", topologySummary(info.reference.rawTopology)}};
    nlohmann::json jg = nlohmann::json::array();
    for (const ComparisonGroup& g : groups) {
        nlohmann::json group;
        group["budget"] = {{"scale", g.budget.scale},
                           {"target_vertices", g.budget.targetVertices
                                                   ? nlohmann::json(*g.budget.targetVertices)
                                                   : nlohmann::json(nullptr)},
                           {"label", g.budget.label()}};
        group["vertex_budget"] = g.vertexBudget;
        const double oursSeconds = g.rows.empty() ? 0.0 : g.rows.front().seconds;
        nlohmann::json methods = nlohmann::json::array();
        for (const MethodRow& r : g.rows) {
            const QualityReport& q = r.report;
            nlohmann::json m;
            m["method"] = r.method;
            m["vertices"] = q.topology.vertices;
            m["unreferenced_vertices"] = q.topology.unreferencedVertices;
            m["triangles"] = q.triangles;
            m["min_angle_deg"] = number(q.quality.minAngleDeg);
            m["percent_under_30"] = number(100.0 * q.quality.fractionUnder30);
            m["surface_rms"] = number(q.surfaceAccuracy.rms);
            m["surface_max"] = number(q.surfaceAccuracy.max);
            m["coverage_max"] = q.coverageComputed ? number(q.coverage.max) : nlohmann::json(nullptr);
            m["topology_correct"] = r.topologyCorrect;
            m["topology_why"] = r.topologyWhy;
            m["topology"] = topologySummary(q.topology);
            m["closed_manifold"] = q.topology.closedManifold();
            m["intersecting_pairs"] = q.intersectionsComputed ? nlohmann::json(q.intersectingPairs)
                                                              : nlohmann::json(nullptr);
            m["seconds"] = r.seconds;
            m["time_ratio_ours_over_this"] = r.seconds > 0.0 ? number(oursSeconds / r.seconds)
                                                             : nlohmann::json(nullptr);
            nlohmann::json d = nlohmann::json::object();
            if (r.method == "ours") {
                nlohmann::json rounds = nlohmann::json::array();
                for (const auto& round : r.scaleRounds) {
                    rounds.push_back({{"scale", round.scale}, {"vertices", round.vertices}});
                }
                d = {{"particles", r.particles},
                     {"iterations", r.iterations},
                     {"stop_reason", r.stopReason},
                     {"scale_rounds", rounds}};
            } else if (r.method == "volumeToMesh") {
                nlohmann::json tries = nlohmann::json::array();
                for (const auto& t : r.tries) tries.push_back({{"adaptivity", t.adaptivity}, {"vertices", t.vertices}});
                d = {{"adaptivity", r.adaptivity},
                     {"tries", tries},
                     {"search_seconds", r.searchSeconds},
                     {"winding", "flipped to outward"}};
            } else if (r.method == "mc+decimation") {
                d = {{"dense_vertices", r.denseVertices},
                     {"dense_seconds", r.denseSeconds},
                     {"decimation_seconds", r.decimationSeconds},
                     {"edge_collapses", r.collapses},
                     {"removed_edges", r.removedEdges},
                     {"input_repaired", r.inputRepaired},
                     {"policy", "CGAL GarlandHeckbert_plane_policies, Bounded_normal_change_placement"}};
            } else if (r.method == "vtk-fe+decimation") {
                d = {{"dense_vertices", r.denseVertices},
                     {"dense_triangles", r.denseTriangles},
                     {"dense_seconds", r.denseSeconds},
                     {"decimation_seconds", r.decimationSeconds},
                     {"conversion_seconds", r.conversionSeconds},
                     {"target_reductions", r.reductions},
                     {"policy", "vtkFlyingEdges3D, vtkCleanPolyData, vtkQuadricDecimation, VTK defaults"}};
            }
            m["details"] = d;
            m["report"] = nlohmann::json::parse(reportJson(q, -1));
            methods.push_back(std::move(m));
        }
        group["methods"] = std::move(methods);
        jg.push_back(std::move(group));
    }
    j["groups"] = std::move(jg);
    return j;
}

} // namespace compare
} // namespace vpi
