// Prepared-asset files (.lsfprep) through prepare_model_asset with a cache folder, as
// `lsf render --cache` runs it: the file of the asset's key is read and checked against the
// mesh and settings; one it rejects is rebuilt and rewritten. The trailing checksum is
// resealed first, so mutations reach the checks behind it, as a hostile file's forged checksum
// does.
#include "fuzz_util.h"
#include "core/bytes.h"
#include "prepared_fixture.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    namespace fs = std::filesystem;
    static const auto asset = lsf::fuzz::prepared_fixture_asset();
    static const lsf::AssetPrepareSettings settings = lsf::fuzz::prepared_fixture_settings();
    static const fs::path dir = lsf::fuzz::scratch_dir() / "prep";
    // The file's name is the asset's key: the one file a first prepare writes.
    static const std::string name = [] {
        lsf::prepare_model_asset(asset, settings, dir);
        return fs::directory_iterator(dir)->path().filename().string();
    }();
    std::vector<uint8_t> bytes(data, data + size);
    if (bytes.size() >= 8)
        lsf::fuzz::store_le(bytes.data() + bytes.size() - 8,
                            lsf::fnv1a64_words(bytes.data(), bytes.size() - 8));
    lsf::fuzz::write_scratch("prep/" + name, bytes.data(), bytes.size());
    lsf::fuzz::load_or_reject([&] { lsf::prepare_model_asset(asset, settings, dir); });
    return 0;
}
