// The `lsf` command: one binary, subcommands registered by cli/cmd_*.cpp.
#include "cli/command.h"
#include "cli/mpi_world.h"
#include "core/error.h"
#include "core/log.h"
#include "core/parallel.h"

#include <malloc.h>
#include <spdlog/spdlog.h>
#include <tbb/info.h>

#include <algorithm>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <thread>
#include <vector>

namespace lsf::cli {
namespace {

struct Entry {
    std::string path;
    std::string description;
    Configure configure;
};

std::vector<Entry>& entries() {
    static std::vector<Entry> e;
    return e;
}

GlobalOptions g_options;

}  // namespace

Registrar::Registrar(std::string path, std::string description, Configure configure) {
    entries().push_back({std::move(path), std::move(description), std::move(configure)});
}

const GlobalOptions& global_options() { return g_options; }

}  // namespace lsf::cli

int main(int argc, char** argv) {
    // Freed buffers of tens of MB stay with the process for the next ones instead of going back
    // to the kernel (glibc maps anything over 32 MB afresh, and trims the heap's top): on the
    // VMs we run on, first touching a page costs ~1 ms per MB, and a prepare allocates and
    // frees 40-50 MB buffers one after the other (the prepared-asset file, then the texture
    // groups: their assembly 83-97 -> 65-72 ms, peak RSS +1.5%; bench/RESULTS.md).
    mallopt(M_MMAP_THRESHOLD, 256 << 20);
    mallopt(M_TRIM_THRESHOLD, 512 << 20);
    using namespace lsf::cli;
    // Before parsing: MPI_Init may take its own arguments out of argv.
    std::optional<MpiWorld> mpi;
    try {
        mpi.emplace(argc, argv);
    } catch (const lsf::Error& e) {
        lsf::set_log_level(lsf::LogLevel::Normal);
        spdlog::error("{}", e.what());
        return 1;
    }
    lsf::Communicator& comm = mpi->comm();
    CLI::App app{"lsf: a physically-based neural shader for faces and translucent objects"};
    app.require_subcommand(1);
    app.set_version_flag("--version", "lsf 0.1.0");
    app.add_flag("-v,--verbose", g_options.verbose, "Debug logging");
    app.add_flag("-q,--quiet", g_options.quiet, "Only warnings and errors");
    app.add_option("--threads", g_options.threads,
                   "Worker threads (0 = all cores; under mpirun, the node's cores shared among "
                   "its ranks)");
    // Subcommands (which inherit this) hand unknown options to their parent, so the global
    // flags also work after the subcommand: `lsf bench raycast -q`.
    app.fallthrough();

    // Build the command tree; parents are created on demand, children sorted by path so the
    // help text is stable.
    auto sorted = entries();
    std::sort(sorted.begin(), sorted.end(),
              [](const Entry& a, const Entry& b) { return a.path < b.path; });
    std::map<std::string, CLI::App*> nodes;
    std::vector<std::pair<CLI::App*, Action>> actions;
    for (const Entry& e : sorted) {
        CLI::App* parent = &app;
        std::string prefix;
        size_t start = 0;
        while (true) {
            const size_t space = e.path.find(' ', start);
            const std::string name = e.path.substr(start, space - start);
            prefix += (prefix.empty() ? "" : " ") + name;
            if (space == std::string::npos) {
                CLI::App* sub = nodes.count(prefix) ? nodes[prefix]
                                                    : parent->add_subcommand(name, e.description);
                sub->description(e.description);
                nodes[prefix] = sub;
                actions.emplace_back(sub, e.configure(*sub));
                break;
            }
            if (!nodes.count(prefix)) {
                CLI::App* group = parent->add_subcommand(name, name + " subcommands");
                group->require_subcommand(1);
                nodes[prefix] = group;
            }
            parent = nodes[prefix];
            start = space + 1;
        }
    }

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    }

    lsf::set_log_rank(comm.rank(), comm.size());
    lsf::set_log_level(g_options.verbose ? lsf::LogLevel::Verbose
                       : g_options.quiet ? lsf::LogLevel::Quiet
                                         : lsf::LogLevel::Normal);
    // Ranks on one node would each start a thread per core; the launcher's binding (mpirun
    // binds each of 2 ranks to a core) already shows in TBB's default.
    if (g_options.threads == 0 && mpi->local_size() > 1)
        g_options.threads = std::max(
            1, std::min<int>(tbb::info::default_concurrency(),
                             int(std::thread::hardware_concurrency()) / mpi->local_size()));
    lsf::ThreadLimit limit(g_options.threads);
    // An error on one rank ends the whole job (the others may be waiting for it in a collective).
    try {
        // The deepest parsed subcommand with an action runs.
        for (auto it = actions.rbegin(); it != actions.rend(); ++it)
            if (it->first->parsed() && it->second) return it->second();
        std::cerr << app.help();
        return 1;
    } catch (const lsf::Error& e) {
        spdlog::error("{}", e.what());
        mpi->abort_job(1);
        return 1;
    } catch (const std::exception& e) {
        spdlog::error("internal error: {}", e.what());
        mpi->abort_job(2);
        return 2;
    }
}
