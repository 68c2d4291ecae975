#include "bench/autodiff_bench.h"
#include "bench/timing.h"

#include "autodiff/nn.h"
#include "autodiff/ops.h"
#include "autodiff/optimizers/adam.h"
#include "autodiff/tape.h"
#include "core/error.h"

#include <fmt/format.h>
#include <sys/resource.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <Eigen/Core>

#include <algorithm>
#include <chrono>
#include <vector>

namespace lsf::bench {
namespace {

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Map = Eigen::Map<RowMat>;
using ConstMap = Eigen::Map<const RowMat>;

// The engine's GEMMs as raw Eigen calls on preallocated buffers: forward Y_l = X_l W_l^T,
// backward dW_l = dY_l^T X_l and (l > 0) dX_l = dY_l W_l.
struct RawGemms {
    int64_t B, W;
    int L;
    std::vector<RowMat> weights, acts, grads_act, grads_w;

    RawGemms(int64_t batch, int64_t width, int layers) : B(batch), W(width), L(layers) {
        for (int l = 0; l < L; ++l) {
            weights.push_back(RowMat::Random(W, W));
            grads_w.push_back(RowMat::Zero(W, W));
        }
        for (int l = 0; l <= L; ++l) {
            acts.push_back(RowMat::Random(B, W));
            grads_act.push_back(RowMat::Random(B, W));
        }
    }

    // Runs fn(half) for half = 0, 1 on two TBB tasks, or both inline.
    template <typename Fn>
    static void halves(bool two, Fn&& fn) {
        if (!two) {
            fn(0, 1);
            return;
        }
        tbb::parallel_for(0, 2, [&](int h) { fn(h, 2); });
    }

    void run(bool two_threads) {
        for (int l = 0; l < L; ++l)
            halves(two_threads, [&](int h, int n) {
                const int64_t r0 = B * h / n, r1 = B * (h + 1) / n;
                acts[l + 1].middleRows(r0, r1 - r0).noalias() =
                    acts[l].middleRows(r0, r1 - r0) * weights[l].transpose();
            });
        for (int l = L - 1; l >= 0; --l) {
            halves(two_threads, [&](int h, int n) {
                const int64_t o0 = W * h / n, o1 = W * (h + 1) / n;
                grads_w[l].middleRows(o0, o1 - o0).noalias() =
                    grads_act[l + 1].middleCols(o0, o1 - o0).transpose() * acts[l];
            });
            if (l > 0)
                halves(two_threads, [&](int h, int n) {
                    const int64_t r0 = B * h / n, r1 = B * (h + 1) / n;
                    grads_act[l].middleRows(r0, r1 - r0).noalias() =
                        grads_act[l + 1].middleRows(r0, r1 - r0) * weights[l];
                });
        }
    }
};

int64_t peak_rss_bytes() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return static_cast<int64_t>(u.ru_maxrss) * 1024;  // Linux reports KiB
}

}  // namespace

AutodiffBenchResult run_autodiff_bench(const AutodiffBenchOptions& o) {
    if (o.batch <= 0 || o.width <= 0 || o.layers <= 0 || o.steps <= 0 || o.warmup < 0)
        lsf::fail("bench autodiff", "batch, width, layers and steps must be > 0 and warmup >= 0");
    namespace ad = lsf::ad;
    AutodiffBenchResult r;
    r.options = o;
    r.threads = tbb::this_task_arena::max_concurrency();
    const double B = static_cast<double>(o.batch), W = static_cast<double>(o.width);
    r.gemm_gflop_per_step = (3.0 * o.layers - 1.0) * 2.0 * B * W * W * 1e-9;

    ad::ParameterSet params;
    ad::MLPConfig cfg;
    cfg.widths.assign(static_cast<size_t>(o.layers) + 1, o.width);
    cfg.hidden = ad::Activation::ReLU;
    ad::MLP mlp(params, "mlp", cfg, 1);
    ad::OptimizerConfig oc;
    oc.lr = 1e-4;
    ad::Adam adam(params, oc);
    ad::Rng rng(2);
    ad::Tensor x = ad::Tensor::empty({o.batch, o.width});
    ad::Tensor target = ad::Tensor::empty({o.batch, o.width});
    for (int64_t i = 0; i < x.numel(); ++i) {
        x.data<float>()[i] = static_cast<float>(rng.uniform(-1, 1));
        target.data<float>()[i] = static_cast<float>(rng.uniform(-1, 1));
    }
    ad::Tape tape;
    auto forward_backward = [&] {
        tape.reset();
        params.zero_grad();
        tape.backward(ad::l2_loss(mlp.forward(tape, x), target));
    };
    RawGemms raw(o.batch, o.width, o.layers);

    std::vector<double> engine, train, eigen2, eigen1;
    for (int i = 0; i < o.warmup + o.steps; ++i) {
        // Interleaved, so load from other processes affects every figure alike.
        auto t0 = Clock::now();
        forward_backward();
        const double te = seconds_since(t0);
        t0 = Clock::now();
        forward_backward();
        adam.step();
        const double tt = seconds_since(t0);
        t0 = Clock::now();
        raw.run(true);
        const double t2 = seconds_since(t0);
        t0 = Clock::now();
        raw.run(false);
        const double t1 = seconds_since(t0);
        if (i < o.warmup) continue;
        engine.push_back(te);
        train.push_back(tt);
        eigen2.push_back(t2);
        eigen1.push_back(t1);
    }
    auto best = [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); };
    r.engine_ms = best(engine) * 1e3;
    r.train_step_ms = best(train) * 1e3;
    r.eigen_2t_ms = best(eigen2) * 1e3;
    r.eigen_1t_ms = best(eigen1) * 1e3;
    r.engine_median_ms = median(engine) * 1e3;
    r.eigen_2t_median_ms = median(eigen2) * 1e3;
    r.eigen_1t_median_ms = median(eigen1) * 1e3;
    r.engine_gflops = r.gemm_gflop_per_step / (r.engine_ms * 1e-3);
    r.eigen_2t_gflops = r.gemm_gflop_per_step / (r.eigen_2t_ms * 1e-3);
    r.eigen_1t_gflops = r.gemm_gflop_per_step / (r.eigen_1t_ms * 1e-3);
    r.ratio = r.engine_gflops / r.eigen_2t_gflops;
    r.ratio_1t = r.engine_gflops / r.eigen_1t_gflops;
    r.steps_per_second = 1e3 / r.train_step_ms;
    r.arena_peak_bytes_per_step = static_cast<int64_t>(tape.stats().arena_step_peak_bytes);
    int64_t state = 0;
    for (const ad::Parameter& p : params)
        state += static_cast<int64_t>(p.value.nbytes() * 4);  // value, grad, m, v
    r.parameter_and_state_bytes = state;
    r.peak_rss_bytes = peak_rss_bytes();
    return r;
}

nlohmann::json to_json(const AutodiffBenchResult& r) {
    return {
        {"bench", "autodiff"},
        {"batch", r.options.batch},
        {"width", r.options.width},
        {"layers", r.options.layers},
        {"steps", r.options.steps},
        {"warmup", r.options.warmup},
        {"dtype", "f32"},
        {"threads", r.threads},
        {"gemm_gflop_per_step", r.gemm_gflop_per_step},
        {"engine_ms", r.engine_ms},
        {"engine_gflops", r.engine_gflops},
        {"eigen_2t_ms", r.eigen_2t_ms},
        {"eigen_2t_gflops", r.eigen_2t_gflops},
        {"eigen_1t_ms", r.eigen_1t_ms},
        {"eigen_1t_gflops", r.eigen_1t_gflops},
        {"ratio", r.ratio},
        {"ratio_1t", r.ratio_1t},
        {"engine_median_ms", r.engine_median_ms},
        {"eigen_2t_median_ms", r.eigen_2t_median_ms},
        {"eigen_1t_median_ms", r.eigen_1t_median_ms},
        {"train_step_ms", r.train_step_ms},
        {"steps_per_second", r.steps_per_second},
        {"arena_peak_bytes_per_step", r.arena_peak_bytes_per_step},
        {"parameter_and_state_bytes", r.parameter_and_state_bytes},
        {"peak_rss_bytes", r.peak_rss_bytes},
    };
}

std::string to_text(const AutodiffBenchResult& r) {
    const auto& o = r.options;
    std::string s =
        fmt::format("autodiff: MLP {} x {} layers, batch {}, f32, {} threads, best of {} steps\n",
                    o.width, o.layers, o.batch, r.threads, o.steps);
    s += fmt::format("  GEMM work per step      {:.3f} GFLOP\n", r.gemm_gflop_per_step);
    s += fmt::format("  engine fwd+bwd          {:8.2f} ms  {:6.1f} GFLOP/s  (median {:.2f} ms)\n",
                     r.engine_ms, r.engine_gflops, r.engine_median_ms);
    s += fmt::format("  raw Eigen, 2 threads    {:8.2f} ms  {:6.1f} GFLOP/s  (median {:.2f} ms)\n",
                     r.eigen_2t_ms, r.eigen_2t_gflops, r.eigen_2t_median_ms);
    s += fmt::format("  raw Eigen, 1 thread     {:8.2f} ms  {:6.1f} GFLOP/s  (median {:.2f} ms)\n",
                     r.eigen_1t_ms, r.eigen_1t_gflops, r.eigen_1t_median_ms);
    s += fmt::format("  ratio engine / Eigen 2t {:8.2f}  (target >= 0.7)\n", r.ratio);
    s += fmt::format("  ratio engine / Eigen 1t {:8.2f}\n", r.ratio_1t);
    s += fmt::format("  training step (+Adam)   {:8.2f} ms  {:6.1f} steps/s\n", r.train_step_ms,
                     r.steps_per_second);
    s += fmt::format("  arena peak per step     {:8.1f} MiB\n",
                     r.arena_peak_bytes_per_step / 1048576.0);
    s += fmt::format("  params + grads + Adam   {:8.3f} MiB\n",
                     r.parameter_and_state_bytes / 1048576.0);
    s += fmt::format("  process peak RSS        {:8.1f} MiB\n", r.peak_rss_bytes / 1048576.0);
    return s;
}

}  // namespace lsf::bench
