// soi-sim as a child process for hil tests: started from SOI_SIM_EXE (a compile definition
// naming the built executable), ready when it prints "soi-sim: ready".
#pragma once

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <vector>

#include "child_process.hpp"
#include "temp_path.hpp"

namespace soi::sim::hil {

class SimProcess {
 public:
  explicit SimProcess(std::vector<std::string> args, const std::string& stderr_path = "")
      : child_(SOI_SIM_EXE, std::move(args), stderr_path) {}

  // Reads status lines until "soi-sim: ready"; false on exit or after 20 s.
  bool WaitReady() {
    return child_.WaitForLine("soi-sim: ready", [this](const std::string& line) {
      const std::string tcp = "soi-sim: modbus-tcp ";
      if (line.rfind(tcp, 0) == 0) tcp_port_ = std::stoi(line.substr(line.rfind(':') + 1));
    });
  }
  // Waits for the exit; returns the wait status.
  int Wait() { return child_.Wait(); }
  pid_t pid() const { return child_.pid(); }
  int tcp_port() const { return tcp_port_; }

 private:
  ChildProcess child_;
  int tcp_port_ = -1;
};

}  // namespace soi::sim::hil
