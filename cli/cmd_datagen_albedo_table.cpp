// `lsf datagen albedo-table [--out FILE] [--walks N] [--seed S] [--json]`: regenerates the
// random walk's albedo table (datasets-synthetic/slab_albedo.h) with our own walk, written as
// the C++ initializer that datasets-synthetic/slab_albedo_table.inc holds. Rebuild lsf after
// writing it there. The committed table was made with the defaults.
#include "cli/command.h"
#include "core/error.h"
#include "datasets-synthetic/slab_albedo.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

namespace datagen_albedo_table_cmd {

struct Opts {
    std::string out = "datasets-synthetic/slab_albedo_table.inc";
    int64_t walks = 16'000'000;
    uint64_t seed = 1;
    bool json = false;
};

int run(const Opts& o) {
    const auto start = std::chrono::steady_clock::now();
    const std::vector<double> alpha = lsf::data::slab_albedo_nodes();
    spdlog::info("albedo table: {} walks at {} single-scattering albedos", o.walks, alpha.size());
    const std::vector<double> G = lsf::data::simulate_excursion_albedo(alpha, o.walks, o.seed);
    lsf::data::write_slab_albedo_table(o.out, G, o.walks, o.seed);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    // How far the walk's table is from the one this binary was built with (0 after a rebuild).
    const std::vector<double>& built = lsf::data::slab_albedo_table();
    double max_change = 0.0;
    for (size_t i = 0; i < G.size(); ++i)
        max_change = std::max(max_change, std::abs(G[i] - built[i]));
    spdlog::info("{}: {} values in {:.1f} s; largest change from the built-in table {:.2e}", o.out,
                 G.size(), seconds, max_change);
    if (o.json) {
        nlohmann::json j = {{"out", o.out},
                            {"walks", o.walks},
                            {"seed", o.seed},
                            {"seconds", seconds},
                            {"alpha", alpha},
                            {"excursion_albedo", G},
                            {"max_change_from_built_in", max_change}};
        fmt::print("{}\n", j.dump());
    }
    return 0;
}

lsf::cli::Registrar reg(
    "datagen albedo-table",
    "Regenerate the random walk's albedo table (datasets-synthetic/slab_albedo_table.inc) with "
    "our own walk: the excursion albedo of a half-space at 129 single-scattering albedos",
    [](CLI::App& app) {
        auto o = std::make_shared<Opts>();
        app.add_option("--out", o->out, "Output file (the C++ initializer the build includes)")
            ->capture_default_str();
        app.add_option("--walks", o->walks, "Random walks (standard error ~0.5 / sqrt(walks))")
            ->capture_default_str()
            ->check(CLI::Range(int64_t(1), int64_t(1) << 40));
        app.add_option("--seed", o->seed, "Random seed (same seed, same table)")
            ->capture_default_str();
        app.add_flag("--json", o->json, "Print the table and its figures as one JSON object");
        return [o]() { return run(*o); };
    });

}  // namespace datagen_albedo_table_cmd
