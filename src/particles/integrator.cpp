#include "particles/integrator.h"

#include <algorithm>
#include <cmath>

namespace vpi::detail {

using openvdb::Vec3d;

namespace {

// Cash-Karp coefficients (Numerical Recipes, 2nd ed., eq. 16.2.6 and table).
constexpr double a21 = 1.0 / 5.0;
constexpr double a31 = 3.0 / 40.0, a32 = 9.0 / 40.0;
constexpr double a41 = 3.0 / 10.0, a42 = -9.0 / 10.0, a43 = 6.0 / 5.0;
constexpr double a51 = -11.0 / 54.0, a52 = 5.0 / 2.0, a53 = -70.0 / 27.0, a54 = 35.0 / 27.0;
constexpr double a61 = 1631.0 / 55296.0, a62 = 175.0 / 512.0, a63 = 575.0 / 13824.0,
                 a64 = 44275.0 / 110592.0, a65 = 253.0 / 4096.0;
constexpr double b1 = 37.0 / 378.0, b3 = 250.0 / 621.0, b4 = 125.0 / 594.0, b6 = 512.0 / 1771.0;
constexpr double d1 = 2825.0 / 27648.0, d3 = 18575.0 / 48384.0, d4 = 13525.0 / 55296.0,
                 d5 = 277.0 / 14336.0, d6 = 1.0 / 4.0;

struct Evaluator
{
    Field::Sampler& sampler;
    const StepRequest& req;
    bool edge;   // the field's domain has an edge (field.h, Domain)
    bool zeroed = false;

    /// Velocity at x for a trial step h; false when x is outside the domain.
    bool operator()(const Vec3d& x, double h, Vec3d& v)
    {
        double F;
        Vec3d g;
        if (!sampler.sample(x, F, g)) return false;
        velocity(x, F, g, h, v);
        return true;
    }

    /// Velocity at x from F and grad F there.
    void velocity(const Vec3d& x, double F, const Vec3d& g, double h, Vec3d& v)
    {
        v = surfaceVelocity(req.force, F, g, req.phi);
        if (edge) blockAtFaces(x, F, g, h, v);
    }

    /// @a v (the velocity at x) kept in the domain within the trial step h.
    void blockAtFaces(const Vec3d& x, double F, const Vec3d& g, double h, Vec3d& v)
    {
        // At a face of the domain the particle must move in the face plane. Block the axis
        // whose component leaves the domain (the one leaving by most first) and project P and
        // grad F into the remaining axes before the velocity equation, so the motion still
        // drives F to 0 (F_x' . v = -phi F). Zeroing the component after the projection left
        // the particles at a face off the surface by ~|P| / phi. When the gradient lies in the
        // blocked axes only, the components are just zeroed (clampToDomain).
        // This needs index axes = world axes; other maps (rotations, shears) keep the plain
        // zeroing of clampToDomain.
        if (!sampler.field().axisAligned()) {
            clampToDomain(x, h, v);
            return;
        }
        const auto& xf = sampler.field().transform();
        bool blocked[3] = {false, false, false};
        for (int round = 0; round < 3; ++round) {
            if (sampler.inDomain(x + v * h)) return;
            const Vec3d xi = xf.worldToIndex(x);
            const Vec3d di = xf.worldToIndex(x + v * h) - xi;
            int worst = -1;
            for (int a = 0; a < 3; ++a) {
                if (blocked[a] || di[a] == 0.0) continue;
                Vec3d probe = xi;
                probe[a] += di[a];
                if (!sampler.inDomain(xf.indexToWorld(probe)) &&
                    (worst < 0 || std::abs(di[a]) > std::abs(di[worst]))) worst = a;
            }
            if (worst < 0) break;
            blocked[worst] = true;
            zeroed = true;
            Vec3d P = req.force, gm = g;
            for (int a = 0; a < 3; ++a) if (blocked[a]) { P[a] = 0.0; gm[a] = 0.0; }
            if (!(gm.lengthSqr() > 1e-12 * g.lengthSqr())) break;
            v = surfaceVelocity(P, F, gm, req.phi);
        }
        clampToDomain(x, h, v);
    }

    /// Zero the index-space components of v that would leave the domain within h; returns 1
    /// for the axes left free, 0 for the blocked ones.
    Vec3d clampToDomain(const Vec3d& x, double h, Vec3d& v)
    {
        Vec3d free(1.0);
        if (sampler.inDomain(x + v * h)) return free;
        const auto& xf = sampler.field().transform();
        const Vec3d xi = xf.worldToIndex(x);
        Vec3d di = xf.worldToIndex(x + v * h) - xi;
        for (int a = 0; a < 3; ++a) {
            if (di[a] == 0.0) continue;
            Vec3d probe = xi;
            probe[a] += di[a];
            if (!sampler.inDomain(xf.indexToWorld(probe))) {
                di[a] = 0.0;
                free[a] = 0.0;
                zeroed = true;
            }
        }
        v = (xf.indexToWorld(xi + di) - x) * (1.0 / h);
        return free;
    }
};

} // namespace

StepResult cashKarpStep(Field::Sampler& sampler, const StepRequest& req)
{
    StepResult out;
    out.position = req.position;
    Evaluator eval{sampler, req, sampler.field().hasEdge()};
    const Vec3d p = req.position;
    double h = std::min(req.step, req.stepLimit);
    // F and grad F at the start: the same for every trial.
    double F0 = req.startF;
    Vec3d g0 = req.startGradient;
    bool startSampled = req.startKnown;
    for (int attempt = 0; attempt < req.maxTries; ++attempt, ++out.rejected) {
        eval.zeroed = false;
        Vec3d k1, k2, k3, k4, k5, k6;
        if (!startSampled) {
            if (!sampler.sample(p, F0, g0)) { out.valid = false; out.nextStep = h; return out; }
            startSampled = true;
        }
        eval.velocity(p, F0, g0, h, k1);
        if (!eval(p + h * (a21 * k1), h, k2) ||
            !eval(p + h * (a31 * k1 + a32 * k2), h, k3) ||
            !eval(p + h * (a41 * k1 + a42 * k2 + a43 * k3), h, k4) ||
            !eval(p + h * (a51 * k1 + a52 * k2 + a53 * k3 + a54 * k4), h, k5) ||
            !eval(p + h * (a61 * k1 + a62 * k2 + a63 * k3 + a64 * k4 + a65 * k5), h, k6)) {
            h *= 0.25;
            continue;
        }
        const Vec3d y5 = h * (b1 * k1 + b3 * k3 + b4 * k4 + b6 * k6);
        const Vec3d y4 = h * (d1 * k1 + d3 * k3 + d4 * k4 + d5 * k5 + d6 * k6);
        const double err = (y5 - y4).length();
        const double move = y5.length();
        if (move > req.maxDisplacement) {
            h *= 0.9 * req.maxDisplacement / move;
            continue;
        }
        if (err > req.tolerance) {
            h *= std::max(0.1, 0.9 * std::pow(req.tolerance / err, 0.25));
            continue;
        }
        const Vec3d next = p + y5;
        double F;
        Vec3d g;
        if (!sampler.sample(next, F, g)) {   // the 5th-order point itself left the domain
            h *= 0.5;
            continue;
        }
        out.position = next;
        out.F = F;
        out.gradient = g;
        out.stepUsed = h;
        out.speed = move / h;
        out.accepted = true;
        out.onBoundary = eval.zeroed;
        // 0.9 (tol/err)^(1/5), at most 5: from tol/err = (5/0.9)^5 = 5292 on the cap applies,
        // so above 6000 (pow's last bits aside) the pow need not be taken; near equilibrium the
        // error is tiny and that is most steps. The same result either way.
        const double ratio = err > 0.0 ? req.tolerance / err : 6001.0;
        const double grow = ratio > 6000.0 ? 5.0 : 0.9 * std::pow(ratio, 0.2);
        out.nextStep = std::min(req.stepLimit, h * std::clamp(grow, 0.2, 5.0));
        return out;
    }
    // No step accepted: stay, sample the current position, try smaller next time.
    double F = 0.0;
    Vec3d g(0.0);
    if (startSampled) { F = F0; g = g0; }
    else if (!sampler.sample(p, F, g)) out.valid = false;
    out.F = F;
    out.gradient = g;
    out.nextStep = h;
    out.onBoundary = eval.zeroed;
    return out;
}

} // namespace vpi::detail
