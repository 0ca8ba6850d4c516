// vdb_iso_compare — our mesh against the meshes users would make instead, at the same vertex
// count, judged by the same code.
//
//   vdb_iso_compare INPUT.vdb [--grid NAME] [--iso S] [--scale S1 S2 ...] [--target-verts N1,N2]
//                   [--table FILE.md] [--json FILE.json] [--meshes DIR] [--max-tries K]
//                   [--triangulation front|consensus] [--threads N] [-q|-v]
//
// For every budget (each --scale value, then each --target-verts value; default: scale 1) it
// meshes the volume with
//   ours           vpi::extractIsosurface at that budget; its vertex count N is the peers' budget;
//   volumeToMesh   OpenVDB tools::volumeToMesh at the same isovalue, adaptivity bisected over
//                  [0, 1] (at most --max-tries calls) for the count closest to N; quads split in two;
//                  its raw winding (clockwise seen from outside) is FLIPPED to our convention, as a
//                  user comparing meshes would, so orientation and signed volumes compare like with
//                  like;
//   mc+decimation  volumeToMesh at adaptivity 0 (marching cubes), then Garland-Heckbert quadric
//                  edge collapse (CGAL Surface_mesh_simplification) to exactly N vertices;
//   vtk-fe+decimation  when built with VTK: vtkFlyingEdges3D on the grid sampled densely, then
//                  vtkQuadricDecimation to about N vertices (within 2% where it can), wound outward;
// judges them all with vpi::judgeMesh (quality_report.h) against the same field, and writes the
// table (compare/table.h) as Markdown (--table, or stdout when neither --table nor --json is
// given) and JSON (--json), both atomically. --meshes DIR also writes the meshes as
// DIR/<input stem>_<ours|volumetomesh|mcdecimation|vtkdecimation>_<N>.ply. Everything but the times is
// deterministic, at any thread count. N counts the vertices referenced by our triangles.
// "topology" compares each mesh with the dense volumeToMesh surface restricted to the field's
// domain (for the hyperboloid: two open sheets; volumeToMesh itself closes them with caps against
// the inactive background). See compare/comparison.h for the topology check and what each time
// covers.
//
// Errors: one line on stderr naming the option or file; exit 2 bad option, 3 bad input, 4 cannot
// write, 5 internal.
#include "cli_common.h"

#include "compare/comparison.h"
#include "compare/table.h"

#include "vdb_particle_iso/atomic_file.h"
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/mesh_io.h"
#include "vdb_particle_iso/volume.h"

#include <CLI/CLI.hpp>
#include <tbb/global_control.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

namespace {

constexpr const char* kName = "vdb_iso_compare";

struct Options
{
    std::string input, grid, table, json, meshes;
    std::string triangulation;   // empty: the library's default
    std::optional<double> iso;
    std::vector<double> scales;
    std::vector<std::size_t> targets;
    int maxTries = vpi::compare::AdaptivitySearchSettings{}.maxTries;
    int threads = 0;
    bool noFit = false;
    bool quiet = false, verbose = false;
};

std::string methodToken(const std::string& method)
{
    if (method == "volumeToMesh") return "volumetomesh";
    if (method == "mc+decimation") return "mcdecimation";
    if (method == "vtk-fe+decimation") return "vtkdecimation";
    return method;
}

int run(const Options& opt)
{
    std::optional<tbb::global_control> threads;
    if (opt.threads > 0) {
        threads.emplace(tbb::global_control::max_allowed_parallelism, std::size_t(opt.threads));
    }
    if (!opt.table.empty()) vpi::checkWritable(opt.table);
    if (!opt.json.empty()) vpi::checkWritable(opt.json);
    if (!opt.meshes.empty()) {
        std::error_code ec;
        std::filesystem::create_directories(opt.meshes, ec);
        if (ec || !std::filesystem::is_directory(opt.meshes)) {
            throw vpi::Error(vpi::Error::Kind::IO,
                             "--meshes '" + opt.meshes + "': cannot create the directory");
        }
        vpi::checkWritable((std::filesystem::path(opt.meshes) / "probe.ply").string());
    }

    std::vector<vpi::compare::Budget> budgets;
    for (double s : opt.scales) budgets.push_back({s, std::nullopt});
    for (std::size_t n : opt.targets) budgets.push_back({1.0, n});
    if (budgets.empty()) budgets.push_back({});

    vpi::compare::CompareSettings settings;
    settings.ours.isovalue = opt.iso;
    if (opt.noFit) settings.ours.surfaceFit.iterations = 0;
    if (opt.triangulation == "front") settings.ours.triangulation.method = vpi::TriangulationMethod::Front;
    if (opt.triangulation == "consensus")
        settings.ours.triangulation.method = vpi::TriangulationMethod::Consensus;
    settings.search.maxTries = opt.maxTries;
    // Refuse an impossible budget option before loading anything.
    for (const auto& b : budgets) vpi::compare::withBudget(settings.ours, b);

    const vpi::Volume volume = vpi::loadVolume(opt.input, opt.grid);
    vpi::compare::RunInfo info;
    info.input = opt.input;
    info.grid = volume.gridName;
    info.levelSet = volume.levelSet;
    info.isovalue = opt.iso ? *opt.iso : volume.defaultIsovalue();
    info.threads = static_cast<int>(
        tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));

    std::vector<vpi::compare::ComparisonGroup> groups;
    for (const auto& budget : budgets) {
        auto onMethod = [&](const std::string& method) {
            if (!opt.quiet) std::fprintf(stderr, "%s: %s: %s\n", kName, budget.label().c_str(), method.c_str());
        };
        groups.push_back(vpi::compare::compareAtBudget(volume, budget, settings, info.reference, {}, onMethod));
        if (opt.verbose) {
            for (const auto& r : groups.back().rows) {
                std::fprintf(stderr, "%s:   %s: %zu vertices, %.3f s\n", kName, r.method.c_str(),
                             r.mesh.vertices.size(), r.seconds);
            }
        }
    }

    if (!opt.meshes.empty()) {
        const std::string stem = std::filesystem::path(opt.input).stem().string();
        for (const auto& g : groups) {
            for (const auto& r : g.rows) {
                const std::string path = (std::filesystem::path(opt.meshes) /
                                          (stem + "_" + methodToken(r.method) + "_" +
                                           std::to_string(g.vertexBudget) + ".ply")).string();
                vpi::writeMesh(path, r.mesh);
                if (opt.verbose) std::fprintf(stderr, "%s: wrote %s\n", kName, path.c_str());
            }
        }
    }
    const std::string markdown = vpi::compare::markdownTable(info, groups);
    if (!opt.table.empty()) {
        vpi::writeFileAtomically(opt.table, [&](std::ostream& os) { os << markdown; });
    }
    if (!opt.json.empty()) {
        const std::string text = vpi::compare::comparisonJson(info, groups).dump(2) + "\n";
        vpi::writeFileAtomically(opt.json, [&](std::ostream& os) { os << text; });
    }
    if (opt.table.empty() && opt.json.empty()) std::cout << markdown << std::flush;
    return 0;
}

} // namespace

int main(int argc, char** argv)
{
    Options opt;
    CLI::App app{"Mesh an OpenVDB volume with our particle method, OpenVDB volumeToMesh and "
                 "marching cubes + quadric decimation (CGAL"
#ifdef VPI_HAVE_VTK
                 "; and VTK's flying edges + decimation"
#endif
                 ") at the same vertex count, and judge them all with the same code (Markdown "
                 "and JSON table).",
                 kName};
    app.add_option("input", opt.input, "Input .vdb file")->required();
    app.add_option("--grid", opt.grid, "Name of the scalar grid to mesh (default: the first scalar grid)");
    app.add_option("--iso", opt.iso, "Isovalue (default: 0 for level sets, 0.5 for fog volumes)");
    app.add_option("--scale", opt.scales, "Our level of detail, one row group per value (default: 1)")
        ->check(CLI::PositiveNumber);
    const CLI::Validator positiveCount(
        [](std::string& text) -> std::string {
            char* end = nullptr;
            errno = 0;
            const unsigned long long n = std::strtoull(text.c_str(), &end, 10);
            if (text.empty() || text[0] == '-' || *end != '\0' || errno != 0 || n == 0) {
                return "must be a positive whole number, got '" + text + "'";
            }
            return {};
        },
        "COUNT");
    app.add_option("--target-verts", opt.targets,
                   "Our vertex budget, one row group per value (comma-separated list)")
        ->delimiter(',')
        ->check(positiveCount);
    app.add_option("--table", opt.table, "Write the Markdown table here (default: stdout unless --json)");
    app.add_option("--json", opt.json, "Write the table and the full reports as JSON");
    app.add_option("--meshes", opt.meshes, "Also write the meshes to this directory (.ply)");
    app.add_option("--max-tries", opt.maxTries, "Most volumeToMesh calls of the adaptivity search")
        ->capture_default_str()
        ->check(CLI::Range(2, 1000));
    app.add_option("--triangulation", opt.triangulation,
                   "Our primary triangulation pass: front (the paper's edge list, default) or consensus (stars)")
        ->check(CLI::IsMember({"front", "consensus"}));
    app.add_flag("--no-fit", opt.noFit, "Our vertices stay at the particles, on the isosurface (no surface fit)");
    app.add_option("--threads", opt.threads, "Number of threads (default: all cores)")
        ->check(CLI::PositiveNumber);
    auto* quiet = app.add_flag("-q,--quiet", opt.quiet, "Print nothing but errors");
    app.add_flag("-v,--verbose", opt.verbose, "Print each method's vertex count and time")->excludes(quiet);
    app.set_version_flag("--version", std::string(kName) + " 0.1.0 (OpenVDB " +
                                          OPENVDB_LIBRARY_VERSION_STRING + ")");

    if (const int status = vpi::cli::parse(app, argc, argv, kName); status >= 0) return status;
    if (const int status = vpi::cli::checkExtensions(
            kName, {{"--table", opt.table, ".md"}, {"--json", opt.json, ".json"}});
        status >= 0)
        return status;

    return vpi::cli::guarded(kName, [&] { return run(opt); });
}
