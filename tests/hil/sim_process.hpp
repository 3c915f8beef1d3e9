// soi-sim as a child process for hil tests: started from SOI_SIM_EXE (a compile definition
// naming the built executable) with its stdout on a pipe, ready when it prints
// "soi-sim: ready", and SIGKILLed and reaped if the test did not end it.
#pragma once

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <vector>

#include "temp_path.hpp"

namespace soi::sim::hil {

class SimProcess {
 public:
  // capture_stderr: stderr goes to a pipe read by Stderr() (only for runs that end quickly: a
  // full pipe would block the simulator's logging).
  explicit SimProcess(std::vector<std::string> args, bool capture_stderr = false) {
    int out[2];
    if (pipe(out) != 0) return;
    int err[2] = {-1, -1};
    if (capture_stderr && pipe(err) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      close(out[0]);
      close(out[1]);
      if (err[1] >= 0) {
        dup2(err[1], STDERR_FILENO);
        close(err[0]);
        close(err[1]);
      }
      static std::string exe = SOI_SIM_EXE;
      std::vector<char*> argv{exe.data()};
      for (std::string& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(exe.c_str(), argv.data());
      _exit(127);
    }
    close(out[1]);
    out_ = out[0];
    if (err[1] >= 0) {
      close(err[1]);
      err_ = err[0];
    }
  }
  ~SimProcess() {
    if (pid_ > 0 && !reaped_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (out_ >= 0) close(out_);
    if (err_ >= 0) close(err_);
  }
  // Everything the process wrote on stderr (when captured), read to its end: call after Wait.
  std::string Stderr() {
    std::string text;
    char c[512];
    for (ssize_t n; err_ >= 0 && (n = read(err_, c, sizeof(c))) > 0;)
      text.append(c, static_cast<std::size_t>(n));
    return text;
  }
  SimProcess(const SimProcess&) = delete;
  SimProcess& operator=(const SimProcess&) = delete;

  // Reads status lines until "soi-sim: ready"; false on exit or after 20 s.
  bool WaitReady() {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    std::string buf;
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{out_, POLLIN, 0};
      if (poll(&p, 1, 200) <= 0) continue;
      char c[256];
      const ssize_t n = read(out_, c, sizeof(c));
      if (n <= 0) return false;
      buf.append(c, static_cast<std::size_t>(n));
      for (std::size_t nl; (nl = buf.find('\n')) != std::string::npos;) {
        const std::string line = buf.substr(0, nl);
        buf.erase(0, nl + 1);
        const std::string tcp = "soi-sim: modbus-tcp ";
        if (line.rfind(tcp, 0) == 0) tcp_port_ = std::stoi(line.substr(line.rfind(':') + 1));
        if (line == "soi-sim: ready") return true;
      }
    }
    return false;
  }
  // Waits for the exit; returns the wait status.
  int Wait() {
    int status = 0;
    waitpid(pid_, &status, 0);
    reaped_ = true;
    return status;
  }
  pid_t pid() const { return pid_; }
  int tcp_port() const { return tcp_port_; }

 private:
  pid_t pid_ = -1;
  int out_ = -1;
  int err_ = -1;
  int tcp_port_ = -1;
  bool reaped_ = false;
};

}  // namespace soi::sim::hil
