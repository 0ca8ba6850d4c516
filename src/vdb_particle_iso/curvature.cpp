#include "vdb_particle_iso/curvature.h"

#include <algorithm>
#include <cmath>

namespace vpi {

using openvdb::Vec3d;

CurvatureEstimate curvatureFromAngle(double theta, double epsilon, double rMax)
{
    CurvatureEstimate out;
    const double halfPi = 0.5 * M_PI;
    out.theta = std::clamp(theta, 0.0, halfPi);
    const double t = std::abs(std::tan(out.theta));
    // epsilon / |tan theta|, capped at rMax (also covers theta = 0 and theta = pi/2)
    const double flat = (t * rMax > epsilon) ? epsilon / t : rMax;
    out.r = (out.theta >= halfPi ? 0.0 : flat) + M_E;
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

CurvatureEstimate estimateCurvature(Field::Sampler& sampler, const Vec3d& p, const Vec3d& n,
                                    double epsilon, double voxelLength, double rMax)
{
    Vec3d u, v;
    tangentFrame(n, u, v);
    const double h = epsilon * voxelLength;
    const double s = M_SQRT1_2;
    const Vec3d dirs[4] = {u, v, (u + v) * s, (u - v) * s};
    double minDot = 1.0;
    for (const Vec3d& d : dirs) {
        for (double sign : {1.0, -1.0}) {
            Vec3d g;
            if (!sampler.gradient(p + d * (sign * h), g)) continue;
            const double len = g.length();
            if (!(len > 0.0)) continue;
            const double dot = n.dot(g) / len;
            // A probe whose normal is turned by more than 90 degrees is on another sheet (the web
            // uses the same test): it says nothing about this sheet's curvature.
            if (dot <= 0.0) continue;
            minDot = std::min(minDot, dot);
        }
    }
    // n is the normalized gradient direction (either sign): compare with the same orientation.
    return curvatureFromAngle(std::acos(std::clamp(minDot, -1.0, 1.0)), epsilon, rMax);
}

} // namespace vpi
