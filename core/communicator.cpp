#include "core/communicator.h"

#include <algorithm>

namespace lsf {
namespace {

class SingleProcess final : public Communicator {
public:
    int rank() const override { return 0; }
    int size() const override { return 1; }
    void barrier() override {}
    void allgather(std::span<const std::byte> mine, std::span<std::byte> all) override {
        std::copy(mine.begin(), mine.end(), all.begin());
    }
};

}  // namespace

Communicator& single_process() {
    static SingleProcess comm;
    return comm;
}

}  // namespace lsf
