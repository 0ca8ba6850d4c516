#include "vdb_particle_iso/seeding.h"

#include <openvdb/tree/LeafManager.h>

#include <tbb/parallel_for.h>

#include <memory>

namespace vpi {

Seeds seedParticles(const Field& field)
{
    const auto& grid = field.grid();
    const double s = field.isovalue();
    // Inactive voxels are data unless the boundary is open (field.h, Domain).
    const bool inactiveIsData = !field.openBoundary();
    const auto& xform = grid.transform();

    // Active tiles (rare in level sets, common inside fog volumes) are voxelized in a copy so
    // that their faces are visited too.
    std::unique_ptr<openvdb::FloatTree> voxelized;
    if (grid.tree().hasActiveTiles()) {
        voxelized = std::make_unique<openvdb::FloatTree>(grid.tree());
        voxelized->voxelizeActiveTiles();
    }
    const openvdb::FloatTree& tree = voxelized ? *voxelized : grid.tree();
    openvdb::tree::LeafManager<const openvdb::FloatTree> leaves(tree);

    std::vector<Seeds> perLeaf(leaves.leafCount());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.leafCount()),
        [&](const tbb::blocked_range<size_t>& range) {
            openvdb::tree::ValueAccessor<const openvdb::FloatTree> acc(tree);
            Field::Sampler sampler(field);
            for (size_t n = range.begin(); n != range.end(); ++n) {
                Seeds& out = perLeaf[n];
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
                            const double t = (s - a) / (b - a);
                            openvdb::Vec3d p = ijk.asVec3d();
                            p[axis] += dir * t;
                            const openvdb::Vec3d xyz = xform.indexToWorld(p);
                            double F;
                            openvdb::Vec3d g(0.0);
                            sampler.sample(xyz, F, g);
                            const double len = g.length();
                            out.positions.push_back(xyz);
                            out.normals.push_back(len > 0.0 ? g * (field.outsideSign() / len)
                                                            : openvdb::Vec3d(0.0));
                        }
                    }
                }
            }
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

} // namespace vpi
