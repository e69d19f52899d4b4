// The CANopen stack: SDO expedited / segmented / abort / timeout / toggle, PDO and EMCY codecs,
// NMT and heartbeat frames, the CiA 402 power state machine.
#include <gtest/gtest.h>

#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "cdhd/device/can_bus.hpp"
#include "cdhd/device/canopen.hpp"

namespace cdhd::device::canopen {
namespace {

/// A small dictionary: u32 at 0x2000:1, a text at 0x2010 (any length), 0x1000 read only.
class TestOd final : public ObjectDictionary {
 public:
  std::map<std::uint32_t, std::vector<std::uint8_t>> values;
  TestOd() {
    values[0x10000000] = {0x92, 0x01, 0x02, 0x00};
    values[0x20000100] = {1, 2, 3, 4};
  }
  std::uint32_t read(std::uint16_t index, std::uint8_t sub, std::uint8_t* out, std::size_t cap,
                     std::size_t& len) noexcept override {
    const auto it = values.find((static_cast<std::uint32_t>(index) << 16) | (sub << 8));
    if (it == values.end()) return kAbortNoObject;
    len = it->second.size() < cap ? it->second.size() : cap;
    std::memcpy(out, it->second.data(), len);
    return 0;
  }
  std::uint32_t write(std::uint16_t index, std::uint8_t sub, const std::uint8_t* data,
                      std::size_t len) noexcept override {
    if (index == 0x1000) return kAbortReadOnly;
    values[(static_cast<std::uint32_t>(index) << 16) | (sub << 8)].assign(data, data + len);
    return 0;
  }
};

/// Client on one end of an in-process bus, the server answering on the other.
struct SdoRig {
  can::InProcessPair bus = can::make_in_process_pair(256);
  SdoClient client;
  SdoServer server;
  TestOd od;
  bool server_silent = false;
  int frames_to_server = 0;
  std::int64_t now = 1'000'000;

  SdoRig() {
    client.set_node(5);
    server.set_node(5);
  }
  /// Moves frames both ways until nothing is left.
  void pump() {
    for (int round = 0; round < 100; ++round) {
      bool any = false;
      can::CanFrame f;
      while (bus.b->receive(f)) {
        any = true;
        ++frames_to_server;
        can::CanFrame r;
        if (!server_silent && server.on_request(f, od, r)) (void)bus.b->send(r);
      }
      while (bus.a->receive(f)) {
        any = true;
        (void)client.on_frame(*bus.a, f, now);
      }
      if (!any) return;
    }
  }
};

TEST(Sdo, ExpeditedDownloadAndUpload) {
  SdoRig r;
  ASSERT_TRUE(r.client.download_u32(*r.bus.a, 0x2000, 1, 0xA1B2C3D4, 4, r.now, 50'000'000));
  EXPECT_TRUE(r.client.busy());
  EXPECT_FALSE(r.client.upload(*r.bus.a, 0x2000, 1, r.now, 1));  // one transfer at a time
  r.pump();
  ASSERT_EQ(r.client.state(), SdoClient::State::kDone);
  EXPECT_EQ(r.od.values[0x20000100], (std::vector<std::uint8_t>{0xD4, 0xC3, 0xB2, 0xA1}));
  ASSERT_TRUE(r.client.upload(*r.bus.a, 0x2000, 1, r.now, 50'000'000));
  r.pump();
  ASSERT_EQ(r.client.state(), SdoClient::State::kDone);
  EXPECT_EQ(r.client.size(), 4u);
  EXPECT_EQ(r.client.value_u32(), 0xA1B2C3D4u);
  // Two bytes: the size bits say so.
  ASSERT_TRUE(r.client.download_u32(*r.bus.a, 0x2000, 2, 0x1234, 2, r.now, 50'000'000));
  r.pump();
  EXPECT_EQ(r.od.values[0x20000200], (std::vector<std::uint8_t>{0x34, 0x12}));
}

TEST(Sdo, SegmentedTransfersBothWaysForEveryLength) {
  for (std::size_t len = 5; len <= kSdoMaxBytes; len += 3) {
    SCOPED_TRACE(len);
    SdoRig r;
    std::vector<std::uint8_t> text(len);
    for (std::size_t i = 0; i < len; ++i) text[i] = static_cast<std::uint8_t>('a' + i % 26);
    ASSERT_TRUE(r.client.download(*r.bus.a, 0x2010, 0, text.data(), len, r.now, 50'000'000));
    r.pump();
    ASSERT_EQ(r.client.state(), SdoClient::State::kDone) << r.client.error_text();
    EXPECT_EQ(r.od.values[0x20100000], text);
    // initiate + ceil(len / 7) segments reached the server
    EXPECT_EQ(r.frames_to_server, 1 + static_cast<int>((len + 6) / 7));
    ASSERT_TRUE(r.client.upload(*r.bus.a, 0x2010, 0, r.now, 50'000'000));
    r.pump();
    ASSERT_EQ(r.client.state(), SdoClient::State::kDone) << r.client.error_text();
    ASSERT_EQ(r.client.size(), len);
    EXPECT_EQ(std::memcmp(r.client.data(), text.data(), len), 0);
  }
  SdoRig r;
  std::vector<std::uint8_t> too_long(kSdoMaxBytes + 1, 1);
  EXPECT_FALSE(r.client.download(*r.bus.a, 0x2010, 0, too_long.data(), too_long.size(), 0, 1));
}

TEST(Sdo, AbortCodesAreReportedByNumberAndName) {
  SdoRig r;
  ASSERT_TRUE(r.client.upload(*r.bus.a, 0x3000, 0, r.now, 50'000'000));
  r.pump();
  ASSERT_EQ(r.client.state(), SdoClient::State::kFailed);
  EXPECT_EQ(r.client.error(), SdoClient::Error::kAbort);
  EXPECT_EQ(r.client.abort_code(), kAbortNoObject);
  EXPECT_STREQ(r.client.error_text(), "object does not exist in the object dictionary");
  ASSERT_TRUE(r.client.download_u32(*r.bus.a, 0x1000, 0, 1, 4, r.now, 50'000'000));
  r.pump();
  EXPECT_EQ(r.client.abort_code(), kAbortReadOnly);
  EXPECT_STREQ(sdo_abort_name(kAbortReadOnly), "attempt to write a read only object");
  EXPECT_STREQ(sdo_abort_name(kAbortNotMappable), "object cannot be mapped to the PDO");
  EXPECT_STREQ(sdo_abort_name(0x12345678), "unknown abort code");
}

TEST(Sdo, ATransferWithoutAnswerTimesOutAndAbortsTowardsTheServer) {
  SdoRig r;
  r.server_silent = true;
  ASSERT_TRUE(r.client.upload(*r.bus.a, 0x2000, 1, r.now, 10'000'000));
  r.pump();
  r.client.poll(*r.bus.a, r.now + 10'000'000);  // at the deadline: still waiting
  EXPECT_TRUE(r.client.busy());
  r.client.poll(*r.bus.a, r.now + 10'000'001);
  ASSERT_EQ(r.client.state(), SdoClient::State::kFailed);
  EXPECT_EQ(r.client.error(), SdoClient::Error::kTimeout);
  EXPECT_EQ(r.frames_to_server, 1);  // the upload request (unanswered)
  can::CanFrame f;
  ASSERT_TRUE(r.bus.b->receive(f));  // then the abort
  EXPECT_EQ(f.data[0], 0x80);
  EXPECT_EQ(f.data[4] | (f.data[5] << 8) | (f.data[6] << 16) | (f.data[7] << 24),
            static_cast<int>(kAbortTimeout));
}

TEST(Sdo, AWrongToggleBitAbortsTheTransfer) {
  SdoRig r;
  std::vector<std::uint8_t> text(20, 'x');
  ASSERT_TRUE(r.client.download(*r.bus.a, 0x2010, 0, text.data(), text.size(), r.now, 50'000'000));
  can::CanFrame req;
  ASSERT_TRUE(r.bus.b->receive(req));
  can::CanFrame resp;
  ASSERT_TRUE(r.server.on_request(req, r.od, resp));
  (void)r.client.on_frame(*r.bus.a, resp, r.now);  // initiate ok: first segment sent
  ASSERT_TRUE(r.bus.b->receive(req));
  std::uint8_t bad[8] = {0x30};  // segment response with toggle 1 (expected 0)
  (void)r.client.on_frame(*r.bus.a, can::make_frame(0x585, bad, 8), r.now);
  EXPECT_EQ(r.client.state(), SdoClient::State::kFailed);
  EXPECT_EQ(r.client.abort_code(), kAbortToggle);
}

TEST(Sdo, FramesOfOtherNodesAndMalformedAnswersAreHandled) {
  SdoRig r;
  ASSERT_TRUE(r.client.upload(*r.bus.a, 0x2000, 1, r.now, 50'000'000));
  std::uint8_t d[8] = {0x43};
  EXPECT_FALSE(r.client.on_frame(*r.bus.a, can::make_frame(0x586, d, 8), r.now));  // node 6
  EXPECT_TRUE(r.client.busy());
  EXPECT_TRUE(r.client.on_frame(*r.bus.a, can::make_frame(0x585, d, 3), r.now));  // DLC 3
  EXPECT_EQ(r.client.state(), SdoClient::State::kFailed);
  EXPECT_EQ(r.client.error(), SdoClient::Error::kProtocol);
}

TEST(Pdo, TpdoAndRpdoLayoutsRoundTripAndWrongLengthsAreRefused) {
  const Tpdo1 t{-123456, -321, 0x0237};
  const can::CanFrame f = encode_tpdo1(0x181, t);
  EXPECT_EQ(f.len, 8);
  Tpdo1 u;
  ASSERT_TRUE(decode_tpdo1(f, u));
  EXPECT_EQ(u.position, t.position);
  EXPECT_EQ(u.torque, t.torque);
  EXPECT_EQ(u.statusword, t.statusword);
  // Little endian, position first (the mapping order 0x6064, 0x6077, 0x6041).
  EXPECT_EQ(f.data[0], static_cast<std::uint8_t>(-123456 & 0xFF));
  EXPECT_EQ(f.data[6], 0x37);
  can::CanFrame short_f = f;
  short_f.len = 7;
  EXPECT_FALSE(decode_tpdo1(short_f, u));
  const Rpdo1 r{-800, 0x000F};
  const can::CanFrame g = encode_rpdo1(0x201, r);
  EXPECT_EQ(g.len, 4);
  Rpdo1 s;
  ASSERT_TRUE(decode_rpdo1(g, s));
  EXPECT_EQ(s.target_torque, -800);
  EXPECT_EQ(s.controlword, 0x000F);
  EXPECT_EQ(map_entry(0x6064, 0, 32), 0x60640020u);
  EXPECT_EQ(kTpdo1Mapping[2], 0x60410010u);
}

TEST(Nmt, FramesAndHeartbeats) {
  const can::CanFrame n = nmt_frame(NmtCommand::kStart, 0);
  EXPECT_EQ(n.cob(), 0u);
  EXPECT_EQ(n.len, 2);
  EXPECT_EQ(n.data[0], 1);
  EXPECT_EQ(sync_frame().cob(), 0x80u);
  EXPECT_EQ(sync_frame().len, 0);
  const can::CanFrame h = heartbeat_frame(100, NmtState::kOperational);
  EXPECT_EQ(h.cob(), 0x700u + 100);
  EXPECT_EQ(decode_heartbeat(h), NmtState::kOperational);
  can::CanFrame bad = h;
  bad.len = 2;
  EXPECT_EQ(decode_heartbeat(bad), NmtState::kUnknown);
  bad = h;
  bad.data[0] = 0x33;
  EXPECT_EQ(decode_heartbeat(bad), NmtState::kUnknown);
}

TEST(Emcy, DecodesCodeRegisterAndName) {
  Emcy e;
  e.code = 0x2310;
  e.error_register = 0x03;
  e.vendor[4] = 9;
  const can::CanFrame f = emcy_frame(3, e);
  EXPECT_EQ(f.cob(), 0x83u);
  Emcy d;
  ASSERT_TRUE(decode_emcy(f, d));
  EXPECT_EQ(d.code, 0x2310);
  EXPECT_EQ(d.error_register, 0x03);
  EXPECT_EQ(d.vendor[4], 9);
  EXPECT_STREQ(emcy_code_name(0x2310), "continuous over current");
  EXPECT_STREQ(emcy_code_name(0x8130), "heartbeat / life guard error");
  EXPECT_STREQ(emcy_code_name(0x4201), "temperature");
  can::CanFrame s = f;
  s.len = 4;
  EXPECT_FALSE(decode_emcy(s, d));
}

namespace c402 = cia402;

TEST(Cia402, StatuswordsDecodeToTheirStates) {
  using S = c402::State;
  for (S s : {S::kNotReadyToSwitchOn, S::kSwitchOnDisabled, S::kReadyToSwitchOn, S::kSwitchedOn,
              S::kOperationEnabled, S::kQuickStopActive, S::kFaultReactionActive, S::kFault}) {
    EXPECT_EQ(c402::decode(c402::statusword(s)), s) << c402::to_string(s);
    // Bits the table ignores (warning 7, remote 9, target reached 10) change nothing.
    EXPECT_EQ(c402::decode(c402::statusword(s) | 0x0480), s) << c402::to_string(s);
  }
  // The CiA 402 examples: 0x0250 switch on disabled, 0x0231 ready, 0x0233 switched on,
  // 0x0237 operation enabled, 0x0217 quick stop active, 0x0218 fault.
  EXPECT_EQ(c402::decode(0x0250), S::kSwitchOnDisabled);
  EXPECT_EQ(c402::decode(0x0231), S::kReadyToSwitchOn);
  EXPECT_EQ(c402::decode(0x0233), S::kSwitchedOn);
  EXPECT_EQ(c402::decode(0x0237), S::kOperationEnabled);
  EXPECT_EQ(c402::decode(0x0217), S::kQuickStopActive);
  EXPECT_EQ(c402::decode(0x0218), S::kFault);
}

TEST(Cia402, TheStepsReachOperationEnabledInThreeTransitions) {
  using S = c402::State;
  S s = S::kSwitchOnDisabled;
  std::uint16_t prev = 0;
  int steps = 0;
  while (s != S::kOperationEnabled && steps < 10) {
    const std::uint16_t cw = c402::step_to_enabled(s);
    s = c402::apply_controlword(s, cw, prev);
    prev = cw;
    ++steps;
  }
  EXPECT_EQ(s, S::kOperationEnabled);
  EXPECT_EQ(steps, 3);  // shutdown, switch on, enable operation
  EXPECT_EQ(c402::step_to_enabled(S::kOperationEnabled), c402::kCwEnableOperation);
}

TEST(Cia402, QuickStopFaultResetAndDisable) {
  using S = c402::State;
  EXPECT_EQ(c402::apply_controlword(S::kOperationEnabled, c402::kCwQuickStop, 0x0F),
            S::kQuickStopActive);
  EXPECT_EQ(c402::apply_controlword(S::kQuickStopActive, c402::kCwDisableVoltage, 0x02),
            S::kSwitchOnDisabled);
  EXPECT_EQ(c402::apply_controlword(S::kOperationEnabled, c402::kCwShutdown, 0x0F),
            S::kReadyToSwitchOn);
  EXPECT_EQ(c402::apply_controlword(S::kOperationEnabled, c402::kCwDisableVoltage, 0x0F),
            S::kSwitchOnDisabled);
  // Fault reset acts on the rising edge only.
  EXPECT_EQ(c402::apply_controlword(S::kFault, c402::kCwFaultReset, 0x00), S::kSwitchOnDisabled);
  EXPECT_EQ(c402::apply_controlword(S::kFault, c402::kCwFaultReset, 0x80), S::kFault);
  EXPECT_EQ(c402::apply_controlword(S::kFault, c402::kCwEnableOperation, 0x00), S::kFault);
  // No skipping from switch on disabled straight to operation enabled.
  EXPECT_EQ(c402::apply_controlword(S::kSwitchOnDisabled, c402::kCwEnableOperation, 0),
            S::kSwitchOnDisabled);
}

}  // namespace
}  // namespace cdhd::device::canopen
