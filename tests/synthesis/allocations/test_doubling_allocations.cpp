// Heap allocations of the doubling kernel on its bounded stack-storage path (doubling_kernel.h,
// Kernel<Dynamic, Dynamic, 20, 20>, the path of every n, m <= 20 other than (2, 1) and (5, 1)).
// Its own executable: it replaces the C allocation functions (malloc and its kin, which Eigen's
// aligned_malloc and the default operator new both call) with counting ones that forward to
// glibc's (__libc_malloc ...), so that every heap allocation of the process is seen; not built
// under a sanitizer, which replaces them itself. A white-box test: it includes the kernel's
// private header (synthesis/src) to run the kernel without the public entry points' copies.
#include <catch2/catch.hpp>

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <memory>
#include <random>

#include "doubling_kernel.h"
#include "sdtk/synthesis/riccati.h"
#include "sdtk/synthesis/riccati_doubling.h"

extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void __libc_free(void* p);
}

namespace {

std::atomic<bool> counting{false};
std::atomic<long> allocations{0};

void count() {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1, std::memory_order_relaxed);
}

}  // namespace

extern "C" {
void* malloc(std::size_t size) {
  count();
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) {
  count();
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) {
  count();
  return __libc_realloc(p, size);
}
void* memalign(std::size_t alignment, std::size_t size) {
  count();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) {
  count();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** p, std::size_t alignment, std::size_t size) {
  count();
  *p = __libc_memalign(alignment, size);
  return *p ? 0 : 12;  // ENOMEM
}
void free(void* p) { __libc_free(p); }
}

namespace {

using namespace sdtk;
using doubling::Equation;
using Bounded = doubling::Mat<Eigen::Dynamic, Eigen::Dynamic, doubling::kMaxStackSize, doubling::kMaxStackSize>;

// A random n-state, m-input problem with Q = I, R = I, S = 0 (stabilizable and detectable with
// probability one): A uniform in [-1, 1] (unstable modes included), B likewise.
struct Problem {
  Eigen::MatrixXd A, B, Q, R, S;
};

Problem random_problem(int n, int m, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Problem p{Eigen::MatrixXd(n, n), Eigen::MatrixXd(n, m), Eigen::MatrixXd::Identity(n, n),
            Eigen::MatrixXd::Identity(m, m), Eigen::MatrixXd::Zero(n, m)};
  for (int i = 0; i < n * n; ++i) p.A.data()[i] = u(rng);
  for (int i = 0; i < n * m; ++i) p.B.data()[i] = u(rng);
  return p;
}

// The heap allocations of one call of f().
template <class F>
long counted(F&& f) {
  allocations = 0;
  counting = true;
  f();
  counting = false;
  return allocations.load();
}

// The same after one warm-up call (first-use initialization is not the solve's).
template <class F>
long allocations_of(F&& f) {
  f();
  return counted(f);
}

// Kept beyond the calls, so that the compiler cannot drop an allocation as unused.
std::unique_ptr<double[]> kept_array;
Eigen::MatrixXd kept_matrix;
Bounded kept_bounded;

// The kernel on bounded storage; the result's X, K and closed-loop eigenvalues are copied into
// the dynamic RiccatiSolution at the end (3 allocations by design).
constexpr long kResultCopies = 3;

long kernel_allocations(Equation eq, const Problem& p, doubling::Attempt& out) {
  const Bounded A = p.A, B = p.B, Q = p.Q, R = p.R, S = p.S;
  return allocations_of([&] { out = doubling::solve<Eigen::Dynamic, Eigen::Dynamic, 20, 20>(eq, A, B, Q, R, S); });
}

}  // namespace

TEST_CASE("the allocation counter sees Eigen and operator new allocations", "[doubling_allocations]") {
  // Without this the test below could pass by counting nothing.
  CHECK(counted([] { kept_array.reset(new double[3]); }) == 1);
  CHECK(counted([] { kept_matrix = Eigen::MatrixXd::Zero(30, 30); }) == 1);
  CHECK(counted([] { kept_bounded = Bounded::Zero(20, 20); }) == 0);
}

TEST_CASE("the bounded doubling kernel allocates only the result it copies out", "[doubling_allocations]") {
  long first_entry = -1;
  for (int n : {5, 20}) {
    const Problem p = random_problem(n, 2, 7 + n);
    for (Equation eq : {Equation::kContinuous, Equation::kDiscrete}) {
      const char* name = eq == Equation::kContinuous ? "CARE" : "DARE";
      doubling::Attempt a;
      const long count = kernel_allocations(eq, p, a);
      INFO(name << " n = " << n << " m = 2: " << count << " heap allocations in the kernel, " << a.doublings
                << " doublings, relative residual " << a.solution.relative_residual);
      REQUIRE(a.ok);
      CHECK(a.solution.relative_residual < 1e-12);  // a real solve, not an early exit
      CHECK(count == kResultCopies);
      // The public entry point copies its dynamic inputs (S, the symmetrized Q and R, A and B
      // for the size dispatch), factors R for its check (the LLT and its rcond estimate) and
      // returns the dynamic solution: the same number of allocations at every size and for
      // both equations, none per doubling or Newton step.
      const long entry = allocations_of([&] {
        if (eq == Equation::kContinuous) care_doubling(p.A, p.B, p.Q, p.R, p.S);
        else dare_doubling(p.A, p.B, p.Q, p.R, p.S);
      });
      INFO("care_doubling / dare_doubling: " << entry << " heap allocations");
      CHECK(entry > kResultCopies);
      if (first_entry < 0) first_entry = entry;
      CHECK(entry == first_entry);
    }
  }
}

namespace {

// The fixed-size kernel (N, M) = (2, 1) or (5, 1), the QBall-X4's subsystems' sizes.
template <int N>
long fixed_kernel_allocations(Equation eq, const Problem& p, doubling::Attempt& out) {
  const doubling::Mat<N, N> A = p.A, Q = p.Q;
  const doubling::Mat<N, 1> B = p.B, S = p.S;
  const doubling::Mat<1, 1> R = p.R;
  return allocations_of([&] { out = doubling::solve<N, 1>(eq, A, B, Q, R, S); });
}

}  // namespace

TEST_CASE("the fixed-size doubling kernels allocate only the result they copy out", "[doubling_allocations]") {
  for (Equation eq : {Equation::kContinuous, Equation::kDiscrete}) {
    const char* name = eq == Equation::kContinuous ? "CARE" : "DARE";
    doubling::Attempt a2, a5;
    const long two = fixed_kernel_allocations<2>(eq, random_problem(2, 1, 3), a2);
    const long five = fixed_kernel_allocations<5>(eq, random_problem(5, 1, 5), a5);
    INFO(name << ": (2, 1) " << two << ", (5, 1) " << five << " heap allocations");
    REQUIRE(a2.ok);
    REQUIRE(a5.ok);
    CHECK(a2.solution.relative_residual < 1e-12);
    CHECK(a5.solution.relative_residual < 1e-12);
    CHECK(two == kResultCopies);
    CHECK(five == kResultCopies);
  }
}
