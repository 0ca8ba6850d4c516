// vdb_mesh_report MESH VOLUME.vdb — judge any triangle mesh (ours or a peer's) against the
// isosurface of a volume with the same code as `vdb_particle_iso --report` (quality_report.h).
// The JSON report goes to stdout, or atomically to -o FILE; --preview FILE.png also renders the
// mesh like `vdb_particle_iso --preview` (framed on the mesh: meshes of the same surface get
// the same camera). Errors are one line on stderr with a non-zero
// exit status (exitCode() of cli_common.h, 2 for bad options).
#include "cli_common.h"

#include "vdb_particle_iso/atomic_file.h"
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/mesh_io.h"
#include "vdb_particle_iso/quality_report.h"
#include "vdb_particle_iso/volume.h"

#include "analysis/report_json.h"
#include "preview/preview.h"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

namespace {

constexpr const char* kName = "vdb_mesh_report";

struct Options
{
    std::string mesh, volume, grid, output, preview;
    std::vector<double> view;   // azimuth, elevation; empty: automatic
    std::vector<int> size;      // width, height; empty: the preview default
    bool pink = false;
    std::string up = "z";
    std::optional<double> iso;
    double samples = vpi::ReportSettings{}.samplesPerVoxelArea;
    bool noCoverage = false, noIntersections = false;
};

int run(const Options& opt)
{
    vpi::initialize();
    if (!opt.output.empty()) vpi::checkWritable(opt.output);
    if (!opt.preview.empty()) vpi::checkWritable(opt.preview);
    const vpi::TriangleMesh mesh = vpi::readMesh(opt.mesh);
    const vpi::Volume volume = vpi::loadVolume(opt.volume, opt.grid);
    const vpi::Field field(volume, opt.iso ? *opt.iso : volume.defaultIsovalue());
    vpi::ReportSettings settings;
    settings.samplesPerVoxelArea = opt.samples;
    settings.coverage = !opt.noCoverage;
    settings.intersections = !opt.noIntersections;
    const std::string json = vpi::reportJson(vpi::judgeMesh(mesh, field, settings)) + "\n";
    if (opt.output.empty()) {
        std::cout << json << std::flush;
    } else {
        vpi::writeFileAtomically(opt.output, [&](std::ostream& os) { os << json; });
    }
    if (!opt.preview.empty()) {
        vpi::PreviewSettings ps;
        if (opt.view.size() == 2) ps.view = vpi::View{opt.view[0], opt.view[1]};
        if (opt.size.size() == 2) {
            ps.width = opt.size[0];
            ps.height = opt.size[1];
        }
        if (opt.pink) ps.color = vpi::kMarchingCubesPink;
        if (opt.up == "y") ps.up = vpi::PreviewSettings::Up::Y;
        vpi::writePreviewPng(opt.preview, mesh, ps);
    }
    return 0;
}

} // namespace

int main(int argc, char** argv)
{
    Options opt;
    CLI::App app{"Judge a triangle mesh against the isosurface of an OpenVDB volume: counts, "
                 "triangle quality, accuracy and coverage in voxels, topology (JSON report).",
                 kName};
    app.add_option("mesh", opt.mesh, "Mesh to judge: .obj, .ply, .stl or .off, in the volume's world space")->required();
    app.add_option("volume", opt.volume, "The .vdb volume it was extracted from")->required();
    app.add_option("--grid", opt.grid, "Name of the scalar grid (default: the first scalar grid)");
    app.add_option("--iso", opt.iso, "Isovalue (default: 0 for level sets, 0.5 for fog volumes)");
    app.add_option("-o,--output", opt.output, "Write the JSON report here (default: stdout)");
    app.add_option("--samples", opt.samples, "Interior accuracy samples per voxel^2 of triangle area")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    app.add_flag("--no-coverage", opt.noCoverage, "Skip the coverage (no reference mesh is built)");
    app.add_flag("--no-intersections", opt.noIntersections, "Skip the search for intersecting triangles");
    app.add_option("--preview", opt.preview, "Also render the mesh to a PNG");
    app.add_option("--view", opt.view, "Preview camera: azimuth and elevation in degrees (default 45 30)")
        ->expected(2);
    app.add_option("--size", opt.size, "Preview size in pixels: width and height")
        ->expected(2)
        ->check(CLI::Range(2, 16384));
    app.add_option("--up", opt.up, "Preview up axis: z (default) or y (y-up data)")
        ->check(CLI::IsMember({"z", "y"}));
    app.add_flag("--pink", opt.pink, "Preview in the paper's marching-cubes pink instead of red");

    if (const int status = vpi::cli::parse(app, argc, argv, kName); status >= 0) return status;
    if (const int status = vpi::cli::checkExtensions(kName, {{"--preview", opt.preview, ".png"}});
        status >= 0)
        return status;

    return vpi::cli::guarded(kName, [&] { return run(opt); });
}
