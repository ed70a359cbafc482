#pragma once
// Error types shared by every part. Each carries a message that names what was wrong
// (file, line, key, dimension) so that the CLI can print it as is and exit non-zero.
#include <stdexcept>
#include <string>

namespace sdtk {

/// Base of all sdtk errors.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Bad input: a malformed or inconsistent file, a missing key, a wrong dimension, NaN.
/// The message names the file and the key (or line and column).
class InputError : public Error {
 public:
  using Error::Error;
};

/// A numerical precondition that does not hold (not stabilizable, eigenvalues on the
/// stability boundary, ...). Parts derive their own typed errors from this.
class NumericalError : public Error {
 public:
  using Error::Error;
};

}  // namespace sdtk
