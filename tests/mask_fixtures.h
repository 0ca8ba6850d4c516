// mask_fixtures.h — masks as segmentation and scanning tools write them: the inside on and
// active, the outside inactive at the background.
#pragma once

#include <openvdb/openvdb.h>

#include <string>

namespace vpi_test {

/// A ball of radius @a r voxels about the origin, value(i, j, k) on and active inside, the
/// outside inactive at the background.
template<typename GridT, typename Value>
typename GridT::Ptr ballMask(int r, Value value, const std::string& name)
{
    auto g = GridT::create();
    g->setName(name);
    auto acc = g->getAccessor();
    for (int i = -r; i <= r; ++i)
        for (int j = -r; j <= r; ++j)
            for (int k = -r; k <= r; ++k)
                if (i * i + j * j + k * k <= r * r) acc.setValueOn(openvdb::Coord(i, j, k), value(i, j, k));
    return g;
}

/// Over the index box @a box with voxel sizes @a voxel: value(d) at every voxel whose signed
/// distance d (world, negative inside) to the surface of @a sdf gives a non-zero value, active;
/// the outside inactive at the background 0.
template<typename Sdf, typename Value>
openvdb::FloatGrid::Ptr maskGrid(const openvdb::CoordBBox& box, const openvdb::Vec3d& voxel,
                                 Sdf sdf, Value value)
{
    auto g = openvdb::FloatGrid::create(0.f);
    openvdb::math::Mat4d scale = openvdb::math::Mat4d::identity();
    scale.preScale(voxel);
    g->setTransform(openvdb::math::Transform::createLinearTransform(scale));
    auto acc = g->getAccessor();
    for (auto ijk = box.begin(); ijk; ++ijk) {
        const float v = value(sdf(g->transform().indexToWorld(*ijk)));
        if (v != 0.f) acc.setValueOn(*ijk, v);
    }
    return g;
}

} // namespace vpi_test
