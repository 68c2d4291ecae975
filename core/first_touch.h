// Buffers that a parallel loop fills: allocated without being written, so that their pages are
// first touched by the threads that fill them.
#pragma once

#include <memory>
#include <utility>

namespace lsf {

// An allocator whose value-initialisation is default-initialisation: std::vector<float,
// FirstTouchAllocator<float>>(n) leaves its floats unwritten, for a buffer whose every element a
// parallel loop writes next. First touching a page costs ~1 ms per MB on the VMs we run on
// (bench/RESULTS.md, "Neural runtime"), and the loop spreads that over the threads where a
// zeroing constructor would pay it on one.
template <typename T>
struct FirstTouchAllocator : std::allocator<T> {
    template <typename U>
    struct rebind {
        using other = FirstTouchAllocator<U>;
    };
    FirstTouchAllocator() = default;
    template <typename U>
    FirstTouchAllocator(const FirstTouchAllocator<U>&) noexcept {}
    template <typename U>
    void construct(U* p) noexcept {
        ::new (static_cast<void*>(p)) U;
    }
    template <typename U, typename... Args>
    void construct(U* p, Args&&... args) {
        ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
    }
};

}  // namespace lsf
