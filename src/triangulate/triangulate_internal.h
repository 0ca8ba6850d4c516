// detail/triangulate_internal.h — what the stages of the triangulation share (not public API).
//
// The triangulation (triangulate.h, paper section 6) is split by stage:
//   triangulate.cpp            entry points, validation, the symmetric web, orchestration;
//   triangulate_front.cpp      the paper's front per block of particles (FrontBlock, frontPass);
//   triangulate_consensus.cpp  every particle's star at once and their agreement;
//   triangulate_repair.cpp     hole repair (uncover, fill, erode, crossings) and quality repair.
// They share the tangent frames, a few triangle measures and the mesh under construction with
// the acceptance rules of step 2 (MeshBuilder), declared here. Only the library's own sources
// include this header.
#pragma once

#include "vdb_particle_iso/geometry.h"
#include "vdb_particle_iso/particles.h"
#include "vdb_particle_iso/triangulate.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

namespace vpi {
namespace detail {

using Vec3d = openvdb::math::Vec3d;
using Tri = std::array<std::uint32_t, 3>;

/// The symmetric neighbor web of the triangulation (triangulate.cpp, symmetricWeb) in one array:
/// web[i] lists particle i's neighbors (begin, end, size, operator[]), nearest first.
class Web
{
public:
    class List
    {
    public:
        List(const std::uint32_t* b, const std::uint32_t* e) : mBegin(b), mEnd(e) {}
        const std::uint32_t* begin() const { return mBegin; }
        const std::uint32_t* end() const { return mEnd; }
        std::size_t size() const { return std::size_t(mEnd - mBegin); }
        bool empty() const { return mBegin == mEnd; }
        std::uint32_t operator[](std::size_t k) const { return mBegin[k]; }

    private:
        const std::uint32_t* mBegin;
        const std::uint32_t* mEnd;
    };

    List operator[](std::size_t i) const
    {
        const std::uint32_t* b = mIds.data() + mStart[i];
        return {b, b + mCount[i]};
    }
    std::size_t size() const { return mCount.size(); }

    /// Particle i's list is ids[start[i] .. start[i] + count[i]) (start: #particles + 1
    /// offsets, the room reserved for each list).
    std::vector<std::size_t> mStart;
    std::vector<std::uint32_t> mCount;
    std::vector<std::uint32_t> mIds;
};

inline constexpr double kAngleEps = 1e-9;

inline double seconds(std::chrono::steady_clock::time_point t0)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Tangent frame (u, v, n), right-handed, from the unit normal (paper, section 4, figure 1).
struct Frame
{
    Vec3d u, v, n;
};

inline Frame makeFrame(const Vec3d& n)
{
    Frame f;
    f.n = n;
    const Vec3d a = std::abs(n.x()) < 0.6 ? Vec3d(1, 0, 0)
                    : (std::abs(n.y()) < 0.6 ? Vec3d(0, 1, 0) : Vec3d(0, 0, 1));
    f.u = a - n * a.dot(n);
    f.u.normalize();
    f.v = n.cross(f.u);
    return f;
}

/// The direction of (x, y) as a pseudo-angle in [0, 2 pi): the "diamond angle" (the position
/// of (x, y) / (|x| + |y|) along the square |x| + |y| = 1, counter-clockwise from +x) times
/// pi / 2. It increases with the true angle, agrees with it at every quarter turn and is off by
/// half a turn for the opposite direction, so the sectors of step 2 built from it (their order
/// around a vertex, widths under a half turn, the arcs between them) are those of atan2, up to
/// the rounding; a tolerance of kAngleEps in it is 0.64 to 1.28 kAngleEps radians. 0 for (0, 0).
inline double pseudoAngle(double x, double y)
{
    if (x == 0.0 && y == 0.0) return 0.0;
    double d;
    if (y >= 0.0) d = x >= 0.0 ? y / (x + y) : 1.0 - x / (y - x);
    else d = x < 0.0 ? 2.0 - y / (-x - y) : 3.0 + x / (x - y);
    return d * (0.5 * kPi);
}

/// Winding normal of triangle @a t (not normalised): (b - a) x (c - a).
inline Vec3d faceNormal(const Particles& P, const Tri& t)
{
    const Vec3d& a = P.positions[t[0]];
    return (P.positions[t[1]] - a).cross(P.positions[t[2]] - a);
}

/// True when @a t is wound counter-clockwise about its vertices' (outward) normals.
inline bool facesOutward(const Particles& P, const Tri& t)
{
    return faceNormal(P, t).dot(P.normals[t[0]] + P.normals[t[1]] + P.normals[t[2]]) > 0.0;
}

/// A short list with its first N elements inline (a vertex's triangles and their sectors in
/// MeshBuilder: a typical fan needs no allocation, and the mesh is not a vector of vectors to
/// allocate and free). Beyond N, all elements move to the heap. T must be trivially copyable.
template<class T, std::size_t N>
class SmallVec
{
public:
    SmallVec() noexcept {}   // the inline slots stay uninitialised
    SmallVec(const SmallVec& o) : mSize(o.mSize), mHeap(o.mHeap)
    {
        if (mSize <= N) std::copy(o.mInline, o.mInline + mSize, mInline);
    }
    SmallVec(SmallVec&& o) noexcept : mSize(o.mSize), mHeap(std::move(o.mHeap))
    {
        if (mSize <= N) std::copy(o.mInline, o.mInline + mSize, mInline);
    }
    SmallVec& operator=(const SmallVec& o)
    {
        if (this != &o) {
            mSize = o.mSize;
            mHeap = o.mHeap;
            if (mSize <= N) std::copy(o.mInline, o.mInline + mSize, mInline);
        }
        return *this;
    }
    SmallVec& operator=(SmallVec&& o) noexcept
    {
        mSize = o.mSize;
        mHeap = std::move(o.mHeap);
        if (mSize <= N) std::copy(o.mInline, o.mInline + mSize, mInline);
        return *this;
    }

    std::size_t size() const { return mSize; }
    bool empty() const { return mSize == 0; }
    const T* begin() const { return mSize <= N ? mInline : mHeap.data(); }
    const T* end() const { return begin() + mSize; }
    const T& operator[](std::size_t k) const { return begin()[k]; }
    const T& front() const { return *begin(); }

    void push_back(const T& x)
    {
        if (mSize < N) {
            mInline[mSize] = x;
        } else {
            if (mSize == N) mHeap.assign(mInline, mInline + N);
            mHeap.push_back(x);
        }
        ++mSize;
    }

    /// Removes element @a k, keeping the order of the others.
    void erase(std::size_t k)
    {
        if (mSize <= N) {
            std::copy(mInline + k + 1, mInline + mSize, mInline + k);
        } else {
            mHeap.erase(mHeap.begin() + std::ptrdiff_t(k));
            if (mSize == N + 1) {
                std::copy(mHeap.begin(), mHeap.end(), mInline);
                mHeap.clear();
            }
        }
        --mSize;
    }

    void clear()
    {
        mSize = 0;
        mHeap.clear();
    }

private:
    std::uint32_t mSize = 0;
    std::vector<T> mHeap;   // all elements when mSize > N
    T mInline[N];
};

struct Candidate
{
    Tri t;              // rotated so that t[0] is the smallest id (orientation kept)
    std::uint8_t votes;
    double quality;     // tan of the smallest angle (smallestAngleTan)
};

/// The mesh under construction with the acceptance rules of step 2. Triangles can be removed
/// (repair); removed ones stay in the array as dead entries until compacted().
class MeshBuilder
{
public:
    MeshBuilder(const Particles& P, const std::vector<Frame>& frames)
        : mP(P), mFrames(frames), mSectors(P.size()), mIncident(P.size())
    {
    }

    /// Removes every triangle and sizes the mesh for the particles' current count (the
    /// Particles and frames given to the constructor may have been refilled); keeps the
    /// allocations.
    void clear()
    {
        mTris.clear();
        mAlive.clear();
        for (auto& s : mSectors) s.clear();
        for (auto& i : mIncident) i.clear();
        mSectors.resize(mP.size());
        mIncident.resize(mP.size());
    }

    void reserve(std::size_t triangles)
    {
        mTris.reserve(triangles);
        mAlive.reserve(triangles);
    }

    /// Direction of particle b around particle a in a's tangent frame, as a pseudo-angle
    /// (pseudoAngle): what the rules of step 2 ask of angles is their order around a and the
    /// half turn, which it keeps, at a division instead of an atan2.
    double angle(std::uint32_t a, std::uint32_t b) const
    {
        const Vec3d d = mP.positions[b] - mP.positions[a];
        return pseudoAngle(d.dot(mFrames[a].u), d.dot(mFrames[a].v));
    }

    /// Sector (start, width) of triangle (a, b, c) at a; width <= 0 when not CCW about a.
    std::pair<double, double> sector(std::uint32_t a, std::uint32_t b, std::uint32_t c) const
    {
        return sectorFromAngles(angle(a, b), angle(a, c));
    }

    /// The sector of sector() from the two angles at its corner, tb = angle(a, b) and
    /// tc = angle(a, c) (for callers that know them already).
    static std::pair<double, double> sectorFromAngles(double tb, double tc)
    {
        double w = tc - tb;
        if (w <= -kPi) w += kTwoPi;
        if (w > kPi) w -= kTwoPi;
        return {tb, w};
    }

    bool sectorFree(std::uint32_t a, double s, double w) const
    {
        for (const auto& sw : mSectors[a]) {
            double d = s - sw.first;   // start of the new sector relative to the old one
            // Both starts are angle() values (in [0, 2 pi]), so |d| <= 2 pi and fmod (exact,
            // the identity below 2 pi) is needed only at 2 pi itself.
            if (!(std::abs(d) < kTwoPi)) d = std::fmod(d, kTwoPi);
            if (d < 0.0) d += kTwoPi;
            // Open arcs [0, sw.second] and [d, d + w] on the circle.
            if (d < sw.second - kAngleEps) return false;
            if (d + w > kTwoPi + kAngleEps) return false;
        }
        return true;
    }

    bool edgeFree(std::uint32_t a, std::uint32_t b) const { return triangleWith(a, b) < 0; }
    bool edgeExists(std::uint32_t a, std::uint32_t b) const
    {
        return !edgeFree(a, b) || !edgeFree(b, a);
    }

    /// All rules of step 2 for triangle t (CCW about the outward normal).
    using Sectors = std::array<std::pair<double, double>, 3>;

    /// All rules of step 2 for triangle t (CCW about the outward normal); on success the
    /// sectors at its corners are in @a sw (for add()).
    bool canAdd(const Tri& t, Sectors* swOut = nullptr) const
    {
        return canAddWith(t, [this](std::uint32_t a, std::uint32_t b) { return angle(a, b); },
                          swOut);
    }

    /// canAdd() with the angles taken from @a angleOf(a, b), which must return angle(a, b)
    /// (a caller's cache of them): the same answer and sectors, fewer atan2.
    template<class AngleOf>
    bool canAddWith(const Tri& t, AngleOf&& angleOf, Sectors* swOut = nullptr) const
    {
        return canAddBy(t, [&](int i) {
            return sectorFromAngles(angleOf(t[i], t[(i + 1) % 3]), angleOf(t[i], t[(i + 2) % 3]));
        }, swOut);
    }

    /// canAdd() for a triangle whose sectors @a sw are known (computed by sector(), on the same
    /// positions and frames, e.g. by another MeshBuilder).
    bool canAddKnown(const Tri& t, const Sectors& sw) const
    {
        return canAddBy(t, [&](int i) { return sw[i]; }, nullptr);
    }

    /// The sectors at the corners of live triangle @a id, as add() stored them.
    Sectors sectorsOf(std::uint32_t id) const
    {
        Sectors sw;
        const Tri& t = mTris[id];
        for (int i = 0; i < 3; ++i) {
            const auto& inc = mIncident[t[i]];
            const auto k = std::find(inc.begin(), inc.end(), id) - inc.begin();
            const SectorSlot& x = mSectors[t[i]][std::size_t(k)];
            sw[i] = {x.first, x.second};
        }
        return sw;
    }

    void add(const Tri& t, const Sectors* sw = nullptr)
    {
        const auto id = std::uint32_t(mTris.size());
        mTris.push_back(t);
        mAlive.push_back(1);
        for (int i = 0; i < 3; ++i) {
            const auto x = sw ? (*sw)[i] : sector(t[i], t[(i + 1) % 3], t[(i + 2) % 3]);
            mSectors[t[i]].push_back({x.first, x.second});
            mIncident[t[i]].push_back(id);
        }
    }

    /// Makes room for @a count triangles after the present ones, to be put in by place();
    /// returns the first of their ids.
    std::uint32_t reserveIds(std::size_t count)
    {
        const auto first = std::uint32_t(mTris.size());
        mTris.resize(mTris.size() + count);
        mAlive.resize(mAlive.size() + count, 1);
        return first;
    }

    /// add(t, &sw) for triangle @a id of reserveIds(): the same mesh as adding the reserved
    /// triangles one by one in id order, provided the triangles of each vertex are placed in
    /// id order. Calls for triangles without common vertices may run in parallel.
    void place(std::uint32_t id, const Tri& t, const Sectors& sw)
    {
        mTris[id] = t;
        for (int i = 0; i < 3; ++i) {
            mSectors[t[i]].push_back({sw[i].first, sw[i].second});
            mIncident[t[i]].push_back(id);
        }
    }

    void remove(std::uint32_t id)
    {
        if (!mAlive[id]) return;
        mAlive[id] = 0;
        const Tri& t = mTris[id];
        for (int i = 0; i < 3; ++i) {
            auto& inc = mIncident[t[i]];
            for (std::size_t k = 0; k < inc.size(); ++k)
                if (inc[k] == id) {
                    inc.erase(k);
                    mSectors[t[i]].erase(k);
                    break;
                }
        }
    }

    /// Undo the last @a n additions.
    void removeLast(std::size_t n)
    {
        for (std::size_t k = 0; k < n; ++k) {
            remove(std::uint32_t(mTris.size() - 1));
            mTris.pop_back();
            mAlive.pop_back();
        }
    }

    bool alive(std::uint32_t id) const { return mAlive[id] != 0; }
    const std::vector<Tri>& triangles() const { return mTris; }   // dead entries included
    /// The live triangles of vertex @a v, in order of addition (a short list: begin, end,
    /// size, operator[]).
    const SmallVec<std::uint32_t, 8>& incident(std::uint32_t v) const { return mIncident[v]; }
    bool referenced(std::uint32_t v) const { return !mIncident[v].empty(); }
    /// The live triangle holding half-edge a->b, or -1 (a scan of a's few triangles).
    std::int64_t triangleWith(std::uint32_t a, std::uint32_t b) const
    {
        for (std::uint32_t id : mIncident[a]) {
            const Tri& t = mTris[id];
            const int i = t[0] == a ? 0 : (t[1] == a ? 1 : 2);
            if (t[(i + 1) % 3] == b) return std::int64_t(id);
        }
        return -1;
    }

    /// The live triangles, in order of acceptance.
    std::vector<Tri> compacted() const
    {
        std::vector<Tri> out;
        out.reserve(mTris.size());
        for (std::size_t i = 0; i < mTris.size(); ++i)
            if (mAlive[i]) out.push_back(mTris[i]);
        return out;
    }

private:
    /// The rules of canAdd(), the sector at corner i from @a sectorAt(i) (asked only when the
    /// cheaper rules before it passed).
    template<class SectorAt>
    bool canAddBy(const Tri& t, SectorAt&& sectorAt, Sectors* swOut) const
    {
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) return false;
        for (int i = 0; i < 3; ++i)
            if (!edgeFree(t[i], t[(i + 1) % 3])) return false;
        Sectors sw;
        for (int i = 0; i < 3; ++i) {
            sw[i] = sectorAt(i);
            if (!(sw[i].second > kAngleEps) || sw[i].second >= kPi - kAngleEps) return false;
            if (!sectorFree(t[i], sw[i].first, sw[i].second)) return false;
        }
        if (swOut) *swOut = sw;
        return true;
    }

    const Particles& mP;
    const std::vector<Frame>& mFrames;
    std::vector<Tri> mTris;
    std::vector<char> mAlive;
    /// A stored sector (start, width), as the pair of sector().
    struct SectorSlot
    {
        double first, second;
    };
    std::vector<SmallVec<SectorSlot, 8>> mSectors;     // per vertex, aligned with
    std::vector<SmallVec<std::uint32_t, 8>> mIncident;  // its incident triangles
};

/// The particles at world positions @a X by VDB leaf of vpi::detail::Bins built with bins of
/// @a binSize: the same blocks in the same order (leaves in the point grid's tree order; within
/// a leaf voxel by voxel, increasing index within a voxel; non-finite positions left out),
/// found by one sort instead of building the point grid (triangulate_front.cpp).
std::vector<std::vector<std::uint32_t>> leafBlocks(const std::vector<Vec3d>& X, double binSize);

/// Step 1-2 of the front method (triangulate_front.cpp): the blocks' fronts, then the seams.
void frontPass(const Particles& P, const Web& web, const std::vector<Frame>& frames,
               const std::vector<std::uint8_t>& border, const TriangulationSettings& settings,
               MeshBuilder& mesh, TriangulationStats& stats);

/// Steps 1-2 of the consensus method (triangulate_consensus.cpp): all stars, then agreement.
/// Sets secondsStars (the stars alone) and secondsMerge.
void consensusPass(const Particles& P, const Web& web, const std::vector<Frame>& frames,
                   const TriangulationSettings& settings, MeshBuilder& mesh,
                   TriangulationStats& stats);

/// Step 3 (triangulate_repair.cpp): uncover, close holes and pockets, remove crossings.
/// @a onFace, per particle (or empty when the volume's faces are unknown): 1 when the
/// particle lies within its repulsion radius of the volume's faces, where the surface's border
/// may run; a wide pocket with a vertex off the faces is a notch and is closed.
void repairHoles(const Particles& P, const Web& web, const std::vector<std::uint8_t>& border,
                 const std::vector<std::uint8_t>& onFace, MeshBuilder& mesh,
                 const TriangulationSettings& settings, TriangulationStats& stats);

/// Step 4 (triangulate_repair.cpp): flips and vertex removal for the triangle quality.
void repairQuality(const Particles& P, const std::vector<std::uint8_t>& border, MeshBuilder& mesh,
                   const TriangulationSettings& settings, TriangulationStats& stats);

} // namespace detail
} // namespace vpi
