#pragma once

#include <string>
#include <sys/types.h>
#include <vector>

namespace rover::testing {

struct ProcessResult {
  int exit_code = -1;   // -1 when killed by a signal or timed out
  bool timed_out = false;
  std::string out;      // stdout
  std::string err;      // stderr
};

// Runs a program to completion with a bound on its run time (killed after timeout_s).
ProcessResult RunProcess(const std::vector<std::string>& argv, double timeout_s);

// A long-running child (e.g. rover_server) whose stdout can be read line by line.
class ChildProcess {
 public:
  explicit ChildProcess(const std::vector<std::string>& argv);
  ~ChildProcess();  // SIGKILLs the child if it still runs

  // Reads stdout until a line contains `needle` or timeout_s passes; returns the line or "".
  std::string WaitForLine(const std::string& needle, double timeout_s);
  void Signal(int signal_number);
  // Waits up to timeout_s for the child to exit; returns its exit code, or -1 on timeout/signal.
  int Wait(double timeout_s);
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  std::string buffer_;
  bool exited_ = false;
};

// The port in a 'listening on HOST:PORT' line, or 0.
int PortFromListeningLine(const std::string& line);

}  // namespace rover::testing
