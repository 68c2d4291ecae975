#include "train/checkpoint.h"

#include "core/json.h"

#include "autodiff/serialize.h"
#include "core/bytes.h"
#include "core/error.h"
#include "core/fs.h"

#include <spdlog/spdlog.h>

#include <cstring>
#include <fstream>
#include <type_traits>

namespace lsf::train {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

constexpr char kMagic[8] = {'L', 'S', 'F', 'T', 'R', 'A', 'I', 'N'};

std::string hex(uint64_t v) { return fmt::format("{:016x}", v); }
uint64_t from_hex(const json& j, const std::string& where) {
    if (!j.is_string() || j.get<std::string>().size() != 16)
        fail(where, "expected a 16-digit hex string");
    const std::string s = j.get<std::string>();
    uint64_t v = 0;
    for (char c : s) {
        int d = (c >= '0' && c <= '9') ? c - '0' : (c >= 'a' && c <= 'f') ? c - 'a' + 10 : -1;
        if (d < 0) fail(where, "expected a hex string, got \"{}\"", s);
        v = (v << 4) | uint64_t(d);
    }
    return v;
}

}  // namespace

static_assert(std::is_trivially_copyable_v<ad::Rng> && sizeof(ad::Rng) == 32,
              "checkpoints store ad::Rng as its four state words");

std::array<uint64_t, 4> rng_state(const ad::Rng& rng) {
    std::array<uint64_t, 4> s;
    std::memcpy(s.data(), &rng, sizeof(rng));
    return s;
}

ad::Rng rng_from_state(const std::array<uint64_t, 4>& state) {
    ad::Rng rng;
    std::memcpy(&rng, state.data(), sizeof(rng));
    return rng;
}

std::string encode_train_checkpoint(const TrainCheckpoint& c) {
    uint64_t elapsed_bits;
    std::memcpy(&elapsed_bits, &c.elapsed_seconds, 8);
    json meta = {{"train_config", c.train_config},
                 {"step", c.step},
                 {"rng", {hex(c.rng[0]), hex(c.rng[1]), hex(c.rng[2]), hex(c.rng[3])}},
                 {"elapsed_seconds", hex(elapsed_bits)},
                 {"extra", c.extra}};
    const std::string text = meta.dump();
    ByteWriter w;
    w.put_bytes(kMagic, 8);
    w.put(kTrainCheckpointVersion);
    w.put<uint64_t>(text.size());
    w.put_bytes(text.data(), text.size());
    w.put<uint64_t>(c.state.size());
    w.put_bytes(c.state.data(), c.state.size());
    w.put<uint32_t>(ad::crc32(w.bytes().data(), w.size()));
    return std::move(w.bytes());
}

TrainCheckpoint decode_train_checkpoint(std::string_view b, const std::string& source) {
    const uint64_t size = b.size();
    if (size < 8 + 4 + 8 + 8 + 4)
        fail(source, "{} bytes: too short for a checkpoint (truncated?)", size);
    ByteReader r(b.substr(0, size - 4), source);
    if (std::memcmp(r.get_bytes(8, "magic").data(), kMagic, 8) != 0)
        fail(source, "bad magic: not a training checkpoint");
    const uint32_t version = r.get<uint32_t>("version");
    if (version != kTrainCheckpointVersion)
        fail(source, "unsupported checkpoint version {} (expected {})", version,
             kTrainCheckpointVersion);
    const uint32_t stored = ByteReader(b.substr(size - 4), source).get<uint32_t>("crc");
    const uint32_t computed = ad::crc32(b.data(), size - 4);
    if (stored != computed)
        fail(source,
             "CRC mismatch (stored {:08x}, computed {:08x}): checkpoint corrupt or truncated",
             stored, computed);
    const uint64_t meta_len = r.get<uint64_t>("meta length");
    if (meta_len > r.remaining() - 8) fail(source, "meta length {} exceeds the file", meta_len);
    const std::span<const uint8_t> meta_bytes = r.get_bytes(meta_len, "meta");
    const uint64_t state_len = r.get<uint64_t>("state length");
    if (state_len != r.remaining())
        fail(source, "state length {} does not match the file size {}", state_len, size);

    TrainCheckpoint c;
    const json meta = parse_json(
        std::string_view(reinterpret_cast<const char*>(meta_bytes.data()), meta_bytes.size()),
        source + ":meta");
    JsonObject m(meta, source + ":meta", "a JSON object (the checkpoint's meta)");
    c.train_config = m.require("train_config");  // TrainConfig::from_json reads it
    m.integer("step", c.step, kRequired);
    require_field(c.step >= 0, m.where(), "step", ">= 0", c.step);
    const json& rng = m.require("rng");
    if (!rng.is_array() || rng.size() != 4)
        fail(m.field("rng"), "expected 4 words, got {}", json_excerpt(rng));
    for (int i = 0; i < 4; ++i) c.rng[size_t(i)] = from_hex(rng[size_t(i)], m.field("rng"));
    const uint64_t e = from_hex(m.require("elapsed_seconds"), m.field("elapsed_seconds"));
    std::memcpy(&c.elapsed_seconds, &e, 8);
    if (const json* x = m.get("extra")) c.extra = *x;
    m.finish();
    const std::span<const uint8_t> state = r.get_bytes(state_len, "state");
    c.state.assign(reinterpret_cast<const char*>(state.data()), state.size());
    return c;
}

void save_checkpoint(const fs::path& run_dir, const TrainCheckpoint& ckpt,
                     const CheckpointWriteOptions& options) {
    fs::create_directories(run_dir);
    const std::string bytes = encode_train_checkpoint(ckpt);
    const fs::path latest = run_dir / kCheckpointName, prev = run_dir / kCheckpointPrevName;
    // Rename is atomic: from here until the new file lands, prev is the good checkpoint.
    if (fs::exists(latest)) fs::rename(latest, prev);
    atomic_write(latest, [&](const fs::path& tmp) {
        std::ofstream f(tmp, std::ios::binary);
        f.write(bytes.data(), std::streamsize(bytes.size()));
        f.close();
        if (!f) fail(tmp.string(), "cannot write checkpoint");
        if (options.before_commit) options.before_commit();
    });
}

bool has_checkpoint(const fs::path& run_dir) {
    return fs::exists(run_dir / kCheckpointName) || fs::exists(run_dir / kCheckpointPrevName);
}

TrainCheckpoint load_latest_checkpoint(const fs::path& run_dir) {
    std::string problems;
    for (const char* name : {kCheckpointName, kCheckpointPrevName}) {
        const fs::path p = run_dir / name;
        if (!fs::exists(p)) {
            problems += fmt::format(" {}: missing;", p.string());
            continue;
        }
        try {
            const std::string bytes = read_file_text(p);
            TrainCheckpoint c = decode_train_checkpoint(bytes, p.string());
            if (name == kCheckpointPrevName)
                spdlog::warn("using the previous checkpoint {} ({})", p.string(), problems);
            return c;
        } catch (const Error& e) {
            problems += fmt::format(" {};", e.what());
        }
    }
    fail(run_dir.string(), "no valid checkpoint:{}", problems);
}

}  // namespace lsf::train
