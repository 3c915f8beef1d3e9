#include "soi/host/demo/process.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <deque>
#include <fstream>
#include <thread>

extern char** environ;

namespace soi::demo {
namespace {

int ExitCode(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

// posix_spawn rather than fork: the demo's process holds threads (progress, API client), and
// only an exec-only child is safe to start from one.
Result<pid_t> Spawn(const std::filesystem::path& exe, const std::vector<std::string>& args,
                    const std::filesystem::path& out, const std::filesystem::path& err) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  if (!err.empty())
    posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                     0644);
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  std::vector<std::string> storage{exe.string()};
  storage.insert(storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : storage) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  // A bare name ("ffmpeg") is looked up on PATH.
  const bool bare = !exe.has_parent_path();
  const int rc = bare ? posix_spawnp(&pid, exe.c_str(), &fa, nullptr, argv.data(), environ)
                      : posix_spawn(&pid, exe.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return IoError("cannot start " + exe.string() + ": " + std::strerror(rc));
  return pid;
}

}  // namespace

Result<DemoProcess> DemoProcess::Start(const std::filesystem::path& exe,
                                       const std::vector<std::string>& args,
                                       const std::filesystem::path& stdout_path,
                                       const std::filesystem::path& stderr_path) {
  if (exe.has_parent_path() && access(exe.c_str(), X_OK) != 0)
    return IoError("cannot run " + exe.string() + ": " + std::strerror(errno));
  Result<pid_t> pid = Spawn(exe, args, stdout_path, stderr_path);
  if (!pid.ok()) return pid.status();
  DemoProcess p;
  p.pid_ = *pid;
  p.stdout_path_ = stdout_path;
  p.stderr_path_ = stderr_path;
  return p;
}

DemoProcess::DemoProcess(DemoProcess&& o) noexcept
    : pid_(o.pid_),
      exit_code_(o.exit_code_),
      stdout_path_(std::move(o.stdout_path_)),
      stderr_path_(std::move(o.stderr_path_)) {
  o.pid_ = -1;
}

DemoProcess& DemoProcess::operator=(DemoProcess&& o) noexcept {
  if (this != &o) {
    if (pid_ > 0) Stop(std::chrono::seconds(0));
    pid_ = o.pid_;
    exit_code_ = o.exit_code_;
    stdout_path_ = std::move(o.stdout_path_);
    stderr_path_ = std::move(o.stderr_path_);
    o.pid_ = -1;
  }
  return *this;
}

DemoProcess::~DemoProcess() {
  if (pid_ > 0) Stop(std::chrono::seconds(0));
}

bool DemoProcess::running() {
  if (pid_ <= 0) return false;
  int status = 0;
  const pid_t r = waitpid(pid_, &status, WNOHANG);
  if (r == pid_) {
    exit_code_ = ExitCode(status);
    pid_ = -1;
    return false;
  }
  return r == 0;
}

int DemoProcess::Wait() {
  if (pid_ > 0) {
    int status = 0;
    while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    exit_code_ = ExitCode(status);
    pid_ = -1;
  }
  return exit_code_;
}

int DemoProcess::Stop(std::chrono::seconds grace) {
  if (pid_ <= 0) return exit_code_;
  kill(pid_, grace.count() > 0 ? SIGTERM : SIGKILL);
  const auto deadline = std::chrono::steady_clock::now() + grace;
  while (running() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  if (pid_ > 0) kill(pid_, SIGKILL);
  return Wait();
}

Status DemoProcess::WaitForLine(const std::string& line, std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::ifstream f;
  std::string pending;
  for (;;) {
    if (!f.is_open()) f.open(stdout_path_);
    if (f.is_open()) {
      // Reads what has been written so far; a line without its newline yet waits for the rest.
      f.clear();
      char buf[4096];
      while (f.read(buf, sizeof(buf)) || f.gcount() > 0) {
        pending.append(buf, static_cast<std::size_t>(f.gcount()));
        for (std::size_t nl; (nl = pending.find('\n')) != std::string::npos;) {
          if (pending.compare(0, nl, line) == 0 && nl == line.size()) return Status::Ok();
          pending.erase(0, nl + 1);
        }
      }
    }
    if (!running())
      return Unavailable(stdout_path_.filename().string() + ": the program exited (code " +
                         std::to_string(exit_code_) + ") before printing '" + line + "'\n" +
                         StderrTail());
    if (std::chrono::steady_clock::now() >= deadline)
      return Status(StatusCode::kTimeout,
                    "'" + line + "' did not appear in " + stdout_path_.string() + " within " +
                        std::to_string(timeout.count()) + " s\n" + StderrTail());
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

std::string DemoProcess::StderrTail(int lines) const {
  if (stderr_path_.empty()) return "";
  std::ifstream f(stderr_path_);
  std::deque<std::string> tail;
  for (std::string l; std::getline(f, l);) {
    tail.push_back(l);
    if (static_cast<int>(tail.size()) > lines) tail.pop_front();
  }
  std::string out;
  for (const std::string& l : tail) out += "  | " + l + "\n";
  return out;
}

Result<int> RunToEnd(const std::filesystem::path& exe, const std::vector<std::string>& args,
                     const std::filesystem::path& stdout_path,
                     const std::filesystem::path& stderr_path) {
  Result<DemoProcess> p = DemoProcess::Start(exe, args, stdout_path, stderr_path);
  if (!p.ok()) return p.status();
  return p->Wait();
}

}  // namespace soi::demo
