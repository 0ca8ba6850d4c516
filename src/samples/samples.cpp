#include "samples/samples.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/mesh_io.h"
#include "vdb_particle_iso/mesh_to_volume.h"

#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/SignedFloodFill.h>

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <sys/stat.h>
#include <vector>

namespace vpi {
namespace samples {

namespace {

using openvdb::Coord;
using openvdb::Vec3d;

Error settingsError(const std::string& msg) { return Error(Error::Kind::InvalidSetting, msg); }
Error inputError(const std::string& msg) { return Error(Error::Kind::InvalidInput, msg); }

void requirePositive(const char* what, double v)
{
    if (!(v > 0.0) || !std::isfinite(v)) {
        std::ostringstream os;
        os << "samples: " << what << " must be positive and finite, got " << v;
        throw settingsError(os.str());
    }
}

void checkLevelSetArgs(double voxelSize, double halfWidth)
{
    requirePositive("voxelSize", voxelSize);
    if (!(halfWidth >= 1.0) || !std::isfinite(halfWidth)) {
        std::ostringstream os;
        os << "samples: halfWidth must be at least 1 voxel, got " << halfWidth;
        throw settingsError(os.str());
    }
}

/// A dense fog grid of n^3 samples, sample (i,j,k) at lo + (i,j,k) * (hi - lo) / (n - 1), every
/// sample an active voxel holding f(x, y, z) (computed in double, stored as float).
template<typename F>
openvdb::FloatGrid::Ptr denseFog(int n, double lo, double hi, const F& f, const std::string& name)
{
    auto grid = openvdb::FloatGrid::create(0.f);
    const double h = (hi - lo) / double(n - 1);
    auto xform = openvdb::math::Transform::createLinearTransform(h);
    xform->postTranslate(Vec3d(lo));
    grid->setTransform(xform);
    auto acc = grid->getAccessor();
    for (int i = 0; i < n; ++i) {
        const double x = lo + (hi - lo) * i / double(n - 1);
        for (int j = 0; j < n; ++j) {
            const double y = lo + (hi - lo) * j / double(n - 1);
            for (int k = 0; k < n; ++k) {
                const double z = lo + (hi - lo) * k / double(n - 1);
                acc.setValueOn(Coord(i, j, k), float(f(x, y, z)));
            }
        }
    }
    grid->setGridClass(openvdb::GRID_FOG_VOLUME);
    grid->setName(name);
    return grid;
}

/// Narrow band of the signed distance @a sdf (world units, inside negative) over the world box
/// @a box (the shape's bounds): voxels with |d| < band are active, the rest of the inside is
/// filled with -background by a signed flood fill.
template<typename Sdf>
openvdb::FloatGrid::Ptr narrowBand(const Sdf& sdf, const openvdb::BBoxd& box, double voxelSize,
                                   double halfWidth, const std::string& name)
{
    const double band = halfWidth * voxelSize;
    auto grid = openvdb::FloatGrid::create(float(band));
    grid->setTransform(openvdb::math::Transform::createLinearTransform(voxelSize));
    const Coord lo(int(std::floor((box.min().x() - band) / voxelSize)) - 1,
                   int(std::floor((box.min().y() - band) / voxelSize)) - 1,
                   int(std::floor((box.min().z() - band) / voxelSize)) - 1);
    const Coord hi(int(std::ceil((box.max().x() + band) / voxelSize)) + 1,
                   int(std::ceil((box.max().y() + band) / voxelSize)) + 1,
                   int(std::ceil((box.max().z() + band) / voxelSize)) + 1);
    auto acc = grid->getAccessor();
    for (int i = lo.x(); i <= hi.x(); ++i) {
        for (int j = lo.y(); j <= hi.y(); ++j) {
            for (int k = lo.z(); k <= hi.z(); ++k) {
                const double d = sdf(Vec3d(i * voxelSize, j * voxelSize, k * voxelSize));
                if (std::abs(d) < band) acc.setValueOn(Coord(i, j, k), float(d));
            }
        }
    }
    openvdb::tools::signedFloodFill(grid->tree());
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    grid->setName(name);
    return grid;
}

/// A true narrow-band signed distance to the zero set of @a sdf (a sign-correct field close to a
/// distance, e.g. a smooth union of exact distances): the field is sampled at a quarter of the
/// voxel size, its zero set polygonised there (tools::volumeToMesh, adaptivity 0: the mesh lies
/// within about 0.01 voxel of the zero set even where the radius of curvature is 2 voxels), and
/// the distance to that mesh computed exactly (tools::meshToLevelSet). Re-distancing on the
/// target grid itself (levelSetRebuild, or fast sweeping with sdfToSdf) moves a 2.5-voxel neck
/// by 0.1 to 0.4 voxel, hence the finer mesh.
template<typename Sdf>
openvdb::FloatGrid::Ptr rebuiltBand(const Sdf& sdf, const openvdb::BBoxd& box, double voxelSize,
                                    double halfWidth, const std::string& name)
{
    auto fine = narrowBand(sdf, box, voxelSize / 4.0, 2.0, name);
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> triangles;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(*fine, points, triangles, quads, 0.0, 0.0);
    auto xform = openvdb::math::Transform::createLinearTransform(voxelSize);
    auto grid = openvdb::tools::meshToLevelSet<openvdb::FloatGrid>(*xform, points, triangles, quads,
                                                                   float(halfWidth));
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    grid->setName(name);
    return grid;
}

double sphereSdf(const Vec3d& p, const Vec3d& c, double r) { return (p - c).length() - r; }

double torusSdf(const Vec3d& p, const Vec3d& c, double R, double r)
{
    const Vec3d q = p - c;
    const double ring = std::sqrt(q.x() * q.x() + q.y() * q.y()) - R;
    return std::sqrt(ring * ring + q.z() * q.z()) - r;
}

/// Capsule around the segment a-b of radius r.
double capsuleSdf(const Vec3d& p, const Vec3d& a, const Vec3d& b, double r)
{
    const Vec3d pa = p - a, ba = b - a;
    const double t = std::clamp(pa.dot(ba) / ba.dot(ba), 0.0, 1.0);
    return (pa - ba * t).length() - r;
}

/// Polynomial smooth minimum with blend width k (Quilez): equals min(a, b) when |a - b| >= k.
double smoothMin(double a, double b, double k)
{
    const double h = std::clamp(0.5 + 0.5 * (b - a) / k, 0.0, 1.0);
    return b + (a - b) * h - k * h * (1.0 - h);
}

bool isFile(const std::string& path)
{
    struct stat st;
    return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

} // namespace

openvdb::FloatGrid::Ptr hyperboloid()
{
    return denseFog(32, -1.0, 1.0,
                    [](double x, double y, double z) { return z * z - x * x - y * y; },
                    "hyperboloid");
}

openvdb::FloatGrid::Ptr hydrogen()
{
    auto psi2 = [](double x, double y, double z) {
        const double r2 = x * x + y * y + z * z;
        const double psi = (3.0 * z * z - r2) * std::exp(-std::sqrt(r2) / 3.0);
        return psi * psi;
    };
    // The largest sample, so that the stored maximum is exactly 1.
    const int n = 64;
    double maxValue = 0.0;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
            for (int k = 0; k < n; ++k) {
                const double x = -24.0 + 48.0 * i / double(n - 1), y = -24.0 + 48.0 * j / double(n - 1),
                             z = -24.0 + 48.0 * k / double(n - 1);
                maxValue = std::max(maxValue, psi2(x, y, z));
            }
    return denseFog(n, -24.0, 24.0,
                    [&](double x, double y, double z) { return psi2(x, y, z) / maxValue; }, "hydrogen");
}

openvdb::FloatGrid::Ptr sphere(double radius, double voxelSize, double halfWidth)
{
    requirePositive("sphere radius", radius);
    checkLevelSetArgs(voxelSize, halfWidth);
    auto grid = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(
        float(radius), openvdb::Vec3f(0.f), float(voxelSize), float(halfWidth));
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    grid->setName("sphere");
    return grid;
}

openvdb::FloatGrid::Ptr torus(double majorRadius, double minorRadius, double voxelSize, double halfWidth)
{
    requirePositive("torus minorRadius", minorRadius);
    if (!(majorRadius > minorRadius) || !std::isfinite(majorRadius)) {
        std::ostringstream os;
        os << "samples: torus majorRadius must exceed minorRadius (" << minorRadius << "), got " << majorRadius;
        throw settingsError(os.str());
    }
    checkLevelSetArgs(voxelSize, halfWidth);
    const double R = majorRadius, r = minorRadius;
    const openvdb::BBoxd box(Vec3d(-(R + r), -(R + r), -r), Vec3d(R + r, R + r, r));
    return narrowBand([&](const Vec3d& p) { return torusSdf(p, Vec3d(0.0), R, r); }, box, voxelSize,
                      halfWidth, "torus");
}

openvdb::FloatGrid::Ptr twoSpheres(double radius, double gapVoxels, double voxelSize, double halfWidth)
{
    requirePositive("twoSpheres radius", radius);
    requirePositive("twoSpheres gapVoxels", gapVoxels);
    checkLevelSetArgs(voxelSize, halfWidth);
    const double c = radius + 0.5 * gapVoxels * voxelSize;
    const Vec3d c0(-c, 0.0, 0.0), c1(c, 0.0, 0.0);
    const openvdb::BBoxd box(Vec3d(-c - radius, -radius, -radius), Vec3d(c + radius, radius, radius));
    return narrowBand(
        [&](const Vec3d& p) { return std::min(sphereSdf(p, c0, radius), sphereSdf(p, c1, radius)); },
        box, voxelSize, halfWidth, "two_spheres");
}

openvdb::FloatGrid::Ptr genus2(double voxelSize, double halfWidth)
{
    checkLevelSetArgs(voxelSize, halfWidth);
    const double R = 10.0, r = 4.0, cx = 9.0, k = 2.0;
    const Vec3d c0(-cx, 0.0, 0.0), c1(cx, 0.0, 0.0);
    const openvdb::BBoxd box(Vec3d(-cx - R - r, -R - r, -r), Vec3d(cx + R + r, R + r, r));
    return rebuiltBand(
        [&](const Vec3d& p) { return smoothMin(torusSdf(p, c0, R, r), torusSdf(p, c1, R, r), k); }, box,
        voxelSize, halfWidth, "genus2");
}

openvdb::FloatGrid::Ptr thinNeck(double neckRadius, double voxelSize, double halfWidth)
{
    const double R = 10.0, cx = 14.0, k = 1.0;
    if (!(neckRadius > 0.0 && neckRadius < R)) {
        std::ostringstream os;
        os << "samples: thinNeck neckRadius must lie in (0, " << R << "), got " << neckRadius;
        throw settingsError(os.str());
    }
    checkLevelSetArgs(voxelSize, halfWidth);
    const Vec3d c0(-cx, 0.0, 0.0), c1(cx, 0.0, 0.0);
    const openvdb::BBoxd box(Vec3d(-cx - R, -R, -R), Vec3d(cx + R, R, R));
    return rebuiltBand(
        [&](const Vec3d& p) {
            const double balls = std::min(sphereSdf(p, c0, R), sphereSdf(p, c1, R));
            return smoothMin(balls, capsuleSdf(p, c0, c1, neckRadius), k);
        },
        box, voxelSize, halfWidth, "thin_neck");
}

std::string readTarGzMember(const std::string& archive, const std::string& member)
{
    gzFile gz = gzopen(archive.c_str(), "rb");
    if (!gz) throw inputError(archive + ": cannot open archive");
    struct Closer { gzFile f; ~Closer() { gzclose(f); } } closer{gz};
    auto readFully = [&](char* buf, size_t n) {
        size_t got = 0;
        while (got < n) {
            const int r = gzread(gz, buf + got, unsigned(std::min<size_t>(n - got, 1u << 30)));
            if (r <= 0) return false;
            got += size_t(r);
        }
        return true;
    };
    char header[512];
    std::vector<char> skip(1 << 16);
    while (readFully(header, 512)) {
        if (std::all_of(header, header + 512, [](char c) { return c == 0; })) break;   // end
        const std::string name(header, strnlen(header, 100));
        std::string prefix;
        if (std::memcmp(header + 257, "ustar", 5) == 0) prefix.assign(header + 345, strnlen(header + 345, 155));
        const std::string full = prefix.empty() ? name : prefix + "/" + name;
        const uint64_t size = std::strtoull(std::string(header + 124, strnlen(header + 124, 12)).c_str(), nullptr, 8);
        const char type = header[156];
        const uint64_t padded = (size + 511) / 512 * 512;
        if ((type == '0' || type == '\0') && (full == member || full == "./" + member)) {
            std::string data(size_t(padded), '\0');
            if (!readFully(data.data(), data.size())) break;
            data.resize(size_t(size));
            return data;
        }
        for (uint64_t left = padded; left > 0;) {
            const size_t n = size_t(std::min<uint64_t>(left, skip.size()));
            if (!readFully(skip.data(), n)) throw inputError(archive + ": truncated archive");
            left -= n;
        }
    }
    throw inputError(archive + ": no member '" + member + "' (or the archive is truncated)");
}

bool modelAvailable()
{
    if (const char* env = std::getenv("VPI_MODEL_MESH"); env && *env) return isFile(env);
    return isFile(kModelArchive);
}

openvdb::FloatGrid::Ptr model(double voxelsAcross, double halfWidth)
{
    openvdb::FloatGrid::Ptr grid;
    if (const char* env = std::getenv("VPI_MODEL_MESH"); env && *env) {
        grid = levelSetFromMesh(std::string(env), voxelsAcross, halfWidth);
    } else {
        if (!isFile(kModelArchive))
            throw inputError(std::string("samples: the real model needs ") + kModelArchive +
                             " (install the Debian package " + kModelPackage +
                             ") or VPI_MODEL_MESH set to a .off/.obj/.ply/.stl file");
        std::istringstream in(readTarGzMember(kModelArchive, kModelMember));
        const TriangleMesh mesh = readMesh(in, MeshFormat::Off, std::string(kModelArchive) + ":" + kModelMember);
        grid = levelSetFromMesh(mesh, voxelsAcross, halfWidth);
    }
    grid->setName("model");
    return grid;
}

} // namespace samples
} // namespace vpi
