#include "model/weights_file.h"

#include "core/json.h"

#include "core/bytes.h"
#include "core/error.h"
#include "core/fs.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <map>
#include <set>

namespace lsf {

using json = nlohmann::json;

namespace {

uint64_t align_up(uint64_t x, uint64_t a) { return (x + a - 1) / a * a; }

// Expected shape of every tensor of the config, by name.
std::map<std::string, std::vector<int64_t>> expected_shapes(const ModelConfig& config) {
    std::map<std::string, std::vector<int64_t>> out;
    for (const NetSpec& net : config.networks())
        for (int l = 0; l < net.layers(); ++l) {
            out[net.weight_name(l)] = {net.widths[size_t(l) + 1], net.widths[size_t(l)]};
            out[net.bias_name(l)] = {net.widths[size_t(l) + 1]};
        }
    return out;
}

std::string shape_str(const std::vector<int64_t>& s) {
    std::string r = "[";
    for (size_t i = 0; i < s.size(); ++i) r += (i ? ", " : "") + std::to_string(s[i]);
    return r + "]";
}

WeightsFile decode_checked(std::span<const uint8_t> bytes, const std::string& source,
                           uint64_t header_length, uint64_t stored);

}  // namespace

int64_t WeightsTensor::numel() const {
    int64_t n = 1;
    for (int64_t d : shape) n *= d;
    return n;
}

const WeightsTensor* WeightsFile::find(std::string_view name) const {
    for (const auto& t : tensors)
        if (t.name == name) return &t;
    return nullptr;
}

const WeightsTensor& WeightsFile::at(std::string_view name) const {
    if (const auto* t = find(name)) return *t;
    fail("weights file", "no tensor named \"{}\"", std::string(name));
}

json weights_normalisation_json(const ModelConfig& config) {
    return {
        {"lighting_energy",
         "E = luminance integral of the HDRI; token colours 4 pi L / E, field output x E"},
        {"colour_encoding", config.lighting.to_json().value("colour_encoding", "")},
        {"feature_encodings",
         {{"curvature", "asinh(H * curvature_scale_m)"},
          {"thickness", "log1p(t_mm) / log1p(thickness_max_mm)"},
          {"mfp", "log(mfp_mm)"}}},
        {"feature_names", feature_names(config.features)},
        {"position", "p_hat = (p - aabb_center) / max_half_extent"},
    };
}

std::string encode_weights_file(const ModelConfig& config,
                                const std::vector<WeightsTensor>& tensors, const json& producer) {
    const std::string where = "encode_weights_file";
    config.validate(where);
    const auto expected = expected_shapes(config);
    std::map<std::string, const WeightsTensor*> by_name;
    for (const auto& t : tensors) {
        auto e = expected.find(t.name);
        if (e == expected.end())
            fail(where, "tensor \"{}\" is not part of the model config", t.name);
        if (t.shape != e->second)
            fail(where, "tensor \"{}\" has shape {}, the config needs {}", t.name,
                 shape_str(t.shape), shape_str(e->second));
        if (int64_t(t.data.size()) != t.numel())
            fail(where, "tensor \"{}\" holds {} floats for shape {}", t.name, t.data.size(),
                 shape_str(t.shape));
        if (!by_name.emplace(t.name, &t).second) fail(where, "duplicate tensor \"{}\"", t.name);
    }
    for (const auto& [name, shape] : expected)
        if (!by_name.count(name)) fail(where, "missing tensor \"{}\"", name);

    // Table in networks() order, offsets 64-aligned.
    json table = json::array();
    std::vector<const WeightsTensor*> order;
    uint64_t offset = 0;
    for (const NetSpec& net : config.networks())
        for (int l = 0; l < net.layers(); ++l)
            for (const std::string& name : {net.weight_name(l), net.bias_name(l)}) {
                const WeightsTensor* t = by_name.at(name);
                const uint64_t bytes = uint64_t(t->numel()) * 4;
                table.push_back({{"name", name},
                                 {"dtype", "f32"},
                                 {"shape", t->shape},
                                 {"offset", offset},
                                 {"bytes", bytes}});
                order.push_back(t);
                offset = align_up(offset + bytes, kWeightsAlignment);
            }
    const uint64_t data_bytes = offset;

    json header = {
        {"format", "lsfw"},          {"version", kWeightsFormatVersion},
        {"model", config.to_json()}, {"normalisation", weights_normalisation_json(config)},
        {"data_bytes", data_bytes},  {"tensors", table}};
    if (!producer.is_null()) header["producer"] = producer;
    const std::string text = header.dump();

    ByteWriter w;
    w.put_bytes(kWeightsMagic, 4);
    w.put(kWeightsFormatVersion);
    w.put<uint64_t>(text.size());
    w.put_bytes(text.data(), text.size());
    // Each offset is 64-aligned from the 64-aligned data offset, so padding to 64 reaches it.
    for (const WeightsTensor* t : order) {
        w.pad_to(kWeightsAlignment);
        // Little-endian f32 on every platform we build for (x86-64, aarch64).
        w.put_bytes(t->data.data(), t->data.size() * 4);
    }
    w.pad_to(kWeightsAlignment);
    w.put(fnv1a64(w.bytes().data(), w.size()));
    return std::move(w.bytes());
}

void write_weights_file(const std::filesystem::path& path, const ModelConfig& config,
                        const std::vector<WeightsTensor>& tensors, const json& producer) {
    const std::string bytes = encode_weights_file(config, tensors, producer);
    atomic_write_bytes(path, bytes.data(), bytes.size());
}

WeightsFile decode_weights_file(std::span<const uint8_t> bytes, const std::string& source) {
    const uint64_t size = bytes.size();
    if (size < kWeightsPreambleBytes + 8)
        fail(source, "file is {} bytes, too short for a weights file (truncated?)", size);
    ByteReader r(bytes.first(size - 8), source);
    if (std::memcmp(r.get_bytes(4, "magic").data(), kWeightsMagic, 4) != 0)
        fail(source, "bad magic: not an .lsfw weights file");
    const uint32_t version = r.get<uint32_t>("version");
    if (version != kWeightsFormatVersion)
        fail(source, "unsupported format version {} (this build reads {})", version,
             kWeightsFormatVersion);
    const uint64_t header_length = r.get<uint64_t>("header length");
    if (header_length == 0 || header_length > kMaxHeaderBytes || header_length > r.remaining())
        fail(source, "header length {} does not fit in the file of {} bytes (truncated?)",
             header_length, size);
    // Checksum before parsing: any flipped or missing byte is caught here with one clear message
    // (the structural checks below still run, so a file with a forged checksum cannot overrun).
    const uint64_t stored = ByteReader(bytes.last(8), source).get<uint64_t>("checksum");
    const uint64_t computed = fnv1a64(bytes.data(), size - 8);
    if (stored != computed)
        fail(source,
             "checksum mismatch (stored {:016x}, computed {:016x}): file corrupt or truncated",
             stored, computed);

    try {
        return decode_checked(bytes, source, header_length, stored);
    } catch (const nlohmann::json::exception& e) {
        // A wrong JSON type deep in a field the validators above did not name.
        fail(source + ":header", "malformed header: {}", e.what());
    }
}

namespace {
WeightsFile decode_checked(std::span<const uint8_t> bytes, const std::string& source,
                           uint64_t header_length, uint64_t stored) {
    const uint64_t size = bytes.size();
    WeightsFile wf;
    wf.file_bytes = size;
    wf.checksum = stored;
    const char* htext = reinterpret_cast<const char*>(bytes.data() + kWeightsPreambleBytes);
    wf.header = parse_json(std::string_view(htext, header_length), source + ":header");
    JsonObject h(wf.header, source + ":header", "a JSON object (the header)");
    // The header's keys; "normalisation" and "producer" are descriptive, read by `lsf info`.
    h.known_keys(
        {"format", "version", "model", "normalisation", "data_bytes", "tensors", "producer"});
    std::string format;
    h.string("format", format);
    if (format != "lsfw") fail(h.field("format"), "expected \"lsfw\", got \"{}\"", format);
    wf.config = ModelConfig::from_json(h.require("model"), source + ":model");

    const uint64_t data_offset = align_up(kWeightsPreambleBytes + header_length, kWeightsAlignment);
    uint64_t data_bytes = 0;
    h.integer("data_bytes", data_bytes, kRequired);
    if (data_offset > size - 8 || data_bytes != size - 8 - data_offset)
        fail(h.field("data_bytes"),
             "{} data bytes at offset {} do not match the file size {} (truncated?)", data_bytes,
             data_offset, size);
    ByteReader data(bytes.subspan(data_offset, data_bytes), source);

    const auto expected = expected_shapes(wf.config);
    std::set<std::string> seen;
    std::vector<std::pair<uint64_t, uint64_t>> ranges;
    for (JsonObject& e : h.objects("tensors", kRequired, "a tensor entry")) {
        WeightsTensor t;
        e.string("name", t.name, kRequired);
        std::string dtype;
        e.string("dtype", dtype);
        const std::string wn = e.where() + " (" + t.name + ")";
        if (dtype != "f32") fail(wn + ".dtype", "expected \"f32\", got \"{}\"", dtype);
        const json& shape = e.require("shape");
        if (!shape.is_array() || shape.empty() || shape.size() > 4)
            fail(wn + ".shape", "expected an array of 1 to 4 dims, got {}", json_excerpt(shape));
        uint64_t numel = 1;
        for (const json& d : shape) {
            if (!d.is_number_integer() || d.get<int64_t>() <= 0 ||
                d.get<int64_t>() > kMaxTensorElements)
                fail(wn + ".shape", "expected positive integer dims, got {}", json_excerpt(shape));
            t.shape.push_back(d.get<int64_t>());
            numel *= uint64_t(d.get<int64_t>());
            if (numel > uint64_t(kMaxTensorElements))
                fail(wn + ".shape", "{} elements exceed the limit of {}", numel,
                     kMaxTensorElements);
        }
        uint64_t offset = 0, nbytes = 0;
        e.integer("offset", offset, kRequired);
        e.integer("bytes", nbytes, kRequired);
        e.finish();
        if (nbytes != numel * 4)
            fail(wn + ".bytes", "{} bytes for shape {} of f32 (expected {})", nbytes,
                 shape_str(t.shape), numel * 4);
        if (offset % kWeightsAlignment != 0)
            fail(wn + ".offset", "offset {} is not {}-byte aligned", offset, kWeightsAlignment);
        if (offset > data_bytes || nbytes > data_bytes - offset)
            fail(wn + ".offset", "bytes [{}, {}) lie outside the {} data bytes", offset,
                 offset + nbytes, data_bytes);
        auto ex = expected.find(t.name);
        if (ex == expected.end()) fail(wn, "tensor is not part of the model config's networks");
        if (ex->second != t.shape)
            fail(wn + ".shape", "shape {} does not match the config's {}", shape_str(t.shape),
                 shape_str(ex->second));
        if (!seen.insert(t.name).second) fail(wn, "duplicate tensor name");
        ranges.emplace_back(offset, nbytes);
        data.seek(offset, "tensor data");
        t.data.resize(numel);
        std::memcpy(t.data.data(), data.get_bytes(nbytes, "tensor data").data(), nbytes);
        wf.tensors.push_back(std::move(t));
    }
    for (const auto& [name, shape] : expected)
        if (!seen.count(name)) fail(source + ":header.tensors", "missing tensor \"{}\"", name);
    std::sort(ranges.begin(), ranges.end());
    for (size_t i = 1; i < ranges.size(); ++i)
        if (ranges[i - 1].first + ranges[i - 1].second > ranges[i].first)
            fail(source + ":header.tensors", "tensor data ranges overlap at offset {}",
                 ranges[i].first);
    return wf;
}
}  // namespace

WeightsFile read_weights_file(const std::filesystem::path& path) {
    const std::vector<uint8_t> bytes = read_file_bytes(path);
    return decode_weights_file(bytes, path.string());
}

json describe_weights_file(const WeightsFile& f) {
    json nets = json::array();
    for (const NetSpec& n : f.config.networks())
        nets.push_back({{"name", n.name},
                        {"widths", n.widths},
                        {"activation", activation_name(n.activation)},
                        {"output_activation", activation_name(n.output_activation)}});
    json table = f.header.value("tensors", json::array());
    int64_t params = 0;
    for (const auto& t : f.tensors) params += t.numel();
    json out = {{"kind", "weights"},
                {"format_version", f.header.value("version", 0)},
                {"bytes", f.file_bytes},
                {"checksum_fnv1a64", fmt::format("{:016x}", f.checksum)},
                {"parameters", params},
                {"networks", nets},
                {"model", f.header.at("model")},
                {"tensors", table}};
    if (f.header.contains("producer")) out["producer"] = f.header["producer"];
    return out;
}

}  // namespace lsf
