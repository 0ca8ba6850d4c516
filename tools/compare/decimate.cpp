// decimate.cpp — the paper's baseline peer: quadric-error edge collapse with CGAL (peers.h).
// The only translation unit of the project that includes CGAL.
#include "compare/peers.h"

#include "vdb_particle_iso/error.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Bounded_normal_change_placement.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/GarlandHeckbert_plane_policies.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>

#include <array>
#include <string>
#include <vector>

namespace vpi {
namespace compare {

namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Mesh = CGAL::Surface_mesh<Point>;
namespace PMP = CGAL::Polygon_mesh_processing;
namespace SMS = CGAL::Surface_mesh_simplification;

/// Stops the collapse once the mesh has no more than `target` vertices (each collapse removes
/// one vertex, so this lands on the target exactly).
struct VertexCountStop
{
    const Mesh* mesh;
    std::size_t target;

    template<typename FT, typename Profile>
    bool operator()(const FT&, const Profile&, std::size_t, std::size_t) const
    {
        return mesh->number_of_vertices() <= target;
    }
};

} // namespace

DecimationResult decimateQuadric(const TriangleMesh& input, std::size_t targetVertices)
{
    if (targetVertices == 0) {
        throw Error(Error::Kind::InvalidSetting, "decimation vertex budget must be positive");
    }
    if (input.triangles.empty()) {
        throw Error(Error::Kind::InvalidInput, "cannot decimate a mesh without triangles");
    }

    std::vector<Point> points;
    points.reserve(input.vertices.size());
    for (const auto& v : input.vertices) points.emplace_back(v.x(), v.y(), v.z());
    std::vector<std::array<std::size_t, 3>> polygons;
    polygons.reserve(input.triangles.size());
    for (const auto& t : input.triangles) {
        for (int i = 0; i < 3; ++i) {
            if (t[i] >= input.vertices.size()) {
                throw Error(Error::Kind::InvalidInput, "mesh to decimate has a vertex index out of range");
            }
        }
        polygons.push_back({t[0], t[1], t[2]});
    }

    DecimationResult result;
    if (!PMP::is_polygon_soup_a_polygon_mesh(polygons)) {
        // Duplicate / degenerate triangles, non-manifold edges or vertices: CGAL's own repair.
        result.inputRepaired = true;
        PMP::repair_polygon_soup(points, polygons);
        PMP::orient_polygon_soup(points, polygons);
        if (!PMP::is_polygon_soup_a_polygon_mesh(polygons)) {
            throw Error(Error::Kind::InvalidInput,
                        "mesh to decimate is not an orientable polygon mesh even after repair");
        }
    }
    Mesh sm;
    PMP::polygon_soup_to_polygon_mesh(points, polygons, sm);

    const std::size_t verticesBefore = sm.number_of_vertices();
    if (sm.number_of_vertices() > targetVertices) {
        using GH = SMS::GarlandHeckbert_plane_policies<Mesh, Kernel>;
        using Placement = SMS::Bounded_normal_change_placement<GH::Get_placement>;
        GH gh(sm);
        const Placement placement(gh.get_placement());
        const VertexCountStop stop{&sm, targetVertices};
        const int collapsed = SMS::edge_collapse(
            sm, stop, CGAL::parameters::get_cost(gh.get_cost()).get_placement(placement));
        result.removedEdges = static_cast<std::size_t>(collapsed);
    }

    // Back to plain arrays, vertices in CGAL's (deterministic) index order.
    std::vector<std::uint32_t> index(sm.num_vertices(), 0);
    result.mesh.vertices.reserve(sm.number_of_vertices());
    for (Mesh::Vertex_index v : sm.vertices()) {
        index[v] = static_cast<std::uint32_t>(result.mesh.vertices.size());
        const Point& p = sm.point(v);
        result.mesh.vertices.emplace_back(p.x(), p.y(), p.z());
    }
    result.collapses = verticesBefore - result.mesh.vertices.size();
    result.mesh.triangles.reserve(sm.number_of_faces());
    for (Mesh::Face_index f : sm.faces()) {
        std::array<std::uint32_t, 3> tri{};
        int k = 0;
        for (Mesh::Vertex_index v : CGAL::vertices_around_face(sm.halfedge(f), sm)) {
            if (k == 3) {
                throw Error(Error::Kind::Internal, "CGAL decimation produced a non-triangle face");
            }
            tri[k++] = index[v];
        }
        if (k != 3) throw Error(Error::Kind::Internal, "CGAL decimation produced a degenerate face");
        result.mesh.triangles.push_back(tri);
    }
    return result;
}

} // namespace compare
} // namespace vpi
