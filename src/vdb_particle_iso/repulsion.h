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
//
// computeRepulsion does it all for one particle. For a whole web the exponentials can be shared:
// the E_ji that i needs is the E_ij that j computes for its own neighbour i (the same expression
// on the same operands: |r_ji|^2 = |r_ij|^2 bit for bit), so repulsionEnergy (every particle,
// keeping its terms E_ij) then repulsionForce (every particle, reading j's term where i is in j's
// list) give the same bits as computeRepulsion, with about half the exponentials.
#pragma once

#include <openvdb/math/Vec3.h>

#include <cstdint>

namespace vpi {

struct Repulsion
{
    openvdb::math::Vec3d force{0.0};   ///< P_i
    double energy = 0.0;               ///< E_i
    double dEnergy = 0.0;              ///< dE_i / dsigma_i (world units^-1)
};

Repulsion computeRepulsion(std::uint32_t i, const openvdb::math::Vec3d* positions,
                           const double* sigma, const std::uint32_t* neighbors, int count,
                           double alpha);

/// The terms E_ij of every particle's neighbours: particle j's list is ids[j * stride, + count[j])
/// and its terms terms[j * stride, + count[j]) (as repulsionEnergy wrote them); stride is a
/// multiple of 4 (whole rows are read four entries at a time).
struct RepulsionTerms
{
    const std::uint32_t* ids;
    const std::uint8_t* count;
    const double* terms;
    int stride;
};

/// E_i and dE_i/dsigma_i of particle i (force left 0); @a terms[k] = E_ij of its k-th neighbour.
Repulsion repulsionEnergy(std::uint32_t i, const openvdb::math::Vec3d* positions,
                          const double* sigma, const std::uint32_t* neighbors, int count,
                          double alpha, double* terms);

/// P_i from i's own terms (@a web.terms of i) and, for each neighbour j that has i in its list,
/// j's term for i; for the others E_ji is computed. The same bits as computeRepulsion.
openvdb::math::Vec3d repulsionForce(std::uint32_t i, const openvdb::math::Vec3d* positions,
                                    const double* sigma, double alpha, const RepulsionTerms& web);

} // namespace vpi
