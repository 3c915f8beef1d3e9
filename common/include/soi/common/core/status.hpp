// Status and Result<T>: how functions on real-time and I/O paths report failure without
// throwing (docs/architecture.md, "Errors and validation"). A Status carries a code and a message
// that names the file, field, device or byte concerned; Result<T> carries either a value or a
// failed Status.
#pragma once

#include <cassert>
#include <string>
#include <utility>
#include <variant>

namespace soi {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,  // the caller passed something out of contract
  kParseError,       // outside input does not follow its format
  kNotFound,
  kIoError,      // the operating system refused (errno in the message)
  kOutOfSpace,   // ENOSPC / EFBIG / RLIMIT_FSIZE
  kCorrupt,      // a checksum or structural check failed
  kUnsupported,  // e.g. an unknown format version
  kTimeout,
  kUnavailable,  // a device or peer is not there
  kFailedPrecondition,
  kInternal,
};

const char* StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return {}; }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "<code name>: <message>", or "ok".
  std::string ToString() const;

  // Prefixes the message with context ("reading index.bin: ..."), keeping the code.
  Status WithContext(const std::string& context) const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status InvalidArgument(std::string m) {
  return {StatusCode::kInvalidArgument, std::move(m)};
}
inline Status ParseError(std::string m) {
  return {StatusCode::kParseError, std::move(m)};
}
inline Status NotFound(std::string m) {
  return {StatusCode::kNotFound, std::move(m)};
}
inline Status IoError(std::string m) {
  return {StatusCode::kIoError, std::move(m)};
}
inline Status OutOfSpace(std::string m) {
  return {StatusCode::kOutOfSpace, std::move(m)};
}
inline Status Corrupt(std::string m) {
  return {StatusCode::kCorrupt, std::move(m)};
}
inline Status Unsupported(std::string m) {
  return {StatusCode::kUnsupported, std::move(m)};
}
inline Status Unavailable(std::string m) {
  return {StatusCode::kUnavailable, std::move(m)};
}
inline Status FailedPrecondition(std::string m) {
  return {StatusCode::kFailedPrecondition, std::move(m)};
}
inline Status Internal(std::string m) {
  return {StatusCode::kInternal, std::move(m)};
}

// The C library's message for errno value `err` ("No such file or directory"); thread-safe,
// unlike std::strerror.
std::string ErrnoText(int err);

// Status for a failed system call: "<what>: <ErrnoText(err)>", code kOutOfSpace for ENOSPC,
// EFBIG and EDQUOT, kNotFound for ENOENT, kIoError otherwise.
Status ErrnoStatus(const std::string& what, int err);

// A value or the Status saying why there is none. Not thread-safe (a plain value type).
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}        // NOLINT(google-explicit-constructor)
  Result(Status status) : v_(std::move(status)) {  // NOLINT(google-explicit-constructor)
    assert(!std::get<Status>(v_).ok() && "a Result made from a Status must be an error");
  }

  bool ok() const { return std::holds_alternative<T>(v_); }
  explicit operator bool() const { return ok(); }

  const Status& status() const {
    static const Status kOk;
    return ok() ? kOk : std::get<Status>(v_);
  }
  T& value() & { return std::get<T>(v_); }
  const T& value() const& { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  std::variant<T, Status> v_;
};

}  // namespace soi

// Returns early from a function returning Status or Result<T> when `expr` fails.
#define SOI_RETURN_IF_ERROR(expr)              \
  do {                                         \
    ::soi::Status soi_status_ = (expr);        \
    if (!soi_status_.ok()) return soi_status_; \
  } while (false)

#define SOI_CONCAT_INNER_(a, b) a##b
#define SOI_CONCAT_(a, b) SOI_CONCAT_INNER_(a, b)
// SOI_ASSIGN_OR_RETURN(auto x, MakeX()); returns the Status when MakeX() failed.
#define SOI_ASSIGN_OR_RETURN(lhs, expr) \
  SOI_ASSIGN_OR_RETURN_IMPL_(SOI_CONCAT_(soi_result_, __LINE__), lhs, expr)
// `tmp` and `lhs` are names and declarations, which parentheses would break.
// NOLINTBEGIN(bugprone-macro-parentheses)
#define SOI_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                               \
  if (!tmp.ok()) return tmp.status();              \
  lhs = std::move(tmp).value()
// NOLINTEND(bugprone-macro-parentheses)
