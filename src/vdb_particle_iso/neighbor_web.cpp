#include "vdb_particle_iso/neighbor_web.h"

#include "vdb_particle_iso/volume.h"

#include <openvdb/points/PointConversion.h>
#include <openvdb/points/PointDataGrid.h>
#include <openvdb/tools/PointIndexGrid.h>

#include <algorithm>
#include <cmath>
#include <unordered_map>

namespace vpi {

using openvdb::Vec3d;
using openvdb::points::PointDataGrid;
using PointDataLeaf = PointDataGrid::TreeType::LeafNodeType;

struct Bins::Impl
{
    PointDataGrid::Ptr grid;
    openvdb::math::Transform::Ptr xform;
    double binSize = 0.0;
    std::vector<const PointDataLeaf*> leaves;
    std::vector<std::size_t> leafStart;          // size leaves + 1, into ids
    std::vector<std::uint32_t> ids;              // "id" attribute, leaf by leaf
    std::unordered_map<const PointDataLeaf*, std::uint32_t> leafIndex;
    std::vector<openvdb::Coord> binOf;           // bin of every particle at build time
    std::vector<std::uint32_t> taskIds;          // ids per leaf for the tasks (renumbered)
    std::vector<std::size_t> taskStart;
    std::size_t churn = 0;
};

Bins::Bins() : mImpl(new Impl) { initialize(); }   // registers the point attribute types
Bins::~Bins() = default;
Bins::Bins(Bins&&) noexcept = default;
Bins& Bins::operator=(Bins&&) noexcept = default;

void Bins::build(const std::vector<Vec3d>& positions, double binSize)
{
    Impl& m = *mImpl;
    m.binSize = binSize;
    m.xform = openvdb::math::Transform::createLinearTransform(binSize);
    m.leaves.clear();
    m.leafStart.assign(1, 0);
    m.ids.clear();
    m.leafIndex.clear();
    m.binOf.resize(positions.size());
    for (std::size_t i = 0; i < positions.size(); ++i)
        m.binOf[i] = m.xform->worldToIndexCellCentered(positions[i]);

    const openvdb::points::PointAttributeVector<Vec3d> P(positions);
    auto indexGrid = openvdb::tools::createPointIndexGrid<openvdb::tools::PointIndexGrid>(P, *m.xform);
    m.grid = openvdb::points::createPointDataGrid<openvdb::points::NullCodec, PointDataGrid>(
        *indexGrid, P, *m.xform);
    std::vector<std::int32_t> idValues(positions.size());
    for (std::size_t i = 0; i < idValues.size(); ++i) idValues[i] = std::int32_t(i);
    openvdb::points::appendAttribute<std::int32_t>(m.grid->tree(), "id");
    openvdb::points::populateAttribute(m.grid->tree(), indexGrid->tree(), "id",
        openvdb::points::PointAttributeVector<std::int32_t>(idValues));

    m.grid->tree().getNodes(m.leaves);
    m.ids.reserve(positions.size());
    for (std::size_t l = 0; l < m.leaves.size(); ++l) {
        const PointDataLeaf& leaf = *m.leaves[l];
        m.leafIndex.emplace(&leaf, std::uint32_t(l));
        openvdb::points::AttributeHandle<std::int32_t> h(leaf.constAttributeArray("id"));
        const openvdb::Index n = openvdb::Index(leaf.pointCount());
        for (openvdb::Index k = 0; k < n; ++k) m.ids.push_back(std::uint32_t(h.get(k)));
        m.leafStart.push_back(m.ids.size());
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
    // Bin contents: the dead become tombstones, the survivors get their new numbers.
    for (std::uint32_t& id : m.ids) id = id == dead ? dead : oldToNew[id];
    // Task lists: survivors in place, each child right after its parent.
    std::vector<std::vector<std::uint32_t>> kids;
    std::vector<std::uint32_t> firstKid(oldToNew.size(), dead);
    for (std::size_t c = 0; c < children.size(); ++c) {
        const std::uint32_t parent = children[c].first;
        if (firstKid[parent] == dead) { firstKid[parent] = std::uint32_t(kids.size()); kids.emplace_back(); }
        kids[firstKid[parent]].push_back(children[c].second);
    }
    std::vector<std::uint32_t> ids;
    std::vector<std::size_t> start(1, 0);
    ids.reserve(m.taskIds.size() + children.size());
    for (std::size_t l = 0; l + 1 < m.taskStart.size(); ++l) {
        for (std::size_t k = m.taskStart[l]; k < m.taskStart[l + 1]; ++k) {
            const std::uint32_t old = m.taskIds[k];
            if (oldToNew[old] == dead) { ++m.churn; continue; }
            ids.push_back(oldToNew[old]);
            if (firstKid[old] != dead)
                for (std::uint32_t child : kids[firstKid[old]]) { ids.push_back(child); ++m.churn; }
        }
        start.push_back(ids.size());
    }
    m.taskIds.swap(ids);
    m.taskStart.swap(start);
    std::vector<openvdb::Coord> binOf(m.taskIds.size());
    // binOf is only used by stale(): a renumbered set is always "stale" in count terms, so
    // keep the survivors' bins and give children their parent's.
    std::vector<std::uint32_t> newToOld(m.taskIds.size(), dead);
    for (std::size_t i = 0; i < oldToNew.size(); ++i)
        if (oldToNew[i] != dead) newToOld[oldToNew[i]] = std::uint32_t(i);
    for (const auto& pc : children) newToOld[pc.second] = pc.first;
    for (std::size_t i = 0; i < binOf.size(); ++i) binOf[i] = m.binOf[newToOld[i]];
    m.binOf.swap(binOf);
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

void Bins::gather(const Vec3d& p, int rings, std::vector<std::uint32_t>& out) const
{
    const Impl& m = *mImpl;
    if (!m.grid) return;
    const openvdb::Coord c = m.xform->worldToIndexCellCentered(p);
    auto acc = m.grid->getConstAccessor();
    for (int dx = -rings; dx <= rings; ++dx)
        for (int dy = -rings; dy <= rings; ++dy)
            for (int dz = -rings; dz <= rings; ++dz) {
                const openvdb::Coord b = c.offsetBy(dx, dy, dz);
                const PointDataLeaf* leaf = acc.probeConstLeaf(b);
                if (!leaf) continue;
                const openvdb::Index offset = PointDataLeaf::coordToOffset(b);
                const openvdb::Index end = openvdb::Index(leaf->getValue(offset));
                const openvdb::Index begin = offset ? openvdb::Index(leaf->getValue(offset - 1)) : 0;
                if (begin == end) continue;
                const std::size_t base = m.leafStart[m.leafIndex.at(leaf)];
                for (openvdb::Index k = begin; k < end; ++k)
                    if (m.ids[base + k] != ~0u) out.push_back(m.ids[base + k]);
            }
}

bool Bins::stale(const std::vector<Vec3d>& positions) const
{
    const Impl& m = *mImpl;
    if (positions.size() != m.binOf.size()) return true;
    for (std::size_t i = 0; i < positions.size(); ++i)
        if (m.xform->worldToIndexCellCentered(positions[i]) != m.binOf[i]) return true;
    return false;
}

namespace {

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

void addFromBins(std::uint32_t i, const WebInput& in, const Bins& bins, WebScratch& s)
{
    // Rings of bins needed to cover range * sigma_max around i, plus the drift of both particles
    // since the bins were built (1 ring unless the bins were capped or are getting old).
    const double reach = in.range * in.sigmaMax + 2.0 * in.drift;
    const int rings = std::max(1, std::min(8, int(std::ceil(reach / bins.binSize() - 1e-9))));
    s.binHits.clear();
    bins.gather(in.positions[i], rings, s.binHits);
    for (std::uint32_t j : s.binHits) {
        if (j == i || !sameSheet(in, i, j)) continue;
        const double d2 = (in.positions[i] - in.positions[j]).lengthSqr();
        if (inWebRange(in, i, j, d2)) s.candidates.push_back({d2, j, false});
    }
}

/// Sort (distance, id), merge duplicates, apply the keep rules; returns the count written.
int select(std::uint32_t i, const WebInput& in, WebScratch& s, std::uint32_t* out)
{
    auto& c = s.candidates;
    std::sort(c.begin(), c.end(), [](const WebScratch::Candidate& a, const WebScratch::Candidate& b) {
        return a.d2 < b.d2 || (a.d2 == b.d2 && a.id < b.id);
    });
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
    addFromBins(i, in, bins, s);
    return select(i, in, s, out);
}

int updateNeighbors(std::uint32_t i, const WebInput& in, const NeighborWeb& old, const Bins& bins,
                    WebScratch& s, std::uint32_t* out)
{
    s.candidates.clear();
    // The seen table has one entry per particle (ids are < old.size()).
    if (s.seen.size() < old.size()) s.seen.resize(old.size(), WebScratch::Seen{0, -1});
    if (++s.stamp == 0) {   // wrapped: forget every entry
        s.seen.assign(s.seen.size(), WebScratch::Seen{0, -1});
        s.stamp = 1;
    }
    // Each id is tested once and enters the candidates at most once (the duplicates the sort
    // used to merge had the same distance, computed the same way, so the result is unchanged).
    // candidate = -1: seen as a newcomer out of range or on another sheet.
    const std::uint32_t* mine = old.list(i);
    const int n = old.count[i];
    for (int a = 0; a < n; ++a) {
        const std::uint32_t j = mine[a];
        WebScratch::Seen& e = s.seen[j];
        if (e.stamp == s.stamp && e.candidate >= 0) {
            s.candidates[std::size_t(e.candidate)].old = true;
        } else if (j != i && sameSheet(in, i, j)) {
            e = {s.stamp, std::int32_t(s.candidates.size())};
            s.candidates.push_back({(in.positions[i] - in.positions[j]).lengthSqr(), j, true});
        } else {
            e = {s.stamp, -1};
        }
        // Particles that came into range: the neighbors' neighbors.
        const std::uint32_t* theirs = old.list(j);
        for (int b = 0, m = old.count[j]; b < m; ++b) {
            const std::uint32_t k = theirs[b];
            if (k == i) continue;
            WebScratch::Seen& f = s.seen[k];
            if (f.stamp == s.stamp) continue;   // already a candidate, or already refused
            const double d2 = (in.positions[i] - in.positions[k]).lengthSqr();
            if (inWebRange(in, i, k, d2) && sameSheet(in, i, k)) {
                f = {s.stamp, std::int32_t(s.candidates.size())};
                s.candidates.push_back({d2, k, false});
            } else {
                f = {s.stamp, -1};
            }
        }
    }
    if (n < kSearchBelow) addFromBins(i, in, bins, s);
    return select(i, in, s, out);
}

} // namespace vpi
