// Clean SIGINT/SIGTERM handling for a daemon's single loop thread.
//
// install_stop_handlers() installs handlers (without SA_RESTART) that set a flag and write one byte to a
// self-pipe. Everything that blocks in hdrac's runtime wakes on it: Bus::handle_until() polls the pipe's
// read end beside the LCM socket, and RateLoop::wait() returns early when clock_nanosleep is interrupted.
// The loop checks stop_requested() once per iteration, leaves, publishes nothing more and returns 0.
#pragma once

namespace hdrac::common {

// Installs the SIGINT/SIGTERM handlers and creates the self-pipe (idempotent). Returns false (with errno
// set) when the pipe cannot be created.
bool install_stop_handlers();
// True once SIGINT or SIGTERM arrived (or request_stop() was called). Async-signal-safe read.
bool stop_requested();
// The signal number that asked to stop, 0 when none (request_stop() gives 0 too).
int stop_signal();
// Ask the loop to stop from the program itself (a fault path, a test). Async-signal-safe.
void request_stop();
// Read end of the self-pipe (non-blocking; readable once a stop was requested), -1 before install.
int stop_fd();

}  // namespace hdrac::common
