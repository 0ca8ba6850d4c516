// geometry.h — the constants and triangle measures every stage shares: pi and e as named
// constants (standard C++17 has none) and the smallest angle of a triangle.
#pragma once

#include <openvdb/math/Vec3.h>

#include <algorithm>
#include <cmath>
#include <utility>

namespace vpi {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kTwoPi = 2.0 * kPi;
inline constexpr double kE = 2.71828182845904523536;           ///< Euler's number
inline constexpr double kSqrtHalf = 0.70710678118654752440;    ///< 1 / sqrt(2)

/// The smallest angle of triangle (a, b, c) as the pair (|s1| |s2| sin, |s1| |s2| cos) of the
/// two sides s1, s2 at it; {0, 1} for a degenerate triangle.
inline std::pair<double, double> smallestAngleSinCos(const openvdb::math::Vec3d& a,
                                                     const openvdb::math::Vec3d& b,
                                                     const openvdb::math::Vec3d& c)
{
    const double la = (b - c).lengthSqr(), lb = (c - a).lengthSqr(), lc = (a - b).lengthSqr();
    const double area2 = (b - a).cross(c - a).length();   // twice the area
    if (!(area2 > 0.0)) return {0.0, 1.0};
    // At the corner opposite side s0: |s1||s2| sin = 2 area, |s1||s2| cos = (s1^2 + s2^2 -
    // s0^2) / 2. atan2(area2, x) falls as x grows, so the smallest angle has the largest x (it
    // is opposite the shortest side).
    return {area2, std::max({lb + lc - la, lc + la - lb, la + lb - lc}) * 0.5};
}

/// Smallest interior angle of triangle (a, b, c), in radians; 0 for a degenerate triangle.
inline double smallestAngle(const openvdb::math::Vec3d& a, const openvdb::math::Vec3d& b,
                            const openvdb::math::Vec3d& c)
{
    const auto [s, x] = smallestAngleSinCos(a, b, c);
    return std::atan2(s, x);
}

/// tan of the smallest angle of triangle (a, b, c), at most tan 60 degrees; 0 for a degenerate
/// triangle. It orders triangles as smallestAngle does, without the atan2.
inline double smallestAngleTan(const openvdb::math::Vec3d& a, const openvdb::math::Vec3d& b,
                               const openvdb::math::Vec3d& c)
{
    const auto [s, x] = smallestAngleSinCos(a, b, c);
    // The smallest angle is at most 60 degrees, so x >= |s1||s2| / 2 > 0.
    return x > 0.0 ? s / x : 0.0;
}

/// tan(30 degrees): smallestAngleTan at the paper's 30-degree quality mark.
inline constexpr double kTan30 = 0.57735026918962576451;

/// True when the smallest angle of triangle (a, b, c) has a sine of at least sqrt(@a sin2):
/// that sine is twice the area, |@a cross| with cross = (b - a) x (c - a), over the product of
/// the two longest sides. A cheap pre-check before smallestAngle's atan2; false for a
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
