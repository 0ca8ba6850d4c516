// mesh_to_volume.h — triangle meshes turned into narrow-band level sets.
//
// Real inputs for the particle method: in VFX a level set is most often made from a mesh.
// levelSetFromMesh() calls openvdb::tools::meshToLevelSet on a vpi::TriangleMesh (read with
// readMesh() from mesh_io.h: OBJ, PLY, STL, OFF) with a uniform voxel size chosen so that the
// mesh's largest bounding-box extent spans @a voxelsAcross voxels. Positions are converted to
// float before the bounding box and the distances are computed. The result is class
// GRID_LEVEL_SET, inside negative, world units (the mesh's own coordinates), background =
// halfWidth * voxelSize, named "surface". The mesh should be closed (watertight); OpenVDB decides
// inside/outside by a flood fill from the outside, so a mesh with holes gives a level set whose
// inside may leak.
//
// Throws vpi::Error: Kind::InvalidInput for a mesh without triangles, with a zero-size bounding box or
// with a triangle index out of range (and whatever readMesh throws for the path overload; its
// messages name the file), Kind::InvalidSetting for a non-positive voxelsAcross or a halfWidth below 1.
#pragma once

#include "vdb_particle_iso/mesh.h"

#include <openvdb/openvdb.h>

#include <string>

namespace vpi {

/// Narrow-band level set of @a mesh whose largest bounding-box extent spans @a voxelsAcross voxels.
openvdb::FloatGrid::Ptr levelSetFromMesh(const TriangleMesh& mesh, double voxelsAcross,
                                         double halfWidth = 3.0);

/// readMesh(meshFile) (mesh_io.h) followed by levelSetFromMesh(); errors name @a meshFile.
openvdb::FloatGrid::Ptr levelSetFromMesh(const std::string& meshFile, double voxelsAcross,
                                         double halfWidth = 3.0);

} // namespace vpi
