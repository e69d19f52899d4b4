#pragma once
// The virtual-environment renderer (`cdhd-virtual-env`, docs/virtual_env.md).
//
// Three contact points of the operator's hand, each rendered by a god-object proxy
// (proxy.hpp) against the scene (scene.hpp): the handle's tool point and the fingertips F1
// (C3, index) and F2 (C4, thumb), placed by the device model (docs/model.md §2) from the
// pose and the grasp ρ. Their forces are mapped to the 7-DOF whole-hand wrench of
// docs/model.md §3 about the handle centre x:
//
//   F  = f_T + f_1 + f_2
//   M  = (p_T - x) x f_T + (c_3 - x) x f_1 + (c_4 - x) x f_2
//   τρ = f_1 · ∂c_3/∂ρ + f_2 · ∂c_4/∂ρ   (= m (g21·f_C4 − g11·f_C3); τρ ρ̇ is the power)
//
// so the wrench is exactly dual to the hand's velocity: F·ẋ + M·ω + τρ ρ̇ = Σ f_i · ṗ_i.
//
// The node (VirtualEnvNode) reads <dev>/measured_cp, renders on a common::LoopThread at the
// loop rate (never on a DDS callback) and posts <dev>/servo_cf (its source id; echoing the
// seq and stamp of the pose it answers), <env>/contacts every cycle and <env>/status
// (NodeStatus, ~50 Hz). When the pose stream is silent for longer than the hold time, the
// force fades to zero (no step), the node says HOLDING / kNodeMasterLost, the proxies are
// reset and, when poses return, the force fades in again.

#include <atomic>
#include <cdhd/common/dds.hpp>
#include <cdhd/common/loop_thread.hpp>
#include <cdhd/common/messages.hpp>
#include <cdhd/device/geometry.hpp>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "cdhd/remote/proxy.hpp"
#include "cdhd/remote/scene.hpp"

namespace cdhd::remote {

using Wrench = Eigen::Matrix<double, 7, 1>;

/// Indices of the hand's contact points.
enum HandPoint : int { kToolPoint = 0, kFinger1 = 1, kFinger2 = 2 };
inline constexpr int kHandPoints = 3;

/// The hand in SI units: handle centre x (m), platform rotation R, grasp ρ, twist.
struct HandPose {
  Vec3 x = Vec3::Zero();
  Mat3 R = Mat3::Identity();
  double rho = 0.0;
  Vec3 v = Vec3::Zero();  // m/s
  Vec3 w = Vec3::Zero();  // rad/s
  double rho_rate = 0.0;  // rad/s
};

/// A PoseGrasp as a HandPose (orientation normalised). Real-time safe.
HandPose hand_pose(const common::msg::PoseGrasp& pose) noexcept;
/// Whether a pose is usable: finite, unit quaternion within 10 %, grasp in [0, π/2], position
/// within 10 m. Real-time safe.
bool valid_pose(const common::msg::PoseGrasp& pose) noexcept;

/// The fingertips of the device model in the platform frame (m), derived from the documented
/// geometry (docs/model.md §2: c3 = [m sin ρ, m cos ρ, gz − h], c4 = [−m sin ρ, m cos ρ, gz − h])
/// and their derivatives with respect to ρ. Real-time safe.
class HandModel {
 public:
  explicit HandModel(const device::Geometry& g) noexcept;
  void fingertips(double rho, Vec3& f1, Vec3& f2) const noexcept;
  void fingertip_rates(double rho, Vec3& df1, Vec3& df2) const noexcept;  // ∂/∂ρ

 private:
  double m_ = 0.0;  // finger radius (m)
  double z_ = 0.0;  // gz - h (m)
};

/// Whole-hand wrench (docs/model.md §3) of the point forces `f` at the world points `p`
/// about the handle centre x; `dp1`, `dp2` are ∂c3/∂ρ, ∂c4/∂ρ in the world frame.
/// Real-time safe.
Wrench hand_wrench(const Vec3& x, const std::array<Vec3, kHandPoints>& p,
                   const std::array<Vec3, kHandPoints>& f, const Vec3& dp1,
                   const Vec3& dp2) noexcept;

/// One rendering step's result.
struct HandContact {
  std::array<ProxyResult, kHandPoints> points{};
  std::array<Vec3, kHandPoints> positions{};  // the device points (m)
  Wrench wrench = Wrench::Zero();             // on the operator, about x
  bool grasping = false;                      // F1 and F2 on one object from opposite sides
  int contacts = 0;                           // points in contact
};

/// The three proxies and the wrench map. Real-time safe after construction.
class HandRenderer {
 public:
  /// `scene` must outlive the renderer.
  HandRenderer(const Scene& scene, const device::Geometry& geometry);
  /// The proxies restart at the hand's points on the next render (no force).
  void reset() noexcept;
  const HandContact& render(const HandPose& pose) noexcept;
  [[nodiscard]] const HandContact& last() const noexcept { return contact_; }
  [[nodiscard]] const HandModel& model() const noexcept { return model_; }
  /// Fills `out` with one contact per point in contact (at most 3). Real-time safe.
  void contacts(common::msg::ContactSet& out) const noexcept;

 private:
  const Scene& scene_;
  HandModel model_;
  std::array<ProxyPoint, kHandPoints> proxies_{};
  HandContact contact_{};
};

struct VirtualEnvConfig {
  std::string device = "cdhd";  // topic prefix of the device
  std::uint32_t device_id = 0;  // render only poses of this device id (0: device_id_for(device))
  std::string name = "env";     // environment name: <name>/contacts, <name>/status
  std::uint32_t source_id = 3;  // key of our servo_cf instance
  bool light_qos = false;       // cdhd.stream.light profiles (peers must use them too)
  double rate_hz = 1000.0;      // loop rate, [100, 4000]
  /// A new pose starts a cycle at once (LoopWake, loop_thread.hpp): answered without waiting
  /// for the next tick; cycles then follow the poses (no pose: ticks at rate_hz; poses faster
  /// than the loop: at most 4 x rate_hz). false: fixed-rate cycles.
  bool wake_on_pose = true;
  /// A new pose is answered on the DDS thread that received it: that thread runs the cycle
  /// (common::LoopThread::run_cycle_here) and writes the force at once, so the answer
  /// crosses no thread hand-off; the loop thread runs the cycles only while poses pause
  /// (hold, fade) or while a cycle of its own is running (then wake_on_pose). false: every
  /// cycle on the loop thread.
  bool answer_on_receipt = true;
  double status_rate_hz = 50.0;  // <env>/status, (0, rate_hz]
  /// measured_cp silent for longer than this: master lost, fade the force out (> 0).
  std::chrono::nanoseconds hold = std::chrono::milliseconds(50);
  double fade_s = 0.05;     // fade out (pose lost) and in (poses back), > 0
  double max_force = 20.0;  // N, > 0: the wrench is scaled so that |F| stays below
  common::RealtimeOptions realtime{.priority = 0, .lock_memory = false, .spin_us = 0};

  /// Throws common::ConfigError naming the field and the reason.
  void validate() const;
};

/// Totals since start, readable from any thread.
struct VirtualEnvStats {
  std::uint64_t cycles = 0;
  std::uint64_t poses = 0;           // valid poses of our device rendered
  std::uint64_t rejected = 0;        // non-finite or out-of-range poses
  std::uint64_t foreign_poses = 0;   // poses of another device id (ignored)
  std::uint64_t commands = 0;        // servo_cf posted
  std::uint64_t contact_sets = 0;    // contacts posted
  std::uint64_t statuses = 0;        // status posted
  std::uint64_t silences = 0;        // times the pose stream went silent beyond the hold
  std::uint64_t contact_cycles = 0;  // rendered poses with at least one point in contact
  std::uint64_t contact_onsets = 0;  // free -> contact transitions, summed over the points
  std::uint64_t grasp_cycles = 0;    // rendered poses with a pinch grasp
  std::uint64_t overruns = 0;
  double max_force = 0.0;         // N, largest |F| commanded
  double max_grasp_moment = 0.0;  // N*m, largest |τρ| commanded
  common::msg::NodeState state = common::msg::NodeState::kStarting;
  std::uint32_t flags = 0;
};

/// The loop-side work of the node: one cycle reads the newest pose, renders, posts. Separate
/// from VirtualEnvNode so that tests can run cycles on their own thread (allocation trap).
class VirtualEnvTask final : public common::CyclicTask {
 public:
  VirtualEnvTask(const VirtualEnvConfig& config, const Scene& scene,
                 const device::Geometry& geometry, common::Reader<cdhd::PoseGrasp>& poses,
                 common::Writer<cdhd::ForceCommand>& forces,
                 common::Writer<cdhd::ContactSet>& contacts,
                 common::Writer<cdhd::NodeStatus>& status, common::LoopWake* wake = nullptr);
  void activate(std::int64_t now_ns) noexcept override;
  void cycle(std::int64_t now_ns, const common::msg::LoopTiming& timing) noexcept override;
  void deactivate(std::int64_t now_ns) noexcept override;
  /// The node's pose wake-up (VirtualEnvConfig::wake_on_pose), or nullptr: fixed-rate cycles.
  common::LoopWake* wake() noexcept override { return wake_; }

  [[nodiscard]] VirtualEnvStats stats() const noexcept;
  [[nodiscard]] const HandRenderer& renderer() const noexcept { return renderer_; }
  /// The last force command posted (loop thread, or a test running the cycles itself).
  [[nodiscard]] const common::msg::ForceCommand& last_command() const noexcept { return command_; }

 private:
  void post_status(std::int64_t now_ns, const common::msg::LoopTiming& timing) noexcept;

  const VirtualEnvConfig& config_;
  std::uint32_t device_id_ = 0;
  std::int64_t hold_ns_ = 0;
  std::int64_t status_period_ns_ = 20000000;
  common::Reader<cdhd::PoseGrasp>& poses_;
  common::Writer<cdhd::ForceCommand>& forces_;
  common::Writer<cdhd::ContactSet>& contacts_;
  common::Writer<cdhd::NodeStatus>& status_;
  common::LoopWake* wake_ = nullptr;
  HandRenderer renderer_;

  // Loop thread only.
  common::msg::PoseGrasp pose_{};
  common::msg::ForceCommand command_{};
  common::msg::ContactSet contact_set_{};
  common::msg::NodeStatus node_status_{};
  Wrench wrench_ = Wrench::Zero();  // last rendered (before fade)
  std::int64_t last_pose_ns_ = 0;
  std::int64_t last_cycle_ns_ = 0, last_status_ns_ = 0;
  bool have_pose_ = false;
  bool lost_ = false;
  bool zero_sent_ = true;  // while lost: the faded-out zero command went out
  int zero_repeats_ = 0;
  static constexpr int kZeroRepeats = 20;
  double weight_ = 0.0;
  std::uint64_t cycle_count_ = 0;
  std::array<bool, kHandPoints> in_contact_{};

  // Counters (written by the loop, read anywhere).
  std::atomic<std::uint64_t> cycles_{0}, poses_used_{0}, rejected_{0}, foreign_{0}, commands_{0},
      contact_sets_{0}, statuses_{0}, silences_{0}, contact_cycles_{0}, contact_onsets_{0},
      grasp_cycles_{0}, overruns_{0};
  std::atomic<double> max_force_{0.0}, max_grasp_{0.0};
  std::atomic<std::uint32_t> state_{0}, flags_{0};
};

/// The node: DDS endpoints, the task and its loop thread.
class VirtualEnvNode {
 public:
  /// Configure time: validates, creates the reader and writers on `participant` (create it
  /// from a normal-priority thread). Throws common::ConfigError / common::DdsError.
  VirtualEnvNode(common::Participant& participant, VirtualEnvConfig config, Scene scene,
                 const device::Geometry& geometry);
  ~VirtualEnvNode();
  VirtualEnvNode(const VirtualEnvNode&) = delete;
  VirtualEnvNode& operator=(const VirtualEnvNode&) = delete;

  /// Starts the loop thread.
  void start();
  /// Stops and joins the loop thread (idempotent).
  void stop();
  [[nodiscard]] VirtualEnvStats stats() const noexcept { return task_->stats(); }
  /// Configure time: waits for a pose writer and a force reader to match.
  bool wait_for_peer(std::chrono::milliseconds timeout) const;
  [[nodiscard]] const VirtualEnvConfig& config() const noexcept { return config_; }
  [[nodiscard]] const Scene& scene() const noexcept { return scene_; }
  [[nodiscard]] const common::LoopThread& loop() const noexcept { return *loop_; }

 private:
  VirtualEnvConfig config_;
  Scene scene_;
  common::LoopWake wake_;  // notified by the pose reader (before it exists: declared first)
  std::atomic<VirtualEnvTask*> answering_task_{nullptr};  // answer_on_receipt, once made
  std::unique_ptr<common::Reader<cdhd::PoseGrasp>> poses_;
  std::unique_ptr<common::Writer<cdhd::ForceCommand>> forces_;
  std::unique_ptr<common::Writer<cdhd::ContactSet>> contacts_;
  std::unique_ptr<common::Writer<cdhd::NodeStatus>> status_;
  std::unique_ptr<VirtualEnvTask> task_;
  std::unique_ptr<common::LoopThread> loop_;
  bool running_ = false;
};

}  // namespace cdhd::remote
