// Arena: bump allocator for one training step's graph buffers.
//
// Every op output, gradient and VJP scratch buffer of a step comes from here; Tape::reset()
// rewinds it. When a step outgrows the current block a new block is chained, and at the next
// reset the blocks are merged into one of the total size, so after the first step of a fixed
// graph the arena never allocates again (memory stays flat; tests/autodiff/tape_test.cpp runs
// 1000 steps to check). All allocations are 64-byte aligned (SIMD loads, no false sharing
// between per-chunk partial buffers).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace lsf::ad {

class Arena {
public:
    explicit Arena(size_t initial_bytes = size_t{1} << 20);
    Arena(const Arena&) = delete;
    Arena& operator=(const Arena&) = delete;

    // Uninitialised, 64-byte aligned; valid until reset().
    void* allocate(size_t bytes);
    template <typename T>
    T* allocate(int64_t count) {
        return static_cast<T*>(allocate(static_cast<size_t>(count) * sizeof(T)));
    }

    void reset();

    // Debugging aid: fill every allocation with 0xFF bytes (NaN in f32 and f64), so code that
    // reads a buffer it should have written first produces NaN. gradcheck turns it on.
    void set_poison(bool on) { poison_ = on; }

    size_t bytes_used() const { return used_before_current_ + offset_; }  // this step
    size_t step_peak_bytes() const { return step_peak_; }  // this step's high-water mark
    size_t peak_bytes() const { return peak_; }            // since construction
    size_t bytes_reserved() const { return reserved_; }    // held from the system
    size_t block_count() const { return blocks_.size(); }

private:
    struct Block {
        std::unique_ptr<std::byte, void (*)(std::byte*)> data;
        size_t size;
    };
    static Block make_block(size_t bytes);

    std::vector<Block> blocks_;
    size_t current_ = 0;  // index of the block being filled
    size_t offset_ = 0;   // bytes used in blocks_[current_]
    size_t used_before_current_ = 0;
    size_t step_peak_ = 0;
    size_t peak_ = 0;
    size_t reserved_ = 0;
    bool poison_ = false;
};

}  // namespace lsf::ad
