#include "vdb_particle_iso/particle_settings.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/field.h"

#include <cmath>
#include <sstream>

namespace vpi {

namespace {

/// "ParticleSettings::MEMBER WHY, not VALUE".
[[noreturn]] void refuse(const char* member, double value, const char* why)
{
    std::ostringstream os;
    os << "ParticleSettings::" << member << " " << why << ", not " << value;
    throw Error(Error::Kind::InvalidSetting, os.str());
}

void positive(const char* member, double value)
{
    if (!std::isfinite(value) || value <= 0.0) refuse(member, value, "must be a positive number");
}

void nonNegative(const char* member, double value)
{
    if (!std::isfinite(value) || value < 0.0) refuse(member, value, "must be zero or positive");
}

} // namespace

void ParticleSettings::validate() const
{
    positive("scale", scale);
    nonNegative("maxError", maxError);
    positive("alpha", alpha);
    positive("epsilon", epsilon);
    nonNegative("probeReach", probeReach);
    nonNegative("featureCap", featureCap);
    nonNegative("bendRatio", bendRatio);
    positive("webRange", webRange);
    if (webRange < 2.0) refuse("webRange", webRange, "must be at least 2 (the paper's range)");
    positive("minDesiredRadius", minDesiredRadius);
    positive("initialRadius", initialRadius);
    nonNegative("settleSpacing", settleSpacing);
    positive("radiusStep", radiusStep);
    if (radiusStep > 1.0) refuse("radiusStep", radiusStep, "must be at most 1 (an Euler step)");
    positive("rho", rho);
    positive("beta", beta);
    positive("desiredEnergy", desiredEnergy);
    positive("gamma", gamma);
    positive("delta", delta);
    nonNegative("nu", nu);
    if (delta >= 1.0) refuse("delta", delta, "must be below 1");
    if (!(maxRadiusRatio >= 1.0)) refuse("maxRadiusRatio", maxRadiusRatio, "must be at least 1");
    nonNegative("phiStart", phiStart);
    nonNegative("phiIncrement", phiIncrement);
    if (phiStart + phiIncrement <= 0.0)
        refuse("phiIncrement", phiIncrement, "must make phiStart + phiIncrement positive");
    positive("tolerance", tolerance);
    positive("initialStep", initialStep);
    positive("maxStep", maxStep);
    positive("stability", stability);
    positive("maxMove", maxMove);
    positive("positionTolerance", positionTolerance);
    nonNegative("populationTolerance", populationTolerance);
    positive("radiusTolerance", radiusTolerance);
    if (targetSmoothing < 0) refuse("targetSmoothing", targetSmoothing, "must be at least 0");
    if (populationSettle < 0) refuse("populationSettle", populationSettle, "must be at least 0");
    if (!(populationDeadline > 0.0 && populationDeadline <= 1.0))
        refuse("populationDeadline", populationDeadline, "must be in (0, 1]");
    if (quietIterations < 1) refuse("quietIterations", quietIterations, "must be at least 1");
    if (maxIterations < 0) refuse("maxIterations", maxIterations, "must be zero or positive");
    if (!(binCapFactor >= 1.0)) refuse("binCapFactor", binCapFactor, "must be at least 1");
    if (threads < 0) refuse("threads", threads, "must be zero (automatic) or positive");
}

void ParticleSettings::validate(const Field& field) const
{
    validate();
    const openvdb::BBoxd box = field.worldBounds();
    const openvdb::Vec3d ext = box.extents();
    const double extentVoxels = std::max({ext[0], ext[1], ext[2]}) / field.voxelLength();
    if (epsilon > extentVoxels) {
        std::ostringstream os;
        os << "ParticleSettings::epsilon, the curvature probe distance (" << epsilon
           << " voxels), is larger than the volume (" << extentVoxels << " voxels across)";
        throw Error(Error::Kind::InvalidSetting, os.str());
    }
}

} // namespace vpi
