// `lsf datagen merge DIR [--json]`: writes the manifest of a dataset rendered in shards
// (`lsf datagen dataset --shard K/N`, e.g. a Slurm array) once every shard has finished; names
// the missing shards and images, with the command that re-runs each, otherwise.
#include "cli/command.h"
#include "datasets-synthetic/dataset.h"

#include <iostream>

namespace lsf::cli {
namespace datagen_merge_cmd {

struct Options {
    std::string dir;
    bool json = false;
};

Registrar reg("datagen merge",
              "Write a sharded dataset's manifest once all its shards have finished",
              [](CLI::App& app) {
                  auto o = std::make_shared<Options>();
                  app.add_option("dir", o->dir, "Dataset folder (the shards' --out)")->required();
                  app.add_flag("--json", o->json, "Print the dataset summary as JSON");
                  return [o]() {
                      const data::Dataset d = data::merge_dataset(o->dir);
                      if (o->json) std::cout << data::describe_dataset(d).dump(2) << "\n";
                      return 0;
                  };
              });

}  // namespace datagen_merge_cmd
}  // namespace lsf::cli
