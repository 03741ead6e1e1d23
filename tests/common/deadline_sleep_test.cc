#include "common/deadline_sleep.h"

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace asparagus {
namespace {

using namespace std::chrono_literals;

// A thread that sleeps in DeadlineSleep::Until under `mutex`. The test sees it asleep by holding the
// mutex after `asleep` was set: the sleeper set it under the mutex and releases the mutex only
// inside its wait.
class Sleeper {
 public:
  Sleeper(std::mutex& mutex, DeadlineSleep& sleep, TimeNs deadline_ns) : mutex_(mutex), sleep_(sleep) {
    thread_ = std::thread([this, deadline_ns] {
      std::unique_lock<std::mutex> lock(mutex_);
      if (stop_) return;
      asleep_ = true;
      changed_.notify_all();
      woken_ = sleep_.Until(lock, deadline_ns);
      returned_ns_ = MonotonicNow();
      returned_ = true;
      changed_.notify_all();
    });
  }
  ~Sleeper() {
    {
      // A failed test must not wait for a far deadline.
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
      sleep_.WakeIfSooner(MonotonicNow());
    }
    thread_.join();
  }
  // With `lock` on the mutex: true once the sleeper is in its wait (within 10 s).
  bool WaitAsleep(std::unique_lock<std::mutex>& lock) { return changed_.wait_for(lock, 10s, [&] { return asleep_; }); }
  // With `lock` on the mutex: true once Until has returned (within 10 s).
  bool WaitReturned(std::unique_lock<std::mutex>& lock) {
    return changed_.wait_for(lock, 10s, [&] { return returned_; });
  }
  bool returned() const { return returned_; }
  bool woken() const { return woken_; }
  TimeNs returned_ns() const { return returned_ns_; }

 private:
  std::mutex& mutex_;
  DeadlineSleep& sleep_;
  std::condition_variable changed_;
  bool stop_ = false, asleep_ = false, returned_ = false, woken_ = false;
  TimeNs returned_ns_ = 0;
  std::thread thread_;
};

TEST(DeadlineSleepTest, AProducerThatBringsTheDeadlineForwardWakesTheSleeper) {
  std::mutex mutex;
  DeadlineSleep sleep;
  const TimeNs deadline = MonotonicNow() + 600 * kNsPerSecond;
  Sleeper sleeper(mutex, sleep, deadline);
  std::unique_lock<std::mutex> lock(mutex);
  ASSERT_TRUE(sleeper.WaitAsleep(lock));
  EXPECT_FALSE(sleeper.returned());
  EXPECT_TRUE(sleep.WakeIfSooner(deadline - kNsPerSecond));
  ASSERT_TRUE(sleeper.WaitReturned(lock));
  EXPECT_TRUE(sleeper.woken());
  // At once, not at the new due: the caller takes its next deadline itself.
  EXPECT_LT(sleeper.returned_ns(), deadline - kNsPerSecond);
}

TEST(DeadlineSleepTest, AProducerDueLaterOrNotAtAllDoesNotWakeTheSleeper) {
  std::mutex mutex;
  DeadlineSleep sleep;
  const TimeNs deadline = MonotonicNow() + 50'000'000;
  Sleeper sleeper(mutex, sleep, deadline);
  std::unique_lock<std::mutex> lock(mutex);
  ASSERT_TRUE(sleeper.WaitAsleep(lock));
  EXPECT_FALSE(sleep.WakeIfSooner(deadline + kNsPerSecond));
  EXPECT_FALSE(sleep.WakeIfSooner(deadline));  // due at the same time is not sooner
  EXPECT_FALSE(sleep.WakeIfSooner(std::nullopt));
  ASSERT_TRUE(sleeper.WaitReturned(lock));
  EXPECT_FALSE(sleeper.woken());
  EXPECT_GE(sleeper.returned_ns(), deadline);
}

TEST(DeadlineSleepTest, ReturnsAtItsDeadline) {
  std::mutex mutex;
  DeadlineSleep sleep;
  std::unique_lock<std::mutex> lock(mutex);
  const TimeNs deadline = MonotonicNow() + 20'000'000;
  EXPECT_FALSE(sleep.Until(lock, deadline));
  EXPECT_GE(MonotonicNow(), deadline);
  EXPECT_TRUE(lock.owns_lock());
  // A deadline already past: at once.
  const TimeNs past = MonotonicNow() - kNsPerSecond;
  EXPECT_FALSE(sleep.Until(lock, past));
}

TEST(DeadlineSleepTest, NothingToWakeWhenNothingSleeps) {
  DeadlineSleep sleep;
  EXPECT_FALSE(sleep.WakeIfSooner(MonotonicNow()));
  std::mutex mutex;
  std::unique_lock<std::mutex> lock(mutex);
  sleep.Until(lock, MonotonicNow());
  EXPECT_FALSE(sleep.WakeIfSooner(MonotonicNow()));  // the sleep is over
}

TEST(DeadlineSleepTest, ALockThatDoesNotHoldItsMutexIsRefused) {
  DeadlineSleep sleep;
  std::mutex mutex;
  std::unique_lock<std::mutex> lock(mutex, std::defer_lock);
  EXPECT_THROW(sleep.Until(lock, MonotonicNow() + kNsPerSecond), std::logic_error);
  EXPECT_FALSE(sleep.WakeIfSooner(MonotonicNow()));
}

}  // namespace
}  // namespace asparagus
