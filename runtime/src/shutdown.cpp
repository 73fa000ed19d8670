#include "hdrac/runtime/shutdown.hpp"

#include <csignal>
#include <cerrno>
#include <fcntl.h>
#include <unistd.h>

namespace hdrac::common {
namespace {
volatile sig_atomic_t g_stop = 0;
volatile sig_atomic_t g_signal = 0;
int g_pipe[2] = {-1, -1};

void on_signal(int sig) {
  const int saved = errno;
  g_signal = sig;
  request_stop();
  errno = saved;
}
}  // namespace

void request_stop() {
  g_stop = 1;
  if (g_pipe[1] >= 0) {
    const char c = 1;
    ssize_t r = write(g_pipe[1], &c, 1);  // non-blocking; a full pipe is already readable
    (void)r;
  }
}

bool install_stop_handlers() {
  if (g_pipe[0] < 0) {
    if (pipe2(g_pipe, O_NONBLOCK | O_CLOEXEC) != 0) {
      g_pipe[0] = g_pipe[1] = -1;
      return false;
    }
  }
  struct sigaction sa = {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: blocking calls return EINTR and the loop looks at the flag
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  if (g_stop) request_stop();  // a stop requested before install still wakes poll()
  return true;
}

bool stop_requested() { return g_stop != 0; }
int stop_signal() { return g_signal; }
int stop_fd() { return g_pipe[0]; }

}  // namespace hdrac::common
