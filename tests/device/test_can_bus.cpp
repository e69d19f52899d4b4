// CAN bus layer: the datagram format (round trip, every malformed kind, fuzzed input counted and
// never crashing), the UDP and in-process buses, the candump log, SocketCAN where AF_CAN works.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cdhd/common/clock.hpp"
#include "cdhd/common/errors.hpp"
#include "cdhd/device/can_bus.hpp"
#include "error_subject.hpp"

namespace cdhd::device::can {
namespace {

CanFrame frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  std::vector<std::uint8_t> b(bytes);
  return make_frame(id, b.data(), b.size());
}

TEST(CanFrame, ValidityFollowsTheClassicCanRules) {
  EXPECT_TRUE(frame_valid(frame(0x7FF, {1, 2, 3})));
  CanFrame f = frame(0x800, {});
  EXPECT_FALSE(frame_valid(f));  // a standard id has 11 bits
  f.id = 0x800 | kEffFlag;
  EXPECT_TRUE(frame_valid(f));
  f = frame(0x123, {});
  f.len = 9;
  EXPECT_FALSE(frame_valid(f));
}

TEST(CanDatagram, RoundTripKeepsEveryFieldAndTheHeader) {
  std::vector<CanFrame> in;
  for (int i = 0; i < 5; ++i) {
    CanFrame f = frame(0x180 + i, {});
    f.len = static_cast<std::uint8_t>(i + 3);
    for (int k = 0; k < 8; ++k) f.data[k] = static_cast<std::uint8_t>(17 * i + k);
    in.push_back(f);
  }
  in[4].id = 0x1ABCDE | kEffFlag;
  std::uint8_t buf[kMaxDatagramBytes];
  const std::size_t n =
      encode_datagram(in.data(), in.size(), 0xDEADBEEF, 123456789012345, buf, sizeof(buf));
  ASSERT_EQ(n, kDatagramHeaderBytes + 5 * kDatagramFrameBytes);
  EXPECT_EQ(std::memcmp(buf, "CDCN", 4), 0);
  DatagramHeader h;
  CanFrame out[kMaxFramesPerDatagram];
  std::size_t valid = 0;
  std::size_t bad = 0;
  ASSERT_EQ(decode_datagram(buf, n, h, out, valid, bad), DatagramError::kOk);
  EXPECT_EQ(h.version, kDatagramVersion);
  EXPECT_EQ(h.seq, 0xDEADBEEFu);
  EXPECT_EQ(h.sender_stamp_ns, 123456789012345);
  ASSERT_EQ(valid, 5u);
  EXPECT_EQ(bad, 0u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(out[i].id, in[i].id);
    EXPECT_EQ(out[i].len, in[i].len);
    EXPECT_EQ(std::memcmp(out[i].data, in[i].data, 8), 0);
  }
  // Too many frames or too little room: nothing written.
  std::vector<CanFrame> many(kMaxFramesPerDatagram + 1, frame(1, {}));
  EXPECT_EQ(encode_datagram(many.data(), many.size(), 0, 0, buf, sizeof(buf)), 0u);
  EXPECT_EQ(encode_datagram(in.data(), 5, 0, 0, buf, 40), 0u);
  EXPECT_EQ(encode_datagram(in.data(), 0, 0, 0, buf, sizeof(buf)), 0u);
}

TEST(CanDatagram, MalformedDatagramsAreRefusedWithTheirReason) {
  const CanFrame f = frame(0x123, {1, 2});
  std::uint8_t good[kMaxDatagramBytes];
  const std::size_t n = encode_datagram(&f, 1, 7, 0, good, sizeof(good));
  DatagramHeader h;
  CanFrame out[kMaxFramesPerDatagram];
  std::size_t valid = 0;
  std::size_t bad = 0;
  std::vector<std::uint8_t> d(good, good + n);
  EXPECT_EQ(decode_datagram(d.data(), 10, h, out, valid, bad), DatagramError::kTruncated);
  EXPECT_EQ(decode_datagram(d.data(), n - 1, h, out, valid, bad), DatagramError::kTruncated);
  d.push_back(0);
  EXPECT_EQ(decode_datagram(d.data(), d.size(), h, out, valid, bad), DatagramError::kTooLong);
  d.pop_back();
  d[0] = 'X';
  EXPECT_EQ(decode_datagram(d.data(), n, h, out, valid, bad), DatagramError::kBadMagic);
  d[0] = 'C';
  d[4] = 2;
  EXPECT_EQ(decode_datagram(d.data(), n, h, out, valid, bad), DatagramError::kBadVersion);
  d[4] = 1;
  d[5] = 0;
  EXPECT_EQ(decode_datagram(d.data(), n, h, out, valid, bad), DatagramError::kBadCount);
  d[5] = 200;
  EXPECT_EQ(decode_datagram(d.data(), n, h, out, valid, bad), DatagramError::kBadCount);
  EXPECT_EQ(decode_datagram(nullptr, 0, h, out, valid, bad), DatagramError::kTruncated);
  EXPECT_STREQ(to_string(DatagramError::kBadMagic), "bad magic");
}

TEST(CanDatagram, BadFramesAreDroppedAloneAndCounted) {
  CanFrame fs[3] = {frame(0x181, {1}), frame(0x182, {2}), frame(0x183, {3})};
  std::uint8_t buf[kMaxDatagramBytes];
  const std::size_t n = encode_datagram(fs, 3, 1, 0, buf, sizeof(buf));
  buf[kDatagramHeaderBytes + kDatagramFrameBytes * 1 + 4] = 9;  // DLC 9
  buf[kDatagramHeaderBytes + kDatagramFrameBytes * 2 + 6] = 1;  // reserved byte set
  DatagramHeader h;
  CanFrame out[kMaxFramesPerDatagram];
  std::size_t valid = 0;
  std::size_t bad = 0;
  ASSERT_EQ(decode_datagram(buf, n, h, out, valid, bad), DatagramError::kOk);
  EXPECT_EQ(valid, 1u);
  EXPECT_EQ(bad, 2u);
  EXPECT_EQ(out[0].cob(), 0x181u);
}

TEST(CanDatagram, FuzzedInputNeverCrashesAndEveryFrameOutIsValid) {
  std::mt19937 rng(42);
  const CanFrame f = frame(0x2AB, {9, 8, 7, 6, 5, 4, 3, 2});
  std::vector<CanFrame> fs(6, f);
  std::uint8_t good[kMaxDatagramBytes];
  const std::size_t n = encode_datagram(fs.data(), fs.size(), 3, 0, good, sizeof(good));
  std::size_t ok = 0;
  std::size_t refused = 0;
  for (int it = 0; it < 20000; ++it) {
    std::vector<std::uint8_t> d;
    if (it % 2 == 0) {  // random bytes, random length
      d.resize(rng() % (kMaxDatagramBytes + 40));
      for (auto& b : d) b = static_cast<std::uint8_t>(rng());
      if (it % 4 == 0 && d.size() >= 6) std::memcpy(d.data(), "CDCN\x01", 5);
    } else {  // a valid datagram with a few bytes flipped and maybe cut
      d.assign(good, good + n);
      for (int k = 0; k < 3; ++k)
        d[rng() % d.size()] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
      if (rng() % 3 == 0) d.resize(rng() % d.size());
    }
    DatagramHeader h;
    CanFrame out[kMaxFramesPerDatagram];
    std::size_t valid = 0;
    std::size_t bad = 0;
    const DatagramError e = decode_datagram(d.data(), d.size(), h, out, valid, bad);
    if (e == DatagramError::kOk) {
      ++ok;
      EXPECT_EQ(valid + bad, h.count);
      for (std::size_t i = 0; i < valid; ++i) EXPECT_TRUE(frame_valid(out[i]));
    } else {
      ++refused;
      EXPECT_EQ(valid, 0u);
    }
  }
  EXPECT_GT(ok, 0u);
  EXPECT_GT(refused, 0u);
}

TEST(CanUdpBus, FramesCrossInDatagramsAndGarbageIsCountedNotDelivered) {
  std::unique_ptr<CanBus> server = open_can_bus("udp-listen://127.0.0.1:0");
  const std::uint16_t port = server->local_port();
  ASSERT_NE(port, 0);
  std::unique_ptr<CanBus> client = open_can_bus("udp://127.0.0.1:" + std::to_string(port));
  for (int i = 0; i < 10; ++i)
    ASSERT_TRUE(client->send(frame(0x100 + i, {static_cast<std::uint8_t>(i)})));
  client->flush();
  EXPECT_EQ(client->counters().tx_datagrams, 1u);  // ten frames, one datagram

  // Garbage from a raw socket: counted, dropped.
  const int raw = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(port);
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const char junk[] = "not a CAN datagram";
  ASSERT_GT(::sendto(raw, junk, sizeof(junk), 0, reinterpret_cast<sockaddr*>(&to), sizeof(to)), 0);
  ::close(raw);

  std::vector<CanFrame> got;
  const std::int64_t end = common::monotonic_ns() + 5'000'000'000;
  while (common::monotonic_ns() < end &&
         (got.size() < 10 || server->counters().rx_bad_datagrams < 1)) {
    server->wait(10'000'000);
    CanFrame f;
    while (server->receive(f)) got.push_back(f);
  }
  ASSERT_EQ(got.size(), 10u);
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(got[i].cob(), 0x100u + i);
    EXPECT_EQ(got[i].data[0], i);
    EXPECT_GT(got[i].stamp_ns, 0);
  }
  EXPECT_EQ(server->counters().rx_bad_datagrams, 1u);
  // The listener answers its last sender.
  ASSERT_TRUE(server->send(frame(0x580, {0x60})));
  server->flush();
  CanFrame back;
  bool received = false;
  for (int i = 0; i < 500 && !received; ++i) {
    client->wait(10'000'000);
    received = client->receive(back);
  }
  ASSERT_TRUE(received);
  EXPECT_EQ(back.cob(), 0x580u);
  // A second datagram: no sequence gap.
  ASSERT_TRUE(client->send(frame(0x200, {})));
  client->flush();
  for (int i = 0; i < 500 && server->counters().rx_datagrams < 2; ++i) {
    server->wait(10'000'000);
    CanFrame f;
    while (server->receive(f)) {
    }
  }
  EXPECT_EQ(server->counters().rx_seq_gaps, 0u);
}

TEST(CanUdpBus, BadUrisAreRefusedWithTheReason) {
  // Each a BusError naming the URI.
  for (const std::string uri :
       {"udp://127.0.0.1", "udp://127.0.0.1:99999", "udp://127.0.0.1:12x"}) {
    EXPECT_EQ(
        cdhd::test_support::thrown_subject<common::BusError>([&] { (void)open_can_bus(uri); }),
        uri);
  }
  try {
    (void)open_can_bus("tcp://x:1");
    FAIL();
  } catch (const common::BusError& e) {
    EXPECT_EQ(e.bus(), "tcp://x:1");
    EXPECT_NE(std::string(e.what()).find("unknown scheme"), std::string::npos);
  }
}

TEST(CanInProcessBus, DeliversInOrderToThePeerOnly) {
  InProcessPair p = make_in_process_pair(16);
  int delivered = 0;
  p.b->set_on_delivery([&] { ++delivered; });
  ASSERT_TRUE(p.a->send(frame(0x10, {1})));
  ASSERT_TRUE(p.a->send(frame(0x11, {2})));
  EXPECT_EQ(delivered, 2);
  CanFrame f;
  EXPECT_FALSE(p.a->receive(f));
  ASSERT_TRUE(p.b->receive(f));
  EXPECT_EQ(f.cob(), 0x10u);
  ASSERT_TRUE(p.b->receive(f));
  EXPECT_EQ(f.cob(), 0x11u);
  EXPECT_FALSE(p.b->receive(f));
  for (int i = 0; i < 16; ++i) (void)p.a->send(frame(0x12, {}));
  EXPECT_FALSE(p.a->send(frame(0x13, {})));  // full: dropped and counted
  EXPECT_EQ(p.a->counters().tx_dropped, 1u);
}

TEST(CanLog, WritesCandumpLinesAndSwitchesAtRunTime) {
  CanFrame f = frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF});
  EXPECT_EQ(CanLog::format_line(f, 1700000000123456789LL, "can0"),
            "(1700000000.123456) can0 123#DEADBEEF");
  CanFrame e = frame(0x1ABCDE | kEffFlag, {0x01});
  EXPECT_EQ(CanLog::format_line(e, 5'000'001'000LL, "udp0"), "(5.000001) udp0 001ABCDE#01");
  CanFrame r = frame(0x7FF | kRtrFlag, {});
  EXPECT_EQ(CanLog::format_line(r, 0, "can0"), "(0.000000) can0 7FF#R");

  const std::string path =
      ::testing::TempDir() + "cdhd_can_log_" + std::to_string(::getpid()) + ".log";
  std::remove(path.c_str());
  {
    InProcessPair p = make_in_process_pair(64);
    CanLog log(path, "udp0", false);
    p.a->set_log(&log);
    (void)p.a->send(frame(0x100, {1}));  // off: not logged
    log.set_enabled(true);
    (void)p.a->send(frame(0x101, {2, 3}));
    (void)p.a->send(frame(0x080, {}));
    log.set_enabled(false);
    (void)p.a->send(frame(0x102, {4}));
    log.drain();
    EXPECT_EQ(log.written(), 2u);
    p.a->set_log(nullptr);
  }
  std::ifstream in(path);
  std::string l1;
  std::string l2;
  std::string l3;
  ASSERT_TRUE(std::getline(in, l1));
  ASSERT_TRUE(std::getline(in, l2));
  EXPECT_FALSE(std::getline(in, l3));
  const std::regex line(R"(\(\d+\.\d{6}\) udp0 [0-9A-F]{3}#([0-9A-F]{2})*)");
  EXPECT_TRUE(std::regex_match(l1, line)) << l1;
  EXPECT_NE(l1.find("101#0203"), std::string::npos) << l1;
  EXPECT_NE(l2.find("080#"), std::string::npos) << l2;
  std::remove(path.c_str());
}

TEST(CanSocketCan, WithoutAfCanTheErrorNamesItAndHowToLoadIt) {
  const int fd = ::socket(PF_CAN, SOCK_RAW, 1 /* CAN_RAW */);
  if (fd >= 0) {
    ::close(fd);
    GTEST_SKIP() << "this kernel has AF_CAN: the no-AF_CAN message is not reachable here";
  }
  try {
    (void)open_can_bus("socketcan:can0");
    FAIL() << "opened a SocketCAN bus without AF_CAN";
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("AF_CAN"), std::string::npos) << m;
    EXPECT_NE(m.find("modprobe can can_raw vcan"), std::string::npos) << m;
  }
}

TEST(CanSocketCan, FramesOverVcan0WhereAfCanWorks) {
  const int fd = ::socket(PF_CAN, SOCK_RAW, 1 /* CAN_RAW */);
  if (fd < 0) {
    GTEST_SKIP() << "socket(AF_CAN) failed (" << std::strerror(errno)
                 << "): this kernel has no SocketCAN; load it with `modprobe can can_raw vcan`";
  }
  ::close(fd);
  std::unique_ptr<CanBus> a;
  std::unique_ptr<CanBus> b;
  try {
    a = open_can_bus("socketcan:vcan0");
    b = open_can_bus("socketcan:vcan0");
  } catch (const std::runtime_error& e) {
    GTEST_SKIP() << "no vcan0 (`ip link add dev vcan0 type vcan && ip link set up vcan0`): "
                 << e.what();
  }
  ASSERT_TRUE(a->send(frame(0x123, {1, 2, 3})));
  CanFrame f;
  bool got = false;
  for (int i = 0; i < 200 && !got; ++i) {
    b->wait(10'000'000);
    got = b->receive(f);
  }
  ASSERT_TRUE(got);
  EXPECT_EQ(f.cob(), 0x123u);
  EXPECT_EQ(f.len, 3);
}

}  // namespace
}  // namespace cdhd::device::can
