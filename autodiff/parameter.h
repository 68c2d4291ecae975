// Parameters: trainable tensors that live outside the tape arena, with stable names.
//
// A ParameterSet owns its Parameters (addresses never move, so modules and optimizers hold
// Parameter*) in insertion order; names are unique and are the keys of checkpoints and weights
// files ("mlp.0.weight"). value and grad are heap tensors of the same shape and dtype; the tape
// accumulates (+=) into grad, so several backward() calls before an optimizer step add up
// (gradient accumulation) until zero_grad().
#pragma once

#include "autodiff/tensor.h"

#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace lsf::ad {

struct Parameter {
    std::string name;
    Tensor value;
    Tensor grad;
    bool trainable = true;  // false: frozen, used as a constant, skipped by optimizers
};

class ParameterSet {
public:
    ParameterSet() = default;
    ParameterSet(const ParameterSet&) = delete;
    ParameterSet& operator=(const ParameterSet&) = delete;
    ParameterSet(ParameterSet&&) = default;
    ParameterSet& operator=(ParameterSet&&) = default;

    // Zero-initialised value. Throws on an empty or duplicate name.
    Parameter& add(std::string name, const Shape& shape, DType dtype = DType::F32);
    // Takes a copy of `value` (any tensor) as the initial value.
    Parameter& add(std::string name, const Tensor& value);

    Parameter* find(std::string_view name);
    const Parameter* find(std::string_view name) const;
    Parameter& at(std::string_view name);  // throws naming the missing parameter
    const Parameter& at(std::string_view name) const;

    size_t size() const { return params_.size(); }
    Parameter& operator[](size_t i) { return *params_[i]; }
    const Parameter& operator[](size_t i) const { return *params_[i]; }

    void zero_grad();
    int64_t num_elements() const;

    template <typename P, typename It>
    struct Iter {
        It it;
        P& operator*() const { return **it; }
        P* operator->() const { return it->get(); }
        Iter& operator++() {
            ++it;
            return *this;
        }
        bool operator!=(const Iter& o) const { return it != o.it; }
        bool operator==(const Iter& o) const { return it == o.it; }
    };
    using Storage = std::vector<std::unique_ptr<Parameter>>;
    auto begin() { return Iter<Parameter, Storage::iterator>{params_.begin()}; }
    auto end() { return Iter<Parameter, Storage::iterator>{params_.end()}; }
    auto begin() const { return Iter<const Parameter, Storage::const_iterator>{params_.begin()}; }
    auto end() const { return Iter<const Parameter, Storage::const_iterator>{params_.end()}; }

private:
    Storage params_;
};

}  // namespace lsf::ad
