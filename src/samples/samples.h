// samples.h — the bundled test volumes, built procedurally (the sample generator tool writes
// them to .vdb; tests build them in memory).
//
// All grids carry their world transform. Fog-class grids (hyperboloid, hydrogen) are dense:
// every sample of the box is an active voxel (nothing is pruned to tiles). Level sets are
// narrow-band signed distance in world units (inside negative), class GRID_LEVEL_SET,
// background = halfWidth * voxelSize, inside filled with -background; halfWidth is in voxels.
// Each grid is named after its function ("hyperboloid", "hydrogen", "sphere", "torus",
// "two_spheres", "genus2", "thin_neck", "model"). Results are deterministic.
// Bad arguments (non-positive sizes or gap, a torus with r >= R, ...) throw
// vpi::Error (Kind::InvalidSetting); model() throws Kind::InvalidInput when its mesh is not installed.
#pragma once

#include <openvdb/openvdb.h>

#include <string>

namespace vpi {
namespace samples {

/// Paper, Figure 4: F = z^2 - x^2 - y^2 sampled on a dense 32^3 grid spanning [-1,1]^3
/// (voxel size 2/31, sample (0,0,0) at (-1,-1,-1)). Fog class; isovalue kHyperboloidIso.
/// Sample (i,j,k) holds float(z*z - x*x - y*y) computed in double at x = -1 + 2.0*i/31, etc.
/// Inside (values above s) are the two sheets' caps around the z axis; the surface is open.
openvdb::FloatGrid::Ptr hyperboloid();
constexpr double kHyperboloidIso = 0.0005;

/// Paper, Figure 6: hydrogen 3d_z2 orbital, psi ~ (3z^2 - r^2) exp(-r/3) on a dense 64^3 grid
/// over [-24,24]^3 (Bohr radii), density psi^2 scaled to a maximum of 1. Fog class; isovalue
/// kHydrogenIso gives three closed components: two lobes along z (genus 0) and a ring around
/// the xy plane (genus 1). Sample (0,0,0) is at (-24,-24,-24), voxel size 48/63.
openvdb::FloatGrid::Ptr hydrogen();
constexpr double kHydrogenIso = 0.02;

/// Narrow-band level-set sphere of @a radius (world units) centred at the origin
/// (OpenVDB's createLevelSetSphere; exact distance samples).
openvdb::FloatGrid::Ptr sphere(double radius = 20.0, double voxelSize = 1.0, double halfWidth = 3.0);

/// Narrow-band level-set torus around the z axis, centred at the origin; exact distance
/// samples of length(vec2(length(p.xy) - R, p.z)) - r.
openvdb::FloatGrid::Ptr torus(double majorRadius = 20.0, double minorRadius = 8.0,
                              double voxelSize = 1.0, double halfWidth = 3.0);

/// Two level-set spheres of @a radius centred at (+-(radius + gap/2), 0, 0), gap =
/// gapVoxels * voxelSize: their surfaces are @a gapVoxels voxels apart (< 1 allowed, > 0 required).
/// Values are min() of the two exact sphere distances. The gap is centred on the plane of
/// samples x = 0, which therefore lies outside both: the zero crossings of the samples form two
/// separate closed surfaces however small the gap.
openvdb::FloatGrid::Ptr twoSpheres(double radius = 12.0, double gapVoxels = 0.6,
                                   double voxelSize = 1.0, double halfWidth = 3.0);

/// A closed genus-2 level set (a "double torus"): two tori around the z axis (R = 10, r = 4)
/// centred at x = +-9, fused by a smooth union (polynomial smooth-min, blend width 2) and
/// turned into a true narrow-band signed distance: the exact distance to a polygonisation of the
/// blended field's zero set at a quarter of the voxel size (tools::volumeToMesh +
/// tools::meshToLevelSet). Spans about [-23,23] x [-14,14] x [-4,4] in world units.
openvdb::FloatGrid::Ptr genus2(double voxelSize = 1.0, double halfWidth = 3.0);

/// Two spheres of radius 10 centred at x = +-14 joined by a capsule (cylinder with round ends)
/// of radius @a neckRadius along the x axis (world units), smooth union (blend width 1),
/// re-distanced like genus2: genus 0, one component, with a region of high
/// curvature. @a neckRadius must lie in (0, 10).
openvdb::FloatGrid::Ptr thinNeck(double neckRadius = 2.5, double voxelSize = 1.0,
                                 double halfWidth = 3.0);

/// The real model: the Stanford Bunny (Stanford 3D Scanning Repository, closed remeshed
/// version "bunny00.off", 37706 vertices, 75408 triangles) as shipped by the Debian package
/// libcgal-demo inside kModelArchive. It is read straight from the archive (or from the
/// plain mesh file named by the environment variable VPI_MODEL_MESH, which wins when set).
constexpr const char* kModelArchive = "/usr/share/doc/libcgal-dev/data.tar.gz";
constexpr const char* kModelMember = "data/meshes/bunny00.off";
constexpr const char* kModelPackage = "libcgal-demo";

/// True when the real model's mesh can be found (see kModelArchive).
bool modelAvailable();

/// The real model as a narrow-band level set whose largest extent spans @a voxelsAcross voxels
/// (see levelSetFromMesh in mesh_to_volume.h). Throws Error(InvalidInput) naming the package to install
/// when the mesh is missing.
openvdb::FloatGrid::Ptr model(double voxelsAcross = 200.0, double halfWidth = 3.0);

/// The bytes of member @a member of the gzip-compressed tar archive @a archive.
/// Throws Error(InvalidInput) naming the archive when it cannot be read or lacks the member.
std::string readTarGzMember(const std::string& archive, const std::string& member);

} // namespace samples
} // namespace vpi
