#include "particles/neighbor_web.h"

#include "vdb_particle_iso/volume.h"

#include <openvdb/points/AttributeArray.h>
#include <openvdb/points/PointDataGrid.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

namespace vpi::detail {

using openvdb::Vec3d;
using openvdb::points::PointDataGrid;
using PointDataLeaf = PointDataGrid::TreeType::LeafNodeType;

struct Bins::Impl
{
    // Kept from build to build: a new build replaces the leaves only. The internal nodes stay
    // (their child tables are large, and allocating and zeroing them on every build would be
    // most of its cost); an internal node left without leaves holds no points and is never reached.
    PointDataGrid::Ptr grid = PointDataGrid::create();
    openvdb::points::AttributeSet::Descriptor::Ptr positionOnly, descriptor;   // "P"; "P", "id"
    // Bin coordinates are positions times invBinSize (what a uniform scale map computes, inline:
    // OpenVDB's maps refuse scales under about 1.4e-5, and world units may be that small).
    double invBinSize = 0.0;
    bool built = false;
    double binSize = 0.0;
    std::vector<PointDataLeaf*> leaves;          // tree order
    std::vector<std::size_t> leafStart;          // size leaves + 1, into ids
    std::vector<std::uint32_t> ids;              // "id" attribute, leaf by leaf
    std::unordered_map<const PointDataLeaf*, std::uint32_t> leafIndex;   // -> tree order
    std::vector<Vec3d> positions;                // at build time, renumbered with the particles
    std::vector<std::uint32_t> taskIds;          // ids per leaf for the tasks (renumbered)
    std::vector<std::size_t> taskStart;
    std::size_t churn = 0;
    // Scratch of build() and renumber(), kept to spare the allocations.
    std::vector<openvdb::Coord> binOf;           // bin of every particle
    std::vector<std::uint32_t> firstKid, nextKid;
    std::vector<std::uint32_t> taskIdsScratch;
    std::vector<std::size_t> taskStartScratch;
    std::vector<Vec3d> positionsScratch;
    std::vector<std::uint32_t> leafOf;           // particle -> leaf, in order of first touch
    std::vector<std::uint32_t> voxelCursor;      // (leaf in touch order, voxel) -> point count
    std::vector<std::uint32_t> touchToTree;      // leaf in touch order -> tree order
};

Bins::Bins() : mImpl(new Impl)
{
    initialize();   // registers the point attribute types
    using PositionArray = openvdb::points::TypedAttributeArray<openvdb::Vec3f, openvdb::points::NullCodec>;
    using IdArray = openvdb::points::TypedAttributeArray<std::int32_t, openvdb::points::NullCodec>;
    mImpl->positionOnly = openvdb::points::AttributeSet::Descriptor::create(PositionArray::attributeType());
    mImpl->descriptor = mImpl->positionOnly->duplicateAppend("id", IdArray::attributeType());
}
Bins::~Bins() = default;
Bins::Bins(Bins&&) noexcept = default;
Bins& Bins::operator=(Bins&&) noexcept = default;

void Bins::build(const std::vector<Vec3d>& positions, double binSize,
                 std::vector<std::uint32_t>* binOrder)
{
    // The PointDataGrid that openvdb::points::createPointDataGrid makes from a PointIndexGrid
    // (the same bins, cell-centered as its PointPartitioner has them, points with a non-finite
    // position left out, the same "P" and "id" attributes), made directly: a counting sort of
    // the particles by (leaf, voxel), then each leaf's offsets and attributes in parallel.
    // Within a voxel the points are in increasing index order.
    Impl& m = *mImpl;
    constexpr std::uint32_t none = ~0u;
    constexpr openvdb::Index kVoxels = PointDataLeaf::NUM_VOXELS;
    m.binSize = binSize;
    m.invBinSize = 1.0 / binSize;
    m.built = true;
    PointDataGrid::TreeType& tree = m.grid->tree();
    {
        std::vector<PointDataLeaf*> old;
        tree.stealNodes(old);
        for (PointDataLeaf* leaf : old) delete leaf;
    }
    const std::size_t n = positions.size();
    m.binOf.resize(n);
    m.leafOf.resize(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const Vec3d& p = positions[i];
            const bool finite = std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
            m.binOf[i] = finite ? openvdb::Coord::round(p * m.invBinSize) : openvdb::Coord();
            m.leafOf[i] = finite ? 0 : none;
        }
    });

    // Leaves in order of first touch; the point count of every (leaf, voxel).
    m.leafIndex.clear();
    std::vector<PointDataLeaf*> touched;
    m.voxelCursor.clear();
    {
        openvdb::tree::ValueAccessor<PointDataGrid::TreeType> acc(tree);
        openvdb::Coord lastOrigin(std::numeric_limits<openvdb::Int32>::max());
        std::uint32_t last = none;
        for (std::size_t i = 0; i < n; ++i) {
            if (m.leafOf[i] == none) continue;
            const openvdb::Coord origin = m.binOf[i] & ~openvdb::Int32(PointDataLeaf::DIM - 1);
            if (origin != lastOrigin) {
                PointDataLeaf* leaf = acc.touchLeaf(origin);
                const auto it = m.leafIndex.emplace(leaf, std::uint32_t(touched.size())).first;
                if (it->second == touched.size()) {
                    touched.push_back(leaf);
                    m.voxelCursor.resize(touched.size() * kVoxels, 0);
                }
                last = it->second;
                lastOrigin = origin;
            }
            m.leafOf[i] = last;
            ++m.voxelCursor[last * kVoxels + PointDataLeaf::coordToOffset(m.binOf[i])];
        }
    }

    // Tree order of the leaves (the order the grid's own iterators have).
    m.leaves.clear();
    tree.getNodes(m.leaves);
    m.touchToTree.resize(m.leaves.size());
    m.leafStart.assign(m.leaves.size() + 1, 0);
    for (std::size_t l = 0; l < m.leaves.size(); ++l) {
        std::uint32_t& index = m.leafIndex.at(m.leaves[l]);
        m.touchToTree[index] = std::uint32_t(l);
        std::uint32_t* counts = m.voxelCursor.data() + std::size_t(index) * kVoxels;
        std::uint32_t begin = 0;   // counts -> first slot of every voxel in the leaf
        for (openvdb::Index v = 0; v < kVoxels; ++v) {
            const std::uint32_t c = counts[v];
            counts[v] = begin;
            begin += c;
        }
        m.leafStart[l + 1] = m.leafStart[l] + begin;
        index = std::uint32_t(l);   // the map now gives the tree order
    }
    // Every particle to its slot, in increasing index order; the cursors end at the voxels' ends.
    m.ids.resize(m.leafStart.back());
    for (std::size_t i = 0; i < n; ++i) {
        if (m.leafOf[i] == none) continue;
        std::uint32_t& slot = m.voxelCursor[m.leafOf[i] * kVoxels + PointDataLeaf::coordToOffset(m.binOf[i])];
        m.ids[m.leafStart[m.touchToTree[m.leafOf[i]]] + slot++] = std::uint32_t(i);
    }
    // With binOrder, slot k of the bins is particle k from now on.
    if (binOrder) {
        binOrder->assign(m.ids.begin(), m.ids.end());
        if (binOrder->size() < n)
            for (std::size_t i = 0; i < n; ++i)
                if (m.leafOf[i] == none) binOrder->push_back(std::uint32_t(i));
    }
    std::vector<std::uint32_t> treeToTouch(m.leaves.size());
    for (std::size_t c = 0; c < touched.size(); ++c) treeToTouch[m.touchToTree[c]] = std::uint32_t(c);

    // Each leaf: its offsets (the voxels' ends), "P" relative to the voxel centre, "id".
    const openvdb::points::AttributeArray::ScopedRegistryLock lock;
    const std::size_t posIndex = m.descriptor->find("P"), idIndex = m.descriptor->find("id");
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, m.leaves.size()),
        [&](const tbb::blocked_range<std::size_t>& r) {
            std::vector<PointDataLeaf::ValueType> offsets(kVoxels);
            for (std::size_t l = r.begin(); l != r.end(); ++l) {
                PointDataLeaf& leaf = *m.leaves[l];
                const std::uint32_t* ends = m.voxelCursor.data() + std::size_t(treeToTouch[l]) * kVoxels;
                for (openvdb::Index v = 0; v < kVoxels; ++v) offsets[v] = ends[v];
                leaf.setOffsets(offsets, /*updateValueMask=*/true);
                const std::size_t first = m.leafStart[l], count = m.leafStart[l + 1] - first;
                leaf.initializeAttributes(m.positionOnly, openvdb::Index(count), &lock);
                leaf.appendAttribute(*m.positionOnly, m.descriptor, idIndex, 1, true, nullptr, &lock);
                openvdb::points::AttributeWriteHandle<openvdb::Vec3f, openvdb::points::NullCodec>
                    P(leaf.attributeArray(posIndex));
                openvdb::points::AttributeWriteHandle<std::int32_t, openvdb::points::NullCodec>
                    id(leaf.attributeArray(idIndex));
                for (std::size_t k = 0; k < count; ++k) {
                    const std::uint32_t i = m.ids[first + k];
                    P.set(openvdb::Index(k), openvdb::Vec3f(positions[i] * m.invBinSize -
                                                            m.binOf[i].asVec3d()));
                    id.set(openvdb::Index(k), std::int32_t(binOrder ? first + k : i));
                }
            }
        });
    if (binOrder) {
        const std::vector<std::uint32_t>& newToOld = *binOrder;
        m.positions.resize(n);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t k = r.begin(); k != r.end(); ++k) {
                if (k < m.ids.size()) m.ids[k] = std::uint32_t(k);
                m.positions[k] = positions[newToOld[k]];
            }
        });
    } else {
        m.positions = positions;
    }
    m.taskIds = m.ids;
    m.taskStart = m.leafStart;
    m.churn = 0;
}

void Bins::renumber(const std::vector<std::uint32_t>& oldToNew,
                    const std::vector<std::pair<std::uint32_t, std::uint32_t>>& children)
{
    Impl& m = *mImpl;
    constexpr std::uint32_t dead = ~0u;
    using Range = tbb::blocked_range<std::size_t>;
    // Bin contents: the dead become tombstones, the survivors get their new numbers.
    tbb::parallel_for(Range(0, m.ids.size()), [&](const Range& r) {
        for (std::size_t k = r.begin(); k != r.end(); ++k)
            if (m.ids[k] != dead) m.ids[k] = oldToNew[m.ids[k]];
    });
    // Each parent's children, in the order given: a list through nextKid from firstKid (whose
    // entries are all dead between calls).
    if (m.firstKid.size() < oldToNew.size()) m.firstKid.resize(oldToNew.size(), dead);
    m.nextKid.resize(children.size());
    for (std::size_t c = children.size(); c-- > 0;) {
        m.nextKid[c] = m.firstKid[children[c].first];
        m.firstKid[children[c].first] = std::uint32_t(c);
    }
    // Task lists: survivors in place, each child right after its parent.
    std::vector<std::uint32_t>& ids = m.taskIdsScratch;
    std::vector<std::size_t>& start = m.taskStartScratch;
    ids.clear();
    start.assign(1, 0);
    for (std::size_t l = 0; l + 1 < m.taskStart.size(); ++l) {
        for (std::size_t k = m.taskStart[l]; k < m.taskStart[l + 1]; ++k) {
            const std::uint32_t old = m.taskIds[k];
            if (oldToNew[old] == dead) { ++m.churn; continue; }
            ids.push_back(oldToNew[old]);
            for (std::uint32_t c = m.firstKid[old]; c != dead; c = m.nextKid[c]) {
                ids.push_back(children[c].second);
                ++m.churn;
            }
        }
        start.push_back(ids.size());
    }
    for (const auto& pc : children) m.firstKid[pc.first] = dead;
    m.taskIds.swap(ids);
    m.taskStart.swap(start);
    // Build positions: the survivors' own, a child its parent's.
    std::size_t count = children.size();
    for (const std::uint32_t v : oldToNew) count += v != dead;
    std::vector<Vec3d>& pos = m.positionsScratch;
    pos.resize(count);
    tbb::parallel_for(Range(0, oldToNew.size()), [&](const Range& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i)
            if (oldToNew[i] != dead) pos[oldToNew[i]] = m.positions[i];
    });
    for (const auto& pc : children) pos[pc.second] = m.positions[pc.first];
    m.positions.swap(pos);
}

std::size_t Bins::churn() const { return mImpl->churn; }

double Bins::binSize() const { return mImpl->binSize; }
std::size_t Bins::leafCount() const { return mImpl->leaves.size(); }
std::size_t Bins::pointCount() const { return mImpl->taskIds.size(); }

const std::uint32_t* Bins::leafIds(std::size_t leaf, std::size_t& count) const
{
    count = mImpl->taskStart[leaf + 1] - mImpl->taskStart[leaf];
    return mImpl->taskIds.data() + mImpl->taskStart[leaf];
}

template<typename BinReach2>
void Bins::gatherBins(const Vec3d& p, int rings, std::vector<std::uint32_t>& out, double reach,
                      const BinReach2& binReach2) const
{
    const Impl& m = *mImpl;
    if (!m.built) return;
    const Vec3d q = p * m.invBinSize;
    const openvdb::Coord c = openvdb::Coord::round(q);
    // Not registered with the tree (the tree does not change while the bins are searched).
    openvdb::tree::ValueAccessor<const PointDataGrid::TreeType, false> acc(m.grid->constTree());
    // Bin b holds the positions whose index coordinates round to b: the box [b - 1/2, b + 1/2]
    // (bin units). gap(a, d): the box's distance from p along axis a, d bins away.
    const double reachBins = reach / m.binSize * (1.0 + 1e-9);
    const double reach2 = reachBins * reachBins;
    auto gap = [&](int a, int d) {
        const double g = std::abs(q[a] - double(c[a] + d)) - 0.5;
        return g > 0.0 ? g * g : 0.0;
    };
    // The bins around p mostly lie in one or two leaves: the leaf's first slot (a hash lookup)
    // is looked up again only when the leaf changes.
    const PointDataLeaf* lastLeaf = nullptr;
    std::size_t base = 0;
    for (int dx = -rings; dx <= rings; ++dx) {
        const double gx = gap(0, dx);
        if (!(gx < reach2)) continue;
        for (int dy = -rings; dy <= rings; ++dy) {
            const double gxy = gx + gap(1, dy);
            if (!(gxy < reach2)) continue;
            for (int dz = -rings; dz <= rings; ++dz) {
                const double g = gxy + gap(2, dz);
                if (!(g < reach2)) continue;
                const openvdb::Coord b = c.offsetBy(dx, dy, dz);
                const PointDataLeaf* leaf = acc.probeConstLeaf(b);
                if (!leaf) continue;
                const openvdb::Index offset = PointDataLeaf::coordToOffset(b);
                const openvdb::Index end = openvdb::Index(leaf->getValue(offset));
                const openvdb::Index begin = offset ? openvdb::Index(leaf->getValue(offset - 1)) : 0;
                if (begin == end) continue;
                if (leaf != lastLeaf) {
                    base = m.leafStart[m.leafIndex.at(leaf)];
                    lastLeaf = leaf;
                }
                if (!(g < binReach2(base + begin))) continue;
                for (openvdb::Index k = begin; k < end; ++k)
                    if (m.ids[base + k] != ~0u) out.push_back(m.ids[base + k]);
            }
        }
    }
}

void Bins::gather(const Vec3d& p, int rings, std::vector<std::uint32_t>& out, double reach) const
{
    gatherBins(p, rings, out, reach, [](std::size_t) { return std::numeric_limits<double>::infinity(); });
}

void Bins::gather(const Vec3d& p, int rings, std::vector<std::uint32_t>& out, double reach,
                  const std::vector<double>& largest, double range, double own, double slack) const
{
    const double toBins = 1.0 / mImpl->binSize * (1.0 + 1e-9);
    gatherBins(p, rings, out, reach, [&](std::size_t slot) {
        const double r = (range * std::max(own, largest[slot]) + slack) * toBins;
        return r * r;
    });
}

void Bins::largestRadii(const double* radius, std::vector<double>& largest) const
{
    const Impl& m = *mImpl;
    largest.resize(m.ids.size());
    // Each bin's entry sits at its first slot; leaves in parallel, each writing its own slots.
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, m.leaves.size()),
        [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t l = r.begin(); l != r.end(); ++l) {
                const PointDataLeaf& leaf = *m.leaves[l];
                const std::size_t base = m.leafStart[l];
                openvdb::Index begin = 0;
                for (openvdb::Index v = 0; v < PointDataLeaf::NUM_VOXELS; ++v) {
                    const openvdb::Index end = openvdb::Index(leaf.getValue(v));
                    if (begin == end) continue;
                    double most = 0.0;
                    for (openvdb::Index k = begin; k < end; ++k)
                        if (m.ids[base + k] != ~0u) most = std::max(most, radius[m.ids[base + k]]);
                    largest[base + begin] = most;
                    begin = end;
                }
            }
        });
}

const std::vector<Vec3d>& Bins::positions() const { return mImpl->positions; }

namespace {

inline void prefetch(const void* p)
{
#if defined(__GNUC__)
    __builtin_prefetch(p);
#else
    (void)p;
#endif
}

inline bool sameSheet(const WebInput& in, std::uint32_t i, std::uint32_t j)
{
    return in.normals[i].dot(in.normals[j]) > 0.0;
}

inline void addCandidate(std::uint32_t i, std::uint32_t j, bool old, const WebInput& in,
                         WebScratch& s)
{
    if (j == i || !sameSheet(in, i, j)) return;
    s.candidates.push_back({(in.positions[i] - in.positions[j]).lengthSqr(), j, old});
}

/// The bins' candidates for i: in range, on i's sheet, and with @a label i's label (null: any).
/// With @a seenValid, the particles already tested in this update (s.seen) are skipped.
void addFromBins(std::uint32_t i, const WebInput& in, const Bins& bins, WebScratch& s,
                 const std::uint32_t* label, bool seenValid)
{
    // Rings of bins needed to cover range * sigma_max around i, plus the drift of both particles
    // since the bins were built (1 ring unless the bins were capped or are getting old).
    // A neighbour j is within range * sigma_max of p_i now and within the drift of where it was
    // binned: its bin's box is nearer to p_i than reach, the farther bins are left out.
    const double reach = in.range * in.sigmaMax + 2.0 * in.drift;
    const int rings = std::max(1, std::min(8, int(std::ceil(reach / bins.binSize() - 1e-9))));
    s.binHits.clear();
    if (in.binRadii) bins.gather(in.positions[i], rings, s.binHits, reach, *in.binRadii, in.range,
                                 in.sigma[i], 2.0 * in.drift);
    else bins.gather(in.positions[i], rings, s.binHits, reach);
    for (std::uint32_t j : s.binHits) {
        if (j == i || (seenValid && s.seen[j] == s.stamp) || (label && label[j] != label[i]) ||
            !sameSheet(in, i, j))
            continue;
        const double d2 = (in.positions[i] - in.positions[j]).lengthSqr();
        if (inWebRange(in, i, j, d2)) s.candidates.push_back({d2, j, false});
    }
}

/// Sort (distance, id), merge duplicates, apply the keep rules; returns the count written.
int select(std::uint32_t i, const WebInput& in, WebScratch& s, std::uint32_t* out)
{
    auto& c = s.candidates;
    const auto less = [](const WebScratch::Candidate& a, const WebScratch::Candidate& b) {
        return a.d2 < b.d2 || (a.d2 == b.d2 && a.id < b.id);
    };
    // updateNeighbors puts the old neighbors first, in their old order (by last iteration's
    // distances, so nearly sorted), the newcomers (mostly at the far end) after them: an
    // insertion sort does little more than one pass. The order is total (equal keys are the
    // same id at the same distance, merged below), so any sort gives the same result.
    if (c.size() > 64) {
        std::sort(c.begin(), c.end(), less);
    } else {
        for (std::size_t k = 1; k < c.size(); ++k) {
            const WebScratch::Candidate x = c[k];
            std::size_t m = k;
            for (; m > 0 && less(x, c[m - 1]); --m) c[m] = c[m - 1];
            c[m] = x;
        }
    }
    int n = 0;
    for (std::size_t k = 0; k < c.size() && n < kMaxNeighbors;) {
        const std::uint32_t j = c[k].id;
        bool old = false;
        const double d2 = c[k].d2;
        for (; k < c.size() && c[k].id == j; ++k) old = old || c[k].old;
        if (inWebRange(in, i, j, d2) || (old && n < kKeepNeighbors)) out[n++] = j;
    }
    return n;
}

} // namespace

int searchNeighbors(std::uint32_t i, const WebInput& in, const Bins& bins, WebScratch& s,
                    std::uint32_t* out)
{
    s.candidates.clear();
    addFromBins(i, in, bins, s, nullptr, false);
    return select(i, in, s, out);
}

int updateNeighbors(std::uint32_t i, const WebInput& in, const NeighborWeb& old, const Bins& bins,
                    WebScratch& s, std::uint32_t* out)
{
    s.candidates.clear();
    // The seen table has one entry per particle (ids are < old.size()).
    if (s.seen.size() < old.size()) s.seen.resize(old.size(), 0);
    if (++s.stamp == 0) {   // wrapped: forget every entry
        s.seen.assign(s.seen.size(), 0);
        s.stamp = 1;
    }
    // Each id is tested once and enters the candidates at most once (a duplicate would have the
    // same distance, computed the same way, so merging them by a sort is not needed).
    // i itself is marked seen first, so it is never a candidate.
    const std::uint32_t* mine = old.list(i);
    const int n = old.count[i];
    s.seen[i] = s.stamp;
    // The neighbors' lists may lie anywhere in memory (children are numbered after the rest
    // until the next bin rebuild): ask for all of them before the first is read. A prefetch
    // changes no result.
    for (int a = 0; a < n; ++a) prefetch(old.list(mine[a]));
    // The old neighbors first, in their order (select() relies on it for speed only): every one
    // on i's sheet is a candidate, marked old.
    for (int a = 0; a < n; ++a) {
        const std::uint32_t j = mine[a];
        s.seen[j] = s.stamp;
        if (j != i && sameSheet(in, i, j))
            s.candidates.push_back({(in.positions[i] - in.positions[j]).lengthSqr(), j, true});
    }
    for (int a = 0; a < n; ++a) {
        const std::uint32_t j = mine[a];
        // Particles that came into range: the neighbors' neighbors.
        const std::uint32_t* theirs = old.list(j);
        for (int b = 0, m = old.count[j]; b < m; ++b) {
            const std::uint32_t k = theirs[b];
            std::uint32_t& f = s.seen[k];
            if (f == s.stamp) continue;   // i, already a candidate, or already refused
            f = s.stamp;
            const double d2 = (in.positions[i] - in.positions[k]).lengthSqr();
            if (inWebRange(in, i, k, d2) && sameSheet(in, i, k)) s.candidates.push_back({d2, k, false});
        }
    }
    // A particle with few neighbours searches all the bins (the paper); after a rebuild every
    // particle searches them among its own component (WebInput::label).
    if (n < kSearchBelow) addFromBins(i, in, bins, s, nullptr, true);
    else if (in.label) addFromBins(i, in, bins, s, in.label, true);
    return select(i, in, s, out);
}

void labelComponents(const NeighborWeb& web, std::vector<std::uint32_t>& label)
{
    // Union-find whose root is always the smallest index of its set (the larger root is linked
    // under the smaller), with path halving: the labels do not depend on the order of the links.
    const std::size_t n = web.size();
    label.resize(n);
    for (std::size_t i = 0; i < n; ++i) label[i] = std::uint32_t(i);
    auto find = [&](std::uint32_t x) {
        while (label[x] != x) {
            label[x] = label[label[x]];
            x = label[x];
        }
        return x;
    };
    for (std::size_t i = 0; i < n; ++i) {
        const std::uint32_t* list = web.list(i);
        for (int k = 0; k < web.count[i]; ++k) {
            const std::uint32_t a = find(std::uint32_t(i)), b = find(list[k]);
            if (a < b) label[b] = a;
            else if (b < a) label[a] = b;
        }
    }
    for (std::size_t i = 0; i < n; ++i) label[i] = find(std::uint32_t(i));
}

} // namespace vpi::detail
