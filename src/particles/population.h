// population.h — radii, splitting and dying (paper, section 4; Witkin & Heckbert 1994, sec. 6).
//
// Each particle has a repulsion radius sigma, adapted so that its energy approaches the desired
// energy E-hat (W&H eq. 10), and a desired radius sigma-hat that relaxes toward its curvature c
// (paper, section 4). Near equilibrium (W&H: |p_dot| < gamma sigma) a particle whose sigma
// exceeds sigma-hat splits (paper, section 4; W&H's fission test with sigma_max = sigma-hat),
// and one whose sigma is below delta * sigma-hat dies with probability 1 - sigma/(delta
// sigma-hat) (W&H's death test). The "random" draw is a hash of the particle's stable id and
// the iteration number: the same on every run and thread count.
//
// Deaths are thinned so that no two web neighbors die in the same iteration: a death candidate
// dies only if its draw is the smallest among the candidates of its list (a deterministic,
// order-free local-minimum rule). Without it, a crowded region whose sigma-hat grows kills most
// of its particles at once and has to regrow by fission (the paper's early "large numbers of
// deaths"), which costs many iterations.
//
// Fission also needs W&H's energy test E > nu E-hat: a particle whose sigma is still growing
// through sigma-hat because it has (almost) no energy yet — typically a lone particle next to a
// region of larger particles — must not split, or it splits and its children die over and over.
// Units: the functions below take sigma in voxels (so rho and beta are grid independent).
#pragma once

#include "vdb_particle_iso/particle_settings.h"

#include <openvdb/math/Vec3.h>

#include <cstdint>

namespace vpi::detail {

/// W&H eq. 10, one Euler step of radiusStep:
/// sigma += dt * -rho (E - E_hat) / (dE/dsigma + beta), E_hat = desiredEnergy * alpha.
/// @a sigma voxels, @a dEdSigma per voxel. The result is kept in [0.05 * minimum, sigmaMax].
double adaptRadius(double sigma, double energy, double dEdSigma, const ParticleSettings& s,
                   double sigmaMax);

/// Paper, section 4: sigma-hat += dt * -(sigma-hat - target), skipped when the step shrinks it
/// to below @a minimum (a growing step is always taken). All in the same units.
double relaxDesiredRadius(double sigmaHat, double target, double minimum, double dt);

enum class Fate : std::uint8_t { Live, Split, Die };

/// The birth/death decision of one particle from its own state.
Fate decideFate(std::uint64_t id, std::uint64_t iteration, bool nearEquilibrium, double sigma,
                double sigmaHat, double energy, const ParticleSettings& s);

/// The draw of particle @a id at @a iteration used by the death test.
double deathDraw(std::uint64_t id, std::uint64_t iteration);

/// True when death candidate @a i (draw @a draws[i]) has the smallest draw (ties: smaller index)
/// among the candidates in its neighbor list.
bool winsDeathRound(std::uint32_t i, const std::uint32_t* neighbors, int count,
                    const std::uint8_t* candidate, const double* draws);

/// W&H: near equilibrium when |p_dot| < gamma sigma.
inline bool nearEquilibrium(double speed, double sigma, const ParticleSettings& s)
{
    return speed < s.gamma * sigma;
}

/// A deterministic uniform number in [0, 1) from (id, iteration) (splitmix64 of both).
double unitHash(std::uint64_t id, std::uint64_t iteration, std::uint64_t salt = 0);

/// The tangent direction (unit, orthogonal to @a normal) along which a splitting particle places
/// its child, chosen from the hash of (id, iteration).
openvdb::math::Vec3d fissionDirection(std::uint64_t id, std::uint64_t iteration,
                                      const openvdb::math::Vec3d& normal);

} // namespace vpi::detail
