#pragma once
// CAN bus layer: one frame type, one bus interface, three backends chosen by a URI, and a bus
// log in can-utils' `candump -l` format (docs/can.md).
//
//   socketcan:can0       a raw CAN_RAW socket (receive filters, error frames, SO_TIMESTAMP).
//                        On a kernel without AF_CAN it throws, naming AF_CAN and
//                        `modprobe can can_raw vcan`.
//   udp://host:port      CAN frames tunnelled over UDP to a peer listening on host:port
//                        (the drive simulator); versioned datagrams of N frames (docs/can.md).
//   udp-listen://h:port  the listening side: binds h:port, answers the last valid sender.
//   in-process           make_in_process_pair(): two connected endpoints for unit tests.
//
// send/receive/flush never block and never allocate (real-time safe); bad frames and
// malformed datagrams are counted and dropped. Opening a bus is configure time (throws).

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "cdhd/common/spsc_queue.hpp"

namespace cdhd::device::can {

// Linux can_id encoding (linux/can.h), used on the UDP wire as well.
inline constexpr std::uint32_t kEffFlag = 0x80000000u;  // 29-bit identifier
inline constexpr std::uint32_t kRtrFlag = 0x40000000u;  // remote transmission request
inline constexpr std::uint32_t kErrFlag = 0x20000000u;  // error frame (class in the id bits)
inline constexpr std::uint32_t kSffMask = 0x000007FFu;
inline constexpr std::uint32_t kEffMask = 0x1FFFFFFFu;
// Error classes of an error frame's id (linux/can/error.h).
inline constexpr std::uint32_t kErrClassCtrl = 0x00000004u;
inline constexpr std::uint32_t kErrClassBusOff = 0x00000040u;
inline constexpr std::uint32_t kErrClassRestarted = 0x00000100u;

/// One classic CAN frame.
struct CanFrame {
  std::uint32_t id = 0;  // identifier plus kEffFlag/kRtrFlag/kErrFlag
  std::uint8_t len = 0;  // 0..8
  std::uint8_t data[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  std::int64_t stamp_ns = 0;  // receive time (CLOCK_MONOTONIC); on send: the sender's time

  [[nodiscard]] bool error() const noexcept { return (id & kErrFlag) != 0; }
  [[nodiscard]] bool extended() const noexcept { return (id & kEffFlag) != 0; }
  [[nodiscard]] bool remote() const noexcept { return (id & kRtrFlag) != 0; }
  /// The 11-bit COB-ID of a standard frame.
  [[nodiscard]] std::uint32_t cob() const noexcept { return id & kSffMask; }
};

/// A frame with `len` bytes of `bytes` (at most 8 are used).
[[nodiscard]] CanFrame make_frame(std::uint32_t id, const std::uint8_t* bytes,
                                  std::size_t len) noexcept;
/// len <= 8; a standard identifier fits 11 bits; no RTR data. Real-time safe.
[[nodiscard]] bool frame_valid(const CanFrame& f) noexcept;

/// Counters of one bus endpoint (monotonic; read from the loop thread only).
struct CanBusCounters {
  std::uint64_t tx_frames = 0;
  std::uint64_t tx_dropped = 0;  // send failed (queue full, socket refused)
  std::uint64_t tx_datagrams = 0;
  std::uint64_t rx_frames = 0;
  std::uint64_t rx_bad_frames = 0;     // invalid DLC / identifier: dropped
  std::uint64_t rx_bad_datagrams = 0;  // truncated, wrong magic/version/count: dropped whole
  std::uint64_t rx_datagrams = 0;
  std::uint64_t rx_seq_gaps = 0;  // datagrams lost or reordered (sequence number jumps)
  std::uint64_t error_frames = 0;
};

class CanLog;

/// One CAN bus endpoint. send/flush/receive are real-time safe and never block.
class CanBus {
 public:
  virtual ~CanBus() = default;
  CanBus() = default;
  CanBus(const CanBus&) = delete;
  CanBus& operator=(const CanBus&) = delete;

  /// "udp", "socketcan", "inproc".
  [[nodiscard]] virtual const char* kind() const noexcept = 0;
  /// Queues (UDP) or sends one frame; false when it was dropped (counted).
  virtual bool send(const CanFrame& f) noexcept = 0;
  /// Sends what send() queued (UDP: one datagram). Cheap when nothing is queued.
  virtual void flush() noexcept {}
  /// The next received frame with its receive stamp; false when there is none now.
  virtual bool receive(CanFrame& f) noexcept = 0;
  /// Waits up to timeout_ns for received data (configure time and simulator threads only).
  virtual void wait(std::int64_t timeout_ns) noexcept = 0;
  /// Blocks until data arrives or CLOCK_MONOTONIC reaches deadline_ns, whichever is first, to
  /// the nanosecond (ppoll); returns at once when data is buffered or the deadline passed.
  /// Real-time safe (no allocation, no lock): the loop's bounded wait for the TPDOs. The
  /// in-process bus returns at once (its peer answers synchronously).
  virtual void wait_until(std::int64_t deadline_ns) noexcept { (void)deadline_ns; }
  /// The local UDP port (0 for other backends): a listener on port 0 reports its own.
  [[nodiscard]] virtual std::uint16_t local_port() const noexcept { return 0; }

  [[nodiscard]] const CanBusCounters& counters() const noexcept { return counters_; }
  /// Frames sent and received are recorded while `log` is enabled (nullptr: none).
  void set_log(CanLog* log) noexcept { log_.store(log, std::memory_order_release); }

 protected:
  void record(const CanFrame& f) noexcept;
  CanBusCounters counters_;

 private:
  std::atomic<CanLog*> log_{nullptr};
};

/// Opens the bus a URI names (see the top). Throws common::BusError naming the URI and the reason.
[[nodiscard]] std::unique_ptr<CanBus> open_can_bus(const std::string& uri);

// --- In-process bus ---

class InProcessBus;
struct InProcessPair;
[[nodiscard]] InProcessPair make_in_process_pair(std::size_t capacity = 4096);

/// Two connected endpoints: what one sends the other receives, stamped with the sender's
/// stamp (0 stays 0: tests run the peers on one simulated time line). `on_delivery`, when set on an
/// endpoint, runs in the sender's thread after each frame reached that endpoint (a synchronous
/// peer).
class InProcessBus final : public CanBus {
 public:
  explicit InProcessBus(std::size_t capacity);
  [[nodiscard]] const char* kind() const noexcept override { return "inproc"; }
  bool send(const CanFrame& f) noexcept override;
  bool receive(CanFrame& f) noexcept override;
  void wait(std::int64_t timeout_ns) noexcept override;
  void set_on_delivery(std::function<void()> f) { on_delivery_ = std::move(f); }

 private:
  friend InProcessPair make_in_process_pair(std::size_t capacity);
  common::SpscQueue<CanFrame> rx_;
  InProcessBus* peer_ = nullptr;
  std::function<void()> on_delivery_;
};
struct InProcessPair {
  std::unique_ptr<InProcessBus> a, b;
};

// --- CAN over UDP: the datagram format (docs/can.md, version 1, little endian) ---
//
//   offset  size  field
//   0       4     magic "CDCN" (0x43 0x44 0x43 0x4E)
//   4       1     version (1)
//   5       1     frame count N (1..kMaxFramesPerDatagram)
//   6       2     flags (0; receivers ignore unknown flags)
//   8       4     sequence number (per sender, +1 per datagram, wraps)
//   12      8     sender timestamp (ns, the sender's CLOCK_MONOTONIC)
//   20      16*N  frames: can_id u32 (Linux encoding), len u8, 3 reserved (0), data 8 bytes
//
// A datagram whose size is not exactly 20 + 16 N, or with a wrong magic, version or N is
// dropped whole (rx_bad_datagrams); a frame with len > 8, a standard id above 0x7FF or
// non-zero reserved bytes is dropped alone (rx_bad_frames).
inline constexpr std::uint8_t kDatagramMagic[4] = {0x43, 0x44, 0x43, 0x4E};
inline constexpr std::uint8_t kDatagramVersion = 1;
inline constexpr std::size_t kDatagramHeaderBytes = 20;
inline constexpr std::size_t kDatagramFrameBytes = 16;
inline constexpr std::size_t kMaxFramesPerDatagram = 64;
inline constexpr std::size_t kMaxDatagramBytes =
    kDatagramHeaderBytes + kDatagramFrameBytes * kMaxFramesPerDatagram;

enum class DatagramError : std::uint8_t {
  kOk,
  kTruncated,  // shorter than the header or than N frames
  kTooLong,    // longer than N frames
  kBadMagic,
  kBadVersion,
  kBadCount,  // N = 0 or N > kMaxFramesPerDatagram
};
[[nodiscard]] const char* to_string(DatagramError e) noexcept;

struct DatagramHeader {
  std::uint8_t version = 0;
  std::uint8_t count = 0;
  std::uint32_t seq = 0;
  std::int64_t sender_stamp_ns = 0;
};

/// Writes a datagram of n frames into out (cap bytes); returns its size, 0 when n is 0, above
/// kMaxFramesPerDatagram or out is too small. Real-time safe.
[[nodiscard]] std::size_t encode_datagram(const CanFrame* frames, std::size_t n, std::uint32_t seq,
                                          std::int64_t sender_stamp_ns, std::uint8_t* out,
                                          std::size_t cap) noexcept;
/// Parses a datagram: the valid frames go to out[0..n_valid) (out holds
/// kMaxFramesPerDatagram), n_bad counts the dropped frames. Real-time safe, never reads past len.
[[nodiscard]] DatagramError decode_datagram(const std::uint8_t* in, std::size_t len,
                                            DatagramHeader& header, CanFrame* out,
                                            std::size_t& n_valid, std::size_t& n_bad) noexcept;

// --- Bus log ---

/// A `candump -l` log: "(1700000000.123456) can0 123#DEADBEEF" per frame. record() is real-time
/// safe (an SPSC queue; a full queue drops and counts); a writer thread formats and writes.
/// The switch is atomic and may be flipped from any thread at run time.
class CanLog {
 public:
  /// Opens (appends to) `path`; throws common::Error naming the file when it cannot. `iface` is the
  /// interface column ("can0", "udp0").
  CanLog(const std::string& path, std::string iface, bool enabled = true,
         std::size_t capacity = 16384);
  ~CanLog();
  CanLog(const CanLog&) = delete;
  CanLog& operator=(const CanLog&) = delete;

  void set_enabled(bool on) noexcept { enabled_.store(on, std::memory_order_relaxed); }
  [[nodiscard]] bool enabled() const noexcept { return enabled_.load(std::memory_order_relaxed); }
  /// Records one frame (from one producer thread). Real-time safe.
  void record(const CanFrame& f) noexcept;
  /// Waits until the writer has written everything recorded so far (tests, shutdown).
  void drain();
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_.load(); }
  [[nodiscard]] std::uint64_t written() const noexcept { return written_.load(); }

  /// One line as candump -l writes it, without the newline (`realtime_ns`: wall clock).
  [[nodiscard]] static std::string format_line(const CanFrame& f, std::int64_t realtime_ns,
                                               const std::string& iface);

 private:
  void run();
  std::FILE* file_ = nullptr;
  std::string iface_;
  std::int64_t realtime_minus_monotonic_ns_ = 0;
  common::SpscQueue<CanFrame> queue_;
  std::atomic<bool> enabled_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> pushed_{0};
  std::atomic<std::uint64_t> written_{0};
  std::atomic<std::uint64_t> dropped_{0};
  std::thread writer_;
};

}  // namespace cdhd::device::can
