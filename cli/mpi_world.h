// The `lsf` binary's process group (core/communicator.h): MPI_COMM_WORLD when lsf is built with
// the CMake option LSF_MPI and started by an MPI launcher (mpirun, or srun with PMI / PMIx),
// otherwise this process alone. This file pair is the only code that includes <mpi.h>.
//
// A process that no launcher started never calls MPI_Init, so a plain `lsf ...` behaves exactly
// as in a build without MPI. A launch of several ranks in a build without MPI is an error (each
// rank would do the whole job and overwrite the others' files).
#pragma once

#include "core/communicator.h"

namespace lsf::cli {

class MpiWorld {
public:
    // Throws lsf::Error for a multi-rank launch without MPI support.
    MpiWorld(int& argc, char**& argv);
    ~MpiWorld();  // MPI_Finalize
    MpiWorld(const MpiWorld&) = delete;
    MpiWorld& operator=(const MpiWorld&) = delete;

    Communicator& comm() { return *comm_; }
    // Ranks on this node (MPI_COMM_TYPE_SHARED), to share its cores among them by default.
    int local_size() const { return local_size_; }
    // Ends every rank of the job with `code` (MPI_Abort), so that an error on one rank does not
    // leave the others waiting in a collective; returns (does nothing) in a single process.
    void abort_job(int code);

private:
    Communicator* comm_;
    int local_size_ = 1;
    bool initialized_ = false;
};

// The world of the running `lsf` (set up by main); single_process() before and after.
Communicator& world();

}  // namespace lsf::cli
