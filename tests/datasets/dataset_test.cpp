// Sharded datasets (datasets-synthetic/dataset.h, "Shards"): the --shard parser, the dealing of
// images onto shards, and a micro dataset rendered in two shards and merged, which must be the
// unsharded dataset byte for byte (the measured render times apart).
#include "core/fs.h"
#include "datasets-synthetic/dataset.h"
#include "test_util.h"
#include "tests/train/dataset_fixtures.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <numeric>

namespace lsf::data {
namespace {

namespace fs = std::filesystem;

TEST(Shard, ParsesKOfN) {
    const Shard s = parse_shard("3/4");
    EXPECT_EQ(s.index, 3);
    EXPECT_EQ(s.count, 4);
    EXPECT_EQ(s.str(), "3/4");
    EXPECT_EQ(parse_shard("0/1").count, 1);
}

TEST(Shard, RejectsBadValuesNamingTheFlagAndTheForm) {
    for (const char* bad : {"4/4", "5/4", "-1/4", "1/0", "a/b", "1", "1/", "/2", "1/2/3", "",
                            " 1/2", "1/2x", "99999999999/2"}) {
        const std::string e = test::error_of([&] { parse_shard(bad, "--shard"); });
        EXPECT_NE(e.find("--shard"), std::string::npos) << bad << ": " << e;
        EXPECT_NE(e.find("K/N"), std::string::npos) << bad << ": " << e;
    }
}

TEST(ShardAssignment, DealsContiguousRunsOfNearlyEqualCost) {
    std::vector<int64_t> costs;
    for (int i = 0; i < 40; ++i) costs.push_back(i % 5 == 0 ? 1024 : 16);  // test vs train spp
    for (int n : {1, 2, 3, 7, 64}) {
        const std::vector<int> shard = shard_assignment(costs, n);
        ASSERT_EQ(shard.size(), costs.size());
        std::vector<int64_t> load(size_t(n), 0);
        for (size_t i = 0; i < costs.size(); ++i) {
            ASSERT_GE(shard[i], 0);
            ASSERT_LT(shard[i], n);
            load[size_t(shard[i])] += costs[i];
        }
        // Contiguous runs (a shard makes few assets), each within one item of its share.
        EXPECT_TRUE(std::is_sorted(shard.begin(), shard.end())) << n << " shards";
        const int64_t total = std::accumulate(costs.begin(), costs.end(), int64_t(0));
        const int64_t biggest = *std::max_element(costs.begin(), costs.end());
        for (int k = 0; k < n; ++k)
            EXPECT_LE(std::abs(load[size_t(k)] * n - total), biggest * n)
                << "shard " << k << " of " << n << ": " << load[size_t(k)];
    }
    EXPECT_EQ(shard_assignment(costs, 1), std::vector<int>(costs.size(), 0));
    // Two shards of four equal items: two each, in order.
    EXPECT_EQ(shard_assignment({5, 5, 5, 5}, 2), (std::vector<int>{0, 0, 1, 1}));
}

TEST(DatasetPreset, JsonRoundTrips) {
    DatasetPreset p = dataset_preset("general");
    p.head_cell_mm = 1.7f;
    p.seed = 0xfedcba9876543210ull;
    EXPECT_EQ(preset_to_json(preset_from_json(preset_to_json(p), "p")), preset_to_json(p));
    nlohmann::json j = preset_to_json(p);
    j["no_such_field"] = 1;
    EXPECT_NE(test::error_of([&] { preset_from_json(j, "p"); }).find("no_such_field"),
              std::string::npos);
}

// Every file of a dataset folder, relative path -> bytes; the manifest without its timings.
std::map<std::string, std::string> folder_bytes(const fs::path& root) {
    std::map<std::string, std::string> out;
    for (const auto& e : fs::recursive_directory_iterator(root)) {
        if (!e.is_regular_file()) continue;
        std::string bytes = read_file_text(e.path());
        const std::string rel = fs::relative(e.path(), root).string();
        if (rel == "manifest.json") {
            std::string kept, line;
            std::istringstream in(bytes);
            while (std::getline(in, line))
                if (line.find("render_seconds\"") == std::string::npos) kept += line + "\n";
            bytes = kept;
        }
        out[rel] = bytes;
    }
    return out;
}

TEST(DatasetShards, TwoShardsMergedAreTheUnshardedDatasetByteForByte) {
    const Dataset& whole = test::micro_dataset();
    const fs::path dir = test::temp_dir() / "sharded";
    const DatasetPreset p = dataset_preset("micro");
    DatasetOptions o;
    o.progress = false;
    o.shard = {1, 2};
    const ShardReport r1 = generate_dataset_shard(p, dir, o);
    EXPECT_EQ(r1.rendered, r1.images);

    // Shard 0 has not run: the merge names it and the command that renders it.
    const std::string e = test::error_of([&] { merge_dataset(dir); });
    EXPECT_NE(e.find("shard 0/2: not run"), std::string::npos) << e;
    EXPECT_NE(e.find("--shard 0/2"), std::string::npos) << e;
    EXPECT_NE(e.find("--preset micro"), std::string::npos) << e;
    EXPECT_NE(test::error_of([&] { load_dataset(dir); }).find("lsf datagen merge"),
              std::string::npos);

    // A kill mid-append cuts the record's last line: the shard, run again, drops that line and
    // keeps the rest.
    append_text(dir / "shards" / "1-of-2.jsonl", "{\"asset\": \"hea");
    EXPECT_EQ(generate_dataset_shard(p, dir, o).rendered, 0);

    o.shard = {0, 2};
    const ShardReport r0 = generate_dataset_shard(p, dir, o);
    EXPECT_EQ(r0.images + r1.images, int(whole.images.size()));
    // A shard run again keeps the images its record holds.
    EXPECT_EQ(generate_dataset_shard(p, dir, o).rendered, 0);

    const Dataset merged = merge_dataset(dir);
    EXPECT_FALSE(fs::exists(dir / "shards"));
    EXPECT_EQ(merged.images.size(), whole.images.size());
    const auto a = folder_bytes(whole.root), b = folder_bytes(dir);
    ASSERT_EQ(a.size(), b.size());
    for (const auto& [rel, bytes] : a) {
        ASSERT_TRUE(b.count(rel)) << rel << " missing from the sharded dataset";
        EXPECT_TRUE(b.at(rel) == bytes) << rel << " differs";
    }
    // A merged folder merges again as it is.
    EXPECT_EQ(merge_dataset(dir).images.size(), whole.images.size());
}

TEST(DatasetShards, AShardOfAnotherPresetInTheFolderIsAClearError) {
    const fs::path dir = test::temp_dir();
    DatasetPreset other = dataset_preset("micro");
    other.seed = 7;
    fs::create_directories(dir / "shards");
    atomic_write_text(dir / "shards" / "0-of-3.jsonl",
                      nlohmann::json{{"format", "lsf-dataset-shard"},
                                     {"version", 1},
                                     {"shard", 0},
                                     {"count", 3},
                                     {"preset", preset_to_json(other)}}
                              .dump() +
                          "\n");
    DatasetOptions o;
    o.progress = false;
    o.shard = {0, 3};
    // Refused before anything is rendered.
    const std::string e =
        test::error_of([&] { generate_dataset_shard(dataset_preset("micro"), dir, o); });
    EXPECT_NE(e.find("0-of-3.jsonl"), std::string::npos) << e;
    EXPECT_NE(e.find("seed 7"), std::string::npos) << e;
    EXPECT_NE(e.find("--overwrite"), std::string::npos) << e;
    // The same preset in another shard count.
    fs::remove(dir / "shards" / "0-of-3.jsonl");
    atomic_write_text(dir / "shards" / "1-of-2.jsonl",
                      nlohmann::json{{"format", "lsf-dataset-shard"},
                                     {"version", 1},
                                     {"shard", 1},
                                     {"count", 2},
                                     {"preset", preset_to_json(dataset_preset("micro"))}}
                              .dump() +
                          "\n");
    const std::string e2 =
        test::error_of([&] { generate_dataset_shard(dataset_preset("micro"), dir, o); });
    EXPECT_NE(e2.find("another shard count"), std::string::npos) << e2;
}

}  // namespace
}  // namespace lsf::data
