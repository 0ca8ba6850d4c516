// Particle system speed (paper, sections 3-5): particle-steps per second (one particle advanced
// by one accepted Cash-Karp step, with its web update, forces and curvature estimate) and the
// time to equilibrium, on the sphere and torus samples and on a ~200-voxel level set of the real
// model (the Stanford Bunny from libcgal-demo; a 200-voxel sphere when the model is not
// installed).
//
//   bench_particles --benchmark_counters_tabular=true
// BM_Model_Fixed100 stops after 100 iterations: nearly the same work (particle-steps) however
// the particles are numbered, so it compares the speed of two versions better than BM_Model200.
#include "vdb_particle_iso/particle_system.h"
#include "vdb_particle_iso/seeding.h"

#include "samples/samples.h"

#include <benchmark/benchmark.h>

#include <memory>

namespace {

struct Input
{
    std::unique_ptr<vpi::Field> field;
    vpi::Seeds seeds;
};

Input prepare(openvdb::FloatGrid::Ptr grid)
{
    vpi::initialize();
    Input in;
    in.field = std::make_unique<vpi::Field>(vpi::makeVolume(grid, "bench"), 0.0);
    in.seeds = vpi::seedParticles(*in.field);
    return in;
}

void runOn(benchmark::State& state, const Input& in, const vpi::ParticleSettings& settings = {})
{
    vpi::ParticleStats stats;
    std::uint64_t steps = 0;
    double seconds = 0.0;
    for (auto _ : state) {
        vpi::Particles p = vpi::runParticleSystem(*in.field, in.seeds, settings, &stats);
        benchmark::DoNotOptimize(p.positions.data());
        steps += stats.particleSteps;
        seconds += stats.secondsTotal;
    }
    state.counters["particle_steps_per_s"] = double(steps) / seconds;
    state.counters["seconds_to_equilibrium"] = stats.secondsTotal;
    state.counters["iterations"] = stats.iterations;
    state.counters["rejected_steps"] = double(stats.rejectedSteps);
    state.counters["seeds"] = double(stats.initialCount);
    state.counters["particles"] = double(stats.finalCount);
    state.counters["equilibrium"] = stats.stopReason == "equilibrium" ? 1 : 0;
    state.counters["s_bins"] = stats.secondsBins;
    state.counters["s_web_forces"] = stats.secondsWebForces;
    state.counters["s_motion"] = stats.secondsMotion;
    state.counters["s_population"] = stats.secondsPopulation;
}

void BM_Sphere(benchmark::State& state)
{
    static const Input in = prepare(vpi::samples::sphere());   // = samples/sphere.vdb
    runOn(state, in);
}
BENCHMARK(BM_Sphere)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

void BM_Torus(benchmark::State& state)
{
    static const Input in = prepare(vpi::samples::torus());
    runOn(state, in);
}
BENCHMARK(BM_Torus)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

const Input& model200(benchmark::State& state)
{
    static const Input in = prepare(vpi::samples::modelAvailable() ? vpi::samples::model(200.0)
                                                                   : vpi::samples::sphere(100.0));
    state.SetLabel(vpi::samples::modelAvailable() ? "bunny, 200 voxels" : "sphere, 200 voxels");
    return in;
}

void BM_Model200(benchmark::State& state)
{
    runOn(state, model200(state));
}
BENCHMARK(BM_Model200)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

// The same level set for a fixed 100 iterations (it reaches equilibrium at ~140): the time to
// equilibrium moves with anything that changes the particles (their numbering, a tie-break), so
// the per-step rate of a fixed amount of work is the steadier measure for comparing versions.
// No population deadline: the same 100 iterations as the free run's first 100 (at the default
// deadline, births and deaths would stop at 50 here).
void BM_Model_Fixed100(benchmark::State& state)
{
    vpi::ParticleSettings settings;
    settings.maxIterations = 100;
    settings.populationDeadline = 1.0;
    runOn(state, model200(state), settings);
}
BENCHMARK(BM_Model_Fixed100)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

} // namespace

BENCHMARK_MAIN();
