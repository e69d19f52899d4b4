#pragma once
// The CAN-backed device (backend `can`, backend_registry.hpp): eight CiA 402 drives on a CAN bus
// (can_bus.hpp: SocketCAN, CAN over UDP, in-process) through the CANopen stack (canopen.hpp).
//
// configure(): opens the bus, resets the drives' communication (NMT), configures every drive
// over SDO (heartbeats, the fault reaction, torque limit, the fixed PDO mapping, cyclic
// synchronous torque mode), starts them (NMT operational) and validates the persisted homing
// offsets. Each cycle: read() sends SYNC, waits at most `sync_window_s` for the eight TPDOs
// (position, torque, statusword), produces the master heartbeat and watches the drives';
// write() sends the eight RPDOs (target torque, controlword); poll() advances the CiA 402
// power state machine, homing and fault clearing, all non-blocking, each with its timeout.
//
// Scaling per cable: length (mm) = (counts - zero_offset) / counts_per_mm with
// counts_per_mm = counts_per_rev * gear_ratio / (2 pi drum_radius_mm); motor torque (mN m) =
// tension (N) * drum_radius_mm / (gear_ratio * efficiency), sent in per mille of the drive's
// rated torque (0x6076, read at configure).
//
// Faults (device_interface.hpp bits), each with a reason (fault_info()):
//   a TPDO missing at a SYNC                     kFaultEncoderFrameLost (self-clearing; the
//                                                loop faults beyond tpdo_gap_window_s)
//   EMCY, a drive in Fault                       kFaultDrive
//   an encoder jump above encoder_jump_mm        kFaultEncoderJump
//   an error frame reporting bus-off             kFaultBusOff
//   drive heartbeat lost, SDO timeout or abort   kFaultCommunication
//   during a transition
//
// Fault hold (the Device contract's, device_interface.hpp): while a kFaultsBlockingCommand bit
// is latched and the drives are powered by an activation, every poll() sends t_min (through
// torque_per_mille, as any command; the drive limits it to 0x6072) with "enable operation" to
// each drive whose TPDO of this cycle's SYNC reports operation enabled. Not to a drive in Fault
// (no power), in quick stop (its own reaction to a lost master heartbeat: "enable operation"
// would end it) or without a TPDO this cycle (its state is unknown: a lost TPDO, a bus that is
// off). While the bus is off nothing reaches the drives; the hold reaches them from the first
// cycle after the bus restarted, or their own heartbeat-consumer reaction (quick stop holding
// t_min, then power off) takes over.

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "cdhd/device/backend_rules.hpp"
#include "cdhd/device/can_bus.hpp"
#include "cdhd/device/canopen.hpp"
#include "cdhd/device/device_interface.hpp"

namespace YAML {
class Node;
}

namespace cdhd::device {

struct CanCableConfig {
  int node_id = 0;                  // CANopen node id 1..127 (required)
  double drum_radius_mm = 16.0;     // cable drum radius
  double counts_per_rev = 4096.0;   // encoder counts per motor revolution
  double gear_ratio = 1.0;          // motor revolutions per drum revolution
  double efficiency = 1.0;          // gearbox efficiency (0, 1]
  double zero_offset_counts = 0.0;  // counts at zero cable length (without homing)
  double max_torque_mnm = 1000.0;   // drive torque limit (0x6072)
  int tpdo_cob = 0;                 // 0: 0x180 + node id
  int rpdo_cob = 0;                 // 0: 0x200 + node id

  [[nodiscard]] double counts_per_mm() const noexcept;
  /// Motor torque (mN m) for a cable tension (N).
  [[nodiscard]] double torque_mnm(double tension_n) const noexcept;
  /// Cable tension (N) for a motor torque (mN m).
  [[nodiscard]] double tension_n(double torque_mnm) const noexcept;
};

/// The longest tpdo_gap_window_s (docs/can.md): the anchors' drive watchdogs are about 30 ms.
inline constexpr double kMaxTpdoGapWindowS = 0.05;

struct CanDeviceConfig {
  std::string bus;  // bus URI when the device URI has no address ("udp://127.0.0.1:47000")
  int master_node_id = 100;
  double period_s = 0.001;
  double max_tension_rate_n_s = 5000.0;
  double sync_window_s = 0.0004;  // read() waits at most this long for the eight TPDOs
  double sync_spin_s = 0.0004;    // ... busy-polling this long of it, then blocking (ppoll)
  // From the first SYNC without a drive's TPDO the reading is lost (kFaultEncoderFrameLost) and
  // the loop holds t_min; TPDOs back within this window: the rendering fades in again; a longer
  // gap is a FAULT (DeviceSpec::reading_gap_ns). 0..kMaxTpdoGapWindowS, below
  // drive_consumer_timeout_s (docs/can.md argues the range).
  double tpdo_gap_window_s = 0.025;
  double sdo_timeout_s = 0.05;
  double boot_timeout_s = 2.0;  // configure: boot-up / operational answers
  double master_heartbeat_s = 0.01;
  double drive_heartbeat_s = 0.05;          // the drives' producer period (0x1017)
  double drive_heartbeat_timeout_s = 0.25;  // our consumer of theirs (0: not watched)
  double drive_consumer_timeout_s = 0.1;    // the drives' watchdog of our heartbeat (0x1016)
  canopen::DriveReaction fault_reaction = canopen::DriveReaction::kQuickStopHold;
  double fault_hold_s = 0.5;     // the drives hold t_min this long before powering off
  double encoder_jump_mm = 5.0;  // a larger step between two readings is a drive fault (0: off)
  int fault_reset_polls = 20;    // polls a drive may take to leave Fault after a reset
  double activate_timeout_s = 0.5;
  double deactivate_timeout_s = 0.2;
  double homing_timeout_s = 2.0;
  double clear_faults_timeout_s = 0.5;
  std::array<CanCableConfig, 8> cables{};
  // Homing
  bool homing_required = true;
  bool calibration_pose_from_geometry = true;  // the docking pose: the workspace centre
  Vec7 calibration_pose = Vec7::Zero();        // mm, rad
  std::string offsets_file;                    // "" : offsets are not persisted
  int homing_samples = 20;
  double homing_max_spread_mm = 0.05;         // the handle must rest while homing
  double calibration_max_residual_mm = 0.05;  // DPK residual bound of the calibration check
  // Bus log (candump -l)
  std::string bus_log;
  bool bus_log_enabled = true;
};

/// Parses the `device.can` section (YamlSchema: every error names the field, unknown keys are
/// refused). Configure time.
CanDeviceConfig parse_can_config(const YAML::Node& node, const std::string& where = "device.can");
/// Markdown table of the section's keys.
std::string can_config_keys(const std::string& where = "device.can");
/// The factory of the `can` backend: `address` is the bus URI (or config.bus when empty).
std::unique_ptr<Device> make_can_device(const std::string& address, const YAML::Node& node,
                                        const Geometry& geometry,
                                        const std::string& where = "device.can");

/// Homing offsets file: 8 zero offsets with the geometry name and a CRC-32 (docs/can.md).
struct HomingOffsets {
  std::string geometry;
  std::array<double, 8> zero_offset_counts{};
};
std::string format_offsets_file(const HomingOffsets& o);
/// Parses and validates a file's text; false with the reason in `why`.
bool parse_offsets_file(const std::string& text, HomingOffsets& out, std::string& why);

/// The first latched fault with its cause (real-time safe static strings).
struct CanFaultInfo {
  std::uint32_t bit = kFaultNone;
  int cable = -1;           // 0-based, -1: the bus / all
  std::uint32_t code = 0;   // EMCY code, SDO abort code, ...
  const char* what = "";    // "EMCY", "TPDO missing", "heartbeat lost", ...
  const char* detail = "";  // emcy_code_name / sdo_abort_name / ...
  std::int64_t at_ns = 0;
};

struct CanDeviceCounters {
  std::uint64_t syncs = 0;
  std::uint64_t tpdos = 0;
  std::uint64_t tpdos_missed = 0;  // (cable, cycle) pairs without a TPDO
  std::uint64_t rpdos = 0;
  std::uint64_t emcys = 0;
  std::uint64_t unknown_frames = 0;  // unknown COB-ID
  std::uint64_t bad_frames = 0;      // known COB-ID, wrong DLC
  std::uint64_t heartbeats_sent = 0;
  std::uint64_t hold_cycles = 0;          // polls that sent the fault hold (t_min) to a drive
  std::uint64_t tpdo_gaps = 0;            // runs of consecutive SYNCs with a TPDO missing
  std::uint64_t tpdo_gap_max_cycles = 0;  // the longest such run
};

class CanDevice final : public BackendBase {
 public:
  /// A test or tool may hand in a bus (else configure() opens config.bus) and a clock for
  /// configure time (defaults to CLOCK_MONOTONIC).
  struct Options {
    std::unique_ptr<can::CanBus> bus;
    std::int64_t (*clock)() = nullptr;
  };
  CanDevice(const Geometry& geometry, const CanDeviceConfig& config, Options options);
  CanDevice(const Geometry& geometry, const CanDeviceConfig& config);
  ~CanDevice() override;

  [[nodiscard]] const char* backend_name() const noexcept override { return "can"; }
  void configure() override;
  [[nodiscard]] const Pending& poll(std::int64_t now_ns) noexcept override;
  [[nodiscard]] std::uint32_t faults() const noexcept override;

  // --- CAN specifics ---
  /// Handles what the bus received so far, without a SYNC (harnesses; real-time safe).
  void service() noexcept;
  [[nodiscard]] const CanFaultInfo& fault_info() const noexcept { return fault_info_; }
  /// "fault: drive fault: EMCY 0x2310 (continuous over current) on cable 3" (configure time).
  [[nodiscard]] std::string fault_text() const;
  /// Why the device is not homed ("" when homed): the offsets file's problem.
  [[nodiscard]] const std::string& homing_status() const noexcept { return homing_status_; }
  [[nodiscard]] const CanDeviceCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const can::CanBus* bus() const noexcept { return bus_.get(); }
  [[nodiscard]] const std::array<double, 8>& zero_offsets() const noexcept { return offsets_; }
  [[nodiscard]] canopen::cia402::State drive_state(int cable) const noexcept;
  /// The bus log's switch (no-op without a bus_log file). Any thread.
  void set_bus_log_enabled(bool on) noexcept;
  /// Whether frames are being logged now (false without a bus_log file). Any thread.
  [[nodiscard]] bool bus_log_enabled() const noexcept;
  /// The bus log file ("" : none configured).
  [[nodiscard]] const std::string& bus_log_path() const noexcept { return config_.bus_log; }
  /// Frames written to the bus log so far (0 without one). Any thread.
  [[nodiscard]] std::uint64_t bus_log_written() const noexcept;
  /// When the last read() started sending its SYNC and when the last RPDO of the last write() was
  /// sent.
  [[nodiscard]] std::int64_t last_sync_ns() const noexcept { return last_sync_wall_ns_; }
  [[nodiscard]] std::int64_t last_rpdo_ns() const noexcept { return last_rpdo_wall_ns_; }
  /// When read() had the eight TPDOs of its SYNC (CLOCK_MONOTONIC; kept from an earlier cycle
  /// when one was missing).
  [[nodiscard]] std::int64_t last_tpdos_ns() const noexcept { return last_tpdos_wall_ns_; }
  /// The tension the last accepted write() asked (N).
  [[nodiscard]] const Vec8& commanded_tension() const noexcept { return commanded_; }
  /// The device holds the drives at t_min itself (a blocking fault while powered).
  [[nodiscard]] bool holding() const noexcept {
    return powered_ && (latched_ & kFaultsBlockingCommand) != 0;
  }
  /// The drives (bit 0 = cable 1) the last poll() sent the t_min hold to (0: none).
  [[nodiscard]] std::uint8_t held_mask() const noexcept { return held_mask_; }

 private:
  struct Node;
  enum class Step : std::uint8_t;
  void begin(Transition t, std::int64_t now_ns) noexcept override;
  [[nodiscard]] std::uint32_t operator_buttons() const noexcept override {
    return kButtonPresence;  // no operator buttons on the drives' bus
  }
  void sample(std::int64_t now_ns, EncoderSample& out) noexcept override;
  void command_rejected() noexcept override;
  void apply(const MotorCommand& cmd) noexcept override;
  void dispatch(const can::CanFrame& f, std::int64_t now_ns) noexcept;
  void drain(std::int64_t now_ns) noexcept;
  void latch(std::uint32_t bit, int cable, std::uint32_t code, const char* what, const char* detail,
             std::int64_t now_ns) noexcept;
  void send_rpdo(int cable, std::int16_t torque, std::uint16_t cw) noexcept;
  /// One cable's tension (N) as a target torque with "enable operation": write() and the hold.
  void send_tension(int cable, double tension) noexcept;
  void hold_t_min() noexcept;
  // poll()'s step of the running transition, one function per CiA 402 sequence.
  void advance(std::int64_t now_ns) noexcept;
  void advance_activation(std::int64_t now_ns) noexcept;
  void advance_deactivation(std::int64_t now_ns) noexcept;
  void advance_homing(std::int64_t now_ns) noexcept;
  void advance_clear_reset(std::int64_t now_ns) noexcept;
  void advance_clear_confirm(std::int64_t now_ns) noexcept;
  /// An SDO of drive `cable` failed: kFaultCommunication latched, the transition failed.
  void fail_sdo(int cable, std::int64_t now_ns) noexcept;
  void abandon(std::int64_t now_ns) noexcept;
  bool all_fresh() const noexcept;
  std::int16_t torque_per_mille(int cable, double tension) const noexcept;
  // configure(), in its order: the bus, the drives' boot-up, their SDO configuration, NMT start.
  void open_bus();
  void boot_drives();
  void configure_drives();
  void start_drives();
  /// The bus as errors name it: its URI, or its kind when it was handed in.
  std::string bus_name() const;
  /// "3, 5": the node ids of the drives `bad` is true for.
  std::string node_ids(const std::function<bool(const Node&)>& bad) const;
  bool pump_until(const std::function<bool()>& done, double timeout_s);
  void validate_offsets_file();
  Vec8 lengths(const std::array<double, 8>& offsets) const noexcept;

  CanDeviceConfig config_;
  std::unique_ptr<can::CanBus> bus_;
  std::int64_t (*clock_)() = nullptr;
  std::unique_ptr<can::CanLog> log_;
  std::array<std::unique_ptr<Node>, 8> nodes_;  // owned: a throwing constructor frees them
  std::int16_t cob_kind_[2048];                 // -1 unknown; else (kind << 8) | cable
  bool powered_ = false;  // an activation completed, no deactivation since: the hold applies
  std::uint8_t held_mask_ = 0;
  std::string homing_status_;
  Step step_{};
  int polls_ = 0;
  std::uint32_t latched_ = kFaultNone;
  bool frame_lost_now_ = false;
  std::uint64_t gap_cycles_ = 0;  // SYNCs of the present TPDO gap (0: none)
  bool bus_off_present_ = false;
  CanFaultInfo fault_info_;
  CanDeviceCounters counters_;
  std::array<double, 8> offsets_{};
  Vec8 t_min_torque_ = Vec8::Zero();
  Vec8 commanded_ = Vec8::Zero();
  std::int64_t last_now_ = 0;
  std::int64_t next_heartbeat_ns_ = 0;
  std::int64_t last_sync_wall_ns_ = 0;
  std::int64_t last_rpdo_wall_ns_ = 0;
  std::int64_t last_tpdos_wall_ns_ = 0;
  // Homing
  int homing_n_ = 0;
  std::array<double, 8> homing_sum_{};
  std::array<std::int32_t, 8> homing_min_{};
  std::array<std::int32_t, 8> homing_max_{};
  Vec8 calibration_q_ = Vec8::Zero();
  Vec7 calibration_pose_ = Vec7::Zero();
  // Persisting homing offsets off the loop thread.
  struct Persister;
  std::unique_ptr<Persister> persister_;
};

}  // namespace cdhd::device
