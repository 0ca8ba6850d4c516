// Benchmark of triangulate.h (paper, section 6) on evenly packed particles on a torus
// (tests/particle_fixtures.h), from ~25k to ~100k particles: the time should grow linearly
// with the particle count. Counters: the stage timings of TriangulationStats (seconds), and the
// quality repair's flips and removed vertices.
#include "../tests/particle_fixtures.h"

#include "vdb_particle_iso/triangulate.h"

#include <benchmark/benchmark.h>

#include <cmath>
#include <map>

namespace {

const vpi::Particles& torusParticles(int thousands)
{
    static std::map<int, vpi::Particles> cache;
    auto it = cache.find(thousands);
    if (it != cache.end()) return it->second;
    // Torus R = 1, r = 0.4: area 4 pi^2 R r; a hexagonal packing of spacing h has
    // 2 / (sqrt(3) h^2) particles per unit area; the relaxed dart packing ends up ~20% sparser,
    // hence the 1.25.
    const double area = 4.0 * M_PI * M_PI * 0.4;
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

} // namespace

BENCHMARK(BM_Triangulate)->Arg(25)->Arg(50)->Arg(100)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
