// vdb_fuzz: corrupt and hostile .vdb files through loadVolume + extractIsosurface.
//
// vdb_fuzz [--count N] [--seed S] [--memory-mb M] [--wall SECONDS] [--keep DIR] SAMPLE.vdb...
//
// Writes N mutants of the samples (deterministic from the seed: bytes changed, truncations,
// absurd and mirrored transforms, a few voxels at opposite corners of a huge box, NaN and Inf
// voxels), runs each in a child process (this program with --run FILE) under a memory limit
// (RLIMIT_AS) and a wall limit, and reports as a finding every crash (signal), hang, exit 2
// (the settings blamed for the input), exit 5 (internal error), other exit status, output on
// stdout, or error message of more than one line or over 1000 characters. Exit status: 0 with
// no finding, 1 with findings (their mutants kept in --keep DIR), 2 on a usage error.
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/extract.h"
#include "vdb_particle_iso/volume.h"

#include "cli_common.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetSphere.h>

#include <tbb/global_control.h>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace fs = std::filesystem;

namespace {

constexpr const char* kName = "vdb_fuzz";

/// The child: read and mesh @a file as the command does (one thread), one line on stderr for a
/// refusal, the error's exit status.
int runOne(const std::string& file)
{
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    return vpi::cli::guarded(kName, [&] {
        const vpi::Volume volume = vpi::loadVolume(file);
        const vpi::ExtractResult result = vpi::extractIsosurface(volume, vpi::ExtractSettings{});
        std::fprintf(stderr, "%s: meshed: %zu vertices, %zu triangles\n", kName,
                     result.mesh.vertices.size(), result.mesh.triangles.size());
        return 0;
    });
}

std::string readBytes(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
}

void writeBytes(const std::string& path, const std::string& bytes)
{
    std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
}

openvdb::FloatGrid::Ptr firstFloatGrid(const std::string& path)
{
    openvdb::io::File f(path);
    f.open(false);
    const openvdb::GridPtrVecPtr metas = f.readAllGridMetadata();
    for (const auto& meta : *metas)
        if (meta->isType<openvdb::FloatGrid>()) {
            auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(f.readGrid(meta->getName()));
            f.close();
            return g;
        }
    throw std::runtime_error(path + " has no float grid");
}

void writeGrid(const std::string& path, const openvdb::GridBase::Ptr& grid)
{
    openvdb::io::File f(path);
    f.write({grid});
    f.close();
}

/// The bytes of @a file with its first UniformScaleMap (voxel size 1) made the scale map of
/// @a scale: OpenVDB's maps refuse to be built with tiny scales, but read them from a file.
std::string withScale(const std::string& file, const openvdb::Vec3d& scale)
{
    std::string bytes = readBytes(file);
    const std::string type = openvdb::math::UniformScaleMap::mapType();
    const std::size_t at = bytes.find(type);
    if (at == std::string::npos) throw std::runtime_error(file + " has no uniform scale map");
    // Scale, voxel size, inverse scale, its square, its half: three doubles each.
    const openvdb::Vec3d inv(1.0 / scale[0], 1.0 / scale[1], 1.0 / scale[2]);
    const openvdb::Vec3d values[5] = {scale, openvdb::math::Abs(scale), inv, inv * inv, inv * 0.5};
    std::memcpy(&bytes[at + type.size()], values, sizeof values);
    return bytes;
}

/// Mutant @a index of @a samples into @a path; returns what it is.
std::string makeMutant(std::size_t index, std::uint64_t seed,
                       const std::vector<std::string>& samples, const std::string& path)
{
    std::mt19937_64 rng(seed * 1000003u + index);
    const std::string& sample = samples[rng() % samples.size()];
    const std::string base = fs::path(sample).filename().string();
    std::ostringstream what;
    // Byte changes and truncations most often: they reach every part of the reader.
    const unsigned kind = index % 10;
    if (kind < 5) {
        std::string bytes = readBytes(sample);
        const int n = 1 + int(rng() % 16);
        what << base << ", " << n << " bytes changed at";
        for (int k = 0; k < n; ++k) {
            const std::size_t at = rng() % bytes.size();
            bytes[at] = char(rng() & 0xff);
            what << ' ' << at;
        }
        writeBytes(path, bytes);
    } else if (kind < 7) {
        std::string bytes = readBytes(sample);
        const std::size_t keep = rng() % bytes.size();
        what << base << ", truncated to " << keep << " bytes";
        bytes.resize(keep);
        writeBytes(path, bytes);
    } else if (kind == 7) {
        auto grid = firstFloatGrid(sample);
        static const openvdb::Vec3d scales[] = {{1e-30, 1e-30, 1e-30}, {1e30, 1e30, 1e30},
                                                {1e-10, 1e-10, 1e-10}, {-1, 1, 1},
                                                {1e-30, 1, 1e30}, {1, -1, -1}};
        const openvdb::Vec3d s = scales[rng() % std::size(scales)];
        what << base << ", voxel size " << s;
        grid->setTransform(openvdb::math::Transform::createLinearTransform(1.0));
        writeGrid(path, grid);
        writeBytes(path, withScale(path, s));
    } else if (kind == 8) {
        // A few voxels (a fog volume, or a level set's raw voxels without a band) or two small
        // spheres (a level set, narrow band and all) at opposite corners of a box 10^6 voxels
        // across.
        const unsigned variant = rng() % 3;
        openvdb::FloatGrid::Ptr grid;
        if (variant == 1) {
            const float r = 3.f + float(rng() % 4);
            what << "level set, spheres of radius " << r
                 << " at opposite corners of a 10^6-voxel box";
            using openvdb::tools::createLevelSetSphere;
            grid = createLevelSetSphere<openvdb::FloatGrid>(r, openvdb::Vec3f(0.f), 1.f);
            auto far = createLevelSetSphere<openvdb::FloatGrid>(r, openvdb::Vec3f(999999.f), 1.f);
            grid->tree().merge(far->tree());
        } else {
            const bool levelSet = variant == 2;
            grid = openvdb::FloatGrid::create(levelSet ? 3.f : 0.f);
            grid->setGridClass(levelSet ? openvdb::GRID_LEVEL_SET : openvdb::GRID_FOG_VOLUME);
            const int n = 1 + int(rng() % 4);
            what << (levelSet ? "level set, " : "fog volume, ") << n
                 << " voxels at each corner of a 10^6-voxel box";
            const float inside = levelSet ? -1.f : 1.f;
            for (int k = 0; k < n; ++k) {
                grid->tree().setValue(openvdb::Coord(k, 0, 0), inside);
                grid->tree().setValue(openvdb::Coord(999999 - k, 999999, 999999), inside);
            }
        }
        writeGrid(path, grid);
    } else {
        auto grid = firstFloatGrid(sample);
        const float bad = rng() % 2 ? std::numeric_limits<float>::quiet_NaN()
                                    : std::numeric_limits<float>::infinity();
        auto it = grid->tree().beginValueOn();
        for (std::size_t skip = rng() % grid->activeVoxelCount(); skip > 0 && it; --skip) ++it;
        what << base << ", voxel " << it.getCoord() << " set to " << bad;
        it.setValue(bad);
        writeGrid(path, grid);
    }
    return what.str();
}

struct Outcome
{
    std::string finding;   // empty: none
    std::string message;   // stderr
};

/// Run mutant @a file in a child process (this program with --run) under the limits.
Outcome runChild(const std::string& self, const std::string& file, const std::string& out,
                 const std::string& err, long memoryMb, double wallSeconds)
{
    std::fflush(stdout);   // or the child's stdio would print it again
    std::fflush(stderr);
    const pid_t pid = fork();
    if (pid < 0) return {"fork failed: " + std::string(std::strerror(errno)), ""};
    if (pid == 0) {
        if (memoryMb > 0) {
            const rlim_t bytes = rlim_t(memoryMb) << 20;
            const rlimit limit{bytes, bytes};
            setrlimit(RLIMIT_AS, &limit);
        }
        if (!std::freopen(out.c_str(), "w", stdout) || !std::freopen(err.c_str(), "w", stderr))
            _exit(127);
        execl(self.c_str(), self.c_str(), "--run", file.c_str(), static_cast<char*>(nullptr));
        _exit(127);
    }
    const auto start = std::chrono::steady_clock::now();
    int status = 0;
    bool hung = false;
    while (waitpid(pid, &status, WNOHANG) == 0) {
        const std::chrono::duration<double> elapsed = std::chrono::steady_clock::now() - start;
        if (elapsed.count() > wallSeconds) {
            kill(pid, SIGKILL);
            waitpid(pid, &status, 0);
            hung = true;
            break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    Outcome o;
    o.message = readBytes(err);
    const std::string stdoutText = readBytes(out);
    std::ostringstream f;
    if (hung) f << "hang: killed after " << wallSeconds << " s";
    else if (WIFSIGNALED(status))
        f << "crash: signal " << WTERMSIG(status) << " (" << strsignal(WTERMSIG(status)) << ")";
    else if (WEXITSTATUS(status) == 5) f << "internal error (exit 5)";
    else if (WEXITSTATUS(status) == 2) f << "the settings blamed for the input (exit 2)";
    else if (WEXITSTATUS(status) != 0 && WEXITSTATUS(status) != 3)
        f << "exit " << WEXITSTATUS(status);
    else if (!stdoutText.empty()) f << "printed " << stdoutText.size() << " bytes on stdout";
    else {
        const std::size_t newline = o.message.find('\n');
        if (o.message.size() > 1000) f << "message of " << o.message.size() << " characters";
        else if (newline != std::string::npos && newline + 1 != o.message.size())
            f << "message of more than one line";
    }
    o.finding = f.str();
    return o;
}

int usage(const std::string& why)
{
    std::fprintf(stderr, "%s: error: %s\nusage: %s [--count N] [--seed S] [--memory-mb M] "
                         "[--wall SECONDS] [--keep DIR] SAMPLE.vdb...\n",
                 kName, why.c_str(), kName);
    return 2;
}

} // namespace

int main(int argc, char** argv)
{
    if (argc == 3 && std::string(argv[1]) == "--run") return runOne(argv[2]);

    std::size_t count = 40;
    std::uint64_t seed = 1;
    long memoryMb = 2048;
    double wall = 120.0;
    std::string keep;
    std::vector<std::string> samples;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
            return argv[++i];
        };
        try {
            if (a == "--count") count = std::stoul(value());
            else if (a == "--seed") seed = std::stoull(value());
            else if (a == "--memory-mb") memoryMb = std::stol(value());
            else if (a == "--wall") wall = std::stod(value());
            else if (a == "--keep") keep = value();
            else if (!a.empty() && a[0] == '-') return usage("unknown option " + a);
            else samples.push_back(a);
        } catch (const std::exception& e) {
            return usage(a + ": " + e.what());
        }
    }
    if (samples.empty()) return usage("no sample given");
    for (const auto& s : samples)
        if (!fs::is_regular_file(s)) return usage("no file " + s);

    vpi::initialize();
    const std::string self = fs::canonical("/proc/self/exe").string();
    const fs::path work = fs::temp_directory_path() / ("vdb_fuzz_" + std::to_string(getpid()));
    fs::create_directories(work);

    std::size_t findings = 0, meshed = 0, refused = 0;
    for (std::size_t i = 0; i < count; ++i) {
        const std::string file = (work / ("mutant_" + std::to_string(i) + ".vdb")).string();
        const std::string what = makeMutant(i, seed, samples, file);
        const Outcome o = runChild(self, file, (work / "out.txt").string(),
                                   (work / "err.txt").string(), memoryMb, wall);
        if (o.message.rfind(std::string(kName) + ": meshed", 0) == 0) ++meshed;
        else ++refused;
        if (o.finding.empty()) {
            fs::remove(file);
            continue;
        }
        ++findings;
        std::string shown = o.message.substr(0, 300);
        for (char& c : shown) if (c == '\n') c = '|';
        std::printf("FINDING mutant %zu (%s): %s: %s\n", i, what.c_str(), o.finding.c_str(),
                    shown.c_str());
        if (!keep.empty()) {
            fs::create_directories(keep);
            fs::copy_file(file, fs::path(keep) / fs::path(file).filename(),
                          fs::copy_options::overwrite_existing);
        }
        fs::remove(file);
    }
    fs::remove_all(work);
    std::printf("%zu mutants (seed %llu): %zu meshed, %zu refused, %zu findings\n", count,
                static_cast<unsigned long long>(seed), meshed, refused, findings);
    return findings ? 1 : 0;
}
