// particles.h — the particle set handed from the particle system to the triangulator and to
// the points writer.
//
// Struct of arrays, one entry per particle, index = particle id. Positions are world space;
// normals are outward unit normals (outsideSign * grad F / |grad F|). Radii are in world units.
// neighbors[i] is particle i's list in the neighbor web (paper, section 3): ids of particles on
// the same surface sheet (normals less than 90 degrees apart, distance under twice the larger
// repulsion radius), ordered by increasing distance, ties by id.
#pragma once

#include <openvdb/math/Vec3.h>

#include <cstdint>
#include <vector>

namespace vpi {

struct Particles
{
    std::vector<openvdb::math::Vec3d> positions;   ///< world space
    std::vector<openvdb::math::Vec3d> normals;     ///< outward unit normals
    std::vector<double> radius;                    ///< repulsion radius sigma (world units)
    std::vector<double> desiredRadius;             ///< sigma-hat (world units)
    std::vector<double> curvature;                 ///< target of sigma-hat, voxels: scale * (ln(r) - 1)
                                                   ///< (paper, section 4), at most featureCap * the
                                                   ///< feature radius (particle_settings.h)
    std::vector<std::uint8_t> onBoundary;          ///< 1 when on the domain's boundary
    std::vector<std::vector<std::uint32_t>> neighbors;   ///< the web, nearest first

    std::size_t size() const { return positions.size(); }
};

} // namespace vpi
