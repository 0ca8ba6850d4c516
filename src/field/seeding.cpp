#include "vdb_particle_iso/seeding.h"

#include <openvdb/tree/LeafManager.h>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <memory>

namespace vpi {

namespace {

/// Calls visit(n, ijk, axis, dir, a, b) for every crossing edge (seeding.h) from voxel ijk of
/// leaf n of @a tree to its neighbour along @a axis in direction @a dir, values a and b, in
/// parallel over the leaves (in order within a leaf).
template<typename Visit>
void forEachCrossing(const Field& field, const openvdb::FloatTree& tree, const Progress& progress,
                     Visit&& visit)
{
    const double s = field.isovalue();
    // Inactive voxels are data unless the boundary is open (field.h, Domain).
    const bool inactiveIsData = !field.openBoundary();
    openvdb::tree::LeafManager<const openvdb::FloatTree> leaves(tree);
    // Batches of leaves (about a million voxels each), the progress told after each.
    inBatches(leaves.leafCount(), 2048, "seeding", progress, [&](std::size_t begin, std::size_t end) {
      tbb::parallel_for(tbb::blocked_range<size_t>(begin, end),
        [&](const tbb::blocked_range<size_t>& range) {
            openvdb::tree::ValueAccessor<const openvdb::FloatTree> acc(tree);
            for (size_t n = range.begin(); n != range.end(); ++n) {
                for (auto it = leaves.leaf(n).cbeginValueOn(); it; ++it) {
                    const openvdb::Coord ijk = it.getCoord();
                    const double a = *it;
                    for (int axis = 0; axis < 3; ++axis) {
                        for (int dir = -1; dir <= 1; dir += 2) {
                            openvdb::Coord nb = ijk;
                            nb[axis] += dir;
                            float bv;
                            const bool nbActive = acc.probeValue(nb, bv);
                            // Each edge once: from its lower end when both ends are active,
                            // from its only active end otherwise (when inactive is data).
                            if (nbActive ? dir < 0 : !inactiveIsData) continue;
                            const double b = bv;
                            if ((a < s) == (b < s)) continue;
                            visit(n, ijk, axis, dir, a, b);
                        }
                    }
                }
            }
        });
    });
}

/// The grid's tree, with active tiles voxelized in a copy (rare in level sets, common inside
/// fog volumes) so that their faces are visited too.
const openvdb::FloatTree& voxelTree(const Field& field, std::unique_ptr<openvdb::FloatTree>& copy)
{
    const auto& grid = field.grid();
    if (!grid.tree().hasActiveTiles()) return grid.tree();
    copy = std::make_unique<openvdb::FloatTree>(grid.tree());
    copy->voxelizeActiveTiles();
    return *copy;
}

} // namespace

std::size_t countSeeds(const Field& field, const Progress& progress)
{
    std::unique_ptr<openvdb::FloatTree> copy;
    const openvdb::FloatTree& tree = voxelTree(field, copy);
    std::vector<std::size_t> perLeaf(tree.leafCount(), 0);
    forEachCrossing(field, tree, progress, [&](size_t n, const openvdb::Coord&, int, int, double, double) {
        ++perLeaf[n];
    });
    std::size_t total = 0;
    for (std::size_t c : perLeaf) total += c;
    return total;
}

Seeds seedParticles(const Field& field, const Progress& progress)
{
    const double s = field.isovalue();
    const auto& xform = field.grid().transform();
    std::unique_ptr<openvdb::FloatTree> copy;
    const openvdb::FloatTree& tree = voxelTree(field, copy);

    std::vector<Seeds> perLeaf(tree.leafCount());
    tbb::enumerable_thread_specific<Field::Sampler> samplers([&] { return field.sampler(); });
    forEachCrossing(field, tree, progress, [&](size_t n, const openvdb::Coord& ijk, int axis, int dir,
                                     double a, double b) {
        const double t = (s - a) / (b - a);
        openvdb::Vec3d p = ijk.asVec3d();
        p[axis] += dir * t;
        const openvdb::Vec3d xyz = xform.indexToWorld(p);
        double F;
        openvdb::Vec3d g(0.0);
        samplers.local().sample(xyz, F, g);
        const double len = g.length();
        Seeds& out = perLeaf[n];
        out.positions.push_back(xyz);
        out.normals.push_back(len > 0.0 ? g * (field.outsideSign() / len) : openvdb::Vec3d(0.0));
    });

    Seeds all;
    size_t total = 0;
    for (const auto& s : perLeaf) total += s.positions.size();
    all.positions.reserve(total);
    all.normals.reserve(total);
    for (auto& s : perLeaf) {
        all.positions.insert(all.positions.end(), s.positions.begin(), s.positions.end());
        all.normals.insert(all.normals.end(), s.normals.begin(), s.normals.end());
    }
    return all;
}

Seeds seedsFromParticles(const Particles& p)
{
    Seeds s;
    s.positions = p.positions;
    s.normals = p.normals;
    s.radii = p.radius;
    s.desiredRadii = p.desiredRadius;
    return s;
}

} // namespace vpi
