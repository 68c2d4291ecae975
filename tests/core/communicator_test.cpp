// The communicator's single-process group, and the collectives' contract on a group of threads
// (tests/thread_communicator.h), which the data-parallel trainer tests rely on.
#include "core/communicator.h"
#include "thread_communicator.h"

#include <gtest/gtest.h>

#include <atomic>

namespace lsf {
namespace {

TEST(Communicator, SingleProcessIsRankZeroOfOne) {
    Communicator& c = single_process();
    EXPECT_EQ(c.rank(), 0);
    EXPECT_EQ(c.size(), 1);
    c.barrier();  // returns at once
    const std::vector<double> mine = {1.5, -2.0, 3.25};
    EXPECT_EQ(allgather_values<double>(c, mine), mine);
}

TEST(Communicator, AllgatherPutsEachRanksBlockInRankOrderOnEveryRank) {
    constexpr int kRanks = 3;
    test::ThreadGroup group(kRanks);
    std::atomic<int> checked{0};
    group.run([&](Communicator& c) {
        EXPECT_EQ(c.size(), kRanks);
        for (int round = 0; round < 4; ++round) {  // the buffer is reused safely
            const std::vector<int> mine = {c.rank(), 10 * c.rank() + round};
            const std::vector<int> all = allgather_values<int>(c, mine);
            ASSERT_EQ(all.size(), size_t(2 * kRanks));
            for (int r = 0; r < kRanks; ++r) {
                EXPECT_EQ(all[size_t(2 * r)], r);
                EXPECT_EQ(all[size_t(2 * r + 1)], 10 * r + round);
            }
        }
        c.barrier();
        ++checked;
    });
    EXPECT_EQ(checked.load(), kRanks);
}

}  // namespace
}  // namespace lsf
