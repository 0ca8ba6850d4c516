// Frame patterns and frame lists (tools/frame_sequence.h) read as the conventions of Houdini,
// Nuke and printf say; the batch driver (tools/frame_batch.h) reports in frame order.
#include "frame_batch.h"
#include "frame_sequence.h"

#include "vdb_particle_iso/error.h"

#include "scratch_dir.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <fstream>
#include <mutex>

namespace {

using vpi::frames::Pattern;

/// The message of the Error (InvalidSetting) that @a body throws; "" when it throws none.
template<typename Body>
std::string settingError(Body&& body)
{
    try {
        body();
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidSetting) << e.what();
        return e.what();
    }
    return "";
}

TEST(FrameSequence, TokensOfEachConventionNameTheirFrames)
{
    EXPECT_EQ(Pattern("smoke.$F4.vdb", "input").name(7), "smoke.0007.vdb");
    EXPECT_EQ(Pattern("smoke.$F.vdb", "input").name(7), "smoke.7.vdb");
    EXPECT_EQ(Pattern("smoke.$F.vdb", "input").name(1234), "smoke.1234.vdb");
    EXPECT_EQ(Pattern("smoke.${F3}.vdb", "input").name(7), "smoke.007.vdb");
    EXPECT_EQ(Pattern("smoke.${F}.vdb", "input").name(7), "smoke.7.vdb");
    EXPECT_EQ(Pattern("smoke.####.vdb", "input").name(7), "smoke.0007.vdb");
    EXPECT_EQ(Pattern("smoke.#.vdb", "input").name(42), "smoke.42.vdb");
    EXPECT_EQ(Pattern("smoke.%04d.vdb", "input").name(7), "smoke.0007.vdb");
    EXPECT_EQ(Pattern("smoke.%d.vdb", "input").name(7), "smoke.7.vdb");
    EXPECT_EQ(Pattern("dir/$F4/x.vdb", "input").name(12), "dir/0012/x.vdb");
    // More digits than the padding, and negative frames as printf writes them (the sign counts).
    EXPECT_EQ(Pattern("s.####.vdb", "input").name(12345), "s.12345.vdb");
    EXPECT_EQ(Pattern("s.$F4.vdb", "input").name(-3), "s.-003.vdb");
    EXPECT_EQ(Pattern("s.$F.vdb", "input").name(-3), "s.-3.vdb");
    const Pattern p("a.%04d.ply", "-o");
    EXPECT_TRUE(p.hasToken());
    EXPECT_EQ(p.token(), "%04d");
    // No token: the name itself; a lone % or a space-padded %4d is no token.
    for (const char* plain : {"smoke.vdb", "50%.vdb", "a%4d.vdb", "cost$.vdb"}) {
        const Pattern q(plain, "input");
        EXPECT_FALSE(q.hasToken()) << plain;
        EXPECT_EQ(q.name(3), plain);
    }
}

TEST(FrameSequence, MatchTakesOnlyTheFramesOwnSpelling)
{
    const Pattern padded("s.####.vdb", "input");
    EXPECT_EQ(padded.match("s.0007.vdb"), 7);
    EXPECT_EQ(padded.match("s.12345.vdb"), 12345);
    EXPECT_EQ(padded.match("s.-003.vdb"), -3);
    EXPECT_FALSE(padded.match("s.7.vdb"));
    EXPECT_FALSE(padded.match("s.00007.vdb"));
    EXPECT_FALSE(padded.match("s.00a7.vdb"));
    EXPECT_FALSE(padded.match("t.0007.vdb"));
    const Pattern plain("s.$F.vdb", "input");
    EXPECT_EQ(plain.match("s.7.vdb"), 7);
    EXPECT_FALSE(plain.match("s.0007.vdb"));
    EXPECT_FALSE(plain.match("s..vdb"));
}

TEST(FrameSequence, TwoTokensOrAnotherHoudiniVariableAreRefusedNamingTheOption)
{
    EXPECT_EQ(settingError([] { Pattern("s.$F4.####.vdb", "-o"); }),
              "-o 's.$F4.####.vdb': more than one frame token ('$F4' and '####')");
    EXPECT_EQ(settingError([] { Pattern("s.%04d_%d.vdb", "input"); }),
              "input 's.%04d_%d.vdb': more than one frame token ('%04d' and '%d')");
    EXPECT_EQ(settingError([] { Pattern("s.$FF.vdb", "input"); }),
              "input 's.$FF.vdb': '$FF' is not a frame number (use $F or $F4)");
}

TEST(FrameSequence, FrameListsWithStepsRangesAndNegativeFrames)
{
    using vpi::frames::parseFrameList;
    EXPECT_EQ(parseFrameList("1-5"), (std::vector<int>{1, 2, 3, 4, 5}));
    EXPECT_EQ(parseFrameList("1-10x3"), (std::vector<int>{1, 4, 7, 10}));
    EXPECT_EQ(parseFrameList("1-9x4"), (std::vector<int>{1, 5, 9}));
    EXPECT_EQ(parseFrameList("1,5,10-12"), (std::vector<int>{1, 5, 10, 11, 12}));
    EXPECT_EQ(parseFrameList("12"), (std::vector<int>{12}));
    // Each frame once, in increasing order.
    EXPECT_EQ(parseFrameList("5,1-3,2"), (std::vector<int>{1, 2, 3, 5}));
    EXPECT_EQ(parseFrameList("-2-1"), (std::vector<int>{-2, -1, 0, 1}));
    EXPECT_EQ(parseFrameList("-10--8"), (std::vector<int>{-10, -9, -8}));
    EXPECT_EQ(parseFrameList("-4"), (std::vector<int>{-4}));
    EXPECT_EQ(parseFrameList("1-240").size(), 240u);
    EXPECT_EQ(parseFrameList("1-240x2").size(), 120u);
}

TEST(FrameSequence, MalformedFrameListsAreRefusedNamingTheOption)
{
    using vpi::frames::parseFrameList;
    const std::string forms = " (frame lists read 1-240, 1-240x2, 1,5,10-20)";
    EXPECT_EQ(settingError([] { parseFrameList("10-1"); }), "--frames '10-1': '10-1' runs backwards" + forms);
    EXPECT_EQ(settingError([] { parseFrameList("1-x"); }),
              "--frames '1-x': '1-x' is not a range of frame numbers" + forms);
    EXPECT_EQ(settingError([] { parseFrameList("0x0"); }),
              "--frames '0x0': '0x0': a step needs a range (FIRST-LASTxSTEP)" + forms);
    EXPECT_EQ(settingError([] { parseFrameList("1-10x0"); }),
              "--frames '1-10x0': '1-10x0': the step must be at least 1" + forms);
    EXPECT_EQ(settingError([] { parseFrameList("1-10xq"); }),
              "--frames '1-10xq': '1-10xq': the step is not a number" + forms);
    EXPECT_EQ(settingError([] { parseFrameList("1,,3"); }), "--frames '1,,3': an empty item" + forms);
    EXPECT_EQ(settingError([] { parseFrameList(""); }), "--frames '': no frame" + forms);
    EXPECT_EQ(settingError([] { parseFrameList("a"); }), "--frames 'a': 'a' is not a frame number" + forms);
    EXPECT_EQ(settingError([] { parseFrameList("1-99999999999"); }),
              "--frames '1-99999999999': '1-99999999999' is not a range of frame numbers" + forms);
    EXPECT_EQ(settingError([] { parseFrameList("1-2000000"); }),
              "--frames '1-2000000': more than 1000000 frames" + forms);
}

TEST(FrameSequence, ChunksAreRunsOfConsecutiveFramesAsEqualAsPossible)
{
    using vpi::frames::chunkSpan;
    using Span = std::pair<std::size_t, std::size_t>;
    // 12 in 4: three each; 10 in 4: 3, 3, 2, 2; each chunk starts where the last one ended.
    for (int k = 0; k < 4; ++k) EXPECT_EQ(chunkSpan(12, k, 4), Span(3 * std::size_t(k), 3 * std::size_t(k) + 3)) << k;
    EXPECT_EQ(chunkSpan(10, 0, 4), Span(0, 3));
    EXPECT_EQ(chunkSpan(10, 1, 4), Span(3, 6));
    EXPECT_EQ(chunkSpan(10, 2, 4), Span(6, 8));
    EXPECT_EQ(chunkSpan(10, 3, 4), Span(8, 10));
    EXPECT_EQ(chunkSpan(5, 0, 1), Span(0, 5));
    EXPECT_EQ(chunkSpan(4, 3, 4), Span(3, 4));
    // Every split covers every frame once, the lengths differing by at most one.
    for (std::size_t count = 1; count <= 40; ++count) {
        for (int n = 1; n <= int(count); ++n) {
            std::size_t next = 0, shortest = count, longest = 0;
            for (int k = 0; k < n; ++k) {
                const Span s = chunkSpan(count, k, n);
                EXPECT_EQ(s.first, next) << count << " in " << n << ", chunk " << k;
                next = s.second;
                shortest = std::min(shortest, s.second - s.first);
                longest = std::max(longest, s.second - s.first);
            }
            EXPECT_EQ(next, count) << count << " in " << n;
            EXPECT_LE(longest - shortest, 1u) << count << " in " << n;
        }
    }
    EXPECT_EQ(settingError([] { chunkSpan(3, 0, 4); }), "--chunks 4: more chunks than the 3 frames");
    EXPECT_EQ(settingError([] { chunkSpan(1, 1, 2); }), "--chunks 2: more chunks than the 1 frame");
}

TEST(FrameSequence, TheChunkComesFromTheOptionOrSlurmsArrayTaskId)
{
    using vpi::frames::chunkIndex;
    EXPECT_EQ(chunkIndex(2, 4, nullptr), 2);
    EXPECT_EQ(chunkIndex(0, 4, "3"), 0);   // --chunk wins over the environment
    EXPECT_EQ(chunkIndex(std::nullopt, 4, "3"), 3);
    EXPECT_EQ(chunkIndex(std::nullopt, 4, "0"), 0);
    EXPECT_EQ(chunkIndex(std::nullopt, 0, "3"), 0);   // no --chunks: not a chunk
    EXPECT_EQ(settingError([] { chunkIndex(1, 0, nullptr); }), "--chunk needs --chunks N, the number of chunks");
    EXPECT_EQ(settingError([] { chunkIndex(4, 4, nullptr); }), "--chunk 4: chunks are numbered 0 to 3 (--chunks 4)");
    EXPECT_EQ(settingError([] { chunkIndex(-1, 4, nullptr); }), "--chunk -1: chunks are numbered 0 to 3 (--chunks 4)");
    EXPECT_EQ(settingError([] { chunkIndex(std::nullopt, 4, nullptr); }),
              "--chunks 4 needs --chunk K (0 to 3) or SLURM_ARRAY_TASK_ID from a Slurm job array");
    EXPECT_EQ(settingError([] { chunkIndex(std::nullopt, 4, "4"); }),
              "SLURM_ARRAY_TASK_ID 4: chunks are numbered 0 to 3 (--chunks 4); submit with --array=0-3");
    EXPECT_EQ(settingError([] { chunkIndex(std::nullopt, 4, "1x"); }),
              "SLURM_ARRAY_TASK_ID '1x' is not a chunk number");
    EXPECT_EQ(settingError([] { chunkIndex(std::nullopt, 4, ""); }), "SLURM_ARRAY_TASK_ID '' is not a chunk number");
}

TEST(FrameSequence, GapsAreTakenAtTheSequencesStep)
{
    using vpi::frames::gaps;
    EXPECT_EQ(gaps({1, 2, 3, 6, 7}), (std::vector<int>{4, 5}));
    EXPECT_EQ(gaps({1, 3, 5, 9}), (std::vector<int>{7}));   // every other frame: step 2
    EXPECT_EQ(gaps({-2, 0, 4}), (std::vector<int>{2}));
    EXPECT_TRUE(gaps({4}).empty());
    EXPECT_TRUE(gaps({}).empty());
    EXPECT_EQ(vpi::frames::describeFrames({7, 9, 10, 11, 20}), "7, 9-11, 20");
    EXPECT_EQ(vpi::frames::describeFrames({-2, -1, 0, 3}), "-2-0, 3");
}

TEST(FrameSequence, FramesOnDiskMatchThePattern)
{
    vpi_test::ScratchDir scratch{"frames"};
    for (const char* name : {"s.0001.vdb", "s.0002.vdb", "s.0010.vdb", "s.12345.vdb", "s.7.vdb",
                             "s.0003.vdb.tmp", "t.0004.vdb"}) {
        std::ofstream(scratch.path(name)) << "x";
    }
    std::filesystem::create_directory(scratch.path("s.0005.vdb"));   // a folder is no frame
    EXPECT_EQ(Pattern(scratch.path("s.####.vdb"), "input").framesOnDisk(),
              (std::vector<int>{1, 2, 10, 12345}));
    EXPECT_EQ(Pattern(scratch.path("s.$F.vdb"), "input").framesOnDisk(), (std::vector<int>{7, 12345}));
    EXPECT_TRUE(Pattern(scratch.path("u.####.vdb"), "input").framesOnDisk().empty());
}

TEST(FrameSequence, OutputNamesInAFolderAndFramesOfPlainNames)
{
    using vpi::frames::frameOfName;
    using vpi::frames::inFolder;
    EXPECT_EQ(inFolder("meshes/", "cache/smoke.0001.vdb", ".obj"), "meshes/smoke.0001.obj");
    EXPECT_EQ(inFolder("meshes", "smoke.0001.vdb", ".stats.json"), "meshes/smoke.0001.stats.json");
    EXPECT_EQ(inFolder("m/", "noext", ".ply"), "m/noext.ply");
    EXPECT_EQ(frameOfName("cache/smoke.0012.vdb"), 12);
    EXPECT_EQ(frameOfName("v2/smoke_v3.0012.vdb"), 12);
    EXPECT_EQ(frameOfName("smoke.-004.vdb"), -4);
    EXPECT_EQ(frameOfName("frame-4.vdb"), 4);
    EXPECT_FALSE(frameOfName("d1/smoke.vdb"));
    EXPECT_TRUE(vpi::frames::isFolder("anything/"));
    EXPECT_TRUE(vpi::frames::isFolder("."));
    EXPECT_FALSE(vpi::frames::isFolder("mesh.obj"));
}

TEST(FrameBatch, OutcomesComeInFrameOrderAndFailFastStopsNewFrames)
{
    for (const int jobs : {1, 2, 3}) {
        std::vector<std::size_t> order;
        std::atomic<int> inFlight{0}, most{0};
        vpi::batch::Settings s;
        s.jobs = jobs;
        const int status = vpi::batch::runFrames(
            7, s,
            [&](std::size_t i) {
                const int n = ++inFlight;
                for (int m = most; n > m && !most.compare_exchange_weak(m, n);) {}
                --inFlight;
                return i == 2 ? 3 : i == 4 ? 7 : 0;
            },
            [&](std::size_t i, std::optional<int> st) {
                order.push_back(i);
                EXPECT_TRUE(st) << i;
            });
        EXPECT_EQ(status, 3) << "the first failing frame's status";
        EXPECT_EQ(order, (std::vector<std::size_t>{0, 1, 2, 3, 4, 5, 6})) << jobs;
        EXPECT_LE(most.load(), jobs);
    }
    // One frame at a time: after the failure of frame 1 nothing starts.
    vpi::batch::Settings s;
    s.failFast = true;
    std::vector<std::size_t> ran;
    std::vector<bool> started;
    const int status = vpi::batch::runFrames(
        4, s,
        [&](std::size_t i) {
            ran.push_back(i);
            if (i == 0) throw std::runtime_error("escaped");   // counts as an internal error
            return 0;
        },
        [&](std::size_t, std::optional<int> st) { started.push_back(bool(st)); });
    EXPECT_EQ(status, 5);
    EXPECT_EQ(ran, std::vector<std::size_t>{0});
    EXPECT_EQ(started, (std::vector<bool>{true, false, false, false}));
}

} // namespace
