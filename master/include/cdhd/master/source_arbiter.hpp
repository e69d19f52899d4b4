#pragma once
// The force-source part of the haptic loop: reads each configured source's newest command,
// validates it (rejected and counted when non-finite or out of range), applies the source's
// gain and saturation, follows its health (deadline, liveliness, stale age) with linear fade
// weights, measures pose -> force round trips from the echoed pose seq, and blends the
// weighted contributions. Configure time may allocate; everything else is real-time safe.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "cdhd/common/histogram.hpp"
#include "cdhd/device/geometry.hpp"
#include "cdhd/master/loop_types.hpp"

namespace cdhd::master {

/// One force source: key on `servo_cf`, gain, limits, fade times (SI).
struct SourceConfig {
  std::string name;
  std::uint32_t id = 0;           // the source key on servo_cf
  double gain = 1.0;              // multiplies the source's wrench
  double max_force_n = 20.0;      // |F| saturation after the gain (direction kept)
  double max_moment_nm = 1.0;     // |M| saturation
  double max_grasp_nm = 0.3;      // |τρ| saturation
  double reject_force_n = 100.0;  // a sample with |F| above this is rejected as out of range
  double reject_moment_nm = 5.0;
  double reject_grasp_nm = 1.0;
  double fade_out_s = 0.05;  // full contribution to zero on loss
  double fade_in_s = 0.5;    // zero to full contribution on return (soft start)
  // A source's last command is held through gaps up to hold_s (network and scheduling jitter
  // must not be felt); only a source silent beyond it fades out. A DDS deadline miss is
  // counted and reported, but does not by itself cut the force. A second writer of the id
  // (SourceLink::competing) is a fault of the source: no sample is accepted while one wrote
  // within hold_s, so the last command is held, then faded out; when the id's owner changes
  // (its writer left, another took over: a restart), the new writer's samples wait until
  // the old contribution has faded to zero, then fade in. Never a step.
  double hold_s = 0.05;
  double max_pose_age_s = 0.05;   // a command answering an older pose is rejected (stale answer)
  double max_stamp_skew_s = 1.0;  // a command stamped further from our wire clock is rejected
  // Under DDS Security: the common name (CN) of the certificate whose node may write this id
  // (the node name of deploy/security/make_security.sh); a writer of another identity is
  // refused and counted, whatever its permissions. Empty: any authorised force source.
  std::string identity;
};

/// Throws ConfigError naming `sources[i].<key>` when a value is out of its range.
void validate(const std::vector<SourceConfig>& sources);

/// Round-trip histogram: 2 µs bins up to 10 ms.
using RttHistogram = common::DurationHistogram<5000, 2000>;

class SourceArbiter {
 public:
  /// Configure: validates the sources. `events` outlives the arbiter.
  SourceArbiter(const std::vector<SourceConfig>& sources, EventLog& events);

  /// Remembers the stamp of pose `seq` (for the round trip of the answers to it).
  void pose_sent(std::uint64_t seq, std::int64_t stamp_ns) noexcept;
  /// One cycle: reads, validates and weighs every source; `dt` is the cycle's time step.
  /// `wire_now_ns` is CLOCK_REALTIME (the sources' stamps), `now_ns` CLOCK_MONOTONIC.
  void update(LoopIo& io, std::int64_t now_ns, std::uint64_t wire_now_ns, double dt) noexcept;
  /// Soft start: every weight back to 0 (they fade in again while healthy).
  void restart() noexcept;
  /// Weighted sum of the contributions (model units: N, N*mm).
  [[nodiscard]] const device::Vec7& blended() const noexcept { return blended_; }

  [[nodiscard]] int count() const noexcept { return count_; }
  [[nodiscard]] const SourceConfig& config(int i) const noexcept { return sources_[i].cfg; }
  /// The source as published in `status` (mode, weight, counters, last round trip).
  [[nodiscard]] const msg::SourceState& state(int i) const noexcept { return sources_[i].state; }
  [[nodiscard]] bool healthy(int i) const noexcept { return sources_[i].healthy; }
  [[nodiscard]] const RttHistogram& rtt(int i) const noexcept { return sources_[i].rtt; }
  /// Cycles a source spent below full weight after first reaching it (a dip: a gap longer
  /// than its hold time, or a loop stall), and the largest force it then lacked (N, |Σ(1-w)F|).
  [[nodiscard]] std::uint64_t dip_cycles(int i) const noexcept { return sources_[i].dip_cycles; }
  [[nodiscard]] double max_dip_force_n() const noexcept { return max_dip_force_n_; }
  /// Index of the source with key `id`, or -1.
  [[nodiscard]] int index_of(std::uint32_t id) const noexcept;
  /// Totals over every source (for the loop counters).
  [[nodiscard]] std::uint64_t rejected_total() const noexcept;
  [[nodiscard]] std::uint64_t deadline_misses_total() const noexcept;

 private:
  struct Source {
    SourceConfig cfg;
    msg::ForceCommand last{};  // last accepted command
    bool has_sample = false;
    bool healthy = false;
    bool in_reject_burst = false;
    std::int64_t last_seen_ns = 0;
    std::uint64_t owner_changes = 0;  // SourceLink::owner_changes adopted so far
    std::int64_t hold_ns = 0;
    std::int64_t max_pose_age_ns = 0;
    std::uint64_t max_skew_ns = 0;
    double max_moment_nmm = 0.0;  // cfg.max_moment_nm, cfg.max_grasp_nm in model units (N*mm)
    double max_grasp_nmm = 0.0;
    bool reached_full = false;
    std::uint64_t dip_cycles = 0;
    device::Vec7 contribution = device::Vec7::Zero();  // gained, saturated, model units
    msg::SourceState state{};
    RttHistogram rtt{};
  };

  [[nodiscard]] RejectCause check(const Source& s, const msg::ForceCommand& c, std::int64_t now_ns,
                                  std::uint64_t wire_now_ns) const noexcept;
  void accept(Source& s, const ReceivedForce& r, std::int64_t now_ns) noexcept;
  void emit(LoopEventKind kind, std::int64_t now_ns, int source, std::uint8_t code = 0) noexcept;

  EventLog& events_;
  std::array<Source, kMaxSources> sources_{};
  int count_ = 0;
  device::Vec7 blended_ = device::Vec7::Zero();
  double max_dip_force_n_ = 0.0;

  static constexpr std::size_t kStampRing = 4096;  // poses remembered for round trips
  std::array<std::int64_t, kStampRing> pose_stamp_{};
  std::array<std::uint64_t, kStampRing> pose_stamp_seq_{};
};

}  // namespace cdhd::master
