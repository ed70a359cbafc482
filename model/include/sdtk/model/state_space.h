#pragma once
// State-space value types: a (continuous or discrete) LTI system, the generalized plant
// of the H2 problem [Thesis, (5.7)] and the closed-loop interconnection [Thesis, (5.61)-(5.62)].
#include <Eigen/Dense>
#include <string>
#include <vector>

namespace sdtk {

/// x' = A x + B u (or x[k+1] = ...), y = C x + D u. Ts = 0 means continuous time;
/// Ts > 0 is the sample period in s.
struct StateSpace {
  Eigen::MatrixXd A, B, C, D;
  double Ts = 0.0;

  int states() const { return static_cast<int>(A.rows()); }
  int inputs() const { return static_cast<int>(B.cols()); }
  int outputs() const { return static_cast<int>(C.rows()); }
  bool is_discrete() const { return Ts > 0.0; }

  /// Throws InputError (prefixed by `what`) unless A is square, B, C, D agree with it,
  /// every entry is finite and Ts >= 0.
  void validate(const std::string& what = "system") const;
};

/// Generalized plant [Thesis, (5.7)]:
///   x' = A x + B1 w + B2 u,  z = C1 x + D11 w + D12 u,  y = C2 x + D21 w + D22 u.
struct GeneralizedPlant {
  Eigen::MatrixXd A, B1, B2, C1, C2, D11, D12, D21, D22;
  double Ts = 0.0;

  int states() const { return static_cast<int>(A.rows()); }
  int disturbances() const { return static_cast<int>(B1.cols()); }
  int controls() const { return static_cast<int>(B2.cols()); }
  int performance_outputs() const { return static_cast<int>(C1.rows()); }
  int measurements() const { return static_cast<int>(C2.rows()); }
  bool is_discrete() const { return Ts > 0.0; }

  /// Throws InputError unless every block agrees in dimension with A and the others.
  void validate(const std::string& what = "generalized plant") const;

  /// The plant from [w; u] to [z; y] as one StateSpace (for discretization).
  StateSpace as_state_space() const;
  /// Inverse of as_state_space(): split inputs after `disturbances` columns and outputs
  /// after `performance_outputs` rows.
  static GeneralizedPlant from_state_space(const StateSpace& sys, int disturbances, int performance_outputs);
};

/// Closed loop of the generalized plant with the controller K (xk' = Ak xk + Bk y,
/// u = Ck xk + Dk y), as [Thesis, (5.61)-(5.62)]: state [x; xk], input w, output z. Requires
/// D22 = 0 (throws InputError otherwise) and matching sample periods.
StateSpace closed_loop(const GeneralizedPlant& plant, const StateSpace& controller);

/// Block-diagonal composition of systems with equal Ts (inputs, outputs and states stacked).
StateSpace block_diagonal(const std::vector<StateSpace>& systems);

/// True when every entry is finite.
bool all_finite(const Eigen::Ref<const Eigen::MatrixXd>& m);

}  // namespace sdtk
