// curvature.h — the curvature estimate of a particle (paper, section 4, Figures 1 and 2).
//
// n = grad F / |grad F| at the particle; (u, v) an orthonormal tangent frame. Normals are
// sampled at p + epsilon d for d in {+-u, +-v, +-(u+v)/sqrt2, +-(u-v)/sqrt2}; theta is the
// arccosine of the smallest dot product with n. Then, in VOXEL units (epsilon in voxels):
//
//   r = min(epsilon / |tan theta|, rMax) + e        (paper: r = epsilon/|tan theta| + e)
//   c = ln(r) - 1                                    (times the global scale by the caller)
//
// The paper's text puts e twice ("natural log of r - 1", "we add e to r prior to taking the
// log"); we read it as e added once, inside r, so r >= e and c >= 0, with
// c = 0 only for theta >= 90 degrees (theta is clamped to 90: a sharper fold means the
// smallest sphere). Flat regions (theta -> 0) are capped at r = rMax, the volume's largest
// extent in voxels: no sphere larger than the data is meaningful. Probes outside the domain,
// with a zero gradient, or whose normal is turned by 90 degrees or more (another sheet across
// a thin gap, as for the web's same-sheet test) are skipped; with no usable probe the region
// counts as flat.
//
// The particle system probes farther than epsilon, at its neighbours' distance (the reach,
// ParticleSettings::probeReach): each probe then halves its distance until usable, the estimate
// is that of the probe that turned most per unit distance, and featureRadius() reads the signs
// of the turns for the scale-independent bound of ParticleSettings::featureCap.
#pragma once

#include "vdb_particle_iso/field.h"

namespace vpi::detail {

struct CurvatureEstimate
{
    double theta = 0.0;   ///< radians, in [0, pi/2]
    double r = 0.0;       ///< inscribed sphere radius, voxels, including the + e
    double c = 0.0;       ///< ln(r) - 1, voxels, unscaled
    /// The most negative and most positive directional curvature the probes saw (1/voxels: the
    /// sine of the probe normal's tilt towards the probe's direction, over its distance; the
    /// sign is that of grad F's orientation, positive where the normals diverge). A saddle has
    /// both signs. 0 and 0 when no probe was usable.
    double kLow = 0.0, kHigh = 0.0;
};

/// Curvature from the angle alone (the formula above). @a epsilon and @a rMax in voxels.
CurvatureEstimate curvatureFromAngle(double theta, double epsilon, double rMax);

/// Probe the field around world position @a p; @a n must be grad F / |grad F| at @a p (the
/// gradient direction, not the outward normal: the probes are compared with it). @a epsilon in
/// voxels, @a voxelLength world units per voxel. With @a reach > @a epsilon (voxels) each probe
/// starts at the reach and halves its distance, down to epsilon, until it is usable (in the
/// domain and the band, turned by under 90 degrees); the estimate is then the probe that turned
/// most per unit distance (the smallest epsilon_k / |tan theta_k|), reported with its angle and
/// distance. With reach <= epsilon it is the formula above at epsilon. With reach > epsilon, a
/// probe whose gradient is shorter than @a minGradient (world units, as the sampler's) is not
/// usable either, nor, with @a valueTest, one whose change of F from @a p the turn of its normal
/// does not explain: its path crossed a kink of the field (the medial plane of a union), and its
/// normal is another sheet's.
CurvatureEstimate estimateCurvature(Field::Sampler& sampler, const openvdb::Vec3d& p,
                                    const openvdb::Vec3d& n, double epsilon, double voxelLength,
                                    double rMax, double reach = 0.0, double minGradient = 0.0,
                                    bool valueTest = false);

/// The radius of the smallest feature the estimate @a e says the particle is on (voxels, at
/// most @a rMax): what the spacing must stay within for the triangulation to keep the topology
/// however coarse the scale (ParticleSettings::featureCap). When the weaker of the extreme
/// directional curvatures (kLow, kHigh, by magnitude) is at least @a ratio of the stronger, the
/// surface bends in every direction: a saddle (negative Gaussian curvature: the rims of holes
/// and handles, necks) or a cap (a droplet, a dent). Then it is the curvature radius r of the
/// most-turned probe, without e. Otherwise the surface is straight along some direction: a
/// crease (a cube's edge), a cylinder, or flat; that closes no hole and makes no component, and
/// the radius is rMax.
double featureRadius(const CurvatureEstimate& e, double ratio, double rMax);

/// An orthonormal tangent frame (u, v) for unit normal @a n (deterministic).
void tangentFrame(const openvdb::Vec3d& n, openvdb::Vec3d& u, openvdb::Vec3d& v);

} // namespace vpi::detail
