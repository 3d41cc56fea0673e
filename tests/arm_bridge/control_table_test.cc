#include "services/arm_bridge/control_table.h"

#include <gtest/gtest.h>

namespace msact::dxl {
namespace {

TEST(ControlTableTest, TheStateBlockIsPresentCurrentVelocityAndPositionInOneRead) {
  EXPECT_EQ(kStateBlockAddress, address::kPresentCurrent);
  EXPECT_EQ(address::kPresentVelocity, address::kPresentCurrent + 2);
  EXPECT_EQ(address::kPresentPosition, address::kPresentVelocity + 4);
  EXPECT_EQ(kStateBlockAddress + kStateBlockSize, address::kPresentPosition + 4);
  EXPECT_LT(address::kPresentTemperature, address::kEnd);
}

TEST(ControlTableTest, OperatingModesReadByTheirInterbotixNames) {
  for (const OperatingMode mode : {OperatingMode::kCurrent, OperatingMode::kVelocity,
                                   OperatingMode::kPosition, OperatingMode::kExtendedPosition,
                                   OperatingMode::kCurrentBasedPosition, OperatingMode::kPwm}) {
    EXPECT_EQ(ParseOperatingMode(OperatingModeName(mode)), mode);
  }
  EXPECT_EQ(ParseOperatingMode("current_based_position"), OperatingMode::kCurrentBasedPosition);
  EXPECT_EQ(static_cast<int>(*ParseOperatingMode("pwm")), 16);
  EXPECT_FALSE(ParseOperatingMode("Position").has_value());
  EXPECT_FALSE(ParseOperatingMode("").has_value());
}

TEST(ControlTableTest, BaudRatesMapToTheirRegisterValuesBothWays) {
  EXPECT_EQ(BaudRateRegister(57'600), 1);
  EXPECT_EQ(BaudRateRegister(1'000'000), 3);
  EXPECT_EQ(BaudRateRegister(4'000'000), 6);
  EXPECT_FALSE(BaudRateRegister(1'000'001).has_value());
  for (uint8_t value = 0; value < 8; ++value) {
    EXPECT_EQ(BaudRateRegister(BaudRateFromRegister(value)), value);
  }
  EXPECT_EQ(BaudRateFromRegister(8), 0);  // not a rate: what a corrupt register reads as
  EXPECT_EQ(BaudRateFromRegister(255), 0);
}

TEST(ControlTableTest, AlohasServoModelsAreFoundByNameAndModelNumber) {
  const std::optional<ServoModel> xm540 = FindServoModel("XM540-W270");
  ASSERT_TRUE(xm540.has_value());
  EXPECT_EQ(xm540->model_number, 1120);
  EXPECT_TRUE(xm540->has_current);
  EXPECT_GT(xm540->torque_constant_nm_per_a, 0);
  const std::optional<ServoModel> xl430 = FindServoModel(uint16_t{1060});
  ASSERT_TRUE(xl430.has_value());
  EXPECT_EQ(xl430->name, "XL430-W250");
  EXPECT_FALSE(xl430->has_current);  // no current sensing: no current-based modes
  EXPECT_EQ(FindServoModel(uint16_t{1020})->name, "XM430-W350");
  EXPECT_FALSE(FindServoModel("MX-28").has_value());
  EXPECT_FALSE(FindServoModel(uint16_t{30}).has_value());
}

TEST(ControlTableTest, HardwareErrorsReadAsSentences) {
  EXPECT_EQ(DescribeHardwareError(0), "no hardware error");
  const std::string both =
      DescribeHardwareError(hardware_error::kOverload | hardware_error::kOverheating);
  EXPECT_NE(both.find("overload"), std::string::npos);
  EXPECT_NE(both.find("overheating"), std::string::npos);
  EXPECT_NE(DescribeHardwareError(0x40).find("unknown"), std::string::npos);
}

TEST(ControlTableTest, RawUnitsConvertAsTheManualStates) {
  EXPECT_NEAR(kRadPerTick * kTicksPerRevolution, 2 * 3.14159265358979323846, 1e-12);
  EXPECT_NEAR(kRadPerSecPerVelocityUnit, 0.229 * 2 * 3.14159265358979323846 / 60, 1e-12);
}

}  // namespace
}  // namespace msact::dxl
