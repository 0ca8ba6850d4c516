#include "particles/curvature.h"

#include "vdb_particle_iso/geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace vpi::detail {

using openvdb::Vec3d;

CurvatureEstimate curvatureFromAngle(double theta, double epsilon, double rMax)
{
    CurvatureEstimate out;
    const double halfPi = 0.5 * kPi;
    out.theta = std::clamp(theta, 0.0, halfPi);
    const double t = std::abs(std::tan(out.theta));
    // epsilon / |tan theta|, capped at rMax (also covers theta = 0 and theta = pi/2)
    const double flat = (t * rMax > epsilon) ? epsilon / t : rMax;
    out.r = (out.theta >= halfPi ? 0.0 : flat) + kE;
    out.c = std::log(out.r) - 1.0;
    return out;
}

void tangentFrame(const Vec3d& n, Vec3d& u, Vec3d& v)
{
    // The axis least aligned with n, crossed with n.
    const Vec3d a = std::abs(n[0]) <= std::abs(n[1]) && std::abs(n[0]) <= std::abs(n[2]) ? Vec3d(1, 0, 0)
                  : std::abs(n[1]) <= std::abs(n[2]) ? Vec3d(0, 1, 0) : Vec3d(0, 0, 1);
    u = n.cross(a);
    u.normalize();
    v = n.cross(u);
}

namespace {

/// True when a probe's change of value, @a change = F(q) - F(p), is what the turn of its normal
/// explains. Along a tangent the slope starts at 0; @a trapezoid = h/2 times the slope at q
/// (both in F's units). An arc of a circle at any distance changes by 1 to 2 trapezoids, a
/// crease (the slope jumping on the way) by 0 to 2. A change of the other sign, or of more than
/// two, means that the slope fell on the way: the path crossed a kink such as the medial plane
/// of a union, past which the normal is the other sheet's. @a unit: a disagreement under a
/// twentieth of a voxel (in F's units) is within the interpolation's error.
bool oneSheet(double change, double trapezoid, double unit)
{
    if (std::abs(change - trapezoid) <= 0.05 * unit) return true;
    return change * trapezoid >= 0.0 && std::abs(change) <= 2.0 * std::abs(trapezoid);
}

} // namespace

CurvatureEstimate estimateCurvature(Field::Sampler& sampler, const Vec3d& p, const Vec3d& n,
                                    double epsilon, double voxelLength, double rMax, double reach,
                                    double minGradient, bool valueTest)
{
    Vec3d u, v;
    tangentFrame(n, u, v);
    const double s = kSqrtHalf;
    const Vec3d dirs[4] = {u, v, (u + v) * s, (u - v) * s};
    const double start = std::max(epsilon, reach);
    // The probe that turned most per unit distance (tan theta / distance: the inverse of the
    // radius it gives), with its angle and distance; and the extreme directional curvatures.
    double worst = 0.0, worstCos = 1.0, distance = start;
    double kLow = std::numeric_limits<double>::infinity(), kHigh = -kLow;
    const bool far = start > epsilon;
    const double minLength = far ? minGradient : 0.0;
    double F0 = 0.0;
    const bool compareValues = valueTest && far && sampler.value(p, F0);
    for (const Vec3d& d : dirs) {
        for (double sign : {1.0, -1.0}) {
            // From the reach inwards, halving, down to epsilon: the first usable probe counts.
            for (double h = start;; h *= 0.5) {
                const Vec3d q = p + d * (sign * h * voxelLength);
                Vec3d g;
                double F = 0.0;
                double dot = 0.0, tilt = 0.0;   // cosine of the turn; its sine towards the probe
                if (compareValues ? sampler.sample(q, F, g) : sampler.gradient(q, g)) {
                    const double len = g.length();
                    if (len > minLength &&
                        (!compareValues || oneSheet(F - F0, 0.5 * h * voxelLength * sign * d.dot(g),
                                                    len * voxelLength))) {
                        dot = n.dot(g) / len;
                        tilt = sign * d.dot(g) / len;
                    }
                }
                // A probe off the domain or the band, with too short a gradient, whose normal
                // is turned by more than 90 degrees (another sheet, the web's test, or this one
                // past a fold) or whose value its normal does not explain (oneSheet) says nothing
                // about the curvature over that distance: try half of it.
                if (dot > 0.0) {
                    // tan of the turn, sin / cos, without the acos and tan of the angle.
                    const double c = std::min(dot, 1.0);
                    const double k = std::sqrt((1.0 - c) * (1.0 + c)) / (c * h);
                    if (k > worst) { worst = k; worstCos = c; distance = h; }
                    kLow = std::min(kLow, tilt / h);
                    kHigh = std::max(kHigh, tilt / h);
                    break;
                }
                if (h * 0.5 < epsilon) break;
            }
        }
    }
    // n is the normalized gradient direction (either sign): compare with the same orientation.
    CurvatureEstimate out = curvatureFromAngle(std::acos(worstCos), distance, rMax);
    if (kLow <= kHigh) {   // at least one usable probe
        out.kLow = kLow;
        out.kHigh = kHigh;
    }
    return out;
}

double featureRadius(const CurvatureEstimate& e, double ratio, double rMax)
{
    // Both extremes count (a saddle, or a cap curved the same way all round) when the weaker is
    // at least the ratio of the stronger; otherwise the surface is straight along some
    // direction (a crease, a cylinder, flat): it closes no hole and makes no component.
    const double low = std::abs(e.kLow), high = std::abs(e.kHigh);
    if (!(high > 0.0 || low > 0.0) || std::min(low, high) < ratio * std::max(low, high))
        return rMax;
    return std::min(std::max(e.r - kE, 0.0), rMax);
}

} // namespace vpi::detail
