// The machine's arithmetic peak, measured in the calling process: the floor that
// `lsf bench runtime` holds the frame's phases against (this machine's figures move with its
// load, so a floor measured next to the frame is the fair one).
#pragma once

#include <nlohmann/json.hpp>

#include <string>

namespace lsf::bench {

struct MachinePeak {
    // GFLOP/s per core of independent single-precision FMA chains (an FMA is 2 flops), every
    // worker thread at once, per instruction set; 0 when the CPU lacks it.
    double avx2_fma = 0.0, avx512_fma = 0.0;
    double fma_gflops_per_core = 0.0;  // the larger: the peak the floors use
    std::string isa;                   // which one ("avx2+fma", "avx512f"; "none": neither)
    int threads = 0;
    nlohmann::json to_json() const;
};

// Runs each loop for about `ms_per_isa` of CPU time on every worker thread.
MachinePeak measure_machine_peak(double ms_per_isa = 60.0);

}  // namespace lsf::bench
