#pragma once
// The Riccati problem file of `sdtk care --problem` / `sdtk dare --problem` (and the Python
// module's load_riccati_problem): the data of care() / dare() (riccati.h), read through the
// generic YAML readers of model/io.h.
#include <Eigen/Dense>
#include <string>

namespace sdtk {

/// Riccati problem: A, B, Q, R required; S (cross term, default 0) and E (default I).
/// Q and R must be symmetric (to 1e-12 relative).
struct RiccatiProblem {
  Eigen::MatrixXd A, B, Q, R, S, E;
};
/// Reads a Riccati problem file (YAML/JSON; keys A, B, Q, R, S, E and an optional
/// `provenance`). Throws InputError naming the file and the key when a key is unknown or
/// missing, A is not square, a matrix does not match A's order or B's columns (Q, R, S, E),
/// or Q or R is not symmetric; file problems as load_yaml_file.
RiccatiProblem load_riccati_problem(const std::string& path);

}  // namespace sdtk
