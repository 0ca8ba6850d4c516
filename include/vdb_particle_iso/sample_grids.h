// sample_grids.h — values of a volume's other grids at the mesh's vertices or the particles
// (the command's `--sample vel,temperature`): the velocity a renderer needs for motion blur,
// a temperature or a density to shade by.
//
// Each grid is sampled trilinearly in world space through its own transform (any voxel size,
// orientation or offset from the meshed grid): float and double grids as scalars, Vec3f and
// Vec3d grids as vectors; a vector grid whose vector type is staggered (a MAC grid, as fluid
// solvers write velocity) with OpenVDB's staggered sampler, which reads each component at its
// face. Outside the active voxels a grid gives its background. Values are returned as floats,
// point by point; the same at any thread count.
//
// Throws vpi::Error: Kind::InvalidSetting for a malformed spec list, Kind::InvalidInput
// (naming the file and the grid, listing the file's grids) for a grid that is missing or of
// another type, or a file that cannot be read.
#pragma once

#include "vdb_particle_iso/mesh.h"

#include <openvdb/Grid.h>

#include <string>
#include <vector>

namespace vpi {

/// One grid to sample: its name in the file and the attribute's name (the grid's by default).
struct SampleSpec
{
    std::string grid;
    std::string name;
};

/// "GRID[:NAME],..." (for instance "vel:v,temperature") as specs, in order. Names must be
/// distinct; a name is letters, digits and _.
std::vector<SampleSpec> parseSampleSpecs(const std::string& list);

/// Whether @a grid can be sampled (float, double, Vec3f or Vec3d values).
bool isSampleableGrid(const openvdb::GridBase& grid);

/// @a grid at each of @a points (world space), as the attribute @a name.
VertexAttribute sampleGrid(const openvdb::GridBase& grid, const std::vector<openvdb::math::Vec3d>& points,
                           const std::string& name);

/// The grids of @a specs read from the .vdb file @a path (checked as loadVolume checks it),
/// in the order of the specs; none, and the file not opened, for no specs.
std::vector<openvdb::GridBase::Ptr> loadSampleGrids(const std::string& path,
                                                    const std::vector<SampleSpec>& specs);

/// sampleGrid for each of @a grids (from loadSampleGrids) with its spec's name.
std::vector<VertexAttribute> sampleGrids(const std::vector<openvdb::GridBase::Ptr>& grids,
                                         const std::vector<SampleSpec>& specs,
                                         const std::vector<openvdb::math::Vec3d>& points);

} // namespace vpi
