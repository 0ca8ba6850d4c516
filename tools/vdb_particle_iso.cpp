// vdb_particle_iso — the command: a thin layer over the library.
//
//   vdb_particle_iso INPUT -o OUTPUT [--grid NAME] [--iso S] [--scale K] [--target-verts N]
//                    [--points FILE.vdb]
//                    [--stats FILE.json] [--report FILE.json] [--preview FILE.png [--view AZ EL]]
//                    [--threads N] [--triangulation front|consensus] [--keep-failed]
//                    [-q|-v] [--help] [--version]
//
// stdout stays clean; messages and progress go to stderr. Every failure is one line on
// stderr and a non-zero exit status (2 usage or settings, 3 input, 4 output, 5 internal,
// 7 the mesh fails its self-check).
#include "cli_common.h"

#include "vdb_particle_iso/atomic_file.h"
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/extract.h"
#include "vdb_particle_iso/mesh_io.h"
#include "vdb_particle_iso/point_io.h"
#include "vdb_particle_iso/preview.h"
#include "vdb_particle_iso/quality_report.h"
#include "vdb_particle_iso/self_check.h"
#include "vdb_particle_iso/volume.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <optional>
#include <thread>

namespace {

constexpr const char* kName = "vdb_particle_iso";

struct Options
{
    std::string input;
    std::string output;
    std::string grid;
    std::optional<double> iso;
    double scale = 1.0;
    std::size_t targetVerts = 0;
    std::string points;
    std::string stats;
    std::string preview;
    std::string report;
    std::vector<double> view;   // azimuth, elevation in degrees; empty: automatic
    int threads = 0;
    std::string triangulation;   // empty: the library's default
    bool noFit = false;
    bool keepFailed = false;
    bool quiet = false;
    bool verbose = false;
};

/// Progress on stderr for stages that run longer than about a second, at most once a second.
class ProgressPrinter
{
public:
    explicit ProgressPrinter(bool enabled) : mEnabled(enabled) {}

    bool operator()(const char* stage, double fraction)
    {
        if (!mEnabled) return true;
        const auto now = std::chrono::steady_clock::now();
        if (mStage != stage) {
            mStage = stage;
            mStageStart = now;
            mLast = now;
            return true;
        }
        if (now - mStageStart < std::chrono::seconds(1) || now - mLast < std::chrono::seconds(1)) {
            return true;
        }
        mLast = now;
        (void)fraction;   // the particle system's fraction is of its iteration cap: not a forecast
        const double elapsed = std::chrono::duration<double>(now - mStageStart).count();
        std::fprintf(stderr, "%s: %s ... %.0f s\n", kName, stage, elapsed);
        return true;
    }

private:
    bool mEnabled;
    std::string mStage;
    std::chrono::steady_clock::time_point mStageStart, mLast;
};

nlohmann::json statsJson(const Options& opt, const vpi::Volume& vol, const vpi::ExtractResult& r,
                         double loadSeconds)
{
    nlohmann::json j;
    j["input"] = opt.input;
    j["grid"] = vol.gridName;
    j["grid_class"] = vol.levelSet ? "level set" : "fog volume";
    j["isovalue"] = r.isovalue;
    j["scale"] = opt.scale;
    j["counts"] = {{"seeds", r.seedCount},
                   {"particles", r.particles.size()},
                   {"vertices", r.mesh.vertices.size()},
                   {"triangles", r.mesh.triangles.size()}};
    const vpi::ParticleStats& ps = r.particleStats;
    j["particles"] = {{"iterations", ps.iterations},
                      {"births", ps.births},
                      {"deaths", ps.deaths},
                      {"initial_count", ps.initialCount},
                      {"final_count", ps.finalCount},
                      {"particle_steps", ps.particleSteps},
                      {"rejected_steps", ps.rejectedSteps},
                      {"bin_rebuilds", ps.binRebuilds},
                      {"stop_reason", ps.stopReason},
                      {"seconds", {{"population", ps.secondsPopulation},
                                   {"bins", ps.secondsBins},
                                   {"web_forces", ps.secondsWebForces},
                                   {"motion", ps.secondsMotion},
                                   {"total", ps.secondsTotal}}}};
    nlohmann::json rounds = nlohmann::json::array();
    for (const vpi::BudgetRound& b : r.budget.rounds) {
        rounds.push_back({{"scale", b.scale}, {"vertices", b.vertices}, {"iterations", b.iterations},
                          {"stop_reason", b.stopReason}, {"population_change", b.populationChange},
                          {"topology_kept", b.topologyKept}, {"restarted", b.restarted},
                          {"seconds", b.seconds}});
    }
    if (opt.targetVerts > 0) {
        j["budget"] = {{"target_vertices", opt.targetVerts},
                       {"reached", r.budget.reached},
                       {"adjustments", r.budget.adjustments()},
                       {"chosen_round", r.budget.chosenRound},
                       {"final_scale", r.budget.rounds[std::size_t(r.budget.chosenRound)].scale},
                       {"rounds", rounds}};
    }
    const vpi::TriangulationStats& ts = r.triangulationStats;
    const bool front = ts.method == vpi::TriangulationMethod::Front;
    j["triangulation"] = {{"method", front ? "front" : "consensus"},
                          {"primary_triangles", front
                                                    ? ts.frontTriangles + ts.frontSeamTriangles
                                                    : ts.unanimous + ts.majority},
                          {"front_seam_triangles", ts.frontSeamTriangles},
                          {"front_seeds", ts.frontSeeds},
                          {"repair_triangles", ts.holeTriangles},
                          {"seconds_primary", ts.secondsStars + ts.secondsMerge},
                          {"seconds_repair", ts.secondsRepair},
                          {"seconds_quality", ts.secondsQuality},
                          {"holes_filled", ts.holesFilled},
                          {"holes_left_open", ts.holesLeftOpen},
                          {"intersections_removed", ts.intersectionsRemoved},
                          {"flips", ts.flips},
                          {"removed_vertices", ts.removedVertices},
                          {"particles_not_in_mesh", ts.unreferencedVertices}};
    const vpi::SurfaceFitStats& fs = r.surfaceFitStats;
    j["surface_fit"] = {{"iterations", fs.iterations},
                        {"moved_vertices", fs.movedVertices},
                        {"max_offset_voxels", fs.maxOffsetVoxels},
                        {"rms_offset_voxels", fs.rmsOffsetVoxels},
                        {"clamped_moves", fs.clampedMoves},
                        {"reverted_moves", fs.revertedMoves},
                        {"crossing_pairs", fs.crossingPairs},
                        {"crossing_reverts", fs.crossingReverts}};
    nlohmann::json times = nlohmann::json::array();
    times.push_back({{"stage", "load"}, {"seconds", loadSeconds}});
    for (const auto& t : r.times) times.push_back({{"stage", t.stage}, {"seconds", t.seconds}});
    j["stages"] = times;
    return j;
}

int run(const Options& opt)
{
    std::optional<tbb::global_control> threads;
    if (opt.threads > 0) {
        threads.emplace(tbb::global_control::max_allowed_parallelism, std::size_t(opt.threads));
    }
    // Refuse bad output paths before any long computation.
    if (!opt.output.empty()) {
        vpi::meshFormatFromPath(opt.output);
        vpi::checkWritable(opt.output);
    }
    if (!opt.points.empty()) vpi::checkWritable(opt.points);
    if (!opt.stats.empty()) vpi::checkWritable(opt.stats);
    if (!opt.preview.empty()) vpi::checkWritable(opt.preview);
    if (!opt.report.empty()) vpi::checkWritable(opt.report);

    const auto t0 = std::chrono::steady_clock::now();
    const vpi::Volume vol = vpi::loadVolume(opt.input, opt.grid);
    const double loadSeconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (opt.verbose) {
        std::fprintf(stderr, "%s: read grid '%s' (%s, %llu active voxels) in %.2f s\n", kName,
                     vol.gridName.c_str(), vol.levelSet ? "level set" : "fog volume",
                     static_cast<unsigned long long>(vol.grid->activeVoxelCount()), loadSeconds);
    }

    vpi::ExtractSettings settings;
    settings.isovalue = opt.iso;
    settings.particles.scale = opt.scale;
    if (opt.noFit) settings.surfaceFit.iterations = 0;
    if (opt.targetVerts > 0) settings.targetVertices = opt.targetVerts;
    if (opt.triangulation == "front") settings.triangulation.method = vpi::TriangulationMethod::Front;
    if (opt.triangulation == "consensus")
        settings.triangulation.method = vpi::TriangulationMethod::Consensus;
    ProgressPrinter printer(!opt.quiet);
    vpi::ExtractResult result = vpi::extractIsosurface(
        vol, settings, [&](const char* stage, double f) { return printer(stage, f); });

    if (opt.verbose) {
        for (const auto& t : result.times) {
            std::fprintf(stderr, "%s: %s %.3f s\n", kName, t.stage.c_str(), t.seconds);
        }
        std::fprintf(stderr, "%s: %zu seeds at isovalue %g; %zu particles after %d iterations (%s)\n",
                     kName, result.seedCount, result.isovalue, result.particles.size(),
                     result.particleStats.iterations, result.particleStats.stopReason.c_str());
    }

    if (opt.targetVerts > 0) {
        if (opt.verbose) {
            for (const vpi::BudgetRound& b : result.budget.rounds) {
                std::fprintf(stderr, "%s: scale %.4g: %zu vertices after %d iterations (%s)\n",
                             kName, b.scale, b.vertices, b.iterations, b.stopReason.c_str());
            }
        }
        if (!result.budget.reached && !opt.quiet) {
            std::fprintf(stderr, "%s: warning: --target-verts %zu: ended at %zu vertices after %d "
                         "scale adjustments\n", kName, opt.targetVerts, result.mesh.vertices.size(),
                         result.budget.adjustments());
        }
    }
    // VPI_DEBUG_DROP_TRIANGLES=N is a test hook only: it drops the first N triangles so that the
    // tests can give the self-check a broken mesh.
    if (const char* drop = std::getenv("VPI_DEBUG_DROP_TRIANGLES")) {
        auto& T = result.mesh.triangles;
        const std::size_t n = std::min<std::size_t>(std::strtoul(drop, nullptr, 10), T.size());
        T.erase(T.begin(), T.begin() + std::ptrdiff_t(n));
    }
    const auto tc = std::chrono::steady_clock::now();
    const vpi::SelfCheck check = vpi::checkOutputContract(result.mesh, *result.field);
    const double checkSeconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - tc).count();
    const bool write = check.ok || opt.keepFailed;   // the mesh, --points and --preview
    if (check.ok && !check.summary.empty() && !opt.quiet) {
        std::fprintf(stderr, "%s: warning: %s: %s\n", kName, opt.input.c_str(),
                     check.summary.c_str());
    }

    if (write && !opt.points.empty()) {
        vpi::writePoints(opt.points, result.particles, vol.grid->transform());
        if (!opt.quiet) std::fprintf(stderr, "%s: wrote %zu particles to %s\n", kName, result.particles.size(), opt.points.c_str());
    }
    if (!opt.stats.empty()) {
        nlohmann::json stats = statsJson(opt, vol, result, loadSeconds);
        stats["self_check"] = nlohmann::json::parse(vpi::selfCheckJson(check));
        stats["self_check"]["seconds"] = checkSeconds;
        const std::string text = stats.dump(2) + "\n";
        vpi::writeFileAtomically(opt.stats, [&](std::ostream& os) { os << text; });
    }
    if (write && !opt.output.empty()) {
        vpi::writeMesh(opt.output, result.mesh);
        if (!opt.quiet) {
            std::fprintf(stderr, "%s: wrote %zu vertices, %zu triangles to %s\n", kName,
                         result.mesh.vertices.size(), result.mesh.triangles.size(), opt.output.c_str());
        }
    }
    if (!opt.report.empty()) {
        const std::string text = vpi::reportJson(vpi::judgeMesh(result.mesh, *result.field)) + "\n";
        vpi::writeFileAtomically(opt.report, [&](std::ostream& os) { os << text; });
        if (!opt.quiet) std::fprintf(stderr, "%s: wrote quality report %s\n", kName, opt.report.c_str());
    }
    if (write && !opt.preview.empty()) {
        vpi::PreviewSettings ps;
        if (opt.view.size() == 2) ps.view = vpi::View{opt.view[0], opt.view[1]};
        vpi::writePreviewPng(opt.preview, result.mesh, ps);
        if (!opt.quiet) std::fprintf(stderr, "%s: wrote preview %s\n", kName, opt.preview.c_str());
    }
    if (!check.ok) {
        std::fprintf(stderr, "%s: error: %s: the mesh fails its self-check: %s\n", kName,
                     opt.input.c_str(), check.summary.c_str());
        return 7;
    }
    return 0;
}

} // namespace

int main(int argc, char** argv)
{
    Options opt;
    CLI::App app{"Extract a curvature-adaptive isosurface mesh from an OpenVDB volume with a "
                 "particle system (Crossno & Angel 1997).",
                 kName};
    app.add_option("input", opt.input, "Input .vdb file")->required();
    app.add_option("-o,--output", opt.output, "Output mesh: .obj, .ply or .stl (by extension)");
    app.add_option("--grid", opt.grid, "Name of the scalar grid to mesh (default: the first scalar grid)");
    app.add_option("--iso", opt.iso, "Isovalue (default: 0 for level sets, 0.5 for fog volumes)");
    app.add_option("--scale", opt.scale, "Level of detail: larger gives fewer, larger triangles")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    app.add_option("--target-verts", opt.targetVerts,
                   "Vertex budget: adjust the scale (from --scale) until the mesh has N vertices +-5%")
        ->check(CLI::PositiveNumber);
    app.add_option("--points", opt.points, "Also write the particles as a VDB PointDataGrid (.vdb)");
    app.add_option("--stats", opt.stats, "Write counts and stage times as JSON");
    app.add_option("--report", opt.report, "Judge the mesh (quality, accuracy, coverage, topology) as JSON");
    app.add_option("--preview", opt.preview, "Render the mesh to a PNG: (a) outlined, (b) smooth shaded");
    app.add_option("--view", opt.view, "Preview camera: azimuth and elevation in degrees (default 45 30)")
        ->expected(2);
    app.add_option("--triangulation", opt.triangulation,
                   "Primary triangulation pass: front (the paper's edge list, default) or consensus (stars)")
        ->check(CLI::IsMember({"front", "consensus"}));
    app.add_flag("--no-fit", opt.noFit,
                 "Keep the vertices at the particles, on the isosurface (default: fit the mesh to it)");
    app.add_flag("--keep-failed", opt.keepFailed,
                 "Write the mesh, --points and --preview even when the mesh fails its self-check "
                 "(the exit status is still 7)");
    app.add_option("--threads", opt.threads, "Number of threads (default: all cores)")
        ->check(CLI::PositiveNumber);
    auto* quiet = app.add_flag("-q,--quiet", opt.quiet, "Print nothing but errors");
    app.add_flag("-v,--verbose", opt.verbose, "Print each stage and its time")->excludes(quiet);
    app.set_version_flag("--version", std::string(kName) + " 0.1.0 (OpenVDB " +
                                          OPENVDB_LIBRARY_VERSION_STRING + ")");

    if (const int status = vpi::cli::parse(app, argc, argv, kName); status >= 0) return status;
    if (opt.output.empty() && opt.points.empty() && opt.preview.empty() && opt.report.empty()) {
        std::fprintf(stderr, "%s: error: nothing to write: give -o, --points, --report or --preview\n", kName);
        return 2;
    }
    if (const int status = vpi::cli::checkExtensions(
            kName, {{"--points", opt.points, ".vdb"}, {"--preview", opt.preview, ".png"}});
        status >= 0)
        return status;

    return vpi::cli::guarded(kName, [&] { return run(opt); });
}
