// grid_key.h — the key of a cell of the uniform grids the library hashes points and boxes into.
#pragma once

#include <cstdint>

namespace vpi {
namespace detail {

/// Key of grid cell (i, j, k), for |i|, |j|, |k| < 2^20; distinct cells may share a key, which
/// only merges their lists.
inline std::uint64_t gridCellKey(std::int64_t i, std::int64_t j, std::int64_t k)
{
    return (std::uint64_t(i + (1 << 20)) << 42) ^ (std::uint64_t(j + (1 << 20)) << 21) ^
           std::uint64_t(k + (1 << 20));
}

} // namespace detail
} // namespace vpi
