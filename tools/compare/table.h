// table.h — the comparison as a Markdown table and as JSON (vdb_iso_compare --table / --json).
//
// Markdown: a title line, the run's facts (input, grid, isovalue, reference topology), then per
// row group a "### <budget>, N = <vertices>" heading, one table with a header row, the
// separator and one row per method (ours, volumeToMesh, mc+decimation, and vtk-fe+decimation
// when built with VTK), and a line of notes (the adaptivity search, the dense counts decimated). Columns: method, vertices (referenced by a
// triangle; unreferenced ones are in the notes and the JSON), triangles,
// min angle (degrees), % < 30 degrees, surface RMS and max error (voxels,
// QualityReport::surfaceAccuracy), coverage max (voxels), topology ("yes" or "no: why"; the
// component summary), intersecting pairs, seconds, ours / this (time ratio).
//
// JSON (schema "vdb_iso_compare/1"): {schema, input, grid, grid_class, isovalue, threads,
// reference{vertices, triangles, topology}, groups[{budget{scale, target_vertices|null, label},
// vertex_budget, methods[{method, vertices, unreferenced_vertices, triangles, min_angle_deg, percent_under_30,
// surface_rms, surface_max, coverage_max, topology_correct, topology_why, topology,
// closed_manifold, intersecting_pairs, seconds, time_ratio_ours_over_this, details{...},
// report{quality_report.h reportJson()}]}]}. Non-finite numbers are written as null.
// Both are deterministic apart from the times (seconds, ratios, search/stage seconds).
#pragma once

#include "compare/comparison.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace vpi {
namespace compare {

/// Facts about the run printed above the tables.
struct RunInfo
{
    std::string input;
    std::string grid;
    bool levelSet = false;
    double isovalue = 0.0;
    int threads = 0;              ///< 0: all cores
    ReferenceTopology reference;
};

std::string markdownTable(const RunInfo& info, const std::vector<ComparisonGroup>& groups);

nlohmann::json comparisonJson(const RunInfo& info, const std::vector<ComparisonGroup>& groups);

} // namespace compare
} // namespace vpi
