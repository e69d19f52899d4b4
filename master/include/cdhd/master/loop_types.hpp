#pragma once
// What the haptic loop exchanges with the outside (DDS threads, the process, the logger).
// Samples are the stack's plain message types (cdhd/common/messages.hpp, SI units as on the
// wire): the loop never sees a DDS type, and there is no second vocabulary here. Everything
// is trivially copyable and fixed size.

#include <array>
#include <atomic>
#include <cstdint>

#include "cdhd/common/latest_value.hpp"
#include "cdhd/common/messages.hpp"
#include "cdhd/common/spsc_queue.hpp"

namespace cdhd::master {

namespace msg = common::msg;

inline constexpr int kMaxSources = static_cast<int>(msg::kMaxForceSources);

/// A force command as the transport hands it to the loop, with its receive time.
struct ReceivedForce {
  msg::ForceCommand command;
  std::int64_t rx_ns = 0;  // CLOCK_MONOTONIC when the transport received it (0: unknown)
};

/// Health of one force source's link, as the transport reports it.
struct SourceLink {
  bool alive = false;                 // liveliness of the source's writer (false: never seen)
  std::uint64_t liveliness_lost = 0;  // liveliness-lost events so far
  std::uint64_t deadline_misses = 0;  // requested-deadline-missed events so far
  std::uint64_t received = 0;         // samples the transport received
  std::uint64_t lost = 0;             // samples missing from the source's sequence
  // One writer owns a source id (common::ReaderOptions::owner_timeout): another writer's
  // samples are refused and counted; a new owner once the old one is gone is a restart.
  std::uint64_t competing = 0;         // samples of a second writer refused
  std::int64_t last_competing_ns = 0;  // CLOCK_MONOTONIC of the newest (0: none)
  std::uint64_t owner_changes = 0;     // another writer took the id over after its owner left
};

/// Why a force sample was rejected.
enum class RejectCause : std::uint8_t {
  kNone = 0,
  kNonFinite,
  kForceRange,
  kMomentRange,
  kGraspRange,
  kStaleAnswer,  // answers a pose older than max_pose_age_s, or one this master never sent
  kStampSkew,    // stamped further than max_stamp_skew_s from the master's wire clock
};
const char* to_string(RejectCause c) noexcept;

/// An event for the log (drained and logged outside the loop).
enum class LoopEventKind : std::uint8_t {
  kStateChanged,        // state, reason
  kCommandRefused,      // command kind in `code`, current state
  kCommandUnsupported,  // command kind in `code`: the loop has no such command
  kSampleRejected,      // source, reject cause in `code`, first of a burst
  kSourceLost,          // source
  kSourceReturned,      // source
  kDistributionFailed,  // device::Status in `code`, first of a burst
  kDrivesOff,           // fault hold time elapsed: motor power removed
  kLoopStalled,         // a gap of more than stall_periods: sources fade in again
  kWriterRestarted,     // source: its sequence went backwards (a restarted writer)
  kReadingGap,          // readings were lost for `code` cycles (255: more), within the
                        // device's window: t_min was held, sources fade in again
};

struct LoopEvent {
  std::int64_t stamp_ns = 0;
  LoopEventKind kind = LoopEventKind::kStateChanged;
  msg::OperatingStateKind state = msg::OperatingStateKind::kDisabled;
  msg::StateReason reason = msg::StateReason::kNone;
  std::uint8_t source = 0;
  std::uint8_t code = 0;
  std::uint32_t device_faults = 0;
};

/// The loop's event log: one producer (the loop thread), one consumer (the logger). A full
/// log drops the event and counts it, never blocks. Real-time safe.
class EventLog {
 public:
  explicit EventLog(std::size_t capacity) : queue_(capacity) {}
  void emit(const LoopEvent& e) noexcept {
    if (!queue_.push(e)) dropped_.fetch_add(1, std::memory_order_relaxed);
  }
  bool pop(LoopEvent& out) noexcept { return queue_.pop(out); }
  [[nodiscard]] std::uint64_t dropped() const noexcept {
    return dropped_.load(std::memory_order_relaxed);
  }

 private:
  common::SpscQueue<LoopEvent> queue_;
  std::atomic<std::uint64_t> dropped_{0};
};

/// The loop's view of the outside world. Implemented by the DDS bridge (dds_io.hpp) and by
/// LocalIo (in-process, for tests and the bench). Every member is called from the loop
/// thread and must be real-time safe: no heap, no locks, no waiting.
class LoopIo {
 public:
  virtual ~LoopIo() = default;
  /// Hands a pose out; returns the sequence number it goes out with (echoed by sources).
  virtual std::uint64_t post_pose(const msg::PoseGrasp& pose) noexcept = 0;
  virtual void post_state(const msg::OperatingState& state) noexcept = 0;
  virtual void post_status(const msg::DeviceStatus& status) noexcept = 0;
  /// The newest unread command of configured source `index`, if any.
  virtual bool read_force(int index, ReceivedForce& out) noexcept = 0;
  [[nodiscard]] virtual SourceLink link(int index) noexcept = 0;
  /// The next state command addressed to this device, if any.
  virtual bool pop_command(msg::OperatingStateCommand& out) noexcept = 0;
  /// Another master writes this device's topics (the loop must not render forces).
  [[nodiscard]] virtual bool foreign_master() noexcept { return false; }
};

/// In-process LoopIo: the test or bench plays the force sources and the command issuer, and
/// reads what the loop publishes.
class LocalIo final : public LoopIo {
 public:
  struct Source {
    common::LatestValue<ReceivedForce> command;
    std::atomic<bool> alive{true};
    std::atomic<std::uint64_t> deadline_misses{0};
    std::atomic<std::uint64_t> received{0};
    std::atomic<std::uint64_t> competing{0};  // a second writer (SourceLink)
    std::atomic<std::int64_t> last_competing_ns{0};
    std::atomic<std::uint64_t> owner_changes{0};
  };

  std::uint64_t post_pose(const msg::PoseGrasp& sample) noexcept override {
    msg::PoseGrasp p = sample;
    p.header.seq = ++pose_seq_;
    pose.write(p);
    return p.header.seq;
  }
  void post_state(const msg::OperatingState& s) noexcept override { state.write(s); }
  void post_status(const msg::DeviceStatus& s) noexcept override { status.write(s); }
  bool read_force(int index, ReceivedForce& out) noexcept override {
    return sources[static_cast<std::size_t>(index)].command.read(out);
  }
  [[nodiscard]] SourceLink link(int index) noexcept override {
    const Source& s = sources[static_cast<std::size_t>(index)];
    SourceLink l;
    l.alive = s.alive.load(std::memory_order_acquire);
    l.deadline_misses = s.deadline_misses.load(std::memory_order_acquire);
    l.received = s.received.load(std::memory_order_relaxed);
    l.competing = s.competing.load(std::memory_order_relaxed);
    l.last_competing_ns = s.last_competing_ns.load(std::memory_order_relaxed);
    l.owner_changes = s.owner_changes.load(std::memory_order_relaxed);
    return l;
  }
  bool pop_command(msg::OperatingStateCommand& out) noexcept override { return commands.pop(out); }

  /// Source side: hands a command to the loop (one writer thread per source).
  void send_force(int index, const msg::ForceCommand& c, std::int64_t rx_ns) noexcept {
    Source& s = sources[static_cast<std::size_t>(index)];
    s.received.fetch_add(1, std::memory_order_relaxed);
    s.command.write(ReceivedForce{c, rx_ns});
  }

  std::array<Source, kMaxSources> sources;
  common::SpscQueue<msg::OperatingStateCommand> commands{32};
  common::LatestValue<msg::PoseGrasp> pose;
  common::LatestValue<msg::OperatingState> state;
  common::LatestValue<msg::DeviceStatus> status;

 private:
  std::uint64_t pose_seq_ = 0;
};

}  // namespace cdhd::master
