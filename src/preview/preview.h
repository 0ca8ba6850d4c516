// preview.h — headless pictures of a triangle mesh, drawn the way the paper's figures are.
//
// Crossno & Angel 1997 show each surface twice: (a) the triangles outlined in white over the
// coloured surface, (b) smooth shading. renderPreview() draws either panel or both side by side
// with a small software rasterizer (no display, no OpenGL); writePreviewPng() stores the picture
// as a PNG with libpng.
//
// Contract
// - Camera: it looks at the centre of the bounding box of the vertices the triangles use, from
//   the direction given by View (azimuth, elevation in degrees; default the three-quarter view
//   45 deg / 30 deg), with up = +Z (the samples' axis; Up::Y for y-up data). With Up::Z the
//   azimuth is measured from +X towards +Y, with Up::Y from +Z towards +X; elevation is the
//   angle above the plane normal to up. Right-handed and never mirrored: seen from azimuth 0,
//   elevation 0, the other horizontal axis (+Y for Up::Z, +X for Up::Y) points right and up
//   points up in the picture. The mesh is framed automatically: its projection is scaled
//   uniformly and centred so that it fills each panel up to `margin` (or so that the
//   projection of `framePoints`, when given, does; the camera then looks at their box).
// - Shading: vertex normals (TriangleMesh::normals when there is one per vertex, otherwise
//   area-weighted face normals) interpolated per pixel, perspective-correct (the paper used
//   Gouraud shading, i.e. colours interpolated; per-pixel normals avoid its blotchy
//   highlights); a camera-fixed light rig: Lambert key + fill light, ambient and a little
//   specular. Lighting is two-sided: each triangle is lit on the side the camera sees,
//   so open surfaces (the paper's hyperboloid) and inconsistently wound meshes look right.
// - Edges (Outlined panel): every triangle edge in `edgeColor`, `edgeWidth` output pixels wide,
//   drawn in the fragment stage (screen-space distance to the triangle's edges), so hidden
//   edges are depth-tested away; blended with `edgeOpacity` over the shading. Boundary edges
//   (used by one triangle) are drawn `boundaryWidth` wide in `boundaryColor` on every panel
//   when drawBoundaryEdges is set.
// - Anti-aliasing by supersampling (`supersample`^2 samples per pixel, box filter).
// - Deterministic: the same mesh and settings give byte-identical pixels and PNG bytes at any
//   thread count (TBB over row bands; within a band triangles are drawn in index order, depth
//   ties keep the lower triangle index). The PNG carries no time stamp.
// - An empty mesh (or one whose vertices are all non-finite) gives a background-only picture.
//
// Throws vpi::Error: Kind::InvalidSetting naming the bad setting (size, supersample, edge width or
// opacity, margin, field of view, view angles, colours, frame points), Kind::InvalidInput when a triangle
// references a vertex index >= #V, Kind::IO naming the path when the PNG cannot be
// written (nothing is left at the path: the file is written under a temporary name in the
// same directory and renamed).
#pragma once

#include "vdb_particle_iso/mesh.h"

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace vpi {

/// Camera direction, degrees.
struct View
{
    double azimuth = 45.0;   ///< around the up axis (see the contract above)
    double elevation = 30.0; ///< above the horizontal plane, in [-90, 90]
};

using Rgb = std::array<double, 3>; ///< components in [0, 1]

struct PreviewSettings
{
    enum class Style {
        Outlined, ///< (a) triangle edges over the shaded surface
        Smooth,   ///< (b) smooth shading only
        Both,     ///< (a) left, (b) right, each panel width/2 wide (left gets the smaller half)
    };
    enum class Up { Z, Y };

    int width = 800;                ///< whole picture, pixels, in [1, 16384] (>= 2 for Both)
    int height = 600;               ///< pixels, in [1, 16384]
    Style style = Style::Both;
    std::optional<View> view;       ///< unset: the automatic three-quarter view View{45, 30}
    Up up = Up::Z;
    /// World-space points to frame instead of the mesh's vertices: give two pictures the same
    /// points (e.g. the vertices of both meshes of a comparison, or the 8 corners of a box) and
    /// they get the same camera. Parts of the mesh far outside may be cut off. Empty: the mesh.
    std::vector<openvdb::math::Vec3d> framePoints;
    /// Vertical field of view of the perspective camera, degrees, in (0, 120); 0 gives an
    /// orthographic camera.
    double fieldOfView = 30.0;
    double margin = 0.05;           ///< empty border, fraction of the panel size, in [0, 0.45]

    Rgb color{0.80, 0.15, 0.10};    ///< surface: the paper's red (use kMarchingCubesPink for MC)
    Rgb background{1.0, 1.0, 1.0};  ///< white
    Rgb edgeColor{1.0, 1.0, 1.0};   ///< outlines, white as in the paper
    double edgeWidth = 1.0;         ///< outline width, output pixels, in (0, 16]
    /// Outline opacity in (0, 1]: below 1 the shading shows through, so a mesh whose triangles
    /// are smaller than the lines (the paper's "mass of white") keeps its shape on white.
    double edgeOpacity = 0.85;
    bool drawBoundaryEdges = true;  ///< mark holes: edges used by one triangle only
    Rgb boundaryColor{0.05, 0.10, 0.45}; ///< dark blue
    double boundaryWidth = 2.0;     ///< output pixels, in (0, 16]
    int supersample = 2;            ///< samples per pixel along each axis, in [1, 4]
};

/// The pink of the README's marching-cubes comparison pictures.
constexpr Rgb kMarchingCubesPink{0.95, 0.55, 0.70};

/// @throw vpi::Error (InvalidSetting) naming the first setting out of its documented range.
void validate(const PreviewSettings& settings);

/// Render @a mesh. @return width*height*3 bytes, RGB8, rows top to bottom.
std::vector<std::uint8_t> renderPreview(const TriangleMesh& mesh, const PreviewSettings& settings);

/// Render @a mesh and write it to @a path as an 8-bit RGB PNG (atomically; see the contract).
void writePreviewPng(const std::string& path, const TriangleMesh& mesh,
                     const PreviewSettings& settings);

/// Encode an RGB8 image (rows top to bottom) as PNG bytes; deterministic, no time stamp.
/// @throw vpi::Error (InvalidSetting) when rgb.size() != width*height*3, (Internal) when libpng fails.
std::vector<std::uint8_t> encodePng(const std::vector<std::uint8_t>& rgb, int width, int height);

/// Read any PNG with libpng, converted to RGB8. @return the pixels; @a width, @a height set.
/// @throw vpi::Error (InvalidInput) naming @a path when it cannot be read or decoded.
std::vector<std::uint8_t> readPng(const std::string& path, int& width, int& height);

} // namespace vpi
