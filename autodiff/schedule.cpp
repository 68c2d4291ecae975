#include "autodiff/schedule.h"

#include "autodiff/error.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace lsf::ad {

using detail::fail;

namespace {
void check_lr(const char* what, double lr) {
    if (!(lr >= 0.0) || !std::isfinite(lr))
        fail("schedule '", what, "': lr must be finite and >= 0, got ", lr);
}
}  // namespace

ConstantSchedule::ConstantSchedule(double lr) : lr_(lr) { check_lr("constant", lr); }

ScheduleConfig ConstantSchedule::config() const {
    ScheduleConfig c;
    c.type = "constant";
    c.lr = lr_;
    return c;
}

CosineSchedule::CosineSchedule(double lr, double min_lr, int64_t total_steps)
    : lr_(lr), min_lr_(min_lr), total_(total_steps) {
    check_lr("cosine", lr);
    check_lr("cosine", min_lr);
    if (total_steps <= 0) fail("schedule 'cosine': total_steps must be > 0, got ", total_steps);
}

double CosineSchedule::lr(int64_t step) const {
    const double x =
        static_cast<double>(std::clamp<int64_t>(step, 0, total_)) / static_cast<double>(total_);
    return min_lr_ + (lr_ - min_lr_) * 0.5 * (1.0 + std::cos(std::numbers::pi * x));
}

ScheduleConfig CosineSchedule::config() const {
    ScheduleConfig c;
    c.type = "cosine";
    c.lr = lr_;
    c.min_lr = min_lr_;
    c.total_steps = total_;
    return c;
}

StepSchedule::StepSchedule(double lr, int64_t step_size, double gamma)
    : lr_(lr), step_size_(step_size), gamma_(gamma) {
    check_lr("step", lr);
    if (step_size <= 0) fail("schedule 'step': step_size must be > 0, got ", step_size);
    if (!(gamma > 0.0) || !std::isfinite(gamma))
        fail("schedule 'step': gamma must be > 0, got ", gamma);
}

double StepSchedule::lr(int64_t step) const {
    return lr_ * std::pow(gamma_, static_cast<double>(std::max<int64_t>(step, 0) / step_size_));
}

ScheduleConfig StepSchedule::config() const {
    ScheduleConfig c;
    c.type = "step";
    c.lr = lr_;
    c.step_size = step_size_;
    c.gamma = gamma_;
    return c;
}

WarmupSchedule::WarmupSchedule(std::unique_ptr<Schedule> inner, int64_t warmup_steps)
    : inner_(std::move(inner)), warmup_(warmup_steps) {
    if (!inner_) fail("schedule 'warmup': no inner schedule");
    if (warmup_steps <= 0) fail("schedule 'warmup': warmup_steps must be > 0, got ", warmup_steps);
}

double WarmupSchedule::lr(int64_t step) const {
    if (step < warmup_)
        return inner_->lr(0) * static_cast<double>(std::max<int64_t>(step, 0) + 1) /
               static_cast<double>(warmup_);
    return inner_->lr(step - warmup_);
}

ScheduleConfig WarmupSchedule::config() const {
    ScheduleConfig c = inner_->config();
    c.warmup_steps = warmup_;
    return c;
}

std::unique_ptr<Schedule> make_schedule(const ScheduleConfig& c) {
    std::unique_ptr<Schedule> s;
    if (c.type == "constant")
        s = std::make_unique<ConstantSchedule>(c.lr);
    else if (c.type == "cosine")
        s = std::make_unique<CosineSchedule>(c.lr, c.min_lr, c.total_steps);
    else if (c.type == "step")
        s = std::make_unique<StepSchedule>(c.lr, c.step_size, c.gamma);
    else
        fail("unknown schedule type '", c.type, "' (expected constant, cosine or step)");
    if (c.warmup_steps < 0) fail("schedule: warmup_steps must be >= 0, got ", c.warmup_steps);
    if (c.warmup_steps > 0) s = std::make_unique<WarmupSchedule>(std::move(s), c.warmup_steps);
    return s;
}

}  // namespace lsf::ad
