// Small .lsfw files for the tests of the reader (core), the runtime loader and the CLI: one
// place that builds a valid file, so every corruption test damages the same kind of bytes.
#pragma once

#include "model/model_config.h"
#include "model/weights_file.h"

#include <cstdint>
#include <string>
#include <vector>

namespace lsf::test {

// A deliberately tiny model (one Linear per net) so a test over every byte stays fast.
inline ModelConfig tiny_weights_config() {
    ModelConfig c;
    c.skydome.candidates = 16;
    c.skydome.K_max = 4;
    c.lighting.token_height = 2;
    c.lighting.token_width = 3;
    c.encoder.hidden = {};
    c.code_width = 2;
    c.material.hidden = {};
    c.field.hidden = {};
    c.terms.transfer_field = false;  // the code field: every network present, encoder included
    return c;
}

// Exactly config.networks()' tensors, filled with distinct non-zero values (a swapped or
// shifted tensor changes the decoded numbers).
inline std::vector<WeightsTensor> weights_tensors_for(const ModelConfig& c) {
    std::vector<WeightsTensor> out;
    float v = 0.25f;
    for (const NetSpec& n : c.networks())
        for (int l = 0; l < n.layers(); ++l) {
            WeightsTensor w{n.weight_name(l), {n.widths[size_t(l) + 1], n.widths[size_t(l)]}, {}};
            WeightsTensor b{n.bias_name(l), {n.widths[size_t(l) + 1]}, {}};
            for (WeightsTensor* t : {&w, &b}) {
                t->data.resize(size_t(t->numel()));
                for (float& x : t->data) x = (v = -v * 1.01f);
                out.push_back(*t);
            }
        }
    return out;
}

inline std::vector<uint8_t> encode_weights(const ModelConfig& c,
                                           const nlohmann::json& producer = nullptr) {
    const std::string s = encode_weights_file(c, weights_tensors_for(c), producer);
    return {s.begin(), s.end()};
}

// Recomputes the trailing checksum after tampering: the structural checks must still catch it
// (the reader never trusts the table because the checksum matched).
inline std::vector<uint8_t> reseal(std::vector<uint8_t> b) {
    const uint64_t h = fnv1a64(b.data(), b.size() - 8);
    for (int i = 0; i < 8; ++i) b[b.size() - 8 + size_t(i)] = uint8_t(h >> (8 * i));
    return b;
}

}  // namespace lsf::test
