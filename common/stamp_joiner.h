// The one joiner of the system: groups the parts of each trigger instant that several sources
// send (the cameras' tiles for fusion_node, their features for calib_node, the hypotheses and
// fused image for tracker_node) by their common trigger stamp. Pure: the caller's clock is an
// argument, so a replay joins the same instants.
#pragma once

#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "common/config/pacing.pb.h"
#include "common/time.h"

namespace asparagus {

struct JoinOptions {
  // The sources, in the order a joined instant lists its parts; non-empty, unique.
  std::vector<std::string> sources;
  // REALTIME: an instant still short of a part `wait_ns` after its first part arrived goes on
  // without it. LOCKSTEP: it waits for every part it expects, however long.
  config::Pacing pacing = config::REALTIME;
  TimeNs wait_ns = 20'000'000;  // > 0
  // Instants held at once; when one more begins, the oldest goes on as it is. >= 1.
  int max_pending = 8;
};

enum class JoinAdded {
  kAccepted,
  kLate,          // its instant has gone on already (or is older than one that has)
  kDuplicate,     // a second part of the same source and instant
  kOutOfOrder,    // older than the source's previous part
  kUnknownSource,
};

template <class Part>
struct Joined {
  TimeNs stamp_ns = 0;
  std::vector<std::optional<Part>> parts;  // one per source, in JoinOptions::sources order
  // Sources that were expected (every source, unless announced otherwise) and sent nothing.
  std::vector<int> missing;
  // When its first part arrived (the `now_ns` of Add); 0 for an instant announced and never sent.
  TimeNs first_part_ns = 0;
  bool complete() const { return missing.empty(); }
};

template <class Part>
class StampJoiner {
 public:
  using Ready = std::vector<Joined<Part>>;

  // Throws std::invalid_argument naming the unusable option.
  explicit StampJoiner(JoinOptions options) : options_(std::move(options)) {
    if (options_.sources.empty()) throw std::invalid_argument("JoinOptions: no sources");
    for (size_t i = 0; i < options_.sources.size(); ++i) {
      if (!index_.emplace(options_.sources[i], static_cast<int>(i)).second) {
        throw std::invalid_argument("JoinOptions: source '" + options_.sources[i] + "' appears twice");
      }
    }
    if (options_.pacing == config::REALTIME && options_.wait_ns <= 0) {
      throw std::invalid_argument("JoinOptions: wait_ns must be > 0 in realtime pacing");
    }
    if (options_.max_pending < 1) throw std::invalid_argument("JoinOptions: max_pending must be >= 1");
    last_stamp_.assign(options_.sources.size(), std::numeric_limits<TimeNs>::min());
  }

  // The index of source `name`, or -1.
  int SourceIndex(const std::string& name) const {
    const auto it = index_.find(name);
    return it == index_.end() ? -1 : it->second;
  }
  const std::vector<std::string>& sources() const { return options_.sources; }

  // Offers `part` of `source` for the instant `stamp_ns`, received at `now_ns`. The instants that
  // become ready are appended to *ready, oldest first: this one when it is complete, and the
  // older ones, which can then no longer complete (each source sends in stamp order).
  JoinAdded Add(int source, TimeNs stamp_ns, Part part, TimeNs now_ns, Ready* ready) {
    if (source < 0 || source >= static_cast<int>(options_.sources.size())) return JoinAdded::kUnknownSource;
    if (emitted_any_ && stamp_ns <= last_emitted_) return JoinAdded::kLate;
    auto it = pending_.find(stamp_ns);
    if (it != pending_.end() && it->second.parts[source]) return JoinAdded::kDuplicate;
    if (stamp_ns < last_stamp_[source]) return JoinAdded::kOutOfOrder;
    if (it == pending_.end()) {
      it = Begin(stamp_ns, ready);
      if (it == pending_.end()) return JoinAdded::kLate;
    }
    last_stamp_[source] = stamp_ns;
    Pending& p = it->second;
    if (!p.first_part_ns) p.first_part_ns = now_ns;
    p.parts[source] = std::move(part);
    EmitIfComplete(it, ready);
    return JoinAdded::kAccepted;
  }

  // The trigger source's announcement of instant `stamp_ns`: which sources deliver a part of it
  // (in sources() order). The others are not waited for.
  void Expect(TimeNs stamp_ns, const std::vector<bool>& delivers, Ready* ready) {
    if (delivers.size() != options_.sources.size()) {
      throw std::invalid_argument("StampJoiner::Expect: " + std::to_string(delivers.size()) + " flags for " +
                                  std::to_string(options_.sources.size()) + " sources");
    }
    if (emitted_any_ && stamp_ns <= last_emitted_) return;
    auto it = pending_.find(stamp_ns);
    if (it == pending_.end()) it = Begin(stamp_ns, ready);
    if (it == pending_.end()) return;
    it->second.expected = delivers;
    EmitIfComplete(it, ready);
  }

  // REALTIME: the instants whose wait has run out by `now_ns`, and every older one.
  void Poll(TimeNs now_ns, Ready* ready) {
    if (options_.pacing != config::REALTIME) return;
    auto last_expired = pending_.end();
    for (auto it = pending_.begin(); it != pending_.end(); ++it) {
      const auto& first = it->second.first_part_ns;
      if (first && now_ns - *first >= options_.wait_ns) last_expired = it;
    }
    if (last_expired != pending_.end()) EmitUpTo(last_expired->first, ready);
  }

  // REALTIME: the earliest time at which Poll emits an instant (its first part's arrival plus the
  // wait), so that a caller can sleep until then instead of polling; none in LOCKSTEP or when no
  // instant with a part is pending. A later Add or set_wait_ns may bring it forward.
  std::optional<TimeNs> NextDeadline() const {
    if (options_.pacing != config::REALTIME) return std::nullopt;
    std::optional<TimeNs> next;
    for (const auto& [stamp, p] : pending_) {
      if (p.first_part_ns && (!next || *p.first_part_ns + options_.wait_ns < *next)) {
        next = *p.first_part_ns + options_.wait_ns;
      }
    }
    return next;
  }

  // REALTIME: a new wait for the instants pending and those to come (> 0; fusion's adapts it).
  void set_wait_ns(TimeNs wait_ns) {
    if (wait_ns <= 0) throw std::invalid_argument("StampJoiner::set_wait_ns: the wait must be > 0");
    options_.wait_ns = wait_ns;
  }
  TimeNs wait_ns() const { return options_.wait_ns; }

  size_t pending() const { return pending_.size(); }
  uint64_t complete() const { return complete_; }
  uint64_t incomplete() const { return incomplete_; }

 private:
  struct Pending {
    std::vector<std::optional<Part>> parts;
    std::vector<bool> expected;             // per source; every source until announced
    std::optional<TimeNs> first_part_ns;  // arrival of the first part (an announcement is none)
  };
  using Iterator = typename std::map<TimeNs, Pending>::iterator;

  // A new pending instant; the oldest goes on when the limit is reached. end() when the new one
  // is then older than every instant gone on.
  Iterator Begin(TimeNs stamp_ns, Ready* ready) {
    if (static_cast<int>(pending_.size()) >= options_.max_pending) {
      Emit(pending_.begin(), ready);
      if (stamp_ns <= last_emitted_) return pending_.end();
    }
    Pending p;
    p.parts.resize(options_.sources.size());
    p.expected.assign(options_.sources.size(), true);
    return pending_.emplace(stamp_ns, std::move(p)).first;
  }

  void EmitIfComplete(Iterator it, Ready* ready) {
    const Pending& p = it->second;
    for (size_t s = 0; s < p.parts.size(); ++s) {
      if (p.expected[s] && !p.parts[s]) return;
    }
    EmitUpTo(it->first, ready);
  }

  void EmitUpTo(TimeNs stamp_ns, Ready* ready) {
    while (!pending_.empty() && pending_.begin()->first <= stamp_ns) Emit(pending_.begin(), ready);
  }

  void Emit(Iterator it, Ready* ready) {
    Joined<Part> joined;
    joined.stamp_ns = it->first;
    joined.parts = std::move(it->second.parts);
    joined.first_part_ns = it->second.first_part_ns.value_or(0);
    for (size_t s = 0; s < joined.parts.size(); ++s) {
      if (it->second.expected[s] && !joined.parts[s]) joined.missing.push_back(static_cast<int>(s));
    }
    ++(joined.complete() ? complete_ : incomplete_);
    last_emitted_ = it->first;
    emitted_any_ = true;
    pending_.erase(it);
    ready->push_back(std::move(joined));
  }

  JoinOptions options_;
  std::map<std::string, int> index_;
  std::map<TimeNs, Pending> pending_;
  std::vector<TimeNs> last_stamp_;  // per source
  TimeNs last_emitted_ = 0;
  bool emitted_any_ = false;
  uint64_t complete_ = 0, incomplete_ = 0;
};

}  // namespace asparagus
