// Checkpoints: bit-exact resume, and rejection of files truncated or corrupted at any byte.
#include "autodiff/serialize.h"
#include "autodiff/nn.h"
#include "autodiff/optimizers/adam.h"
#include "test_helpers.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

namespace lsf::ad {
namespace {

using test::uniform;

struct Model {
    ParameterSet params;
    MLP mlp;
    Adam adam;
    explicit Model(uint64_t seed)
        : mlp(params, "mlp", config(), seed), adam(params, opt_config()) {}
    static MLPConfig config() {
        MLPConfig c;
        c.widths = {2, 8, 1};
        c.hidden = Activation::Tanh;
        return c;
    }
    static OptimizerConfig opt_config() {
        OptimizerConfig c;
        c.lr = 1e-2;
        return c;
    }
    void train(int steps, const Tensor& x, const Tensor& t) {
        Tape tape;
        for (int i = 0; i < steps; ++i) {
            tape.reset();
            params.zero_grad();
            tape.backward(l2_loss(mlp.forward(tape, x), t));
            adam.step();
        }
    }
};

bool bit_equal(const Tensor& a, const Tensor& b) {
    return a.shape() == b.shape() && a.dtype() == b.dtype() &&
           std::memcmp(a.raw_data(), b.raw_data(), a.nbytes()) == 0;
}

TEST(Checkpoint, ResumeIsBitExact) {
    const Tensor x = uniform({32, 2}, -1, 1, 1, DType::F32),
                 t = uniform({32, 1}, -1, 1, 2, DType::F32);
    Model straight(5);
    straight.train(20, x, t);

    Model first(5);
    first.train(12, x, t);
    const std::string bytes = save_checkpoint(first.params, &first.adam);
    Model resumed(99);  // different init: everything must come from the checkpoint
    load_checkpoint(bytes, resumed.params, &resumed.adam);
    EXPECT_EQ(resumed.adam.step_count(), 12);
    resumed.train(8, x, t);

    for (size_t i = 0; i < straight.params.size(); ++i)
        EXPECT_TRUE(bit_equal(straight.params[i].value, resumed.params[i].value))
            << straight.params[i].name;
    const auto a = straight.adam.state(), b = resumed.adam.state();
    ASSERT_EQ(a.tensors.size(), b.tensors.size());
    for (size_t i = 0; i < a.tensors.size(); ++i)
        EXPECT_TRUE(bit_equal(a.tensors[i].second, b.tensors[i].second));
    EXPECT_EQ(a.step, b.step);
}

TEST(Checkpoint, FileRoundTrip) {
    Model m(3);
    const auto path = lsf::test::temp_dir() / "ck.bin";
    save_checkpoint_file(path, m.params, &m.adam);
    Model other(4);
    load_checkpoint_file(path, other.params, &other.adam);
    for (size_t i = 0; i < m.params.size(); ++i)
        EXPECT_TRUE(bit_equal(m.params[i].value, other.params[i].value));
    EXPECT_THROW(load_checkpoint_file(path.string() + ".missing", other.params), Error);
}

TEST(Checkpoint, EveryTruncationIsRejected) {
    Model m(6);
    const std::string bytes = save_checkpoint(m.params, &m.adam);
    for (size_t n = 0; n < bytes.size(); ++n) {
        Model target(7);
        const std::string before = save_checkpoint(target.params, &target.adam);
        EXPECT_THROW(
            load_checkpoint(std::string_view(bytes).substr(0, n), target.params, &target.adam),
            Error)
            << "truncated to " << n << " bytes";
        ASSERT_EQ(save_checkpoint(target.params, &target.adam), before)
            << "a failed load changed the model";
    }
}

TEST(Checkpoint, EveryCorruptedByteIsRejected) {
    Model m(8);
    const std::string bytes = save_checkpoint(m.params, &m.adam);
    Model target(9);
    const std::string before = save_checkpoint(target.params, &target.adam);
    for (size_t i = 0; i < bytes.size(); ++i) {
        std::string bad = bytes;
        bad[i] = static_cast<char>(bad[i] ^ 0x5A);
        EXPECT_THROW(load_checkpoint(bad, target.params, &target.adam), Error) << "byte " << i;
    }
    EXPECT_EQ(save_checkpoint(target.params, &target.adam), before);
    // Trailing garbage too.
    EXPECT_THROW(load_checkpoint(bytes + "x", target.params, &target.adam), Error);
}

TEST(Checkpoint, MessagesNameTheProblem) {
    Model m(10);
    const std::string bytes = save_checkpoint(m.params, &m.adam);
    auto message = [](auto&& fn) {
        try {
            fn();
        } catch (const Error& e) {
            return std::string(e.what());
        }
        return std::string("(no error)");
    };
    std::string bad = bytes;
    bad[0] = 'X';
    EXPECT_NE(message([&] {
                  load_checkpoint(bad, m.params, nullptr, "a.ckpt");
              }).find("a.ckpt: not an lsf"),
              std::string::npos);
    bad = bytes;
    bad[bytes.size() / 2] ^= 1;
    EXPECT_NE(message([&] { load_checkpoint(bad, m.params); }).find("checksum"), std::string::npos);
    bad = bytes;
    bad[8] = 7;  // version
    EXPECT_NE(message([&] { load_checkpoint(bad, m.params); }).find("version 7"),
              std::string::npos);

    // A well-formed file for a different model names the tensor.
    ParameterSet other;
    other.add("mlp.0.weight", Shape{3, 2});
    other.add("mlp.0.bias", Shape{8});
    other.add("mlp.1.weight", Shape{1, 8});
    other.add("mlp.1.bias", Shape{1});
    EXPECT_NE(message([&] { load_checkpoint(bytes, other); }).find("'mlp.0.weight'"),
              std::string::npos);
    // Optimizer type mismatch.
    OptimizerConfig sc;
    sc.type = "sgd";
    auto sgd = make_optimizer(m.params, sc);
    EXPECT_NE(message([&] { load_checkpoint(bytes, m.params, sgd.get()); }).find("'adam'"),
              std::string::npos);
}

TEST(Checkpoint, Crc32KnownValue) {
    EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);
    EXPECT_EQ(crc32("", 0), 0u);
}

}  // namespace
}  // namespace lsf::ad
