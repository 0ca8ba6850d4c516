#include "pyopenvdb_grid.h"

#ifdef VPI_PYOPENVDB
#include <boost/python.hpp>
#endif

namespace vpi::python {

bool pyopenvdbSupported()
{
#ifdef VPI_PYOPENVDB
    return true;
#else
    return false;
#endif
}

const openvdb::FloatGrid* pyopenvdbFloatGrid(PyObject* object)
{
#ifdef VPI_PYOPENVDB
    namespace bp = boost::python;
    // An lvalue conversion: the registry (filled when pyopenvdb is imported) finds the grid
    // inside the object's holder; nothing is copied and no reference is taken.
    const bp::object o{bp::handle<>(bp::borrowed(object))};
    bp::extract<openvdb::FloatGrid&> grid(o);
    if (grid.check()) return &grid();
#else
    (void)object;
#endif
    return nullptr;
}

} // namespace vpi::python
