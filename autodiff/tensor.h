// Tensor: a dense float32 / float64 array of rank 0..4, row-major and contiguous.
//
// A Tensor is a small handle (pointer + shape + dtype + where it lives). Two kinds of storage:
//  - heap: Tensor::zeros / full / from_values / empty / clone. Reference counted; copying the
//    handle shares the data. Parameters, optimizer state, batches of data and checkpoints use it.
//  - tape arena: every op output recorded on a Tape (autodiff/tape.h). Valid until the next
//    Tape::reset(); using it afterwards throws ("tensor from a previous step"). Call clone() to
//    keep a result beyond the step.
// Tensor::view wraps caller memory without copying (the caller keeps it alive).
//
// Broadcasting is never implicit in the storage: a Tensor is exactly its shape. The binary ops in
// autodiff/ops.h broadcast by one stated rule (right-aligned dims, each equal or 1) and reduce
// their gradients back with sum_to_shape; expand / sum_to_shape are also ops of their own.
//
// data<T>() is the raw row-major buffer (element [i0, i1, i2, i3] at
// ((i0 * d1 + i1) * d2 + i2) * d3 + i3); the runtime reads trained weights this way.
#pragma once

#include "autodiff/error.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace lsf::ad {

class Tape;

enum class DType : uint8_t { F32 = 0, F64 = 1 };

inline constexpr size_t dtype_size(DType t) { return t == DType::F32 ? 4 : 8; }
inline constexpr const char* dtype_name(DType t) { return t == DType::F32 ? "f32" : "f64"; }

template <typename T>
constexpr DType dtype_of();
template <>
constexpr DType dtype_of<float>() {
    return DType::F32;
}
template <>
constexpr DType dtype_of<double>() {
    return DType::F64;
}

// Calls fn(T{}) with T = float or double according to the dtype.
template <typename Fn>
decltype(auto) dispatch(DType t, Fn&& fn) {
    if (t == DType::F32) return fn(float{});
    return fn(double{});
}

inline constexpr int kMaxRank = 4;

// Up to 4 non-negative dims; rank 0 is a scalar with one element.
class Shape {
public:
    Shape() = default;
    Shape(std::initializer_list<int64_t> dims);
    explicit Shape(std::span<const int64_t> dims);

    int rank() const { return rank_; }
    int64_t operator[](int i) const { return dims_[static_cast<size_t>(i)]; }
    int64_t numel() const;
    std::span<const int64_t> dims() const { return {dims_.data(), static_cast<size_t>(rank_)}; }
    // Same dims with dim `axis` replaced (axis in [0, rank)).
    Shape with_dim(int axis, int64_t size) const;
    // Right-aligned to rank 4 with leading 1s (how kernels index every rank alike).
    std::array<int64_t, 4> padded4() const;

    bool operator==(const Shape& o) const;
    bool operator!=(const Shape& o) const { return !(*this == o); }
    std::string str() const;  // "[3, 4]"; "[]" for a scalar

private:
    std::array<int64_t, kMaxRank> dims_{};
    int rank_ = 0;
};

class Tensor {
public:
    Tensor() = default;  // undefined; defined() is false

    static Tensor empty(const Shape& shape, DType dtype = DType::F32);  // uninitialised
    static Tensor zeros(const Shape& shape, DType dtype = DType::F32);
    static Tensor full(const Shape& shape, double value, DType dtype = DType::F32);
    // values.size() must equal shape.numel(); converted to dtype.
    static Tensor from_values(const Shape& shape, std::span<const double> values,
                              DType dtype = DType::F64);
    static Tensor from_values(const Shape& shape, std::initializer_list<double> values,
                              DType dtype = DType::F64);
    static Tensor from_floats(const Shape& shape, std::span<const float> values);
    // No copy: `data` must hold shape.numel() elements of dtype and outlive every use.
    static Tensor view(void* data, const Shape& shape, DType dtype);

    bool defined() const { return defined_; }
    const Shape& shape() const { return shape_; }
    DType dtype() const { return dtype_; }
    int rank() const { return shape_.rank(); }
    int64_t dim(int i) const { return shape_[i]; }
    int64_t numel() const { return shape_.numel(); }
    size_t nbytes() const { return static_cast<size_t>(numel()) * dtype_size(dtype_); }

    // Typed raw buffer; throws if T is not the tensor's dtype.
    template <typename T>
    T* data() {
        check_dtype(dtype_of<T>());
        return static_cast<T*>(data_);
    }
    template <typename T>
    const T* data() const {
        check_dtype(dtype_of<T>());
        return static_cast<const T*>(data_);
    }
    void* raw_data() { return data_; }
    const void* raw_data() const { return data_; }

    double item() const;                  // numel() == 1
    double at(int64_t flat_index) const;  // bounds-checked, converted to double
    std::vector<double> to_vector() const;
    Tensor clone() const;               // heap deep copy, not on any tape
    void copy_from(const Tensor& src);  // same shape and dtype
    void fill(double value);

    // Where it lives. A tensor on a tape with value_id() >= 0 is tracked for gradients.
    Tape* tape() const { return tape_; }
    bool requires_grad() const { return value_ >= 0; }
    int32_t value_id() const { return value_; }
    uint32_t generation() const { return generation_; }

private:
    friend class Tape;
    friend struct TensorAccess;
    void check_dtype(DType t) const;
    void check_live() const;  // defined, and not from a tape step that was reset

    void* data_ = nullptr;
    Shape shape_;
    DType dtype_ = DType::F32;
    bool defined_ = false;
    std::shared_ptr<void> owner_;  // heap storage; null for arena or view
    Tape* tape_ = nullptr;
    int32_t value_ = -1;
    uint32_t generation_ = 0;
};

// Construction of tape tensors from the engine internals (ops, custom ops).
struct TensorAccess {
    static Tensor make(void* data, const Shape& shape, DType dtype, Tape* tape, int32_t value,
                       uint32_t generation);
    static const std::shared_ptr<void>& owner(const Tensor& t) { return t.owner_; }
    static void set_value(Tensor& t, int32_t value) { t.value_ = value; }
};

// 64-byte aligned heap block, shared (what heap Tensors hold).
std::shared_ptr<void> allocate_shared_aligned(size_t bytes);

}  // namespace lsf::ad
