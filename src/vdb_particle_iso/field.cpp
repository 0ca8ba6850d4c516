#include "vdb_particle_iso/field.h"

#include "vdb_particle_iso/error.h"

#include <openvdb/math/Stencils.h>
#include <openvdb/tree/LeafManager.h>

#include <cmath>
#include <sstream>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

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

void Field::Sampler::loadCell(const openvdb::Coord& c, unsigned need)
{
    const bool sameCell = mLoaded != 0 && c == mCell;
    if (!sameCell) mLoaded = 0;
    const bool needValues = (need & kValues) && !(mLoaded & kValues);
    const bool needGradients = (need & kGradients) && !(mLoaded & kGradients);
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
                    mC[k][0] = b.values[o];
                    active |= unsigned(b.mask->isOn(o)) << k;
                }
                mActive = active;
            } else {
                for (auto& x : mC) x[0] = b.tileValue;
                mActive = b.tileOn ? 0xffu : 0u;
            }
        }
        if (needGradients) {
            if (b.grads) {
                for (int k = 0; k < 8; ++k) {
                    const openvdb::Vec3s& g = b.grads[base + kCornerOffset[k]];
                    mC[k][1] = g[0]; mC[k][2] = g[1]; mC[k][3] = g[2];
                }
            } else {
                for (auto& x : mC) { x[1] = b.tileGrad[0]; x[2] = b.tileGrad[1]; x[3] = b.tileGrad[2]; }
            }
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
                    mC[k][0] = b.values[o];
                    active |= unsigned(b.mask->isOn(o)) << k;
                } else {
                    mC[k][0] = b.tileValue;
                    active |= unsigned(b.tileOn) << k;
                }
            }
            if (needGradients) {
                const openvdb::Vec3s& g = b.grads ? b.grads[o] : b.tileGrad;
                mC[k][1] = g[0]; mC[k][2] = g[1]; mC[k][3] = g[2];
            }
        }
        if (needValues) mActive = active;
    }
    mCell = c;
    mLoaded |= need;
}

namespace {

/// acc[0..3] += w * row[0..3] in double precision: the same products and sums, lane by lane,
/// as four scalar accumulations (SSE2 has no fused multiply-add, so no rounding changes).
inline void accumulate(double w, const float* row, double* acc)
{
#if defined(__SSE2__)
    const __m128 r = _mm_load_ps(row);
    const __m128d wk = _mm_set1_pd(w);
    _mm_storeu_pd(acc, _mm_add_pd(_mm_loadu_pd(acc), _mm_mul_pd(wk, _mm_cvtps_pd(r))));
    _mm_storeu_pd(acc + 2, _mm_add_pd(_mm_loadu_pd(acc + 2),
                                      _mm_mul_pd(wk, _mm_cvtps_pd(_mm_movehl_ps(r, r)))));
#else
    for (int c = 0; c < 4; ++c) acc[c] += w * double(row[c]);
#endif
}

} // namespace

template<bool WithValue, bool WithGradient>
bool Field::Sampler::eval(const Vec3d& xyz, double* F, Vec3d* gradient)
{
    const Vec3d p = toIndex(xyz);
    const openvdb::Coord i0(floorToInt(p[0]), floorToInt(p[1]), floorToInt(p[2]));
    const double t[3] = {p[0] - i0[0], p[1] - i0[1], p[2] - i0[2]};
    // Values (and active states) are needed for F, and for the domain test of a fog volume.
    const unsigned need = (WithValue || !mField->mLevelSet ? kValues : 0u) |
                          (WithGradient ? kGradients : 0u);
    if ((mLoaded & need) != need || i0 != mCell) loadCell(i0, need);

    // Corner k = dx + 2 dy + 4 dz has weight (wx[dx] * wy[dy]) * wz[dz].
    const double wx[2] = {1.0 - t[0], t[0]}, wy[2] = {1.0 - t[1], t[1]}, wz[2] = {1.0 - t[2], t[2]};
    const double wxy[4] = {wx[0] * wy[0], wx[1] * wy[0], wx[0] * wy[1], wx[1] * wy[1]};
    double w[8];
    bool anyZero = false;
    for (int k = 0; k < 8; ++k) {
        w[k] = wxy[k & 3] * wz[k >> 2];
        anyZero |= w[k] == 0.0;
    }
    // acc = (value, gx, gy, gz); each is the sum over k of w[k] * corner, in the order of k.
    double acc[4] = {0.0, 0.0, 0.0, 0.0};
    if (!anyZero) {
        // The usual case, without branches: every corner has weight and is read.
        if (!mField->mLevelSet && mActive != 0xffu) return false;
        if (WithGradient) {
            for (int k = 0; k < 8; ++k) accumulate(w[k], mC[k], acc);
        } else {
            for (int k = 0; k < 8; ++k) acc[0] += w[k] * double(mC[k][0]);
        }
    } else {
        const bool checkDomain = !mField->mLevelSet;
        for (int k = 0; k < 8; ++k) {
            if (w[k] == 0.0) continue;   // a corner with no weight is not read (exact faces of the domain)
            if (checkDomain && !((mActive >> k) & 1u)) return false;
            if (WithGradient) accumulate(w[k], mC[k], acc);
            else acc[0] += w[k] * double(mC[k][0]);
        }
    }
    if (WithValue && F) *F = acc[0] - mField->mIso;
    if (WithGradient) *gradient = Vec3d(acc[1], acc[2], acc[3]);
    return true;
}

bool Field::Sampler::sample(const Vec3d& xyz, double& F, Vec3d& gradient)
{
    return eval<true, true>(xyz, &F, &gradient);
}

bool Field::Sampler::value(const Vec3d& xyz, double& F)
{
    return eval<true, false>(xyz, &F, nullptr);
}

bool Field::Sampler::gradient(const Vec3d& xyz, Vec3d& gradient)
{
    return eval<false, true>(xyz, nullptr, &gradient);
}

bool Field::Sampler::inDomain(const Vec3d& xyz)
{
    return !mField->mLevelSet ? eval<true, false>(xyz, nullptr, nullptr) : true;
}

} // namespace vpi
