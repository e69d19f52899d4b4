// The shipped profiles keep shared memory out of every default path (a frozen peer made
// Fast DDS 2.9.1's shared-memory transport and data-sharing abort the other process), and
// every participant has the fast discovery timing of docs/dds.md ("Discovery timing").
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <gtest/gtest.h>

#include <cdhd/common/topics.hpp>
#include <string>
#include <vector>

#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

using common::Participant;
namespace fdds = eprosima::fastdds::dds;
namespace topics = common::topics;

std::int64_t ns(const eprosima::fastrtps::Duration_t& d) {
  return static_cast<std::int64_t>(d.seconds) * 1000000000 + d.nanosec;
}

bool uses_shm(const fdds::DomainParticipantQos& q) {
  if (q.transport().use_builtin_transports) return true;  // builtin = UDPv4 + SHM
  for (const auto& t : q.transport().user_transports) {
    if (dynamic_cast<const eprosima::fastdds::rtps::SharedMemTransportDescriptor*>(t.get())) {
      return true;
    }
  }
  return false;
}

Participant make(const std::string& profile) {
  common::ParticipantOptions o = loopback_options("profile-" + profile);
  o.profile = profile;
  return Participant(o);
}

TEST(DdsTransportProfiles, DefaultParticipantsUseNoSharedMemory) {
  for (const char* profile : {"cdhd.participant", "cdhd.participant.udp",
                              "cdhd.participant.loopback", "cdhd.participant.loopback.udp"}) {
    Participant p = make(profile);
    EXPECT_FALSE(uses_shm(p.native().get_qos())) << profile;
  }
  for (const char* profile : {"cdhd.participant.shm", "cdhd.participant.loopback.shm"}) {
    Participant p = make(profile);
    EXPECT_TRUE(uses_shm(p.native().get_qos())) << profile << ": the opt-in variant";
  }
}

TEST(DdsTransportProfiles, EveryParticipantRediscoversARestartedPeerFast) {
  for (const char* profile :
       {"cdhd.participant", "cdhd.participant.udp", "cdhd.participant.loopback",
        "cdhd.participant.loopback.udp", "cdhd.participant.shm", "cdhd.participant.loopback.shm"}) {
    Participant p = make(profile);
    const auto& d = p.native().get_qos().wire_protocol().builtin.discovery_config;
    // A restarted peer waits for our next announcement (docs/dds.md): at most 100 ms.
    EXPECT_LE(ns(d.leaseDuration_announcementperiod), 100000000) << profile;
    // A peer frozen for 5 s (the fault plans' longest SIGSTOP) is kept, never dropped for
    // lease expiry: Fast DDS 2.9.1 does not always re-match a peer it dropped while that
    // peer kept it (docs/dds.md, "A freeze beyond the lease"); a killed one is forgotten
    // within 10 s.
    EXPECT_GT(ns(d.leaseDuration), 7000000000) << profile;
    EXPECT_LE(ns(d.leaseDuration), 10000000000) << profile;
    EXPECT_GE(d.initial_announcements.count, 10u) << profile;
    EXPECT_LE(ns(d.initial_announcements.period), 20000000) << profile;
  }
}

TEST(DdsTransportProfiles, DataSharingIsOffOnEveryTopicProfile) {
  Participant p(loopback_options("datasharing"));
  const std::string dev = unique_prefix();
  common::Writer<cdhd::PoseGrasp> stream_w(p, topics::topic_name(dev, topics::kMeasuredCp),
                                           topics::kMeasuredCp.writer_profile);
  common::Reader<cdhd::ForceCommand> stream_r(p, topics::topic_name(dev, topics::kServoCf),
                                              topics::kServoCf.reader_profile);
  common::Writer<cdhd::RobotPose> light_w(p, topics::topic_name(dev, topics::kRobotServoCp),
                                          topics::kLightStreamWriterProfile);
  common::Reader<cdhd::RobotWrench> light_r(p, topics::topic_name(dev, topics::kRobotMeasuredCf),
                                            topics::kLightStreamReaderProfile);
  common::Writer<cdhd::DeviceStatus> status_w(p, topics::topic_name(dev, topics::kStatus),
                                              topics::kStatus.writer_profile);
  common::Writer<cdhd::OperatingState> state_w(p, topics::topic_name(dev, topics::kOperatingState),
                                               topics::kOperatingState.writer_profile);
  common::Reader<cdhd::OperatingStateCommand> command_r(
      p, topics::topic_name(dev, topics::kStateCommand), topics::kStateCommand.reader_profile);
  const std::string other = unique_prefix();
  common::Reader<cdhd::DeviceStatus> status_r(p, topics::topic_name(other, topics::kStatus),
                                              topics::kStatus.reader_profile);
  common::Reader<cdhd::OperatingState> state_r(p,
                                               topics::topic_name(other, topics::kOperatingState),
                                               topics::kOperatingState.reader_profile);
  common::Writer<cdhd::OperatingStateCommand> command_w(
      p, topics::topic_name(other, topics::kStateCommand), topics::kStateCommand.writer_profile);
  EXPECT_EQ(stream_w.native().get_qos().data_sharing().kind(), fdds::OFF);
  EXPECT_EQ(light_w.native().get_qos().data_sharing().kind(), fdds::OFF);
  EXPECT_EQ(status_w.native().get_qos().data_sharing().kind(), fdds::OFF);
  EXPECT_EQ(state_w.native().get_qos().data_sharing().kind(), fdds::OFF);
  EXPECT_EQ(command_w.native().get_qos().data_sharing().kind(), fdds::OFF);
  EXPECT_EQ(stream_r.native().get_qos().data_sharing().kind(), fdds::OFF);
  EXPECT_EQ(light_r.native().get_qos().data_sharing().kind(), fdds::OFF);
  EXPECT_EQ(status_r.native().get_qos().data_sharing().kind(), fdds::OFF);
  EXPECT_EQ(state_r.native().get_qos().data_sharing().kind(), fdds::OFF);
  EXPECT_EQ(command_r.native().get_qos().data_sharing().kind(), fdds::OFF);
}

}  // namespace
}  // namespace cdhd::test
