// pyopenvdb_grid.h — the C++ grid behind a pyopenvdb.FloatGrid, without copying it.
//
// pyopenvdb (Debian's python3-openvdb) is a Boost.Python module over the same libopenvdb; its
// FloatGrid objects hold an openvdb::FloatGrid, which Boost.Python's converter registry hands
// out by reference. Kept apart from module.cpp so that only this file sees Boost.Python.
#pragma once

#include <Python.h>
#include <openvdb/openvdb.h>

namespace vpi::python {

/// True when the module was built with Boost.Python (pyopenvdb grids are accepted).
bool pyopenvdbSupported();

/// The grid @a object wraps when it is a pyopenvdb.FloatGrid, else null. The grid lives as long
/// as @a object. Needs the GIL.
const openvdb::FloatGrid* pyopenvdbFloatGrid(PyObject* object);

} // namespace vpi::python
