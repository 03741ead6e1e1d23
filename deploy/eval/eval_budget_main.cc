// eval_budget: the error budget of one or more runs (issue 31): reads each run's evaluation.json,
// the targets.csv beside it and the truth of the dataset it names, and prints the Markdown table
// of causes (deploy/eval/budget.h, deploy/eval/README.md).
//
// eval_budget [--list] [--bump-tilt-deg DEG] EVALUATION.json...
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "common/config.h"
#include "common/node_main.h"
#include "deploy/eval/budget.h"
#include "sim/dataset.h"

namespace asparagus::eval {
namespace {

constexpr const char* kUsage =
    "usage: eval_budget [--list] [--bump-tilt-deg DEG] EVALUATION.json...\n"
    "  Attributes every wrong or missed decision, duplicate, target on no object and stem length error\n"
    "  > 10 mm of the runs to a cause from the simulator's truth, and prints one Markdown table for all.\n"
    "  Each run needs targets.csv beside its evaluation.json and the truth.pbtxt of the dataset it names.\n"
    "  --list: then every error with its run (0 = the first file), object and cause.\n"
    "  --bump-tilt-deg: the rig tilt at the decision above which a bump is blamed (default 0.5).\n";

// One run's files, every problem a ConfigError naming the file.
void AddRunFiles(const std::string& path, const BudgetOptions& budget_options, Budget* budget) {
  Evaluation e;
  std::vector<Target> targets;
  const std::string targets_path = (std::filesystem::path(path).parent_path() / "targets.csv").string();
  try {
    e = ReadEvaluation(path);
    targets = ReadTargets(targets_path);
  } catch (const std::runtime_error& error) {
    throw ConfigError(std::string("eval_budget: ") + error.what());
  }
  if (e.dataset().empty()) throw ConfigError("eval_budget: " + path + ": names no dataset");
  sim::Dataset dataset;
  try {
    dataset = sim::ReadDataset(e.dataset());
  } catch (const ConfigError& error) {
    throw ConfigError("eval_budget: " + path + ": its dataset " + e.dataset() + " cannot be read:\n" + error.what());
  }
  const std::string truth_path = e.dataset() + "/truth.pbtxt";
  if (dataset.truth.object_size() == 0 || dataset.truth.frame_size() == 0) {
    throw ConfigError("eval_budget: " + path + ": its dataset has no truth (" + truth_path + " missing or empty)");
  }
  try {
    AddRun(e, dataset.truth, targets, RunOptions(dataset.rig), budget_options, budget);
  } catch (const std::invalid_argument& error) {
    throw ConfigError("eval_budget: " + path + ", " + targets_path + " and " + truth_path +
                      " do not belong together: " + error.what());
  }
}

int Run(int argc, char** argv) {
  BudgetOptions options;
  std::vector<std::string> files;
  bool list = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return 0;
    } else if (a == "--list") {
      list = true;
    } else if (a == "--bump-tilt-deg") {
      if (i + 1 >= argc) throw ConfigError(std::string("eval_budget: --bump-tilt-deg needs a value\n") + kUsage);
      try {
        size_t used = 0;
        options.bump_tilt_deg = std::stod(argv[++i], &used);
        if (used != std::string(argv[i]).size()) throw std::invalid_argument("trailing characters");
      } catch (const std::exception&) {
        throw ConfigError(std::string("eval_budget: --bump-tilt-deg ") + argv[i] + " is not a number\n" + kUsage);
      }
    } else if (!a.empty() && a[0] == '-') {
      throw ConfigError("eval_budget: unknown option " + a + "\n" + kUsage);
    } else {
      files.push_back(a);
    }
  }
  if (files.empty()) throw ConfigError(std::string("eval_budget: no evaluation.json\n") + kUsage);
  Budget budget;
  for (const std::string& f : files) AddRunFiles(f, options, &budget);
  std::printf("%s", BudgetTable(budget, options).c_str());
  if (list) std::printf("\n%s", ErrorList(budget).c_str());
  return 0;
}

}  // namespace
}  // namespace asparagus::eval

int main(int argc, char** argv) {
  return asparagus::RunMain("eval_budget", [&] { return asparagus::eval::Run(argc, argv); });
}
