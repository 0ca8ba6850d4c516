// vtk_peer.cpp — marching cubes + quadric decimation as VTK users build it (peers.h).
// The only translation unit of the project that includes VTK.
#include "compare/peers.h"
#include "compare/measure.h"

#include "vdb_particle_iso/error.h"

#include <openvdb/tools/Dense.h>

#include <vtkCellArray.h>
#include <vtkCleanPolyData.h>
#include <vtkFlyingEdges3D.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkQuadricDecimation.h>
#include <vtkSmartPointer.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace vpi {
namespace compare {

namespace {

/// How many points of @a poly a polygon references.
std::size_t referencedPoints(vtkPolyData* poly)
{
    std::vector<char> used(static_cast<std::size_t>(poly->GetNumberOfPoints()), 0);
    vtkCellArray* cells = poly->GetPolys();
    vtkIdType n = 0;
    const vtkIdType* ids = nullptr;
    for (vtkIdType c = 0; c < cells->GetNumberOfCells(); ++c) {
        cells->GetCellAtId(c, n, ids);
        for (vtkIdType i = 0; i < n; ++i) used[static_cast<std::size_t>(ids[i])] = 1;
    }
    return static_cast<std::size_t>(std::count(used.begin(), used.end(), 1));
}

} // namespace

VtkDecimationResult flyingEdgesQuadric(const openvdb::FloatGrid& grid, double isovalue, bool insideBelow,
                                       std::size_t targetVertices)
{
    if (targetVertices == 0) {
        throw Error(Error::Kind::InvalidSetting, "VTK decimation vertex budget must be positive");
    }
    const openvdb::math::Transform& xform = grid.transform();
    if (!xform.isLinear()) {
        throw Error(Error::Kind::InvalidInput,
                    "VTK peer: grid '" + grid.getName() + "' has a non-linear (frustum) transform");
    }
    openvdb::CoordBBox bbox = grid.evalActiveVoxelBoundingBox();
    if (bbox.empty()) {
        throw Error(Error::Kind::InvalidInput, "VTK peer: grid '" + grid.getName() + "' has no active voxels");
    }
    bbox.expand(1);   // a pad of background, so the surface closes against it as volumeToMesh's does
    const openvdb::Coord dim = bbox.dim();
    const double voxels = double(dim.x()) * double(dim.y()) * double(dim.z());
    if (voxels >= double(std::numeric_limits<std::int32_t>::max())) {
        throw Error(Error::Kind::InvalidInput, "VTK peer: the active bounding box of grid '" + grid.getName() +
                                                   "' is too large to sample densely");
    }

    VtkDecimationResult result;
    const auto tStart = std::chrono::steady_clock::now();

    // 1. Grid values into a vtkImageData in index space (VTK's x-fastest layout is OpenVDB's
    // LayoutXYZ; copyToDense writes inactive voxels as their background or tile value).
    auto t0 = std::chrono::steady_clock::now();
    vtkNew<vtkFloatArray> values;
    values->SetNumberOfComponents(1);
    values->SetNumberOfTuples(static_cast<vtkIdType>(voxels));
    {
        openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> dense(bbox, values->GetPointer(0));
        openvdb::tools::copyToDense(grid, dense);
    }
    vtkNew<vtkImageData> image;
    image->SetDimensions(dim.x(), dim.y(), dim.z());
    image->SetOrigin(bbox.min().x(), bbox.min().y(), bbox.min().z());
    image->SetSpacing(1.0, 1.0, 1.0);
    values->SetName("values");
    image->GetPointData()->SetScalars(values);
    result.samplingSeconds = secondsSince(t0);

    // 2. Flying edges, then the points it puts on one spot merged (see peers.h).
    t0 = std::chrono::steady_clock::now();
    vtkNew<vtkFlyingEdges3D> contour;
    contour->SetInputData(image);
    contour->SetValue(0, isovalue);
    contour->ComputeNormalsOff();
    contour->ComputeGradientsOff();
    contour->ComputeScalarsOff();
    vtkNew<vtkCleanPolyData> clean;
    clean->SetInputConnection(contour->GetOutputPort());
    clean->Update();
    vtkSmartPointer<vtkPolyData> dense = clean->GetOutput();
    result.contourSeconds = secondsSince(t0);
    result.denseVertices = referencedPoints(dense);
    result.denseTriangles = static_cast<std::size_t>(dense->GetNumberOfPolys());
    if (result.denseTriangles == 0) {
        throw Error(Error::Kind::InvalidInput, "VTK peer: flying edges finds no surface at isovalue " +
                                                   std::to_string(isovalue));
    }

    // 3. Quadric decimation to the vertex budget (see peers.h for the reduction).
    t0 = std::chrono::steady_clock::now();
    vtkSmartPointer<vtkPolyData> surface = dense;
    if (targetVertices < result.denseVertices) {
        const double removeWanted = double(result.denseVertices - targetVertices);
        auto decimate = [&](double reduction) {
            reduction = std::clamp(reduction, 0.0, 1.0);
            result.reductions.push_back(reduction);
            vtkNew<vtkQuadricDecimation> qem;
            qem->SetInputData(dense);
            qem->SetTargetReduction(reduction);
            qem->Update();
            vtkSmartPointer<vtkPolyData> out = qem->GetOutput();
            return out;
        };
        const double r = 2.0 * removeWanted / double(result.denseTriangles);
        surface = decimate(r);
        std::size_t got = referencedPoints(surface);
        if (double(countDistance(got, targetVertices)) > 0.02 * double(targetVertices) && got < result.denseVertices) {
            const double removed = double(result.denseVertices - got);
            vtkSmartPointer<vtkPolyData> second = decimate(r * removeWanted / removed);
            const std::size_t got2 = referencedPoints(second);
            if (countDistance(got2, targetVertices) < countDistance(got, targetVertices)) {
                surface = second;
                got = got2;
            }
        }
    }
    result.decimationSeconds = secondsSince(t0);

    // 4. To a TriangleMesh in world space, wound outward, without the points no triangle uses.
    t0 = std::chrono::steady_clock::now();
    {
        vtkPoints* points = surface->GetPoints();
        vtkCellArray* cells = surface->GetPolys();
        TriangleMesh& mesh = result.mesh;
        mesh.vertices.reserve(static_cast<std::size_t>(surface->GetNumberOfPoints()));
        for (vtkIdType i = 0; i < surface->GetNumberOfPoints(); ++i) {
            double p[3];
            points->GetPoint(i, p);
            mesh.vertices.push_back(xform.indexToWorld(openvdb::Vec3d(p[0], p[1], p[2])));
        }
        // vtkFlyingEdges3D winds its triangles counter-clockwise seen from the side below the
        // isovalue (tests/test_peers.cpp checks it); a mirrored transform reverses that in world.
        const bool mirrored = xform.baseMap()->determinant() < 0.0;
        const bool flip = insideBelow != mirrored;
        mesh.triangles.reserve(static_cast<std::size_t>(cells->GetNumberOfCells()));
        vtkIdType n = 0;
        const vtkIdType* ids = nullptr;
        for (vtkIdType c = 0; c < cells->GetNumberOfCells(); ++c) {
            cells->GetCellAtId(c, n, ids);
            if (n != 3) throw Error(Error::Kind::Internal, "VTK peer: a polygon that is not a triangle");
            const auto a = static_cast<std::uint32_t>(ids[0]), b = static_cast<std::uint32_t>(ids[1]),
                       d = static_cast<std::uint32_t>(ids[2]);
            mesh.triangles.push_back(flip ? std::array<std::uint32_t, 3>{a, d, b}
                                          : std::array<std::uint32_t, 3>{a, b, d});
        }
        dropUnreferencedVertices(mesh);
    }
    result.conversionSeconds = secondsSince(t0);
    result.totalSeconds = secondsSince(tStart);
    return result;
}

} // namespace compare
} // namespace vpi
