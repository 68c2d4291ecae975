// N threads as the N ranks of one job, for in-process tests of code that takes an
// lsf::Communicator (core/communicator.h): ThreadGroup(2).run([](Communicator& c) { ... }).
// Every rank must reach every collective (as under MPI); an exception on one rank while the
// others wait in a collective would hang the test, so callers keep throws symmetric.
#pragma once

#include "core/communicator.h"

#include <barrier>
#include <cstring>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace lsf::test {

class ThreadGroup {
public:
    explicit ThreadGroup(int size) : size_(size), sync_(size) {
        for (int r = 0; r < size; ++r) ranks_.push_back(std::make_unique<Rank>(*this, r));
    }

    // fn(rank's communicator) on one thread per rank; rethrows the first rank's exception.
    void run(const std::function<void(Communicator&)>& fn) {
        std::vector<std::exception_ptr> errors(size_t(size_), nullptr);
        std::vector<std::thread> threads;
        for (int r = 0; r < size_; ++r)
            threads.emplace_back([&, r] {
                try {
                    fn(*ranks_[size_t(r)]);
                } catch (...) {
                    errors[size_t(r)] = std::current_exception();
                }
            });
        for (auto& t : threads) t.join();
        for (auto& e : errors)
            if (e) std::rethrow_exception(e);
    }

private:
    class Rank final : public Communicator {
    public:
        Rank(ThreadGroup& g, int rank) : g_(g), rank_(rank) {}
        int rank() const override { return rank_; }
        int size() const override { return g_.size_; }
        void barrier() override { g_.sync_.arrive_and_wait(); }
        void allgather(std::span<const std::byte> mine, std::span<std::byte> all) override {
            // The previous collective's readers are done before the buffer changes.
            g_.sync_.arrive_and_wait();
            if (rank_ == 0) g_.buffer_.resize(all.size());
            g_.sync_.arrive_and_wait();
            std::memcpy(g_.buffer_.data() + size_t(rank_) * mine.size(), mine.data(), mine.size());
            g_.sync_.arrive_and_wait();
            std::memcpy(all.data(), g_.buffer_.data(), all.size());
        }

    private:
        ThreadGroup& g_;
        int rank_;
    };

    int size_;
    std::barrier<> sync_;
    std::vector<std::byte> buffer_;
    std::vector<std::unique_ptr<Rank>> ranks_;
};

}  // namespace lsf::test
