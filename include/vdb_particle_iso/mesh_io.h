// mesh_io.h — writing triangle meshes (OBJ, PLY, STL) and reading them (OBJ, PLY, STL, OFF).
// The library's one mesh reader: mesh_to_volume.h and samples.h read through it.
//
// Writing (format chosen by the file extension, case-insensitive):
//  - .obj: text; `v x y z` and, when the mesh has normals, `vn nx ny nz` (one per vertex, same
//    index), faces `f a//a b//b c//c` (1-based), or `f a b c` without normals. Numbers are
//    printed with %.9g (locale-independent), so float values round-trip exactly and doubles to
//    about 1e-9 relative.
//  - .ply: binary_little_endian 1.0; vertex x y z (float) [nx ny nz (float) when present]
//    [then each attribute: `NAME` (float) for a scalar, `NAMEx NAMEy NAMEz` for a vector, as
//    nx ny nz are for the normal]; face `property list uchar int vertex_indices`.
//    Only PLY carries TriangleMesh::attributes: OBJ and STL refuse a mesh that has some.
//  - .stl: binary; 80-byte header starting "vdb_particle_iso", per-facet normal computed from
//    the triangle (normalized cross product, (0,0,0) for degenerate triangles), float corners.
//  All writers are deterministic (no timestamps): identical meshes give identical bytes. Files
//  are written atomically (atomic_file.h).
//
// Reading: readMesh() accepts (format by extension, case-insensitive: .obj, .ply, .stl, .off)
//  - OBJ: `v` (w ignored), `vn`, `f` with corners a, a/b, a/b/c or a//c, 1-based or negative
//    (relative) indices; polygons are fan-triangulated; other statements are ignored. Normals:
//    each vertex takes the `vn` its first face corner names; if some vertex gets none, the
//    normals are kept only when the file has exactly one `vn` per `v` (then by index), else empty.
//  - PLY: ascii, binary_little_endian and binary_big_endian; vertex x y z of any scalar type,
//    optional nx ny nz; face list `vertex_indices` (or `vertex_index`) with any integer count
//    and index types; polygons fan-triangulated; other elements and properties are skipped.
//  - STL: binary (recognized by its size, 84 + 50 * #facets bytes) and ascii; corners with
//    bit-identical positions (+0 == -0) are merged into one vertex, so the topology is
//    recovered. No normals are returned for STL.
//  - OFF: ascii; optional header "OFF", "COFF", "NOFF" or "CNOFF" (on its own line or followed by
//    the counts), or no header (the file starts with the counts); '#' starts a comment anywhere;
//    blank lines skipped; vertex lines "x y z" (normals/colours after them ignored), face lines
//    "n i0 .. i(n-1)" with 0-based indices (face colours after them ignored); polygons
//    fan-triangulated; the edge count is ignored. Other variants (4OFF, STOFF, nOFF, OFF BINARY)
//    are refused naming the header. No normals are returned for OFF.
//  A file without faces reads as a mesh without triangles (not an error).
//
// Throws vpi::Error: Kind::InvalidSetting for an unknown extension when writing (the message names the
// path and the known extensions), for attributes in OBJ or STL and for attribute names that are
// not PLY property names or repeat one, Kind::InvalidInput for unreadable or malformed files and for an
// unknown extension when reading (naming the path and the line or byte offset), Kind::IO for
// write failures, Kind::Internal when the mesh to write is inconsistent (normals count != vertex
// count, index out of range). Messages read "cannot read mesh 'PATH' (line N): what".
#pragma once

#include "vdb_particle_iso/mesh.h"

#include <iosfwd>
#include <string>

namespace vpi {

enum class MeshFormat { Obj, Ply, Stl, Off };

/// The output format for @a path's extension (.obj, .ply, .stl; case-insensitive). OFF is read
/// only, so .off is refused like any other unknown extension:
/// throws Error(InvalidSetting) naming the path and the known extensions.
MeshFormat meshFormatFromPath(const std::string& path);

/// Write @a mesh to @a path atomically in the format of its extension.
void writeMesh(const std::string& path, const TriangleMesh& mesh);

/// Write @a mesh to a stream (binary mode for PLY/STL). Does not check the stream state.
/// Throws Error(InvalidSetting) for MeshFormat::Off (not writable).
void writeMesh(std::ostream& os, const TriangleMesh& mesh, MeshFormat format);

/// Read an OBJ, PLY, STL or OFF file (by extension). Positions and normals in file units.
TriangleMesh readMesh(const std::string& path);

/// Read a mesh of @a format from the rest of @a in (e.g. bytes taken out of an archive);
/// @a name stands for the path in error messages. PLY/STL need a stream in binary mode.
TriangleMesh readMesh(std::istream& in, MeshFormat format, const std::string& name);

} // namespace vpi
