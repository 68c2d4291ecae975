// Datasets shared by the trainer tests (tests/train, tests/stress): generated once per test
// process tree and cached under LSF_TEST_TMP/shared-datasets.
#pragma once

#include "datasets-synthetic/dataset.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace lsf::test {

// A dataset generated once per test process tree and shared by the tests: built in a private
// folder, then renamed into place (atomic), so tests running in parallel never see a
// half-written one; a loser of the race discards its copy and loads the winner's.
inline data::Dataset shared_dataset(const std::string& name, const data::DatasetPreset& preset) {
    const char* base = std::getenv("LSF_TEST_TMP");
    const auto root = std::filesystem::path(base ? base : "/tmp") / "shared-datasets";
    const auto dir = root / name;
    if (std::filesystem::exists(dir / "manifest.json")) return data::load_dataset(dir);
    const auto tmp = root / (name + ".tmp." + std::to_string(::getpid()));
    std::filesystem::remove_all(tmp);
    data::DatasetOptions o;
    o.progress = false;
    data::generate_dataset(preset, tmp, o);
    std::error_code ec;
    std::filesystem::rename(tmp, dir, ec);  // fails if another process won: use theirs
    if (ec) std::filesystem::remove_all(tmp);
    return data::load_dataset(dir);
}

// The tiny preset, for the "5x in under a minute" acceptance test.
inline const data::Dataset& tiny_dataset() {
    static const data::Dataset d = shared_dataset("tiny", data::dataset_preset("tiny"));
    return d;
}

// A smaller one for the determinism, resume and stress tests (they compare weights, not
// quality), so they stay affordable under ASan.
inline const data::Dataset& micro_dataset() {
    static const data::Dataset d = shared_dataset("micro", data::dataset_preset("micro"));
    return d;
}

}  // namespace lsf::test
