// `lsf export --run RUN --out model.lsfw`: the run's latest checkpoint as a weights file
// (model/weights_file.h), which the runtime loads.
#include "cli/command.h"
#include "train/export.h"

#include <spdlog/spdlog.h>

#include <iostream>

namespace lsf::cli {
namespace export_cmd {

struct Options {
    std::string run, out;
    bool json = false;
};

int run(const Options& o) {
    const nlohmann::json producer = train::export_run(o.run, o.out);
    if (o.json) {
        nlohmann::json d = describe_weights_file(read_weights_file(o.out));
        std::cout << d.dump(2) << "\n";
    }
    spdlog::info("exported step {} of {} to {}", producer.value("step", int64_t(0)), o.run, o.out);
    return 0;
}

Registrar reg("export", "Export a training run's weights to an .lsfw file", [](CLI::App& app) {
    auto o = std::make_shared<Options>();
    app.add_option("--run", o->run, "Run folder (lsf train --out)")->required();
    app.add_option("--out", o->out, "Weights file to write (.lsfw)")->required();
    app.add_flag("--json", o->json, "Print the file's description as JSON");
    return [o]() { return run(*o); };
});

}  // namespace export_cmd
}  // namespace lsf::cli
