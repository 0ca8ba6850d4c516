// repulsion.h — the repulsive force and energy of one particle (paper, section 3; Witkin &
// Heckbert 1994, eqs. 8-9).
//
//   E_ij = alpha exp(-|r_ij|^2 / (2 sigma_i^2))                         (W&H eq. 8)
//   P_i  = sigma_i^2 sum_j ( r_ij / sigma_i^2 E_ij + r_ij / sigma_j^2 E_ji )   (W&H eq. 9)
//   E_i  = sum_j E_ij,   dE_i/dsigma_i = sum_j |r_ij|^2 / sigma_i^3 E_ij   (for W&H eq. 10)
//
// r_ij = p_i - p_j (pointing away from j, so P pushes i away). The sums run over particle i's
// neighbor list only. Positions and radii in world units; P in world units per unit time;
// dE/dsigma per world unit. Reads the other particles' state only.
#pragma once

#include <openvdb/math/Vec3.h>

#include <cstdint>

namespace vpi::detail {

struct Repulsion
{
    openvdb::math::Vec3d force{0.0};   ///< P_i
    double energy = 0.0;               ///< E_i
    double dEnergy = 0.0;              ///< dE_i / dsigma_i (world units^-1)
};

Repulsion computeRepulsion(std::uint32_t i, const openvdb::math::Vec3d* positions,
                           const double* sigma, const std::uint32_t* neighbors, int count,
                           double alpha);

} // namespace vpi::detail
