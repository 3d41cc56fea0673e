#include "services/common/episode_write_lock.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>

#include "tests/common/test_support.h"

namespace msact {
namespace {

TEST(EpisodeWriteLockTest, IsHeldWhileTheLockLivesInThisProcess) {
  testing::ScopedTempDir dir("msact_write_lock");
  const std::string path = (dir.path() / "episode_0.hdf5.partial").string();
  std::ofstream(path) << "data";
  EXPECT_FALSE(EpisodeWriteLock::IsHeld(path));
  {
    EpisodeWriteLock lock(path);
    ASSERT_TRUE(lock.held());
    EXPECT_TRUE(EpisodeWriteLock::IsHeld(path));
    // Another descriptor of the same file opened and closed here does not release it.
    { std::ifstream(path).get(); }
    EXPECT_TRUE(EpisodeWriteLock::IsHeld(path));
  }
  EXPECT_FALSE(EpisodeWriteLock::IsHeld(path));
  EXPECT_FALSE(EpisodeWriteLock::IsHeld((dir.path() / "absent").string()));
  EXPECT_FALSE(EpisodeWriteLock((dir.path() / "absent").string()).held());
}

// A writer that dies (SIGKILL: no destructor runs) leaves no lock behind: its partial is then
// one for repair.
TEST(EpisodeWriteLockTest, AnotherProcessSeesTheLockUntilItsHolderDies) {
  testing::ScopedTempDir dir("msact_write_lock_child");
  const std::string path = (dir.path() / "episode_0.hdf5.partial").string();
  std::ofstream(path) << "data";
  int ready[2];
  ASSERT_EQ(pipe(ready), 0);
  const pid_t child = fork();
  if (child == 0) {
    EpisodeWriteLock lock(path);
    const char held = lock.held() ? 'y' : 'n';
    if (write(ready[1], &held, 1) != 1) _exit(1);
    pause();
    _exit(0);
  }
  char held = 0;
  ASSERT_EQ(read(ready[0], &held, 1), 1);
  EXPECT_EQ(held, 'y');
  EXPECT_TRUE(EpisodeWriteLock::IsHeld(path));
  kill(child, SIGKILL);
  waitpid(child, nullptr, 0);
  EXPECT_FALSE(EpisodeWriteLock::IsHeld(path));
  close(ready[0]);
  close(ready[1]);
}

}  // namespace
}  // namespace msact
