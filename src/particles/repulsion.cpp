#include "particles/repulsion.h"

#include <cmath>

namespace vpi::detail {

Repulsion computeRepulsion(std::uint32_t i, const openvdb::math::Vec3d* positions,
                           const double* sigma, const std::uint32_t* neighbors, int count,
                           double alpha)
{
    Repulsion out;
    const openvdb::math::Vec3d pi = positions[i];
    const double si2 = sigma[i] * sigma[i];
    const double invTwoSi2 = 0.5 / si2;
    double fx = 0.0, fy = 0.0, fz = 0.0, e = 0.0, de = 0.0;
    for (int k = 0; k < count; ++k) {
        const std::uint32_t j = neighbors[k];
        const double rx = pi[0] - positions[j][0];
        const double ry = pi[1] - positions[j][1];
        const double rz = pi[2] - positions[j][2];
        const double d2 = rx * rx + ry * ry + rz * rz;
        const double sj2 = sigma[j] * sigma[j];
        const double eij = alpha * std::exp(-d2 * invTwoSi2);
        const double eji = alpha * std::exp(-d2 * (0.5 / sj2));
        // sigma_i^2 (E_ij / sigma_i^2 + E_ji / sigma_j^2) = E_ij + (sigma_i/sigma_j)^2 E_ji
        const double w = eij + (si2 / sj2) * eji;
        fx += w * rx;
        fy += w * ry;
        fz += w * rz;
        e += eij;
        de += d2 * eij;
    }
    out.force = openvdb::math::Vec3d(fx, fy, fz);
    out.energy = e;
    out.dEnergy = de / (si2 * sigma[i]);
    return out;
}

} // namespace vpi::detail
