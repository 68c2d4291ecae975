// The tape: recording rules, NoGrad, gradient accumulation, misuse errors, and the arena
// keeping memory flat over 1000 steps of a fixed graph.
#include "autodiff/tape.h"
#include "autodiff/nn.h"
#include "autodiff/ops.h"
#include "autodiff/optimizers/adam.h"
#include "test_helpers.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

// ---- heap accounting for this test binary: live bytes and their high-water mark.
namespace {
std::atomic<int64_t> g_live{0};
std::atomic<int64_t> g_peak{0};

void note_alloc(size_t n) {
    const int64_t live = g_live.fetch_add(static_cast<int64_t>(n)) + static_cast<int64_t>(n);
    int64_t peak = g_peak.load();
    while (live > peak && !g_peak.compare_exchange_weak(peak, live)) {
    }
}

constexpr size_t kHeader = 64;  // keeps every alignment up to 64 and stores the size

void* counted_new(size_t n, size_t align) {
    const size_t header = std::max(kHeader, align);
    void* base = nullptr;
    if (posix_memalign(&base, std::max(align, sizeof(void*)), n + header) != 0)
        throw std::bad_alloc();
    auto* p = static_cast<char*>(base) + header;
    reinterpret_cast<size_t*>(p)[-1] = n;
    reinterpret_cast<size_t*>(p)[-2] = header;
    note_alloc(n);
    return p;
}

void counted_delete(void* q) noexcept {
    if (!q) return;
    auto* p = static_cast<char*>(q);
    const size_t n = reinterpret_cast<size_t*>(p)[-1];
    const size_t header = reinterpret_cast<size_t*>(p)[-2];
    g_live.fetch_sub(static_cast<int64_t>(n));
    std::free(p - header);
}
}  // namespace

void* operator new(size_t n) { return counted_new(n, alignof(std::max_align_t)); }
void* operator new[](size_t n) { return counted_new(n, alignof(std::max_align_t)); }
void* operator new(size_t n, std::align_val_t a) { return counted_new(n, static_cast<size_t>(a)); }
void* operator new[](size_t n, std::align_val_t a) {
    return counted_new(n, static_cast<size_t>(a));
}
void* operator new(size_t n, const std::nothrow_t&) noexcept {
    try {
        return counted_new(n, alignof(std::max_align_t));
    } catch (...) {
        return nullptr;
    }
}
void* operator new[](size_t n, const std::nothrow_t&) noexcept {
    try {
        return counted_new(n, alignof(std::max_align_t));
    } catch (...) {
        return nullptr;
    }
}
void operator delete(void* p) noexcept { counted_delete(p); }
void operator delete[](void* p) noexcept { counted_delete(p); }
void operator delete(void* p, size_t) noexcept { counted_delete(p); }
void operator delete[](void* p, size_t) noexcept { counted_delete(p); }
void operator delete(void* p, std::align_val_t) noexcept { counted_delete(p); }
void operator delete[](void* p, std::align_val_t) noexcept { counted_delete(p); }
void operator delete(void* p, size_t, std::align_val_t) noexcept { counted_delete(p); }
void operator delete[](void* p, size_t, std::align_val_t) noexcept { counted_delete(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { counted_delete(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { counted_delete(p); }

namespace lsf::ad {
namespace {

using test::uniform;

TEST(Tape, ArenaKeepsPeakMemoryFlatOver1000Steps) {
    ParameterSet params;
    MLPConfig cfg;
    cfg.widths = {3, 16, 16, 2};
    cfg.hidden = Activation::Tanh;
    MLP mlp(params, "mlp", cfg, 7);
    OptimizerConfig oc;
    oc.lr = 1e-3;
    Adam adam(params, oc);
    const Tensor x = uniform({64, 3}, -1, 1, 1, DType::F32);
    const Tensor t = uniform({64, 2}, -1, 1, 2, DType::F32);
    Tape tape(4096);  // deliberately small: the first step must grow it

    auto step = [&] {
        tape.reset();
        const Tensor y = mlp.forward(tape, x);
        const Tensor loss = add(l2_loss(y, t), mul(mean(abs(y)), 1e-3));
        params.zero_grad();
        tape.backward(loss);
        adam.step();
    };
    for (int i = 0; i < 10; ++i) step();
    const TapeStats warm = tape.stats();
    const int64_t heap_warm_peak = g_peak.load();
    const int64_t heap_live_before = g_live.load();
    for (int i = 10; i < 1000; ++i) {
        step();
        const TapeStats s = tape.stats();
        ASSERT_EQ(s.arena_bytes_reserved, warm.arena_bytes_reserved) << "step " << i;
        ASSERT_EQ(s.arena_step_peak_bytes, warm.arena_step_peak_bytes) << "step " << i;
        ASSERT_EQ(s.node_capacity, warm.node_capacity) << "step " << i;
        ASSERT_EQ(s.value_capacity, warm.value_capacity) << "step " << i;
    }
    tape.reset();
    // After the merge the arena is a single block; nothing else accumulates on the heap.
    EXPECT_EQ(tape.arena().block_count(), 1u);
    EXPECT_LE(g_peak.load(), heap_warm_peak) << "heap high-water grew after warm-up";
    EXPECT_LE(g_live.load(), heap_live_before) << "heap bytes leaked across steps";
}

TEST(Tape, ArenaMergesBlocksAtReset) {
    Arena arena(256);
    for (int i = 0; i < 10; ++i) arena.allocate(1000);
    EXPECT_GT(arena.block_count(), 1u);
    const size_t peak = arena.step_peak_bytes();
    arena.reset();
    EXPECT_EQ(arena.block_count(), 1u);
    EXPECT_GE(arena.bytes_reserved(), peak);
    for (int i = 0; i < 10; ++i) arena.allocate(1000);
    EXPECT_EQ(arena.block_count(), 1u);
    // 64-byte alignment of every allocation.
    EXPECT_EQ(reinterpret_cast<uintptr_t>(arena.allocate(3)) % 64, 0u);
}

TEST(Tape, NoGradRecordsNothing) {
    ParameterSet ps;
    Parameter& w = ps.add("w", uniform({4}, -1, 1, 3));
    Tape tape;
    Tensor y;
    {
        NoGrad ng(tape);
        y = exp(mul(tape.param(w), 2.0));
        EXPECT_EQ(tape.stats().nodes, 0u);
        EXPECT_FALSE(y.requires_grad());
    }
    EXPECT_TRUE(tape.grad_enabled());
    EXPECT_THROW(tape.backward(sum(y)), Error);
    // Recording resumes after the scope.
    const Tensor z = sum(exp(tape.param(w)));
    EXPECT_TRUE(z.requires_grad());
    EXPECT_GT(tape.stats().nodes, 0u);
}

TEST(Tape, GradientsAccumulateAcrossBackwardCalls) {
    ParameterSet ps;
    Parameter& w = ps.add("w", uniform({5}, -1, 1, 4));
    Tape tape;
    auto run = [&] {
        tape.reset();
        tape.backward(sum(sin(tape.param(w))));
    };
    run();
    const std::vector<double> once = w.grad.to_vector();
    run();
    const std::vector<double> twice = w.grad.to_vector();
    for (size_t i = 0; i < once.size(); ++i) {
        EXPECT_DOUBLE_EQ(once[i], std::cos(w.value.at(static_cast<int64_t>(i))));
        EXPECT_DOUBLE_EQ(twice[i], 2 * once[i]);
    }
    ps.zero_grad();
    EXPECT_EQ(w.grad.to_vector(), std::vector<double>(5, 0.0));
}

TEST(Tape, FrozenParameterGetsNoGradient) {
    ParameterSet ps;
    Parameter& a = ps.add("a", uniform({3}, -1, 1, 5));
    Parameter& b = ps.add("b", uniform({3}, -1, 1, 6));
    b.trainable = false;
    Tape tape;
    tape.backward(sum(mul(tape.param(a), tape.param(b))));
    EXPECT_EQ(b.grad.to_vector(), std::vector<double>(3, 0.0));
    for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(a.grad.at(i), b.value.at(i));
}

TEST(Tape, IntermediateGradientIsReadable) {
    ParameterSet ps;
    Parameter& w = ps.add("w", Tensor::from_values({2}, {1.0, 2.0}));
    Tape tape;
    const Tensor h = mul(tape.param(w), 3.0);
    tape.backward(sum(mul(h, h)));  // d/dh = 2h
    const Tensor gh = tape.grad(h);
    ASSERT_TRUE(gh.defined());
    EXPECT_DOUBLE_EQ(gh.at(0), 6.0);
    EXPECT_DOUBLE_EQ(gh.at(1), 12.0);
    EXPECT_DOUBLE_EQ(w.grad.at(1), 36.0);
}

TEST(Tape, MisuseIsAnError) {
    ParameterSet ps;
    Parameter& w = ps.add("w", uniform({3}, -1, 1, 7));
    Tape tape;
    const Tensor y = exp(tape.param(w));
    EXPECT_THROW(tape.backward(y), Error);  // not a scalar
    const Tensor loss = sum(y);
    tape.backward(loss);
    EXPECT_THROW(tape.backward(loss), Error);  // twice
    tape.reset();
    EXPECT_THROW(y.at(0), Error);  // reading a reset step's buffer
    try {
        (void)exp(y);  // from the previous step
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("previous step"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("'exp'"), std::string::npos) << e.what();
    }
    Tape other;
    EXPECT_THROW(add(tape.param(w), other.param(w)), Error);  // two tapes
    EXPECT_THROW(exp(Tensor()), Error);                       // undefined
}

TEST(Tape, HeapConstantsStayAliveUntilReset) {
    ParameterSet ps;
    Parameter& w = ps.add("w", uniform({4}, -1, 1, 8));
    Tape tape;
    Tensor loss;
    {
        const Tensor c = uniform({4}, 1, 2, 9);  // dies before backward
        loss = sum(mul(tape.param(w), c));
    }
    tape.backward(loss);  // the node still reads c: the tape retained it
    const Tensor c = uniform({4}, 1, 2, 9);
    for (int i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(w.grad.at(i), c.at(i));
}

}  // namespace
}  // namespace lsf::ad
