// geometry.h — the constants and triangle measures every stage shares: pi and e as named
// constants (standard C++17 has none) and the smallest angle of a triangle.
#pragma once

#include <openvdb/math/Vec3.h>

#include <algorithm>
#include <cmath>

namespace vpi {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kTwoPi = 2.0 * kPi;
inline constexpr double kE = 2.71828182845904523536;           ///< Euler's number
inline constexpr double kSqrtHalf = 0.70710678118654752440;    ///< 1 / sqrt(2)

/// Smallest interior angle of triangle (a, b, c), in radians: at each corner atan2(|u x v|, u.v)
/// of its two edges; 0 for a degenerate triangle.
inline double smallestAngle(const openvdb::math::Vec3d& a, const openvdb::math::Vec3d& b,
                            const openvdb::math::Vec3d& c)
{
    const openvdb::math::Vec3d p[3] = {a, b, c};
    double m = kPi;
    for (int k = 0; k < 3; ++k) {
        const openvdb::math::Vec3d u = p[(k + 1) % 3] - p[k], v = p[(k + 2) % 3] - p[k];
        const double angle = std::atan2(u.cross(v).length(), u.dot(v));
        if (angle < m) m = angle;
    }
    return m;
}

/// True when the smallest angle of triangle (a, b, c) has a sine of at least sqrt(@a sin2):
/// that sine is twice the area, |@a cross| with cross = (b - a) x (c - a), over the product of
/// the two longest sides. A cheap pre-check before smallestAngle's three atan2; false for a
/// degenerate triangle.
inline bool smallestAngleSineAtLeast(const openvdb::math::Vec3d& a, const openvdb::math::Vec3d& b,
                                     const openvdb::math::Vec3d& c,
                                     const openvdb::math::Vec3d& cross, double sin2)
{
    const double la = (b - c).lengthSqr(), lb = (c - a).lengthSqr(), lc = (a - b).lengthSqr();
    const double longest2 = std::max({la * lb, lb * lc, lc * la});   // the two longest sides
    return longest2 > 0.0 && cross.lengthSqr() >= sin2 * longest2;
}

} // namespace vpi
