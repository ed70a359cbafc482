#pragma once
// One period of a discrete controller around an operating point, as the runtime executes it:
//   e = y - r(t),   u = u_trim + Ck xk + Dk e,   xk <- Ak xk + Bk e
// with r(t) a piecewise-constant set-point schedule (waypoints as set-point offsets, [Thesis, (4.14)]).
// The matrices live in bounded fixed-capacity Eigen storage, so update() never allocates.
#include <Eigen/Dense>
#include <vector>

#include "sdtk/model/state_space.h"
#include "sdtk/model/waypoints.h"  // Setpoint
#include "sdtk/runtime/messages.h"

namespace sdtk::runtime {

inline constexpr int kMaxControllerStates = 40;

using OutputVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxOutputs, 1>;
using InputVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxInputs, 1>;

class ControllerStep {
 public:
  /// Throws InputError unless `controller` is valid and discrete (Ts > 0), has at most
  /// kMaxControllerStates states, kMaxOutputs measurements and kMaxInputs commands,
  /// `trim` has one entry per command, and every set-point has one entry per measurement
  /// with from_s increasing. Without set-points r = 0.
  ControllerStep(const StateSpace& controller, const Eigen::Ref<const Eigen::VectorXd>& trim,
                 std::vector<Setpoint> schedule = {});

  int states() const { return n_; }
  int outputs() const { return ny_; }  ///< measurements the controller reads
  int inputs() const { return nu_; }   ///< commands it writes
  double period_s() const { return Ts_; }
  const InputVector& trim() const { return trim_; }
  /// Floating-point operations of one update(): the matrix-vector product and e = y - r.
  long flops() const;

  /// One period at plant sample time t_s: reads y[0..outputs()), writes u[0..inputs()).
  /// The caller guarantees y is finite. Never allocates.
  void update(double t_s, const double* y, double* u) noexcept;
  /// One period with the set-point r (outputs() entries) given instead of the schedule:
  /// e = y - r. Never allocates.
  void update_with(const double* y, const double* r, double* u) noexcept;
  /// Bumpless transfer: sets the state so that the next command for the error e (outputs()
  /// entries) is as close as it can be to u (inputs() entries), the least-squares xk of
  /// Ck xk = u - trim - Dk e. A static gain has no state to set. Allocates (a rare event).
  void align_output(const double* e, const double* u);
  /// The set-point in force at t_s.
  const OutputVector& setpoint_at(double t_s) noexcept;
  /// Controller state back to zero.
  void reset() noexcept;

 private:
  using Block = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxControllerStates + kMaxInputs,
                              kMaxControllerStates + kMaxOutputs>;
  using Stacked = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxControllerStates + kMaxOutputs, 1>;
  using StackedOut = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxControllerStates + kMaxInputs, 1>;

  int n_, ny_, nu_;
  double Ts_;
  Block M_;          // [Ak Bk; Ck Dk]
  Stacked z_;        // [xk; e]
  StackedOut next_;  // [xk'; u - u_trim]
  InputVector trim_;
  std::vector<double> from_s_;           // schedule start times, increasing
  std::vector<OutputVector> setpoints_;  // r for each, in bounded storage
  OutputVector zero_setpoint_;
  std::size_t current_ = 0;  // index into the schedule, advanced as t_s increases
};

}  // namespace sdtk::runtime
