#include "vdb_particle_iso/sample_grids.h"

#include "field/vdb_file_check.h"
#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/volume.h"

#include <openvdb/io/File.h>
#include <openvdb/tools/Interpolation.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>

namespace vpi {

namespace {

/// Samples @a grid's values at @a points with the sampler @a Sampler into @a out.
template<typename Sampler, typename GridT>
void sampleInto(const GridT& grid, const std::vector<openvdb::math::Vec3d>& points, VertexAttribute& out)
{
    using ValueT = typename GridT::ValueType;
    constexpr int components = openvdb::VecTraits<ValueT>::Size;
    out.components = components;
    out.values.assign(points.size() * std::size_t(components), 0.0f);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 1024), [&](const tbb::blocked_range<std::size_t>& r) {
        // One accessor per task: its cache is not shared between threads.
        openvdb::tools::GridSampler<typename GridT::ConstAccessor, Sampler> sampler(
            grid.getConstAccessor(), grid.transform());
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const ValueT v = sampler.wsSample(points[i]);
            float* o = out.values.data() + i * std::size_t(components);
            if constexpr (components == 1) {
                o[0] = float(v);
            } else {
                for (int c = 0; c < components; ++c) o[c] = float(v[c]);
            }
        }
    });
}

template<typename GridT>
bool trySample(const openvdb::GridBase& base, const std::vector<openvdb::math::Vec3d>& points, VertexAttribute& out)
{
    const auto* grid = dynamic_cast<const GridT*>(&base);
    if (!grid) return false;
    if constexpr (openvdb::VecTraits<typename GridT::ValueType>::IsVec) {
        if (base.getGridClass() == openvdb::GRID_STAGGERED) {   // a MAC grid
            sampleInto<openvdb::tools::StaggeredBoxSampler>(*grid, points, out);
            return true;
        }
    }
    sampleInto<openvdb::tools::BoxSampler>(*grid, points, out);
    return true;
}

} // namespace

std::vector<SampleSpec> parseSampleSpecs(const std::string& list)
{
    std::vector<SampleSpec> specs;
    std::size_t start = 0;
    while (start <= list.size()) {
        const std::size_t comma = std::min(list.find(',', start), list.size());
        const std::string item = list.substr(start, comma - start);
        const std::size_t colon = item.find(':');
        SampleSpec s;
        s.grid = item.substr(0, colon);
        s.name = colon == std::string::npos ? s.grid : item.substr(colon + 1);
        if (s.grid.empty() || !isAttributeName(s.name)) {
            throw Error(Error::Kind::InvalidSetting, "sample spec '" + item + "' in '" + list +
                        "': want GRID or GRID:NAME, NAME of letters, digits and _");
        }
        for (const SampleSpec& o : specs)
            if (o.name == s.name)
                throw Error(Error::Kind::InvalidSetting, "sample spec list '" + list + "' names the attribute '" +
                            s.name + "' twice");
        specs.push_back(s);
        start = comma + 1;
    }
    return specs;
}

bool isSampleableGrid(const openvdb::GridBase& grid)
{
    return grid.isType<openvdb::FloatGrid>() || grid.isType<openvdb::DoubleGrid>() ||
           grid.isType<openvdb::Vec3SGrid>() || grid.isType<openvdb::Vec3DGrid>();
}

VertexAttribute sampleGrid(const openvdb::GridBase& grid, const std::vector<openvdb::math::Vec3d>& points,
                           const std::string& name)
{
    VertexAttribute out;
    out.name = name;
    if (!(trySample<openvdb::FloatGrid>(grid, points, out) || trySample<openvdb::DoubleGrid>(grid, points, out) ||
          trySample<openvdb::Vec3SGrid>(grid, points, out) || trySample<openvdb::Vec3DGrid>(grid, points, out))) {
        throw Error(Error::Kind::InvalidInput, "grid '" + grid.getName() + "' holds " + grid.valueType() +
                    " values; only float, double and vec3 grids can be sampled");
    }
    return out;
}

std::vector<openvdb::GridBase::Ptr> loadSampleGrids(const std::string& path, const std::vector<SampleSpec>& specs)
{
    if (specs.empty()) return {};   // nothing to read: the file is not opened
    initialize();
    openvdb::GridPtrVec metas;
    const auto file = detail::openCheckedVdbFile(path, metas);
    std::vector<openvdb::GridBase::Ptr> grids;
    for (const SampleSpec& s : specs) {
        const auto it = std::find_if(metas.begin(), metas.end(),
                                     [&](const openvdb::GridBase::Ptr& g) { return g->getName() == s.grid; });
        if (it == metas.end()) {
            throw Error(Error::Kind::InvalidInput, "'" + path + "' has no grid named '" + s.grid +
                        "' to sample; grids: " + detail::listGrids(metas));
        }
        if (!isSampleableGrid(**it)) {
            throw Error(Error::Kind::InvalidInput, "grid '" + s.grid + "' in '" + path + "' is a " +
                        detail::valueTypeName(**it) + " grid; only float, double and vec3 grids can be sampled");
        }
        try {
            grids.push_back(file->readGrid(s.grid));
        } catch (const std::exception& e) {
            throw Error(Error::Kind::InvalidInput, "'" + path + "': cannot read grid '" + s.grid + "' (" +
                        e.what() + "); the file may be truncated or corrupt");
        }
    }
    return grids;
}

std::vector<VertexAttribute> sampleGrids(const std::vector<openvdb::GridBase::Ptr>& grids,
                                         const std::vector<SampleSpec>& specs,
                                         const std::vector<openvdb::math::Vec3d>& points)
{
    if (grids.size() != specs.size())
        throw Error(Error::Kind::Internal, "sampleGrids: " + std::to_string(grids.size()) + " grids for " +
                    std::to_string(specs.size()) + " specs");
    std::vector<VertexAttribute> out;
    for (std::size_t k = 0; k < grids.size(); ++k) out.push_back(sampleGrid(*grids[k], points, specs[k].name));
    return out;
}

} // namespace vpi
