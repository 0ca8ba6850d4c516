// ParticleSettings::validate: nonsense values are refused with a message naming the option.
#include "vdb_particle_iso/particle_settings.h"

#include "samples/samples.h"
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/field.h"

#include <gtest/gtest.h>

#include <string>

namespace {

std::string refusal(const vpi::ParticleSettings& s, const vpi::Field* field = nullptr)
{
    try {
        if (field) s.validate(*field); else s.validate();
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidSetting);
        return e.what();
    }
    return "";
}

TEST(ParticleSettings, DefaultsAreValid)
{
    EXPECT_EQ(refusal(vpi::ParticleSettings{}), "");
}

TEST(ParticleSettings, RefusesZeroOrNegativeScale)
{
    vpi::ParticleSettings s;
    s.scale = 0.0;
    EXPECT_EQ(refusal(s), "ParticleSettings::scale must be a positive number, not 0");
    s.scale = -1.0;
    EXPECT_EQ(refusal(s), "ParticleSettings::scale must be a positive number, not -1");
    s.scale = std::nan("");
    EXPECT_EQ(refusal(s).rfind("ParticleSettings::scale must be a positive number", 0), 0u);
}

TEST(ParticleSettings, RefusesNegativeAlpha)
{
    vpi::ParticleSettings s;
    s.alpha = -0.5;
    const std::string msg = refusal(s);
    EXPECT_EQ(msg, "ParticleSettings::alpha must be a positive number, not -0.5");
}

TEST(ParticleSettings, RefusesEpsilonLargerThanTheVolume)
{
    vpi::initialize();
    const vpi::Volume vol = vpi::makeVolume(vpi::samples::sphere(5.0), "sphere");
    const vpi::Field field(vol, 0.0);
    vpi::ParticleSettings s;
    EXPECT_EQ(refusal(s, &field), "");
    s.epsilon = 1000.0;
    const std::string msg = refusal(s, &field);
    EXPECT_EQ(msg.rfind("ParticleSettings::epsilon, the curvature probe distance", 0), 0u) << msg;
    EXPECT_NE(msg.find("larger than the volume"), std::string::npos) << msg;
}

TEST(ParticleSettings, RefusesOtherNonsense)
{
    vpi::ParticleSettings s;
    s.delta = 1.5;
    EXPECT_NE(refusal(s).find("delta"), std::string::npos);
    s = {};
    s.maxRadiusRatio = 0.9;
    EXPECT_NE(refusal(s).find("maxRadiusRatio"), std::string::npos);
    s = {};
    s.threads = -2;
    EXPECT_EQ(refusal(s), "ParticleSettings::threads must be zero (automatic) or positive, not -2");
    s = {};
    s.tolerance = 0.0;
    EXPECT_NE(refusal(s).find("tolerance"), std::string::npos);
    for (double deadline : {0.0, 1.5}) {
        s = {};
        s.populationDeadline = deadline;
        EXPECT_NE(refusal(s).find("populationDeadline"), std::string::npos) << deadline;
    }
}

} // namespace
