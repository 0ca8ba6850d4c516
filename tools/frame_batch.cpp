// frame_batch.cpp — see frame_batch.h.
#include "frame_batch.h"

#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <thread>
#include <vector>

namespace vpi {
namespace batch {

int runFrames(std::size_t count, const Settings& settings, const std::function<int(std::size_t)>& run,
              const std::function<void(std::size_t, std::optional<int>)>& done)
{
    enum State { Waiting, Finished, NotStarted };
    std::vector<State> state(count, Waiting);
    std::vector<int> status(count, 0);
    std::atomic<std::size_t> next{0};
    std::atomic<bool> stop{false};
    std::mutex mutex;
    std::size_t reported = 0;   // frames handed to done(), under mutex

    // Hand over every finished frame whose predecessors are all handed over.
    const auto flush = [&] {
        while (reported < count && state[reported] != Waiting) {
            const std::size_t i = reported++;
            done(i, state[i] == Finished ? std::optional<int>(status[i]) : std::nullopt);
        }
    };
    const auto worker = [&] {
        tbb::task_arena arena(std::max(1, settings.threadsPerFrame));
        for (std::size_t i; (i = next.fetch_add(1)) < count;) {
            if (stop.load()) {
                std::lock_guard<std::mutex> lock(mutex);
                state[i] = NotStarted;
                flush();
                continue;
            }
            int s = 5;
            try {
                arena.execute([&] { s = run(i); });
            } catch (...) {
                s = 5;
            }
            if (s != 0 && settings.failFast) stop.store(true);
            std::lock_guard<std::mutex> lock(mutex);
            state[i] = Finished;
            status[i] = s;
            flush();
        }
    };
    const std::size_t threads = std::min<std::size_t>(std::size_t(std::max(1, settings.jobs)), count);
    std::vector<std::thread> pool;
    for (std::size_t t = 1; t < threads; ++t) pool.emplace_back(worker);
    if (count > 0) worker();
    for (std::thread& t : pool) t.join();
    for (std::size_t i = 0; i < count; ++i) {
        if (state[i] == Finished && status[i] != 0) return status[i];
    }
    return 0;
}

} // namespace batch
} // namespace vpi
