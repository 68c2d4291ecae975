// The .lsfw weights file (DESIGN.md section 8): a frozen model as config + tensors, written by
// the trainer's export (train/export.h) and read by the runtime, which links core and model only.
//
// Byte layout (all integers little-endian):
//   offset 0   "LSFW"                      4-byte magic (kWeightsMagic)
//   offset 4   u32 format version          kWeightsFormatVersion
//   offset 8   u64 header_length           bytes of the JSON header, 1 .. kMaxHeaderBytes
//   offset 16  JSON header (UTF-8)         see below
//              zero padding                to data_offset = align64(16 + header_length)
//   data_offset  tensor data               data_bytes bytes; tensor i at data_offset +
//                                          offset_i, every offset_i a multiple of 64 (SIMD loads)
//   file_size - 8  u64 checksum            FNV-1a 64 (offset basis 0xcbf29ce484222325, prime
//                                          0x100000001b3) over every byte before it
// So file_size = data_offset + data_bytes + 8 exactly; anything else is rejected.
//
// JSON header:
//   {"format": "lsfw", "version": 1,
//    "model":  ModelConfig::to_json() (networks, terms, features, lighting and SkyDome settings),
//    "normalisation": {...}  how the inputs were normalised (descriptive: energy normaliser,
//                            feature encodings; the formulas live in model/model_config.h),
//    "data_bytes": u64,
//    "tensors": [{"name": "field.0.weight", "dtype": "f32", "shape": [64, 27],
//                 "offset": 0, "bytes": 6912}, ...],
//    "producer": {...}       optional free-form provenance (step, run, metrics)}
//
// Validation (read / decode): magic, version, header length within the file, header JSON parses
// (core/json.h parse_json: size and nesting capped) and has every field with the right type,
// ModelConfig::from_json accepts "model", each tensor's dtype is f32, shape has 1 to 4 positive
// dims and at most kMaxTensorElements elements (core/limits.h), bytes == 4 x numel, offset is
// 64-aligned and offset + bytes <= data_bytes (checked without overflow), tensors do not overlap,
// names are unique, the set of tensors is exactly the config's networks() weights [out, in] and
// biases [out], and the checksum matches. Each failure throws a distinct lsf::Error naming the
// source and what is wrong; the reader never reads out of bounds, whatever the bytes.
#pragma once

#include "core/bytes.h"
#include "core/limits.h"
#include "model/model_config.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace lsf {

inline constexpr char kWeightsMagic[4] = {'L', 'S', 'F', 'W'};
inline constexpr uint32_t kWeightsFormatVersion = 1;
inline constexpr size_t kWeightsAlignment = 64;
inline constexpr size_t kWeightsPreambleBytes = 16;  // magic + version + header length
// A header larger than this is corrupt, not a model (a big model's table is a few kB).
inline constexpr uint64_t kMaxHeaderBytes = kMaxJsonBytes;

// One f32 tensor, row-major.
struct WeightsTensor {
    std::string name;
    std::vector<int64_t> shape;
    std::vector<float> data;  // numel floats
    int64_t numel() const;
};

struct WeightsFile {
    nlohmann::json header;               // the whole JSON header as read
    ModelConfig config;                  // parsed from header["model"]
    std::vector<WeightsTensor> tensors;  // in table order
    uint64_t file_bytes = 0;
    uint64_t checksum = 0;

    // nullptr if absent.
    const WeightsTensor* find(std::string_view name) const;
    // Throws lsf::Error naming the tensor when absent.
    const WeightsTensor& at(std::string_view name) const;
};

// Serialises config + tensors (exactly config.networks()' tensors, any order; they are written in
// networks() order) into the layout above. `normalisation` and `producer` go into the header as
// given (null = omitted). Throws lsf::Error if the tensors do not match the config.
std::string encode_weights_file(const ModelConfig& config,
                                const std::vector<WeightsTensor>& tensors,
                                const nlohmann::json& producer = nullptr);
// Encodes and writes atomically (core/fs.h).
void write_weights_file(const std::filesystem::path& path, const ModelConfig& config,
                        const std::vector<WeightsTensor>& tensors,
                        const nlohmann::json& producer = nullptr);

// Validates and decodes; `source` names the bytes in errors (a path).
WeightsFile decode_weights_file(std::span<const uint8_t> bytes,
                                const std::string& source = "weights");
WeightsFile read_weights_file(const std::filesystem::path& path);

// The "normalisation" header block every file carries (descriptive).
nlohmann::json weights_normalisation_json(const ModelConfig& config);

// Summary for `lsf info model.lsfw [--json]`: version, bytes, checksum, parameter count, the
// networks with their widths, terms, SkyDome / feature / lighting settings, tensor table.
nlohmann::json describe_weights_file(const WeightsFile& file);

}  // namespace lsf
