// neighbor_web.h — the bins and the neighbor web of the particle system (paper, section 3).
//
// Bins: the particles are stored in an openvdb::points::PointDataGrid ("P" and an "id"
// attribute = the particle's current index) whose voxels play the role of the paper's bin
// lattice: voxel size = bin size (world units), normally 2 sigma_max so that a particle's
// repulsion range never leaves the 3x3x3 block of bins around it. The grid is rebuilt by the
// particle system when the population changed, when some particle crossed into another bin, or
// when the bin size must change. Its leaves are the unit of parallel work (one TBB task range
// per VDB leaf of the point grid).
//
// Web: every particle keeps a list of at most kMaxNeighbors neighbors, ordered by distance
// (ties by index). j is a neighbor of i when |p_i - p_j| < range * max(sigma_i, sigma_j)
// (the paper: range 2; see ParticleSettings::webRange for the default) and
// n_i . n_j > 0 (normals less than 90 degrees apart: a disconnected sheet or a fold never
// interacts). Each iteration a particle's new list is built from its old list and its
// neighbors' old lists (particles that came into range); members beyond the nearest six are
// dropped when out of range; newcomers join only when in range; with fewer than three
// neighbors the 3x3x3 bins (more rings for particles larger than a bin) are searched again.
// After every rebuild of the bins, every particle also searches them, among the particles of
// its own web component (labelComponents): it finds the links the incremental update missed
// (particles that slid past each other, a child's neighbours beyond its parent's) without
// joining two disconnected sheets within range of each other: where their normals agree (a
// saddle-shaped gap between two components) that they are apart in
// the web is all that tells them apart. The search of a particle under three neighbours is not
// labelled (the paper's rule: a lone particle must find neighbours), so it can still link two
// such sheets; one link joins their labels, and the next rebuild's search then links them
// wherever they are in range (the contract sweep, tools/contract_sweep, checks that components
// stay apart).
// Reads other particles' old state only, so lists can be rebuilt in parallel deterministically.
#pragma once

#include <openvdb/math/Vec3.h>

#include <cstdint>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

namespace vpi::detail {

/// Longest neighbor list kept (hexagonal packing needs 6; crowded transients are truncated).
constexpr int kMaxNeighbors = 32;
/// The nearest this many old neighbors are kept even out of range (paper: "less than six").
constexpr int kKeepNeighbors = 6;
/// Below this many neighbors the bins are searched (paper: "less than three").
constexpr int kSearchBelow = 3;

/// Fixed-capacity neighbor lists: list i is ids[i * kMaxNeighbors, + count[i]).
struct NeighborWeb
{
    std::vector<std::uint32_t> ids;
    std::vector<std::uint8_t> count;

    void resize(std::size_t n) { ids.assign(n * kMaxNeighbors, 0); count.assign(n, 0); }
    /// Resize keeping (or not initializing) the entries: for lists about to be overwritten.
    void resizeUninitialized(std::size_t n) { ids.resize(n * kMaxNeighbors); count.resize(n); }
    std::size_t size() const { return count.size(); }
    const std::uint32_t* list(std::size_t i) const { return ids.data() + i * kMaxNeighbors; }
    std::uint32_t* list(std::size_t i) { return ids.data() + i * kMaxNeighbors; }
};

/// The bin lattice as a PointDataGrid.
class Bins
{
public:
    Bins();
    ~Bins();
    Bins(Bins&&) noexcept;
    Bins& operator=(Bins&&) noexcept;

    /// (Re)build from world positions with bins of @a binSize world units. The particles keep
    /// their indices, or with @a binOrder they are renumbered in the bins' own order — leaf by
    /// leaf (tree order), voxel by voxel, increasing old index within a voxel — then the
    /// particles left out of the bins (non-finite positions) in increasing old index, and
    /// @a binOrder is filled with new index -> old index: a leaf's particles get consecutive
    /// numbers, so their state and their neighbours' is near in memory.
    void build(const std::vector<openvdb::math::Vec3d>& positions, double binSize,
               std::vector<std::uint32_t>* binOrder = nullptr);

    double binSize() const;
    /// Number of VDB leaves of the point grid (the parallel work units).
    std::size_t leafCount() const;
    /// Particle indices stored in leaf @a leaf, in the point grid's order.
    const std::uint32_t* leafIds(std::size_t leaf, std::size_t& count) const;
    /// Append to @a out the indices of the particles in the (2 rings + 1)^3 bins around @a p,
    /// leaving out the bins whose box lies @a reach or farther from @a p (world units).
    void gather(const openvdb::math::Vec3d& p, int rings, std::vector<std::uint32_t>& out,
                double reach = std::numeric_limits<double>::infinity()) const;
    /// Also leaving out the bins whose box lies range * max(@a own, the bin's entry of
    /// @a largest) + @a slack or farther from @a p: with largestRadii(), the bins that hold no
    /// particle j within range * max(@a own, sigma_j) of p.
    void gather(const openvdb::math::Vec3d& p, int rings, std::vector<std::uint32_t>& out,
                double reach, const std::vector<double>& largest, double range, double own,
                double slack) const;
    /// The largest of @a radius (indexed by particle) in every bin, for gather(): an entry per
    /// bin slot, valid for these radii and this build or renumbering only.
    void largestRadii(const double* radius, std::vector<double>& largest) const;
    /// The positions given to build(), renumbered by renumber() (a child has its parent's).
    const std::vector<openvdb::math::Vec3d>& positions() const;
    /// After births and deaths: @a oldToNew maps the old indices to the new (~0u: died);
    /// @a children lists (old parent index, new child index). The dead are skipped and each
    /// child is processed with its parent's leaf; bin searches see the children only after the
    /// next build() (they are in their parents' lists already).
    void renumber(const std::vector<std::uint32_t>& oldToNew,
                  const std::vector<std::pair<std::uint32_t, std::uint32_t>>& children);
    /// Particles renumbered in or out since the last build (for the rebuild policy).
    std::size_t churn() const;
    /// Memory of the point grid, for the statistics.
    std::size_t pointCount() const;

private:
    struct Impl;
    /// gather()'s search; binReach2(slot): the squared reach (bin units) of the bin whose first
    /// slot that is.
    template<typename BinReach2>
    void gatherBins(const openvdb::math::Vec3d& p, int rings, std::vector<std::uint32_t>& out,
                    double reach, const BinReach2& binReach2) const;
    std::unique_ptr<Impl> mImpl;
};

/// Scratch space of one task.
struct WebScratch
{
    struct Candidate { double d2; std::uint32_t id; bool old; };
    std::vector<Candidate> candidates;
    std::vector<std::uint32_t> binHits;
    /// Particles already seen in this update, indexed by particle (seen[k] == stamp: seen in
    /// the current update): a neighbor shared by several old neighbors is tested and sorted once.
    std::vector<std::uint32_t> seen;
    std::uint32_t stamp = 0;
};

/// Read-only view of the particles the web needs.
struct WebInput
{
    const openvdb::math::Vec3d* positions;
    const openvdb::math::Vec3d* normals;
    const double* sigma;   ///< world units
    double sigmaMax;       ///< largest sigma in the system (world)
    double range = 2.0;    ///< j is in range of i when |r_ij| < range * max(sigma_i, sigma_j)
    double drift = 0.0;    ///< largest distance any particle moved since the bins were built
    /// Bins::largestRadii of sigma, or null: a bin search then reaches range * sigmaMax.
    const std::vector<double>* binRadii = nullptr;
    /// Set: updateNeighbors also searches the bins for every particle, accepting only particles
    /// with the same label (labelComponents of the old web). Null: the paper's rule only.
    const std::uint32_t* label = nullptr;
};

/// Component labels of the web taken as undirected (j in i's list links i and j):
/// @a label[i] = the smallest index of i's component. Serial, near-linear in the links.
void labelComponents(const NeighborWeb& web, std::vector<std::uint32_t>& label);

/// Initial list of particle @a i by searching the bins (paper, section 3, "Initially...").
int searchNeighbors(std::uint32_t i, const WebInput& in, const Bins& bins, WebScratch& scratch,
                    std::uint32_t* out);

/// Update particle @a i's list from @a old (the web of the previous iteration): the paper's
/// per-iteration web maintenance. Writes at most kMaxNeighbors ids to @a out, returns the count.
int updateNeighbors(std::uint32_t i, const WebInput& in, const NeighborWeb& old, const Bins& bins,
                    WebScratch& scratch, std::uint32_t* out);

/// True when j may be i's neighbor: same sheet and in range.
inline bool inWebRange(const WebInput& in, std::uint32_t i, std::uint32_t j, double d2)
{
    const double range = in.range * (in.sigma[i] < in.sigma[j] ? in.sigma[j] : in.sigma[i]);
    return d2 < range * range;
}

} // namespace vpi::detail
