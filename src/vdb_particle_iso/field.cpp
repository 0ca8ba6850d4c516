#include "vdb_particle_iso/field.h"

#include "vdb_particle_iso/error.h"

#include <openvdb/math/Stencils.h>
#include <openvdb/tree/LeafManager.h>

#include <cmath>
#include <sstream>

namespace vpi {

namespace {

/// World-space gradient at every active sample (paper, section 2: central differences at the
/// samples). Along an axis whose neighbour on one side lies outside the domain (a fog volume's
/// edge) the difference is one-sided; with no neighbour on either side that component is 0.
openvdb::Vec3SGrid::Ptr sampleGradients(const openvdb::FloatGrid& grid, bool levelSet)
{
    auto out = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.f));
    out->setTransform(grid.transform().copy());
    out->tree().topologyUnion(grid.tree());
    out->tree().voxelizeActiveTiles();

    const auto map = grid.transform().baseMap();
    openvdb::tree::LeafManager<openvdb::Vec3STree> leaves(out->tree());
    leaves.foreach([&](openvdb::Vec3STree::LeafNodeType& leaf, size_t) {
        openvdb::math::GradStencil<openvdb::FloatGrid> st(grid, 1.0);
        auto acc = grid.getConstAccessor();
        for (auto it = leaf.beginValueOn(); it; ++it) {
            const openvdb::Coord ijk = it.getCoord();
            st.moveTo(ijk);
            const double c = st.getValue<0, 0, 0>();
            const double lo[3] = {st.getValue<-1, 0, 0>(), st.getValue<0, -1, 0>(), st.getValue<0, 0, -1>()};
            const double hi[3] = {st.getValue<1, 0, 0>(), st.getValue<0, 1, 0>(), st.getValue<0, 0, 1>()};
            openvdb::Vec3d g;
            for (int a = 0; a < 3; ++a) {
                bool hasLo = true, hasHi = true;
                if (!levelSet) {
                    openvdb::Coord d(0);
                    d[a] = 1;
                    hasLo = acc.isValueOn(ijk - d);
                    hasHi = acc.isValueOn(ijk + d);
                }
                g[a] = hasLo && hasHi ? 0.5 * (hi[a] - lo[a])
                     : hasHi          ? hi[a] - c
                     : hasLo          ? c - lo[a]
                                      : 0.0;
            }
            it.setValue(openvdb::Vec3s(map->applyIJT(g, ijk.asVec3d())));
        }
    });
    return out;
}

} // namespace

Field::Field(const Volume& volume, double isovalue)
    : mGrid(volume.grid), mIso(isovalue), mLevelSet(volume.levelSet)
{
    if (!std::isfinite(isovalue)) {
        std::ostringstream os;
        os << "--iso: the isovalue must be a finite number, not " << isovalue;
        throw Error(Error::Kind::Settings, os.str());
    }
    const openvdb::Vec3d vs = mGrid->voxelSize();
    mVoxelLength = std::cbrt(vs[0] * vs[1] * vs[2]);
    {
        namespace m = openvdb::math;
        const openvdb::Name type = mGrid->transform().mapType();
        mAxisAligned = type == m::ScaleMap::mapType() || type == m::ScaleTranslateMap::mapType() ||
                       type == m::UniformScaleMap::mapType() ||
                       type == m::UniformScaleTranslateMap::mapType() ||
                       type == m::TranslationMap::mapType();
    }
    mGradient = sampleGradients(*mGrid, mLevelSet);
}

openvdb::BBoxd Field::worldBounds() const
{
    const openvdb::CoordBBox box = mGrid->evalActiveVoxelBoundingBox();
    return mGrid->transform().indexToWorld(box);
}

Field::Sampler::Sampler(const Field& field)
    : mField(&field), mValues(field.mGrid->getConstAccessor()),
      mGradients(field.mGradient->getConstAccessor())
{
    // The scale and translate maps are applied inline, with the same arithmetic as their
    // applyInverseMap(); any other map goes through the virtual call.
    using namespace openvdb::math;
    const Transform& xf = field.transform();
    if (const auto m = xf.constMap<UniformScaleTranslateMap>()) {
        mMapKind = 2; mInvScale = m->getInvScale(); mTranslation = m->getTranslation();
    } else if (const auto m = xf.constMap<ScaleTranslateMap>()) {
        mMapKind = 2; mInvScale = m->getInvScale(); mTranslation = m->getTranslation();
    } else if (const auto m = xf.constMap<UniformScaleMap>()) {
        mMapKind = 1; mInvScale = m->getInvScale();
    } else if (const auto m = xf.constMap<ScaleMap>()) {
        mMapKind = 1; mInvScale = m->getInvScale();
    }
}

namespace {

/// int(std::floor(x)) without the library call (same result wherever both are defined).
inline int floorToInt(double x)
{
    const int i = int(x);
    return x < double(i) ? i - 1 : i;
}

using FloatLeaf = openvdb::FloatTree::LeafNodeType;
using Vec3SLeaf = openvdb::Vec3STree::LeafNodeType;

/// Offset of corner k = dx + 2 dy + 4 dz from the cell's lower corner, inside an 8^3 leaf.
constexpr openvdb::Index kCornerOffset[8] = {0, 64, 8, 72, 1, 65, 9, 73};

} // namespace

inline Field::Vec3d Field::Sampler::toIndex(const Vec3d& xyz) const
{
    switch (mMapKind) {
    case 1: return Vec3d(xyz[0] * mInvScale[0], xyz[1] * mInvScale[1], xyz[2] * mInvScale[2]);
    case 2:
        return Vec3d((xyz[0] - mTranslation[0]) * mInvScale[0],
                     (xyz[1] - mTranslation[1]) * mInvScale[1],
                     (xyz[2] - mTranslation[2]) * mInvScale[2]);
    default: return mField->mGrid->transform().worldToIndex(xyz);
    }
}

const Field::Sampler::Block& Field::Sampler::block(const openvdb::Coord& origin, bool withGradient)
{
    // (x + 3y + 9z) / 8 mod 16: the eight blocks around any cell get distinct slots.
    const unsigned slot = (unsigned(origin[0] >> 3) + 3u * unsigned(origin[1] >> 3) +
                           9u * unsigned(origin[2] >> 3)) & unsigned(kBlocks - 1);
    Block& b = mBlocks[slot];
    if (!b.valid || b.origin != origin) {
        b.origin = origin;
        b.valid = true;
        b.gradients = false;
        if (const FloatLeaf* leaf = mValues.probeConstLeaf(origin)) {
            b.values = leaf->buffer().data();
            b.mask = &leaf->getValueMask();
        } else {
            // A tile or the background covers the whole block: one value, one state.
            b.values = nullptr;
            b.mask = nullptr;
            b.tileOn = mValues.probeValue(origin, b.tileValue);
        }
    }
    if (withGradient && !b.gradients) {
        b.gradients = true;
        if (const Vec3SLeaf* leaf = mGradients.probeConstLeaf(origin)) {
            b.grads = leaf->buffer().data();
        } else {
            b.grads = nullptr;
            b.tileGrad = mGradients.getValue(origin);
        }
    }
    return b;
}

void Field::Sampler::loadCell(const openvdb::Coord& c, bool withGradient)
{
    const bool sameCell = mLoaded > 0 && c == mCell;
    const bool needValues = !sameCell;
    const bool needGradients = withGradient && (!sameCell || mLoaded < 2);
    // The cache hit, inline; block() fills a slot on a miss.
    auto blockOf = [this, needGradients](const openvdb::Coord& origin) -> const Block& {
        const Block& b = mBlocks[(unsigned(origin[0] >> 3) + 3u * unsigned(origin[1] >> 3) +
                                  9u * unsigned(origin[2] >> 3)) & unsigned(kBlocks - 1)];
        if (b.valid && b.origin == origin && (b.gradients || !needGradients)) return b;
        return block(origin, needGradients);
    };
    if ((c[0] & 7) != 7 && (c[1] & 7) != 7 && (c[2] & 7) != 7) {
        // All eight corners in one 8^3 block.
        const Block& b = blockOf(openvdb::Coord(c[0] & ~7, c[1] & ~7, c[2] & ~7));
        const openvdb::Index base = FloatLeaf::coordToOffset(c);
        if (needValues) {
            if (b.values) {
                unsigned active = 0;
                for (int k = 0; k < 8; ++k) {
                    const openvdb::Index o = base + kCornerOffset[k];
                    mV[k] = b.values[o];
                    active |= unsigned(b.mask->isOn(o)) << k;
                }
                mActive = active;
            } else {
                for (float& x : mV) x = b.tileValue;
                mActive = b.tileOn ? 0xffu : 0u;
            }
        }
        if (needGradients) {
            if (b.grads) for (int k = 0; k < 8; ++k) mG[k] = b.grads[base + kCornerOffset[k]];
            else for (openvdb::Vec3s& x : mG) x = b.tileGrad;
        }
    } else {
        // The cell straddles block faces: corner by corner, each from its own block.
        unsigned active = 0;
        for (int k = 0; k < 8; ++k) {
            const openvdb::Coord ck = c.offsetBy(k & 1, (k >> 1) & 1, (k >> 2) & 1);
            const Block& b = blockOf(openvdb::Coord(ck[0] & ~7, ck[1] & ~7, ck[2] & ~7));
            const openvdb::Index o = FloatLeaf::coordToOffset(ck);
            if (needValues) {
                if (b.values) {
                    mV[k] = b.values[o];
                    active |= unsigned(b.mask->isOn(o)) << k;
                } else {
                    mV[k] = b.tileValue;
                    active |= unsigned(b.tileOn) << k;
                }
            }
            if (needGradients) mG[k] = b.grads ? b.grads[o] : b.tileGrad;
        }
        if (needValues) mActive = active;
    }
    mCell = c;
    mLoaded = withGradient ? 2 : (sameCell ? mLoaded : 1);
}

template<bool WithGradient>
bool Field::Sampler::eval(const Vec3d& xyz, double* F, Vec3d* gradient)
{
    const Vec3d p = toIndex(xyz);
    const openvdb::Coord i0(floorToInt(p[0]), floorToInt(p[1]), floorToInt(p[2]));
    const double t[3] = {p[0] - i0[0], p[1] - i0[1], p[2] - i0[2]};
    if (mLoaded < (WithGradient ? 2 : 1) || i0 != mCell) loadCell(i0, WithGradient);

    // Corner k = dx + 2 dy + 4 dz has weight (wx[dx] * wy[dy]) * wz[dz].
    const double wx[2] = {1.0 - t[0], t[0]}, wy[2] = {1.0 - t[1], t[1]}, wz[2] = {1.0 - t[2], t[2]};
    const double wxy[4] = {wx[0] * wy[0], wx[1] * wy[0], wx[0] * wy[1], wx[1] * wy[1]};
    double w[8];
    bool anyZero = false;
    for (int k = 0; k < 8; ++k) {
        w[k] = wxy[k & 3] * wz[k >> 2];
        anyZero |= w[k] == 0.0;
    }
    double value = 0.0;
    double gx = 0.0, gy = 0.0, gz = 0.0;
    if (!anyZero) {
        // The usual case, without branches: every corner has weight and is read.
        if (!mField->mLevelSet && mActive != 0xffu) return false;
        for (int k = 0; k < 8; ++k) {
            value += w[k] * double(mV[k]);
            if (WithGradient) {
                gx += w[k] * double(mG[k][0]);
                gy += w[k] * double(mG[k][1]);
                gz += w[k] * double(mG[k][2]);
            }
        }
    } else {
        const bool checkDomain = !mField->mLevelSet;
        for (int k = 0; k < 8; ++k) {
            if (w[k] == 0.0) continue;   // a corner with no weight is not read (exact faces of the domain)
            if (checkDomain && !((mActive >> k) & 1u)) return false;
            value += w[k] * double(mV[k]);
            if (WithGradient) {
                gx += w[k] * double(mG[k][0]);
                gy += w[k] * double(mG[k][1]);
                gz += w[k] * double(mG[k][2]);
            }
        }
    }
    if (F) *F = value - mField->mIso;
    if (WithGradient) *gradient = Vec3d(gx, gy, gz);
    return true;
}

bool Field::Sampler::sample(const Vec3d& xyz, double& F, Vec3d& gradient)
{
    return eval<true>(xyz, &F, &gradient);
}

bool Field::Sampler::value(const Vec3d& xyz, double& F) { return eval<false>(xyz, &F, nullptr); }

bool Field::Sampler::inDomain(const Vec3d& xyz)
{
    return !mField->mLevelSet ? eval<false>(xyz, nullptr, nullptr) : true;
}

} // namespace vpi
