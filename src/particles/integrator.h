// integrator.h — moving one particle (paper, section 5).
//
// Velocity (the paper's modification of Witkin & Heckbert's eq. 6):
//   p_dot = P - ((F_x . P + phi F) / (F_x . F_x)) F_x
// with the repulsion P frozen for the step (all forces are computed before any velocity) and
// F, F_x re-sampled at every stage. The step is one accepted step of the embedded Cash-Karp
// Runge-Kutta 4(5) pair (Numerical Recipes 16.2, the paper's reference [5]) with the particle's
// own step size: rejected when the 4th/5th order difference exceeds the tolerance, when a stage
// leaves the domain, or when it would move the particle more than maxDisplacement; the next
// step size follows the usual 0.9 (tol/err)^(1/5) rule, at most stepLimit. The field is sampled
// at the start position once per call (not once per trial): F and F_x there do not depend on h.
//
// Boundary (a field whose domain ends at the data's edge, field.h): before a stage position is
// used, every index-space axis along which the velocity would carry the particle out of the
// domain within the trial step is blocked (paper, section 5): that component of P and of F_x is
// removed and the velocity equation is evaluated again in the remaining axes, so the particle
// slides along the face and still converges to F = 0 there (blocking after the projection left
// it off the surface by ~|P| / phi); when F_x lies in the blocked axes only, the components are
// just zeroed (and so they are for maps that are not axis-aligned: rotations, shears). The
// particle is flagged as on the boundary. A field without an edge has no boundary (the whole
// space is in the domain).
// Units: world positions; the time unit is the velocity equation's.
#pragma once

#include "vdb_particle_iso/field.h"

namespace vpi::detail {

/// The velocity equation above; returns 0 where the gradient vanishes. Inline: the Cash-Karp
/// step evaluates it at every stage.
inline openvdb::Vec3d surfaceVelocity(const openvdb::Vec3d& P, double F, const openvdb::Vec3d& g,
                                      double phi)
{
    const double g2 = g.dot(g);
    if (!(g2 > 0.0)) return openvdb::Vec3d(0.0);
    return P - g * ((g.dot(P) + phi * F) / g2);
}

struct StepRequest
{
    openvdb::Vec3d position{0.0};   ///< world, in the domain
    openvdb::Vec3d force{0.0};      ///< P, frozen for the step
    double phi = 1.0;               ///< feedback coefficient phi(t)
    double step = 0.1;              ///< trial step size
    double stepLimit = 1.0;         ///< largest step size
    double tolerance = 1e-3;        ///< world units
    double maxDisplacement = 1.0;   ///< world units
    int maxTries = 12;
    /// Optional: F and grad F at @a position exactly as a successful Field::Sampler::sample
    /// returns them there (e.g. kept from the particle's previous step). When set, the step
    /// does not sample the start position again; the result is the same either way.
    bool startKnown = false;
    double startF = 0.0;
    openvdb::Vec3d startGradient{0.0};
};

struct StepResult
{
    openvdb::Vec3d position{0.0};   ///< new position (unchanged if no step was accepted)
    double F = 0.0;                 ///< F at the new position
    openvdb::Vec3d gradient{0.0};   ///< grad F at the new position
    double stepUsed = 0.0;          ///< accepted step size (0 when none)
    double nextStep = 0.0;          ///< step size to try next time
    double speed = 0.0;             ///< |displacement| / stepUsed
    int rejected = 0;               ///< rejected trials
    bool accepted = false;
    bool onBoundary = false;        ///< a velocity component was zeroed at the domain's edge
    bool valid = true;              ///< false when the start position itself is unusable
};

StepResult cashKarpStep(Field::Sampler& sampler, const StepRequest& request);

} // namespace vpi::detail
