#include "autodiff/tensor.h"

#include "autodiff/tape.h"

#include <algorithm>
#include <cstring>
#include <new>

namespace lsf::ad {

using detail::fail;

Shape::Shape(std::initializer_list<int64_t> dims)
    : Shape(std::span<const int64_t>(dims.begin(), dims.size())) {}

Shape::Shape(std::span<const int64_t> dims) {
    if (dims.size() > static_cast<size_t>(kMaxRank))
        fail("Shape: rank ", dims.size(), " exceeds the maximum of ", kMaxRank);
    rank_ = static_cast<int>(dims.size());
    for (size_t i = 0; i < dims.size(); ++i) {
        if (dims[i] < 0) fail("Shape: dim ", i, " is ", dims[i], ", expected >= 0");
        dims_[i] = dims[i];
    }
}

int64_t Shape::numel() const {
    int64_t n = 1;
    for (int i = 0; i < rank_; ++i) n *= dims_[static_cast<size_t>(i)];
    return n;
}

Shape Shape::with_dim(int axis, int64_t size) const {
    if (axis < 0 || axis >= rank_)
        fail("Shape::with_dim: axis ", axis, " out of range for ", str());
    Shape s = *this;
    s.dims_[static_cast<size_t>(axis)] = size;
    return s;
}

std::array<int64_t, 4> Shape::padded4() const {
    std::array<int64_t, 4> p{1, 1, 1, 1};
    for (int i = 0; i < rank_; ++i)
        p[static_cast<size_t>(4 - rank_ + i)] = dims_[static_cast<size_t>(i)];
    return p;
}

bool Shape::operator==(const Shape& o) const {
    if (rank_ != o.rank_) return false;
    for (int i = 0; i < rank_; ++i)
        if (dims_[static_cast<size_t>(i)] != o.dims_[static_cast<size_t>(i)]) return false;
    return true;
}

std::string Shape::str() const {
    std::string s = "[";
    for (int i = 0; i < rank_; ++i) {
        if (i) s += ", ";
        s += std::to_string(dims_[static_cast<size_t>(i)]);
    }
    return s + "]";
}

std::shared_ptr<void> allocate_shared_aligned(size_t bytes) {
    // At least one cache line so even an empty tensor has a valid, unique pointer.
    const size_t n = std::max<size_t>(64, (bytes + 63) / 64 * 64);
    void* p = ::operator new(n, std::align_val_t(64));
    return std::shared_ptr<void>(p, [](void* q) { ::operator delete(q, std::align_val_t(64)); });
}

Tensor TensorAccess::make(void* data, const Shape& shape, DType dtype, Tape* tape, int32_t value,
                          uint32_t generation) {
    Tensor t;
    t.data_ = data;
    t.shape_ = shape;
    t.dtype_ = dtype;
    t.defined_ = true;
    t.tape_ = tape;
    t.value_ = value;
    t.generation_ = generation;
    return t;
}

Tensor Tensor::empty(const Shape& shape, DType dtype) {
    Tensor t;
    t.shape_ = shape;
    t.dtype_ = dtype;
    t.defined_ = true;
    t.owner_ = allocate_shared_aligned(t.nbytes());
    t.data_ = t.owner_.get();
    return t;
}

Tensor Tensor::zeros(const Shape& shape, DType dtype) {
    Tensor t = empty(shape, dtype);
    std::memset(t.data_, 0, t.nbytes());
    return t;
}

Tensor Tensor::full(const Shape& shape, double value, DType dtype) {
    Tensor t = empty(shape, dtype);
    t.fill(value);
    return t;
}

Tensor Tensor::from_values(const Shape& shape, std::span<const double> values, DType dtype) {
    if (static_cast<int64_t>(values.size()) != shape.numel())
        fail("Tensor::from_values: ", values.size(), " values for shape ", shape.str(),
             " (expected ", shape.numel(), ")");
    Tensor t = empty(shape, dtype);
    dispatch(dtype, [&](auto tag) {
        using T = decltype(tag);
        T* d = static_cast<T*>(t.data_);
        for (size_t i = 0; i < values.size(); ++i) d[i] = static_cast<T>(values[i]);
    });
    return t;
}

Tensor Tensor::from_values(const Shape& shape, std::initializer_list<double> values, DType dtype) {
    return from_values(shape, std::span<const double>(values.begin(), values.size()), dtype);
}

Tensor Tensor::from_floats(const Shape& shape, std::span<const float> values) {
    if (static_cast<int64_t>(values.size()) != shape.numel())
        fail("Tensor::from_floats: ", values.size(), " values for shape ", shape.str(),
             " (expected ", shape.numel(), ")");
    Tensor t = empty(shape, DType::F32);
    std::memcpy(t.data_, values.data(), t.nbytes());
    return t;
}

Tensor Tensor::view(void* data, const Shape& shape, DType dtype) {
    if (!data && shape.numel() > 0) fail("Tensor::view: null data for shape ", shape.str());
    return TensorAccess::make(data, shape, dtype, nullptr, -1, 0);
}

void Tensor::check_live() const {
    if (!defined_) fail("Tensor: access to an undefined tensor");
    if (tape_ && tape_->generation() != generation_)
        fail("Tensor: ", shape_.str(),
             " is from a previous step (its tape was reset); clone() "
             "results that must outlive the step");
}

void Tensor::check_dtype(DType t) const {
    check_live();
    if (t != dtype_)
        fail("Tensor: data<", dtype_name(t), ">() on a ", dtype_name(dtype_), " tensor of shape ",
             shape_.str());
}

double Tensor::at(int64_t i) const {
    check_live();
    if (i < 0 || i >= numel())
        fail("Tensor::at: index ", i, " out of range for shape ", shape_.str());
    return dtype_ == DType::F32 ? static_cast<const float*>(data_)[i]
                                : static_cast<const double*>(data_)[i];
}

double Tensor::item() const {
    if (!defined_ || numel() != 1)
        fail("Tensor::item: expected exactly one element, shape is ", shape_.str());
    return at(0);
}

std::vector<double> Tensor::to_vector() const {
    std::vector<double> v(static_cast<size_t>(defined_ ? numel() : 0));
    for (size_t i = 0; i < v.size(); ++i) v[i] = at(static_cast<int64_t>(i));
    return v;
}

Tensor Tensor::clone() const {
    if (!defined_) return {};
    check_live();
    Tensor t = empty(shape_, dtype_);
    if (nbytes()) std::memcpy(t.data_, data_, nbytes());
    return t;
}

void Tensor::copy_from(const Tensor& src) {
    if (defined_) check_live();
    if (src.defined_) src.check_live();
    if (!defined_ || !src.defined_ || src.shape_ != shape_ || src.dtype_ != dtype_)
        fail("Tensor::copy_from: source ", src.shape_.str(), " ", dtype_name(src.dtype_),
             " does not match destination ", shape_.str(), " ", dtype_name(dtype_));
    if (nbytes() && src.data_ != data_) std::memcpy(data_, src.data_, nbytes());
}

void Tensor::fill(double value) {
    check_live();
    dispatch(dtype_, [&](auto tag) {
        using T = decltype(tag);
        std::fill_n(static_cast<T*>(data_), numel(), static_cast<T>(value));
    });
}

}  // namespace lsf::ad
