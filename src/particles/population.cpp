#include "particles/population.h"

#include "vdb_particle_iso/geometry.h"

#include "particles/curvature.h"

#include <algorithm>
#include <cmath>

namespace vpi::detail {

double adaptRadius(double sigma, double energy, double dEdSigma, const ParticleSettings& s,
                   double sigmaMax)
{
    const double eHat = s.desiredEnergy * s.alpha;
    const double rate = -s.rho * (energy - eHat) / (dEdSigma + s.beta);   // W&H eq. 10
    const double next = sigma + s.radiusStep * rate;
    const double lowest = 0.05 * s.minDesiredRadius;
    return std::clamp(next, lowest, std::max(lowest, sigmaMax));
}

double relaxDesiredRadius(double sigmaHat, double target, double minimum, double dt)
{
    const double next = sigmaHat + dt * -(sigmaHat - target);   // Euler, paper section 4
    // "If the update would make the desired repulsion radius too small, the update is not done":
    // a step that shrinks it below the minimum. A step that grows it is always done, so a
    // sigma-hat that starts below the minimum (initialRadius < minDesiredRadius) is not frozen.
    return next < minimum && next < sigmaHat ? sigmaHat : next;
}

namespace {
inline std::uint64_t splitmix(std::uint64_t x)
{
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}
} // namespace

double unitHash(std::uint64_t id, std::uint64_t iteration, std::uint64_t salt)
{
    const std::uint64_t h = splitmix(splitmix(splitmix(id) ^ iteration) ^ salt);
    return double(h >> 11) * (1.0 / 9007199254740992.0);
}

Fate decideFate(std::uint64_t id, std::uint64_t iteration, bool nearEq, double sigma,
                double sigmaHat, double energy, const ParticleSettings& s)
{
    if (!nearEq) return Fate::Live;
    if (sigma > sigmaHat) {
        return energy > s.nu * s.desiredEnergy * s.alpha ? Fate::Split : Fate::Live;
    }
    const double limit = s.delta * sigmaHat;
    if (sigma < limit) {
        const double p = 1.0 - sigma / limit;
        if (deathDraw(id, iteration) < p) return Fate::Die;
    }
    return Fate::Live;
}

double deathDraw(std::uint64_t id, std::uint64_t iteration) { return unitHash(id, iteration, 1); }

bool winsDeathRound(std::uint32_t i, const std::uint32_t* neighbors, int count,
                    const std::uint8_t* candidate, const double* draws)
{
    for (int k = 0; k < count; ++k) {
        const std::uint32_t j = neighbors[k];
        if (!candidate[j]) continue;
        if (draws[j] < draws[i] || (draws[j] == draws[i] && j < i)) return false;
    }
    return true;
}

openvdb::math::Vec3d fissionDirection(std::uint64_t id, std::uint64_t iteration,
                                      const openvdb::math::Vec3d& normal)
{
    openvdb::math::Vec3d u, v;
    tangentFrame(normal, u, v);
    const double a = 2.0 * kPi * unitHash(id, iteration, 2);
    return u * std::cos(a) + v * std::sin(a);
}

} // namespace vpi::detail
