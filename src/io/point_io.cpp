// point_io.cpp — Particles -> PointDataGrid -> .vdb; see point_io.h.
#include "vdb_particle_iso/point_io.h"

#include "vdb_particle_iso/atomic_file.h"
#include "vdb_particle_iso/error.h"

#include <openvdb/io/Archive.h>
#include <openvdb/points/PointAttribute.h>
#include <openvdb/points/PointConversion.h>
#include <openvdb/tools/PointIndexGrid.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <ostream>
#include <sstream>
#include <vector>

namespace vpi {

namespace {

/// Point voxel edge = kPointsVoxelFactor * median(sigma), ~8 particles per voxel (point_io.h).
constexpr double kPointsVoxelFactor = 4.0;

void validate(const Particles& p)
{
    const std::size_t n = p.positions.size();
    if (p.normals.size() != n || p.radius.size() != n || p.curvature.size() != n) {
        throw Error(Error::Kind::Internal, "particle arrays differ in length (positions "
            + std::to_string(n) + ", normals " + std::to_string(p.normals.size()) + ", radius "
            + std::to_string(p.radius.size()) + ", curvature " + std::to_string(p.curvature.size()) + ")");
    }
    for (std::size_t i = 0; i < n; ++i) {
        const auto& x = p.positions[i];
        if (!std::isfinite(x[0]) || !std::isfinite(x[1]) || !std::isfinite(x[2])) {
            throw Error(Error::Kind::Internal, "particle " + std::to_string(i) + " has a non-finite position");
        }
    }
}

/// Median of the positive finite radii, or 0 when there is none.
double medianRadius(const Particles& p)
{
    std::vector<double> r;
    r.reserve(p.radius.size());
    for (double x : p.radius) {
        if (std::isfinite(x) && x > 0.0) r.push_back(x);
    }
    if (r.empty()) return 0.0;
    const auto mid = r.begin() + long(r.size() / 2);
    std::nth_element(r.begin(), mid, r.end());
    return *mid;
}

/// io::Archive::write() on a stream we own (memory, so that the UUID can be replaced before the
/// bytes reach the file). Same bytes as io::File.
class StreamArchive : public openvdb::io::Archive
{
public:
    void writeTo(std::ostream& os, const openvdb::GridCPtrVec& grids) const
    {
        openvdb::io::Archive::write(os, grids, /*seekable=*/true, openvdb::MetaMap());
    }
};

/// Where io::Archive puts the file's UUID (36 characters, 8-4-4-4-12 hex digits): after the
/// magic number (8 bytes), the file format and library versions (3 x 4 bytes) and the
/// grid-offsets flag (1 byte).
constexpr std::size_t kUuidOffset = 21;
constexpr std::size_t kUuidLength = 36;

__extension__ typedef unsigned __int128 Hash128;

/// 128-bit FNV-1a of @a bytes except the UUID.
Hash128 hashOutsideUuid(const std::string& bytes)
{
    const Hash128 prime = (Hash128(1) << 88) + 0x13B;
    Hash128 h = (Hash128(0x6C62272E07BB0142ull) << 64) | 0x62B821756295C58Dull;
    for (std::size_t i = 0; i < bytes.size(); ++i) {
        if (i == kUuidOffset) i += kUuidLength;
        if (i >= bytes.size()) break;
        h ^= static_cast<unsigned char>(bytes[i]);
        h *= prime;
    }
    return h;
}

/// Replace the archive's random UUID in @a bytes by one derived from the other bytes.
void stampContentUuid(std::string& bytes)
{
    const auto dash = [&](std::size_t k) { return bytes[kUuidOffset + k] == '-'; };
    if (bytes.size() < kUuidOffset + kUuidLength || !dash(8) || !dash(13) || !dash(18) || !dash(23)) {
        throw Error(Error::Kind::Internal, "the OpenVDB archive header has no UUID at byte "
            + std::to_string(kUuidOffset));
    }
    Hash128 h = hashOutsideUuid(bytes);
    unsigned char b[16];
    for (int k = 15; k >= 0; --k, h >>= 8) b[k] = static_cast<unsigned char>(h);
    b[6] = static_cast<unsigned char>((b[6] & 0x0F) | 0x80);   // version 8: custom
    b[8] = static_cast<unsigned char>((b[8] & 0x3F) | 0x80);   // variant RFC 9562
    static const char* hex = "0123456789abcdef";
    std::size_t pos = kUuidOffset;
    for (int k = 0; k < 16; ++k) {
        if (k == 4 || k == 6 || k == 8 || k == 10) ++pos;   // keep the dash
        bytes[pos++] = hex[b[k] >> 4];
        bytes[pos++] = hex[b[k] & 0x0F];
    }
}

/// Every attribute has a value per particle and a name of its own.
void validate(const std::vector<VertexAttribute>& attributes, std::size_t n)
{
    std::vector<std::string> names{"P", "N", "pscale", "curvature"};
    for (const VertexAttribute& a : attributes) {
        if (!a.fits(n)) {
            throw Error(Error::Kind::Internal, "point attribute '" + a.name + "' has " +
                std::to_string(a.values.size()) + " values for " + std::to_string(n) +
                " particles of " + std::to_string(a.components) + " components");
        }
        if (a.name.empty() || std::find(names.begin(), names.end(), a.name) != names.end()) {
            throw Error(Error::Kind::InvalidSetting, "point attribute name '" + a.name +
                "' is empty or already taken (P, N, pscale, curvature and the other attributes)");
        }
        names.push_back(a.name);
    }
}

openvdb::points::PointDataGrid::Ptr buildGrid(const Particles& particles,
    const openvdb::math::Transform& fieldTransform, const std::vector<VertexAttribute>& attributes)
{
    using namespace openvdb;
    const math::Transform::Ptr xform = pointGridTransform(particles, fieldTransform);

    const points::PointAttributeVector<Vec3d> positions(particles.positions);
    const tools::PointIndexGrid::Ptr indexGrid =
        tools::createPointIndexGrid<tools::PointIndexGrid>(positions, *xform);
    points::PointDataGrid::Ptr grid =
        points::createPointDataGrid<points::NullCodec, points::PointDataGrid>(*indexGrid, positions, *xform);
    grid->setName("particles");

    const std::size_t n = particles.size();
    std::vector<Vec3f> normals(n);
    std::vector<float> pscale(n), curvature(n);
    for (std::size_t i = 0; i < n; ++i) {
        normals[i] = Vec3f(particles.normals[i]);
        pscale[i] = static_cast<float>(particles.radius[i]);
        curvature[i] = static_cast<float>(particles.curvature[i]);
    }
    auto& tree = grid->tree();
    const auto& indexTree = indexGrid->tree();
    points::appendAttribute<Vec3f>(tree, "N");
    points::populateAttribute(tree, indexTree, "N", points::PointAttributeVector<Vec3f>(normals));
    points::appendAttribute<float>(tree, "pscale");
    points::populateAttribute(tree, indexTree, "pscale", points::PointAttributeVector<float>(pscale));
    points::appendAttribute<float>(tree, "curvature");
    points::populateAttribute(tree, indexTree, "curvature", points::PointAttributeVector<float>(curvature));
    for (const VertexAttribute& a : attributes) {
        if (a.components == 1) {
            points::appendAttribute<float>(tree, a.name);
            points::populateAttribute(tree, indexTree, a.name, points::PointAttributeVector<float>(a.values));
        } else {
            std::vector<Vec3f> v(n);
            for (std::size_t i = 0; i < n; ++i) v[i] = Vec3f(a.values[3 * i], a.values[3 * i + 1], a.values[3 * i + 2]);
            points::appendAttribute<Vec3f>(tree, a.name);
            points::populateAttribute(tree, indexTree, a.name, points::PointAttributeVector<Vec3f>(v));
        }
    }
    return grid;
}

} // namespace

openvdb::math::Transform::Ptr pointGridTransform(const Particles& particles,
    const openvdb::math::Transform& fieldTransform)
{
    const double target = kPointsVoxelFactor * medianRadius(particles);
    if (fieldTransform.isLinear()) {
        const openvdb::Vec3d vs = fieldTransform.voxelSize();
        const double fieldVoxel = std::min({vs[0], vs[1], vs[2]});
        double k = 1.0;
        if (target > 0.0 && fieldVoxel > 0.0) k = std::max(1.0, std::round(target / fieldVoxel));
        openvdb::math::Transform::Ptr xform = fieldTransform.copy();
        if (k != 1.0) xform->preScale(k);
        return xform;
    }
    double edge = target;
    if (!(edge > 0.0)) {
        const openvdb::Vec3d vs = fieldTransform.voxelSize();
        edge = std::min({vs[0], vs[1], vs[2]});
    }
    if (!(edge > 0.0) || !std::isfinite(edge)) edge = 1.0;
    return openvdb::math::Transform::createLinearTransform(edge);
}

openvdb::points::PointDataGrid::Ptr makePointDataGrid(const Particles& particles,
    const openvdb::math::Transform& fieldTransform, const std::vector<VertexAttribute>& attributes)
{
    validate(particles);
    validate(attributes, particles.size());
    openvdb::initialize();   // the attribute types must be registered; idempotent
    try {
        return buildGrid(particles, fieldTransform, attributes);
    } catch (const openvdb::Exception& e) {
        throw Error(Error::Kind::Internal, std::string("cannot build the particles PointDataGrid: ") + e.what());
    }
}

void writePoints(std::ostream& os, const Particles& particles,
    const openvdb::math::Transform& fieldTransform, const std::vector<VertexAttribute>& attributes)
{
    const openvdb::points::PointDataGrid::Ptr grid = makePointDataGrid(particles, fieldTransform, attributes);
    std::ostringstream archive(std::ios::out | std::ios::binary);
    try {
        StreamArchive().writeTo(archive, openvdb::GridCPtrVec{grid});
    } catch (const openvdb::Exception& e) {
        throw Error(Error::Kind::Internal, std::string("cannot encode the particles PointDataGrid: ") + e.what());
    }
    std::string bytes = std::move(archive).str();
    stampContentUuid(bytes);
    os.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

void writePoints(const std::string& path, const Particles& particles,
    const openvdb::math::Transform& fieldTransform, const std::vector<VertexAttribute>& attributes)
{
    // Build before touching the file system: a bad particle set leaves no file.
    std::ostringstream bytes(std::ios::out | std::ios::binary);
    writePoints(bytes, particles, fieldTransform, attributes);
    const std::string content = std::move(bytes).str();
    writeFileAtomically(path, [&](std::ostream& os) {
        os.write(content.data(), static_cast<std::streamsize>(content.size()));
    });
}

} // namespace vpi
