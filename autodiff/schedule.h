// Learning-rate schedules: lr(step) for step = 0, 1, 2, ... (the trainer's iteration count).
//
//   constant: lr
//   cosine:   min_lr + (lr - min_lr) (1 + cos(pi min(step, total) / total)) / 2
//   step:     lr gamma^floor(step / step_size)
//   warmup (wraps any of them): lr_inner(0) (step + 1) / warmup for step < warmup, then
//             lr_inner(step - warmup), so the inner schedule starts where the warmup ends.
// Set it each step: optimizer.set_learning_rate(schedule->lr(step)).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

namespace lsf::ad {

struct ScheduleConfig {
    std::string type = "constant";  // "constant", "cosine", "step"
    double lr = 1e-3;
    double min_lr = 0.0;       // cosine
    int64_t total_steps = 0;   // cosine: steps of the decay (after the warmup), > 0
    int64_t step_size = 0;     // step: steps between decays, > 0
    double gamma = 0.1;        // step: factor per decay
    int64_t warmup_steps = 0;  // any: linear warmup first; 0 = none
};

class Schedule {
public:
    virtual ~Schedule() = default;
    virtual double lr(int64_t step) const = 0;
    virtual ScheduleConfig config() const = 0;
};

class ConstantSchedule : public Schedule {
public:
    explicit ConstantSchedule(double lr);
    double lr(int64_t) const override { return lr_; }
    ScheduleConfig config() const override;

private:
    double lr_;
};

class CosineSchedule : public Schedule {
public:
    CosineSchedule(double lr, double min_lr, int64_t total_steps);
    double lr(int64_t step) const override;
    ScheduleConfig config() const override;

private:
    double lr_, min_lr_;
    int64_t total_;
};

class StepSchedule : public Schedule {
public:
    StepSchedule(double lr, int64_t step_size, double gamma);
    double lr(int64_t step) const override;
    ScheduleConfig config() const override;

private:
    double lr_;
    int64_t step_size_;
    double gamma_;
};

class WarmupSchedule : public Schedule {
public:
    WarmupSchedule(std::unique_ptr<Schedule> inner, int64_t warmup_steps);
    double lr(int64_t step) const override;
    ScheduleConfig config() const override;

private:
    std::unique_ptr<Schedule> inner_;
    int64_t warmup_;
};

// Factory keyed by config.type (wrapped in a warmup when warmup_steps > 0); throws on an
// unknown type or invalid values.
std::unique_ptr<Schedule> make_schedule(const ScheduleConfig& config);

}  // namespace lsf::ad
