// skeleton/status.h — error values shared by every layer.
//
// I/O and data problems travel as values (Expected<T>, Status), never as exceptions, so hot paths stay
// exception-free and only `main` decides how an error becomes an exit code and a line on stderr.
#pragma once

#include <expected>
#include <string>
#include <utility>

namespace vid2rig {

// Why something failed; main maps each kind to the documented exit code (docs/errors.md).
enum class ErrorKind {
  kUsage = 2,     // the command line itself is wrong
  kInput = 3,     // an input file is missing, unreadable or malformed
  kNoPerson = 4,  // the video holds no person to track
  kOutput = 5,    // an output could not be written
  kInternal = 1,  // a bug (a tool we run failing, like Blender, is kOutput: its file was not written)
};

struct Error {
  ErrorKind kind = ErrorKind::kInternal;
  std::string message;  // one line, says what is wrong and, where it can, what to do
};

template <typename T>
using Expected = std::expected<T, Error>;
using Status = std::expected<void, Error>;

inline std::unexpected<Error> MakeError(ErrorKind kind, std::string message) {
  return std::unexpected<Error>(Error{kind, std::move(message)});
}

// Prefixes a context ("05_01.bvh: ") to an error travelling up, keeping its kind.
inline Error WithContext(Error error, const std::string& context) {
  error.message = context + error.message;
  return error;
}

inline int ExitCode(ErrorKind kind) { return static_cast<int>(kind); }

}  // namespace vid2rig
