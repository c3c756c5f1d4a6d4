// tests/fuzz/replay_main.cc — runs a fuzz target once on each file given (folders: every file in them,
// sorted), without libFuzzer, so regression inputs replay with any compiler (g++, with or without
// sanitizers). Each input runs in a child process, so one that aborts (a failed check, a sanitizer
// report, an uncaught exception) does not hide the others; exits 1 when any failed. A missing folder
// counts as empty.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace {

std::vector<std::filesystem::path> InputFiles(const std::filesystem::path& arg) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(arg, ec)) return fs::exists(arg, ec) ? std::vector{arg} : std::vector<fs::path>{};
  std::vector<fs::path> files;
  for (const fs::directory_entry& entry : fs::recursive_directory_iterator(arg, ec)) {
    if (entry.is_regular_file()) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// True when the target returned normally on the file's bytes, run in a child process.
bool ReplayInChild(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  const std::vector<char> bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  std::fprintf(stderr, "replay: %s (%zu bytes)\n", file.c_str(), bytes.size());
  std::fflush(nullptr);
  const pid_t child = fork();
  if (child < 0) {
    std::perror("fork");
    return false;
  }
  if (child == 0) {
    LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    std::exit(0);  // not _exit: LeakSanitizer checks the child at exit
  }
  int status = 0;
  if (waitpid(child, &status, 0) != child) return false;
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  int replayed = 0;
  std::vector<std::string> failed;
  for (int i = 1; i < argc; ++i) {
    for (const std::filesystem::path& file : InputFiles(argv[i])) {
      if (!ReplayInChild(file)) failed.push_back(file.string());
      ++replayed;
    }
  }
  for (const std::string& file : failed) std::printf("FAILED input: %s\n", file.c_str());
  std::printf("replayed %d inputs, %zu failing\n", replayed, failed.size());
  return failed.empty() ? 0 : 1;
}
