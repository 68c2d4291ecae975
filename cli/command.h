// Subcommand registry for the `lsf` binary.
//
// Each cli/cmd_*.cpp adds its subcommand with a file-scope Registrar:
//
//   static lsf::cli::Registrar reg("bench autodiff", "Autodiff engine throughput",
//       [](CLI::App& app) {
//           auto opts = std::make_shared<Opts>();
//           app.add_flag("--json", opts->json, "...");
//           return [opts]() { return run(*opts); };   // returns the exit code
//       });
//
// The path is space-separated: "info", "bench autodiff", "datagen asset". Parent commands
// ("bench", "datagen") are created on demand. The configure function adds options and returns
// the action run when that subcommand is selected. Actions throw lsf::Error for bad input;
// main prints it and exits 1. Global flags --verbose / --quiet / --threads are handled by main.
#pragma once

#include <fmt/format.h>

#include <memory>

#include <CLI/CLI.hpp>

#include <functional>
#include <string>

namespace lsf::cli {

using Action = std::function<int()>;
using Configure = std::function<Action(CLI::App&)>;

struct Registrar {
    Registrar(std::string path, std::string description, Configure configure);
};

// The Configure of a `bench X [--json]` command: --json, then the bench's own options
// (add_options on its Options); the action runs run(options) and prints the result's to_json
// (--json, one object) or to_text (found next to the result type, lsf::bench).
template <typename Options, typename Run>
Configure bench_command(Run run, std::function<void(CLI::App&, Options&)> add_options) {
    return [run, add_options](CLI::App& app) -> Action {
        auto options = std::make_shared<Options>();
        auto json = std::make_shared<bool>(false);
        app.add_flag("--json", *json, "Print one JSON object on stdout");
        add_options(app, *options);
        return [run, options, json]() {
            const auto result = run(*options);
            if (*json)
                fmt::print("{}\n", to_json(result).dump());
            else
                fmt::print("{}", to_text(result));
            return 0;
        };
    };
}

// Global options, readable by actions.
struct GlobalOptions {
    bool verbose = false;
    bool quiet = false;
    int threads = 0;  // 0 = all cores
};
const GlobalOptions& global_options();

// --antialias N and --antialias-all (lsf::RenderOptions::antialias / antialias_all_pixels),
// shared by the commands that render with the runtime; the variables' values are the defaults.
inline void add_antialias_options(CLI::App& app, int& antialias, bool& all_pixels) {
    app.add_option("--antialias", antialias,
                   "Sub-pixel rays per axis on silhouette and depth-edge pixels (1: centres only)")
        ->capture_default_str()
        ->check(CLI::Range(1, 16));
    app.add_flag("--antialias-all", all_pixels,
                 "Supersample every pixel with --antialias^2 rays, not only the edges (also "
                 "averages the shading variation inside a pixel; slower)");
}

}  // namespace lsf::cli
