// Stage 1b of fit_motor: the Ceres problem (fit_stages.h).
#include <array>
#include <ceres/dynamic_autodiff_cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <fmt/format.h>

#include "fit_internal.h"
#include "lag_propagation.h"
#include "sdtk/identify/fit_stages.h"

namespace sdtk::identify::stages {

// The parameter blocks hold value / scale (scales of the order of each parameter) so that
// the Jacobian columns are comparable: Kf of a flight log is ~1e-4 per command unit, the
// command ~1e4, and unscaled the covariance would be decided by that ratio.

/// Simulation-error residuals of a command log: blocks delta, Kf, offset, x0, delay.
struct CommandLogResidual {
  const MotorLog* log;
  double inv_scale;             ///< 1 / the log's noise scale
  std::array<double, 5> scale;  ///< of the blocks
  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    const T delta = p[0][0] * scale[0];
    const T Kf = p[1][0] * scale[1];
    const T offset = p[2][0] * scale[2];
    const T x0 = p[3][0] * scale[3];
    const T delay = p[4][0] * scale[4];
    const double* t = log->t.data();
    const double* u = log->u.data();
    const double* y = log->y.data();
    const int n = static_cast<int>(log->size());
    detail::propagate_lag(
        t, n, delta, x0, T(u[0]), n - 1, [&](int i) { return delay + t[i + 1]; }, [&](int i) { return T(u[i + 1]); },
        [&](int k, const T& x) { r[k] = (Kf * x + offset - y[k]) * inv_scale; });
    return true;
  }
};

/// Step log: blocks delta, gain (Kf, times command_change, or the amplitude), offset, step times.
struct StepLogResidual {
  const MotorLog* log;
  double inv_scale;
  double command_change;  ///< 1 when the gain block is the amplitude itself
  std::vector<double> scale;
  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    const T delta = p[0][0] * scale[0];
    const T amplitude = p[1][0] * (scale[1] * command_change);
    const T offset = p[2][0] * scale[2];
    const double* y = log->y.data();
    const int n = static_cast<int>(log->size());
    detail::propagate_lag(
        log->t.data(), n, delta, T(0.0), T(0.0), static_cast<int>(scale.size()) - 3,
        [&](int i) { return p[3 + i][0] * scale[3 + i]; }, [&](int i) { return T(i % 2 == 0 ? 1.0 : 0.0); },
        [&](int k, const T& x) { r[k] = (amplitude * x + offset - y[k]) * inv_scale; });
    return true;
  }
};

namespace {

constexpr int kStride = 8;

ceres::Problem::Options problem_options() {
  ceres::Problem::Options o;
  o.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;  // the wrappers are reset per solve
  return o;
}

/// The report before any solve: names, units and the shared start values.
FitResult initial_report(const std::vector<MotorLog>& logs, const FitStart& start, Loss loss) {
  FitResult r;
  r.loss = loss;
  r.start_delta = start.delta;
  r.start_Kf = start.Kf;
  const bool kf_determined = !std::isnan(start.Kf);
  r.delta = detail::named("delta", "rad/s", start.delta);
  r.Kf = detail::named("Kf", "", kf_determined ? std::max(std::abs(start.Kf), 1e-300) : detail::kNaN);
  const LogSpec& first_spec = logs.front().spec;
  r.Kf.unit = first_spec.output_unit + " per " + first_spec.input_unit;
  if (!kf_determined) {
    r.Kf.estimated = false;
    r.Kf.identifiable = false;
    r.Kf.reason = "no log determines Kf: step logs without a known command change (step_command)";
  }
  r.logs.resize(logs.size());  // before any parameter points into it
  for (std::size_t i = 0; i < logs.size(); ++i) {
    r.logs[i].name = logs[i].name;
    r.logs[i].kind = logs[i].spec.kind;
  }
  return r;
}

}  // namespace

FitProblem::FitProblem(const std::vector<MotorLog>& logs, const FitStart& start, const FitOptions& options)
    : logs_(logs),
      options_(options),
      report_(initial_report(logs, start, options.loss)),
      problem_(std::make_unique<ceres::Problem>(problem_options())),
      log_params_(logs.size()),
      command_costs_(logs.size(), nullptr),
      step_costs_(logs.size(), nullptr) {
  delta_ = add(report_.delta.value, report_.delta.value, &report_.delta, true, 1e-6, 100.0 / start.min_step_s);
  Kf_ = add(report_.Kf.value, report_.Kf.value, &report_.Kf, true, 1e-12 * std::abs(report_.Kf.value), std::nullopt);
  for (std::size_t i = 0; i < logs.size(); ++i) {
    log_params_[i] = {delta_, Kf_};
    ceres::CostFunction* cost =
        logs[i].spec.has_input() ? add_command_log(i, start.logs[i]) : add_step_log(i, start.logs[i]);
    losses_.push_back(std::make_unique<ceres::LossFunctionWrapper>(nullptr, ceres::TAKE_OWNERSHIP));
    std::vector<double*> blocks;
    for (const auto& q : log_params_[i]) blocks.push_back(q.block);
    problem_->AddResidualBlock(cost, losses_.back().get(), blocks);
  }
  set_bounds();
}

FitProblem::~FitProblem() = default;

int FitProblem::num_residuals() const { return problem_->NumResiduals(); }

Parameter FitProblem::add(double value, double scale, Estimate* e, bool positive_scale, std::optional<double> lower,
                          std::optional<double> upper) {
  scale = std::abs(scale) > 0 && std::isfinite(scale) ? std::abs(scale) : 1.0;
  storage_.push_back(value / scale);
  params_.push_back({&storage_.back(), scale, e, positive_scale, lower, upper});
  return params_.back();
}

Parameter FitProblem::add_offset(const MotorLog& log, const LogStart& s, Estimate* e) {
  const double y_scale = std::sqrt((log.y.array() - log.y.mean()).square().mean());
  return add(s.offset, y_scale, e, false, std::nullopt, std::nullopt);
}

ceres::CostFunction* FitProblem::add_command_log(std::size_t i, const LogStart& s) {
  const MotorLog& log = logs_[i];
  LogFit& lf = report_.logs[i];
  std::vector<Parameter>& b = log_params_[i];
  lf.parameters = {detail::named("offset", log.spec.output_unit), detail::named("x0", log.spec.input_unit),
                   detail::named("delay", "s")};
  const double u_scale = std::max(log.u.cwiseAbs().maxCoeff(), 1e-300);
  b.push_back(add_offset(log, s, &lf.parameters[0]));
  // Kf x + offset matches the start when x0 = u[0] (the log starts at rest)
  b.push_back(add(log.u[0], u_scale, &lf.parameters[1], false, std::nullopt, std::nullopt));
  b.push_back(add(s.delay_s, detail::mean_step(log), &lf.parameters[2], false, 0.0,
                  options_.delay_s ? std::nullopt : std::optional(options_.max_delay_s)));
  command_costs_[i] = new CommandLogResidual{&log, 1.0, {}};
  for (int k = 0; k < 5; ++k) command_costs_[i]->scale[k] = b[k].scale;
  auto* c = new ceres::DynamicAutoDiffCostFunction<CommandLogResidual, kStride>(command_costs_[i]);
  for (int k = 0; k < 5; ++k) c->AddParameterBlock(1);
  c->SetNumResiduals(static_cast<int>(log.size()));
  return c;
}

ceres::CostFunction* FitProblem::add_step_log(std::size_t i, const LogStart& s) {
  const bool known_command = logs_[i].spec.step_command.has_value();
  const MotorLog& log = logs_[i];
  std::vector<Parameter>& b = log_params_[i];
  LogFit& lf = report_.logs[i];
  lf.parameters.reserve(2 + s.steps.size());  // no reallocation: the parameters point into it
  if (!known_command) {
    lf.parameters.push_back(detail::named("amplitude", log.spec.output_unit));
    b[1] = add(s.gain, s.gain, &lf.parameters.back(), true, std::nullopt, std::nullopt);
  }
  lf.parameters.push_back(detail::named("offset", log.spec.output_unit));
  b.push_back(add_offset(log, s, &lf.parameters.back()));
  const double dt = detail::mean_step(log);
  for (std::size_t j = 0; j < s.steps.size(); ++j) {
    lf.parameters.push_back(detail::named(fmt::format("step_time_{}", j + 1), "s"));
    b.push_back(add(s.steps[j], dt, &lf.parameters.back(), false, log.t[0], log.t[log.size() - 1]));
  }
  step_costs_[i] = new StepLogResidual{&log, 1.0, known_command ? *log.spec.step_command : 1.0, {}};
  for (const auto& q : b) step_costs_[i]->scale.push_back(q.scale);
  auto* c = new ceres::DynamicAutoDiffCostFunction<StepLogResidual, kStride>(step_costs_[i]);
  for (std::size_t k = 0; k < b.size(); ++k) c->AddParameterBlock(1);
  c->SetNumResiduals(static_cast<int>(log.size()));
  return c;
}

void FitProblem::set_bounds() {
  // Kf is absent from the problem when only step logs without a known command are fitted.
  std::erase_if(params_, [&](const Parameter& p) {
    if (problem_->HasParameterBlock(p.block)) return false;
    p.estimate->estimated = false;
    return true;
  });
  for (const auto& p : params_) {
    if (p.lower) problem_->SetParameterLowerBound(p.block, 0, *p.lower / p.scale);
    if (p.upper) problem_->SetParameterUpperBound(p.block, 0, *p.upper / p.scale);
  }
  if (options_.delay_s)
    for (std::size_t i = 0; i < logs_.size(); ++i)
      if (logs_[i].spec.has_input()) problem_->SetParameterBlockConstant(delay(i).block);
}

std::vector<const Parameter*> FitProblem::free_parameters() {
  std::vector<const Parameter*> free;
  for (const auto& p : params_)
    if (!problem_->IsParameterBlockConstant(p.block)) free.push_back(&p);
  return free;
}

LogParameters FitProblem::log_values(std::size_t i) const {
  LogParameters v;
  const auto& b = log_params_[i];
  if (logs_[i].spec.has_input()) {
    v.offset = b[2].value();
    v.x0 = b[3].value();
    v.delay_s = b[4].value();
  } else {
    v.amplitude = b[1].value() * (logs_[i].spec.step_command ? *logs_[i].spec.step_command : 1.0);
    v.offset = b[2].value();
    for (std::size_t j = 3; j < b.size(); ++j) v.step_times_s.push_back(b[j].value());
  }
  return v;
}

void FitProblem::reweight() {
  for (std::size_t i = 0; i < logs_.size(); ++i) {
    const Eigen::VectorXd r = logs_[i].y - simulate_output(logs_[i], delta(), Kf(), log_values(i));
    double scale = detail::robust_scale(r);
    if (!(scale > 0.0)) scale = std::max(std::sqrt(r.squaredNorm() / r.size()), 1e-300);
    report_.logs[i].weight_scale = scale;
    if (command_costs_[i]) command_costs_[i]->inv_scale = 1.0 / scale;
    if (step_costs_[i]) step_costs_[i]->inv_scale = 1.0 / scale;
    ceres::LossFunction* loss = nullptr;
    if (options_.loss == Loss::kHuber) loss = new ceres::HuberLoss(1.345);
    if (options_.loss == Loss::kCauchy) loss = new ceres::CauchyLoss(2.385);
    losses_[i]->Reset(loss, ceres::TAKE_OWNERSHIP);
  }
}

}  // namespace sdtk::identify::stages
