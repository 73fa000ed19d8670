#include "proc.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <hdrac/runtime/clock.hpp>

namespace hdrac::bench {

void sleep_s(double s) {
  if (s <= 0) return;
  timespec ts;
  ts.tv_sec = time_t(s);
  ts.tv_nsec = long((s - double(ts.tv_sec)) * 1e9);
  while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
  }
}

Child spawn(const std::string& name, const std::vector<std::string>& argv, const std::string& log,
            const std::vector<std::string>& env) {
  Child c;
  c.name = name;
  c.log = log;
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("cannot fork for " + name + ": " + std::strerror(errno));
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      close(fd);
    }
    const int devnull = open("/dev/null", O_RDONLY);
    if (devnull >= 0) {
      dup2(devnull, 0);
      close(devnull);
    }
    for (const std::string& e : env) putenv(const_cast<char*>(e.c_str()));
    execv(args[0], args.data());
    std::fprintf(stderr, "cannot exec %s: %s\n", args[0], std::strerror(errno));
    _exit(127);
  }
  c.pid = pid;
  return c;
}

namespace {
bool reap(Child& c, int flags) {
  if (c.exited) return true;
  int st = 0;
  rusage ru{};
  const pid_t r = wait4(c.pid, &st, flags, &ru);
  if (r == c.pid) {
    c.exited = true;
    c.status = st;
    c.max_rss_kb = ru.ru_maxrss;
    return true;
  }
  return false;
}
}  // namespace

bool poll_exit(Child& c) { return c.pid > 0 && reap(c, WNOHANG); }

bool wait_exit(Child& c, double timeout_s) {
  const int64_t end = common::mono_ns() + int64_t(timeout_s * 1e9);
  while (!poll_exit(c)) {
    if (common::mono_ns() > end) return false;
    sleep_s(0.005);
  }
  return true;
}

int stop(Child& c, double timeout_s) {
  if (c.pid <= 0) return -1;
  if (!poll_exit(c)) {
    kill(c.pid, SIGTERM);
    if (!wait_exit(c, timeout_s)) {
      kill(c.pid, SIGKILL);
      reap(c, 0);
    }
  }
  if (WIFEXITED(c.status)) return WEXITSTATUS(c.status);
  if (WIFSIGNALED(c.status)) return 128 + WTERMSIG(c.status);
  return -1;
}

std::string how_ended(const Child& c) {
  if (!c.exited) return "running";
  if (WIFEXITED(c.status)) return "exit " + std::to_string(WEXITSTATUS(c.status));
  if (WIFSIGNALED(c.status)) return "signal " + std::to_string(WTERMSIG(c.status));
  return "unknown";
}

std::string read_file(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string log_tail(const Child& c, size_t bytes) {
  std::string s = read_file(c.log);
  if (s.size() > bytes) s = s.substr(s.size() - bytes);
  for (char& ch : s)
    if (ch == '\n') ch = ' ';
  return s;
}

pid_t child_named(pid_t parent, const std::string& name) {
  DIR* d = opendir("/proc");
  if (!d) return -1;
  pid_t found = -1;
  while (dirent* e = readdir(d)) {
    const pid_t pid = pid_t(std::atoi(e->d_name));
    if (pid <= 0) continue;
    const std::string stat = read_file("/proc/" + std::to_string(pid) + "/stat");
    const size_t close = stat.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(stat.substr(close + 2));
    std::string state;
    long ppid = 0;
    rest >> state >> ppid;
    if (ppid != parent) continue;
    const std::string cmd = read_file("/proc/" + std::to_string(pid) + "/cmdline");
    const std::string argv0 = cmd.substr(0, cmd.find('\0'));
    if (argv0.substr(argv0.rfind('/') == std::string::npos ? 0 : argv0.rfind('/') + 1) == name) {
      found = pid;
      break;
    }
  }
  closedir(d);
  return found;
}

long proc_status_kb(pid_t pid, const char* field) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  const std::string key = std::string(field) + ":";
  while (std::getline(f, line))
    if (line.rfind(key, 0) == 0) return std::strtol(line.c_str() + key.size(), nullptr, 10);
  return -1;
}

int run_capture(const std::vector<std::string>& argv, std::string& out, const std::string& err_log) {
  int pipefd[2];
  if (pipe(pipefd) != 0) return -1;
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    dup2(pipefd[1], 1);
    close(pipefd[0]);
    close(pipefd[1]);
    const int fd = open(err_log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      dup2(fd, 2);
      close(fd);
    }
    execv(args[0], args.data());
    _exit(127);
  }
  close(pipefd[1]);
  out.clear();
  char buf[4096];
  ssize_t n;
  while ((n = read(pipefd[0], buf, sizeof buf)) > 0 || (n < 0 && errno == EINTR))
    if (n > 0) out.append(buf, size_t(n));
  close(pipefd[0]);
  int st = 0;
  while (waitpid(pid, &st, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

}  // namespace hdrac::bench
