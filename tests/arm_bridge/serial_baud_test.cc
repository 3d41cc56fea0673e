// SetTtyBaudRate / GetTtyBaudRate (serial_baud.cc, declared in serial_port.h): any line rate,
// not only the termios table's, as the U2D2 needs for the servos' 1, 2, 3 and 4 Mbps.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include "services/arm_bridge/serial_port.h"

namespace msact::dxl {
namespace {

// A pseudo-terminal's two ends, closed on destruction.
struct Pty {
  Pty() {
    master = posix_openpt(O_RDWR | O_NOCTTY);
    if (master >= 0 && grantpt(master) == 0 && unlockpt(master) == 0) {
      slave = open(ptsname(master), O_RDWR | O_NOCTTY);
    }
  }
  ~Pty() {
    if (slave >= 0) close(slave);
    if (master >= 0) close(master);
  }
  int master = -1;
  int slave = -1;
};

TEST(SerialBaudTest, ALineRateOutsideTheTermiosTableIsSetAndReadBack) {
  Pty pty;
  ASSERT_GE(pty.slave, 0);
  for (const int baud : {1'000'000, 57'600, 3'000'000, 4'000'000, 123'456}) {
    ASSERT_TRUE(SetTtyBaudRate(pty.slave, baud)) << baud;
    int read_back = 0;
    ASSERT_TRUE(GetTtyBaudRate(pty.slave, &read_back));
    EXPECT_EQ(read_back, baud);
  }
}

TEST(SerialBaudTest, SomethingThatIsNotATerminalIsAFailureNotACrash) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  int baud = -1;
  EXPECT_FALSE(SetTtyBaudRate(fds[0], 1'000'000));
  EXPECT_FALSE(GetTtyBaudRate(fds[0], &baud));
  EXPECT_EQ(baud, -1);
  close(fds[0]);
  close(fds[1]);
  EXPECT_FALSE(SetTtyBaudRate(-1, 1'000'000));
}

}  // namespace
}  // namespace msact::dxl
