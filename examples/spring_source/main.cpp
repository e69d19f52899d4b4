// spring_source: a virtual spring as a force source. A 1 kHz cycle on common::LoopThread
// reads the newest <device>/measured_cp pose and posts a <device>/servo_cf force pulling the
// handle to an anchor point. The cycle never touches DDS, allocates or locks: Reader::read
// and Writer::post are wait-free (the DDS threads do the rest).
#include <CLI/CLI.hpp>
#include <cdhd/common/cli_checks.hpp>
#include <cdhd/common/dds.hpp>
#include <cdhd/common/dds_cli.hpp>
#include <cdhd/common/loop_thread.hpp>
#include <cdhd/common/topics.hpp>
#include <cdhd/common/version.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

namespace cc = cdhd::common;
namespace topics = cdhd::common::topics;

class Spring : public cc::CyclicTask {
 public:
  Spring(cc::Reader<cdhd::PoseGrasp>& poses, cc::Writer<cdhd::ForceCommand>& forces,
         std::uint32_t source_id, cc::msg::Vec3 anchor, double stiffness)
      : poses_(poses), forces_(forces), anchor_(anchor), k_(stiffness) {
    command_.source_id = source_id;
  }
  void activate(std::int64_t) noexcept override {}
  void cycle(std::int64_t, const cc::msg::LoopTiming&) noexcept override {
    cc::msg::PoseGrasp pose;
    if (!poses_.read(0, pose)) return;  // no new pose since the last cycle: nothing to answer
    for (int i = 0; i < 3; ++i) command_.force[i] = -k_ * (pose.position[i] - anchor_[i]);  // N
    command_.pose_seq = pose.header.seq;  // the master measures the round trip from it
    command_.pose_stamp_ns = pose.header.stamp_ns;
    forces_.post(command_);
    ++answered_;
  }
  void deactivate(std::int64_t) noexcept override {}
  std::uint64_t answered() const noexcept { return answered_; }

 private:
  cc::Reader<cdhd::PoseGrasp>& poses_;
  cc::Writer<cdhd::ForceCommand>& forces_;
  cc::msg::Vec3 anchor_;
  double k_;
  cc::msg::ForceCommand command_{};
  std::uint64_t answered_ = 0;
};

int main(int argc, char** argv) {
  // The SDK's profiles unless $CDHD_DDS_PROFILES names others (or --profiles-file does).
  ::setenv("CDHD_DDS_PROFILES", CDHD_SDK_PROFILES_FILE, 0);
  // The SDK's start-up layer (docs/config.md, "Command line").
  cc::App start("spring_source", "spring_source: a virtual spring force source (cdhd SDK example)");
  CLI::App& app = start.cli();
  cc::DdsCli dds;
  cc::add_dds_options(start, dds);
  std::string device = "cdhd";
  std::uint32_t source_id = 1;
  cc::msg::Vec3 anchor{0.0, 0.0, 0.0};
  double stiffness = 50.0, duration_s = 5.0;
  std::string stream_qos = "spec";
  cc::add_device_name(start, device)->capture_default_str();
  app.add_option("--source-id", source_id, "servo_cf key (a source id of the master's config)");
  app.add_option("--anchor", anchor, "anchor x,y,z [m]")->delimiter(',');
  app.add_option("--stiffness", stiffness, "spring stiffness [N/m]")->capture_default_str();
  cc::App::add_duration_to(app, duration_s, "run this long [s]")->capture_default_str();
  cc::add_stream_qos(start, stream_qos)->capture_default_str();
  if (const int rc = start.parse(argc, argv); rc >= 0) return rc;
  const bool light = cc::is_light_stream_qos(stream_qos);
  // SI lengths: an anchor beyond 2 m was most likely given in millimetres.
  const std::string unit = cc::metres_look_like_millimetres("--anchor", anchor, 2.0);
  if (!unit.empty()) std::fprintf(stderr, "spring_source: warning: %s\n", unit.c_str());

  cc::Participant participant(cc::participant_options(dds, "spring_source"));  // before the loop
  const cc::StreamQos pose_qos = cc::stream_qos(light, topics::kMeasuredCp);
  cc::Reader<cdhd::PoseGrasp> poses(participant, topics::topic_name(device, topics::kMeasuredCp),
                                    pose_qos.reader_profile,
                                    pose_qos.reader_options<cdhd::PoseGrasp>());
  cc::WriterOptions wopt;
  wopt.publisher_thread = true;  // post() from the loop, DataWriter::write on this thread
  cc::Writer<cdhd::ForceCommand> forces(participant, topics::topic_name(device, topics::kServoCf),
                                        cc::stream_qos(light, topics::kServoCf).writer_profile,
                                        wopt);

  Spring spring(poses, forces, source_id, anchor, stiffness);
  cc::RealtimeOptions rt;
  rt.priority = 0;  // normal scheduling: an example must run anywhere (SCHED_FIFO: see docs)
  rt.lock_memory = false;
  cc::LoopThread loop(spring, 1000.0, rt);
  loop.start();
  const bool matched = forces.wait_for_matched(1, std::chrono::seconds(10));
  std::this_thread::sleep_for(std::chrono::duration<double>(duration_s));
  loop.request_stop();
  loop.join();
  std::printf("spring_source: master %s, cycles %llu, answered %llu, poses received %llu\n",
              matched ? "matched" : "not matched",
              static_cast<unsigned long long>(loop.stats().cycles),
              static_cast<unsigned long long>(spring.answered()),
              static_cast<unsigned long long>(poses.stats().received));
  return matched ? 0 : 1;
}
