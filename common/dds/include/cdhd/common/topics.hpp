#pragma once
// DDS topic names and the QoS profile of each topic (deploy/dds/cdhd_profiles.xml).
// Names follow CRTK: "<prefix>/measured_cp" etc., with the prefix naming the device, the
// environment or the robot ("cdhd" by default for the device).

#include <chrono>
#include <cstddef>
#include <string>
#include <string_view>

namespace cdhd::common::topics {

/// A topic of the stack: name suffix and the writer / reader profiles that carry its QoS.
struct TopicSpec {
  std::string_view suffix;
  std::string_view writer_profile;
  std::string_view reader_profile;
};

inline constexpr std::string_view kDefaultDevice = "cdhd";

// Device (master process) topics, prefix = device name.
/// cdhd::PoseGrasp, master -> remote, 1 kHz.
inline constexpr TopicSpec kMeasuredCp{"measured_cp", "cdhd.stream.writer", "cdhd.stream.reader"};
/// cdhd::ForceCommand (keyed by source_id), force sources -> master, 1 kHz per source.
inline constexpr TopicSpec kServoCf{"servo_cf", "cdhd.stream.writer", "cdhd.stream.reader"};
/// cdhd::DeviceStatus, master -> anyone, 50-100 Hz.
inline constexpr TopicSpec kStatus{"status", "cdhd.status.writer", "cdhd.status.reader"};
/// cdhd::OperatingState, master -> anyone, on change, transient local.
inline constexpr TopicSpec kOperatingState{"operating_state", "cdhd.state.writer",
                                           "cdhd.state.reader"};
/// cdhd::OperatingStateCommand, anyone -> master, on demand.
inline constexpr TopicSpec kStateCommand{"state_command", "cdhd.command.writer",
                                         "cdhd.command.reader"};

// Virtual environment topics, prefix = environment name.
/// cdhd::ContactSet, renderer -> master and viewers, 1 kHz.
inline constexpr TopicSpec kContacts{"contacts", "cdhd.stream.writer", "cdhd.stream.reader"};

// Robot topics, prefix = robot name.
/// cdhd::RobotPose, mapper -> robot, 1 kHz.
inline constexpr TopicSpec kRobotServoCp{"servo_cp", "cdhd.stream.writer", "cdhd.stream.reader"};
/// cdhd::RobotPose, robot -> mapper, 1 kHz.
inline constexpr TopicSpec kRobotMeasuredCp{"measured_cp", "cdhd.stream.writer",
                                            "cdhd.stream.reader"};
/// cdhd::RobotWrench, robot -> mapper, 1 kHz.
inline constexpr TopicSpec kRobotMeasuredCf{"measured_cf", "cdhd.stream.writer",
                                            "cdhd.stream.reader"};

// Node topics, prefix = node name (the mapper's, the robot's, the environment's name).
/// cdhd::NodeStatus, node -> anyone, 50 Hz.
inline constexpr TopicSpec kNodeStatus{"status", "cdhd.status.writer", "cdhd.status.reader"};

/// Light variant of the 1 kHz stream profiles: no DDS deadline / liveliness (lower latency
/// on Fast DDS 2.9); readers then set ReaderOptions::deadline = kStreamDeadline. Both ends
/// of a topic must use the same variant.
inline constexpr std::string_view kLightStreamWriterProfile = "cdhd.stream.light.writer";
inline constexpr std::string_view kLightStreamReaderProfile = "cdhd.stream.light.reader";
/// Deadline of the 1 kHz streams (the cdhd.stream profiles carry it as DDS QoS).
inline constexpr std::chrono::nanoseconds kStreamDeadline{2000000};
/// Depth of the measured_cp hand-off to the publisher thread (WriterOptions::handoff_depth)
/// of every pose writer, the master's (DdsIo::kPoseHandoffDepth) and cdhd-bench's: at 1 kHz,
/// a publisher thread late by up to this many periods still sends every pose. 32 ms: a
/// normal-priority publisher thread on a loaded 2-core machine is starved for more than
/// 16 ms now and then; and the oldest queued pose is still younger than a source's
/// max_pose_age_s (50 ms), so its answer is not rejected as stale.
inline constexpr std::size_t kPoseHandoffDepth = 32;

/// "<prefix>/<suffix>", e.g. topic_name("cdhd", kMeasuredCp) == "cdhd/measured_cp".
inline std::string topic_name(std::string_view prefix, const TopicSpec& spec) {
  std::string name;
  name.reserve(prefix.size() + 1 + spec.suffix.size());
  name.append(prefix).append("/").append(spec.suffix);
  return name;
}

}  // namespace cdhd::common::topics
