// Eight simulated CiA 402 drives: NMT, SYNC/TPDO1, RPDO1, SDO server, heartbeat producer and
// consumer, EMCY, fault reactions, injected faults; the plant of the simulated device.
#include "cdhd/device/can_drive_sim.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include "cdhd/common/clock.hpp"

namespace cdhd::device::can {

using canopen::NmtState;
using canopen::cia402::State;
namespace od = canopen::od;

namespace {
constexpr std::int64_t kMs = 1'000'000;

void put(std::uint8_t* out, std::uint64_t v, std::size_t n) noexcept {
  for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint64_t get(const std::uint8_t* in, std::size_t n) noexcept {
  std::uint64_t v = 0;
  for (std::size_t i = n; i-- > 0;) v = (v << 8) | in[i];
  return v;
}
bool powered(State s) noexcept {
  return s == State::kOperationEnabled || s == State::kQuickStopActive;
}
int level(State s) noexcept {
  switch (s) {
    case State::kSwitchOnDisabled:
      return 1;
    case State::kReadyToSwitchOn:
      return 2;
    case State::kSwitchedOn:
      return 3;
    case State::kOperationEnabled:
      return 4;
    default:
      return 0;
  }
}
}  // namespace

struct DriveSim::Drive {
  int index = 0;
  std::uint8_t node = 1;
  canopen::SdoServer sdo;
  NmtState nmt = NmtState::kBootUp;
  bool booted = false;
  State state = State::kSwitchOnDisabled;
  std::uint16_t cw = 0;
  std::int8_t mode = 0;
  std::int16_t target = 0;  // RPDO target torque
  std::uint16_t max_torque = 3000;
  double torque = 0.0;  // actual (per mille)
  std::uint32_t tpdo_cob = 0;
  std::uint8_t tpdo_type = 1;
  std::uint32_t rpdo_cob = 0;
  std::uint8_t rpdo_type = 255;
  std::uint8_t tmap_n = 0;
  std::uint32_t tmap[8] = {};
  std::uint8_t rmap_n = 0;
  std::uint32_t rmap[8] = {};
  std::uint16_t hb_ms = 0;
  std::int64_t next_hb = 0;
  std::uint32_t consumer = 0;
  bool monitoring = false;
  std::int64_t last_master_hb = 0;
  DriveReaction reaction = DriveReaction::kQuickStopHold;
  std::uint16_t hold_ms = 500;
  std::int16_t hold_torque = 0;
  std::int64_t hold_until = 0;
  bool in_hold = false;
  std::uint8_t error_register = 0;
  bool fault_persistent = false;
  std::uint8_t tag[canopen::kSdoMaxBytes] = {};
  std::size_t tag_len = 0;
  std::int32_t jump = 0;
  std::int32_t position = 0;
  canopen::Tpdo1 delayed[9];
  int delayed_n = 0;

  std::atomic<std::uint8_t> a_state{0};
  std::atomic<std::uint8_t> a_nmt{0};
  std::atomic<std::int16_t> a_target{0};
  std::atomic<std::int16_t> a_actual{0};
  std::atomic<bool> a_hb_lost{false};
  std::atomic<std::int64_t> a_hb_lost_ns{0};
  std::atomic<std::int64_t> a_last_hb{0};
  std::atomic<std::int64_t> a_power_off{0};
  std::atomic<bool> a_hold{false};
  std::atomic<std::uint16_t> a_emcy{0};

  /// The torque the drive commands now (per mille).
  [[nodiscard]] std::int16_t commanded() const noexcept {
    if (state == State::kOperationEnabled) {
      const int lim = max_torque;
      return static_cast<std::int16_t>(target > lim ? lim : target < -lim ? -lim : target);
    }
    if (state == State::kQuickStopActive && in_hold) return hold_torque;
    return 0;
  }
  [[nodiscard]] bool tpdo_mapped() const noexcept {
    return tmap_n == 3 && tmap[0] == canopen::kTpdo1Mapping[0] &&
           tmap[1] == canopen::kTpdo1Mapping[1] && tmap[2] == canopen::kTpdo1Mapping[2] &&
           (tpdo_cob & canopen::kPdoInvalid) == 0;
  }
  [[nodiscard]] bool rpdo_mapped() const noexcept {
    return rmap_n == 2 && rmap[0] == canopen::kRpdo1Mapping[0] &&
           rmap[1] == canopen::kRpdo1Mapping[1] && (rpdo_cob & canopen::kPdoInvalid) == 0;
  }
};

/// One drive's object dictionary.
class DriveSim::Od final : public canopen::ObjectDictionary {
 public:
  Od(DriveSim& sim, Drive& d) : sim_(sim), d_(d) {}

  std::uint32_t read(std::uint16_t index, std::uint8_t sub, std::uint8_t* out, std::size_t cap,
                     std::size_t& len) noexcept override {
    const auto value = [&](std::uint64_t v, std::size_t n) {
      put(out, v, n);
      len = n;
      return 0u;
    };
    (void)cap;
    switch (index) {
      case 0x1000:
        return sub == 0 ? value(0x00020192, 4) : canopen::kAbortSubIndex;
      case od::kErrorRegister:
        return sub == 0 ? value(d_.error_register, 1) : canopen::kAbortSubIndex;
      case od::kDeviceName: {
        if (sub != 0) return canopen::kAbortSubIndex;
        const int n =
            std::snprintf(reinterpret_cast<char*>(out), cap, "cdhd-drive-sim CiA 402 node %u",
                          static_cast<unsigned>(d_.node));
        len = static_cast<std::size_t>(n);
        return 0;
      }
      case od::kConsumerHeartbeat:
        if (sub == 0) return value(1, 1);
        return sub == 1 ? value(d_.consumer, 4) : canopen::kAbortSubIndex;
      case od::kProducerHeartbeat:
        return sub == 0 ? value(d_.hb_ms, 2) : canopen::kAbortSubIndex;
      case od::kTpdo1Comm:
      case od::kRpdo1Comm: {
        const bool t = index == od::kTpdo1Comm;
        if (sub == 0) return value(2, 1);
        if (sub == 1) return value(t ? d_.tpdo_cob : d_.rpdo_cob, 4);
        if (sub == 2) return value(t ? d_.tpdo_type : d_.rpdo_type, 1);
        return canopen::kAbortSubIndex;
      }
      case od::kTpdo1Map:
      case od::kRpdo1Map: {
        const bool t = index == od::kTpdo1Map;
        if (sub == 0) return value(t ? d_.tmap_n : d_.rmap_n, 1);
        if (sub > 8) return canopen::kAbortSubIndex;
        return value(t ? d_.tmap[sub - 1] : d_.rmap[sub - 1], 4);
      }
      case od::kFaultReaction:
        if (sub == 0) return value(3, 1);
        if (sub == 1) return value(static_cast<std::uint8_t>(d_.reaction), 1);
        if (sub == 2) return value(d_.hold_ms, 2);
        if (sub == 3) return value(static_cast<std::uint16_t>(d_.hold_torque), 2);
        return canopen::kAbortSubIndex;
      case od::kUserTag:
        if (sub != 0) return canopen::kAbortSubIndex;
        std::memcpy(out, d_.tag, d_.tag_len);
        len = d_.tag_len;
        return d_.tag_len == 0 ? canopen::kAbortDeviceState + 2 /* no data */ : 0u;
      case od::kControlword:
        return sub == 0 ? value(d_.cw, 2) : canopen::kAbortSubIndex;
      case od::kStatusword:
        return sub == 0 ? value(canopen::cia402::statusword(d_.state), 2) : canopen::kAbortSubIndex;
      case od::kModesOfOperation:
      case od::kModesDisplay:
        return sub == 0 ? value(static_cast<std::uint8_t>(d_.mode), 1) : canopen::kAbortSubIndex;
      case od::kPositionActual:
        return sub == 0 ? value(static_cast<std::uint32_t>(d_.position), 4)
                        : canopen::kAbortSubIndex;
      case od::kTargetTorque:
        return sub == 0 ? value(static_cast<std::uint16_t>(d_.target), 2) : canopen::kAbortSubIndex;
      case od::kMaxTorque:
        return sub == 0 ? value(d_.max_torque, 2) : canopen::kAbortSubIndex;
      case od::kRatedTorque:
        return sub == 0 ? value(sim_.config_.rated_torque_mnm, 4) : canopen::kAbortSubIndex;
      case od::kTorqueActual:
        return sub == 0 ? value(static_cast<std::uint16_t>(std::lround(d_.torque)), 2)
                        : canopen::kAbortSubIndex;
      default:
        return canopen::kAbortNoObject;
    }
  }

  std::uint32_t write(std::uint16_t index, std::uint8_t sub, const std::uint8_t* data,
                      std::size_t len) noexcept override {
    const auto need = [&](std::size_t n) { return len == n; };
    const std::uint64_t v = get(data, len > 8 ? 8 : len);
    switch (index) {
      case 0x1000:
      case od::kErrorRegister:
      case od::kDeviceName:
      case od::kStatusword:
      case od::kModesDisplay:
      case od::kPositionActual:
      case od::kRatedTorque:
      case od::kTorqueActual:
        return canopen::kAbortReadOnly;
      case od::kConsumerHeartbeat:
        if (sub != 1) return sub == 0 ? canopen::kAbortReadOnly : canopen::kAbortSubIndex;
        if (!need(4)) return canopen::kAbortLength;
        d_.consumer = static_cast<std::uint32_t>(v);
        d_.monitoring = false;
        return 0;
      case od::kProducerHeartbeat:
        if (sub != 0) return canopen::kAbortSubIndex;
        if (!need(2)) return canopen::kAbortLength;
        d_.hb_ms = static_cast<std::uint16_t>(v);
        d_.next_hb = sim_.now_;
        return 0;
      case od::kTpdo1Comm:
      case od::kRpdo1Comm: {
        const bool t = index == od::kTpdo1Comm;
        if (sub == 1) {
          if (!need(4)) return canopen::kAbortLength;
          const auto cob = static_cast<std::uint32_t>(v);
          if ((cob & canopen::kPdoInvalid) == 0 && ((cob & 0x7FF) == 0 || (cob & 0x7FF) > 0x57F)) {
            return canopen::kAbortValueRange;
          }
          (t ? d_.tpdo_cob : d_.rpdo_cob) = cob;
          return 0;
        }
        if (sub == 2) {
          if (!need(1)) return canopen::kAbortLength;
          (t ? d_.tpdo_type : d_.rpdo_type) = static_cast<std::uint8_t>(v);
          return 0;
        }
        return sub == 0 ? canopen::kAbortReadOnly : canopen::kAbortSubIndex;
      }
      case od::kTpdo1Map:
      case od::kRpdo1Map: {
        const bool t = index == od::kTpdo1Map;
        const std::uint32_t cob = t ? d_.tpdo_cob : d_.rpdo_cob;
        if ((cob & canopen::kPdoInvalid) == 0) return canopen::kAbortDeviceState;
        std::uint8_t& n = t ? d_.tmap_n : d_.rmap_n;
        std::uint32_t* map = t ? d_.tmap : d_.rmap;
        if (sub == 0) {
          if (!need(1)) return canopen::kAbortLength;
          if (v > 8) return canopen::kAbortValueRange;
          unsigned bits = 0;
          for (std::uint64_t i = 0; i < v; ++i) bits += map[i] & 0xFF;
          if (bits > 64) return canopen::kAbortPdoLength;
          n = static_cast<std::uint8_t>(v);
          return 0;
        }
        if (sub > 8) return canopen::kAbortSubIndex;
        if (!need(4)) return canopen::kAbortLength;
        if (n != 0) return canopen::kAbortDeviceState;  // sub 0 must be 0 while mapping
        const auto entry = static_cast<std::uint32_t>(v);
        const std::uint16_t obj = static_cast<std::uint16_t>(entry >> 16);
        const bool ok =
            t ? (obj == od::kPositionActual || obj == od::kTorqueActual || obj == od::kStatusword)
              : (obj == od::kTargetTorque || obj == od::kControlword);
        if (!ok) return canopen::kAbortNotMappable;
        map[sub - 1] = entry;
        return 0;
      }
      case od::kFaultReaction:
        if (sub == 1) {
          if (!need(1)) return canopen::kAbortLength;
          if (v > 1) return canopen::kAbortValueRange;
          d_.reaction = static_cast<DriveReaction>(v);
          return 0;
        }
        if (sub == 2 || sub == 3) {
          if (!need(2)) return canopen::kAbortLength;
          if (sub == 2) d_.hold_ms = static_cast<std::uint16_t>(v);
          if (sub == 3) d_.hold_torque = static_cast<std::int16_t>(static_cast<std::uint16_t>(v));
          return 0;
        }
        return sub == 0 ? canopen::kAbortReadOnly : canopen::kAbortSubIndex;
      case od::kUserTag:
        if (sub != 0) return canopen::kAbortSubIndex;
        std::memcpy(d_.tag, data, len);
        d_.tag_len = len;
        return 0;
      case od::kModesOfOperation:
        if (sub != 0) return canopen::kAbortSubIndex;
        if (!need(1)) return canopen::kAbortLength;
        if (static_cast<std::int8_t>(v) != canopen::cia402::kModeCyclicSyncTorque &&
            static_cast<std::int8_t>(v) != 0) {
          return canopen::kAbortValueRange;
        }
        d_.mode = static_cast<std::int8_t>(v);
        return 0;
      case od::kMaxTorque:
        if (sub != 0) return canopen::kAbortSubIndex;
        if (!need(2)) return canopen::kAbortLength;
        d_.max_torque = static_cast<std::uint16_t>(v);
        return 0;
      case od::kControlword:
      case od::kTargetTorque:
        return canopen::kAbortUnsupported;  // through RPDO1 only
      default:
        return canopen::kAbortNoObject;
    }
  }

 private:
  DriveSim& sim_;
  Drive& d_;
};

DriveSim::DriveSim(const Geometry& geometry, const DriveSimConfig& config, CanBus& bus)
    : geometry_(geometry), config_(config), bus_(bus), plant_(geometry, [&] {
        SimDeviceConfig p = config.plant;
        p.encoder_resolution_mm = 1e-6;  // the drive quantises to counts itself
        p.noise_mm = 0.0;
        p.homing_required = false;
        p.inject.clear();
        return p;
      }()) {
  for (int j = 0; j < 8; ++j) {
    if (!(config_.counts_per_mm[j] > 0.0) || !std::isfinite(config_.counts_per_mm[j])) {
      throw ConfigError("drive_sim.counts_per_mm[" + std::to_string(j) + "]", "must be > 0");
    }
    auto* d = new Drive;
    d->index = j;
    d->node = config_.node_ids[j];
    d->sdo.set_node(d->node);
    drives_[j] = d;
    reset_communication(*d, 0);
    d->nmt = NmtState::kBootUp;
    publish(*d);
  }
  plant_.configure();
  (void)ipk(geometry_, plant_.scripted_pose(0.0), ipk_);
}

DriveSim::~DriveSim() {
  for (Drive* d : drives_) delete d;
}

int DriveSim::drive_of_node(std::uint8_t node) const noexcept {
  for (int j = 0; j < 8; ++j)
    if (config_.node_ids[j] == node) return j;
  return -1;
}

void DriveSim::publish(Drive& d) noexcept {
  d.a_state.store(static_cast<std::uint8_t>(d.state));
  d.a_nmt.store(static_cast<std::uint8_t>(d.nmt));
  d.a_target.store(d.commanded());
  d.a_actual.store(static_cast<std::int16_t>(std::lround(d.torque)));
}

DriveStatus DriveSim::status(int drive) const noexcept {
  const Drive& d = *drives_[drive];
  DriveStatus s;
  s.state = static_cast<State>(d.a_state.load());
  s.nmt = static_cast<NmtState>(d.a_nmt.load());
  s.target_torque = d.a_target.load();
  s.actual_torque = d.a_actual.load();
  s.heartbeat_lost = d.a_hb_lost.load();
  s.heartbeat_lost_ns = d.a_hb_lost_ns.load();
  s.last_master_heartbeat_ns = d.a_last_hb.load();
  s.power_off_ns = d.a_power_off.load();
  s.reaction_hold = d.a_hold.load();
  s.last_emcy = d.a_emcy.load();
  return s;
}

double DriveSim::true_length(int cable) const noexcept {
  return true_q_[cable].load();
}

void DriveSim::add_encoder_jump(int cable, std::int32_t counts) noexcept {
  if (cable >= 0 && cable < 8) jump_req_[cable].fetch_add(counts);
}

void DriveSim::inject_drive_fault(int drive, std::uint16_t code, bool persistent) noexcept {
  if (drive < 0 || drive >= 8) return;
  fault_req_[drive].store(code == 0 ? canopen::kEmcyGeneric : code);
  if (persistent) persistent_mask_.fetch_or(static_cast<std::uint8_t>(1u << drive));
}

void DriveSim::set_sdo_abort(std::uint16_t index, std::uint32_t code) noexcept {
  sdo_abort_code_.store(code);
  sdo_abort_.store(code == 0 ? 0u : ((static_cast<std::uint32_t>(index) << 16) | 1u));
}

void DriveSim::send_emcy(Drive& d, std::uint16_t code) noexcept {
  canopen::Emcy e;
  e.code = code;
  e.error_register = d.error_register;
  CanFrame f = canopen::emcy_frame(d.node, e);
  f.stamp_ns = now_;
  if (!silent_) (void)bus_.send(f);
  d.a_emcy.store(code);
}

void DriveSim::reset_communication(Drive& d, std::int64_t now) noexcept {
  d.tpdo_cob = canopen::kPdoInvalid | (canopen::kCobTpdo1 + d.node);
  d.rpdo_cob = canopen::kPdoInvalid | (canopen::kCobRpdo1 + d.node);
  d.tpdo_type = 1;
  d.rpdo_type = 255;
  d.tmap_n = d.rmap_n = 0;
  d.hb_ms = 0;
  d.consumer = 0;
  d.monitoring = false;
  d.nmt = NmtState::kPreOperational;
  d.booted = false;  // the boot-up message goes out at the next tick
  d.next_hb = now;
  d.delayed_n = 0;
}

void DriveSim::enter_fault(Drive& d, std::uint16_t code, std::int64_t now) noexcept {
  const bool was_powered = powered(d.state);
  d.state = State::kFault;
  d.in_hold = false;
  d.error_register |= 0x01;
  if (was_powered && d.a_power_off.load() == 0) d.a_power_off.store(now);
  send_emcy(d, code);
}

void DriveSim::process(std::int64_t now_ns) noexcept {
  CanFrame f;
  while (bus_.receive(f)) {
    const std::int64_t t = f.stamp_ns > now_ ? f.stamp_ns : now_;
    if (!started_) {
      started_ = true;
      last_tick_ = t;
    }
    now_ = t;
    handle(f, now_);
  }
  tick(now_ns > now_ ? now_ns : now_);
  bus_.flush();
  if (answered_sync_) {
    answered_sync_ = false;
    const std::int64_t t = common::monotonic_ns();
    const std::int64_t prev = last_answer_ns_.load(std::memory_order_relaxed);
    // SYNCs queued up meanwhile: the drives, not the master, paused (frozen or starved).
    if (syncs_in_batch_ > 1 && prev != 0 &&
        t - prev > max_answer_gap_ns_.load(std::memory_order_relaxed)) {
      max_answer_gap_ns_.store(t - prev, std::memory_order_relaxed);
    }
    syncs_in_batch_ = 0;
    last_answer_ns_.store(t, std::memory_order_release);
  }
}

void DriveSim::handle(const CanFrame& f, std::int64_t now) noexcept {
  if (silent_) return;  // bus-off: nothing arrives
  if (f.error() || f.extended()) return;
  const std::uint32_t cob = f.cob();
  if (cob == canopen::kCobNmt) {
    on_nmt(f, now);
    return;
  }
  if (cob == canopen::kCobSync) {
    on_sync(now);
    return;
  }
  if (cob >= canopen::kCobHeartbeat + 1 && cob <= canopen::kCobHeartbeat + 127) {
    const auto node = static_cast<std::uint8_t>(cob - canopen::kCobHeartbeat);
    for (Drive* d : drives_) {
      if (d->consumer != 0 && ((d->consumer >> 16) & 0x7F) == node &&
          canopen::decode_heartbeat(f) != NmtState::kUnknown) {
        d->last_master_hb = now;
        d->monitoring = true;
        d->a_last_hb.store(now);
      }
    }
    return;
  }
  if (cob >= canopen::kCobSdoRx + 1 && cob <= canopen::kCobSdoRx + 127) {
    const int j = drive_of_node(static_cast<std::uint8_t>(cob - canopen::kCobSdoRx));
    if (j < 0) return;
    Drive& d = *drives_[j];
    if (d.nmt == NmtState::kStopped || sdo_silent_.load()) return;
    const std::uint32_t abort = sdo_abort_.load();
    if (abort != 0 && f.len == 8) {
      const auto index = static_cast<std::uint16_t>(f.data[1] | (f.data[2] << 8));
      const auto want = static_cast<std::uint16_t>(abort >> 16);
      if ((want == 0 || want == index) && (f.data[0] & 0xE0) != 0x80 &&
          ((f.data[0] & 0xE0) == 0x20 || (f.data[0] & 0xE0) == 0x40)) {
        std::uint8_t a[8] = {0x80, f.data[1], f.data[2], f.data[3]};
        put(a + 4, sdo_abort_code_.load(), 4);
        CanFrame r = make_frame(canopen::kCobSdoTx + d.node, a, 8);
        r.stamp_ns = now;
        (void)bus_.send(r);
        return;
      }
    }
    Od dict(*this, d);
    CanFrame r;
    if (d.sdo.on_request(f, dict, r)) {
      r.stamp_ns = now;
      (void)bus_.send(r);
    }
    return;
  }
  for (Drive* d : drives_) {
    if (d->nmt != NmtState::kOperational || !d->rpdo_mapped()) continue;
    if (cob != (d->rpdo_cob & 0x7FF)) continue;
    canopen::Rpdo1 r;
    if (!canopen::decode_rpdo1(f, r)) {
      bad_frames_.fetch_add(1);
      return;
    }
    rpdos_.fetch_add(1);
    d->target = r.target_torque;
    const std::uint16_t prev = d->cw;
    d->cw = r.controlword;
    const bool reset_edge = (r.controlword & 0x80) != 0 && (prev & 0x80) == 0;
    if (d->state == State::kFault && reset_edge) {
      const bool persistent = (persistent_mask_.load() & (1u << d->index)) != 0;
      if (!ignore_reset_.load() && !persistent) {
        d->state = State::kSwitchOnDisabled;
        d->error_register = 0;
        d->a_power_off.store(0);
        send_emcy(*d, canopen::kEmcyNoError);
      }
    } else if (d->state != State::kFault) {
      State next = canopen::cia402::apply_controlword(d->state, r.controlword, prev);
      if (next == State::kOperationEnabled && d->mode != canopen::cia402::kModeCyclicSyncTorque) {
        next = d->state;  // CST mode not selected: no torque mode to enable
      }
      const bool up = level(next) > level(d->state);
      const bool down = level(next) < level(d->state) || next == State::kQuickStopActive;
      if ((up && ignore_up_.load()) || (down && ignore_down_.load())) next = d->state;
      if (next == State::kQuickStopActive && d->state == State::kOperationEnabled) {
        d->in_hold = false;  // commanded quick stop: stop, then switch on disabled (tick)
        d->hold_until = now;
      }
      d->state = next;
    }
    publish(*d);
    return;
  }
  // Frames of other nodes on the bus (TPDO/EMCY/heartbeat of others): not ours.
}

void DriveSim::on_nmt(const CanFrame& f, std::int64_t now) noexcept {
  if (f.len != 2) {
    bad_frames_.fetch_add(1);
    return;
  }
  const auto cmd = static_cast<canopen::NmtCommand>(f.data[0]);
  for (Drive* d : drives_) {
    if (f.data[1] != 0 && f.data[1] != d->node) continue;
    const NmtState before = d->nmt;
    switch (cmd) {
      case canopen::NmtCommand::kStart:
        d->nmt = NmtState::kOperational;
        break;
      case canopen::NmtCommand::kStop:
        d->nmt = NmtState::kStopped;
        break;
      case canopen::NmtCommand::kPreOperational:
        d->nmt = NmtState::kPreOperational;
        break;
      case canopen::NmtCommand::kResetNode:
        d->state = State::kSwitchOnDisabled;
        d->mode = 0;
        d->target = 0;
        d->cw = 0;
        reset_communication(*d, now);
        break;
      case canopen::NmtCommand::kResetCommunication:
        reset_communication(*d, now);
        break;
    }
    // A changed state is reported at once (then with the producer period).
    if (d->booted && d->nmt != before && d->hb_ms > 0 && !silent_) {
      CanFrame h = canopen::heartbeat_frame(d->node, d->nmt);
      h.stamp_ns = now;
      (void)bus_.send(h);
      d->next_hb = now + d->hb_ms * kMs;
    }
    publish(*d);
  }
}

void DriveSim::on_sync(std::int64_t now) noexcept {
  syncs_.fetch_add(1);
  last_sync_rx_ns_.store(now, std::memory_order_relaxed);
  answered_sync_ = true;
  ++syncs_in_batch_;
  // The operator's hand at this SYNC and its IPK lengths (the plant's pose script; no statics:
  // the drives only measure lengths).
  if (plant_start_ns_ < 0) plant_start_ns_ = now;
  const double t = 1e-9 * static_cast<double>(now - plant_start_ns_);
  IpkResult r;
  if (ipk(geometry_, plant_.scripted_pose(t), r) == Status::kOk) ipk_ = r;  // else the last ones
  const Vec8& q = ipk_.q;
  const std::uint8_t drop = drop_tpdo_.load();
  const int delay = tpdo_delay_.load();
  for (Drive* d : drives_) {
    const int j = d->index;
    true_q_[j].store(q[j]);
    d->jump += jump_req_[j].exchange(0);
    const double counts =
        q[j] * config_.counts_per_mm[j] + static_cast<double>(config_.count_offset[j]);
    d->position = static_cast<std::int32_t>(std::llround(counts)) + d->jump;
    if (d->nmt != NmtState::kOperational || !d->tpdo_mapped()) continue;
    canopen::Tpdo1 t;
    t.position = d->position;
    t.torque = static_cast<std::int16_t>(std::lround(d->torque));
    t.statusword = canopen::cia402::statusword(d->state);
    if (d->delayed_n < 9) d->delayed[d->delayed_n++] = t;
    if (d->delayed_n <= delay) continue;
    const canopen::Tpdo1 out = d->delayed[0];
    for (int k = 1; k < d->delayed_n; ++k) d->delayed[k - 1] = d->delayed[k];
    --d->delayed_n;
    if ((drop & (1u << j)) != 0) continue;
    CanFrame f = canopen::encode_tpdo1(d->tpdo_cob & 0x7FF, out);
    f.stamp_ns = now;
    (void)bus_.send(f);
  }
}

void DriveSim::tick(std::int64_t now_ns) noexcept {
  if (now_ns < now_) now_ns = now_;
  now_ = now_ns;
  if (!started_) {
    started_ = true;
    last_tick_ = now_ns;
  }
  const double dt = 1e-9 * static_cast<double>(now_ns - last_tick_);
  last_tick_ = now_ns;

  // Bus-off requests.
  const int off = bus_off_req_.exchange(-1);
  if (off == 2) {
    CanFrame e;
    e.id = kErrFlag | kErrClassBusOff;
    e.len = 8;
    e.stamp_ns = now_ns;
    (void)bus_.send(e);
    e.id = kErrFlag | kErrClassRestarted;
    (void)bus_.send(e);
  } else if (off == 1 && !silent_) {
    CanFrame e;
    e.id = kErrFlag | kErrClassBusOff;
    e.len = 8;
    e.stamp_ns = now_ns;
    (void)bus_.send(e);
    silent_ = true;
  } else if (off == 0 && silent_) {
    silent_ = false;
    CanFrame e;
    e.id = kErrFlag | kErrClassRestarted;
    e.len = 8;
    e.stamp_ns = now_ns;
    (void)bus_.send(e);
  }

  const std::uint8_t hb_stop = hb_stopped_.load();
  const std::uint8_t quick_stop = quick_stop_req_.exchange(0);
  const double alpha = config_.torque_time_constant_s > 0.0
                           ? 1.0 - std::exp(-dt / config_.torque_time_constant_s)
                           : 1.0;
  for (Drive* d : drives_) {
    // Injected drive faults.
    const std::uint16_t code = fault_req_[d->index].exchange(0);
    if (code != 0) enter_fault(*d, code, now_ns);
    if ((quick_stop & (1u << d->index)) != 0 && d->state == State::kOperationEnabled) {
      d->state = State::kQuickStopActive;  // a local quick stop: stays until a controlword
      d->in_hold = false;
      d->hold_until = std::numeric_limits<std::int64_t>::max();
    }
    // A persistent cause keeps a reset drive in fault.
    // Boot-up and heartbeat producer.
    if (!silent_ && !d->booted) {
      CanFrame b = canopen::heartbeat_frame(d->node, NmtState::kBootUp);
      b.stamp_ns = now_ns;
      (void)bus_.send(b);
      d->booted = true;
      d->next_hb = now_ns + d->hb_ms * kMs;
    }
    if (!silent_ && d->hb_ms > 0 && now_ns >= d->next_hb && (hb_stop & (1u << d->index)) == 0) {
      CanFrame h = canopen::heartbeat_frame(d->node, d->nmt);
      h.stamp_ns = now_ns;
      (void)bus_.send(h);
      d->next_hb = now_ns + d->hb_ms * kMs;
    }
    // The master's heartbeat (CiA 301 consumer, 0x1016).
    const std::int64_t timeout = static_cast<std::int64_t>(d->consumer & 0xFFFF) * kMs;
    if (d->monitoring && timeout > 0 && now_ns - d->last_master_hb > timeout) {
      d->monitoring = false;  // one event per loss
      d->a_hb_lost.store(true);
      d->a_hb_lost_ns.store(now_ns);
      if (d->state == State::kOperationEnabled && d->reaction == DriveReaction::kQuickStopHold) {
        d->state = State::kQuickStopActive;
        d->in_hold = true;
        d->hold_until = now_ns + d->hold_ms * kMs;
        d->a_hold.store(true);
        d->error_register |= 0x10;  // communication error
        send_emcy(*d, canopen::kEmcyHeartbeat);
      } else {
        d->error_register |= 0x10;
        enter_fault(*d, canopen::kEmcyHeartbeat, now_ns);
      }
    }
    // Quick stop: hold, then power off.
    if (d->state == State::kQuickStopActive && now_ns >= d->hold_until) {
      if (d->in_hold) {
        enter_fault(*d, canopen::kEmcyHeartbeat, now_ns);  // the reaction ends in fault
      } else {
        d->state = State::kSwitchOnDisabled;
      }
      d->in_hold = false;
    }
    // Not ready to switch on: the drive's self test passes at once.
    if (d->state == State::kNotReadyToSwitchOn) d->state = State::kSwitchOnDisabled;
    if (d->state == State::kFaultReactionActive) d->state = State::kFault;
    // First-order torque response.
    d->torque += (static_cast<double>(d->commanded()) - d->torque) * alpha;
    publish(*d);
  }
}

std::string DriveSim::status_json() const {
  std::ostringstream o;
  o << "{\"syncs\":" << syncs() << ",\"rpdos\":" << rpdos() << ",\"bad_frames\":" << bad_frames()
    << ",\"max_answer_gap_ns\":" << max_answer_gap_ns() << ",\"drives\":[";
  for (int j = 0; j < 8; ++j) {
    const DriveStatus s = status(j);
    o << (j ? "," : "") << "{\"node\":" << static_cast<int>(node_id(j)) << ",\"state\":\""
      << canopen::cia402::to_string(s.state) << "\",\"nmt\":\"" << canopen::to_string(s.nmt)
      << "\",\"target_torque\":" << s.target_torque << ",\"actual_torque\":" << s.actual_torque
      << ",\"heartbeat_lost\":" << (s.heartbeat_lost ? "true" : "false")
      << ",\"heartbeat_lost_ns\":" << s.heartbeat_lost_ns
      << ",\"last_master_heartbeat_ns\":" << s.last_master_heartbeat_ns
      << ",\"power_off_ns\":" << s.power_off_ns
      << ",\"reaction_hold\":" << (s.reaction_hold ? "true" : "false")
      << ",\"last_emcy\":" << s.last_emcy << "}";
  }
  o << "]}";
  return o.str();
}

void drive_sim_wait(const DriveSim& sim, CanBus& bus, std::int64_t period_ns, std::int64_t spin_ns,
                    std::int64_t idle_ns) noexcept {
  const std::int64_t sync = sim.last_sync_rx_ns();
  if (spin_ns > 0 && sync > 0 && period_ns > 0) {
    const std::int64_t now = common::monotonic_ns();
    // The next SYNC is due one period after the last (the master's period), give or take its
    // wake-up jitter: busy-poll around then; before, block until the window opens.
    std::int64_t from = sync + period_ns - spin_ns;
    if (now >= from + 2 * spin_ns) {  // the SYNC did not come: the window of the one after
      from += ((now - from) / period_ns) * period_ns;
      if (now >= from + 2 * spin_ns) from += period_ns;
    }
    if (now >= from) return;  // in the window: the caller polls again at once
    bus.wait_until(std::min(from, now + idle_ns));
    return;
  }
  bus.wait(idle_ns);
}

DriveSimThread::DriveSimThread(DriveSim& sim, CanBus& bus, const DriveSimThreadOptions& options)
    : sim_(sim), bus_(bus), options_(options) {
  thread_ = std::thread([this] {
    report_ = common::apply_realtime(options_.realtime);
    started_.store(true);
    while (!stop_.load(std::memory_order_relaxed)) {
      sim_.process(common::monotonic_ns());
      drive_sim_wait(sim_, bus_, options_.period_ns, options_.spin_ns, options_.idle_wait_ns);
    }
  });
  while (!started_.load()) std::this_thread::yield();
}

DriveSimThread::~DriveSimThread() {
  stop();
}

void DriveSimThread::stop() noexcept {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

common::RealtimeReport DriveSimThread::report() const noexcept {
  return report_;
}

std::string DriveSimThread::refusals() const {
  return common::describe_refusals(options_.realtime, report_);
}

}  // namespace cdhd::device::can

namespace cdhd::device {

can::DriveSimConfig drive_sim_config(const CanDeviceConfig& c) {
  can::DriveSimConfig d;
  for (int j = 0; j < 8; ++j) {
    d.node_ids[j] = static_cast<std::uint8_t>(c.cables[j].node_id);
    d.counts_per_mm[j] = c.cables[j].counts_per_mm();
    d.count_offset[j] = static_cast<std::int64_t>(std::llround(c.cables[j].zero_offset_counts));
  }
  return d;
}

}  // namespace cdhd::device
