// frame_batch.h — independent frames run a few at a time, their outcomes reported in frame order.
//
// runFrames() runs frames 0 .. count-1 on @a jobs threads of its own, each frame inside a
// tbb::task_arena of @a threadsPerFrame threads, and hands each outcome to @a done in frame
// order, as soon as that frame and every frame before it are done. With failFast, a failure
// stops new frames from starting; those are reported as not started.
#pragma once

#include <cstddef>
#include <functional>
#include <optional>

namespace vpi {
namespace batch {

struct Settings
{
    int jobs = 1;              ///< frames in flight at once (>= 1)
    int threadsPerFrame = 1;   ///< the size of each frame's task arena (>= 1)
    bool failFast = false;     ///< a failed frame stops frames that have not started
};

/// @param run   frame index -> its exit status (0: it succeeded); called on a batch thread,
///              inside the frame's arena; must not throw (an exception counts as status 5).
/// @param done  (frame index, its status, or none when it was not started), called in frame
///              order, one call at a time.
/// @return the status of the first failing frame in frame order, 0 when none failed.
int runFrames(std::size_t count, const Settings& settings, const std::function<int(std::size_t)>& run,
              const std::function<void(std::size_t, std::optional<int>)>& done);

} // namespace batch
} // namespace vpi
