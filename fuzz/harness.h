#pragma once
// What every libFuzzer harness of fuzz/ shares: the input becomes a file (the readers take
// paths, as the CLI gives them), the reader runs on it, and sdtk's typed errors are the
// expected outcome of a bad file. Anything else is a finding: a crash, a leak or undefined
// behaviour (ASan/UBSan abort), an exception of another type (it escapes, libFuzzer reports
// the abort), a hang past -timeout or memory past -rss_limit_mb.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "sdtk/model/error.h"

namespace sdtk::fuzz {

/// A private folder for this process's input files (removed at exit). tmpfs when there is one.
inline const std::filesystem::path& scratch_dir() {
  static const struct Dir {
    std::filesystem::path path;
    Dir() {
      const std::filesystem::path base =
          std::filesystem::exists("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
      path = base / ("sdtk_fuzz_" + std::to_string(getpid()));
      std::filesystem::create_directories(path);
    }
    ~Dir() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  } dir;
  return dir.path;
}

/// Writes the input to `name` in scratch_dir() and returns its path.
inline std::string write_input(const std::uint8_t* data, std::size_t size, const std::string& name) {
  const std::string path = (scratch_dir() / name).string();
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

/// Runs `read()`; InputError and NumericalError (and their subclasses) are expected outcomes.
template <typename Read>
int expect_typed_errors(Read&& read) {
  try {
    read();
  } catch (const InputError&) {
  } catch (const NumericalError&) {
  }
  return 0;
}

/// The usual harness: the input as the file `name`, given to `read(path)`.
template <typename Read>
int read_file_input(const std::uint8_t* data, std::size_t size, const std::string& name, Read&& read) {
  const std::string path = write_input(data, size, name);
  return expect_typed_errors([&] { read(path); });
}

}  // namespace sdtk::fuzz
