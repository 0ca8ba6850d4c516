// Benchmark of triangulate.h (paper, section 6).
//
// BM_Triangulate: evenly packed particles on a torus (tests/particle_fixtures.h), from ~25k to
// ~100k particles: the time should grow linearly with the particle count. Counters: the stage
// timings of TriangulationStats (seconds), and the quality repair's flips and removed vertices.
//
// BM_Share: the triangulation's share of the total (meant to stay under 10% of the particle
// system's time) and its scaling with the particle count rather than the volume's size. On the
// samples (the same grids as samples/*.vdb) and the ~200-voxel bunny, the particle system runs
// once (its secondsTotal is the denominator), then the triangulation the CLI runs
// (triangulate with the field, default settings) is timed per iteration. Counters:
//   particle_s       the particle system, one run
//   triangulation_s  triangulate(), mean over the iterations
//   share            triangulation_s / particle_s (the target: < 0.10)
//   us_per_particle  triangulation_s per particle, microseconds: the same for the torus in a
//                    finer volume (torus_fine: voxel size halved, 8x the voxels) and in a wider
//                    narrow band (torus_band12: half width 12 voxels) if the triangulation
//                    scales with the particles and not with the volume
//   primary_s, repair_s, quality_s  the stages (TriangulationStats), last iteration
// Both times are wall clock: on a shared machine run it when idle, or read the ratio only.
//
//   bench_triangulate --benchmark_filter=Share --benchmark_counters_tabular=true
#include "../tests/particle_fixtures.h"

#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/geometry.h"
#include "vdb_particle_iso/particle_system.h"
#include "vdb_particle_iso/seeding.h"
#include "vdb_particle_iso/triangulate.h"
#include "vdb_particle_iso/volume.h"

#include "samples/samples.h"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <string>

namespace {

const vpi::Particles& torusParticles(int thousands)
{
    static std::map<int, vpi::Particles> cache;
    auto it = cache.find(thousands);
    if (it != cache.end()) return it->second;
    // Torus R = 1, r = 0.4: area 4 pi^2 R r; a hexagonal packing of spacing h has
    // 2 / (sqrt(3) h^2) particles per unit area; the relaxed dart packing ends up ~20% sparser,
    // hence the 1.25.
    const double area = 4.0 * vpi::kPi * vpi::kPi * 0.4;
    vpi::fixtures::SampleOptions o;
    o.spacing = std::sqrt(2.0 * area / (std::sqrt(3.0) * thousands * 1250.0));
    o.relaxIterations = 30;
    return cache.emplace(thousands, vpi::fixtures::sample(vpi::fixtures::torus(), o)).first->second;
}

void BM_Triangulate(benchmark::State& state)
{
    const vpi::Particles& P = torusParticles(int(state.range(0)));
    vpi::TriangulationStats st;
    for (auto _ : state) {
        vpi::TriangleMesh m = vpi::triangulate(P, {}, &st);
        benchmark::DoNotOptimize(m.triangles.data());
    }
    state.counters["particles"] = double(P.size());
    state.counters["triangles"] = double(st.triangles);
    state.counters["stars_s"] = st.secondsStars;
    state.counters["merge_s"] = st.secondsMerge;
    state.counters["repair_s"] = st.secondsRepair;
    state.counters["quality_s"] = st.secondsQuality;
    state.counters["flips"] = double(st.flips);
    state.counters["removed"] = double(st.removedVertices);
    state.SetItemsProcessed(std::int64_t(state.iterations()) * std::int64_t(P.size()));
}

/// One input of BM_Share: the field and the particle system's result on it.
struct ShareCase
{
    std::unique_ptr<vpi::Field> field;
    vpi::Particles particles;
    double particleSeconds = 0.0;
};

const ShareCase& shareCase(const std::string& name, openvdb::FloatGrid::Ptr (*grid)(),
                           double isovalue, double scale)
{
    static std::map<std::string, ShareCase> cache;
    auto it = cache.find(name);
    if (it != cache.end()) return it->second;
    vpi::initialize();
    ShareCase c;
    c.field = std::make_unique<vpi::Field>(vpi::makeVolume(grid(), name), isovalue);
    const vpi::Seeds seeds = vpi::seedParticles(*c.field);
    vpi::ParticleSettings settings;
    settings.scale = scale;
    vpi::ParticleStats stats;
    c.particles = vpi::runParticleSystem(*c.field, seeds, settings, &stats);
    c.particleSeconds = stats.secondsTotal;
    return cache.emplace(name, std::move(c)).first->second;
}

void runShare(benchmark::State& state, const ShareCase& c)
{
    vpi::TriangulationStats st;
    double total = 0.0;
    for (auto _ : state) {
        const auto t0 = std::chrono::steady_clock::now();
        vpi::TriangleMesh m = vpi::triangulate(c.particles, *c.field, {}, &st);
        total += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        benchmark::DoNotOptimize(m.triangles.data());
    }
    const double tri = total / double(state.iterations());
    state.counters["particles"] = double(c.particles.size());
    state.counters["particle_s"] = c.particleSeconds;
    state.counters["triangulation_s"] = tri;
    state.counters["share"] = c.particleSeconds > 0.0 ? tri / c.particleSeconds : 0.0;
    state.counters["us_per_particle"] = 1e6 * tri / double(std::max<std::size_t>(c.particles.size(), 1));
    state.counters["primary_s"] = st.secondsStars + st.secondsMerge;
    state.counters["repair_s"] = st.secondsRepair;
    state.counters["quality_s"] = st.secondsQuality;
}

void BM_Share(benchmark::State& state, const char* name, openvdb::FloatGrid::Ptr (*grid)(),
              double isovalue, double scale)
{
    runShare(state, shareCase(name, grid, isovalue, scale));
}

openvdb::FloatGrid::Ptr sphereGrid() { return vpi::samples::sphere(); }
openvdb::FloatGrid::Ptr torusGrid() { return vpi::samples::torus(); }
openvdb::FloatGrid::Ptr torusFine() { return vpi::samples::torus(20.0, 8.0, 0.5, 3.0); }
openvdb::FloatGrid::Ptr torusBand12() { return vpi::samples::torus(20.0, 8.0, 1.0, 12.0); }
openvdb::FloatGrid::Ptr bunnyGrid()
{
    return vpi::samples::modelAvailable() ? vpi::samples::model(200.0) : vpi::samples::sphere(100.0);
}

} // namespace

BENCHMARK(BM_Triangulate)->Arg(25)->Arg(50)->Arg(100)->Unit(benchmark::kMillisecond)->UseRealTime();

#define VPI_SHARE(label, grid, iso, scale)                                                    \
    BENCHMARK_CAPTURE(BM_Share, label, #label, grid, iso, scale)                              \
        ->Unit(benchmark::kMillisecond)                                                       \
        ->UseRealTime()                                                                       \
        ->MinTime(0.5)
VPI_SHARE(torus_s0_5, torusGrid, 0.0, 0.5);
VPI_SHARE(torus_s1, torusGrid, 0.0, 1.0);
VPI_SHARE(torus_fine_s1, torusFine, 0.0, 1.0);
VPI_SHARE(torus_band12_s1, torusBand12, 0.0, 1.0);
VPI_SHARE(sphere_s0_5, sphereGrid, 0.0, 0.5);
VPI_SHARE(sphere_s1, sphereGrid, 0.0, 1.0);
VPI_SHARE(hyperboloid_s0_5, vpi::samples::hyperboloid, vpi::samples::kHyperboloidIso, 0.5);
VPI_SHARE(hyperboloid_s1, vpi::samples::hyperboloid, vpi::samples::kHyperboloidIso, 1.0);
VPI_SHARE(bunny200_s1, bunnyGrid, 0.0, 1.0);
#undef VPI_SHARE

BENCHMARK_MAIN();
