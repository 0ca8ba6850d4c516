// report_json.cpp — see report_json.h.
#include "analysis/report_json.h"

#include <nlohmann/json.hpp>

#include <cmath>

namespace vpi {

namespace {

nlohmann::json number(double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); }

nlohmann::json statsJson(const DistanceStats& s, bool withRms = true)
{
    nlohmann::json j;
    j["samples"] = s.samples;
    j["out_of_domain"] = s.outOfDomain;
    if (withRms) j["rms"] = number(s.rms);
    j["p99"] = number(s.p99);
    j["max"] = number(s.max);
    return j;
}

} // namespace

std::string reportJson(const QualityReport& r, int indent)
{
    using nlohmann::json;
    json j;
    j["vertices"] = r.vertices;
    j["triangles"] = r.triangles;
    j["voxel_length"] = number(r.voxelLength);
    j["isovalue"] = number(r.isovalue);
    j["quality"] = {
        {"min_angle_deg", number(r.quality.minAngleDeg)},
        {"p5_min_angle_deg", number(r.quality.p5MinAngleDeg)},
        {"percent_under_20", number(100.0 * r.quality.fractionUnder20)},
        {"percent_under_30", number(100.0 * r.quality.fractionUnder30)},
        {"mean_radius_ratio", number(r.quality.meanRadiusRatio)},
    };
    j["accuracy"] = {{"unit", "voxel"},
                     {"vertices", statsJson(r.vertexAccuracy)},
                     {"surface", statsJson(r.surfaceAccuracy)}};
    if (r.coverageComputed) {
        json c = statsJson(r.coverage, false);
        c["unit"] = "voxel";
        c["reference_vertices"] = r.referenceVertices;
        c["reference_triangles"] = r.referenceTriangles;
        j["coverage"] = c;
    } else {
        j["coverage"] = nullptr;
    }
    const TopologyReport& t = r.topology;
    std::size_t closed = 0;
    for (const auto& c : t.components) closed += c.closed ? 1 : 0;
    json topo = {
        {"components", t.components.size()},
        {"closed_components", closed},
        {"boundary_edges", t.boundaryEdges},
        {"boundary_loops", t.boundaryLoops},
        {"non_manifold_edges", t.nonManifoldEdges},
        {"non_manifold_vertices", t.nonManifoldVertices},
        {"misoriented_edges", t.misorientedEdges},
        {"duplicate_triangles", t.duplicateTriangles},
        {"degenerate_triangles", t.degenerateTriangles},
        {"unreferenced_vertices", t.unreferencedVertices},
        {"closed_manifold", t.closedManifold()},
    };
    if (r.intersectionsComputed) {
        topo["intersecting_pairs"] = r.intersectingPairs;
        topo["intersections_capped"] = r.intersectionsCapped;
    } else {
        topo["intersecting_pairs"] = nullptr;
        topo["intersections_capped"] = nullptr;
    }
    json list = json::array();
    for (std::size_t i = 0; i < r.components.size() && i < 1000; ++i) {
        const ComponentReport& c = r.components[i];
        list.push_back({
            {"triangles", c.topology.triangles},
            {"vertices", c.topology.vertices},
            {"closed", c.topology.closed},
            {"manifold", c.topology.manifold},
            {"genus", c.topology.genus},
            {"boundary_loops", c.topology.boundaryLoops},
            {"signed_volume", number(c.topology.signedVolume)},
            {"orientation", toString(c.orientation)},
            {"outward_area_fraction", number(c.outwardAreaFraction)},
        });
    }
    topo["component_list"] = list;
    j["topology"] = topo;
    return j.dump(indent);
}

std::string selfCheckJson(const SelfCheck& c)
{
    using nlohmann::json;
    json leftOut = json::array();
    for (const LeftOutComponent& l : c.leftOut) {
        const json center = {number(l.center[0]), number(l.center[1]), number(l.center[2])};
        leftOut.push_back({{"center", center},
                           {"size_voxels", number(l.sizeVoxels)},
                           {"genus", l.genus}});
    }
    const json j = {
        {"ok", c.ok},
        {"summary", c.summary},
        {"components", c.components},
        {"open_components", c.openComponents},
        {"boundary_edges", c.boundaryEdges},
        {"non_manifold_edges", c.nonManifoldEdges},
        {"non_manifold_vertices", c.nonManifoldVertices},
        {"misoriented_edges", c.misorientedEdges},
        {"duplicate_triangles", c.duplicateTriangles},
        {"degenerate_triangles", c.degenerateTriangles},
        {"inward_components", c.inwardComponents},
        {"unoriented_components", c.unorientedComponents},
        {"intersecting_pairs", c.intersectingPairs},
        {"intersections_capped", c.intersectionsCapped},
        {"mean_edge_voxels", number(c.meanEdgeVoxels)},
        {"isosurface_components", c.isosurfaceComponents},
        {"missing_components", c.missingComponents},
        {"largest_missing_voxels", number(c.largestMissingVoxels)},
        {"merged_components", c.mergedComponents},
        {"unmatched_components", c.unmatchedComponents},
        {"genus_mismatches", c.genusMismatches},
        {"isosurface_genera", c.isosurfaceGenera},
        {"mesh_genera", c.meshGenera},
        {"coverage_voxels", number(c.coverageVoxels)},
        {"coverage_limit_voxels", number(c.coverageLimitVoxels)},
        {"left_out", leftOut},
    };
    return j.dump();
}

} // namespace vpi
