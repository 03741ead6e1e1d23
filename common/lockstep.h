// Lockstep pacing (deploy/README.md, "Pacing"): the trigger source fires trigger k only once every
// process has finished trigger k-1 and holds what trigger k needs, so a run gives the same outputs
// whatever else the machine does. This is the trigger source's bookkeeping of the processes'
// progress (rt/asparagus/progress) and of the calibrations (rt/asparagus/calibration). Pure: the
// trigger source feeds it what it receives and asks it before each step.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "common/time.h"

namespace asparagus {

// What a process reports on rt/asparagus/progress (Progress.idl).
struct NodeProgress {
  TimeNs stamp_ns = 0;  // the last trigger instant finished; 0: none yet
  uint32_t calibration_version = 0;  // the newest calibration held ready
  uint64_t inputs = 0;   // messages consumed (calib_node: camera feature messages)
  uint64_t outputs = 0;  // messages of its main output published
};

struct LockstepOptions {
  // Finish every trigger: the camera nodes, fusion_node, tracker_node.
  std::vector<std::string> instant_nodes;
  // Use the calibration: each must hold a calibration before the frames it applies to.
  std::vector<std::string> calibration_users;
  // Send calib_node's features (their outputs), and the process that consumes them (its inputs;
  // empty: none).
  std::vector<std::string> feature_senders;
  std::string feature_receiver;
  // The process that publishes calibrations (its calibration_version: the newest it published;
  // empty: none).
  std::string calibrator;
  // Publishes odometry up to each announced trigger before the cameras fire (empty: none).
  std::string odometry_node;
  // Need only be up before trigger 0 (a monitor, a recorder).
  std::vector<std::string> ready_nodes;
};

class LockstepGate {
 public:
  explicit LockstepGate(LockstepOptions options);

  // A feature sender whose `outputs` goes down has restarted (a new process counts from 0): what
  // its earlier lives sent is still to be consumed, so it counts on.
  void OnProgress(const std::string& node, const NodeProgress& progress);
  void OnCalibration(uint32_t version, TimeNs apply_from_ns);

  // Every process has reported (it is up, its inputs' writers matched): trigger 0 may come.
  bool Ready() const;
  // Every process has finished the trigger stamped `stamp_ns`, the feature receiver has consumed
  // every feature message sent, and the newest calibration published has been seen here: the
  // next trigger may be announced.
  bool Finished(TimeNs stamp_ns) const;
  // The announced trigger stamped `stamp_ns` may fire: the odometry is published up to it and every
  // calibration that applies to it is held by every calibration user.
  bool MayFire(TimeNs stamp_ns) const;
  // What Ready / Finished / MayFire still wait for, one clause per process (for a stall's message).
  std::string Waiting(TimeNs stamp_ns) const;
  // The clauses of Finished and of MayFire alone.
  std::string WaitingToFinish(TimeNs stamp_ns) const;
  std::string WaitingToFire(TimeNs stamp_ns) const;

 private:
  const NodeProgress* Find(const std::string& node) const;
  std::vector<std::string> Unready() const;
  std::vector<std::string> Unfinished(TimeNs stamp_ns) const;
  std::vector<std::string> Unfired(TimeNs stamp_ns) const;

  LockstepOptions options_;
  std::map<std::string, NodeProgress> progress_;
  std::map<std::string, uint64_t> earlier_outputs_;  // feature senders: sent by earlier lives
  std::map<uint32_t, TimeNs> calibrations_;  // version -> apply_from
};

// Lockstep, in a calibration user (a camera node): may the frame in hand be processed? The trigger
// source fires a trigger only once every user holds its calibration, but a user restarted after a
// crash gets the trigger released before it started, and starts from the nominal calibration. So
// a frame waits until the calibrator has been heard and its published version is held.
class CalibrationFollower {
 public:
  explicit CalibrationFollower(std::string calibrator) : calibrator_(std::move(calibrator)) {}

  // The calibrator's progress: its calibration_version is the newest it published.
  void OnCalibratorProgress(uint32_t published_version);
  // A calibration is held (its warp built).
  void OnHeld(uint32_t version);

  bool MayProcess() const { return heard_ && held_ >= published_; }
  // What MayProcess waits for ("" when nothing).
  std::string Waiting() const;

 private:
  std::string calibrator_;
  bool heard_ = false;
  uint32_t published_ = 0, held_ = 0;
};

}  // namespace asparagus
