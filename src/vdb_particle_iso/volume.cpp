#include "vdb_particle_iso/volume.h"

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/vdb_file_check.h"

#include <openvdb/tools/Count.h>
#include <openvdb/tree/LeafManager.h>

#include <algorithm>
#include <cerrno>
#include <limits>

#include <tbb/parallel_reduce.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>

namespace vpi {

namespace {

Error inputError(const std::string& msg) { return Error(Error::Kind::Input, msg); }

bool isScalarType(const std::string& type)
{
    return type == openvdb::FloatGrid::gridType() || type == openvdb::DoubleGrid::gridType();
}

std::string listGrids(const openvdb::GridPtrVec& grids)
{
    std::ostringstream os;
    for (size_t i = 0; i < grids.size(); ++i) {
        if (i) os << ", ";
        os << "'" << grids[i]->getName() << "' (" << grids[i]->valueType() << ")";
    }
    return grids.empty() ? std::string("none") : os.str();
}

/// The first active voxel (in tree order) whose value is NaN or Inf, if any.
bool findNonFinite(const openvdb::FloatTree& tree, openvdb::Coord& where, float& value)
{
    // Tiles first (rare), then leaves in parallel; the reduction keeps the smallest leaf index
    // so the voxel named does not depend on the thread count.
    for (auto it = tree.cbeginValueOn(); it; ++it) {
        if (it.isVoxelValue()) continue;
        if (!std::isfinite(*it)) { where = it.getCoord(); value = *it; return true; }
    }
    openvdb::tree::LeafManager<const openvdb::FloatTree> leaves(tree);
    using Hit = std::pair<size_t, openvdb::Index>;   // (leaf index, voxel offset)
    const Hit none{std::numeric_limits<size_t>::max(), 0};
    Hit hit = tbb::parallel_reduce(
        leaves.leafRange(), none,
        [&](const openvdb::tree::LeafManager<const openvdb::FloatTree>::LeafRange& range, Hit best) {
            for (auto leaf = range.begin(); leaf; ++leaf) {
                if (leaf.pos() >= best.first) break;
                for (auto v = leaf->cbeginValueOn(); v; ++v) {
                    if (!std::isfinite(*v)) { best = Hit{leaf.pos(), v.pos()}; break; }
                }
                if (best.first == leaf.pos()) break;
            }
            return best;
        },
        [](const Hit& a, const Hit& b) { return a.first <= b.first ? a : b; });
    if (hit.first == none.first) return false;
    const auto& leaf = leaves.leaf(hit.first);
    where = leaf.offsetToGlobalCoord(hit.second);
    value = leaf.getValue(hit.second);
    return true;
}

} // namespace

void initialize()
{
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
}

Volume makeVolume(openvdb::FloatGrid::Ptr grid, const std::string& name)
{
    initialize();
    if (!grid) throw inputError("no grid given");
    Volume vol;
    vol.grid = grid;
    vol.gridName = name.empty() ? grid->getName() : name;
    vol.levelSet = grid->getGridClass() == openvdb::GRID_LEVEL_SET;
    const std::string label = "grid '" + vol.gridName + "'";

    if (grid->tree().activeVoxelCount() == 0) {
        throw inputError(label + " is empty (no active voxels)");
    }
    {
        // OpenVDB's scale maps refuse scales under 1.4e-5 and the mesher builds transforms down
        // to a quarter voxel; particles are sized by the voxel's cube root.
        const openvdb::Vec3d vs = grid->voxelSize();
        const double lo = std::min({vs[0], vs[1], vs[2]}), hi = std::max({vs[0], vs[1], vs[2]});
        std::ostringstream os;
        os << label << " has voxels of " << vs << " world units";
        if (!(lo > 0.0) || !std::isfinite(hi)) os << ": not a valid transform";
        else if (lo < 6e-5) os << ", under 6e-5 (OpenVDB's transforms stop at 1.4e-5); rescale it";
        else if (hi > 1e100) os << ", over 1e100 (squared distances would overflow); rescale it";
        else if (hi > 1000.0 * lo) os << ", over 1000 times longer on one axis than another";
        else os.str("");
        if (!os.str().empty()) throw inputError(os.str());
    }
    if (!std::isfinite(grid->background())) {
        throw inputError(label + " has a non-finite background value");
    }
    openvdb::Coord ijk;
    float bad = 0.f;
    if (findNonFinite(grid->tree(), ijk, bad)) {
        std::ostringstream os;
        os << label << " has a non-finite value (" << bad << ") at voxel " << ijk
           << "; refusing to mesh it";
        throw inputError(os.str());
    }
    auto range = openvdb::tools::minMax(grid->tree());
    vol.minValue = range.min();
    vol.maxValue = range.max();
    return vol;
}

Volume loadVolume(const std::string& path, const std::string& gridName)
{
    initialize();
    checkVdbFile(path);   // bounds what OpenVDB's reader may allocate (vdb_file_check.h)
    {
        std::ifstream probe(path, std::ios::binary);
        if (!probe) {
            throw inputError("cannot open '" + path + "': " + std::strerror(errno));
        }
    }

    openvdb::GridPtrVec metas;
    openvdb::io::File file(path);
    try {
        file.open(/*delayLoad=*/false);
        metas = *file.readAllGridMetadata();
    } catch (const std::exception& e) {
        throw inputError("'" + path + "' is not a readable VDB file (" + e.what() + ")");
    }

    openvdb::GridBase::Ptr chosen;
    if (gridName.empty()) {
        for (const auto& g : metas) {
            if (isScalarType(g->type())) { chosen = g; break; }
        }
        if (!chosen) {
            throw inputError("'" + path + "' has no scalar (float or double) grid; grids: " +
                             listGrids(metas));
        }
    } else {
        for (const auto& g : metas) {
            if (g->getName() == gridName) { chosen = g; break; }
        }
        if (!chosen) {
            throw inputError("'" + path + "' has no grid named '" + gridName +
                             "'; grids: " + listGrids(metas));
        }
        if (!isScalarType(chosen->type())) {
            throw inputError("grid '" + gridName + "' in '" + path + "' is of type " +
                             chosen->type() + ", not a scalar float or double grid");
        }
    }

    const std::string name = chosen->getName();
    openvdb::GridBase::Ptr base;
    try {
        base = file.readGrid(name);
        file.close();
    } catch (const std::exception& e) {
        throw inputError("'" + path + "': cannot read grid '" + name + "' (" + e.what() +
                         "); the file may be truncated or corrupt");
    }

    openvdb::FloatGrid::Ptr grid;
    if (auto f = openvdb::gridPtrCast<openvdb::FloatGrid>(base)) {
        grid = f;
    } else if (auto d = openvdb::gridPtrCast<openvdb::DoubleGrid>(base)) {
        // OpenVDB's value-converting deep copy: same topology, values narrowed to float.
        grid = openvdb::FloatGrid::create(
            openvdb::FloatTree::Ptr(new openvdb::FloatTree(d->tree())));
        grid->setTransform(d->transform().copy());
        grid->setGridClass(d->getGridClass());
        grid->setName(d->getName());
    } else {
        throw inputError("grid '" + name + "' in '" + path + "' is not a float or double grid");
    }

    try {
        Volume vol = makeVolume(grid, name);
        vol.file = path;
        return vol;
    } catch (const Error& e) {
        throw inputError("'" + path + "': " + e.what());
    }
}

} // namespace vpi
