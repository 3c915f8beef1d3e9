#include "soi/common/core/status.hpp"

#include <cerrno>
#include <cstring>
#include <string>

namespace soi {

const char* StatusCodeName(StatusCode code) {
  switch (code) {
    case StatusCode::kOk: return "ok";
    case StatusCode::kInvalidArgument: return "invalid argument";
    case StatusCode::kParseError: return "parse error";
    case StatusCode::kNotFound: return "not found";
    case StatusCode::kIoError: return "I/O error";
    case StatusCode::kOutOfSpace: return "out of space";
    case StatusCode::kCorrupt: return "corrupt";
    case StatusCode::kUnsupported: return "unsupported";
    case StatusCode::kTimeout: return "timeout";
    case StatusCode::kUnavailable: return "unavailable";
    case StatusCode::kFailedPrecondition: return "failed precondition";
    case StatusCode::kInternal: return "internal error";
  }
  return "unknown";
}

std::string Status::ToString() const {
  if (ok()) return "ok";
  return std::string(StatusCodeName(code_)) + ": " + message_;
}

Status Status::WithContext(const std::string& context) const {
  if (ok()) return *this;
  return {code_, context + ": " + message_};
}

namespace {
// strerror_r comes in two shapes: GNU's returns the message (in buf or a static string), the
// XSI one returns 0 and fills buf. Overloads on the return type take either.
[[maybe_unused]] std::string StrerrorResult(const char* message, const char* /*buf*/, int /*err*/) {
  return message;
}
[[maybe_unused]] std::string StrerrorResult(int rc, const char* buf, int err) {
  return rc == 0 ? std::string(buf) : "unknown error " + std::to_string(err);
}
}  // namespace

std::string ErrnoText(int err) {
  char buf[256] = {};
  return StrerrorResult(strerror_r(err, buf, sizeof buf), buf, err);
}

Status ErrnoStatus(const std::string& what, int err) {
  std::string msg = what + ": " + ErrnoText(err);
  switch (err) {
    case ENOSPC:
    case EFBIG:
    case EDQUOT: return OutOfSpace(std::move(msg));
    case ENOENT: return NotFound(std::move(msg));
    default: return IoError(std::move(msg));
  }
}

}  // namespace soi
