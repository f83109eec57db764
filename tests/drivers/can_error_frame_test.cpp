// Where a received frame goes (route_rx), and error frames: their classes
// and controller states, as linux/can/error.h defines the bits.
#include <gtest/gtest.h>

#include <cstdint>

#if __has_include(<linux/can/error.h>)
#include <linux/can.h>
#include <linux/can/error.h>
#define TANK_HAVE_LINUX_CAN_ERROR_H 1
#endif

#include "can_test_support.hpp"
#include "tank/drivers/can_protocol.hpp"

namespace {

using namespace tank::drivers::can;
using namespace tank::drivers::can::test;

// -------------------------------------------------------------------------------------
// Routing and error frames
// -------------------------------------------------------------------------------------

TEST(CanRoute, ErrorFramesPumpStatusAndEverythingElseGoWhereDocumented) {
  CanFrame e;
  e.error = true;
  e.id = kDefaultCanIds.pump_status;  // class bits that happen to equal the ID: still an error frame
  EXPECT_EQ(route_rx(e), RxRoute::error_frame);
  EXPECT_EQ(route_rx(encode(PumpStatusData{1, 0}, 0)), RxRoute::pump_status);
  CanFrame ext = encode(PumpStatusData{1, 0}, 0);
  ext.extended = true;
  EXPECT_EQ(route_rx(ext), RxRoute::pump_status);
  EXPECT_EQ(route_rx(level_frame()), RxRoute::level_sensor);
  EXPECT_EQ(route_rx(encode(PumpCommandData{}, 0)), RxRoute::level_sensor);  // a foreign pump command
  EXPECT_EQ(route_rx(encode(LevelSensorData{}, 0, 0x123)), RxRoute::level_sensor);
  const CanIds ids{0x100, 0x200, 0x300};
  EXPECT_EQ(route_rx(encode(PumpStatusData{}, 0, 0x300), ids), RxRoute::pump_status);
  EXPECT_EQ(route_rx(encode(PumpStatusData{}, 0), ids), RxRoute::level_sensor);
}

CanFrame error_frame(std::uint32_t classes, std::uint8_t ctrl = 0) {
  CanFrame f;
  f.error = true;
  f.id = classes;
  f.dlc = 8;
  f.data[1] = ctrl;
  return f;
}

TEST(CanErrorFrame, BusOffIsClassified) {
  const ErrorFrameInfo e = classify_error_frame(error_frame(err::kBusOff));
  EXPECT_TRUE(e.is_error_frame);
  EXPECT_TRUE(e.bus_off);
  EXPECT_EQ(e.state, BusState::bus_off);
  EXPECT_FALSE(e.controller);
  // Bus-off wins over passive bits reported in the same frame.
  EXPECT_EQ(classify_error_frame(error_frame(err::kBusOff | err::kController, err::kCtrlTxPassive)).state,
            BusState::bus_off);
}

TEST(CanErrorFrame, ControllerRxOrTxPassiveIsErrorPassive) {
  const ErrorFrameInfo rx = classify_error_frame(error_frame(err::kController, err::kCtrlRxPassive));
  EXPECT_TRUE(rx.controller);
  EXPECT_TRUE(rx.rx_passive);
  EXPECT_FALSE(rx.tx_passive);
  EXPECT_EQ(rx.state, BusState::error_passive);
  const ErrorFrameInfo tx = classify_error_frame(error_frame(err::kController, err::kCtrlTxPassive));
  EXPECT_TRUE(tx.tx_passive);
  EXPECT_FALSE(tx.rx_passive);
  EXPECT_EQ(tx.state, BusState::error_passive);
  // Controller bits in data[1] mean nothing without the controller class.
  const ErrorFrameInfo none = classify_error_frame(error_frame(err::kProtocol, err::kCtrlTxPassive));
  EXPECT_FALSE(none.tx_passive);
  EXPECT_EQ(none.state, BusState::unknown);
}

TEST(CanErrorFrame, WarningOverflowAndOtherClassesAreReported) {
  const ErrorFrameInfo w =
      classify_error_frame(error_frame(err::kController, err::kCtrlRxWarning | err::kCtrlRxOverflow));
  EXPECT_TRUE(w.rx_warning);
  EXPECT_TRUE(w.rx_overflow);
  EXPECT_FALSE(w.tx_overflow);
  EXPECT_EQ(w.state, BusState::error_warning);
  CanFrame p = error_frame(err::kProtocol | err::kNoAck | err::kBusError | err::kTxTimeout | err::kLostArbitration |
                           err::kTransceiver | err::kErrorCounters);
  p.data[2] = 0x04;
  p.data[3] = 0x0F;
  p.data[6] = 130;
  p.data[7] = 7;
  const ErrorFrameInfo e = classify_error_frame(p);
  EXPECT_TRUE(e.protocol_violation && e.no_ack && e.bus_error && e.tx_timeout && e.lost_arbitration && e.transceiver &&
              e.has_error_counters);
  EXPECT_EQ(e.protocol_type, 0x04);
  EXPECT_EQ(e.protocol_location, 0x0F);
  EXPECT_EQ(e.tx_error_count, 130);
  EXPECT_EQ(e.rx_error_count, 7);
  EXPECT_EQ(e.state, BusState::unknown);
}

TEST(CanErrorFrame, RestartedOrBackToActiveIsErrorActive) {
  const ErrorFrameInfo r = classify_error_frame(error_frame(err::kRestarted));
  EXPECT_TRUE(r.restarted);
  EXPECT_EQ(r.state, BusState::error_active);
  const ErrorFrameInfo a = classify_error_frame(error_frame(err::kController, err::kCtrlActive));
  EXPECT_TRUE(a.back_to_active);
  EXPECT_EQ(a.state, BusState::error_active);
  EXPECT_STREQ(to_string(BusState::bus_off), "bus_off");
}

TEST(CanErrorFrame, DataFrameIsNotAnErrorFrame) {
  const ErrorFrameInfo e = classify_error_frame(level_frame());
  EXPECT_FALSE(e.is_error_frame);
  EXPECT_EQ(e.state, BusState::unknown);
  EXPECT_FALSE(e.bus_off);
}

TEST(CanErrorFrame, ErrorFrameIsRejectedByTheReceiverAndLeavesTheSequenceAlone) {
  LevelSensorReceiver rx(kDefaultCanIds.level_sensor, kTimeout);
  rx.reset(0);
  ASSERT_EQ(rx.receive(level_frame(1, true, 5), 0).status, RxStatus::accepted);
  CanFrame e = error_frame(err::kController, err::kCtrlRxPassive);
  e.data = level_frame(1, true, 6).data;  // even a valid-looking payload
  EXPECT_EQ(rx.receive(e, kMs).status, RxStatus::error_frame);
  EXPECT_EQ(rx.counters().error_frames, 1U);
  const auto r = rx.receive(level_frame(2, true, 6), 2 * kMs);
  EXPECT_EQ(r.status, RxStatus::accepted);
  EXPECT_EQ(r.skipped, 0);
}

#ifdef TANK_HAVE_LINUX_CAN_ERROR_H
TEST(CanErrorFrame, BitMeaningsMatchLinuxCanErrorH) {
  static_assert(err::kTxTimeout == CAN_ERR_TX_TIMEOUT);
  static_assert(err::kLostArbitration == CAN_ERR_LOSTARB);
  static_assert(err::kController == CAN_ERR_CRTL);
  static_assert(err::kProtocol == CAN_ERR_PROT);
  static_assert(err::kTransceiver == CAN_ERR_TRX);
  static_assert(err::kNoAck == CAN_ERR_ACK);
  static_assert(err::kBusOff == CAN_ERR_BUSOFF);
  static_assert(err::kBusError == CAN_ERR_BUSERROR);
  static_assert(err::kRestarted == CAN_ERR_RESTARTED);
  static_assert(err::kCtrlRxOverflow == CAN_ERR_CRTL_RX_OVERFLOW);
  static_assert(err::kCtrlTxOverflow == CAN_ERR_CRTL_TX_OVERFLOW);
  static_assert(err::kCtrlRxWarning == CAN_ERR_CRTL_RX_WARNING);
  static_assert(err::kCtrlTxWarning == CAN_ERR_CRTL_TX_WARNING);
  static_assert(err::kCtrlRxPassive == CAN_ERR_CRTL_RX_PASSIVE);
  static_assert(err::kCtrlTxPassive == CAN_ERR_CRTL_TX_PASSIVE);
  static_assert(err::kCtrlActive == CAN_ERR_CRTL_ACTIVE);
  static_assert(kStandardIdMax == CAN_SFF_MASK);
#ifdef CAN_ERR_CNT
  static_assert(err::kErrorCounters == CAN_ERR_CNT);
#endif
  SUCCEED();
}
#endif

}  // namespace
