#include "cli/mpi_world.h"

#include "core/error.h"

#include <algorithm>
#include <cstdlib>
#include <string>

#if LSF_MPI
#include <mpi.h>

#include <climits>
#endif

namespace lsf::cli {
namespace {

Communicator* g_world = nullptr;

// The launcher's rank count from its environment, before (or without) MPI_Init: Open MPI's
// mpirun, PMIx (srun --mpi=pmix, Open MPI 5) and PMI-1/2 (srun --mpi=pmi2, MPICH's hydra).
int launched_size() {
    for (const char* var : {"OMPI_COMM_WORLD_SIZE", "PMIX_SIZE", "PMI_SIZE"})
        if (const char* v = std::getenv(var)) return std::max(1, std::atoi(v));
    // PMIx sets no size variable, only the rank; the size comes from MPI_Init.
    return std::getenv("PMIX_RANK") ? 0 : 1;
}

#if LSF_MPI
class MpiCommunicator final : public Communicator {
public:
    MpiCommunicator() {
        MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
        MPI_Comm_size(MPI_COMM_WORLD, &size_);
    }
    int rank() const override { return rank_; }
    int size() const override { return size_; }
    void barrier() override { MPI_Barrier(MPI_COMM_WORLD); }
    void allgather(std::span<const std::byte> mine, std::span<std::byte> all) override {
        if (mine.size() > size_t(INT_MAX))
            fail("MPI", "allgather of {} bytes per rank exceeds MPI's int count", mine.size());
        MPI_Allgather(mine.data(), int(mine.size()), MPI_BYTE, all.data(), int(mine.size()),
                      MPI_BYTE, MPI_COMM_WORLD);
    }

private:
    int rank_ = 0, size_ = 1;
};
#endif

}  // namespace

MpiWorld::MpiWorld(int& argc, char**& argv) : comm_(&single_process()) {
    const int launched = launched_size();
    if (launched == 1) return;
#if LSF_MPI
    // Only the main thread calls MPI; the TBB workers never do.
    int provided = 0;
    MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
    initialized_ = true;
    comm_ = new MpiCommunicator();
    MPI_Comm local;
    MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &local);
    MPI_Comm_size(local, &local_size_);
    MPI_Comm_free(&local);
#else
    (void)argc, (void)argv;
    fail("lsf",
         "started by an MPI launcher as {} ranks, but this lsf is built without MPI: every "
         "rank would do the whole job; rebuild with Open MPI (libopenmpi-dev) and -DLSF_MPI=ON",
         launched > 1 ? std::to_string(launched) : std::string("several"));
#endif
    g_world = comm_;
}

MpiWorld::~MpiWorld() {
    g_world = nullptr;
#if LSF_MPI
    if (initialized_) {
        delete comm_;
        MPI_Finalize();
    }
#endif
}

void MpiWorld::abort_job(int code) {
#if LSF_MPI
    if (initialized_ && comm_->size() > 1) MPI_Abort(MPI_COMM_WORLD, code);
#else
    (void)code;
#endif
}

Communicator& world() { return g_world ? *g_world : single_process(); }

}  // namespace lsf::cli
