// The harnesses without libFuzzer (any compiler, the normal test build): runs
// LLVMFuzzerTestOneInput on every file named, or in a folder named, so that ctest replays
// the seed corpora and every input that once was a finding. Exit 1 when a file is missing.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {
void replay(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
}
}  // namespace

int main(int argc, char** argv) {
  int files = 0;
  for (int i = 1; i < argc; ++i) {
    const std::filesystem::path p = argv[i];
    if (std::filesystem::is_directory(p)) {
      for (const auto& e : std::filesystem::directory_iterator(p))
        if (e.is_regular_file()) replay(e.path()), ++files;
    } else if (std::filesystem::is_regular_file(p)) {
      replay(p), ++files;
    } else {
      std::cerr << p.string() << ": no such file or folder\n";
      return 1;
    }
  }
  std::cout << "replayed " << files << " inputs\n";
  return 0;
}
