// The processes of one job (an `mpirun -np N` launch, or just this process) as a group: which
// one this is, how many there are, and the two collectives the project needs.
//
// The libraries see only this interface (the trainer takes one in TrainOptions::comm; a dataset
// shard needs none, `lsf datagen dataset` gathers the shards' outcome with it), and
// single_process() is the group of one (rank 0 of 1: barrier returns at once, allgather copies).
// The MPI implementation lives in the `lsf` binary (cli/mpi_world.h), built with the CMake
// option LSF_MPI, so no library links MPI and nothing else needs an #ifdef.
//
// Collectives must be called by every rank in the same order with the same sizes; a rank that
// never arrives (killed, or stuck) blocks the others until the launcher (mpirun) ends the job.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace lsf {

class Communicator {
public:
    virtual ~Communicator() = default;
    virtual int rank() const = 0;  // 0 .. size() - 1
    virtual int size() const = 0;  // >= 1
    virtual void barrier() = 0;
    // Every rank contributes `mine` (the same byte count on every rank); `all` receives
    // size() x mine.size() bytes, rank r's block at offset r x mine.size(), on every rank.
    virtual void allgather(std::span<const std::byte> mine, std::span<std::byte> all) = 0;
};

// This process alone.
Communicator& single_process();

// Every rank's values, rank r's block at r x mine.size(), on every rank (e.g. every shard's
// "finished" flag, so that all ranks agree on who failed instead of waiting for one that gave up).
template <typename T>
std::vector<T> allgather_values(Communicator& comm, std::span<const T> mine) {
    std::vector<T> all(mine.size() * size_t(comm.size()));
    comm.allgather(std::as_bytes(mine), std::as_writable_bytes(std::span<T>(all)));
    return all;
}

}  // namespace lsf
