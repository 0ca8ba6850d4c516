// particle_arrays.h — the per-particle arrays of the particle system as one structure of
// arrays: every array added to a ParticleArrays is resized, copied, compacted and permuted with
// the others, so that no operation can forget one (after pmp-library's PropertyContainer).
#pragma once

#include <tbb/task_group.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace vpi::detail {

class ParticleArrays
{
public:
    ParticleArrays() = default;
    ParticleArrays(const ParticleArrays&) = delete;   // the references add() gave point here
    ParticleArrays& operator=(const ParticleArrays&) = delete;

    /// A new array of the current size. The reference stays valid as long as the container.
    template<typename T> std::vector<T>& add()
    {
        auto array = std::make_unique<Array<T>>();
        array->data.resize(size());
        std::vector<T>& data = array->data;
        mArrays.push_back(std::move(array));
        return data;
    }

    std::size_t size() const { return mArrays.empty() ? 0 : mArrays.front()->size(); }

    void resize(std::size_t n)
    {
        for (auto& a : mArrays) a->resize(n);
    }

    /// Particle @a from into slot @a to, in every array.
    void copy(std::size_t from, std::size_t to)
    {
        for (auto& a : mArrays) a->copy(from, to);
    }

    /// Keep the particles @a keep (old slots, increasing) in slots 0..keep.size()-1, in place;
    /// slots before @a first do not move. One task per array.
    void compact(const std::vector<std::uint32_t>& keep, std::size_t first)
    {
        tbb::task_group tasks;
        for (auto& a : mArrays) tasks.run([&a, &keep, first] { a->compact(keep, first); });
        tasks.wait();
    }

    /// Particle @a newToOld[k] to slot k. One task per array.
    void permute(const std::vector<std::uint32_t>& newToOld)
    {
        tbb::task_group tasks;
        for (auto& a : mArrays) tasks.run([&a, &newToOld] { a->permute(newToOld); });
        tasks.wait();
    }

private:
    struct Base
    {
        virtual ~Base() = default;
        virtual std::size_t size() const = 0;
        virtual void resize(std::size_t n) = 0;
        virtual void copy(std::size_t from, std::size_t to) = 0;
        virtual void compact(const std::vector<std::uint32_t>& keep, std::size_t first) = 0;
        virtual void permute(const std::vector<std::uint32_t>& newToOld) = 0;
    };

    template<typename T> struct Array final : Base
    {
        std::vector<T> data;
        std::vector<T> spare;   // permute's scratch, kept for its capacity

        std::size_t size() const override { return data.size(); }
        void resize(std::size_t n) override { data.resize(n); }
        void copy(std::size_t from, std::size_t to) override { data[to] = data[from]; }
        void compact(const std::vector<std::uint32_t>& keep, std::size_t first) override
        {
            // A survivor only moves down (keep[j] >= j): the slots it overwrites were read.
            for (std::size_t j = first; j < keep.size(); ++j) data[j] = data[keep[j]];
            data.resize(keep.size());
        }
        void permute(const std::vector<std::uint32_t>& newToOld) override
        {
            spare.resize(newToOld.size());
            for (std::size_t k = 0; k < newToOld.size(); ++k) spare[k] = data[newToOld[k]];
            data.swap(spare);
        }
    };

    std::vector<std::unique_ptr<Base>> mArrays;
};

} // namespace vpi::detail
