// eval_table: pools the evaluation.json of several runs into the rows of docs/EVALUATION.md's
// tables: recall and precision with 95 % Wilson intervals, decisions right away from the harvest
// window's limits, false and duplicate targets, base / cut point / stem length RMSE over every
// matched target, decision delay; the pooled confusion matrix per row; and decisions by lean.
//
// eval_table [--confusion] [--by-lean] --row NAME FILE... [--row NAME FILE...]...
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "common/command_line.h"
#include "common/node_main.h"
#include "deploy/eval/evaluation.h"

namespace asparagus::eval {
namespace {

constexpr const char* kUsage =
    "usage: eval_table [--confusion] [--by-lean] --row NAME FILE... [--row NAME FILE...]...\n"
    "  Pools each row's evaluation.json files (one per run) into one Markdown table row.\n"
    "  --confusion adds each row's pooled confusion matrix, --by-lean the decisions right by lean.\n";

struct Row {
  std::string name;
  std::vector<Evaluation> runs;
};

// 95 % Wilson score interval of k successes in n, as "p % [lo, hi]".
std::string Wilson(int k, int n) {
  if (n == 0) return "- (0 of 0)";
  const double z = 1.959964, p = static_cast<double>(k) / n;
  const double centre = (p + z * z / (2 * n)) / (1 + z * z / n);
  const double half = z * std::sqrt(p * (1 - p) / n + z * z / (4.0 * n * n)) / (1 + z * z / n);
  char text[96];
  std::snprintf(text, sizeof text, "%.1f %% [%.1f, %.1f] (%d / %d)", 100 * p, 100 * std::max(0.0, centre - half),
                100 * std::min(1.0, centre + half), k, n);
  return text;
}

int Cell(const Decisions& d, int c) { return c == 0 ? d.harvest() : c == 1 ? d.discard() : c == 2 ? d.leave() : d.none(); }
const Decisions& TruthRow(const Confusion& c, int t) {
  return t == 0 ? c.harvest() : t == 1 ? c.discard() : t == 2 ? c.leave() : c.never();
}

struct Pooled {
  int confusion[4][4] = {};
  int standing = 0, never = 0, targets = 0, duplicates = 0, unmatched = 0, on_never = 0, far = 0, far_right = 0;
  int stalls = 0, errors = 0;
  double base_sq = 0, cut_sq = 0, length_sq = 0;
  std::vector<int> delays;
};

Pooled Pool(const Row& row) {
  Pooled p;
  for (const Evaluation& e : row.runs) {
    for (int t = 0; t < 4; ++t) {
      for (int d = 0; d < 4; ++d) p.confusion[t][d] += Cell(TruthRow(e.confusion(), t), d);
    }
    p.standing += e.expected_standing();
    p.never += e.expected_never();
    p.targets += e.targets();
    p.duplicates += e.duplicate_targets();
    p.unmatched += e.unmatched_targets();
    p.on_never += e.targets_on_never();
    p.far += e.far_from_boundary();
    p.far_right += e.far_from_boundary_right();
    p.stalls += e.lockstep_stalls();
    for (const Match& m : e.matches()) {
      ++p.errors;
      p.base_sq += m.base_error_mm() * m.base_error_mm();
      p.cut_sq += m.cut_error_mm() * m.cut_error_mm();
      const double dl = 1e3 * (m.stem_length_m() - m.length_m());
      p.length_sq += dl * dl;
    }
    p.delays.insert(p.delays.end(), e.decision_delay_frames().begin(), e.decision_delay_frames().end());
  }
  std::sort(p.delays.begin(), p.delays.end());
  return p;
}

double Rmse(double sq, int n) { return n == 0 ? 0 : std::sqrt(sq / n); }
int Quantile(const std::vector<int>& sorted, double q) {
  return sorted.empty() ? 0 : sorted[std::min(sorted.size() - 1, static_cast<size_t>(q * sorted.size()))];
}

void PrintRows(const std::vector<Row>& rows) {
  std::printf("| row | runs | standing spears crossing | lying spears / weeds crossing | harvest recall [95 %% CI] | "
              "harvest precision [95 %% CI] | right > 5 mm from a boundary [95 %% CI] | targets on lying / weeds | "
              "duplicates | off any object | base RMSE | cut point RMSE | stem length RMSE | decision delay median / p90 "
              "(frames) | lockstep stalls |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Row& row : rows) {
    const Pooled p = Pool(row);
    int harvest_row = 0, harvest_column = 0;
    for (int i = 0; i < 4; ++i) harvest_row += p.confusion[0][i], harvest_column += p.confusion[i][0];
    std::printf("| %s | %zu | %d | %d | %s | %s | %s | %d | %d | %d | %.2f mm | %.2f mm | %.1f mm | %d / %d | %d |\n",
                row.name.c_str(), row.runs.size(), p.standing, p.never,
                Wilson(p.confusion[0][0], harvest_row).c_str(), Wilson(p.confusion[0][0], harvest_column).c_str(),
                Wilson(p.far_right, p.far).c_str(), p.on_never, p.duplicates, p.unmatched, Rmse(p.base_sq, p.errors),
                Rmse(p.cut_sq, p.errors), Rmse(p.length_sq, p.errors), Quantile(p.delays, 0.5),
                Quantile(p.delays, 0.9), p.stalls);
  }
}

void PrintConfusion(const std::vector<Row>& rows) {
  static const char* names[] = {"harvest", "discard", "leave", "never"};
  for (const Row& row : rows) {
    const Pooled p = Pool(row);
    std::printf("\n%s, pooled confusion (rows: truth; columns: decision):\n\n", row.name.c_str());
    std::printf("| truth \\ decision | harvest | discard | leave | none |\n|---|---|---|---|---|\n");
    for (int t = 0; t < 4; ++t) {
      std::printf("| %s | %d | %d | %d | %d |\n", names[t], p.confusion[t][0], p.confusion[t][1], p.confusion[t][2],
                  p.confusion[t][3]);
    }
  }
}

void PrintByLean(const std::vector<Row>& rows) {
  const double edges[] = {0, 5, 10, 20, 90};
  std::printf("\n| row | lean < 5 deg | 5-10 deg | 10-20 deg | >= 20 deg |\n|---|---|---|---|---|\n");
  for (const Row& row : rows) {
    int n[4] = {}, right[4] = {};
    for (const Evaluation& e : row.runs) {
      for (const CrossedObject& x : e.crossed()) {
        if (!x.far_from_boundary()) continue;
        int bin = 0;
        while (bin < 3 && x.lean_deg() >= edges[bin + 1]) ++bin;
        ++n[bin];
        right[bin] += x.decision() == x.truth();
      }
    }
    std::printf("| %s | %s | %s | %s | %s |\n", row.name.c_str(), Wilson(right[0], n[0]).c_str(),
                Wilson(right[1], n[1]).c_str(), Wilson(right[2], n[2]).c_str(), Wilson(right[3], n[3]).c_str());
  }
}

int Run(int argc, char** argv) {
  std::vector<Row> rows;
  bool confusion = false, by_lean = false;
  if (HelpRequested(argc, argv)) return std::printf("%s", kUsage), 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--confusion") {
      confusion = true;
    } else if (a == "--by-lean") {
      by_lean = true;
    } else if (a == "--row") {
      if (i + 1 >= argc) throw UsageError("--row needs a value (the row's name)");
      rows.push_back({argv[++i], {}});
    } else if (!a.empty() && a[0] == '-') {
      throw UsageError("unknown option " + a);
    } else if (rows.empty()) {
      throw UsageError(a + " comes before any --row");
    } else {
      rows.back().runs.push_back(ReadEvaluation(a));
      const std::string incomplete = Incomplete(rows.back().runs.back());
      if (!incomplete.empty()) {
        // Not a bad configuration: the run itself is partial, and its figures would pass for a whole bed's.
        std::fprintf(stderr, "eval_table: %s: incomplete run, not pooled: %s\n", a.c_str(), incomplete.c_str());
        return 2;
      }
    }
  }
  if (rows.empty()) throw UsageError("no --row");
  PrintRows(rows);
  if (confusion) PrintConfusion(rows);
  if (by_lean) PrintByLean(rows);
  return 0;
}

}  // namespace
}  // namespace asparagus::eval

int main(int argc, char** argv) {
  return asparagus::RunMain("eval_table", [&] {
    try {
      return asparagus::eval::Run(argc, argv);
    } catch (const asparagus::UsageError& e) {
      std::fprintf(stderr, "eval_table: %s\n%s", e.what(), asparagus::eval::kUsage);
      return 2;
    }
  });
}
