#pragma once
// Eight simulated CiA 402 motor drives on one CAN bus: the hardware double of the CAN device
// (cdhd-drive-sim runs it on the UDP bus; the tests run it in-process). Each drive answers NMT,
// SYNC (TPDO1), RPDO1, SDO (its object dictionary, canopen.hpp od::*), produces heartbeats,
// sends EMCY, and consumes the master's heartbeat: when it stops, a powered drive performs its
// configured fault reaction on its own (quick stop, hold the hold torque for the hold time, then
// power off; or power off at once). The plant is the simulated device's: the scripted operator
// hand moves the platform, the cable lengths are the IPK lengths, quantised to encoder counts;
// the torque follows the target with a first-order response.
//
// Threading: process()/tick() run on one thread (the simulator's, or the test's in-process);
// the fault switches and the status getters are atomics and may be used from any thread.

#include <array>
#include <atomic>
#include <cstdint>
#include <string>
#include <thread>

#include "cdhd/common/realtime.hpp"
#include "cdhd/device/can_bus.hpp"
#include "cdhd/device/can_device.hpp"
#include "cdhd/device/canopen.hpp"
#include "cdhd/device/sim_device.hpp"

namespace cdhd::device::can {

using canopen::DriveReaction;

struct DriveSimConfig {
  std::array<std::uint8_t, 8> node_ids{1, 2, 3, 4, 5, 6, 7, 8};
  std::array<double, 8> counts_per_mm{};       // encoder counts per mm of cable (> 0)
  std::array<std::int64_t, 8> count_offset{};  // counts at zero cable length (homing finds it)
  std::uint32_t rated_torque_mnm = 1000;       // 0x6076: torques are per mille of it
  double torque_time_constant_s = 0.002;       // first-order torque response
  SimDeviceConfig plant{};                     // the operator's hand (motion, centre)
};

/// What one drive is doing (a snapshot, thread-safe).
struct DriveStatus {
  canopen::cia402::State state = canopen::cia402::State::kNotReadyToSwitchOn;
  canopen::NmtState nmt = canopen::NmtState::kBootUp;
  std::int16_t target_torque = 0;  // the torque the drive commands now (per mille)
  std::int16_t actual_torque = 0;
  bool heartbeat_lost = false;         // the master's heartbeat stopped (latched)
  std::int64_t heartbeat_lost_ns = 0;  // when it was detected
  std::int64_t last_master_heartbeat_ns = 0;
  std::int64_t power_off_ns = 0;  // when the fault reaction removed power (0: not)
  bool reaction_hold = false;     // the reaction went through the hold phase
  std::uint16_t last_emcy = 0;
};

class DriveSim {
 public:
  /// Builds the plant (throws ConfigError for an invalid plant) on `bus`, which it owns the
  /// receive side of. The drives boot into pre-operational when they see traffic.
  DriveSim(const Geometry& geometry, const DriveSimConfig& config, CanBus& bus);

  /// Handles every received frame (the drive clock: each frame's stamp, never backwards),
  /// then tick(now_ns). Sends the answers and flushes.
  void process(std::int64_t now_ns) noexcept;
  /// Time-driven work without frames: heartbeats, the master-heartbeat watchdog, the fault
  /// reaction, the torque response, injected faults.
  void tick(std::int64_t now_ns) noexcept;

  // --- Switchable faults (any thread; applied at the next process/tick) ---
  void set_drop_tpdo(std::uint8_t drive_mask) noexcept { drop_tpdo_.store(drive_mask); }
  /// TPDOs answer the SYNC `syncs` periods late (0..8).
  void set_tpdo_delay(int syncs) noexcept {
    tpdo_delay_.store(syncs < 0 ? 0 : syncs > 8 ? 8 : syncs);
  }
  /// Bus-off: an error frame (bus-off), then silence; false: an error frame (restarted).
  void set_bus_off(bool off) noexcept { bus_off_req_.store(off ? 1 : 0); }
  /// A bus-off the controller recovers from at once (bus-off, then restarted).
  void pulse_bus_off() noexcept { bus_off_req_.store(2); }
  /// Adds `counts` to a cable's encoder (an encoder jump or slip).
  void add_encoder_jump(int cable, std::int32_t counts) noexcept;
  /// A drive fault with an EMCY of `code`; `persistent`: a fault reset does not clear it.
  void inject_drive_fault(int drive, std::uint16_t code, bool persistent) noexcept;
  /// The cause of the injected faults is gone (a fault reset then clears them).
  void clear_fault_causes() noexcept { persistent_mask_.store(0); }
  void set_heartbeat_stopped(std::uint8_t drive_mask) noexcept { hb_stopped_.store(drive_mask); }
  /// The drives in `drive_mask` that are in operation enabled quick-stop on their own (a local
  /// quick-stop input, no EMCY): they stay in quick stop active at zero torque until a
  /// controlword moves them ("enable operation" would power them again).
  void quick_stop(std::uint8_t drive_mask) noexcept { quick_stop_req_.fetch_or(drive_mask); }
  /// SDO requests on `index` (0: any) are aborted with `code` (0: off).
  void set_sdo_abort(std::uint16_t index, std::uint32_t code) noexcept;
  /// SDO requests get no answer (the master's SDO times out).
  void set_sdo_silent(bool on) noexcept { sdo_silent_.store(on); }
  /// Controlwords that raise the power state (towards operation enabled) are ignored.
  void set_ignore_power_up(bool on) noexcept { ignore_up_.store(on); }
  /// Controlwords that lower the power state are ignored.
  void set_ignore_power_down(bool on) noexcept { ignore_down_.store(on); }
  /// Fault resets are ignored.
  void set_ignore_fault_reset(bool on) noexcept { ignore_reset_.store(on); }

  // --- Status ---
  [[nodiscard]] DriveStatus status(int drive) const noexcept;
  [[nodiscard]] std::uint8_t node_id(int drive) const noexcept { return config_.node_ids[drive]; }
  /// Processed SYNCs.
  [[nodiscard]] std::uint64_t syncs() const noexcept { return syncs_.load(); }
  [[nodiscard]] std::uint64_t rpdos() const noexcept { return rpdos_.load(); }
  [[nodiscard]] std::uint64_t bad_frames() const noexcept { return bad_frames_.load(); }
  /// Profiling (CLOCK_MONOTONIC): the receive stamp of the last SYNC and when the flush that
  /// sent its TPDOs returned (0: none yet).
  [[nodiscard]] std::int64_t last_sync_rx_ns() const noexcept { return last_sync_rx_ns_.load(); }
  [[nodiscard]] std::int64_t last_answer_ns() const noexcept { return last_answer_ns_.load(); }
  /// The longest time between two SYNC answers with SYNCs queued up meanwhile (a frozen or
  /// starved simulator; CLOCK_MONOTONIC ns): the TPDO gap the master saw, give or take a
  /// period. Pauses of the master (no SYNC sent) do not count.
  [[nodiscard]] std::int64_t max_answer_gap_ns() const noexcept {
    return max_answer_gap_ns_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] const SimDevice& plant() const noexcept { return plant_; }
  /// The true cable length of a cable at the last SYNC (mm).
  [[nodiscard]] double true_length(int cable) const noexcept;
  /// A JSON object with every drive's status (for the cdhd-drive-sim summary).
  [[nodiscard]] std::string status_json() const;

 private:
  struct Drive;
  class Od;
  void handle(const CanFrame& f, std::int64_t now) noexcept;
  void on_sync(std::int64_t now) noexcept;
  void on_nmt(const CanFrame& f, std::int64_t now) noexcept;
  void send_emcy(Drive& d, std::uint16_t code) noexcept;
  void reset_communication(Drive& d, std::int64_t now) noexcept;
  void enter_fault(Drive& d, std::uint16_t code, std::int64_t now) noexcept;
  void publish(Drive& d) noexcept;
  int drive_of_node(std::uint8_t node) const noexcept;

  Geometry geometry_;
  DriveSimConfig config_;
  CanBus& bus_;
  SimDevice plant_;  // its pose script (the operator's hand)
  IpkResult ipk_;
  std::int64_t plant_start_ns_ = -1;
  std::int64_t now_ = 0;
  bool started_ = false;
  std::int64_t last_tick_ = 0;
  bool silent_ = false;  // bus-off
  std::array<Drive*, 8> drives_{};
  std::array<std::atomic<double>, 8> true_q_{};

  std::atomic<std::uint8_t> drop_tpdo_{0};
  std::atomic<int> tpdo_delay_{0};
  std::atomic<int> bus_off_req_{-1};
  std::array<std::atomic<std::int32_t>, 8> jump_req_{};
  std::array<std::atomic<std::uint16_t>, 8> fault_req_{};
  std::atomic<std::uint8_t> persistent_mask_{0};
  std::atomic<std::uint8_t> hb_stopped_{0};
  std::atomic<std::uint8_t> quick_stop_req_{0};
  std::atomic<std::uint32_t> sdo_abort_{0};  // index << 16 | 1, with the code below
  std::atomic<std::uint32_t> sdo_abort_code_{0};
  std::atomic<bool> sdo_silent_{false};
  std::atomic<bool> ignore_up_{false};
  std::atomic<bool> ignore_down_{false};
  std::atomic<bool> ignore_reset_{false};
  std::atomic<std::uint64_t> syncs_{0};
  std::atomic<std::uint64_t> rpdos_{0};
  std::atomic<std::uint64_t> bad_frames_{0};
  std::atomic<std::int64_t> last_sync_rx_ns_{0};
  std::atomic<std::int64_t> last_answer_ns_{0};
  std::atomic<std::int64_t> max_answer_gap_ns_{0};
  bool answered_sync_ = false;
  int syncs_in_batch_ = 0;  // SYNCs answered in this process()

 public:
  ~DriveSim();
  DriveSim(const DriveSim&) = delete;
  DriveSim& operator=(const DriveSim&) = delete;
};

/// Real-time settings of the simulator's thread (cdhd-drive-sim --priority/--cpu, the bench):
/// the drives answer a SYNC within the master's sync window only when their thread is woken
/// at once, so on a loaded machine it runs SCHED_FIFO like the master's loop.
struct DriveSimThreadOptions {
  common::RealtimeOptions realtime{
      .priority = 0, .lock_memory = false, .spin_us = 0, .cpu = -1, .isolate_cpu = false};
  std::int64_t idle_wait_ns = 1'000'000;  // blocking wait for frames between ticks
  std::int64_t period_ns = 1'000'000;     // the master's SYNC period
  /// Busy-poll from this long before the next SYNC is due until as long after it (0: block
  /// only). A blocked thread takes tens of µs to wake on a datagram here; a drive answers at
  /// once. Costs 2 spin_ns of CPU per period.
  std::int64_t spin_ns = 0;
};

/// One wait of a drive simulator's loop: blocks (woken by a datagram) at most idle_ns, except
/// in the window of spin_ns around the next SYNC (last SYNC + period_ns), where it returns at
/// once so that the caller busy-polls. Real-time safe.
void drive_sim_wait(const DriveSim& sim, CanBus& bus, std::int64_t period_ns, std::int64_t spin_ns,
                    std::int64_t idle_ns) noexcept;

/// Runs a DriveSim on its own thread: process(), then a blocking wait for the next datagram
/// (woken by its arrival; at most idle_wait_ns for the time-driven work).
class DriveSimThread {
 public:
  DriveSimThread(DriveSim& sim, CanBus& bus, const DriveSimThreadOptions& options = {});
  ~DriveSimThread();
  DriveSimThread(const DriveSimThread&) = delete;
  DriveSimThread& operator=(const DriveSimThread&) = delete;
  /// What the thread's real-time set-up achieved (valid once started() is true).
  [[nodiscard]] common::RealtimeReport report() const noexcept;
  [[nodiscard]] bool started() const noexcept { return started_.load(); }
  /// "" when every real-time setting was granted, else what was refused.
  [[nodiscard]] std::string refusals() const;
  void stop() noexcept;

 private:
  DriveSim& sim_;
  CanBus& bus_;
  DriveSimThreadOptions options_;
  common::RealtimeReport report_{};
  std::atomic<bool> started_{false};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace cdhd::device::can

namespace cdhd::device {
/// The drive simulator's config matching a device config (node ids, encoder scaling; the
/// count offsets are the ones the config's zero offsets expect).
can::DriveSimConfig drive_sim_config(const CanDeviceConfig& c);
}  // namespace cdhd::device
