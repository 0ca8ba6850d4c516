#include "vdb_particle_iso/warm_start.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/sample_grids.h"

#include "geometry/grid_key.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>

namespace vpi {

namespace {

using Vec3d = openvdb::math::Vec3d;

constexpr int kNewtonSteps = 12;

std::int64_t cellOf(double x, double h) { return std::int64_t(std::floor(x / h)); }

} // namespace

Seeds warmStartSeeds(const Field& field, const Particles& previous, const Seeds& crossing,
                     WarmStartStats* stats)
{
    const std::size_t n = previous.positions.size();
    const double voxel = field.voxelLength();
    // 1. Each previous particle pulled onto the isosurface, or dropped.
    std::vector<Vec3d> pos(n), normal(n);
    std::vector<char> kept(n, 0);
    tbb::enumerable_thread_specific<Field::Sampler> samplers([&] { return field.sampler(); });
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256), [&](const tbb::blocked_range<std::size_t>& r) {
        Field::Sampler& sampler = samplers.local();
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const Vec3d start = previous.positions[i];
            const double sigma = i < previous.radius.size() ? previous.radius[i] : voxel;
            const double reach = std::max(sigma, voxel);
            Vec3d x = start, g;
            double F = 0.0;
            bool reached = false;
            for (int step = 0; step < kNewtonSteps; ++step) {
                if (!sampler.sample(x, F, g) || !(g.lengthSqr() > 0.0)) break;
                const double distance = F / g.length();   // the distance to the surface, about
                if (std::abs(distance) < 1e-4 * voxel) {
                    reached = true;
                    break;
                }
                x -= g * (F / g.lengthSqr());
                if ((x - start).length() > reach) break;
            }
            if (!reached || (x - start).length() > reach) continue;
            pos[i] = x;
            normal[i] = g * (field.outsideSign() / g.length());
            kept[i] = 1;
        }
    });
    Seeds out;
    WarmStartStats st;
    double sigmaSum = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        if (!kept[i]) {
            ++st.dropped;
            continue;
        }
        out.positions.push_back(pos[i]);
        out.normals.push_back(normal[i]);
        out.radii.push_back(i < previous.radius.size() ? previous.radius[i] : 0.0);
        out.desiredRadii.push_back(i < previous.desiredRadius.size() ? previous.desiredRadius[i] : 0.0);
        sigmaSum += out.radii.back();
        ++st.kept;
    }
    // 2. The crossing seeds that no kept particle covers (within twice its sigma). Each kept
    //    particle enters every cell its ball of coverage touches; a seed reads its own cell.
    const std::size_t k = out.positions.size();
    const double h = k ? std::max(2.0 * sigmaSum / double(k), voxel) : voxel;
    std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> cells;
    for (std::size_t i = 0; i < k; ++i) {
        const double cover = 2.0 * out.radii[i];
        const Vec3d lo = out.positions[i] - Vec3d(cover), hi = out.positions[i] + Vec3d(cover);
        for (std::int64_t x = cellOf(lo.x(), h); x <= cellOf(hi.x(), h); ++x)
            for (std::int64_t y = cellOf(lo.y(), h); y <= cellOf(hi.y(), h); ++y)
                for (std::int64_t z = cellOf(lo.z(), h); z <= cellOf(hi.z(), h); ++z)
                    cells[detail::gridCellKey(x, y, z)].push_back(std::uint32_t(i));
    }
    const std::size_t m = crossing.positions.size();
    std::vector<char> covered(m, 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, m, 1024), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t s = r.begin(); s != r.end(); ++s) {
            const Vec3d& p = crossing.positions[s];
            const auto it = cells.find(detail::gridCellKey(cellOf(p.x(), h), cellOf(p.y(), h), cellOf(p.z(), h)));
            if (it == cells.end()) continue;
            for (std::uint32_t i : it->second) {
                const double cover = 2.0 * out.radii[i];
                if ((crossing.positions[s] - out.positions[i]).lengthSqr() < cover * cover) {
                    covered[s] = 1;
                    break;
                }
            }
        }
    });
    for (std::size_t s = 0; s < m; ++s) {
        if (covered[s]) continue;
        out.positions.push_back(crossing.positions[s]);
        out.normals.push_back(s < crossing.normals.size() ? crossing.normals[s] : Vec3d(0.0));
        out.radii.push_back(0.0);
        out.desiredRadii.push_back(0.0);
        ++st.added;
    }
    if (stats) *stats = st;
    return out;
}

void advect(std::vector<Vec3d>& positions, const openvdb::GridBase& velocity, double seconds)
{
    const VertexAttribute v1 = sampleGrid(velocity, positions, "velocity");
    if (v1.components != 3) {
        throw Error(Error::Kind::InvalidInput, "grid '" + velocity.getName() + "' holds " +
                    velocity.valueType() + " values, not velocities (a vec3 grid)");
    }
    std::vector<Vec3d> mid(positions.size());
    for (std::size_t i = 0; i < positions.size(); ++i)
        mid[i] = positions[i] + Vec3d(v1.values[3 * i], v1.values[3 * i + 1], v1.values[3 * i + 2]) * (0.5 * seconds);
    const VertexAttribute v2 = sampleGrid(velocity, mid, "velocity");
    for (std::size_t i = 0; i < positions.size(); ++i)
        positions[i] += Vec3d(v2.values[3 * i], v2.values[3 * i + 1], v2.values[3 * i + 2]) * seconds;
}

} // namespace vpi
