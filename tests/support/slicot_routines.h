#pragma once
// Debian's libslicot (Fortran 77, gfortran ABI) as a comparator for the tests and benchmarks
// (target sdtk::test_support puts this folder on the include path): the CAREX / DAREX generators
// BB01AD / BB02AD, the Riccati solver SB02OD, the Lyapunov / Sylvester solvers SB03MD, SB04MD,
// SB04QD, SG03AD and the L-infinity norm AB13DD.
// LOGICAL is a 4-byte integer; each CHARACTER argument adds a hidden length at the end.
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <complex>
#include <cstddef>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

extern "C" {
void bb01ad_(const char* def, int* nr, double* dpar, int* ipar, int* bpar, char* chpar, int* vec, int* n, int* m,
             int* p, double* a, const int* lda, double* b, const int* ldb, double* c, const int* ldc, double* g,
             const int* ldg, double* q, const int* ldq, double* x, const int* ldx, double* dwork, const int* ldwork,
             int* info, std::size_t def_len, std::size_t chpar_len);
void bb02ad_(const char* def, int* nr, double* dpar, int* ipar, int* bpar, char* chpar, int* vec, int* n, int* m,
             int* p, double* a, const int* lda, double* b, const int* ldb, double* c, const int* ldc, double* q,
             const int* ldq, double* r, const int* ldr, double* s, const int* lds, double* x, const int* ldx,
             double* dwork, const int* ldwork, int* info, std::size_t def_len, std::size_t chpar_len);
void sb02od_(const char* dico, const char* jobb, const char* fact, const char* uplo, const char* jobl, const char* sort,
             const int* n, const int* m, const int* p, const double* a, const int* lda, const double* b, const int* ldb,
             const double* q, const int* ldq, const double* r, const int* ldr, const double* l, const int* ldl,
             double* rcond, double* x, const int* ldx, double* alfar, double* alfai, double* beta, double* s,
             const int* lds, double* t, const int* ldt, double* u, const int* ldu, const double* tol, int* iwork,
             double* dwork, const int* ldwork, int* bwork, int* info, std::size_t, std::size_t, std::size_t,
             std::size_t, std::size_t, std::size_t);
// op(A)' X + X op(A) = scale C (DICO 'C') or op(A)' X op(A) - X = scale C ('D'); C is overwritten by X.
void sb03md_(const char* dico, const char* job, const char* fact, const char* trana, const int* n, double* a,
             const int* lda, double* u, const int* ldu, double* c, const int* ldc, double* scale, double* sep,
             double* ferr, double* wr, double* wi, int* iwork, double* dwork, const int* ldwork, int* info, std::size_t,
             std::size_t, std::size_t, std::size_t);
// A X + X B = C (SB04MD) and X + A X B = C (SB04QD); C is overwritten by X.
void sb04md_(const int* n, const int* m, double* a, const int* lda, double* b, const int* ldb, double* c,
             const int* ldc, double* z, const int* ldz, int* iwork, double* dwork, const int* ldwork, int* info);
void sb04qd_(const int* n, const int* m, double* a, const int* lda, double* b, const int* ldb, double* c,
             const int* ldc, double* z, const int* ldz, int* iwork, double* dwork, const int* ldwork, int* info);
// TRANS 'T': A X E' + E X A' = scale Y ('C') or A X A' - E X E' = scale Y ('D'); X overwrites Y.
void sg03ad_(const char* dico, const char* job, const char* fact, const char* trans, const char* uplo, const int* n,
             double* a, const int* lda, double* e, const int* lde, double* q, const int* ldq, double* z, const int* ldz,
             double* x, const int* ldx, double* scale, double* sep, double* ferr, double* alphar, double* alphai,
             double* beta, int* iwork, double* dwork, const int* ldwork, int* info, std::size_t, std::size_t,
             std::size_t, std::size_t, std::size_t);
// L-infinity norm of C (lambda E - A)^-1 B + D and its peak frequency (Bruinsma-Steinbuch).
void ab13dd_(const char* dico, const char* jobe, const char* equil, const char* jobd, const int* n, const int* m,
             const int* p, double* fpeak, double* a, const int* lda, double* e, const int* lde, double* b,
             const int* ldb, double* c, const int* ldc, double* d, const int* ldd, double* gpeak, const double* tol,
             int* iwork, double* dwork, const int* ldwork, std::complex<double>* cwork, const int* lcwork, int* bwork,
             int* info, std::size_t, std::size_t, std::size_t, std::size_t);
}

namespace sdtk::slicot {

/// One Riccati benchmark problem (S = 0 when the example has no cross term).
struct Example {
  std::string name;  ///< "CAREX 2.1"
  Eigen::MatrixXd A, B, Q, R, S;
  std::string info;  ///< BB0xAD's description
};

/// Runs `generate` with `dir` as the working directory (BB0xAD read their data files from it).
template <class F>
auto in_directory(const std::string& dir, F generate) {
  const auto previous = std::filesystem::current_path();
  std::filesystem::current_path(dir);
  struct Restore {
    std::filesystem::path path;
    ~Restore() { std::filesystem::current_path(path); }
  } restore{previous};
  return generate();
}

inline std::string trimmed(const char* text, std::size_t length) {
  std::string s(text, length);
  s.erase(s.find_last_not_of(' ') + 1);
  return s;
}

/// BB0xAD's CHPAR (CHARACTER*255): blank-filled, and followed by a NUL that Fortran never
/// reads. gfortran's OPEN copies a file name out of it with strndup, which ASan's strict string
/// checks (scripts/test --sanitize) read up to a terminating NUL: without one they ran past
/// the array (a false stack-buffer-overflow in every generated example).
struct FortranString {
  static constexpr int kLength = 255;
  char text[kLength + 1];
  FortranString() {
    std::fill(text, text + kLength, ' ');
    text[kLength] = '\0';
  }
};

/// Parameters of a generated example (BB01AD / BB02AD DPAR, IPAR(1), CHPAR). With
/// `defaults` the generator's own defaults are used (DEF = 'D') and the rest is ignored.
struct Parameters {
  bool defaults = true;
  std::array<double, 7> dpar{};  ///< CAREX: DPAR(1..7); DAREX: DPAR(1..4)
  int ipar1 = 0;                 ///< the size parameter (or 2.9's choice of CARE)
  std::string file;              ///< CAREX 4.4 data file
};

/// CAREX example group.number. Throws std::runtime_error on a BB01AD error (INFO != 0,
/// e.g. INFO 2 for a parameter value the example does not allow).
inline Example carex(int group, int number, const Parameters& par) {
  constexpr int kMax = 128;
  int nr[2] = {group, number}, ipar[4] = {par.ipar1, 0, 0, static_cast<int>(par.file.size())};
  std::array<double, 7> dpar = par.dpar;
  int bpar[6] = {0, 1, 1, 1, 1, 1};  // B and R (full storage), Q (full storage)
  int vec[9] = {0};
  FortranString chpar;
  std::copy(par.file.begin(), par.file.end(), chpar.text);
  int n = 0, m = 0, p = 0, info = 0;
  const int ld = kMax, ldwork = kMax * kMax;
  std::vector<double> a(ld * ld), b(ld * ld), c(ld * ld), g(ld * ld), q(ld * ld), x(ld * ld), dwork(ldwork);
  const char def = par.defaults ? 'D' : 'N';
  bb01ad_(&def, nr, dpar.data(), ipar, bpar, chpar.text, vec, &n, &m, &p, a.data(), &ld, b.data(), &ld, c.data(), &ld,
          g.data(), &ld, q.data(), &ld, x.data(), &ld, dwork.data(), &ldwork, &info, 1, FortranString::kLength);
  if (info != 0) throw std::runtime_error("BB01AD info " + std::to_string(info));
  using Map = Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>>;
  Example e;
  e.name = "CAREX " + std::to_string(group) + "." + std::to_string(number);
  e.A = Map(a.data(), n, n, Eigen::OuterStride<>(ld));
  e.B = Map(b.data(), n, m, Eigen::OuterStride<>(ld));
  e.R = Map(g.data(), m, m, Eigen::OuterStride<>(ld));
  e.Q = Map(q.data(), n, n, Eigen::OuterStride<>(ld));
  e.S = Eigen::MatrixXd::Zero(n, m);
  e.info = trimmed(chpar.text, FortranString::kLength);
  return e;
}

/// CAREX example group.number with default parameters; `size` (if > 0) and `file` select the
/// scalable size and data file of examples that take them (4.4). Throws on BB01AD errors.
inline Example carex(int group, int number, int size = 0, const std::string& file = "") {
  Parameters par;
  if (size > 0) {
    par.defaults = false;
    par.ipar1 = size;
    par.file = file;
  }
  return carex(group, number, par);
}

/// DAREX example group.number. Throws std::runtime_error on BB02AD errors.
inline Example darex(int group, int number, const Parameters& par = {}) {
  constexpr int kMax = 128;
  int nr[2] = {group, number}, ipar[3] = {par.ipar1, 0, 0};
  std::array<double, 7> dpar = par.dpar;
  int bpar[7] = {1, 1, 1, 0, 1, 1, 1};  // Q full, B and R (full), S returned
  int vec[10] = {0};
  FortranString chpar;
  int n = 0, m = 0, p = 0, info = 0;
  const int ld = kMax, ldwork = kMax * kMax;
  std::vector<double> a(ld * ld), b(ld * ld), c(ld * ld), q(ld * ld), r(ld * ld), s(ld * ld), x(ld * ld), dwork(ldwork);
  const char def = par.defaults ? 'D' : 'N';
  bb02ad_(&def, nr, dpar.data(), ipar, bpar, chpar.text, vec, &n, &m, &p, a.data(), &ld, b.data(), &ld, c.data(), &ld,
          q.data(), &ld, r.data(), &ld, s.data(), &ld, x.data(), &ld, dwork.data(), &ldwork, &info, 1,
          FortranString::kLength);
  if (info != 0) throw std::runtime_error("BB02AD info " + std::to_string(info));
  using Map = Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>>;
  Example e;
  e.name = "DAREX " + std::to_string(group) + "." + std::to_string(number);
  e.A = Map(a.data(), n, n, Eigen::OuterStride<>(ld));
  e.B = Map(b.data(), n, m, Eigen::OuterStride<>(ld));
  e.R = Map(r.data(), m, m, Eigen::OuterStride<>(ld));
  e.Q = Map(q.data(), n, n, Eigen::OuterStride<>(ld));
  e.S = vec[8] ? Eigen::MatrixXd(Map(s.data(), n, m, Eigen::OuterStride<>(ld))) : Eigen::MatrixXd::Zero(n, m);
  e.info = trimmed(chpar.text, FortranString::kLength);
  return e;
}

struct Sb02odResult {
  int info = 0;
  Eigen::MatrixXd X;
  double rcond = 0;
};

/// SB02OD on (A, B, Q, R, L = S), continuous ('C') or discrete ('D'), stable eigenvalues first.
/// Workspace is allocated once per call size, as a caller of the Fortran routine would.
class Sb02od {
 public:
  Sb02odResult operator()(char dico, const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                          const Eigen::MatrixXd& R, const Eigen::MatrixXd& S) {
    const int n = static_cast<int>(A.rows()), m = static_cast<int>(B.cols()), p = 0;
    const int n2 = 2 * n, lds = n2 + m, ldwork = std::max({7 * (n2 + 1) + 16, 16 * n, n2 + m, 3 * m}) * 8;
    resize(n, m, ldwork);
    const bool cross = S.size() > 0 && S.cwiseAbs().maxCoeff() > 0.0;
    const char jobb = 'B', fact = 'N', uplo = 'U', jobl = cross ? 'N' : 'Z', sort = 'S';
    const double tol = 0.0;
    Sb02odResult r;
    r.X.resize(n, n);
    // SB02OD writes into Q and R (their scaling is undone only to rounding): copies, so that a
    // caller's data, and the next solver's problem, stay as they were.
    q_ = Q;
    r_ = R;
    sb02od_(&dico, &jobb, &fact, &uplo, &jobl, &sort, &n, &m, &p, A.data(), &n, B.data(), &n, q_.data(), &n, r_.data(),
            &m, cross ? S.data() : B.data(), &n, &r.rcond, r.X.data(), &n, alfar_.data(), alfai_.data(), beta_.data(),
            s_.data(), &lds, t_.data(), &lds, u_.data(), &n2, &tol, iwork_.data(), dwork_.data(), &ldwork,
            bwork_.data(), &r.info, 1, 1, 1, 1, 1, 1);
    return r;
  }

 private:
  void resize(int n, int m, int ldwork) {
    const std::size_t n2 = 2 * n, lds = n2 + m;
    alfar_.resize(n2);
    alfai_.resize(n2);
    beta_.resize(n2);
    s_.resize(lds * lds);
    t_.resize(lds * n2);
    u_.resize(n2 * n2);
    iwork_.resize(std::max<std::size_t>({1, static_cast<std::size_t>(m), n2}));
    dwork_.resize(ldwork);
    bwork_.resize(n2);
  }
  std::vector<double> alfar_, alfai_, beta_, s_, t_, u_, dwork_;
  std::vector<int> iwork_, bwork_;
  Eigen::MatrixXd q_, r_;
};

}  // namespace sdtk::slicot
