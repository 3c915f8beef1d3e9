// A program of this project as a child process for hil tests: its stdout on a pipe (read line
// by line until it says it is ready), SIGKILLed and reaped if the test did not end it.
#pragma once

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <functional>
#include <string>
#include <vector>

namespace soi::sim::hil {

class ChildProcess {
 public:
  // `stderr_path`: where the child's stderr goes (empty: inherited); `env`: NAME=VALUE entries
  // added to the environment it inherits.
  ChildProcess(std::string exe, std::vector<std::string> args, const std::string& stderr_path = "",
               std::vector<std::string> env = {}) {
    int out[2];
    if (pipe(out) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      close(out[0]);
      close(out[1]);
      if (!stderr_path.empty()) {
        if (FILE* f = std::fopen(stderr_path.c_str(), "a")) dup2(fileno(f), STDERR_FILENO);
      }
      for (std::string& e : env) putenv(e.data());  // the child's copy lives until execv
      std::vector<char*> argv{exe.data()};
      for (std::string& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(exe.c_str(), argv.data());
      _exit(127);
    }
    close(out[1]);
    out_ = out[0];
  }
  ~ChildProcess() {
    if (pid_ > 0 && !reaped_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (out_ >= 0) close(out_);
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  // Reads stdout lines, passing each to `on_line`, until one equals `ready`; false on exit or
  // after `timeout`.
  bool WaitForLine(const std::string& ready,
                   const std::function<void(const std::string&)>& on_line = {},
                   std::chrono::seconds timeout = std::chrono::seconds(20)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{out_, POLLIN, 0};
      if (poll(&p, 1, 200) <= 0) continue;
      char c[256];
      const ssize_t n = read(out_, c, sizeof(c));
      if (n <= 0) return false;
      buf_.append(c, static_cast<std::size_t>(n));
      for (std::size_t nl = 0; (nl = buf_.find('\n')) != std::string::npos;) {
        const std::string line = buf_.substr(0, nl);
        buf_.erase(0, nl + 1);
        if (on_line) on_line(line);
        if (line == ready) return true;
      }
    }
    return false;
  }
  // Sends `sig` and waits for the exit; returns the wait status.
  int Signal(int sig) {
    kill(pid_, sig);
    return Wait();
  }
  int Wait() {
    int status = 0;
    waitpid(pid_, &status, 0);
    reaped_ = true;
    return status;
  }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int out_ = -1;
  bool reaped_ = false;
  std::string buf_;
};

}  // namespace soi::sim::hil
