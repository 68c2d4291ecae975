#include "autodiff/serialize.h"

#include <array>
#include <bit>
#include <cstring>
#include <fstream>
#include <limits>

namespace lsf::ad {

using detail::fail;

static_assert(std::endian::native == std::endian::little,
              "checkpoints are little-endian; add byte swapping for this platform");

namespace {

constexpr char kMagic[8] = {'L', 'S', 'F', 'A', 'D', 'C', 'K', 'P'};
constexpr size_t kHeaderSize = 8 + 4 + 4 + 8;
constexpr uint32_t kMaxName = 4096;
constexpr uint32_t kFlagOptimizer = 1;

// ---- writing
class Writer {
public:
    template <typename T>
    void pod(T v) {
        const size_t at = out_.size();
        out_.resize(at + sizeof(T));
        std::memcpy(out_.data() + at, &v, sizeof(T));
    }
    void bytes(const void* p, size_t n) { out_.append(static_cast<const char*>(p), n); }
    void str(const std::string& s) {
        if (s.size() > kMaxName)
            fail("checkpoint: name longer than ", kMaxName, " bytes: ", s.substr(0, 64));
        pod<uint32_t>(static_cast<uint32_t>(s.size()));
        bytes(s.data(), s.size());
    }
    void tensor(const std::string& name, const Tensor& t) {
        if (!t.defined()) fail("checkpoint: tensor '", name, "' is undefined");
        str(name);
        pod<uint8_t>(static_cast<uint8_t>(t.dtype()));
        pod<uint8_t>(static_cast<uint8_t>(t.rank()));
        for (int64_t d : t.shape().dims()) pod<int64_t>(d);
        bytes(t.raw_data(), t.nbytes());
    }
    std::string& out() { return out_; }

private:
    std::string out_;
};

// ---- reading: every read is bounds-checked and names the field.
class Reader {
public:
    Reader(std::string_view data, size_t base, std::string_view source)
        : data_(data), base_(base), source_(source) {}

    void need(size_t n, const char* field) const {
        if (n > data_.size() - pos_)
            fail(source_, ": truncated: ", field, " needs ", n, " bytes at offset ", base_ + pos_,
                 ", only ", data_.size() - pos_, " left");
    }
    template <typename T>
    T pod(const char* field) {
        need(sizeof(T), field);
        T v;
        std::memcpy(&v, data_.data() + pos_, sizeof(T));
        pos_ += sizeof(T);
        return v;
    }
    std::string str(const char* field) {
        const auto n = pod<uint32_t>(field);
        if (n > kMaxName)
            fail(source_, ": ", field, " length ", n, " exceeds ", kMaxName, " at offset ",
                 base_ + pos_ - 4);
        need(n, field);
        std::string s(data_.data() + pos_, n);
        pos_ += n;
        return s;
    }
    std::pair<std::string, Tensor> tensor() {
        std::string name = str("tensor name");
        const auto dt = pod<uint8_t>("tensor dtype");
        if (dt > 1)
            fail(source_, ": tensor '", name, "': dtype code ", int(dt),
                 " (expected 0 = f32 or 1 = f64)");
        const auto rank = pod<uint8_t>("tensor rank");
        if (rank > kMaxRank)
            fail(source_, ": tensor '", name, "': rank ", int(rank), " exceeds ", kMaxRank);
        std::array<int64_t, kMaxRank> dims{};
        const auto dtype = static_cast<DType>(dt);
        // Bound the element count by the bytes left, so no size can overflow or over-read.
        uint64_t numel = 1;
        const uint64_t left = data_.size() - pos_;
        for (int k = 0; k < rank; ++k) {
            const auto d = pod<int64_t>("tensor dims");
            if (d < 0) fail(source_, ": tensor '", name, "': dim ", k, " is negative (", d, ")");
            dims[static_cast<size_t>(k)] = d;
            if (d != 0 && numel > left / static_cast<uint64_t>(d))
                fail(source_, ": tensor '", name, "': shape larger than the file");
            numel *= static_cast<uint64_t>(d);
        }
        const Shape shape(std::span<const int64_t>(dims.data(), rank));
        if (numel > (data_.size() - pos_) / dtype_size(dtype))
            fail(source_, ": truncated: tensor '", name, "' ", shape.str(), " needs ",
                 numel * dtype_size(dtype), " bytes at offset ", base_ + pos_, ", only ",
                 data_.size() - pos_, " left");
        Tensor t = Tensor::empty(shape, dtype);
        if (t.nbytes()) std::memcpy(t.raw_data(), data_.data() + pos_, t.nbytes());
        pos_ += t.nbytes();
        return {std::move(name), std::move(t)};
    }
    bool done() const { return pos_ == data_.size(); }
    size_t pos() const { return pos_; }

private:
    std::string_view data_;
    size_t pos_ = 0;
    size_t base_;
    std::string source_;
};

const std::array<uint32_t, 256>& crc_table() {
    static const std::array<uint32_t, 256> table = [] {
        std::array<uint32_t, 256> t{};
        for (uint32_t i = 0; i < 256; ++i) {
            uint32_t c = i;
            for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
            t[i] = c;
        }
        return t;
    }();
    return table;
}

}  // namespace

uint32_t crc32(const void* data, size_t size, uint32_t crc) {
    const auto& t = crc_table();
    const auto* p = static_cast<const uint8_t*>(data);
    crc = ~crc;
    for (size_t i = 0; i < size; ++i) crc = t[(crc ^ p[i]) & 0xFF] ^ (crc >> 8);
    return ~crc;
}

std::string encode_checkpoint(const Checkpoint& c) {
    Writer payload;
    payload.pod<uint32_t>(static_cast<uint32_t>(c.parameters.size()));
    for (const auto& [name, t] : c.parameters) payload.tensor(name, t);
    if (c.has_optimizer) {
        payload.str(c.optimizer.type);
        payload.pod<int64_t>(c.optimizer.step);
        payload.pod<int64_t>(c.optimizer.skipped);
        payload.pod<uint64_t>(std::bit_cast<uint64_t>(c.optimizer.lr));
        payload.pod<uint32_t>(static_cast<uint32_t>(c.optimizer.tensors.size()));
        for (const auto& [name, t] : c.optimizer.tensors) payload.tensor(name, t);
    }
    Writer w;
    w.bytes(kMagic, sizeof kMagic);
    w.pod<uint32_t>(kCheckpointVersion);
    w.pod<uint32_t>(c.has_optimizer ? kFlagOptimizer : 0);
    w.pod<uint64_t>(payload.out().size());
    w.bytes(payload.out().data(), payload.out().size());
    w.pod<uint32_t>(crc32(w.out().data(), w.out().size()));
    return std::move(w.out());
}

Checkpoint decode_checkpoint(std::string_view bytes, std::string_view source) {
    Reader header(bytes, 0, source);
    header.need(kHeaderSize, "header");
    if (std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
        fail(source, ": not an lsf autodiff checkpoint (bad magic)");
    for (size_t i = 0; i < sizeof kMagic; ++i) header.pod<char>("magic");
    const auto version = header.pod<uint32_t>("version");
    if (version != kCheckpointVersion)
        fail(source, ": checkpoint version ", version,
             " is not supported (this build reads version ", kCheckpointVersion, ")");
    const auto flags = header.pod<uint32_t>("flags");
    if (flags & ~kFlagOptimizer) fail(source, ": unknown flags 0x", std::hex, flags);
    const auto payload_size = header.pod<uint64_t>("payload size");
    if (payload_size > bytes.size() - kHeaderSize || bytes.size() - kHeaderSize - payload_size != 4)
        fail(source, ": size mismatch: header announces a ", payload_size,
             "-byte payload, the data holds ", bytes.size(),
             " bytes in all (truncated or trailing bytes)");
    const size_t crc_at = kHeaderSize + payload_size;
    uint32_t stored;
    std::memcpy(&stored, bytes.data() + crc_at, 4);
    const uint32_t actual = crc32(bytes.data(), crc_at);
    if (stored != actual)
        fail(source, ": checksum mismatch (stored 0x", std::hex, stored, ", computed 0x", actual,
             "): the file is corrupt");

    Reader r(bytes.substr(kHeaderSize, payload_size), kHeaderSize, source);
    Checkpoint c;
    const auto n = r.pod<uint32_t>("parameter count");
    for (uint32_t i = 0; i < n; ++i) c.parameters.push_back(r.tensor());
    if (flags & kFlagOptimizer) {
        c.has_optimizer = true;
        c.optimizer.type = r.str("optimizer type");
        c.optimizer.step = r.pod<int64_t>("optimizer step");
        c.optimizer.skipped = r.pod<int64_t>("optimizer skipped");
        c.optimizer.lr = std::bit_cast<double>(r.pod<uint64_t>("optimizer lr"));
        const auto m = r.pod<uint32_t>("optimizer tensor count");
        for (uint32_t i = 0; i < m; ++i) c.optimizer.tensors.push_back(r.tensor());
    }
    if (!r.done())
        fail(source, ": ", payload_size - r.pos(), " unexpected bytes at the end of the payload");
    return c;
}

std::string save_checkpoint(const ParameterSet& params, const Optimizer* opt) {
    Checkpoint c;
    for (const Parameter& p : params) c.parameters.emplace_back(p.name, p.value);
    if (opt) {
        c.has_optimizer = true;
        c.optimizer = opt->state();
    }
    return encode_checkpoint(c);
}

void load_checkpoint(std::string_view bytes, ParameterSet& params, Optimizer* opt,
                     std::string_view source) {
    Checkpoint c = decode_checkpoint(bytes, source);
    // Validate the whole match first: all-or-nothing.
    if (c.parameters.size() != params.size())
        fail(source, ": holds ", c.parameters.size(), " parameters, the model has ", params.size());
    std::vector<std::pair<Parameter*, const Tensor*>> copies;
    for (const auto& [name, t] : c.parameters) {
        Parameter* p = params.find(name);
        if (!p) fail(source, ": parameter '", name, "' is not in the model");
        if (p->value.shape() != t.shape() || p->value.dtype() != t.dtype())
            fail(source, ": parameter '", name, "' is ", t.shape().str(), " ",
                 dtype_name(t.dtype()), ", the model expects ", p->value.shape().str(), " ",
                 dtype_name(p->value.dtype()));
        copies.emplace_back(p, &t);
    }
    if (opt) {
        if (!c.has_optimizer) fail(source, ": has no optimizer state");
        try {
            opt->load_state(c.optimizer);  // validates before it copies
        } catch (const Error& e) {
            fail(source, ": ", e.what());
        }
    }
    for (auto& [p, t] : copies) p->value.copy_from(*t);
}

void save_checkpoint_file(const std::filesystem::path& path, const ParameterSet& params,
                          const Optimizer* opt) {
    const std::string bytes = save_checkpoint(params, opt);
    std::filesystem::path tmp = path;
    tmp += ".tmp";
    {
        std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
        if (!f) fail(tmp.string(), ": cannot open for writing");
        f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        f.flush();
        if (!f) fail(tmp.string(), ": write failed");
    }
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec) fail(path.string(), ": cannot rename from ", tmp.string(), ": ", ec.message());
}

void load_checkpoint_file(const std::filesystem::path& path, ParameterSet& params, Optimizer* opt) {
    std::ifstream f(path, std::ios::binary);
    if (!f) fail(path.string(), ": cannot open checkpoint");
    std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    if (f.bad()) fail(path.string(), ": read failed");
    load_checkpoint(bytes, params, opt, path.string());
}

}  // namespace lsf::ad
