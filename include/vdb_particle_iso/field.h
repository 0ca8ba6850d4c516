// field.h — the implicit function the particles live on (paper, section 2).
//
// F(x) = G(x) - s, where G is the trilinear interpolation of the eight samples around x and s
// the isovalue. The gradient is estimated once at every sample by central differences (OpenVDB's
// GradStencil; see Gradients below), taken to world space through the grid's map, and
// interpolated trilinearly component by component.
//
// Units: positions and gradients are in world space; the grid's transform (non-uniform, mirrored
// and affine included) is honoured. Sign: outsideSign() turns the gradient into the outward
// normal: +1 for a level set (F > 0 outside), -1 for a fog volume (F > 0 inside), the other way
// round for an inverted volume (volume.h).
//
// Domain (Boundary): inactive voxels hold the background or their tile's value, as OpenVDB
// defines, so an isosurface that runs into the inactive voxels is a real surface and closes
// there (Closed: binary and smoothed masks, label volumes, sparse fogs, level sets). The data
// ends only where a dense block of samples ends (Open: the active voxels fill their bounding box,
// as in a raw scanner volume or the hyperboloid sample): there the voxels outside the block are
// not data, and the isosurface ends open at the block's faces. Auto picks Open for a dense fog
// volume and Closed otherwise (a level set's background carries its sign). With an open boundary, the inactive voxels that share a cell with
// an active one (the shell) and face an active voxel across the isovalue mark where the surface
// runs out of the data; their face-connected pieces of the shell are the edge, edgeMask(), and
// the domain is the cells none of whose corners with non-zero weight is in it. Samplers never
// read outside the domain silently: they return false there. With a closed boundary, or an open
// one that the surface never meets, the edge is empty and the domain is everywhere within
// +-2^30 index units (beyond, every sampler returns false).
//
// Gradients: central differences of the stored values at every active voxel and, for a fog
// volume (whose surface may lie between an active voxel and the inactive background), at every
// inactive voxel that shares a cell with an active one. With an open boundary an active voxel's
// difference is one-sided towards an inactive neighbour, which is not data there.
#pragma once

#include "vdb_particle_iso/progress.h"
#include "vdb_particle_iso/volume.h"

#include <openvdb/openvdb.h>

#include <vector>

namespace vpi {

/// Where the isosurface may end open (see Domain above).
enum class Boundary { Auto, Open, Closed };

class Field
{
public:
    using Vec3d = openvdb::Vec3d;

    /// @a progress is told the fraction of the gradients done ("gradients").
    /// @throw vpi::Error (InvalidSetting) when @a isovalue is not finite; (Cancelled) when progress
    /// returns false.
    Field(const Volume& volume, double isovalue, Boundary boundary = Boundary::Auto,
          const Progress& progress = {});

    double isovalue() const { return mIso; }
    bool levelSet() const { return mLevelSet; }
    /// True when the data ends at the edge of the active voxels (Boundary::Open, or Auto on a
    /// dense fog volume).
    bool openBoundary() const { return mOpen; }
    /// +1 when F > 0 is outside, -1 when F < 0 is outside (see Sign above).
    double outsideSign() const { return mOutsideSign; }
    /// Cube root of the voxel volume, in world units: the length that "one voxel" means.
    double voxelLength() const { return mVoxelLength; }
    /// True when index axes are world axes (the map is a scale and/or a translation).
    bool axisAligned() const { return mAxisAligned; }

    const openvdb::FloatGrid& grid() const { return *mGrid; }
    /// The world-space gradient stored at voxel @a ijk (the samples the sampler interpolates;
    /// 0 where none is stored).
    openvdb::Vec3s storedGradient(const openvdb::Coord& ijk) const;
    /// Where the isosurface runs out of the data (see Domain above): the pieces of the shell of
    /// inactive voxels around the active ones that the isosurface crosses. Empty unless the
    /// boundary is open.
    const openvdb::MaskGrid& edgeMask() const { return *mEdge; }
    /// True when edgeMask() is not empty: only then can a sample fall outside the domain.
    bool hasEdge() const { return mHasEdge; }
    const openvdb::math::Transform& transform() const { return mGrid->transform(); }

    /// World-space bounding box of the active voxels (the data; a domain may reach beyond it).
    openvdb::BBoxd worldBounds() const;

    /// Bytes held by the field: the value grid, the samplers' corner rows, the edge mask.
    std::size_t memoryBytes() const;
    /// The corner rows' bytes a Field of @a grid would allocate at least (before building it).
    static std::size_t rowBytesAtLeast(const openvdb::FloatGrid& grid);

    /// Thread-local evaluator: holds its own accessors and a cache, so make one per thread or
    /// task. It keeps the eight corner samples (values, active states and gradients) of the last
    /// cell it read, and the last leaf nodes it read them from: a re-evaluation in the same cell
    /// costs only the trilinear weights. The cache changes no result: a sample is the same
    /// arithmetic on the same values, bit for bit, whatever was sampled before. The grids must
    /// not be modified while a sampler exists (they cannot be through a const Field).
    class Sampler
    {
    public:
        explicit Sampler(const Field& field);

        /// F and its world-space gradient at world position @a xyz.
        /// @return false (outputs untouched) when @a xyz is outside the domain.
        bool sample(const Vec3d& xyz, double& F, Vec3d& gradient);
        /// F alone.
        bool value(const Vec3d& xyz, double& F);
        /// The world-space gradient alone: the same bits as sample() returns (the curvature
        /// probes need only the normal), at less cost.
        bool gradient(const Vec3d& xyz, Vec3d& gradient);
        /// True when F can be evaluated at @a xyz.
        bool inDomain(const Vec3d& xyz);
        /// False when no edge voxel (edgeMask()) lies within @a radius (world units) of @a xyz
        /// plus one voxel (the cells out of the domain around it), by index box: then every
        /// point within @a radius of @a xyz is in the domain. True may be a false alarm.
        bool edgeNear(const Vec3d& xyz, double radius);

        const Field& field() const { return *mField; }

    private:
        template<bool WithValue, bool WithGradient>
        bool eval(const Vec3d& xyz, double* F, Vec3d* gradient);
        /// Index-space position of @a xyz (the grid's map, inlined for the scale+translate maps).
        Vec3d toIndex(const Vec3d& xyz) const;
        /// Fill the corner cache for the cell with lower corner @a c: the four numbers of every
        /// corner, and with an edge which corners are edge voxels.
        void loadCell(const openvdb::Coord& c);

        /// What the sampler knows of one 8^3 block of the grids: the block's corner rows
        /// (Field::mRows), or the tile (or background) row that covers the whole block, and the
        /// block's edge voxels (edgeMask()'s leaf there, null when it has none).
        struct Block
        {
            openvdb::Coord origin{0};
            bool valid = false;
            const float* rows = nullptr;                            // null: a tile
            const openvdb::util::NodeMask<3>* edge = nullptr;       // null: no edge voxel
            alignas(16) float tileRow[4] = {0.f, 0.f, 0.f, 0.f};
        };
        /// The block of @a origin (a multiple of 8), from a small direct-mapped cache.
        const Block& block(const openvdb::Coord& origin);

        const Field* mField;
        openvdb::FloatGrid::ConstAccessor mValues;
        openvdb::Int32Grid::ConstAccessor mRowIndex;
        openvdb::MaskGrid::ConstAccessor mEdges;
        // Index map: 0 generic (virtual call), 1 p = xyz * invScale, 2 p = (xyz - t) * invScale.
        int mMapKind = 0;
        Vec3d mInvScale{1.0}, mTranslation{0.0};
        // The last cell: lower corner, whether it is loaded.
        openvdb::Coord mCell{0};
        bool mLoaded = false;
        unsigned mEdgeBits = 0;               // bit k: corner k is an edge voxel
        // Corner k: value, then the gradient's x, y, z, widened to double when the cell is loaded
        // (exact: every float is a double), so that the interpolation of the several samples
        // that fall in one cell converts them once; one 32-byte row: the interpolation sums the
        // four with the same weight, two at a time.
        alignas(16) double mC[8][4] = {};
        static constexpr int kBlocks = 16;    // the 2x2x2 blocks around a cell map to distinct slots
        Block mBlocks[kBlocks];
    };

    Sampler sampler() const { return Sampler(*this); }

private:
    openvdb::FloatGrid::ConstPtr mGrid;
    openvdb::MaskGrid::Ptr mEdge;
    bool mHasEdge = false;
    // The samplers' corner rows: for every 8^3 block where gradients were sampled (the value
    // grid's leaves and active tiles, dilated by a voxel for a fog volume or an open boundary), voxel by voxel,
    // (value, gx, gy, gz) as floats — the value grid's value there (its leaf's or its tile's)
    // and the gradient, in one 16-byte row: a cell's eight corners are eight loads. Block l's
    // rows start at mRows[l * 512 * 4]; mRowIndex holds l as an active leaf-sized tile at the
    // block's origin (no leaf is allocated). The gradient grid itself is not kept (it would
    // cost 12 bytes a voxel more). Elsewhere the gradient is 0.
    std::vector<float> mRows;
    openvdb::Int32Grid::Ptr mRowIndex;
    double mIso;
    bool mLevelSet;
    bool mOpen = false;
    double mOutsideSign = 1.0;
    double mVoxelLength;
    bool mAxisAligned = false;
};

} // namespace vpi
