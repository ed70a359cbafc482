#include "sdtk/model/io.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <set>
#include <sstream>
#include <strings.h>
#include <unistd.h>

#include "sdtk/model/error.h"

namespace sdtk {
namespace {

double optional_ts(const YAML::Node& root, const std::string& file) {
  if (!root["Ts"]) return 0.0;
  const double ts = scalar_from_yaml(root, "Ts", file);
  if (ts < 0.0) throw InputError(fmt::format("{}: key 'Ts' = {} must be >= 0 s", file, ts));
  return ts;
}

// SDTK_MAX_...: a positive integer, or the default when unset.
template <typename T>
void limit_from_environment(const char* variable, T& value) {
  const char* text = std::getenv(variable);
  if (text == nullptr || *text == '\0') return;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(text, &end, 10);
  if (errno != 0 || *end != '\0' || v <= 0)
    throw InputError(fmt::format("environment variable {}='{}' must be a positive integer", variable, text));
  value = static_cast<T>(v);
}

InputLimits& limits_in_effect() {
  static InputLimits limits = [] {
    InputLimits l;
    limit_from_environment("SDTK_MAX_FILE_BYTES", l.max_file_bytes);
    limit_from_environment("SDTK_MAX_MATRIX_DIM", l.max_matrix_dim);
    limit_from_environment("SDTK_MAX_YAML_NODES", l.max_yaml_nodes);
    limit_from_environment("SDTK_MAX_LOG_ROWS", l.max_log_rows);
    limit_from_environment("SDTK_MAX_LINE_BYTES", l.max_line_bytes);
    return l;
  }();
  return limits;
}

std::string line_of(const std::string& file, const YAML::Mark& mark) {
  return mark.is_null() ? file : fmt::format("{}:{}", file, mark.line + 1);
}

// One pass over the document as the readers will see it (aliases expanded): duplicate keys
// (yaml-cpp keeps both pairs and lookups see the first), keys that are not scalars, and the
// node budget that stops an alias bomb before any reader walks it.
/// Offset of the first byte of `s` that does not belong to well-formed UTF-8 (RFC 3629: no
/// overlong forms, no surrogates, nothing past U+10FFFF), or npos.
std::size_t invalid_utf8_at(const std::string& s) {
  const auto* b = reinterpret_cast<const unsigned char*>(s.data());
  const std::size_t n = s.size();
  for (std::size_t i = 0; i < n;) {
    const unsigned c = b[i];
    std::size_t len = 0;
    unsigned lo = 0x80, hi = 0xBF;  // the range of the second byte
    if (c < 0x80) len = 1;
    else if (c >= 0xC2 && c <= 0xDF) len = 2;
    else if (c == 0xE0) len = 3, lo = 0xA0;
    else if ((c >= 0xE1 && c <= 0xEC) || c == 0xEE || c == 0xEF) len = 3;
    else if (c == 0xED) len = 3, hi = 0x9F;
    else if (c == 0xF0) len = 4, lo = 0x90;
    else if (c >= 0xF1 && c <= 0xF3) len = 4;
    else if (c == 0xF4) len = 4, hi = 0x8F;
    else return i;
    if (i + len > n) return i;
    for (std::size_t k = 1; k < len; ++k) {
      const unsigned d = b[i + k];
      if (d < (k == 1 ? lo : 0x80) || d > (k == 1 ? hi : 0xBF)) return i;
    }
    i += len;
  }
  return std::string::npos;
}

class DocumentCheck {
 public:
  DocumentCheck(const std::string& file, long budget) : file_(file), budget_(budget) {}

  void visit(const YAML::Node& node, int depth = 0) {
    // yaml-cpp builds a cycle for a recursive alias (A: &a [*a]); nothing sdtk reads nests deeper.
    if (depth > kMaxDepth)
      throw InputError(
          fmt::format("{}: nested deeper than {} levels (a recursive alias?)", line_of(file_, node.Mark()), kMaxDepth));
    if (++nodes_ > budget_)
      throw InputError(
          fmt::format("{}: more than {} YAML nodes once aliases are expanded (limit "
                      "SDTK_MAX_YAML_NODES; raise it for a larger model)",
                      file_, budget_));
    if (node.IsScalar()) {
      check_text(node);
    } else if (node.IsSequence()) {
      for (const auto& item : node) visit(item, depth + 1);
    } else if (node.IsMap()) {
      std::map<std::string, int> lines;
      for (const auto& kv : node) {
        if (!kv.first.IsScalar())
          throw InputError(
              fmt::format("{}: a key must be a name, not a list or a map", line_of(file_, kv.first.Mark())));
        check_text(kv.first);
        const std::string& key = kv.first.Scalar();
        const int line = kv.first.Mark().line + 1;
        if (const auto [it, inserted] = lines.emplace(key, line); !inserted)
          throw InputError(fmt::format("{}: duplicate key '{}' (first at line {})", line_of(file_, kv.first.Mark()),
                                       key, it->second));
        visit(kv.second, depth + 1);
      }
    }
  }

 private:
  // Text is UTF-8 (YAML 1.2 and JSON require it), checked on the decoded scalars: file text
  // reaches the --json outputs (provenance, model notes), whose writer rejects anything else
  // (found by fuzz/fuzz_model.cpp).
  void check_text(const YAML::Node& scalar) const {
    const std::size_t at = invalid_utf8_at(scalar.Scalar());
    if (at != std::string::npos)
      throw InputError(fmt::format("{}: not UTF-8 text (byte 0x{:02X} at offset {} of the value)",
                                   line_of(file_, scalar.Mark()), static_cast<unsigned char>(scalar.Scalar()[at]), at));
  }

  static constexpr int kMaxDepth = 64;
  const std::string& file_;
  long budget_;
  long nodes_ = 0;
};

std::string known_list(std::initializer_list<const char*> known) {
  std::string out;
  for (const char* k : known) out += (out.empty() ? "" : ", ") + std::string(k);
  return out;
}

}  // namespace

void InputLimits::validate() const {
  if (max_file_bytes == 0 || max_matrix_dim <= 0 || max_yaml_nodes <= 0 || max_log_rows <= 0 || max_line_bytes <= 0)
    throw InputError("input limits must be positive");
}

const InputLimits& input_limits() { return limits_in_effect(); }

void set_input_limits(const InputLimits& limits) {
  limits.validate();
  limits_in_effect() = limits;
}

std::ifstream open_input_file(const std::string& path, std::uintmax_t max_bytes) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (path.empty()) throw InputError("an empty file name was given");
  if (!fs::exists(st)) throw InputError(fmt::format("{}: no such file", path));
  if (fs::is_directory(st)) throw InputError(fmt::format("{}: is a directory, not a file", path));
  if (!fs::is_regular_file(st)) throw InputError(fmt::format("{}: not a regular file", path));
  if (max_bytes > 0) {
    const auto size = fs::file_size(path, ec);
    if (!ec && size > max_bytes)
      throw InputError(fmt::format("{}: {} bytes, more than the file size limit of {} bytes (SDTK_MAX_FILE_BYTES)",
                                   path, size, max_bytes));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot open file: {}", path, std::strerror(errno)));
  return in;
}

void write_output_file(const std::string& path, const std::string& text) {
  namespace fs = std::filesystem;
  if (path.empty()) throw InputError("an empty output file name was given");
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw InputError(fmt::format("{}: is a directory; give a file name", path));
  const fs::path parent = fs::path(path).parent_path();
  if (!parent.empty() && !fs::is_directory(parent, ec))
    throw InputError(fmt::format("{}: cannot write file: the folder {} does not exist", path, parent.string()));
  const std::string tmp = fmt::format("{}.tmp-{}", path, getpid());
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw InputError(fmt::format("{}: cannot write file: {}", path, std::strerror(errno)));
    f << text;
    f.flush();
    if (!f) {
      fs::remove(tmp, ec);
      throw InputError(fmt::format("{}: write failed: {}", path, std::strerror(errno)));
    }
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(fmt::format("{}: cannot write file: {}", path, ec.message()));
  }
}

void require_finite(const Eigen::Ref<const Eigen::MatrixXd>& m, const std::string& what) {
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j)
      if (!std::isfinite(m(i, j)))
        throw NumericalError(fmt::format("{}: entry ({}, {}) is {} (the result overflowed; nothing was written)", what,
                                         i + 1, j + 1, m(i, j)));
}

void require_finite(const StateSpace& s, const std::string& what) {
  for (const auto& [name, m] : {std::pair{"A", &s.A}, std::pair{"B", &s.B}, std::pair{"C", &s.C}, std::pair{"D", &s.D}})
    require_finite(*m, fmt::format("{}, {}", what, name));
  if (!std::isfinite(s.Ts)) throw NumericalError(fmt::format("{}: Ts = {} is not finite", what, s.Ts));
}

YAML::Node load_yaml_file(const std::string& path) {
  std::ifstream in = open_input_file(path, input_limits().max_file_bytes);
  std::stringstream text;
  text << in.rdbuf();
  YAML::Node root;
  try {
    root = YAML::Load(text.str());
  } catch (const YAML::ParserException& e) {
    throw InputError(fmt::format("{}:{}:{}: syntax error: {}", path, e.mark.line + 1, e.mark.column + 1, e.msg));
  }
  if (!root.IsMap()) throw InputError(fmt::format("{}: expected a map of keys at the top level", path));
  DocumentCheck(path, input_limits().max_yaml_nodes).visit(root);
  return root;
}

void check_keys(const YAML::Node& node, std::initializer_list<const char*> known, const std::string& file,
                const std::string& section) {
  for (const auto& kv : node) {
    const std::string& key = kv.first.Scalar();
    bool found = false;
    for (const char* k : known) found = found || key == k;
    if (found) continue;
    const std::string name = section.empty() ? key : section + "." + key;
    std::string hint;
    for (const char* k : known)
      if (strcasecmp(k, key.c_str()) == 0) hint = fmt::format(" (did you mean '{}'? keys are case-sensitive)", k);
    throw InputError(fmt::format("{}: unknown key '{}'{}; known keys{}: {}", line_of(file, kv.first.Mark()), name, hint,
                                 section.empty() ? "" : " of " + section, known_list(known)));
  }
}

std::string yaml_location(const std::string& file, const std::string& key, const YAML::Node& node) {
  if (node.Mark().is_null()) return fmt::format("{}: key '{}'", file, key);
  return fmt::format("{}:{}: key '{}'", file, node.Mark().line + 1, key);
}

double number_from_yaml(const YAML::Node& v, const std::string& context) {
  if (!v.IsScalar()) throw InputError(fmt::format("{}: expected a number", context));
  double x;
  try {
    x = v.as<double>();
  } catch (const YAML::Exception&) {
    throw InputError(fmt::format("{}: '{}' is not a number", context, v.Scalar()));
  }
  if (!std::isfinite(x)) throw InputError(fmt::format("{}: entry {} is not finite", context, v.Scalar()));
  return x;
}

void require_yaml_shape(const Eigen::MatrixXd& m, Eigen::Index rows, Eigen::Index cols, const std::string& file,
                        const std::string& key, const std::string& why) {
  if (m.rows() != rows || m.cols() != cols)
    throw InputError(
        fmt::format("{}: key '{}' is {}x{}, expected {}x{} ({})", file, key, m.rows(), m.cols(), rows, cols, why));
}

std::string text_from_yaml(const YAML::Node& node, const std::string& key, const std::string& file) {
  const YAML::Node v = node[key];
  if (!v) throw InputError(fmt::format("{}: missing key '{}'", file, key));
  if (!v.IsScalar())
    throw InputError(
        fmt::format("{}: expected a single value (text), not a list or a map", yaml_location(file, key, v)));
  return v.Scalar();
}

std::optional<Eigen::MatrixXd> optional_matrix_from_yaml(const YAML::Node& node, const std::string& key,
                                                         const std::string& file) {
  const YAML::Node v = node[key];
  if (!v) return std::nullopt;
  const std::string ctx = yaml_location(file, key, v);
  if (v.IsScalar()) return Eigen::MatrixXd::Constant(1, 1, number_from_yaml(v, ctx));
  if (!v.IsSequence()) throw InputError(fmt::format("{}: expected a matrix (list of rows)", ctx));
  if (v.size() == 0) return Eigen::MatrixXd(0, 0);
  const long limit = input_limits().max_matrix_dim;
  const std::size_t width = v[0].IsSequence() ? v[0].size() : v.size();
  if ((v[0].IsSequence() && static_cast<long>(v.size()) > limit) || static_cast<long>(width) > limit)
    throw InputError(
        fmt::format("{}: {} rows of {} entries, more than the matrix dimension limit {} "
                    "(SDTK_MAX_MATRIX_DIM)",
                    ctx, v[0].IsSequence() ? v.size() : 1, width, limit));
  if (v[0].IsScalar()) {  // a flat list is a row vector
    Eigen::MatrixXd m(1, v.size());
    for (std::size_t j = 0; j < v.size(); ++j) m(0, j) = number_from_yaml(v[j], fmt::format("{} entry {}", ctx, j + 1));
    return m;
  }
  const std::size_t cols = v[0].size();
  Eigen::MatrixXd m(v.size(), cols);
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!v[i].IsSequence() || v[i].size() != cols)
      throw InputError(fmt::format("{}: row {} has {} entries, row 1 has {}", ctx, i + 1,
                                   v[i].IsSequence() ? v[i].size() : 1, cols));
    for (std::size_t j = 0; j < cols; ++j)
      m(i, j) = number_from_yaml(v[i][j], fmt::format("{} row {} column {}", ctx, i + 1, j + 1));
  }
  return m;
}

Eigen::MatrixXd matrix_from_yaml(const YAML::Node& node, const std::string& key, const std::string& file) {
  auto m = optional_matrix_from_yaml(node, key, file);
  if (!m) throw InputError(fmt::format("{}: missing key '{}'", file, key));
  return *m;
}

double scalar_from_yaml(const YAML::Node& node, const std::string& key, const std::string& file) {
  const YAML::Node v = node[key];
  if (!v) throw InputError(fmt::format("{}: missing key '{}'", file, key));
  return number_from_yaml(v, yaml_location(file, key, v));
}

void emit_matrix(YAML::Emitter& out, const Eigen::Ref<const Eigen::MatrixXd>& m) {
  require_finite(m, "an output matrix");
  out << YAML::Flow << YAML::BeginSeq;
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    out << YAML::Flow << YAML::BeginSeq;
    for (Eigen::Index j = 0; j < m.cols(); ++j) out << m(i, j);
    out << YAML::EndSeq;
  }
  out << YAML::EndSeq;
}

nlohmann::json matrix_to_json(const Eigen::Ref<const Eigen::MatrixXd>& m) {
  require_finite(m, "an output matrix");
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    rows.push_back(row);
  }
  return rows;
}

nlohmann::json eigenvalues_to_json(const Eigen::Ref<const Eigen::VectorXcd>& eig) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index i = 0; i < eig.size(); ++i) out.push_back({eig(i).real(), eig(i).imag()});
  return out;
}

StateSpace load_state_space(const std::string& path) {
  const YAML::Node root = load_yaml_file(path);
  check_keys(root, {"A", "B", "C", "D", "Ts", "provenance"}, path);
  StateSpace s;
  s.A = matrix_from_yaml(root, "A", path);
  require_yaml_shape(s.A, s.A.rows(), s.A.rows(), path, "A", "A must be square");
  const auto n = s.A.rows();
  s.B = matrix_from_yaml(root, "B", path);
  require_yaml_shape(s.B, n, s.B.cols(), path, "B", "rows of A");
  s.C = optional_matrix_from_yaml(root, "C", path).value_or(Eigen::MatrixXd::Identity(n, n));
  require_yaml_shape(s.C, s.C.rows(), n, path, "C", "columns of A");
  s.D = optional_matrix_from_yaml(root, "D", path).value_or(Eigen::MatrixXd::Zero(s.C.rows(), s.B.cols()));
  require_yaml_shape(s.D, s.C.rows(), s.B.cols(), path, "D", "rows of C by columns of B");
  s.Ts = optional_ts(root, path);
  return s;
}

bool is_generalized_plant_file(const std::string& path) {
  const YAML::Node root = load_yaml_file(path);
  return root["B1"] || root["B2"];
}

GeneralizedPlant load_generalized_plant(const std::string& path) {
  const YAML::Node root = load_yaml_file(path);
  check_keys(root, {"A", "B1", "B2", "C1", "C2", "D11", "D12", "D21", "D22", "Ts", "provenance"}, path);
  GeneralizedPlant g;
  g.A = matrix_from_yaml(root, "A", path);
  require_yaml_shape(g.A, g.A.rows(), g.A.rows(), path, "A", "A must be square");
  const auto n = g.A.rows();
  g.B1 = matrix_from_yaml(root, "B1", path);
  require_yaml_shape(g.B1, n, g.B1.cols(), path, "B1", "rows of A");
  g.B2 = matrix_from_yaml(root, "B2", path);
  require_yaml_shape(g.B2, n, g.B2.cols(), path, "B2", "rows of A");
  g.C1 = matrix_from_yaml(root, "C1", path);
  require_yaml_shape(g.C1, g.C1.rows(), n, path, "C1", "columns of A");
  g.C2 = matrix_from_yaml(root, "C2", path);
  require_yaml_shape(g.C2, g.C2.rows(), n, path, "C2", "columns of A");
  const auto nw = g.B1.cols(), nu = g.B2.cols(), nz = g.C1.rows(), ny = g.C2.rows();
  auto block = [&](const char* key, Eigen::Index r, Eigen::Index c, const char* why) {
    auto m = optional_matrix_from_yaml(root, key, path).value_or(Eigen::MatrixXd::Zero(r, c));
    require_yaml_shape(m, r, c, path, key, why);
    return m;
  };
  g.D11 = block("D11", nz, nw, "rows of C1 by columns of B1");
  g.D12 = block("D12", nz, nu, "rows of C1 by columns of B2");
  g.D21 = block("D21", ny, nw, "rows of C2 by columns of B1");
  g.D22 = block("D22", ny, nu, "rows of C2 by columns of B2");
  g.Ts = optional_ts(root, path);
  return g;
}

void save_controller(const std::string& path, const ControllerFile& c) {
  require_finite(c.controller, fmt::format("{}: the controller", path));
  c.controller.validate("controller");
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap;
  out << YAML::Key << "kind" << YAML::Value << "controller";
  out << YAML::Key << "Ts" << YAML::Value << c.controller.Ts
      << YAML::Comment(c.controller.is_discrete() ? "s" : "s; 0 = continuous");
  for (const auto& [key, m] : {std::pair{"Ak", &c.controller.A}, std::pair{"Bk", &c.controller.B},
                               std::pair{"Ck", &c.controller.C}, std::pair{"Dk", &c.controller.D}}) {
    out << YAML::Key << key << YAML::Value;
    emit_matrix(out, *m);
  }
  out << YAML::Key << "provenance" << YAML::Value << YAML::BeginMap;
  for (const auto& [k, v] : c.provenance) out << YAML::Key << k << YAML::Value << v;
  out << YAML::EndMap << YAML::EndMap;
  write_output_file(path, std::string(out.c_str()) + "\n");
}

ControllerFile load_controller(const std::string& path) {
  const YAML::Node root = load_yaml_file(path);
  check_keys(root, {"kind", "Ts", "Ak", "Bk", "Ck", "Dk", "provenance"}, path);
  if (root["kind"] && text_from_yaml(root, "kind", path) != "controller")
    throw InputError(fmt::format("{}: key 'kind' is '{}', expected 'controller'", line_of(path, root["kind"].Mark()),
                                 root["kind"].Scalar()));
  ControllerFile c;
  auto& k = c.controller;
  k.Ts = optional_ts(root, path);
  k.D = matrix_from_yaml(root, "Dk", path);
  const auto nu = k.D.rows(), ny = k.D.cols();
  k.A = optional_matrix_from_yaml(root, "Ak", path).value_or(Eigen::MatrixXd(0, 0));
  require_yaml_shape(k.A, k.A.rows(), k.A.rows(), path, "Ak", "Ak must be square");
  const auto n = k.A.rows();
  k.B = optional_matrix_from_yaml(root, "Bk", path).value_or(Eigen::MatrixXd(0, ny));
  if (k.B.size() == 0) k.B.resize(n, ny);
  require_yaml_shape(k.B, n, ny, path, "Bk", "rows of Ak by columns of Dk");
  k.C = optional_matrix_from_yaml(root, "Ck", path).value_or(Eigen::MatrixXd(nu, 0));
  if (k.C.size() == 0) k.C.resize(nu, n);
  require_yaml_shape(k.C, nu, n, path, "Ck", "rows of Dk by columns of Ak");
  if (const auto prov = root["provenance"]; prov && prov.IsMap()) {
    for (const auto& kv : prov) c.provenance[kv.first.Scalar()] = text_from_yaml(prov, kv.first.Scalar(), path);
  }
  return c;
}

}  // namespace sdtk
