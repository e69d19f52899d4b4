// The CAN-backed device: CANopen CiA 402 drives behind the Device lifecycle.
#include "cdhd/device/can_device.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <functional>
#include <mutex>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "cdhd/common/clock.hpp"
#include "cdhd/common/yaml_binding.hpp"
#include "cdhd/device/backend_rules.hpp"
#include "cdhd/device/model.hpp"

namespace cdhd::device {

using can::CanFrame;
using canopen::NmtState;
using canopen::SdoClient;
using canopen::cia402::State;
namespace od = canopen::od;
namespace cia402 = canopen::cia402;

namespace {
constexpr const char* kWhere = "device.can";  // the config section, named in errors
constexpr std::int64_t to_ns(double s) {
  return static_cast<std::int64_t>(s * 1e9 + (s >= 0 ? 0.5 : -0.5));
}
constexpr int kKindTpdo = 1;
constexpr int kKindEmcy = 2;
constexpr int kKindSdo = 3;
constexpr int kKindHeartbeat = 4;

std::uint32_t crc32(const std::string& s) noexcept {
  std::uint32_t c = 0xFFFFFFFFu;
  for (unsigned char ch : s) {
    c ^= ch;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

std::int64_t default_clock() {
  return common::monotonic_ns();
}

std::string hex(std::uint32_t v, int digits) {
  char b[16];
  std::snprintf(b, sizeof(b), "0x%0*X", digits, v);
  return b;
}
}  // namespace

// --- Scaling ---

double CanCableConfig::counts_per_mm() const noexcept {
  return counts_per_rev * gear_ratio / (2.0 * std::numbers::pi * drum_radius_mm);
}
double CanCableConfig::torque_mnm(double tension) const noexcept {
  return tension * drum_radius_mm / (gear_ratio * efficiency);
}
double CanCableConfig::tension_n(double torque) const noexcept {
  return torque * (gear_ratio * efficiency) / drum_radius_mm;
}

// --- Offsets file ---

std::string format_offsets_file(const HomingOffsets& o) {
  std::ostringstream s;
  s << "# cdhd CAN homing offsets (docs/can.md): encoder counts at zero cable length\n";
  s << "version 1\n";
  s << "geometry " << o.geometry << "\n";
  char b[64];
  for (int j = 0; j < 8; ++j) {
    std::snprintf(b, sizeof(b), "offset %d %.17g\n", j + 1, o.zero_offset_counts[j]);
    s << b;
  }
  const std::string body = s.str();
  std::snprintf(b, sizeof(b), "crc32 %08x\n", crc32(body));
  return body + b;
}

bool parse_offsets_file(const std::string& text, HomingOffsets& out, std::string& why) {
  const auto pos = text.rfind("crc32 ");
  if (pos == std::string::npos) {
    why = "no crc32 line";
    return false;
  }
  const std::string body = text.substr(0, pos);
  unsigned long crc = 0;
  if (std::sscanf(text.c_str() + pos, "crc32 %lx", &crc) != 1 || crc != crc32(body)) {
    why = "checksum mismatch (the file was changed or truncated)";
    return false;
  }
  std::istringstream in(body);
  std::string line;
  bool version = false;
  std::array<bool, 8> seen{};
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream l(line);
    std::string key;
    l >> key;
    if (key == "version") {
      int v = 0;
      l >> v;
      if (v != 1) {
        why = "unsupported version " + std::to_string(v);
        return false;
      }
      version = true;
    } else if (key == "geometry") {
      std::getline(l >> std::ws, out.geometry);
    } else if (key == "offset") {
      int j = 0;
      double v = 0;
      if (!(l >> j >> v) || j < 1 || j > 8 || !std::isfinite(v)) {
        why = "bad offset line '" + line + "'";
        return false;
      }
      out.zero_offset_counts[j - 1] = v;
      seen[j - 1] = true;
    } else {
      why = "unknown line '" + line + "'";
      return false;
    }
  }
  if (!version) {
    why = "no version line";
    return false;
  }
  for (int j = 0; j < 8; ++j) {
    if (!seen[j]) {
      why = "no offset for cable " + std::to_string(j + 1);
      return false;
    }
  }
  return true;
}

// --- The device ---

enum class CanDevice::Step : std::uint8_t {
  kNone,
  kActMode,
  kActPower,
  kDeactPower,
  kHomeCollect,
  kClearReset,
  kClearConfirm,
};

struct CanDevice::Node {
  std::uint8_t id = 0;
  std::uint32_t tpdo_cob = 0;
  std::uint32_t rpdo_cob = 0;
  double cpm = 1.0;
  double rated_mnm = 1000.0;
  SdoClient sdo;
  canopen::Tpdo1 tpdo;
  bool have_tpdo = false;
  bool fresh = false;
  std::int32_t prev_position = 0;
  std::int64_t prev_ns = 0;
  bool have_prev = false;
  State state = State::kNotReadyToSwitchOn;
  bool faulted = false;  // an EMCY or a Fault statusword since the last clear: not held
  NmtState nmt = NmtState::kUnknown;
  bool hb_seen = false;
  bool booted = false;
  std::int64_t last_hb_ns = 0;
  std::uint16_t last_cw = 0;
  std::uint64_t tpdo_count = 0;
  std::uint64_t tpdo_mark = 0;  // tpdo_count at the start of a transition
  std::string name;
};

struct CanDevice::Persister {
  std::string path;
  std::string geometry;
  std::mutex mutex;  // guards only the file thread's wake-up, never taken by the loop
  std::atomic<bool> request{false};
  std::atomic<bool> stop{false};
  std::array<double, 8> offsets{};
  std::atomic<std::uint64_t> written{0};
  std::atomic<bool> failed{false};
  std::thread thread;

  Persister(std::string p, std::string g) : path(std::move(p)), geometry(std::move(g)) {
    thread = std::thread([this] { run(); });
  }
  ~Persister() {
    stop.store(true);
    if (thread.joinable()) thread.join();
  }
  void run() {
    while (!stop.load()) {
      if (request.exchange(false, std::memory_order_acq_rel)) {
        HomingOffsets o;
        o.geometry = geometry;
        o.zero_offset_counts = offsets;
        const std::string tmp = path + ".tmp";
        std::ofstream f(tmp, std::ios::trunc);
        f << format_offsets_file(o);
        f.close();
        if (!f || std::rename(tmp.c_str(), path.c_str()) != 0) {
          failed.store(true);
        } else {
          written.fetch_add(1);
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
};

CanDevice::CanDevice(const Geometry& geometry, const CanDeviceConfig& config)
    : CanDevice(geometry, config, Options{}) {}

CanDevice::CanDevice(const Geometry& geometry, const CanDeviceConfig& config, Options options)
    : BackendBase(geometry),
      config_(config),
      bus_(std::move(options.bus)),
      clock_(options.clock != nullptr ? options.clock : &default_clock) {
  const std::string w = "can.";
  std::array<int, 2048> owner{};
  owner.fill(-1);
  for (int j = 0; j < 8; ++j) {
    const CanCableConfig& c = config_.cables[j];
    const std::string f = w + "cables[" + std::to_string(j) + "]";
    if (c.node_id < 1 || c.node_id > 127) throw ConfigError(f + ".node_id", "must be in 1..127");
    if (c.node_id == config_.master_node_id) {
      throw ConfigError(f + ".node_id", "equals master_node_id " + std::to_string(c.node_id));
    }
    if (!(c.drum_radius_mm > 0) || !(c.counts_per_rev > 0) || !(c.gear_ratio > 0)) {
      throw ConfigError(f, "drum_radius_mm, counts_per_rev and gear_ratio must be > 0");
    }
    if (!(c.efficiency > 0 && c.efficiency <= 1))
      throw ConfigError(f + ".efficiency", "must be in (0, 1]");
    nodes_[j] = std::make_unique<Node>();
    Node* n = nodes_[j].get();
    n->id = static_cast<std::uint8_t>(c.node_id);
    n->tpdo_cob =
        c.tpdo_cob != 0 ? static_cast<std::uint32_t>(c.tpdo_cob) : canopen::kCobTpdo1 + n->id;
    n->rpdo_cob =
        c.rpdo_cob != 0 ? static_cast<std::uint32_t>(c.rpdo_cob) : canopen::kCobRpdo1 + n->id;
    n->cpm = c.counts_per_mm();
    n->sdo.set_node(n->id);
    const std::pair<std::uint32_t, const char*> cobs[] = {
        {n->tpdo_cob, "tpdo_cob"},
        {n->rpdo_cob, "rpdo_cob"},
        {canopen::kCobEmcy + n->id, "node_id (EMCY)"},
        {canopen::kCobSdoTx + n->id, "node_id (SDO)"},
        {canopen::kCobSdoRx + n->id, "node_id (SDO)"},
        {canopen::kCobHeartbeat + n->id, "node_id (heartbeat)"}};
    for (const auto& [cob, name] : cobs) {
      if (cob == 0 || cob > 0x7FF || cob == canopen::kCobSync) {
        throw ConfigError(f + "." + name, "COB-ID " + hex(cob, 3) + " is not a usable 11-bit id");
      }
      if (owner[cob] >= 0 && owner[cob] != j) {
        throw ConfigError(f + "." + name, "COB-ID " + hex(cob, 3) + " is also used by cables[" +
                                              std::to_string(owner[cob]) + "]");
      }
      owner[cob] = j;
    }
  }
  if (config_.master_node_id < 1 || config_.master_node_id > 127) {
    throw ConfigError(w + "master_node_id", "must be in 1..127");
  }
  for (auto& k : cob_kind_) k = -1;
  for (int j = 0; j < 8; ++j) {
    const Node& n = *nodes_[j];
    cob_kind_[n.tpdo_cob] = static_cast<std::int16_t>((kKindTpdo << 8) | j);
    cob_kind_[canopen::kCobEmcy + n.id] = static_cast<std::int16_t>((kKindEmcy << 8) | j);
    cob_kind_[canopen::kCobSdoTx + n.id] = static_cast<std::int16_t>((kKindSdo << 8) | j);
    cob_kind_[canopen::kCobHeartbeat + n.id] = static_cast<std::int16_t>((kKindHeartbeat << 8) | j);
  }
  if (!(config_.tpdo_gap_window_s >= 0.0 && config_.tpdo_gap_window_s <= kMaxTpdoGapWindowS)) {
    throw ConfigError(w + "tpdo_gap_window_s",
                      "must be in [0, " + std::to_string(kMaxTpdoGapWindowS) + "] s");
  }
  if (!(config_.tpdo_gap_window_s < config_.drive_consumer_timeout_s)) {
    throw ConfigError(w + "tpdo_gap_window_s",
                      "must be below drive_consumer_timeout_s (" +
                          std::to_string(config_.drive_consumer_timeout_s) +
                          " s): the master names a dead bus before the drives react on their own");
  }
  if (!(config_.homing_max_spread_mm > 0))
    throw ConfigError(w + "homing.max_spread_mm", "must be > 0");

  calibration_pose_ =
      config_.calibration_pose_from_geometry ? centre_pose(geometry_) : config_.calibration_pose;
  IpkResult kin;
  const Status s = ipk(geometry_, calibration_pose_, kin);
  if (s != Status::kOk) {
    throw ConfigError(w + "homing.calibration_pose",
                      std::string("has no valid IPK (") + to_string(s) + ")");
  }
  calibration_q_ = kin.q;

  set_common_spec(config_);
  double res = 0;
  for (const auto& n : nodes_) res = std::max(res, 1.0 / n->cpm);
  spec_.encoder_resolution_mm = res;
  spec_.reading_gap_ns = to_ns(config_.tpdo_gap_window_s);
  for (int j = 0; j < 8; ++j) offsets_[j] = config_.cables[j].zero_offset_counts;
  if (!config_.offsets_file.empty()) {
    persister_ = std::make_unique<Persister>(config_.offsets_file, geometry_.spec().name);
  }
}

CanDevice::~CanDevice() {
  if (bus_ && configured_) {
    // Leave the drives without power and stopped: the CiA 402 safe side.
    for (int j = 0; j < 8; ++j) send_rpdo(j, 0, cia402::kCwDisableVoltage);
    bus_->flush();
  }
}

canopen::cia402::State CanDevice::drive_state(int cable) const noexcept {
  return nodes_[cable]->state;
}

void CanDevice::set_bus_log_enabled(bool on) noexcept {
  if (log_) log_->set_enabled(on);
}

bool CanDevice::bus_log_enabled() const noexcept {
  return log_ && log_->enabled();
}

std::uint64_t CanDevice::bus_log_written() const noexcept {
  return log_ ? log_->written() : 0;
}

std::uint32_t CanDevice::faults() const noexcept {
  return latched_ | (frame_lost_now_ ? kFaultEncoderFrameLost : kFaultNone);
}

void CanDevice::latch(std::uint32_t bit, int cable, std::uint32_t code, const char* what,
                      const char* detail, std::int64_t now_ns) noexcept {
  if ((latched_ & bit) == 0 && fault_info_.bit == kFaultNone) {
    fault_info_ = CanFaultInfo{bit, cable, code, what, detail, now_ns};
  }
  latched_ |= bit;
}

std::string CanDevice::fault_text() const {
  if (fault_info_.bit == kFaultNone) return "";
  std::string s = std::string(fault_name(fault_info_.bit)) + ": " + fault_info_.what;
  if (fault_info_.code != 0)
    s += " " + hex(fault_info_.code, fault_info_.bit == kFaultDrive ? 4 : 8);
  if (fault_info_.detail[0] != '\0') s += std::string(" (") + fault_info_.detail + ")";
  if (fault_info_.cable >= 0) {
    s += " on cable " + std::to_string(fault_info_.cable + 1) + " (node " +
         std::to_string(nodes_[fault_info_.cable]->id) + ")";
  }
  return s;
}

std::int16_t CanDevice::torque_per_mille(int cable, double tension) const noexcept {
  const double mnm = config_.cables[cable].torque_mnm(tension);
  const double pm = mnm * 1000.0 / nodes_[cable]->rated_mnm;
  const double c = std::clamp(pm, -32767.0, 32767.0);
  return static_cast<std::int16_t>(std::lround(c));
}

void CanDevice::send_tension(int cable, double tension) noexcept {
  send_rpdo(cable, torque_per_mille(cable, tension), cia402::kCwEnableOperation);
}

void CanDevice::hold_t_min() noexcept {
  // The drives whose statusword of this cycle's SYNC says operation enabled and which reported
  // no fault: a drive in Fault (or with an EMCY whose statusword is still on its way) has no
  // power, one in its own quick stop reaction must not be enabled again (an "enable operation"
  // would take it out of the quick stop), and one that did not answer this SYNC (bus-off, lost
  // TPDO) is in a state we do not know.
  std::uint8_t mask = 0;
  for (int j = 0; j < 8; ++j) {
    const Node& n = *nodes_[j];
    if (!n.fresh || n.faulted || n.state != State::kOperationEnabled) continue;
    send_tension(j, spec_.t_min);  // the scaling and limits of every command
    mask = static_cast<std::uint8_t>(mask | (1u << j));
  }
  held_mask_ = mask;
  if (mask != 0) ++counters_.hold_cycles;
}

void CanDevice::send_rpdo(int cable, std::int16_t torque, std::uint16_t cw) noexcept {
  Node& n = *nodes_[cable];
  canopen::Rpdo1 r{torque, cw};
  CanFrame f = canopen::encode_rpdo1(n.rpdo_cob, r);
  f.stamp_ns = last_now_;
  n.last_cw = cw;
  (void)bus_->send(f);
  ++counters_.rpdos;
}

void CanDevice::dispatch(const CanFrame& f, std::int64_t now_ns) noexcept {
  if (f.error()) {
    if ((f.id & can::kErrClassBusOff) != 0) {
      bus_off_present_ = true;
      latch(kFaultBusOff, -1, f.id & can::kEffMask, "bus-off", "the CAN controller left the bus",
            now_ns);
    }
    if ((f.id & can::kErrClassRestarted) != 0) bus_off_present_ = false;
    return;
  }
  if (f.extended()) {
    ++counters_.unknown_frames;
    return;
  }
  const std::int16_t k = cob_kind_[f.cob()];
  if (k < 0) {
    ++counters_.unknown_frames;
    return;
  }
  const int j = k & 0xFF;
  Node& n = *nodes_[j];
  switch (k >> 8) {
    case kKindTpdo: {
      canopen::Tpdo1 t;
      if (!canopen::decode_tpdo1(f, t)) {
        ++counters_.bad_frames;
        return;
      }
      ++counters_.tpdos;
      if (n.have_prev && config_.encoder_jump_mm > 0.0 && homed_) {
        // encoder_jump_mm per period: a late cycle (a stalled loop) allows proportionally more.
        const double step = std::abs(static_cast<double>(t.position) - n.prev_position) / n.cpm;
        const double periods =
            static_cast<double>(now_ns - n.prev_ns) / static_cast<double>(spec_.read_period_ns);
        if (step > config_.encoder_jump_mm * std::max(1.0, periods)) {
          latch(kFaultEncoderJump, j, 0, "encoder jump", "position step above encoder_jump_mm",
                now_ns);
        }
      }
      n.prev_position = t.position;
      n.prev_ns = now_ns;
      n.have_prev = true;
      n.tpdo = t;
      n.have_tpdo = true;
      ++n.tpdo_count;
      n.fresh = true;
      n.state = cia402::decode(t.statusword);
      if (configured_ && (n.state == State::kFault || n.state == State::kFaultReactionActive)) {
        n.faulted = true;
        latch(kFaultDrive, j, 0, "drive in fault state", "CiA 402 statusword", now_ns);
      }
      if (enabled_ && n.state != State::kOperationEnabled) enabled_ = false;  // power is gone
      return;
    }
    case kKindEmcy: {
      canopen::Emcy e;
      if (!canopen::decode_emcy(f, e)) {
        ++counters_.bad_frames;
        return;
      }
      ++counters_.emcys;
      if (e.code != canopen::kEmcyNoError) {
        n.faulted = true;
        latch(kFaultDrive, j, e.code, "EMCY", canopen::emcy_code_name(e.code), now_ns);
      }
      return;
    }
    case kKindSdo:
      (void)n.sdo.on_frame(*bus_, f, now_ns);
      return;
    case kKindHeartbeat: {
      const NmtState s = canopen::decode_heartbeat(f);
      if (s == NmtState::kUnknown) {
        ++counters_.bad_frames;
        return;
      }
      if (s == NmtState::kBootUp) n.booted = true;
      n.nmt = s;
      n.hb_seen = true;
      n.last_hb_ns = now_ns;
      if (configured_ && s != NmtState::kOperational) {
        latch(kFaultCommunication, j, static_cast<std::uint32_t>(s), "drive left NMT operational",
              canopen::to_string(s), now_ns);
      }
      return;
    }
    default:
      ++counters_.unknown_frames;
  }
}

void CanDevice::drain(std::int64_t now_ns) noexcept {
  CanFrame f;
  while (bus_->receive(f)) dispatch(f, now_ns);
}

void CanDevice::service() noexcept {
  if (bus_) drain(last_now_);
}

bool CanDevice::all_fresh() const noexcept {
  for (const auto& n : nodes_)
    if (!n->fresh) return false;
  return true;
}

Vec8 CanDevice::lengths(const std::array<double, 8>& offsets) const noexcept {
  Vec8 q;
  for (int j = 0; j < 8; ++j) {
    q[j] = (static_cast<double>(nodes_[j]->tpdo.position) - offsets[j]) / nodes_[j]->cpm;
  }
  return q;
}

// --- Configure time ---

bool CanDevice::pump_until(const std::function<bool()>& done, double timeout_s) {
  const std::int64_t wall_end = common::monotonic_ns() + to_ns(timeout_s);
  for (;;) {
    const std::int64_t now = clock_();
    last_now_ = now;
    drain(now);
    for (const auto& n : nodes_) n->sdo.poll(*bus_, now);
    bus_->flush();
    if (done()) return true;
    if (common::monotonic_ns() > wall_end) return false;
    bus_->wait(200'000);
  }
}

void CanDevice::configure() {
  open_bus();
  configured_ = false;
  enabled_ = false;
  powered_ = false;
  held_mask_ = 0;
  latched_ = kFaultNone;
  fault_info_ = CanFaultInfo{};
  bus_off_present_ = false;
  boot_drives();
  configure_drives();
  start_drives();
  for (int j = 0; j < 8; ++j) t_min_torque_[j] = torque_per_mille(j, spec_.t_min);

  validate_offsets_file();
  tracker_.reset();
  step_ = Step::kNone;
  frame_lost_now_ = false;
  gap_cycles_ = 0;
  for (const auto& n : nodes_) n->faulted = false;
  configured_ = true;
}

std::string CanDevice::bus_name() const {
  return config_.bus.empty() ? std::string(bus_->kind()) : config_.bus;
}

std::string CanDevice::node_ids(const std::function<bool(const Node&)>& bad) const {
  std::string s;
  for (const auto& n : nodes_)
    if (bad(*n)) s += (s.empty() ? "" : ", ") + std::to_string(n->id);
  return s;
}

void CanDevice::open_bus() {
  if (!bus_) {
    if (config_.bus.empty()) {
      throw ConfigError("device.can.bus",
                        "no CAN bus: give the device URI an address "
                        "(can:udp://127.0.0.1:47000, can:socketcan:can0) or set bus");
    }
    bus_ = can::open_can_bus(config_.bus);  // throws with the reason (AF_CAN missing, ...)
  }
  if (!config_.bus_log.empty() && !log_) {
    log_ = std::make_unique<can::CanLog>(config_.bus_log,
                                         std::string(bus_->kind()) == "socketcan" ? "can0" : "udp0",
                                         config_.bus_log_enabled);
    bus_->set_log(log_.get());
  }
}

void CanDevice::boot_drives() {
  // NMT: reset communication of every drive, wait for the boot-up messages.
  for (const auto& n : nodes_) {
    n->booted = false;
    n->hb_seen = false;
    n->have_tpdo = n->have_prev = false;
    n->sdo.reset();
  }
  CanFrame nmt = canopen::nmt_frame(canopen::NmtCommand::kResetCommunication, 0);
  nmt.stamp_ns = clock_();
  (void)bus_->send(nmt);
  bus_->flush();
  if (!pump_until([&] { return node_ids([](const Node& n) { return !n.booted; }).empty(); },
                  config_.boot_timeout_s)) {
    throw BusError(bus_name(), "no boot-up from drive node(s) " +
                                   node_ids([](const Node& n) { return !n.booted; }) + " within " +
                                   std::to_string(config_.boot_timeout_s) +
                                   " s (is the drive simulator / are the drives running?)");
  }
}

void CanDevice::configure_drives() {
  // SDO configuration, one step on all drives at a time.
  const std::int64_t sdo_timeout = to_ns(config_.sdo_timeout_s);
  struct SdoStep {
    const char* what;
    std::uint16_t index;
    std::uint8_t sub;
    bool upload;
    std::function<std::uint32_t(int)> value;
    std::size_t bytes;
  };
  const auto u = [](std::uint32_t v) { return [v](int) { return v; }; };
  const std::uint32_t hb_ms =
      static_cast<std::uint32_t>(std::lround(config_.drive_heartbeat_s * 1000));
  const std::uint32_t consumer =
      (static_cast<std::uint32_t>(config_.master_node_id) << 16) |
      static_cast<std::uint32_t>(std::lround(config_.drive_consumer_timeout_s * 1000));
  const std::uint32_t hold_ms =
      static_cast<std::uint32_t>(std::lround(config_.fault_hold_s * 1000));
  const std::vector<SdoStep> steps = {
      {"device name", od::kDeviceName, 0, true, nullptr, 0},
      {"rated torque", od::kRatedTorque, 0, true, nullptr, 0},
      {"producer heartbeat time", od::kProducerHeartbeat, 0, false, u(hb_ms), 2},
      {"consumer heartbeat time", od::kConsumerHeartbeat, 1, false, u(consumer), 4},
      {"fault reaction", od::kFaultReaction, 1, false,
       u(static_cast<std::uint32_t>(config_.fault_reaction)), 1},
      {"fault reaction hold time", od::kFaultReaction, 2, false, u(hold_ms), 2},
      {"fault reaction hold torque", od::kFaultReaction, 3, false,
       [this](int j) {
         return static_cast<std::uint32_t>(
             static_cast<std::uint16_t>(torque_per_mille(j, spec_.t_min)));
       },
       2},
      {"max torque", od::kMaxTorque, 0, false,
       [this](int j) {
         const double pm = config_.cables[j].max_torque_mnm * 1000.0 / nodes_[j]->rated_mnm;
         return static_cast<std::uint32_t>(std::clamp(std::lround(pm), 0L, 32767L));
       },
       2},
      {"TPDO1 COB-ID (disable)", od::kTpdo1Comm, 1, false,
       [this](int j) { return nodes_[j]->tpdo_cob | canopen::kPdoInvalid; }, 4},
      {"TPDO1 mapping count (clear)", od::kTpdo1Map, 0, false, u(0), 1},
      {"TPDO1 mapping 1 (position actual)", od::kTpdo1Map, 1, false, u(canopen::kTpdo1Mapping[0]),
       4},
      {"TPDO1 mapping 2 (torque actual)", od::kTpdo1Map, 2, false, u(canopen::kTpdo1Mapping[1]), 4},
      {"TPDO1 mapping 3 (statusword)", od::kTpdo1Map, 3, false, u(canopen::kTpdo1Mapping[2]), 4},
      {"TPDO1 mapping count", od::kTpdo1Map, 0, false, u(3), 1},
      {"TPDO1 transmission type (every SYNC)", od::kTpdo1Comm, 2, false, u(1), 1},
      {"TPDO1 COB-ID (enable)", od::kTpdo1Comm, 1, false,
       [this](int j) { return nodes_[j]->tpdo_cob; }, 4},
      {"RPDO1 COB-ID (disable)", od::kRpdo1Comm, 1, false,
       [this](int j) { return nodes_[j]->rpdo_cob | canopen::kPdoInvalid; }, 4},
      {"RPDO1 mapping count (clear)", od::kRpdo1Map, 0, false, u(0), 1},
      {"RPDO1 mapping 1 (target torque)", od::kRpdo1Map, 1, false, u(canopen::kRpdo1Mapping[0]), 4},
      {"RPDO1 mapping 2 (controlword)", od::kRpdo1Map, 2, false, u(canopen::kRpdo1Mapping[1]), 4},
      {"RPDO1 mapping count", od::kRpdo1Map, 0, false, u(2), 1},
      {"RPDO1 transmission type (on receipt)", od::kRpdo1Comm, 2, false, u(255), 1},
      {"RPDO1 COB-ID (enable)", od::kRpdo1Comm, 1, false,
       [this](int j) { return nodes_[j]->rpdo_cob; }, 4},
      {"modes of operation (cyclic synchronous torque)", od::kModesOfOperation, 0, false,
       u(static_cast<std::uint8_t>(cia402::kModeCyclicSyncTorque)), 1},
  };
  for (const SdoStep& st : steps) {
    const std::int64_t now = clock_();
    for (int j = 0; j < 8; ++j) {
      SdoClient& c = nodes_[j]->sdo;
      c.reset();
      if (st.upload) {
        (void)c.upload(*bus_, st.index, st.sub, now, sdo_timeout);
      } else {
        (void)c.download_u32(*bus_, st.index, st.sub, st.value(j), st.bytes, now, sdo_timeout);
      }
    }
    bus_->flush();
    (void)pump_until(
        [&] {
          for (const auto& n : nodes_)
            if (n->sdo.busy()) return false;
          return true;
        },
        config_.sdo_timeout_s * 4 + 1.0);
    for (int j = 0; j < 8; ++j) {
      const SdoClient& c = nodes_[j]->sdo;
      if (c.state() == SdoClient::State::kDone) continue;
      std::string why = c.error_text();
      if (c.error() == SdoClient::Error::kAbort)
        why = "abort " + hex(c.abort_code(), 8) + " (" + why + ")";
      if (c.busy()) why = "no answer";
      throw BusError(bus_name(), nodes_[j]->id,
                     std::string(kWhere) + ".cables[" + std::to_string(j) + "]: SDO " +
                         (st.upload ? "read " : "write ") + hex(st.index, 4) + ":" +
                         hex(st.sub, 2).substr(2) + " (" + st.what + ") failed: " + why);
    }
    if (st.index == od::kDeviceName) {
      for (const auto& n : nodes_)
        n->name.assign(reinterpret_cast<const char*>(n->sdo.data()), n->sdo.size());
    }
    if (st.index == od::kRatedTorque) {
      for (int j = 0; j < 8; ++j) {
        const std::uint32_t r = nodes_[j]->sdo.value_u32();
        if (r == 0) {
          throw DeviceError(std::string(kWhere) + ".cables[" + std::to_string(j) + "]",
                            "the drive reports rated torque 0 (0x6076)");
        }
        nodes_[j]->rated_mnm = static_cast<double>(r);
      }
    }
  }
  for (const auto& n : nodes_) n->sdo.reset();
}

void CanDevice::start_drives() {
  // NMT start; wait for the heartbeats to report operational and for a first TPDO from each.
  CanFrame nmt = canopen::nmt_frame(canopen::NmtCommand::kStart, 0);
  nmt.stamp_ns = clock_();
  (void)bus_->send(nmt);
  bus_->flush();
  if (config_.drive_heartbeat_s > 0 &&
      !pump_until(
          [&] {
            return node_ids([](const Node& n) { return n.nmt != NmtState::kOperational; }).empty();
          },
          config_.boot_timeout_s)) {
    throw BusError(bus_name(), "drive node(s) " + node_ids([](const Node& n) {
                                 return n.nmt != NmtState::kOperational;
                               }) + " did not report NMT operational in their heartbeat");
  }
  for (const auto& n : nodes_) n->fresh = false;
  CanFrame sync = canopen::sync_frame();
  sync.stamp_ns = clock_();
  (void)bus_->send(sync);
  bus_->flush();
  if (!pump_until([&] { return all_fresh(); }, config_.boot_timeout_s)) {
    throw BusError(bus_name(), "no TPDO1 from drive node(s) " + node_ids([](const Node& n) {
                                 return !n.fresh;
                               }) + " after SYNC (PDO mapping not in effect?)");
  }
}

void CanDevice::validate_offsets_file() {
  if (!config_.homing_required) {
    for (int j = 0; j < 8; ++j) offsets_[j] = config_.cables[j].zero_offset_counts;
    homed_ = true;
    homing_status_.clear();
    return;
  }
  homed_ = false;
  if (config_.offsets_file.empty()) {
    homing_status_ =
        "not homed: no offsets file configured (homing.offsets_file); home in the docking pose";
    return;
  }
  std::ifstream f(config_.offsets_file);
  if (!f) {
    homing_status_ = "not homed: offsets file '" + config_.offsets_file +
                     "' is missing; home the device in its docking pose";
    return;
  }
  std::stringstream text;
  text << f.rdbuf();
  HomingOffsets o;
  std::string why;
  if (!parse_offsets_file(text.str(), o, why)) {
    homing_status_ = "not homed: offsets file '" + config_.offsets_file + "' rejected: " + why;
    return;
  }
  if (o.geometry != geometry_.spec().name) {
    homing_status_ = "not homed: offsets file '" + config_.offsets_file + "' is for geometry '" +
                     o.geometry + "', not '" + geometry_.spec().name + "'";
    return;
  }
  // Plausible: with these offsets the present lengths have a consistent DPK solution.
  const Vec8 q = lengths(o.zero_offset_counts);
  DpkResult r;
  DpkOptions opt;
  const Status s = dpk_cold(geometry_, q, opt, r);
  if (!q.allFinite() || (q.array() <= 0.0).any() || s != Status::kOk || !r.converged ||
      r.residual > config_.calibration_max_residual_mm) {
    char b[160];
    std::snprintf(b, sizeof(b),
                  "implausible: the present lengths give no DPK pose within %.3g mm (residual "
                  "%.3g mm)",
                  config_.calibration_max_residual_mm, r.residual);
    homing_status_ = "not homed: offsets file '" + config_.offsets_file + "' " + b;
    return;
  }
  offsets_ = o.zero_offset_counts;
  homed_ = true;
  homing_status_.clear();
}

// --- Lifecycle ---

void CanDevice::begin(Transition t, std::int64_t now_ns) noexcept {
  polls_ = 0;
  switch (t) {
    case Transition::kActivate:
      if (enabled_) {
        tracker_.finish(now_ns);
        return;
      }
      step_ = Step::kActMode;
      for (const auto& n : nodes_) {
        n->sdo.reset();
        (void)n->sdo.download_u32(*bus_, od::kModesOfOperation, 0,
                                  static_cast<std::uint8_t>(cia402::kModeCyclicSyncTorque), 1,
                                  now_ns, to_ns(config_.sdo_timeout_s));
      }
      bus_->flush();
      return;
    case Transition::kDeactivate: {
      for (const auto& n : nodes_) n->sdo.reset();
      enabled_ = false;  // no command reaches the motors from now on
      powered_ = false;  // and no fault hold either
      held_mask_ = 0;
      last_now_ = now_ns;
      const std::uint16_t cw =
          (latched_ & kFaultsBlockingCommand) != 0 ? cia402::kCwQuickStop : cia402::kCwShutdown;
      for (int j = 0; j < 8; ++j) send_rpdo(j, 0, cw);
      bus_->flush();
      for (const auto& n : nodes_) n->tpdo_mark = n->tpdo_count;
      step_ = Step::kDeactPower;
      return;
    }
    case Transition::kHome:
      homed_ = false;
      homing_n_ = 0;
      homing_sum_.fill(0.0);
      step_ = Step::kHomeCollect;
      return;
    case Transition::kClearFaults:
      step_ = Step::kClearReset;
      return;
    case Transition::kNone:
      return;
  }
}

void CanDevice::abandon(std::int64_t now_ns) noexcept {
  (void)now_ns;
  const Transition kind = tracker_.pending().kind;
  for (const auto& n : nodes_) n->sdo.reset();
  if (kind == Transition::kActivate) {
    enabled_ = false;
    powered_ = false;
    for (int j = 0; j < 8; ++j) send_rpdo(j, 0, cia402::kCwShutdown);
  }
  if (kind == Transition::kHome) {
    homed_ = false;
    latched_ |= kFaultHoming;
    if (fault_info_.bit == kFaultNone) {
      fault_info_ = CanFaultInfo{kFaultHoming, -1, 0, "homing timed out", "", now_ns};
    }
  }
  step_ = Step::kNone;
}

const Pending& CanDevice::poll(std::int64_t now_ns) noexcept {
  if (!configured_) return tracker_.pending();
  last_now_ = now_ns;
  drain(now_ns);
  for (const auto& n : nodes_) n->sdo.poll(*bus_, now_ns);
  if (tracker_.pending().in_progress()) {
    if (tracker_.expired(now_ns)) {
      abandon(now_ns);
    } else {
      advance(now_ns);
    }
  }
  held_mask_ = 0;
  if (holding()) hold_t_min();
  bus_->flush();
  return tracker_.pending();
}

void CanDevice::advance(std::int64_t now_ns) noexcept {
  ++polls_;
  switch (step_) {
    case Step::kNone:
      break;
    case Step::kActMode:
    case Step::kActPower:
      advance_activation(now_ns);
      break;
    case Step::kDeactPower:
      advance_deactivation(now_ns);
      break;
    case Step::kHomeCollect:
      advance_homing(now_ns);
      break;
    case Step::kClearReset:
      advance_clear_reset(now_ns);
      break;
    case Step::kClearConfirm:
      advance_clear_confirm(now_ns);
      break;
  }
}

void CanDevice::fail_sdo(int cable, std::int64_t now_ns) noexcept {
  const SdoClient& c = nodes_[cable]->sdo;
  latch(kFaultCommunication, cable, c.abort_code(),
        c.error() == SdoClient::Error::kTimeout ? "SDO timeout" : "SDO failed", c.error_text(),
        now_ns);
  for (const auto& n : nodes_) n->sdo.reset();
  step_ = Step::kNone;
  tracker_.fail(TransitionReason::kDevice, now_ns);
}

// Activation: the mode of operation by SDO (kActMode), then the CiA 402 state machine stepped
// to "operation enabled" at t_min (kActPower).
void CanDevice::advance_activation(std::int64_t now_ns) noexcept {
  if ((latched_ & kFaultsBlockingCommand) != 0) {
    abandon(now_ns);
    tracker_.fail(TransitionReason::kFault, now_ns);
    return;
  }
  if (step_ == Step::kActMode) {
    bool busy = false;
    for (int j = 0; j < 8; ++j) {
      const SdoClient& c = nodes_[j]->sdo;
      if (c.state() == SdoClient::State::kFailed) {
        enabled_ = false;
        fail_sdo(j, now_ns);
        return;
      }
      busy = busy || c.busy();
    }
    if (busy) return;
    step_ = Step::kActPower;
  }
  bool all = true;
  for (int j = 0; j < 8; ++j) {
    const Node& n = *nodes_[j];
    if (n.state != State::kOperationEnabled) all = false;
    send_rpdo(j, static_cast<std::int16_t>(t_min_torque_[j]), cia402::step_to_enabled(n.state));
  }
  if (all) {
    enabled_ = true;
    powered_ = true;
    for (int j = 0; j < 8; ++j) commanded_[j] = spec_.t_min;
    step_ = Step::kNone;
    tracker_.finish(now_ns);
  }
}

void CanDevice::advance_deactivation(std::int64_t now_ns) noexcept {
  bool any_powered = false;
  for (int j = 0; j < 8; ++j) {
    const Node& n = *nodes_[j];
    if (n.tpdo_count == n.tpdo_mark) any_powered = true;  // no statusword since the request
    if (n.state == State::kOperationEnabled || n.state == State::kQuickStopActive) {
      any_powered = true;
      send_rpdo(
          j, 0,
          n.state == State::kQuickStopActive ? cia402::kCwDisableVoltage : cia402::kCwShutdown);
    }
  }
  if (!any_powered) {
    step_ = Step::kNone;
    tracker_.finish(now_ns);
  }
}

// Homing: the TPDO positions collected by read() over homing_samples SYNCs, their spread
// checked, the offsets set and checked by a DPK from the docking pose.
void CanDevice::advance_homing(std::int64_t now_ns) noexcept {
  if ((latched_ & kFaultsBlockingCommand) != 0) {
    latched_ |= kFaultHoming;
    step_ = Step::kNone;
    tracker_.fail(TransitionReason::kFault, now_ns);
    return;
  }
  if (homing_n_ < config_.homing_samples) return;
  std::array<double, 8> off{};
  for (int j = 0; j < 8; ++j) {
    const double spread = (homing_max_[j] - homing_min_[j]) / nodes_[j]->cpm;
    if (spread > config_.homing_max_spread_mm) {
      latch(kFaultHoming, j, 0, "homing: the handle moved", "spread above max_spread_mm", now_ns);
      step_ = Step::kNone;
      tracker_.fail(TransitionReason::kDevice, now_ns);
      return;
    }
    off[j] = homing_sum_[j] / homing_n_ - calibration_q_[j] * nodes_[j]->cpm;
  }
  // Calibration check: the last reading with the new offsets, DPK from the docking pose.
  const Vec8 q = lengths(off);
  DpkResult r;
  DpkOptions opt;
  const Status s = dpk(geometry_, q, calibration_pose_, opt, r);
  if (s != Status::kOk || !r.converged || r.residual > config_.calibration_max_residual_mm) {
    latch(kFaultHoming, -1, 0, "calibration check failed", "DPK residual above the bound", now_ns);
    step_ = Step::kNone;
    tracker_.fail(TransitionReason::kDevice, now_ns);
    return;
  }
  offsets_ = off;
  homed_ = true;
  if (persister_) {
    persister_->offsets = off;
    persister_->request.store(true, std::memory_order_release);
  }
  step_ = Step::kNone;
  tracker_.finish(now_ns);
}

// Fault clear: fault resets until no drive is in Fault, then the error registers read back.
void CanDevice::advance_clear_reset(std::int64_t now_ns) noexcept {
  bool any_fault = false;
  for (int j = 0; j < 8; ++j) {
    const Node& n = *nodes_[j];
    if (n.state == State::kFault || n.state == State::kFaultReactionActive) {
      any_fault = true;
      // A rising edge of bit 7: 0x00 then 0x80.
      send_rpdo(j, 0,
                (n.last_cw & cia402::kCwFaultReset) != 0 ? cia402::kCwDisableVoltage
                                                         : cia402::kCwFaultReset);
    }
  }
  if (any_fault) {
    if (polls_ > config_.fault_reset_polls) {
      step_ = Step::kNone;
      tracker_.fail(TransitionReason::kFaultsRemain, now_ns);
    }
    return;
  }
  const std::int64_t t = to_ns(config_.sdo_timeout_s);
  for (const auto& n : nodes_) {
    n->sdo.reset();
    (void)n->sdo.upload(*bus_, od::kErrorRegister, 0, now_ns, t);
  }
  step_ = Step::kClearConfirm;
}

void CanDevice::advance_clear_confirm(std::int64_t now_ns) noexcept {
  bool busy = false;
  bool remains = bus_off_present_;
  for (int j = 0; j < 8; ++j) {
    const SdoClient& c = nodes_[j]->sdo;
    if (c.state() == SdoClient::State::kFailed) {
      fail_sdo(j, now_ns);
      return;
    }
    busy = busy || c.busy();
    if (c.state() == SdoClient::State::kDone && (c.value_u32() & 0xFF) != 0) remains = true;
  }
  if (busy) return;
  for (const auto& n : nodes_) n->sdo.reset();
  step_ = Step::kNone;
  if (remains) {
    tracker_.fail(TransitionReason::kFaultsRemain, now_ns);
    return;
  }
  latched_ = kFaultNone;
  fault_info_ = CanFaultInfo{};
  for (const auto& n : nodes_) {
    n->have_prev = false;
    n->faulted = false;
  }
  tracker_.finish(now_ns);
}

// --- Cycle I/O ---

void CanDevice::sample(std::int64_t now_ns, EncoderSample& out) noexcept {
  last_now_ = now_ns;
  drain(now_ns);  // late frames of the last cycle, SDO answers, EMCY, heartbeats
  for (const auto& n : nodes_) n->fresh = false;
  CanFrame sync = canopen::sync_frame();
  sync.stamp_ns = now_ns;
  (void)bus_->send(sync);
  if (now_ns >= next_heartbeat_ns_ && config_.master_heartbeat_s > 0) {
    CanFrame hb = canopen::heartbeat_frame(static_cast<std::uint8_t>(config_.master_node_id),
                                           NmtState::kOperational);
    hb.stamp_ns = now_ns;
    (void)bus_->send(hb);
    ++counters_.heartbeats_sent;
    next_heartbeat_ns_ = now_ns + to_ns(config_.master_heartbeat_s);
  }
  const std::int64_t wall0 = common::monotonic_ns();
  last_sync_wall_ns_ = wall0;
  bus_->flush();
  ++counters_.syncs;
  const std::int64_t window = to_ns(config_.sync_window_s);
  const std::int64_t spin = to_ns(config_.sync_spin_s);
  drain(now_ns);
  // Busy-poll the first sync_spin_s, then block (ppoll, woken by the TPDO datagram) until the
  // window ends: bounded either way.
  for (;;) {
    if (all_fresh()) break;
    const std::int64_t waited = common::monotonic_ns() - wall0;
    if (waited >= window) break;
    if (waited >= spin) bus_->wait_until(wall0 + window);
    drain(now_ns);
  }
  if (all_fresh()) last_tpdos_wall_ns_ = common::monotonic_ns();

  // Drive heartbeats.
  const std::int64_t hb_timeout = to_ns(config_.drive_heartbeat_timeout_s);
  if (hb_timeout > 0) {
    for (int j = 0; j < 8; ++j) {
      const Node& n = *nodes_[j];
      if (n.hb_seen && now_ns - n.last_hb_ns > hb_timeout) {
        latch(kFaultCommunication, j, canopen::kEmcyHeartbeat, "drive heartbeat lost",
              "no heartbeat within drive_heartbeat_timeout_s", now_ns);
      }
    }
  }
  // One TPDO missing makes the reading lost (the loop holds t_min and judges the gap).
  bool lost = false;
  for (const auto& n : nodes_) {
    if (!n->fresh) {
      ++counters_.tpdos_missed;
      n->have_prev = false;  // the jump check compares TPDOs of consecutive SYNCs only
    }
    if (!n->fresh || !n->have_tpdo) lost = true;
  }
  frame_lost_now_ = lost;
  if (lost) {
    if (gap_cycles_++ == 0) ++counters_.tpdo_gaps;
    counters_.tpdo_gap_max_cycles = std::max(counters_.tpdo_gap_max_cycles, gap_cycles_);
  } else {
    gap_cycles_ = 0;
  }
  if (step_ == Step::kHomeCollect && all_fresh()) {
    for (int j = 0; j < 8; ++j) {
      const std::int32_t p = nodes_[j]->tpdo.position;
      if (homing_n_ == 0) homing_min_[j] = homing_max_[j] = p;
      homing_min_[j] = std::min(homing_min_[j], p);
      homing_max_[j] = std::max(homing_max_[j], p);
      homing_sum_[j] += p;
    }
    ++homing_n_;
  }
  out.q = lengths(offsets_);
}

void CanDevice::command_rejected() noexcept {
  latch(kFaultCommandRejected, -1, 0, "command rejected", "a tension non-finite or out of bounds",
        last_now_);
}

void CanDevice::apply(const MotorCommand& cmd) noexcept {
  for (int j = 0; j < 8; ++j) send_tension(j, cmd.tension[j]);
  bus_->flush();
  last_rpdo_wall_ns_ = common::monotonic_ns();
  commanded_ = cmd.tension;
}

// --- Config ---

namespace {
struct Bound {
  CanDeviceConfig c;
  std::string reaction = "quick_stop_hold";
  std::vector<CanCableConfig> cables;
  std::array<double, 7> pose{};
  bool pose_given = false;
};

common::YamlSchema can_schema(Bound& b, const std::string& where) {
  using Number = common::YamlSchema::Number;
  CanDeviceConfig& c = b.c;
  const auto sec = [](double lo, double hi, const char* doc) {
    return Number{.min = lo, .max = hi, .unit = "s", .optional = true, .doc = doc};
  };
  b.cables.resize(8);
  for (int j = 0; j < 8; ++j) b.cables[j].node_id = j + 1;
  common::YamlSchema s(where);
  s.text("bus", &c.bus,
         {.non_empty = false,
          .optional = true,
          .doc = "bus URI when the device URI has none (udp://host:port, socketcan:can0)"});
  s.integer("master_node_id", &c.master_node_id,
            {.min = 1, .max = 127, .optional = true, .doc = "node id of the master's heartbeat"});
  s.number("period_s", &c.period_s, sec(1e-4, 0.1, "SYNC / cycle period"));
  s.number("max_tension_rate_n_s", &c.max_tension_rate_n_s,
           {.min = 1, .max = 1e6, .unit = "N/s", .optional = true, .doc = "reported in the spec"});
  s.number("sync_window_s", &c.sync_window_s,
           sec(0, 0.5, "read() waits at most this long after SYNC for the eight TPDOs"));
  s.number(
      "sync_spin_s", &c.sync_spin_s,
      sec(0, 0.5, "of that window, busy-poll this long, then block until a datagram or the end"));
  s.number("tpdo_gap_window_s", &c.tpdo_gap_window_s,
           sec(0, kMaxTpdoGapWindowS,
               "TPDOs missing this long: the loop holds t_min, then fades in; longer: FAULT"));
  s.number("sdo_timeout_s", &c.sdo_timeout_s, sec(1e-3, 10, "one SDO transfer"));
  s.number("boot_timeout_s", &c.boot_timeout_s, sec(1e-3, 60, "configure: boot-up, operational"));
  s.number("master_heartbeat_s", &c.master_heartbeat_s, sec(1e-3, 10, "our heartbeat period"));
  s.number("drive_heartbeat_s", &c.drive_heartbeat_s,
           sec(0, 10, "the drives' period (0x1017), 0: off"));
  s.number("drive_heartbeat_timeout_s", &c.drive_heartbeat_timeout_s,
           sec(0, 60, "a drive heartbeat older than this is a communication fault (0: off)"));
  s.number("drive_consumer_timeout_s", &c.drive_consumer_timeout_s,
           sec(1e-3, 60, "the drives' watchdog on our heartbeat (0x1016)"));
  s.choice<std::string>("fault_reaction", &b.reaction,
                        {{"quick_stop_hold", "quick_stop_hold"}, {"power_off", "power_off"}},
                        {.optional = true,
                         .doc = "the drives' reaction to a lost master heartbeat: quick stop "
                                "and hold t_min for fault_hold_s, or power off at once"});
  s.number("fault_hold_s", &c.fault_hold_s, sec(0, 60, "hold time of quick_stop_hold"));
  s.number("encoder_jump_mm", &c.encoder_jump_mm,
           {.min = 0,
            .max = 1000,
            .unit = "mm",
            .optional = true,
            .doc = "a larger step between two readings is a drive fault (0: off)"});
  s.integer("fault_reset_polls", &c.fault_reset_polls,
            {.min = 1, .max = 10000, .unit = "polls", .optional = true});
  s.number("activate_timeout_s", &c.activate_timeout_s, sec(1e-3, 60, ""));
  s.number("deactivate_timeout_s", &c.deactivate_timeout_s, sec(1e-3, 60, ""));
  s.number("homing_timeout_s", &c.homing_timeout_s, sec(1e-3, 600, ""));
  s.number("clear_faults_timeout_s", &c.clear_faults_timeout_s, sec(1e-3, 60, ""));
  s.list("cables", &b.cables,
         [](common::YamlSchema& item, CanCableConfig& k) {
           item.integer("node_id", &k.node_id, {.min = 1, .max = 127, .doc = "CANopen node id"});
           item.number("drum_radius_mm", &k.drum_radius_mm,
                       {.min = 0.1, .max = 1000, .unit = "mm", .optional = true});
           item.number("counts_per_rev", &k.counts_per_rev,
                       {.min = 1, .max = 1e9, .unit = "counts", .optional = true});
           item.number(
               "gear_ratio", &k.gear_ratio,
               {.min = 0.001, .max = 10000, .optional = true, .doc = "motor rev per drum rev"});
           item.number("efficiency", &k.efficiency, {.min = 0.01, .max = 1, .optional = true});
           item.number("zero_offset_counts", &k.zero_offset_counts,
                       {.min = -2.0e9,
                        .max = 2.0e9,
                        .unit = "counts",
                        .optional = true,
                        .doc = "counts at zero cable length (used when homing.required is false)"});
           item.number("max_torque_mnm", &k.max_torque_mnm,
                       {.min = 1, .max = 1e6, .unit = "mN m", .optional = true});
           item.integer("tpdo_cob", &k.tpdo_cob,
                        {.min = 0, .max = 0x7FF, .optional = true, .doc = "0: 0x180 + node_id"});
           item.integer("rpdo_cob", &k.rpdo_cob,
                        {.min = 0, .max = 0x7FF, .optional = true, .doc = "0: 0x200 + node_id"});
         },
         {.min_size = 8, .max_size = 8, .optional = true, .doc = "the eight drives, cable 1..8"});
  s.section(
      "homing",
      [&](common::YamlSchema& h) {
        h.boolean("required", &c.homing_required, {.optional = true});
        std::vector<Number> pose;
        for (int i = 0; i < 7; ++i) {
          pose.push_back(i < 3 ? Number{.min = -5000, .max = 5000, .unit = "mm", .optional = true}
                               : Number{.min = -180, .max = 180, .unit = "deg", .optional = true});
        }
        pose[0].present = &b.pose_given;
        pose[0].doc = "docking pose [x y z θx θy θz ρ]; default: the workspace centre";
        h.numbers("calibration_pose", b.pose, pose);
        h.text("offsets_file", &c.offsets_file, {.non_empty = false, .optional = true});
        h.integer("samples", &c.homing_samples, {.min = 1, .max = 100000, .optional = true});
        h.number("max_spread_mm", &c.homing_max_spread_mm,
                 {.min = 1e-6, .max = 100, .unit = "mm", .optional = true});
        h.number("max_residual_mm", &c.calibration_max_residual_mm,
                 {.min = 1e-6,
                  .max = 100,
                  .unit = "mm",
                  .optional = true,
                  .doc = "calibration check: DPK residual bound"});
      },
      {.optional = true});
  s.text("bus_log", &c.bus_log,
         {.non_empty = false, .optional = true, .doc = "candump -l log file (\"\": none)"});
  s.boolean("bus_log_enabled", &c.bus_log_enabled, {.optional = true});
  return s;
}
}  // namespace

std::string can_config_keys(const std::string& where) {
  Bound b;
  return can_schema(b, where).describe();
}

CanDeviceConfig parse_can_config(const YAML::Node& n, const std::string& where) {
  Bound b;
  if (n && !n.IsNull()) {
    const common::YamlSchema s = can_schema(b, where);
    s.read(n, where);
  } else {
    Bound d;
    (void)can_schema(d, where);
    b.cables = d.cables;
  }
  if (b.cables.size() == 8) {
    for (int j = 0; j < 8; ++j) b.c.cables[j] = b.cables[j];
  }
  b.c.fault_reaction = b.reaction == "power_off" ? canopen::DriveReaction::kPowerOff
                                                 : canopen::DriveReaction::kQuickStopHold;
  if (b.pose_given) {
    b.c.calibration_pose_from_geometry = false;
    for (int i = 0; i < 7; ++i)
      b.c.calibration_pose[i] = i < 3 ? b.pose[i] : b.pose[i] * std::numbers::pi / 180.0;
  }
  return b.c;
}

std::unique_ptr<Device> make_can_device(const std::string& address, const YAML::Node& node,
                                        const Geometry& geometry, const std::string& where) {
  CanDeviceConfig c = parse_can_config(node, where);
  if (!address.empty()) c.bus = address;
  try {
    return std::make_unique<CanDevice>(geometry, c);
  } catch (const ConfigError& e) {
    const std::string f = e.field();
    throw ConfigError(f.rfind("can.", 0) == 0 ? where + "." + f.substr(4) : f, e.reason());
  }
}

}  // namespace cdhd::device
