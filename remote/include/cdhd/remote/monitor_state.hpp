#pragma once
// What the monitor knows about the running system, and the JSON stream format of the page
// (docs/monitor.md, "Stream format"). MonitorState is fed the samples of the device's and
// the nodes' topics (from the DDS queues, on one thread) and, once per display frame,
// builds one frame: every 1 kHz quantity decimated to the frame with its min and max over
// the frame's window (monitor_decimator.hpp), the device's points in the live pose from the
// loaded design (device/model.hpp), the per-source round-trip percentiles of the last second,
// and the operating-state history. No DDS, no threads, no clock: every call gets the time,
// so the format is unit-tested (tests/remote/test_monitor_state.cpp).

#include <array>
#include <cdhd/common/messages.hpp>
#include <cdhd/device/geometry.hpp>
#include <cdhd/device/workspace.hpp>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cdhd/remote/monitor_decimator.hpp"

namespace cdhd::remote {

/// Version of the stream format (hello and frame "version").
/// 2: every message with the keys of msg_json.hpp (`cdhd topic echo`'s), units in the keys.
inline constexpr int kMonitorStreamVersion = 2;

struct MonitorConfig {
  std::string device = "cdhd";  // topic prefix of the device
  std::uint32_t device_id = 0;  // samples of other device ids are ignored (0: device_id_for)
  std::vector<std::string> environments{"env"};             // <env>/contacts
  std::vector<std::string> nodes{"mapper", "psm1", "env"};  // <node>/status (NodeStatus)
  double display_rate_hz = 30.0;                            // [1, 120] Hz
  /// A topic silent longer than this is shown as not fresh (s).
  double pose_stale_s = 0.1;
  double status_stale_s = 0.5;
  double node_stale_s = 0.5;
  std::size_t history_length = 64;  // operating-state transitions kept (and commands sent)

  /// Throws common::ConfigError naming the field and the reason.
  void validate() const;
  /// device_id, or device_id_for(device) when 0.
  [[nodiscard]] std::uint32_t effective_device_id() const noexcept;
};

/// A state command the page sent (accepted or refused), for the log and the page.
struct CommandRecord {
  std::int64_t t_ns = 0;  // monotonic
  std::uint64_t wall_ns = 0;
  std::string command;  // enable, disable, pause, resume, clear_fault, home
  std::string remote;   // address:port of the sender
  bool accepted = false;
  std::string detail;  // why refused, or "sent"
};

class MonitorState {
 public:
  /// `geometry` (may be null: no points in the frames) must outlive the state. Validates
  /// the config (throws common::ConfigError). `start_ns`: monotonic time of t = 0.
  MonitorState(MonitorConfig config, const device::Geometry* geometry, std::int64_t start_ns);

  // Inputs, with the monotonic receive time. Samples of another device id are counted and
  // ignored; samples with non-finite values are counted and ignored.
  void add_pose(const common::msg::PoseGrasp& pose, std::int64_t rx_ns);
  void add_status(const common::msg::DeviceStatus& status, std::int64_t rx_ns);
  void set_operating_state(const common::msg::OperatingState& state, std::int64_t rx_ns);
  void add_force(const common::msg::ForceCommand& force, std::int64_t rx_ns);
  /// `env`: index into MonitorConfig::environments.
  void add_contacts(std::size_t env, const common::msg::ContactSet& contacts, std::int64_t rx_ns);
  /// `node`: index into MonitorConfig::nodes.
  void add_node_status(std::size_t node, const common::msg::NodeStatus& status, std::int64_t rx_ns);
  void add_command(const CommandRecord& record);
  /// Samples the DDS layer could not queue (the monitor fell behind), per topic kind.
  void set_dropped(const std::string& topic, std::uint64_t count);
  void set_clients(std::size_t clients) noexcept { clients_ = clients; }

  /// One frame of the stream (type "frame"); closes every decimation window.
  [[nodiscard]] nlohmann::json frame(std::int64_t now_ns);
  /// The first message to a new page (type "hello"): the device, the design, the whole
  /// history and command log.
  [[nodiscard]] nlohmann::json hello(std::int64_t now_ns) const;

  [[nodiscard]] const MonitorConfig& config() const noexcept { return config_; }

  /// Source slots tracked (servo_cf keys and status sources), at most this many.
  static constexpr std::size_t kMaxSources = 16;

 private:
  struct ForceTrack {
    std::uint32_t id = 0;
    std::int64_t rx_ns = 0;
    common::msg::ForceCommand last{};
    Extremes norm;  // |F| over the window
    std::uint64_t samples = 0;
  };
  struct SourceTrack {
    std::uint32_t id = 0;
    Extremes weight, round_trip;
    WindowPercentiles rtt_1s{1000000000};
  };
  struct HistoryEntry {
    std::int64_t t_ns = 0;  // monotonic receive time
    common::msg::OperatingState state;
  };

  [[nodiscard]] double seconds(std::int64_t t_ns) const noexcept;
  [[nodiscard]] nlohmann::json history_json(const HistoryEntry& e) const;
  [[nodiscard]] nlohmann::json command_json(const CommandRecord& c) const;
  [[nodiscard]] nlohmann::json points_json() const;
  // The parts of a frame; those of a decimated input close its window.
  [[nodiscard]] nlohmann::json pose_frame(std::int64_t now_ns);
  [[nodiscard]] nlohmann::json status_frame(std::int64_t now_ns);
  [[nodiscard]] nlohmann::json operating_state_frame(std::int64_t now_ns) const;
  [[nodiscard]] nlohmann::json forces_frame(std::int64_t now_ns);
  [[nodiscard]] nlohmann::json contacts_frame(std::int64_t now_ns);
  [[nodiscard]] nlohmann::json nodes_frame(std::int64_t now_ns) const;
  ForceTrack* force_track(std::uint32_t id);
  SourceTrack* source_track(std::uint32_t id);
  void reject(const char* topic) { ++rejected_[topic]; }

  MonitorConfig config_;
  std::uint32_t device_id_;
  const device::Geometry* geometry_;
  std::int64_t start_ns_;
  std::uint64_t frames_ = 0;

  // measured_cp
  std::optional<common::msg::PoseGrasp> pose_;
  std::int64_t pose_rx_ns_ = 0;
  Decimator pose_window_{4};  // x, y, z (m), rho (rad)
  std::uint64_t poses_ = 0;
  // status
  std::optional<common::msg::DeviceStatus> status_;
  std::int64_t status_rx_ns_ = 0;
  Decimator tension_window_{common::msg::kAllCables};
  Extremes tension_min_window_, tension_max_window_;  // min / max over the cables per sample
  std::uint64_t status_samples_ = 0;
  std::vector<SourceTrack> sources_;
  // servo_cf
  std::vector<ForceTrack> forces_;
  // operating_state
  std::optional<common::msg::OperatingState> state_;
  std::int64_t state_rx_ns_ = 0;
  std::deque<HistoryEntry> history_;
  std::uint64_t history_total_ = 0;
  std::uint64_t history_total_sent_ = 0;
  // contacts and nodes
  struct ContactTrack {
    std::optional<common::msg::ContactSet> last;
    std::int64_t rx_ns = 0;
    std::uint64_t samples = 0, window = 0;
  };
  std::vector<ContactTrack> contacts_;
  struct NodeTrack {
    std::optional<common::msg::NodeStatus> last;
    std::int64_t rx_ns = 0;
    std::uint64_t samples = 0;
  };
  std::vector<NodeTrack> nodes_;
  // commands
  std::deque<CommandRecord> commands_;
  std::uint64_t commands_total_ = 0, commands_total_sent_ = 0;
  // monitor health
  std::map<std::string, std::uint64_t> rejected_, foreign_, dropped_;
  std::uint64_t sources_overflow_ = 0;
  std::size_t clients_ = 0;
};

/// The useful-workspace boundary as the page draws it (/api/workspace): status "ready" with
/// the boundary points (m) and the outward triangles, or "empty" when the centre is outside.
nlohmann::json workspace_mesh_json(const device::VolumeResult& r);

/// Parses a command name of the page ("enable", "disable", "pause", "resume", "clear_fault",
/// "home"); false when unknown.
bool parse_command(const std::string& name, common::msg::OperatingCommandKind& out) noexcept;

}  // namespace cdhd::remote
