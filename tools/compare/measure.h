// measure.h — the two small measures the comparison's sources share: wall time and count distance.
#pragma once

#include <chrono>
#include <cstddef>

namespace vpi {
namespace compare {

/// Wall-clock seconds from @a t0 to now.
inline double secondsSince(std::chrono::steady_clock::time_point t0)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// |a - b| for counts.
inline std::size_t countDistance(std::size_t a, std::size_t b) { return a > b ? a - b : b - a; }

} // namespace compare
} // namespace vpi
