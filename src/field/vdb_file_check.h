// vdb_file_check.h — the structure of a .vdb file, checked before OpenVDB reads it.
//
// OpenVDB's reader trusts the length fields of a file: a corrupt string length in the file's
// metadata, a grid descriptor or a transform makes it allocate that many bytes (gigabytes) and
// may put the garbage in its error message; a corrupt chunk size of a node's values overflows
// the heap. checkVdbFile() walks the same layout as io::File::open(), readAllGridMetadata() and
// readGrid() (OpenVDB 10: header, file metadata, grid descriptors, each grid's metadata and
// transform, and the tree of each float or double grid node by node) and refuses any length or
// count larger than the bytes left in the file, any offset outside it, any chunk of values of
// another size than its node needs, and any grid or map type OpenVDB does not know; it skips the
// values themselves. It also sends OpenVDB's log lines (warnings printed on stdout by default)
// to stderr, once per process.
//
// Throws vpi::Error (Kind::InvalidInput) with a one-line message naming the file and what is wrong;
// any text quoted from the file is cut short and its unprintable bytes escaped.
#pragma once

#include <openvdb/Grid.h>
#include <openvdb/io/File.h>

#include <memory>
#include <string>

namespace vpi::detail {

/// Check the .vdb file @a path (see above). Call after openvdb::initialize().
/// @throw vpi::Error (InvalidInput) when the file cannot be opened or its structure is corrupt.
void checkVdbFile(const std::string& path);

/// checkVdbFile(@a path), then the file opened by OpenVDB with its grids' metadata in @a metas.
/// @throw vpi::Error (InvalidInput) naming the file when it cannot be opened or read.
std::unique_ptr<openvdb::io::File> openCheckedVdbFile(const std::string& path, openvdb::GridPtrVec& metas);

/// The short name of a grid's value type, as a user knows it ("float", "vec3s", "mask").
std::string valueTypeName(const openvdb::GridBase& grid);

/// "'density' (float), 'vel' (vec3s)": the grids (only the scalar ones with @a scalarOnly,
/// volume.h), or "none".
std::string listGrids(const openvdb::GridPtrVec& grids, bool scalarOnly = false);

} // namespace vpi::detail
