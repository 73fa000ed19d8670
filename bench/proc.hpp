// Child processes of the bench (daemons, pong, logger, cyclictest, hdrac-replay) and what it reads of them.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <string>
#include <vector>

namespace hdrac::bench {

struct Child {
  pid_t pid = -1;
  std::string name;
  std::string log;         // stdout+stderr of the child
  bool exited = false;
  int status = 0;          // waitpid status once exited
  long max_rss_kb = 0;     // peak RSS (getrusage of the reaped child)
};

// Starts argv[0] with `env` added to the environment ("KEY=VALUE"), stdout and stderr to `log`.
// Throws std::runtime_error when fork/exec fails (exec failure shows as exit 127).
Child spawn(const std::string& name, const std::vector<std::string>& argv, const std::string& log,
            const std::vector<std::string>& env = {});
// Reaps the child if it has exited (non-blocking); true once it has.
bool poll_exit(Child& c);
// Waits up to timeout_s for the child to exit by itself; true when it did.
bool wait_exit(Child& c, double timeout_s);
// SIGTERM, then SIGKILL after timeout_s; reaps it. Returns the exit code (128+signal when signalled).
int stop(Child& c, double timeout_s = 5.0);
// A one-line description of how it ended ("exit 0", "signal 9").
std::string how_ended(const Child& c);
// The last `bytes` of the child's log, for error messages.
std::string log_tail(const Child& c, size_t bytes = 600);

// The child of `parent` whose program (argv[0]) is named `name`, -1 when there is none.
pid_t child_named(pid_t parent, const std::string& name);
// /proc/PID/status field in kB (VmHWM, VmRSS), -1 when unreadable.
long proc_status_kb(pid_t pid, const char* field);
// Whole file as a string ("" when unreadable).
std::string read_file(const std::string& path);
// Runs a command to completion, capturing stdout; returns the exit code (-1 when it could not run).
int run_capture(const std::vector<std::string>& argv, std::string& out, const std::string& err_log);

void sleep_s(double s);

}  // namespace hdrac::bench
