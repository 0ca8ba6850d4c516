// seeding.h — the initial particles (paper, section 2).
//
// One seed for each pair of adjacent samples (an edge of the sample lattice) whose values lie
// on opposite sides of the isovalue s, placed by linear interpolation between the two samples.
// "Opposite sides" means (a < s) != (b < s). An edge counts when both samples lie in the
// field's domain and at least one is active (field.h, Domain: with an open boundary both must be
// active; otherwise the other may be an inactive voxel, whose value is data).
//
// Seeds come in a deterministic order (leaf order of the grid, then voxel, then axis x, y, z),
// independent of the thread count. Positions are world space; normals are the outward unit
// normals (outsideSign * grad F / |grad F|), zero where the gradient vanishes.
#pragma once

#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/particles.h"

#include <cmath>
#include <vector>

namespace vpi {

struct Seeds
{
    std::vector<openvdb::Vec3d> positions;   ///< world space, one per crossing edge
    std::vector<openvdb::Vec3d> normals;     ///< outward unit normals
    /// Each seed's starting radius sigma (world units), or empty: ParticleSettings::initialRadius
    /// for all. Particles of an earlier run keep their spacing this way (a level-of-detail chain
    /// starts each level from the previous level's particles).
    std::vector<double> radii;
    /// Each seed's starting desired radius sigma-hat, or empty: its radius.
    std::vector<double> desiredRadii;
};

/// The particles @a p as seeds, with their radii and desired radii: the start of another run.
Seeds seedsFromParticles(const Particles& p);

/// Seed particles on every crossing edge of @a field. Returns an empty set when no edge crosses.
/// @a progress is told the fraction done ("seeding"); @throw vpi::Error (Cancelled) when it
/// returns false.
Seeds seedParticles(const Field& field, const Progress& progress = {});

/// The number of seeds seedParticles() makes, counted without making them (for a memory
/// estimate before the seeds and particles are allocated).
std::size_t countSeeds(const Field& field, const Progress& progress = {});

/// The isosurface area one crossing-edge seed stands for, in voxels squared, from the normal
/// (or gradient) @a n there: a surface of normal n crosses |n_x| + |n_y| + |n_z| grid edges per
/// voxel of area, so |n| / |n|_1, whatever its orientation to the grid; 0 for a zero @a n.
inline double seedArea(const openvdb::Vec3d& n)
{
    const double l1 = std::abs(n.x()) + std::abs(n.y()) + std::abs(n.z());
    return l1 > 0.0 ? n.length() / l1 : 0.0;
}

} // namespace vpi
