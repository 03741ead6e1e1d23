// The top of every executable: exceptions become exit codes with one clear message, and SIGINT /
// SIGTERM become a shutdown request the main loop waits on.
#pragma once

#include <chrono>
#include <functional>
#include <string>

namespace asparagus {

// Runs `body`; a ConfigError prints its report and returns kConfigErrorExitCode (2); any other
// exception prints "<program>: <what>" and returns 1. Installs the SIGINT/SIGTERM handlers first.
int RunMain(const char* program, const std::function<int()>& body);

// The main of a node executable `program [--lock-memory] CONFIG.pbtxt`: RunMain around run(config
// path), with a usage message (exit code 2) for wrong arguments. KeepFreedMemory first; --lock-memory
// locks the process's pages (LockMemory) before it runs.
int RunNodeMain(int argc, char** argv, const char* program, int (*run)(const std::string& config_path));

// glibc's malloc keeps what is freed (no trim, no mmap below 32 MB), so the buffers a node frees
// and allocates every instant are not faulted in again each time. RunNodeMain calls it first.
void KeepFreedMemory();

// mlockall of every page mapped now and later; throws, naming RLIMIT_MEMLOCK, when refused.
void LockMemory();

// True once SIGINT or SIGTERM arrived (or RequestShutdown was called).
bool ShutdownRequested();
void RequestShutdown();
// Blocks until a shutdown is requested or `timeout` passes; true when shutdown was requested.
bool WaitForShutdown(std::chrono::nanoseconds timeout);

}  // namespace asparagus
