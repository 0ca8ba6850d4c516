// How soon a cancel takes effect: the longest time between two polls of the interrupter, per
// stage, over a whole extraction of the ~200-voxel real model (a 200-voxel sphere when the model
// is not installed), at scale 1 and at a vertex budget. A cancel asked at any moment is honoured
// at the next poll, so the longest gap bounds the delay.
//
//   bench_cancel --benchmark_counters_tabular=true
#include "vdb_particle_iso/extract.h"

#include "samples/samples.h"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <string>

namespace {

openvdb::FloatGrid::Ptr model()
{
    vpi::initialize();
    return vpi::samples::modelAvailable() ? vpi::samples::model(200.0)
                                          : vpi::samples::sphere(100.0);
}

void gaps(benchmark::State& state, std::optional<std::size_t> target)
{
    static const openvdb::FloatGrid::Ptr grid = model();
    const vpi::Volume volume = vpi::makeVolume(grid, "model");
    vpi::ExtractSettings settings;
    settings.targetVertices = target;
    using Clock = std::chrono::steady_clock;
    std::map<std::string, double> longest;
    for (auto _ : state) {
        Clock::time_point last = Clock::now();
        const vpi::Progress progress = [&](const char* stage, double) {
            const Clock::time_point now = Clock::now();
            double& gap = longest[stage];
            gap = std::max(gap, std::chrono::duration<double>(now - last).count());
            last = now;
            return true;
        };
        const vpi::ExtractResult r = vpi::extractIsosurface(volume, settings, progress);
        benchmark::DoNotOptimize(r.mesh.vertices.data());
        // The last stage ends with its last poll; the gap after it is the return.
        longest["(return)"] =
            std::max(longest["(return)"], std::chrono::duration<double>(Clock::now() - last).count());
    }
    for (const auto& [stage, seconds] : longest) state.counters["max_gap_s " + stage] = seconds;
}

void BM_ModelScale1(benchmark::State& state) { gaps(state, std::nullopt); }
void BM_ModelBudget3000(benchmark::State& state) { gaps(state, 3000); }

} // namespace

BENCHMARK(BM_ModelScale1)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_ModelBudget3000)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_MAIN();
