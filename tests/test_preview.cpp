// test_preview.cpp — the headless preview renderer and its PNG output (preview.h).
#include "preview/preview.h"
#include "vdb_particle_iso/error.h"

#include "mesh_fixtures.h"
#include "scratch_dir.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>

namespace {

using vpi::PreviewSettings;
using vpi::TriangleMesh;
using Vec3 = openvdb::math::Vec3d;
using Image = std::vector<std::uint8_t>;
using vpi_test::icosphere;


/// Axis-aligned cube of edge @a size centred at @a c, appended to @a m (12 triangles, outward).
void addCube(TriangleMesh& m, const Vec3& c, double size)
{
    const auto base = static_cast<std::uint32_t>(m.vertices.size());
    const double h = 0.5 * size;
    for (int i = 0; i < 8; ++i) {
        m.vertices.push_back(c + Vec3(i & 1 ? h : -h, i & 2 ? h : -h, i & 4 ? h : -h));
    }
    const std::array<std::array<std::uint32_t, 3>, 12> f = {{
        {0, 2, 1}, {1, 2, 3},   // z-
        {4, 5, 6}, {5, 7, 6},   // z+
        {0, 1, 4}, {1, 5, 4},   // y-
        {2, 6, 3}, {3, 6, 7},   // y+
        {0, 4, 2}, {2, 4, 6},   // x-
        {1, 3, 5}, {3, 7, 5},   // x+
    }};
    for (const auto& t : f) m.triangles.push_back({base + t[0], base + t[1], base + t[2]});
}

std::array<int, 3> pixel(const Image& img, int width, int x, int y)
{
    const std::size_t i = (static_cast<std::size_t>(y) * width + x) * 3;
    return {img[i], img[i + 1], img[i + 2]};
}

bool isWhite(const std::array<int, 3>& p) { return p[0] == 255 && p[1] == 255 && p[2] == 255; }
bool isEdgeWhite(const std::array<int, 3>& p) { return p[0] >= 200 && p[1] >= 200 && p[2] >= 200; }
bool isSurfaceRed(const std::array<int, 3>& p) { return p[0] > p[1] + 60 && p[0] > p[2] + 60; }

/// Count pixels within @a r pixels of (cx, cy) that satisfy @a pred.
template <typename Pred>
int countInDisk(const Image& img, int width, double cx, double cy, double r, Pred pred)
{
    const int height = static_cast<int>(img.size() / (3 * static_cast<std::size_t>(width)));
    int n = 0;
    for (int y = std::max(0, static_cast<int>(cy - r)); y <= std::min(height - 1, static_cast<int>(cy + r)); ++y) {
        for (int x = std::max(0, static_cast<int>(cx - r)); x <= std::min(width - 1, static_cast<int>(cx + r)); ++x) {
            if ((x + 0.5 - cx) * (x + 0.5 - cx) + (y + 0.5 - cy) * (y + 0.5 - cy) > r * r) continue;
            if (pred(pixel(img, width, x, y))) ++n;
        }
    }
    return n;
}

std::vector<char> fileBytes(const std::string& path)
{
    std::ifstream is(path, std::ios::binary);
    return std::vector<char>(std::istreambuf_iterator<char>(is), std::istreambuf_iterator<char>());
}

PreviewSettings small(PreviewSettings::Style style, int w = 160, int h = 120)
{
    PreviewSettings s;
    s.width = w;
    s.height = h;
    s.style = style;
    return s;
}

} // namespace

TEST(Preview, SizeBackgroundCornersAndColoredCenter)
{
    const TriangleMesh m = icosphere(3, Vec3(10, -5, 3), 2.0);
    for (auto style : {PreviewSettings::Style::Outlined, PreviewSettings::Style::Smooth}) {
        const PreviewSettings s = small(style);
        const Image img = vpi::renderPreview(m, s);
        ASSERT_EQ(img.size(), static_cast<std::size_t>(s.width * s.height * 3));
        EXPECT_TRUE(isWhite(pixel(img, s.width, 0, 0)));
        EXPECT_TRUE(isWhite(pixel(img, s.width, s.width - 1, 0)));
        EXPECT_TRUE(isWhite(pixel(img, s.width, 0, s.height - 1)));
        EXPECT_TRUE(isWhite(pixel(img, s.width, s.width - 1, s.height - 1)));
        // A sphere projects to a disc centred in the panel.
        const auto c = pixel(img, s.width, s.width / 2, s.height / 2);
        EXPECT_FALSE(isWhite(c));
        if (style == PreviewSettings::Style::Smooth) {
            EXPECT_TRUE(isSurfaceRed(c));
        }
    }
}

TEST(Preview, SphereFillsFramedDisc)
{
    // Framing: the disc fills the panel height minus the margin (5% each side), perspective
    // makes the silhouette a little smaller than the bounding box's projection; allow 8%.
    const TriangleMesh m = icosphere(4, Vec3(0, 0, 0), 1.0);
    PreviewSettings s = small(PreviewSettings::Style::Smooth, 200, 200);
    const Image img = vpi::renderPreview(m, s);
    int top = -1, bottom = -1;
    for (int y = 0; y < s.height; ++y) {
        if (!isWhite(pixel(img, s.width, s.width / 2, y))) {
            if (top < 0) top = y;
            bottom = y;
        }
    }
    ASSERT_GE(top, 0);
    const double diameter = bottom - top + 1;
    EXPECT_GT(diameter, 0.9 * 200 * 0.92);
    EXPECT_LE(diameter, 0.9 * 200 + 2);
    EXPECT_NEAR(0.5 * (top + bottom + 1), 100.0, 2.0);
}

TEST(Preview, FramePointsFixTheCamera)
{
    // Orthographic from +x, framing the corners of [-2, 2]^3: the unit sphere spans half of
    // the framed 90% of the panel, 90 px of 200, whatever its tessellation.
    std::vector<Vec3> corners;
    for (int i = 0; i < 8; ++i) corners.emplace_back(i & 1 ? 2 : -2, i & 2 ? 2 : -2, i & 4 ? 2 : -2);
    for (int level : {2, 4}) {
        const TriangleMesh m = icosphere(level, Vec3(0, 0, 0), 1.0);
        PreviewSettings s = small(PreviewSettings::Style::Smooth, 200, 200);
        s.view = vpi::View{0.0, 0.0};
        s.fieldOfView = 0.0;
        s.framePoints = corners;
        const Image img = vpi::renderPreview(m, s);
        int top = -1, bottom = -1, left = -1, right = -1;
        for (int i = 0; i < 200; ++i) {
            if (!isWhite(pixel(img, 200, 100, i))) {
                if (top < 0) top = i;
                bottom = i;
            }
            if (!isWhite(pixel(img, 200, i, 100))) {
                if (left < 0) left = i;
                right = i;
            }
        }
        EXPECT_NEAR(bottom - top + 1, 90, 2) << "level " << level;
        EXPECT_NEAR(right - left + 1, 90, 2) << "level " << level;
        EXPECT_NEAR(0.5 * (top + bottom + 1), 100.0, 1.0);
        EXPECT_NEAR(0.5 * (left + right + 1), 100.0, 1.0);
    }
    // A non-finite frame point is a bad setting.
    PreviewSettings s;
    s.framePoints = {Vec3(0.0), Vec3(std::nan(""), 0.0, 0.0)};
    EXPECT_THROW(vpi::renderPreview(icosphere(1, Vec3(0.0), 1.0), s), vpi::Error);
}

TEST(Preview, OutlinedHasEdgePixelsSmoothHasNone)
{
    const TriangleMesh m = icosphere(2, Vec3(0, 0, 0), 1.0);   // 320 triangles
    PreviewSettings so = small(PreviewSettings::Style::Outlined, 200, 200);
    so.edgeOpacity = 1.0;   // opaque lines: their centres are the pure edge colour
    const Image outlined = vpi::renderPreview(m, so);
    const Image smooth = vpi::renderPreview(m, small(PreviewSettings::Style::Smooth, 200, 200));
    // Inside the disc (radius ~90 px; look within 70 px) there is no background.
    const int edgeOutlined = countInDisk(outlined, 200, 100, 100, 70, isEdgeWhite);
    const int edgeSmooth = countInDisk(smooth, 200, 100, 100, 70, isEdgeWhite);
    const int redOutlined = countInDisk(outlined, 200, 100, 100, 70, isSurfaceRed);
    const int total = countInDisk(smooth, 200, 100, 100, 70, [](const auto&) { return true; });
    EXPECT_EQ(edgeSmooth, 0);
    EXPECT_GT(edgeOutlined, total / 25);   // outlines are a visible fraction ...
    EXPECT_GT(redOutlined, total / 2);     // ... but most of the surface stays red
    EXPECT_EQ(countInDisk(smooth, 200, 100, 100, 70, isSurfaceRed), total);
}

TEST(Preview, BothIsOutlinedLeftSmoothRight)
{
    const TriangleMesh m = icosphere(2, Vec3(0, 0, 0), 1.0);
    const Image both = vpi::renderPreview(m, small(PreviewSettings::Style::Both, 400, 200));
    const Image outlined = vpi::renderPreview(m, small(PreviewSettings::Style::Outlined, 200, 200));
    const Image smooth = vpi::renderPreview(m, small(PreviewSettings::Style::Smooth, 200, 200));
    ASSERT_EQ(both.size(), 400u * 200u * 3u);
    for (int y = 0; y < 200; ++y) {
        for (int x = 0; x < 200; ++x) {
            ASSERT_EQ(pixel(both, 400, x, y), pixel(outlined, 200, x, y)) << x << "," << y;
            ASSERT_EQ(pixel(both, 400, 200 + x, y), pixel(smooth, 200, x, y)) << x << "," << y;
        }
    }
}

TEST(Preview, OrientationIsNotMirroredOrUpsideDown)
{
    // Cubes at the origin, one step along the horizontal axis that must point right and one
    // along up. Orthographic, no margin: the L shape fills the square picture exactly.
    struct Case
    {
        PreviewSettings::Up up;
        Vec3 right, upward;
    };
    for (const Case& c : {Case{PreviewSettings::Up::Z, Vec3(0, 3, 0), Vec3(0, 0, 3)},
                          Case{PreviewSettings::Up::Y, Vec3(3, 0, 0), Vec3(0, 3, 0)}}) {
        TriangleMesh m;
        addCube(m, Vec3(0.0), 1.0);
        addCube(m, c.right, 1.0);
        addCube(m, c.upward, 1.0);
        PreviewSettings s = small(PreviewSettings::Style::Smooth, 200, 200);
        s.up = c.up;
        s.view = vpi::View{0.0, 0.0};
        s.fieldOfView = 0.0;
        s.margin = 0.0;
        const Image img = vpi::renderPreview(m, s);
        // World extent [-0.5, 3.5] maps to [0, 200) pixels: cube centres at 12.5 and 175.
        EXPECT_TRUE(isSurfaceRed(pixel(img, 200, 12, 175))) << "origin cube, bottom left";
        EXPECT_TRUE(isSurfaceRed(pixel(img, 200, 175, 175))) << "'right' cube, bottom right";
        EXPECT_TRUE(isSurfaceRed(pixel(img, 200, 12, 25))) << "'up' cube, top left";
        EXPECT_TRUE(isWhite(pixel(img, 200, 175, 25))) << "top right is empty";
        EXPECT_TRUE(isWhite(pixel(img, 200, 100, 100))) << "the L's inner corner is empty";
    }
}

TEST(Preview, TwoSidedLightingAndBoundaryEdges)
{
    // One open square in the plane x = 0 with its normal along +x, seen from +x and from -x.
    TriangleMesh quad;
    quad.vertices = {{0, -1, -1}, {0, 1, -1}, {0, 1, 1}, {0, -1, 1}};
    quad.triangles = {{0, 1, 2}, {0, 2, 3}};
    PreviewSettings s = small(PreviewSettings::Style::Smooth, 100, 100);
    s.fieldOfView = 0.0;
    s.view = vpi::View{0.0, 0.0};
    const Image front = vpi::renderPreview(quad, s);
    s.view = vpi::View{180.0, 0.0};
    const Image back = vpi::renderPreview(quad, s);
    const auto pf = pixel(front, 100, 50, 50), pb = pixel(back, 100, 50, 50);
    EXPECT_TRUE(isSurfaceRed(pf));
    EXPECT_EQ(pf, pb) << "the back of an open surface is lit like its front";

    // Boundary edges (all four sides of the square) are drawn in the boundary colour ...
    auto isBoundary = [](const std::array<int, 3>& p) { return p[2] > p[0] + 40 && p[2] < 160; };
    int n = 0;
    for (int x = 10; x < 90; ++x) n += isBoundary(pixel(front, 100, x, 6));   // near the top side
    EXPECT_GT(n, 60);
    EXPECT_EQ(countInDisk(front, 100, 50, 50, 30, isBoundary), 0);   // not in the middle
    // ... and not at all on a closed mesh or when switched off.
    const TriangleMesh sphere = icosphere(2, Vec3(0, 0, 0), 1.0);
    const Image closed = vpi::renderPreview(sphere, small(PreviewSettings::Style::Both, 200, 100));
    EXPECT_EQ(countInDisk(closed, 200, 100, 50, 300, isBoundary), 0);
    s.drawBoundaryEdges = false;
    s.view = vpi::View{0.0, 0.0};
    const Image off = vpi::renderPreview(quad, s);
    EXPECT_EQ(countInDisk(off, 100, 50, 50, 80, isBoundary), 0);
}

TEST(Preview, HiddenEdgesAreDepthTested)
{
    // A finely outlined small sphere straight behind a coarse big one, seen along the line
    // through both centres with an orthographic camera: the projected bounds are the big
    // sphere's in both pictures, so the picture must be exactly the big sphere's alone — no
    // outline or surface of the hidden sphere shows through.
    TriangleMesh m = icosphere(1, Vec3(0, 0, 0), 1.0);
    const TriangleMesh alone = m;
    const TriangleMesh back = icosphere(4, Vec3(-4, 0, 0), 0.5);
    const auto base = static_cast<std::uint32_t>(m.vertices.size());
    m.vertices.insert(m.vertices.end(), back.vertices.begin(), back.vertices.end());
    m.normals.insert(m.normals.end(), back.normals.begin(), back.normals.end());
    for (auto t : back.triangles) m.triangles.push_back({base + t[0], base + t[1], base + t[2]});
    PreviewSettings s = small(PreviewSettings::Style::Outlined, 200, 200);
    s.view = vpi::View{0.0, 0.0};   // from +x
    s.fieldOfView = 0.0;
    const Image img = vpi::renderPreview(m, s);
    const Image front = vpi::renderPreview(alone, s);
    EXPECT_GT(countInDisk(front, 200, 100, 100, 60, isEdgeWhite), 0);
    EXPECT_EQ(img, front);
}

TEST(Preview, DeterministicAtAnyThreadCount)
{
    const TriangleMesh m = icosphere(4, Vec3(1, 2, 3), 5.0);
    const PreviewSettings s = small(PreviewSettings::Style::Both, 320, 160);
    const Image a = vpi::renderPreview(m, s);
    const Image b = vpi::renderPreview(m, s);
    EXPECT_EQ(a, b);
    Image c;
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        c = vpi::renderPreview(m, s);
    }
    EXPECT_EQ(a, c);
}

TEST(Preview, PngRoundTripAndByteIdentical)
{
    const TriangleMesh m = icosphere(3, Vec3(0, 0, 0), 1.0);
    const PreviewSettings s = small(PreviewSettings::Style::Both, 240, 100);
    const vpi_test::ScratchDir scratch{"preview"};
    const std::string dir = scratch.dir.string();
    const std::string p1 = dir + "/a.png", p2 = dir + "/b.png";
    vpi::writePreviewPng(p1, m, s);
    vpi::writePreviewPng(p2, m, s);

    // PNG signature and IHDR dimensions straight from the bytes (big-endian at offset 16, 20).
    const std::vector<char> bytes = fileBytes(p1);
    ASSERT_GT(bytes.size(), 33u);
    const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    for (int i = 0; i < 8; ++i) EXPECT_EQ(static_cast<unsigned char>(bytes[i]), sig[i]);
    auto be32 = [&](int o) {
        std::uint32_t v = 0;
        for (int i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(bytes[o + i]);
        return v;
    };
    EXPECT_EQ(be32(16), 240u);
    EXPECT_EQ(be32(20), 100u);
    EXPECT_EQ(bytes, fileBytes(p2)) << "same mesh and settings give the same file";
    const std::string text(bytes.begin(), bytes.end());
    EXPECT_EQ(text.find("tIME"), std::string::npos);

    // Decoded by libpng: the pixels rendered.
    int w = 0, h = 0;
    const Image decoded = vpi::readPng(p1, w, h);
    EXPECT_EQ(w, 240);
    EXPECT_EQ(h, 100);
    EXPECT_EQ(decoded, vpi::renderPreview(m, s));

    // Nothing but the two files in the directory (no temporary left behind).
    int entries = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
        (void)e;
        ++entries;
    }
    EXPECT_EQ(entries, 2);
    std::filesystem::remove_all(dir);
}

TEST(Preview, BadPathThrowsOutputErrorAndLeavesNoFile)
{
    const TriangleMesh m = icosphere(1, Vec3(0, 0, 0), 1.0);
    const vpi_test::ScratchDir scratch{"preview"};
    const std::string dir = scratch.dir.string();
    const std::string bad = dir + "/no_such_dir/out.png";
    try {
        vpi::writePreviewPng(bad, m, small(PreviewSettings::Style::Smooth));
        FAIL() << "expected vpi::Error";
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::IO);
        EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
    EXPECT_FALSE(std::filesystem::exists(bad));

    // A bad setting fails before the file system is touched: an existing file stays as it was.
    const std::string keep = dir + "/keep.png";
    { std::ofstream(keep) << "old"; }
    PreviewSettings s = small(PreviewSettings::Style::Smooth);
    s.width = 0;
    EXPECT_THROW(vpi::writePreviewPng(keep, m, s), vpi::Error);
    EXPECT_EQ(fileBytes(keep), (std::vector<char>{'o', 'l', 'd'}));
    int entries = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
        (void)e;
        ++entries;
    }
    EXPECT_EQ(entries, 1);
    std::filesystem::remove_all(dir);

    // readPng names the file it cannot read.
    int w = 0, h = 0;
    try {
        vpi::readPng(bad, w, h);
        FAIL() << "expected vpi::Error";
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidInput);
        EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
}

TEST(Preview, SettingsAndInputErrors)
{
    const TriangleMesh m = icosphere(1, Vec3(0, 0, 0), 1.0);
    auto expectSettings = [&](PreviewSettings s, const std::string& name) {
        try {
            vpi::renderPreview(m, s);
            FAIL() << "expected vpi::Error for " << name;
        } catch (const vpi::Error& e) {
            EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidSetting);
            EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
        }
    };
    PreviewSettings s;
    s.width = 0;
    expectSettings(s, "width");
    s = {};
    s.height = 20000;
    expectSettings(s, "height");
    s = {};
    s.style = PreviewSettings::Style::Both;
    s.width = 1;
    expectSettings(s, "width");
    s = {};
    s.supersample = 0;
    expectSettings(s, "supersample");
    s = {};
    s.fieldOfView = 150;
    expectSettings(s, "fieldOfView");
    s = {};
    s.view = vpi::View{0.0, 95.0};
    expectSettings(s, "elevation");
    s = {};
    s.color = {1.5, 0, 0};
    expectSettings(s, "color");
    s = {};
    s.edgeWidth = 0;
    expectSettings(s, "edgeWidth");
    s = {};
    s.edgeOpacity = 1.5;
    expectSettings(s, "edgeOpacity");
    s = {};
    s.margin = 0.5;
    expectSettings(s, "margin");

    TriangleMesh broken = m;
    broken.triangles.push_back({0, 1, static_cast<std::uint32_t>(broken.vertices.size())});
    try {
        vpi::renderPreview(broken, small(PreviewSettings::Style::Smooth));
        FAIL() << "expected vpi::Error";
    } catch (const vpi::Error& e) {
        EXPECT_EQ(e.kind(), vpi::Error::Kind::InvalidInput);
        EXPECT_NE(std::string(e.what()).find("vertex"), std::string::npos) << e.what();
    }
}

TEST(Preview, EmptyMeshIsBackgroundOnly)
{
    const PreviewSettings s = small(PreviewSettings::Style::Both, 64, 32);
    const Image img = vpi::renderPreview(TriangleMesh{}, s);
    ASSERT_EQ(img.size(), 64u * 32u * 3u);
    for (std::uint8_t v : img) ASSERT_EQ(v, 255);
}

TEST(Preview, ComputesNormalsWhenMissing)
{
    // Without stored normals the area-weighted face normals of a fine sphere are close to the
    // exact ones: the pictures differ by a few levels at most.
    TriangleMesh m = icosphere(4, Vec3(0, 0, 0), 1.0);
    const PreviewSettings s = small(PreviewSettings::Style::Smooth, 120, 120);
    const Image with = vpi::renderPreview(m, s);
    m.normals.clear();
    const Image without = vpi::renderPreview(m, s);
    ASSERT_EQ(with.size(), without.size());
    int maxDiff = 0;
    for (std::size_t i = 0; i < with.size(); ++i) maxDiff = std::max(maxDiff, std::abs(int(with[i]) - int(without[i])));
    EXPECT_LE(maxDiff, 12);
}
