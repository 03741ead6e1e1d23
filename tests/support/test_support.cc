#include "tests/support/test_support.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include <functional>
#include <thread>

#include "common/dds.h"

namespace asparagus::testing {

uint32_t TestDomainId() {
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "";
  const size_t h = std::hash<std::string>{}(name + "#" + std::to_string(getpid()));
  // Domains 1..230: 0 is the default of an operator's tools and demos.
  return 1 + static_cast<uint32_t>(h % 230);
}

void LoadSourceProfiles() {
  static const bool loaded = [] {
    dds::LoadProfiles({ASPARAGUS_SOURCE_DIR "/deploy/dds/qos.xml",
                       ASPARAGUS_SOURCE_DIR "/deploy/dds/single_host.xml"});
    return true;
  }();
  (void)loaded;
}

pid_t PidOf(const std::string& program, const std::vector<std::string>& args) {
  std::string leading;  // the arguments as the cmdline holds them, each ended by a NUL
  for (const std::string& a : args) leading += a + '\0';
  const std::string suffix = "/" + program;
  for (const auto& e : std::filesystem::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::string cmdline = FileText((e.path() / "cmdline").string());
    const size_t end0 = cmdline.find('\0');
    if (end0 == std::string::npos || cmdline.compare(end0 + 1, leading.size(), leading) != 0) continue;
    const std::string argv0 = cmdline.substr(0, end0);
    if (argv0 == program ||
        (argv0.size() >= suffix.size() && argv0.compare(argv0.size() - suffix.size(), suffix.size(), suffix) == 0)) {
      return static_cast<pid_t>(std::stol(name));
    }
  }
  return -1;
}

std::string FileText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

bool WaitUntil(const std::function<bool()>& condition, std::chrono::milliseconds timeout,
               std::chrono::milliseconds period) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!condition()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(period);
  }
  return true;
}

ChildProcess::ChildProcess(const std::vector<std::string>& argv, const std::string& log_file) {
  std::vector<std::string> args = argv;
  // Truncated before fork, not in the child: a test that reads the log at once must never see a
  // previous run's text.
  const int log_fd = log_file.empty() ? -1 : open(log_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  pid_ = fork();
  if (pid_ == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (log_fd >= 0) {
      dup2(log_fd, STDOUT_FILENO);
      dup2(log_fd, STDERR_FILENO);
    }
    std::vector<char*> c;
    for (std::string& a : args) c.push_back(a.data());
    c.push_back(nullptr);
    execv(c[0], c.data());
    _exit(127);
  }
  if (log_fd >= 0) close(log_fd);
}

ChildProcess::~ChildProcess() { Stop(); }

bool ChildProcess::Running(int* status) {
  if (!exited_ && pid_ > 0 && waitpid(pid_, &status_, WNOHANG) == pid_) exited_ = true;
  if (exited_ && status != nullptr) *status = status_;
  return pid_ > 0 && !exited_;
}

int ChildProcess::Stop(std::chrono::milliseconds timeout) {
  if (pid_ <= 0) return -1;
  if (!Running()) return status_;
  kill(pid_, SIGINT);
  if (WaitUntil([&] { return !Running(); }, timeout)) return status_;
  kill(pid_, SIGKILL);
  waitpid(pid_, &status_, 0);
  exited_ = true;
  return -1;
}

TempDir::TempDir() {
  std::string pattern = (std::filesystem::temp_directory_path() / "asparagus_test_XXXXXX").string();
  if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("cannot create a temporary directory");
  path_ = pattern;
}

TempDir::~TempDir() {
  std::error_code ignored;
  std::filesystem::remove_all(path_, ignored);
}

std::string TempDir::Write(const std::string& name, const std::string& text) const {
  const std::string file = (std::filesystem::path(path_) / name).string();
  std::filesystem::create_directories(std::filesystem::path(file).parent_path());
  std::ofstream(file) << text;
  return file;
}

}  // namespace asparagus::testing
