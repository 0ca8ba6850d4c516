// preview.cpp — software rasterizer and libpng output; see preview.h.
#include "preview/preview.h"

#include "vdb_particle_iso/atomic_file.h"
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/geometry.h"

#include <png.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <ostream>
#include <sstream>
#include <utility>

namespace vpi {

namespace {

using Vec3 = openvdb::math::Vec3d;

constexpr int kMaxSize = 16384;
constexpr int kBandRows = 8;   // output rows per parallel task

// The light rig, in camera space (x right, y up, z towards the viewer).
constexpr double kAmbient = 0.22;
constexpr double kKeyDiffuse = 0.72;
constexpr double kFillDiffuse = 0.22;
constexpr double kSpecular = 0.22;
constexpr double kShininess = 40.0;

[[noreturn]] void badSetting(const std::string& name, double value, const std::string& range)
{
    std::ostringstream os;
    os << "preview setting " << name << " = " << value << " is out of range " << range;
    throw Error(Error::Kind::InvalidSetting, os.str());
}

void checkColor(const std::string& name, const Rgb& c)
{
    for (double v : c) {
        if (!(v >= 0.0 && v <= 1.0)) badSetting(name + " component", v, "[0, 1]");
    }
}

Vec3 lerp3(const Vec3& a, const Vec3& b, const Vec3& c, double wa, double wb, double wc)
{
    return a * wa + b * wb + c * wc;
}

bool finite(const Vec3& v)
{
    return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

std::uint8_t toByte(double v)
{
    const double c = std::min(1.0, std::max(0.0, v));
    return static_cast<std::uint8_t>(std::lround(c * 255.0));
}

/// Everything about the mesh that does not depend on the panel size.
struct Scene
{
    bool perspective = true;
    // Per vertex (only valid where `ok`):
    std::vector<char> ok;
    std::vector<double> px, py;      // projected: x/z, y/z (perspective) or x, y (orthographic)
    std::vector<double> depthKey;    // linear in screen space, larger = closer
    std::vector<double> invZ;        // perspective-correct interpolation weight
    std::vector<Vec3> normal;        // unit, camera space
    // Projected bounds of the used vertices:
    double minX = 0, maxX = 0, minY = 0, maxY = 0;
    bool empty = true;
    // Per triangle:
    std::vector<char> triOk;
    std::vector<Vec3> viewerFaceNormal;   // unit, camera space, pointing to the viewer's side
    std::vector<std::array<char, 3>> boundary;  // edge i is opposite vertex i
};

Scene buildScene(const TriangleMesh& mesh, const PreviewSettings& s)
{
    const std::size_t nv = mesh.vertices.size();
    const std::size_t nf = mesh.triangles.size();
    for (std::size_t f = 0; f < nf; ++f) {
        for (std::uint32_t v : mesh.triangles[f]) {
            if (v >= nv) {
                throw Error(Error::Kind::InvalidInput,
                    "preview: triangle " + std::to_string(f) + " references vertex "
                        + std::to_string(v) + " but the mesh has " + std::to_string(nv)
                        + " vertices");
            }
        }
    }

    Scene sc;
    sc.perspective = s.fieldOfView > 0.0;

    // Used, finite vertices and their bounding box.
    std::vector<char> used(nv, 0);
    sc.triOk.assign(nf, 0);
    for (std::size_t f = 0; f < nf; ++f) {
        const auto& t = mesh.triangles[f];
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
        if (!finite(mesh.vertices[t[0]]) || !finite(mesh.vertices[t[1]])
            || !finite(mesh.vertices[t[2]])) continue;
        sc.triOk[f] = 1;
        used[t[0]] = used[t[1]] = used[t[2]] = 1;
    }
    Vec3 lo(std::numeric_limits<double>::max()), hi(-std::numeric_limits<double>::max());
    bool any = false;
    for (std::size_t v = 0; v < nv; ++v) {
        if (!used[v]) continue;
        any = true;
        lo = openvdb::math::minComponent(lo, mesh.vertices[v]);
        hi = openvdb::math::maxComponent(hi, mesh.vertices[v]);
    }
    sc.ok.assign(nv, 0);
    if (!any) return sc;
    if (!s.framePoints.empty()) {
        lo = Vec3(std::numeric_limits<double>::max());
        hi = Vec3(-std::numeric_limits<double>::max());
        for (const Vec3& p : s.framePoints) {
            lo = openvdb::math::minComponent(lo, p);
            hi = openvdb::math::maxComponent(hi, p);
        }
    }

    const Vec3 center = (lo + hi) * 0.5;
    double radius = (hi - lo).length() * 0.5;
    if (!(radius > 0.0)) radius = 1.0;

    // Camera basis: toEye (d), right (r), up (u); forward f = -d.
    const View view = s.view.value_or(View{});
    const double az = view.azimuth * kPi / 180.0, el = view.elevation * kPi / 180.0;
    Vec3 d, r;
    if (s.up == PreviewSettings::Up::Z) {
        d = Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
        r = Vec3(-std::sin(az), std::cos(az), 0.0);
    } else {
        d = Vec3(std::cos(el) * std::sin(az), std::sin(el), std::cos(el) * std::cos(az));
        r = Vec3(std::cos(az), 0.0, -std::sin(az));
    }
    const Vec3 fwd = -d;
    const Vec3 u = r.cross(fwd);
    double dist = radius * 3.0;   // orthographic: any distance in front of the mesh
    if (sc.perspective) dist = radius / std::sin(0.5 * s.fieldOfView * kPi / 180.0);
    const Vec3 eye = center + d * dist;

    // Vertex normals: the mesh's where usable, else area-weighted face normals.
    std::vector<Vec3> faceSum(nv, Vec3(0.0));
    for (std::size_t f = 0; f < nf; ++f) {
        if (!sc.triOk[f]) continue;
        const auto& t = mesh.triangles[f];
        const Vec3 n = (mesh.vertices[t[1]] - mesh.vertices[t[0]])
                           .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
        for (std::uint32_t v : t) faceSum[v] += n;
    }
    const bool haveNormals = mesh.normals.size() == nv;

    sc.px.assign(nv, 0.0);
    sc.py.assign(nv, 0.0);
    sc.depthKey.assign(nv, 0.0);
    sc.invZ.assign(nv, 1.0);
    sc.normal.assign(nv, Vec3(0.0));
    sc.minX = sc.minY = std::numeric_limits<double>::max();
    sc.maxX = sc.maxY = -std::numeric_limits<double>::max();
    for (std::size_t v = 0; v < nv; ++v) {
        if (!used[v]) continue;
        const Vec3 q = mesh.vertices[v] - eye;
        const double x = q.dot(r), y = q.dot(u), z = q.dot(fwd);
        if (sc.perspective) {
            // Near plane: only a vertex outside a given frame box can come this close.
            if (!(z > 1e-3 * dist)) continue;
            sc.px[v] = x / z;
            sc.py[v] = y / z;
            sc.depthKey[v] = 1.0 / z;
            sc.invZ[v] = 1.0 / z;
        } else {
            sc.px[v] = x;
            sc.py[v] = y;
            sc.depthKey[v] = -z;
        }
        Vec3 n = faceSum[v];
        if (haveNormals && finite(mesh.normals[v]) && mesh.normals[v].length() > 0.0) {
            n = mesh.normals[v];
        }
        const double len = n.length();
        if (len > 0.0 && std::isfinite(len)) n /= len;
        sc.normal[v] = Vec3(n.dot(r), n.dot(u), n.dot(d));
        sc.ok[v] = 1;
        sc.empty = false;
        if (!s.framePoints.empty()) continue;
        sc.minX = std::min(sc.minX, sc.px[v]);
        sc.maxX = std::max(sc.maxX, sc.px[v]);
        sc.minY = std::min(sc.minY, sc.py[v]);
        sc.maxY = std::max(sc.maxY, sc.py[v]);
    }
    if (!s.framePoints.empty()) {   // frame the given points instead
        for (const Vec3& p : s.framePoints) {
            const Vec3 q = p - eye;
            double x = q.dot(r), y = q.dot(u);
            if (sc.perspective) {
                const double z = q.dot(fwd);   // > 0: the eye is outside their box's sphere
                x /= z;
                y /= z;
            }
            sc.minX = std::min(sc.minX, x);
            sc.maxX = std::max(sc.maxX, x);
            sc.minY = std::min(sc.minY, y);
            sc.maxY = std::max(sc.maxY, y);
        }
    }

    // Per triangle: the face normal turned to the side the camera sees.
    sc.viewerFaceNormal.assign(nf, Vec3(0.0));
    for (std::size_t f = 0; f < nf; ++f) {
        if (!sc.triOk[f]) continue;
        const auto& t = mesh.triangles[f];
        if (!sc.ok[t[0]] || !sc.ok[t[1]] || !sc.ok[t[2]]) {
            sc.triOk[f] = 0;
            continue;
        }
        const Vec3& a = mesh.vertices[t[0]];
        Vec3 n = (mesh.vertices[t[1]] - a).cross(mesh.vertices[t[2]] - a);
        const double len = n.length();
        if (!(len > 0.0)) {
            sc.triOk[f] = 0;   // zero area: invisible
            continue;
        }
        n /= len;
        const Vec3 toEye = sc.perspective ? (eye - a) : d;
        if (n.dot(toEye) < 0.0) n = -n;
        sc.viewerFaceNormal[f] = Vec3(n.dot(r), n.dot(u), n.dot(d));
    }

    // Boundary edges: undirected edges used by exactly one (drawn or not) proper triangle.
    sc.boundary.assign(nf, {0, 0, 0});
    if (s.drawBoundaryEdges) {
        struct EdgeUse
        {
            std::uint64_t key;
            std::uint32_t tri;
            std::uint8_t edge;
        };
        std::vector<EdgeUse> edges;
        edges.reserve(nf * 3);
        for (std::size_t f = 0; f < nf; ++f) {
            const auto& t = mesh.triangles[f];
            if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
            for (int e = 0; e < 3; ++e) {
                std::uint64_t a = t[(e + 1) % 3], b = t[(e + 2) % 3];
                if (a > b) std::swap(a, b);
                edges.push_back({(a << 32) | b, static_cast<std::uint32_t>(f),
                                 static_cast<std::uint8_t>(e)});
            }
        }
        std::sort(edges.begin(), edges.end(), [](const EdgeUse& x, const EdgeUse& y) {
            return x.key != y.key ? x.key < y.key : x.tri < y.tri;
        });
        for (std::size_t i = 0; i < edges.size();) {
            std::size_t j = i + 1;
            while (j < edges.size() && edges[j].key == edges[i].key) ++j;
            if (j - i == 1) sc.boundary[edges[i].tri][edges[i].edge] = 1;
            i = j;
        }
    }
    return sc;
}

struct Shader
{
    Vec3 key, keyHalf, fill;
    Vec3 base, edge, boundaryC, bg;

    explicit Shader(const PreviewSettings& s)
    {
        key = Vec3(-0.35, 0.55, 1.0).unit();
        fill = Vec3(0.7, -0.25, 0.45).unit();
        keyHalf = (key + Vec3(0.0, 0.0, 1.0)).unit();
        base = Vec3(s.color[0], s.color[1], s.color[2]);
        edge = Vec3(s.edgeColor[0], s.edgeColor[1], s.edgeColor[2]);
        boundaryC = Vec3(s.boundaryColor[0], s.boundaryColor[1], s.boundaryColor[2]);
        bg = Vec3(s.background[0], s.background[1], s.background[2]);
    }

    Vec3 shade(const Vec3& n) const
    {
        const double diffuse = kAmbient + kKeyDiffuse * std::max(0.0, n.dot(key))
            + kFillDiffuse * std::max(0.0, n.dot(fill));
        const double spec = kSpecular * std::pow(std::max(0.0, n.dot(keyHalf)), kShininess);
        return base * diffuse + Vec3(spec);
    }
};

/// Screen-space setup of one triangle in one panel (supersampled pixel units, y down).
struct TriScreen
{
    double x[3], y[3];
    double area2;     // signed, twice the area
    double alt[3];    // altitude from vertex i onto the opposite edge, pixels
    int yMin, yMax;   // sample rows covered (inclusive), clamped to the panel
};

/// Colour and depth samples of sample rows [rowLo, rowHi) of a panel, sw samples wide.
struct Band
{
    int width = 0, rowLo = 0, rowHi = 0;
    std::vector<Vec3> color;
    std::vector<double> depth;   // depth key, larger = closer

    void reset(int sw, int lo, int hi, const Vec3& background)
    {
        width = sw;
        rowLo = lo;
        rowHi = hi;
        color.assign(static_cast<std::size_t>(sw) * (hi - lo), background);
        depth.assign(color.size(), -std::numeric_limits<double>::infinity());
    }
};

/// Coverage in [0, 1] of a line of half-width @a halfWidth at distance @a dist (samples):
/// 1 inside, falling linearly to 0 over one sample at the line's border.
double lineCover(double halfWidth, double dist)
{
    return std::min(1.0, std::max(0.0, halfWidth - dist + 0.5));
}

/// Rasterizes triangles of one panel into a Band: depth test, shading, outlines.
struct PanelRaster
{
    const TriangleMesh& mesh;
    const Scene& sc;
    const PreviewSettings& s;
    const Shader& shader;
    const std::vector<TriScreen>& tris;
    bool outlined;
    int sw, ss;

    void draw(std::uint32_t f, Band& band) const
    {
        const TriScreen& ts = tris[f];
        const auto& t = mesh.triangles[f];
        const int y0 = std::max(ts.yMin, band.rowLo), y1 = std::min(ts.yMax, band.rowHi - 1);
        const double xLo = std::min({ts.x[0], ts.x[1], ts.x[2]});
        const double xHi = std::max({ts.x[0], ts.x[1], ts.x[2]});
        const int x0 = std::max(0, static_cast<int>(std::ceil(xLo - 0.5)));
        const int x1 = std::min(sw - 1, static_cast<int>(std::floor(xHi - 0.5)));
        const double inv = 1.0 / ts.area2;
        for (int y = y0; y <= y1; ++y) {
            const double py = y + 0.5;
            for (int x = x0; x <= x1; ++x) {
                const double px = x + 0.5;
                // Barycentric coordinates: signed areas of the sub-triangles opposite each vertex.
                double b[3];
                b[0] = ((ts.x[1] - px) * (ts.y[2] - py) - (ts.y[1] - py) * (ts.x[2] - px)) * inv;
                b[1] = ((ts.x[2] - px) * (ts.y[0] - py) - (ts.y[2] - py) * (ts.x[0] - px)) * inv;
                b[2] = 1.0 - b[0] - b[1];
                if (b[0] < 0.0 || b[1] < 0.0 || b[2] < 0.0) continue;
                const double z = b[0] * sc.depthKey[t[0]] + b[1] * sc.depthKey[t[1]]
                    + b[2] * sc.depthKey[t[2]];
                const std::size_t idx = static_cast<std::size_t>(y - band.rowLo) * sw + x;
                if (!(z > band.depth[idx])) continue;   // ties: the earlier triangle stays
                band.depth[idx] = z;
                band.color[idx] = fragment(f, b);
            }
        }
    }

    /// Colour of triangle @a f at screen barycentric coordinates @a b.
    Vec3 fragment(std::uint32_t f, const double b[3]) const
    {
        const TriScreen& ts = tris[f];
        const auto& t = mesh.triangles[f];
        const Vec3& fv = sc.viewerFaceNormal[f];

        // Perspective-correct normal, turned to the viewer's side of the face.
        Vec3 n = lerp3(sc.normal[t[0]], sc.normal[t[1]], sc.normal[t[2]], b[0] * sc.invZ[t[0]],
                       b[1] * sc.invZ[t[1]], b[2] * sc.invZ[t[2]]);
        const double len = n.length();
        n = len > 1e-12 ? n / len : fv;
        if (n.dot(fv) < 0.0) n = -n;
        Vec3 c = shader.shade(n);

        // Edges: the distance to edge i (opposite vertex i) is b[i] times the altitude.
        if (outlined) {
            const double half = 0.5 * s.edgeWidth * ss;
            double cover = 0.0;
            for (int i = 0; i < 3; ++i) cover = std::max(cover, lineCover(half, b[i] * ts.alt[i]));
            cover *= s.edgeOpacity;
            c = c * (1.0 - cover) + shader.edge * cover;
        }
        const auto& bnd = sc.boundary[f];
        if (s.drawBoundaryEdges && (bnd[0] || bnd[1] || bnd[2])) {
            // The whole width on the triangle's side: there is no neighbour to draw the rest.
            const double full = s.boundaryWidth * ss;
            double cover = 0.0;
            for (int i = 0; i < 3; ++i) {
                if (bnd[i]) cover = std::max(cover, lineCover(full, b[i] * ts.alt[i]));
            }
            c = c * (1.0 - cover) + shader.boundaryC * cover;
        }
        return c;
    }
};

/// Render one panel into out (RGB8, row stride outStride bytes) at column xOffset.
void renderPanel(const TriangleMesh& mesh, const Scene& sc, const PreviewSettings& s,
                 bool outlined, int panelW, int panelH, std::uint8_t* out, std::size_t outStride,
                 int xOffset)
{
    const Shader shader(s);
    const int ss = s.supersample;
    const int sw = panelW * ss, sh = panelH * ss;

    // Fill the background first (also the whole answer for an empty mesh).
    for (int y = 0; y < panelH; ++y) {
        for (int x = 0; x < panelW; ++x) {
            std::uint8_t* p = out + y * outStride + 3 * (x + xOffset);
            for (int c = 0; c < 3; ++c) p[c] = toByte(s.background[c]);
        }
    }
    if (sc.empty) return;

    // Framing: scale the projected bounds uniformly into the panel minus the margin.
    const double w = sc.maxX - sc.minX, h = sc.maxY - sc.minY;
    const double availW = sw * (1.0 - 2.0 * s.margin), availH = sh * (1.0 - 2.0 * s.margin);
    double scale = 1.0;
    if (w > 0.0 && h > 0.0) scale = std::min(availW / w, availH / h);
    else if (w > 0.0) scale = availW / w;
    else if (h > 0.0) scale = availH / h;
    const double cx = 0.5 * (sc.minX + sc.maxX), cy = 0.5 * (sc.minY + sc.maxY);
    auto sxOf = [&](std::uint32_t v) { return 0.5 * sw + scale * (sc.px[v] - cx); };
    auto syOf = [&](std::uint32_t v) { return 0.5 * sh - scale * (sc.py[v] - cy); };

    const std::size_t nf = mesh.triangles.size();
    std::vector<TriScreen> tris(nf);
    const int bandSamples = kBandRows * ss;
    const int nBands = (panelH + kBandRows - 1) / kBandRows;
    std::vector<std::vector<std::uint32_t>> bands(static_cast<std::size_t>(nBands));
    for (std::size_t f = 0; f < nf; ++f) {
        if (!sc.triOk[f]) continue;
        const auto& t = mesh.triangles[f];
        TriScreen& ts = tris[f];
        for (int i = 0; i < 3; ++i) {
            ts.x[i] = sxOf(t[i]);
            ts.y[i] = syOf(t[i]);
        }
        ts.area2 = (ts.x[1] - ts.x[0]) * (ts.y[2] - ts.y[0])
            - (ts.y[1] - ts.y[0]) * (ts.x[2] - ts.x[0]);
        if (!(std::abs(ts.area2) > 1e-12)) continue;
        for (int i = 0; i < 3; ++i) {
            const double ex = ts.x[(i + 2) % 3] - ts.x[(i + 1) % 3];
            const double ey = ts.y[(i + 2) % 3] - ts.y[(i + 1) % 3];
            ts.alt[i] = std::abs(ts.area2) / std::sqrt(ex * ex + ey * ey);
        }
        const double yLo = std::min({ts.y[0], ts.y[1], ts.y[2]});
        const double yHi = std::max({ts.y[0], ts.y[1], ts.y[2]});
        ts.yMin = std::max(0, static_cast<int>(std::ceil(yLo - 0.5)));
        ts.yMax = std::min(sh - 1, static_cast<int>(std::floor(yHi - 0.5)));
        if (ts.yMin > ts.yMax) continue;
        for (int b = ts.yMin / bandSamples; b <= ts.yMax / bandSamples; ++b) {
            bands[static_cast<std::size_t>(b)].push_back(static_cast<std::uint32_t>(f));
        }
    }

    const PanelRaster raster{mesh, sc, s, shader, tris, outlined, sw, ss};
    using Range = tbb::blocked_range<int>;
    tbb::parallel_for(Range(0, nBands), [&](const Range& range) {
        Band band;
        for (int b = range.begin(); b != range.end(); ++b) {
            const int rowLo = b * kBandRows, rowHi = std::min(panelH, rowLo + kBandRows);
            band.reset(sw, rowLo * ss, rowHi * ss, shader.bg);
            for (std::uint32_t f : bands[static_cast<std::size_t>(b)]) raster.draw(f, band);

            // Box-filter the samples down to output pixels.
            const double norm = 1.0 / (ss * ss);
            for (int row = rowLo; row < rowHi; ++row) {
                std::uint8_t* dst = out + row * outStride + 3 * xOffset;
                for (int x = 0; x < panelW; ++x) {
                    Vec3 sum(0.0);
                    for (int j = 0; j < ss; ++j) {
                        const std::size_t base =
                            static_cast<std::size_t>((row - rowLo) * ss + j) * sw + x * ss;
                        for (int i = 0; i < ss; ++i) sum += band.color[base + i];
                    }
                    sum *= norm;
                    dst[3 * x + 0] = toByte(sum.x());
                    dst[3 * x + 1] = toByte(sum.y());
                    dst[3 * x + 2] = toByte(sum.z());
                }
            }
        }
    });
}

} // namespace

void validate(const PreviewSettings& s)
{
    const std::string sizeRange = "[1, " + std::to_string(kMaxSize) + "]";
    if (s.width < 1 || s.width > kMaxSize) badSetting("width", s.width, sizeRange);
    if (s.height < 1 || s.height > kMaxSize) badSetting("height", s.height, sizeRange);
    if (s.style == PreviewSettings::Style::Both && s.width < 2) {
        badSetting("width", s.width, "[2, " + std::to_string(kMaxSize) + "] for style Both");
    }
    if (s.supersample < 1 || s.supersample > 4) badSetting("supersample", s.supersample, "[1, 4]");
    if (!(s.fieldOfView == 0.0 || (s.fieldOfView > 0.0 && s.fieldOfView < 120.0))) {
        badSetting("fieldOfView", s.fieldOfView, "(0, 120) degrees, or 0 for orthographic");
    }
    if (!(s.margin >= 0.0 && s.margin <= 0.45)) badSetting("margin", s.margin, "[0, 0.45]");
    if (!(s.edgeWidth > 0.0 && s.edgeWidth <= 16.0)) {
        badSetting("edgeWidth", s.edgeWidth, "(0, 16]");
    }
    if (!(s.edgeOpacity > 0.0 && s.edgeOpacity <= 1.0)) {
        badSetting("edgeOpacity", s.edgeOpacity, "(0, 1]");
    }
    if (!(s.boundaryWidth > 0.0 && s.boundaryWidth <= 16.0)) {
        badSetting("boundaryWidth", s.boundaryWidth, "(0, 16]");
    }
    if (s.view) {
        if (!std::isfinite(s.view->azimuth)) {
            badSetting("view azimuth", s.view->azimuth, "(finite degrees)");
        }
        if (!(s.view->elevation >= -90.0 && s.view->elevation <= 90.0)) {
            badSetting("view elevation", s.view->elevation, "[-90, 90] degrees");
        }
    }
    for (std::size_t i = 0; i < s.framePoints.size(); ++i) {
        const Vec3& p = s.framePoints[i];
        for (int c = 0; c < 3; ++c) {
            if (!std::isfinite(p[c])) {
                badSetting("framePoints[" + std::to_string(i) + "] component", p[c], "(finite)");
            }
        }
    }
    checkColor("color", s.color);
    checkColor("background", s.background);
    checkColor("edgeColor", s.edgeColor);
    checkColor("boundaryColor", s.boundaryColor);
}

std::vector<std::uint8_t> renderPreview(const TriangleMesh& mesh, const PreviewSettings& settings)
{
    validate(settings);
    const Scene scene = buildScene(mesh, settings);
    const std::size_t stride = static_cast<std::size_t>(settings.width) * 3;
    std::vector<std::uint8_t> image(stride * settings.height);
    using Style = PreviewSettings::Style;
    if (settings.style == Style::Both) {
        const int left = settings.width / 2;
        renderPanel(mesh, scene, settings, true, left, settings.height, image.data(), stride, 0);
        renderPanel(mesh, scene, settings, false, settings.width - left, settings.height,
                    image.data(), stride, left);
    } else {
        renderPanel(mesh, scene, settings, settings.style == Style::Outlined, settings.width,
                    settings.height, image.data(), stride, 0);
    }
    return image;
}

std::vector<std::uint8_t> encodePng(const std::vector<std::uint8_t>& rgb, int width, int height)
{
    if (width < 1 || height < 1
        || rgb.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3) {
        throw Error(Error::Kind::InvalidSetting,
            "encodePng: " + std::to_string(rgb.size()) + " bytes is not a " + std::to_string(width)
                + " x " + std::to_string(height) + " RGB8 image");
    }
    png_image image{};
    image.version = PNG_IMAGE_VERSION;
    image.width = static_cast<png_uint_32>(width);
    image.height = static_cast<png_uint_32>(height);
    image.format = PNG_FORMAT_RGB;
    const png_int_32 stride = width * 3;
    png_alloc_size_t size = 0;
    if (!png_image_write_to_memory(&image, nullptr, &size, 0, rgb.data(), stride, nullptr)) {
        const std::string why = image.message;
        png_image_free(&image);
        throw Error(Error::Kind::Internal, "libpng cannot encode the preview: " + why);
    }
    std::vector<std::uint8_t> bytes(size);
    if (!png_image_write_to_memory(&image, bytes.data(), &size, 0, rgb.data(), stride, nullptr)) {
        const std::string why = image.message;
        png_image_free(&image);
        throw Error(Error::Kind::Internal, "libpng cannot encode the preview: " + why);
    }
    bytes.resize(size);
    return bytes;
}

void writePreviewPng(const std::string& path, const TriangleMesh& mesh,
                     const PreviewSettings& settings)
{
    // Render and encode before touching the file system: a bad setting leaves no file.
    const std::vector<std::uint8_t> png =
        encodePng(renderPreview(mesh, settings), settings.width, settings.height);
    writeFileAtomically(path, [&](std::ostream& os) {
        os.write(reinterpret_cast<const char*>(png.data()),
                 static_cast<std::streamsize>(png.size()));
    });
}

std::vector<std::uint8_t> readPng(const std::string& path, int& width, int& height)
{
    png_image image{};
    image.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_file(&image, path.c_str())) {
        const std::string why = image.message;
        png_image_free(&image);
        throw Error(Error::Kind::InvalidInput, "cannot read PNG '" + path + "': " + why);
    }
    image.format = PNG_FORMAT_RGB;
    std::vector<std::uint8_t> rgb(PNG_IMAGE_SIZE(image));
    if (!png_image_finish_read(&image, nullptr, rgb.data(), 0, nullptr)) {
        const std::string why = image.message;
        png_image_free(&image);
        throw Error(Error::Kind::InvalidInput, "cannot decode PNG '" + path + "': " + why);
    }
    width = static_cast<int>(image.width);
    height = static_cast<int>(image.height);
    return rgb;
}

} // namespace vpi
