#include "vdb_particle_iso/field.h"

#include "vdb_particle_iso/error.h"

#include <openvdb/math/Stencils.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <sstream>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace vpi {

namespace {

/// World-space gradient at every active sample (paper, section 2: central differences at the
/// samples) and, for a fog volume or an open boundary, at every inactive voxel that shares a cell
/// with an active one (field.h, Gradients). With @a open, an active voxel's difference is
/// one-sided towards an inactive neighbour (0 with none on either side), and the edge of the data
/// goes into @a edge (field.h, Domain): the pieces of the shell that hold a face neighbour of an
/// active voxel on the other side of @a iso.
openvdb::Vec3SGrid::Ptr sampleGradients(const openvdb::FloatGrid& grid, bool levelSet, bool open,
                                        double iso, openvdb::MaskTree& edge,
                                        const Progress& progress)
{
    auto out = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.f));
    out->setTransform(grid.transform().copy());
    out->tree().topologyUnion(grid.tree());
    out->tree().voxelizeActiveTiles();
    if (!levelSet || open) {
        // The inactive corners of every cell with an active corner. Serial: threaded, the
        // dilation cost more than it saved on the sample volumes; the tree has no tiles left to
        // expand.
        openvdb::tools::dilateActiveValues(out->tree(), 1, openvdb::tools::NN_FACE_EDGE_VERTEX,
                                           openvdb::tools::IGNORE_TILES, /*threaded=*/false);
    }

    const auto map = grid.transform().baseMap();
    openvdb::tree::LeafManager<openvdb::Vec3STree> leaves(out->tree());
    std::vector<openvdb::util::NodeMask<3>> edges(leaves.leafCount());   // per leaf
    const auto gradientsOf = [&](openvdb::Vec3STree::LeafNodeType& leaf, size_t n) {
        openvdb::math::GradStencil<openvdb::FloatGrid> st(grid, 1.0);
        auto acc = grid.getConstAccessor();
        for (auto it = leaf.beginValueOn(); it; ++it) {
            const openvdb::Coord ijk = it.getCoord();
            // An open boundary: an inactive voxel that is a face neighbour of an active voxel on
            // the other side of the isovalue is where the surface runs out of the data.
            const bool inactive = !acc.isValueOn(ijk);
            if (open && inactive) {
                const bool below = acc.getValue(ijk) < iso;
                for (int k = 0; k < 6; ++k) {
                    openvdb::Coord nb = ijk;
                    nb[k / 2] += k % 2 ? 1 : -1;
                    float v;
                    if (acc.probeValue(nb, v) && (v < iso) != below) {
                        edges[n].setOn(it.pos());
                        break;
                    }
                }
            }
            st.moveTo(ijk);
            const double c = st.getValue<0, 0, 0>();
            const double lo[3] = {st.getValue<-1, 0, 0>(), st.getValue<0, -1, 0>(), st.getValue<0, 0, -1>()};
            const double hi[3] = {st.getValue<1, 0, 0>(), st.getValue<0, 1, 0>(), st.getValue<0, 0, 1>()};
            openvdb::Vec3d g;
            for (int a = 0; a < 3; ++a) {
                bool hasLo = true, hasHi = true;
                if (open && !inactive) {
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
    };
    // Batches of leaves (about a million voxels each), the progress told after each.
    inBatches(leaves.leafCount(), 2048, "gradients", progress, [&](std::size_t begin, std::size_t end) {
        tbb::parallel_for(tbb::blocked_range<std::size_t>(begin, end),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                              for (std::size_t n = r.begin(); n != r.end(); ++n)
                                  gradientsOf(leaves.leaf(n), n);
                          });
    });
    for (std::size_t n = 0; n < leaves.leafCount(); ++n)
        if (!edges[n].isOff()) edge.touchLeaf(leaves.leaf(n).origin())->setValueMask(edges[n]);
    if (edge.empty()) return out;

    // From the crossings, the whole of their pieces of the shell (face-connected; the shell of a
    // box is one piece, its edges and corners included): a flood fill, whose result is the same
    // set in any order.
    std::vector<openvdb::Coord> stack;
    for (auto it = edge.cbeginValueOn(); it; ++it) stack.push_back(it.getCoord());
    auto shell = out->getConstAccessor();
    auto active = grid.getConstAccessor();
    openvdb::tree::ValueAccessor<openvdb::MaskTree> marked(edge);
    while (!stack.empty()) {
        const openvdb::Coord c = stack.back();
        stack.pop_back();
        for (int k = 0; k < 6; ++k) {
            openvdb::Coord nb = c;
            nb[k / 2] += k % 2 ? 1 : -1;
            if (marked.isValueOn(nb) || !shell.isValueOn(nb) || active.isValueOn(nb)) continue;
            marked.setValueOn(nb);
            stack.push_back(nb);
        }
    }
    return out;
}

} // namespace

Field::Field(const Volume& volume, double isovalue, Boundary boundary, const Progress& progress)
    : mGrid(volume.grid), mIso(isovalue), mLevelSet(volume.levelSet),
      mOpen(boundary == Boundary::Open ||
            (boundary == Boundary::Auto && volume.dense && !volume.levelSet)),
      mOutsideSign((volume.levelSet ? 1.0 : -1.0) * (volume.inverted ? -1.0 : 1.0))
{
    if (!std::isfinite(isovalue)) {
        std::ostringstream os;
        os << "ExtractSettings::isovalue must be a finite number, not " << isovalue;
        throw Error(Error::Kind::InvalidSetting, os.str());
    }
    if (mLevelSet && std::abs(isovalue) == std::abs(double(mGrid->background()))) {
        // A level set's inactive values are +-background, the ends of its narrow band: like an
        // isovalue outside the values (extract.cpp), no surface there.
        std::ostringstream os;
        os << "level set '" << volume.gridName << "' has no isosurface at ExtractSettings::isovalue " << isovalue
           << ": that is the end of its narrow band, the value of its inactive voxels";
        throw Error(Error::Kind::InvalidInput, os.str());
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
    mEdge = openvdb::MaskGrid::create(false);
    mEdge->setTransform(mGrid->transform().copy());
    const openvdb::Vec3SGrid::Ptr gradients = sampleGradients(*mGrid, mLevelSet, mOpen, mIso, mEdge->tree(), progress);
    mHasEdge = !mEdge->tree().empty();

    // The corner rows (field.h): per gradient leaf, (value, gradient) of every voxel; the
    // gradient grid is dropped at the end of this constructor.
    std::vector<const openvdb::Vec3STree::LeafNodeType*> leaves;
    gradients->tree().getNodes(leaves);
    constexpr std::size_t kVoxels = openvdb::Vec3STree::LeafNodeType::SIZE;
    mRows.resize(leaves.size() * kVoxels * 4);
    mRowIndex = openvdb::Int32Grid::create(-1);
    for (std::size_t l = 0; l < leaves.size(); ++l)
        mRowIndex->tree().addTile(1, leaves[l]->origin(), openvdb::Int32(l), true);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size()),
        [&](const tbb::blocked_range<std::size_t>& r) {
            auto values = mGrid->getConstAccessor();
            for (std::size_t l = r.begin(); l != r.end(); ++l) {
                const auto& leaf = *leaves[l];
                float* rows = mRows.data() + l * kVoxels * 4;
                const openvdb::FloatTree::LeafNodeType* vleaf = values.probeConstLeaf(leaf.origin());
                const float tile = vleaf ? 0.f : values.getValue(leaf.origin());
                for (openvdb::Index v = 0; v < kVoxels; ++v) {
                    const openvdb::Vec3s& g = leaf.getValue(v);
                    rows[4 * v] = vleaf ? vleaf->getValue(v) : tile;
                    rows[4 * v + 1] = g[0];
                    rows[4 * v + 2] = g[1];
                    rows[4 * v + 3] = g[2];
                }
            }
        });
}

openvdb::Vec3s Field::storedGradient(const openvdb::Coord& ijk) const
{
    const openvdb::Coord origin(ijk[0] & ~7, ijk[1] & ~7, ijk[2] & ~7);
    openvdb::Int32 row;
    if (!mRowIndex->tree().probeValue(origin, row)) return openvdb::Vec3s(0.f);
    const openvdb::Index v = openvdb::Vec3STree::LeafNodeType::coordToOffset(ijk);
    const float* r = mRows.data() + (std::size_t(row) * openvdb::Vec3STree::LeafNodeType::SIZE + v) * 4;
    return openvdb::Vec3s(r[1], r[2], r[3]);
}

std::size_t Field::memoryBytes() const
{
    return std::size_t(mGrid->memUsage()) + mRows.size() * sizeof(float) +
           std::size_t(mRowIndex->memUsage()) + std::size_t(mEdge->memUsage());
}

std::size_t Field::rowBytesAtLeast(const openvdb::FloatGrid& grid)
{
    // One row block per leaf and per leaf-sized piece of an active tile (sampleGradients
    // voxelizes the tiles); the dilation of a fog volume adds more.
    constexpr std::size_t kLeafVoxels = openvdb::FloatTree::LeafNodeType::SIZE;
    const std::size_t tileVoxels = std::size_t(grid.tree().activeTileCount()) > 0
        ? std::size_t(grid.tree().activeVoxelCount() - grid.tree().activeLeafVoxelCount())
        : 0;
    const std::size_t blocks = std::size_t(grid.tree().leafCount()) + tileVoxels / kLeafVoxels;
    return blocks * kLeafVoxels * 4 * sizeof(float);
}

openvdb::BBoxd Field::worldBounds() const
{
    const openvdb::CoordBBox box = mGrid->evalActiveVoxelBoundingBox();
    return mGrid->transform().indexToWorld(box);
}

Field::Sampler::Sampler(const Field& field)
    : mField(&field), mValues(field.mGrid->getConstAccessor()),
      mRowIndex(field.mRowIndex->getConstAccessor()), mEdges(field.mEdge->getConstAccessor())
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

/// Index coordinates are sampled within +-2^30 only: there a cell's corners, the origins of
/// its blocks and the edge search box stay far inside the int range. A position beyond (or NaN,
/// which a runaway step can make) is outside the domain of every field, a level set's included.
constexpr double kIndexLimit = 1073741824.0;

inline bool inIndexRange(const openvdb::Vec3d& p)
{
    return std::abs(p[0]) < kIndexLimit && std::abs(p[1]) < kIndexLimit &&
           std::abs(p[2]) < kIndexLimit;
}

/// int(std::floor(x)) without the library call, for |x| < kIndexLimit.
inline int floorToInt(double x)
{
    const int i = int(x);
    return x < double(i) ? i - 1 : i;
}

using FloatLeaf = openvdb::FloatTree::LeafNodeType;
using Vec3SLeaf = openvdb::Vec3STree::LeafNodeType;

/// Offset of corner k = dx + 2 dy + 4 dz from the cell's lower corner, inside an 8^3 leaf.
constexpr openvdb::Index kCornerOffset[8] = {0, 64, 8, 72, 1, 65, 9, 73};

/// dst[0..3] = src[0..3], widened to double (exact).
inline void setRow(double* dst, const float* src)
{
#if defined(__SSE2__)
    // Two floats at a time (dst is 16-byte aligned).
    const __m128 f = _mm_loadu_ps(src);
    _mm_store_pd(dst, _mm_cvtps_pd(f));
    _mm_store_pd(dst + 2, _mm_cvtps_pd(_mm_movehl_ps(f, f)));
#else
    for (int c = 0; c < 4; ++c) dst[c] = src[c];
#endif
}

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

const Field::Sampler::Block& Field::Sampler::block(const openvdb::Coord& origin)
{
    // (x + 3y + 9z) / 8 mod 16: the eight blocks around any cell get distinct slots.
    const unsigned slot = (unsigned(origin[0] >> 3) + 3u * unsigned(origin[1] >> 3) +
                           9u * unsigned(origin[2] >> 3)) & unsigned(kBlocks - 1);
    Block& b = mBlocks[slot];
    if (b.valid && b.origin == origin) return b;
    b.origin = origin;
    b.valid = true;
    const auto* edge = mField->mHasEdge ? mEdges.probeConstLeaf(origin) : nullptr;
    b.edge = edge ? &edge->getValueMask() : nullptr;
    openvdb::Int32 row;
    if (mRowIndex.probeValue(origin, row)) {
        b.rows = mField->mRows.data() + std::size_t(row) * (Vec3SLeaf::SIZE * 4);
    } else {
        // No rows, so no value leaf either (the rows cover the value grid's leaves and more):
        // one row for the block, its value and no gradient.
        b.rows = nullptr;
        b.tileRow[0] = mValues.getValue(origin);
        b.tileRow[1] = b.tileRow[2] = b.tileRow[3] = 0.f;
    }
    return b;
}

void Field::Sampler::loadCell(const openvdb::Coord& c)
{
    const bool fog = mField->mHasEdge;   // the edge voxels are needed for the domain test
    // The cache hit, inline; block() fills a slot on a miss.
    auto blockOf = [this](const openvdb::Coord& origin) -> const Block& {
        const Block& b = mBlocks[(unsigned(origin[0] >> 3) + 3u * unsigned(origin[1] >> 3) +
                                  9u * unsigned(origin[2] >> 3)) & unsigned(kBlocks - 1)];
        if (b.valid && b.origin == origin) return b;
        return block(origin);
    };
    const unsigned lx = unsigned(c[0]) & 7u, ly = unsigned(c[1]) & 7u, lz = unsigned(c[2]) & 7u;
    if (lx != 7u && ly != 7u && lz != 7u) {
        // All eight corners in one 8^3 block.
        const Block& b = blockOf(openvdb::Coord(c[0] & ~7, c[1] & ~7, c[2] & ~7));
        const openvdb::Index base = FloatLeaf::coordToOffset(c);
        if (b.rows) {
            for (int k = 0; k < 8; ++k) setRow(mC[k], b.rows + 4 * (base + kCornerOffset[k]));
        } else {
            for (auto& x : mC) setRow(x, b.tileRow);
        }
        unsigned edge = 0;
        if (fog && b.edge)
            for (int k = 0; k < 8; ++k) edge |= unsigned(b.edge->isOn(base + kCornerOffset[k])) << k;
        mEdgeBits = edge;
    } else {
        // The cell straddles block faces (its lower corner is at 7 along some axis): its corners
        // lie in 2, 4 or 8 blocks. Each block is looked up once (the eight blocks around a cell
        // have distinct cache slots, so none evicts another), then corner k = dx + 2 dy + 4 dz
        // is read from block q (bit a set when the corner is across the face along axis a) at
        // its local offset there.
        const unsigned sx = lx == 7u ? 1u : 0u, sy = ly == 7u ? 2u : 0u, sz = lz == 7u ? 4u : 0u;
        const unsigned straddle = sx | sy | sz;
        const openvdb::Coord o0(c[0] & ~7, c[1] & ~7, c[2] & ~7);
        const Block* blk[8] = {};
        blk[0] = &blockOf(o0);
        for (unsigned q = 1; q < 8; ++q)
            if ((q & straddle) == q)
                blk[q] = &blockOf(o0.offsetBy(q & 1u ? 8 : 0, q & 2u ? 8 : 0, q & 4u ? 8 : 0));
        const openvdb::Index xo[2] = {lx << 6, ((lx + 1u) & 7u) << 6};
        const openvdb::Index yo[2] = {ly << 3, ((ly + 1u) & 7u) << 3};
        const openvdb::Index zo[2] = {lz, (lz + 1u) & 7u};
        const unsigned qx[2] = {0u, sx}, qy[2] = {0u, sy}, qz[2] = {0u, sz};
        unsigned edge = 0;
#pragma GCC unroll 8
        for (int k = 0; k < 8; ++k) {
            const int dx = k & 1, dy = (k >> 1) & 1, dz = k >> 2;
            const Block& b = *blk[qx[dx] | qy[dy] | qz[dz]];
            const openvdb::Index o = xo[dx] | yo[dy] | zo[dz];
            setRow(mC[k], b.rows ? b.rows + 4 * o : b.tileRow);
            if (fog && b.edge) edge |= unsigned(b.edge->isOn(o)) << k;
        }
        mEdgeBits = edge;
    }
    mCell = c;
    mLoaded = true;
}

template<bool WithValue, bool WithGradient>
bool Field::Sampler::eval(const Vec3d& xyz, double* F, Vec3d* gradient)
{
    const Vec3d p = toIndex(xyz);
    if (!inIndexRange(p)) return false;
    const openvdb::Coord i0(floorToInt(p[0]), floorToInt(p[1]), floorToInt(p[2]));
    const double t[3] = {p[0] - i0[0], p[1] - i0[1], p[2] - i0[2]};
    if (!mLoaded || i0 != mCell) loadCell(i0);

    // Corner k = dx + 2 dy + 4 dz has weight (wx[dx] * wy[dy]) * wz[dz]. The sums below are
    // acc = (value, gx, gy, gz) = the sum over k of w[k] * corner, in the order of k, from 0.
    // The SSE2 branch does the same products and sums two lanes at a time (SSE2 has no fused
    // multiply-add, so no rounding changes): the same bits as the scalar branch.
    alignas(16) double w[8];
    bool anyZero;
    double acc[4] = {0.0, 0.0, 0.0, 0.0};
#if defined(__SSE2__)
    {
        const __m128d wx = _mm_set_pd(t[0], 1.0 - t[0]);               // (wx[0], wx[1])
        const __m128d wxy0 = _mm_mul_pd(wx, _mm_set1_pd(1.0 - t[1]));  // wxy[0], wxy[1]
        const __m128d wxy1 = _mm_mul_pd(wx, _mm_set1_pd(t[1]));        // wxy[2], wxy[3]
        const __m128d wz0 = _mm_set1_pd(1.0 - t[2]), wz1 = _mm_set1_pd(t[2]);
        const __m128d w01 = _mm_mul_pd(wxy0, wz0), w23 = _mm_mul_pd(wxy1, wz0);
        const __m128d w45 = _mm_mul_pd(wxy0, wz1), w67 = _mm_mul_pd(wxy1, wz1);
        const __m128d zero = _mm_setzero_pd();
        anyZero = _mm_movemask_pd(_mm_or_pd(_mm_or_pd(_mm_cmpeq_pd(w01, zero), _mm_cmpeq_pd(w23, zero)),
                                            _mm_or_pd(_mm_cmpeq_pd(w45, zero), _mm_cmpeq_pd(w67, zero)))) != 0;
        if (!anyZero && mEdgeBits == 0u) {
            // The usual case, without branches: every corner has weight and is read.
            const __m128d wk[8] = {_mm_unpacklo_pd(w01, w01), _mm_unpackhi_pd(w01, w01),
                                   _mm_unpacklo_pd(w23, w23), _mm_unpackhi_pd(w23, w23),
                                   _mm_unpacklo_pd(w45, w45), _mm_unpackhi_pd(w45, w45),
                                   _mm_unpacklo_pd(w67, w67), _mm_unpackhi_pd(w67, w67)};
            __m128d a01 = zero, a23 = zero;   // (value, gx), (gy, gz)
            for (int k = 0; k < 8; ++k) {
                a01 = _mm_add_pd(a01, _mm_mul_pd(wk[k], _mm_load_pd(&mC[k][0])));
                if (WithGradient) a23 = _mm_add_pd(a23, _mm_mul_pd(wk[k], _mm_load_pd(&mC[k][2])));
            }
            _mm_storeu_pd(acc, a01);
            _mm_storeu_pd(acc + 2, a23);
            if (WithValue && F) *F = acc[0] - mField->mIso;
            if (WithGradient) *gradient = Vec3d(acc[1], acc[2], acc[3]);
            return true;
        }
        _mm_store_pd(w, w01);
        _mm_store_pd(w + 2, w23);
        _mm_store_pd(w + 4, w45);
        _mm_store_pd(w + 6, w67);
    }
#else
    {
        const double wx[2] = {1.0 - t[0], t[0]}, wy[2] = {1.0 - t[1], t[1]}, wz[2] = {1.0 - t[2], t[2]};
        const double wxy[4] = {wx[0] * wy[0], wx[1] * wy[0], wx[0] * wy[1], wx[1] * wy[1]};
        anyZero = false;
        for (int k = 0; k < 8; ++k) {
            w[k] = wxy[k & 3] * wz[k >> 2];
            anyZero |= w[k] == 0.0;
        }
    }
#endif
    if (!anyZero) {
        if (mEdgeBits != 0u) return false;
        for (int k = 0; k < 8; ++k) {
            acc[0] += w[k] * mC[k][0];
            if (WithGradient) for (int c = 1; c < 4; ++c) acc[c] += w[k] * mC[k][c];
        }
    } else {
        for (int k = 0; k < 8; ++k) {
            if (w[k] == 0.0) continue;   // a corner with no weight is not read (exact faces of the domain)
            if ((mEdgeBits >> k) & 1u) return false;
            acc[0] += w[k] * mC[k][0];
            if (WithGradient) for (int c = 1; c < 4; ++c) acc[c] += w[k] * mC[k][c];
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
    return mField->mHasEdge ? eval<true, false>(xyz, nullptr, nullptr) : inIndexRange(toIndex(xyz));
}

bool Field::Sampler::edgeNear(const Vec3d& xyz, double radius)
{
    // The index box of the world box around the ball, grown by the one voxel around an edge
    // voxel whose cells are out of the domain; then the edge leaves it meets, voxel by voxel.
    // A box that leaves the index range has positions out of the domain.
    const openvdb::BBoxd world(xyz - Vec3d(radius), xyz + Vec3d(radius));
    const openvdb::BBoxd index = mField->transform().worldToIndex(world);
    if (!inIndexRange(index.min()) || !inIndexRange(index.max())) return true;
    if (!mField->mHasEdge) return false;
    const openvdb::CoordBBox box(
        openvdb::Coord(floorToInt(index.min()[0]) - 1, floorToInt(index.min()[1]) - 1,
                       floorToInt(index.min()[2]) - 1),
        openvdb::Coord(floorToInt(index.max()[0]) + 2, floorToInt(index.max()[1]) + 2,
                       floorToInt(index.max()[2]) + 2));
    const openvdb::Coord lo(box.min()[0] & ~7, box.min()[1] & ~7, box.min()[2] & ~7);
    for (int x = lo[0]; x <= box.max()[0]; x += 8)
        for (int y = lo[1]; y <= box.max()[1]; y += 8)
            for (int z = lo[2]; z <= box.max()[2]; z += 8) {
                const auto* leaf = mEdges.probeConstLeaf(openvdb::Coord(x, y, z));
                if (!leaf) continue;
                openvdb::CoordBBox part = leaf->getNodeBoundingBox();
                part.intersect(box);
                for (auto ijk = part.begin(); ijk; ++ijk)
                    if (leaf->isValueOn(*ijk)) return true;
            }
    return false;
}

} // namespace vpi
