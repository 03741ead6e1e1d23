#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <future>

#include "common/worker.h"
#include "tests/support/test_support.h"

namespace asparagus {
namespace {

using namespace std::chrono_literals;

TEST(LatestJobWorkerTest, RunsPostedJobs) {
  LatestJobWorker worker;
  std::promise<int> done;
  worker.Post([&] { done.set_value(42); });
  auto f = done.get_future();
  ASSERT_EQ(f.wait_for(5s), std::future_status::ready);
  EXPECT_EQ(f.get(), 42);
}

TEST(LatestJobWorkerTest, NewerJobReplacesAWaitingOne) {
  LatestJobWorker worker;
  std::promise<void> started, release;
  auto release_future = release.get_future();
  worker.Post([&] {
    started.set_value();
    release_future.wait();
  });
  started.get_future().wait();
  std::atomic<int> ran{0};
  EXPECT_TRUE(worker.Post([&] { ran += 1; }));
  EXPECT_FALSE(worker.Post([&] { ran += 10; }));  // replaces the one that waits
  release.set_value();
  ASSERT_TRUE(testing::WaitUntil([&] { return !worker.Busy(); }, 5000ms));
  EXPECT_EQ(ran.load(), 10);
}

TEST(LatestJobWorkerTest, FailingJobDoesNotStopTheWorker) {
  LatestJobWorker worker;
  worker.Post([] { throw std::runtime_error("boom"); });
  std::promise<void> done;
  ASSERT_TRUE(testing::WaitUntil([&] { return !worker.Busy(); }, 5000ms));
  worker.Post([&] { done.set_value(); });
  EXPECT_EQ(done.get_future().wait_for(5s), std::future_status::ready);
}

}  // namespace
}  // namespace asparagus
