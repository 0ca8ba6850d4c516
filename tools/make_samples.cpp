// vdb_particle_iso_samples OUTDIR — write the bundled sample volumes (see samples/README.md).
//
// Writes hyperboloid.vdb, hydrogen.vdb, sphere.vdb and torus.vdb into OUTDIR, and, when the real
// model's mesh is available (Debian package libcgal-demo, or --mesh FILE), model.vdb (about 200
// voxels across) and model_small.vdb (about 100 voxels across). Each file is written under a
// temporary name in OUTDIR and renamed into place, so a reader never sees a half-written file.
// Each grid carries the metadata "vpi_isovalue" (the isovalue the sample is meant for). Files are
// Blosc-compressed; the model's distances are stored as half floats (OpenVDB reads them back as
// float; error below 0.002 voxel inside the band) to keep model.vdb under 2 MB.
// Exit status: 0 on success, exitCode() of cli_common.h on failure; messages go to stderr.
#include "cli_common.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/mesh_io.h"
#include "vdb_particle_iso/mesh_to_volume.h"
#include "vdb_particle_iso/volume.h"

#include "samples/samples.h"

#include <CLI/CLI.hpp>

#include <filesystem>
#include <iostream>
#include <string>
#include <system_error>

#include <unistd.h>

namespace fs = std::filesystem;

namespace {

void writeAtomically(const fs::path& dir, const std::string& fileName, openvdb::FloatGrid::Ptr grid,
                     double isovalue, bool quiet, bool half = false)
{
    grid->insertMeta("vpi_isovalue", openvdb::DoubleMetadata(isovalue));
    grid->setSaveFloatAsHalf(half);
    const fs::path target = dir / fileName;
    const fs::path temp = dir / ("." + fileName + ".tmp." + std::to_string(::getpid()));
    try {
        openvdb::io::File file(temp.string());
        file.setCompression(openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK);
        file.write({grid});
        file.close();
    } catch (const std::exception& e) {
        std::error_code ec;
        fs::remove(temp, ec);
        throw vpi::Error(vpi::Error::Kind::IO, temp.string() + ": cannot write: " + e.what());
    }
    std::error_code ec;
    fs::rename(temp, target, ec);
    if (ec) {
        fs::remove(temp, ec);
        throw vpi::Error(vpi::Error::Kind::IO, target.string() + ": cannot rename into place: " + ec.message());
    }
    if (!quiet)
        std::cerr << "wrote " << target.string() << " (grid '" << grid->getName() << "', "
                  << grid->activeVoxelCount() << " active voxels, isovalue " << isovalue << ")\n";
}

} // namespace

int main(int argc, char** argv)
{
    CLI::App app{"Write the vdb_particle_iso sample volumes into OUTDIR."};
    std::string outDir, meshFile;
    bool noModel = false, quiet = false;
    double across = 200.0, acrossSmall = 100.0;
    app.add_option("outdir", outDir, "Directory to write the .vdb files into (created if missing)")->required();
    app.add_option("--mesh", meshFile,
                   "Mesh (.off/.obj/.stl) for model.vdb instead of the Stanford bunny of libcgal-demo");
    app.add_option("--model-voxels", across, "Voxels across the largest extent of model.vdb")
        ->capture_default_str()->check(CLI::PositiveNumber);
    app.add_option("--model-small-voxels", acrossSmall, "Voxels across of model_small.vdb")
        ->capture_default_str()->check(CLI::PositiveNumber);
    app.add_flag("--no-model", noModel, "Do not write model.vdb / model_small.vdb");
    app.add_flag("-q,--quiet", quiet, "No progress messages on stderr");
    CLI11_PARSE(app, argc, argv);

    try {
        vpi::initialize();
        const fs::path dir(outDir);
        std::error_code ec;
        fs::create_directories(dir, ec);
        if (ec || !fs::is_directory(dir))
            throw vpi::Error(vpi::Error::Kind::IO, outDir + ": cannot create output directory");

        namespace s = vpi::samples;
        // A bad --mesh fails before anything is written.
        vpi::TriangleMesh mesh;
        if (!noModel && !meshFile.empty()) {
            mesh = vpi::readMesh(meshFile);
            if (mesh.triangles.empty())
                throw vpi::Error(vpi::Error::Kind::InvalidInput, meshFile + ": mesh has no faces");
        }
        writeAtomically(dir, "hyperboloid.vdb", s::hyperboloid(), s::kHyperboloidIso, quiet);
        writeAtomically(dir, "hydrogen.vdb", s::hydrogen(), s::kHydrogenIso, quiet);
        writeAtomically(dir, "sphere.vdb", s::sphere(), 0.0, quiet);
        writeAtomically(dir, "torus.vdb", s::torus(), 0.0, quiet);

        if (!noModel) {
            if (!meshFile.empty()) {
                for (auto [name, n] : {std::pair{"model.vdb", across}, std::pair{"model_small.vdb", acrossSmall}}) {
                    auto grid = vpi::levelSetFromMesh(mesh, n);
                    grid->setName("model");
                    writeAtomically(dir, name, grid, 0.0, quiet, true);
                }
            } else if (s::modelAvailable()) {
                writeAtomically(dir, "model.vdb", s::model(across), 0.0, quiet, true);
                writeAtomically(dir, "model_small.vdb", s::model(acrossSmall), 0.0, quiet, true);
            } else if (!quiet) {
                std::cerr << "skipped model.vdb: " << s::kModelArchive << " not found (install the Debian package "
                          << s::kModelPackage << ", or pass --mesh FILE)\n";
            }
        }
    } catch (const vpi::Error& e) {
        std::cerr << "vdb_particle_iso_samples: " << e.what() << "\n";
        return vpi::cli::exitCode(e.kind());
    } catch (const std::exception& e) {
        std::cerr << "vdb_particle_iso_samples: internal error: " << e.what() << "\n";
        return vpi::cli::exitCode(vpi::Error::Kind::Internal);
    }
    return 0;
}
