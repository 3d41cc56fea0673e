// One emulated X-series servo through its control table, without a bus: what the firmware
// refuses (EEPROM under torque, read-only items, out-of-range goals), what a reboot resets and
// how a goal is reached.
#include "services/arm_bridge/emulated_servo.h"

#include <gtest/gtest.h>

namespace msact::dxl {
namespace {

namespace a = address;

constexpr uint8_t kAccessError = static_cast<uint8_t>(StatusError::kAccessError);
constexpr uint8_t kLimitError = static_cast<uint8_t>(StatusError::kDataLimitError);

uint8_t WriteValue(EmulatedServo* servo, uint16_t address, uint32_t value, size_t size) {
  std::vector<uint8_t> bytes;
  AppendLe(&bytes, value, size);
  return servo->Write(address, bytes.data(), bytes.size());
}

EmulatedServoSpec Spec() {
  EmulatedServoSpec spec;
  spec.id = 4;
  spec.initial_position = 1000;
  spec.min_position_limit = 500;
  spec.max_position_limit = 3500;
  return spec;
}

TEST(EmulatedServoTest, TheControlTableRefusesWhatTheFirmwareRefuses) {
  EmulatedServo dut(Spec());
  EXPECT_EQ(dut.id(), 4);
  EXPECT_EQ(WriteValue(&dut, a::kPresentPosition, 10, 4), kAccessError) << "read-only";
  EXPECT_EQ(WriteValue(&dut, a::kOperatingMode, 3, 1), 0) << "EEPROM, torque off";
  ASSERT_EQ(WriteValue(&dut, a::kTorqueEnable, 1, 1), 0);
  EXPECT_EQ(WriteValue(&dut, a::kOperatingMode, 5, 1), kAccessError) << "EEPROM locked";
  EXPECT_EQ(dut.operating_mode(), OperatingMode::kPosition);
  EXPECT_EQ(WriteValue(&dut, a::kGoalPosition, 3600, 4), kLimitError) << "beyond the limit";
  EXPECT_EQ(dut.goal_position(), 1000) << "a refused write changes nothing";
  EXPECT_EQ(WriteValue(&dut, a::kGoalPosition, 2000, 4), 0);
  EXPECT_EQ(dut.goal_position(), 2000);
  std::vector<uint8_t> data;
  EXPECT_EQ(dut.Read(a::kGoalPosition, 4, &data), 0);
  EXPECT_EQ(ReadLe(data.data(), 4), 2000u);
}

TEST(EmulatedServoTest, AGoalIsReachedWithALagAndARebootClearsALatchedError) {
  EmulatedServo dut(Spec());
  ASSERT_EQ(WriteValue(&dut, a::kTorqueEnable, 1, 1), 0);
  ASSERT_EQ(WriteValue(&dut, a::kGoalPosition, 1400, 4), 0);
  dut.Step(EmulatedServo::kLagTimeConstantS);
  EXPECT_GT(dut.present_position(), 1000);
  EXPECT_LT(dut.present_position(), 1400) << "not there after one time constant";
  for (int i = 0; i < 100; ++i) dut.Step(0.01);
  EXPECT_NEAR(dut.present_position(), 1400, 2);
  const int32_t reached = dut.present_position();

  dut.LatchHardwareError(0x20);  // overload
  EXPECT_EQ(dut.hardware_error(), 0x20);
  EXPECT_FALSE(dut.torque_enabled()) << "the firmware's Shutdown";
  EXPECT_NE(dut.StatusErrorByte(0) & 0x80, 0) << "every status packet carries the alert bit";
  dut.Reboot();
  EXPECT_EQ(dut.hardware_error(), 0);
  EXPECT_EQ(dut.StatusErrorByte(0), 0);
  EXPECT_EQ(dut.present_position(), reached) << "a reboot resets RAM, not where the joint is";
}

}  // namespace
}  // namespace msact::dxl
