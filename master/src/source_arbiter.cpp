// Force sources: validation, gain and saturation, health and fades, round trips, blending.
#include "cdhd/master/source_arbiter.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "cdhd/common/config_error.hpp"
#include "cdhd/common/units.hpp"

namespace cdhd::master {

using common::ConfigError;
using device::Vec7;

namespace {

std::string field(std::size_t i, const char* name) {
  return "sources[" + std::to_string(i) + "]." + name;
}

/// Scales the 3-vector at `offset` down to norm `limit` (direction kept).
void saturate(Vec7& f, int offset, double limit) noexcept {
  const double n = f.segment<3>(offset).norm();
  if (n > limit) f.segment<3>(offset) *= limit / n;
}

double norm3(const msg::Vec3& v) noexcept {
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

bool finite(const msg::Vec3& v) noexcept {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

msg::SourceMode mode_of(bool healthy, bool has_sample, double weight) noexcept {
  if (!has_sample) return msg::SourceMode::kUnused;
  if (healthy) return weight >= 1.0 ? msg::SourceMode::kActive : msg::SourceMode::kFadingIn;
  return weight > 0.0 ? msg::SourceMode::kFadingOut : msg::SourceMode::kLost;
}
}  // namespace

const char* to_string(RejectCause c) noexcept {
  switch (c) {
    case RejectCause::kNone:
      return "accepted";
    case RejectCause::kNonFinite:
      return "non-finite value";
    case RejectCause::kForceRange:
      return "force out of range";
    case RejectCause::kMomentRange:
      return "moment out of range";
    case RejectCause::kGraspRange:
      return "grasp moment out of range";
    case RejectCause::kStaleAnswer:
      return "answers a stale or unknown pose";
    case RejectCause::kStampSkew:
      return "stamp too far from the master's clock";
  }
  return "unknown";
}

void validate(const std::vector<SourceConfig>& sources) {
  if (sources.size() > static_cast<std::size_t>(kMaxSources)) {
    throw ConfigError("sources", "at most " + std::to_string(kMaxSources) + " force sources");
  }
  std::set<std::uint32_t> ids;
  std::set<std::string> names;
  for (std::size_t i = 0; i < sources.size(); ++i) {
    const SourceConfig& s = sources[i];
    if (s.name.empty()) throw ConfigError(field(i, "name"), "must not be empty");
    if (!names.insert(s.name).second)
      throw ConfigError(field(i, "name"), "duplicate '" + s.name + "'");
    if (!ids.insert(s.id).second) {
      throw ConfigError(field(i, "id"), "duplicate source id " + std::to_string(s.id));
    }
    common::require_non_negative(field(i, "gain"), s.gain);
    common::require_positive(field(i, "max_force_n"), s.max_force_n);
    common::require_positive(field(i, "max_moment_nm"), s.max_moment_nm);
    common::require_positive(field(i, "max_grasp_nm"), s.max_grasp_nm);
    common::require_positive(field(i, "reject_force_n"), s.reject_force_n);
    common::require_positive(field(i, "reject_moment_nm"), s.reject_moment_nm);
    common::require_positive(field(i, "reject_grasp_nm"), s.reject_grasp_nm);
    common::require_positive(field(i, "fade_out_s"), s.fade_out_s);
    common::require_positive(field(i, "fade_in_s"), s.fade_in_s);
    common::require_positive(field(i, "hold_s"), s.hold_s);
    common::require_positive(field(i, "max_pose_age_s"), s.max_pose_age_s);
    common::require_positive(field(i, "max_stamp_skew_s"), s.max_stamp_skew_s);
  }
}

SourceArbiter::SourceArbiter(const std::vector<SourceConfig>& sources, EventLog& events)
    : events_(events) {
  validate(sources);
  count_ = static_cast<int>(sources.size());
  for (int i = 0; i < count_; ++i) {
    Source& s = sources_[i];
    s.cfg = sources[static_cast<std::size_t>(i)];
    s.state.source_id = s.cfg.id;
    s.hold_ns = static_cast<std::int64_t>(s.cfg.hold_s * 1e9);
    s.max_pose_age_ns = static_cast<std::int64_t>(s.cfg.max_pose_age_s * 1e9);
    s.max_skew_ns = static_cast<std::uint64_t>(s.cfg.max_stamp_skew_s * 1e9);
    s.max_moment_nmm = common::units::nm_to_nmm(s.cfg.max_moment_nm);
    s.max_grasp_nmm = common::units::nm_to_nmm(s.cfg.max_grasp_nm);
  }
}

int SourceArbiter::index_of(std::uint32_t id) const noexcept {
  for (int i = 0; i < count_; ++i) {
    if (sources_[i].cfg.id == id) return i;
  }
  return -1;
}

std::uint64_t SourceArbiter::rejected_total() const noexcept {
  std::uint64_t n = 0;
  for (int i = 0; i < count_; ++i) n += sources_[i].state.rejected;
  return n;
}

std::uint64_t SourceArbiter::deadline_misses_total() const noexcept {
  std::uint64_t n = 0;
  for (int i = 0; i < count_; ++i) n += sources_[i].state.deadline_missed;
  return n;
}

void SourceArbiter::emit(LoopEventKind kind, std::int64_t now_ns, int source,
                         std::uint8_t code) noexcept {
  LoopEvent e;
  e.stamp_ns = now_ns;
  e.kind = kind;
  e.source = static_cast<std::uint8_t>(source);
  e.code = code;
  events_.emit(e);
}

void SourceArbiter::pose_sent(std::uint64_t seq, std::int64_t stamp_ns) noexcept {
  const std::size_t slot = seq & (kStampRing - 1);
  pose_stamp_[slot] = stamp_ns;
  pose_stamp_seq_[slot] = seq;
}

RejectCause SourceArbiter::check(const Source& s, const msg::ForceCommand& c, std::int64_t now_ns,
                                 std::uint64_t wire_now_ns) const noexcept {
  const SourceConfig& cfg = s.cfg;
  if (!finite(c.force) || !finite(c.torque) || !std::isfinite(c.grasp_moment))
    return RejectCause::kNonFinite;
  if (norm3(c.force) > cfg.reject_force_n) return RejectCause::kForceRange;
  if (norm3(c.torque) > cfg.reject_moment_nm) return RejectCause::kMomentRange;
  if (std::abs(c.grasp_moment) > cfg.reject_grasp_nm) return RejectCause::kGraspRange;
  // An answer to a pose: that pose must be one we sent, and recent (0: the source does not echo).
  if (c.pose_seq != 0) {
    const std::size_t slot = c.pose_seq & (kStampRing - 1);
    if (pose_stamp_seq_[slot] != c.pose_seq || now_ns - pose_stamp_[slot] > s.max_pose_age_ns) {
      return RejectCause::kStaleAnswer;
    }
  }
  // The source's stamp (CLOCK_REALTIME; 0: not stamped) within the allowed skew of ours.
  if (c.header.stamp_ns != 0 && wire_now_ns != 0) {
    const std::uint64_t d = c.header.stamp_ns > wire_now_ns ? c.header.stamp_ns - wire_now_ns
                                                            : wire_now_ns - c.header.stamp_ns;
    if (d > s.max_skew_ns) return RejectCause::kStampSkew;
  }
  return RejectCause::kNone;
}

void SourceArbiter::accept(Source& s, const ReceivedForce& r, std::int64_t now_ns) noexcept {
  const msg::ForceCommand& c = r.command;
  if (s.has_sample && c.header.seq > s.last.header.seq + 1) {
    s.state.superseded += c.header.seq - s.last.header.seq - 1;
  } else if (s.has_sample && c.header.seq <= s.last.header.seq) {
    ++s.state.writer_restarts;  // the sequence went backwards: a restarted writer
    emit(LoopEventKind::kWriterRestarted, now_ns, static_cast<int>(&s - sources_.data()));
  }
  s.last = c;
  s.has_sample = true;
  s.in_reject_burst = false;
  s.last_seen_ns = now_ns;
  ++s.state.accepted;
  const std::size_t slot = c.pose_seq & (kStampRing - 1);
  if (r.rx_ns > 0 && c.pose_seq != 0 && pose_stamp_seq_[slot] == c.pose_seq) {
    const std::int64_t rtt = r.rx_ns - pose_stamp_[slot];
    s.state.round_trip_us = 1e-3 * static_cast<double>(rtt);
    s.rtt.add(rtt);
  }
  // SI command -> model units (N, N*mm): the loop's one conversion on the way in.
  Vec7 f;
  for (int k = 0; k < 3; ++k) {
    f[k] = c.force[k];
    f[3 + k] = common::units::nm_to_nmm(c.torque[k]);
  }
  f[6] = common::units::nm_to_nmm(c.grasp_moment);
  f *= s.cfg.gain;
  saturate(f, 0, s.cfg.max_force_n);
  saturate(f, 3, s.max_moment_nmm);
  f[6] = std::clamp(f[6], -s.max_grasp_nmm, s.max_grasp_nmm);
  s.contribution = f;
}

void SourceArbiter::update(LoopIo& io, std::int64_t now_ns, std::uint64_t wire_now_ns,
                           double dt) noexcept {
  blended_.setZero();
  Vec7 lacking = Vec7::Zero();
  for (int i = 0; i < count_; ++i) {
    Source& s = sources_[i];
    ReceivedForce r;
    bool fresh = io.read_force(i, r);
    const SourceLink link = io.link(i);  // after the read: a miss before the sample is older
    if (link.owner_changes != s.owner_changes) {
      // Another writer owns the id now: the old one's contribution fades out first (held,
      // then faded, as for silence), the new one starts afresh (its sequence is its own).
      if (s.state.weight > 0.0) {
        fresh = false;
      } else {
        s.owner_changes = link.owner_changes;
        ++s.state.writer_restarts;
        s.has_sample = false;
      }
    }
    s.state.competing = link.competing;
    if (link.last_competing_ns != 0 && now_ns - link.last_competing_ns <= s.hold_ns) {
      fresh = false;  // a second writer: held, then faded (never its value, nor a mix)
    }
    if (fresh) {
      ++s.state.received;
      const RejectCause cause = check(s, r.command, now_ns, wire_now_ns);
      if (cause != RejectCause::kNone) {
        ++s.state.rejected;
        if (!s.in_reject_burst)
          emit(LoopEventKind::kSampleRejected, now_ns, i, static_cast<std::uint8_t>(cause));
        s.in_reject_burst = true;
      } else {
        accept(s, r, now_ns);
      }
    }
    s.state.deadline_missed = link.deadline_misses;
    s.state.lost = link.lost;
    // Held through gaps up to hold_s; a deadline miss alone is counted, not a loss.
    const bool healthy = s.has_sample && link.alive && (now_ns - s.last_seen_ns) <= s.hold_ns;
    if (healthy != s.healthy) {
      emit(healthy ? LoopEventKind::kSourceReturned : LoopEventKind::kSourceLost, now_ns, i);
      s.healthy = healthy;
    }
    double& w = s.state.weight;
    w = healthy ? std::min(1.0, w + dt / s.cfg.fade_in_s)
                : std::max(0.0, w - dt / s.cfg.fade_out_s);
    s.state.mode = mode_of(healthy, s.has_sample, w);
    blended_ += w * s.contribution;
    if (w >= 1.0) s.reached_full = true;
    if (s.reached_full && w < 1.0) {
      ++s.dip_cycles;
      lacking += (1.0 - w) * s.contribution;
    }
  }
  max_dip_force_n_ = std::max(max_dip_force_n_, lacking.head<3>().norm());
}

void SourceArbiter::restart() noexcept {
  for (int i = 0; i < count_; ++i) sources_[i].reached_full = false;  // a fade-in, not a dip
  for (int i = 0; i < count_; ++i) sources_[i].state.weight = 0.0;
}

}  // namespace cdhd::master
