// report_json.h — the quality report and the self-check verdict as JSON, for the tools' --report
// and --stats (nlohmann-json; not part of the installed library).
#pragma once

#include "vdb_particle_iso/quality_report.h"
#include "vdb_particle_iso/self_check.h"

#include <string>

namespace vpi {

/// The report as a JSON document (@a indent spaces per level; < 0 for one line). Keys: vertices,
/// triangles, voxel_length, isovalue, quality{min_angle_deg, p5_min_angle_deg, percent_under_20,
/// percent_under_30, mean_radius_ratio}, accuracy{vertices{...}, surface{...}} and coverage{...}
/// with {samples, out_of_domain, rms, p99, max} in voxels (coverage: null when not computed),
/// topology{components, closed_components, boundary_edges, boundary_loops, non_manifold_edges,
/// non_manifold_vertices, misoriented_edges, duplicate_triangles, degenerate_triangles,
/// unreferenced_vertices, intersecting_pairs, intersections_capped, closed_manifold,
/// component_list[{triangles, vertices, closed, manifold, genus, boundary_loops,
/// signed_volume, orientation, outward_area_fraction}] (the first 1000)}.
/// Non-finite numbers are written as null.
std::string reportJson(const QualityReport& report, int indent = 2);

/// The verdict as one-line JSON: {"ok", "summary", every figure above in snake case,
/// "left_out": [{"center": [x, y, z], "size_voxels", "genus"}]}; non-finite numbers as null.
std::string selfCheckJson(const SelfCheck& check);

} // namespace vpi
