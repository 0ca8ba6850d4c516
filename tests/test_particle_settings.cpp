// ParticleSettings::validate: nonsense values are refused with a message naming the option.
#include "vdb_particle_iso/particle_settings.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/samples.h"

#include <gtest/gtest.h>

#include <string>

namespace {

std::string refusal(const vpi::ParticleSettings& s, const vpi::Field* field = nullptr)
{
    try {
        if (field) s.validate(*field); else s.validate();
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::Settings);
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
    EXPECT_NE(refusal(s).find("--scale"), std::string::npos) << refusal(s);
    s.scale = -1.0;
    EXPECT_NE(refusal(s).find("--scale"), std::string::npos);
    s.scale = std::nan("");
    EXPECT_NE(refusal(s).find("--scale"), std::string::npos);
}

TEST(ParticleSettings, RefusesNegativeAlpha)
{
    vpi::ParticleSettings s;
    s.alpha = -0.5;
    const std::string msg = refusal(s);
    EXPECT_NE(msg.find("--alpha"), std::string::npos) << msg;
    EXPECT_NE(msg.find("-0.5"), std::string::npos) << msg;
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
    EXPECT_NE(msg.find("--epsilon"), std::string::npos) << msg;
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
    EXPECT_NE(refusal(s).find("--threads"), std::string::npos);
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
