// The XML profiles of deploy/dds/ give each topic class the QoS of the architecture, and
// set-up errors name what is wrong.
#include <gtest/gtest.h>

#include <cdhd/common/topics.hpp>

#include "dds_test_support.hpp"

namespace cdhd::test {
namespace {

using common::Participant;
using common::Reader;
using common::Writer;
namespace fdds = eprosima::fastdds::dds;
namespace topics = common::topics;

std::int64_t ns(const eprosima::fastrtps::Duration_t& d) {
  return static_cast<std::int64_t>(d.seconds) * 1000000000 + d.nanosec;
}

TEST(DdsProfiles, StreamTopicsAreBestEffortKeepLastOneWithA2msDeadline) {
  Participant p(loopback_options("qos"));
  const std::string dev = unique_prefix();
  Writer<cdhd::PoseGrasp> w(p, topics::topic_name(dev, topics::kMeasuredCp),
                            topics::kMeasuredCp.writer_profile);
  Reader<cdhd::ForceCommand> r(p, topics::topic_name(dev, topics::kServoCf),
                               topics::kServoCf.reader_profile);
  const fdds::DataWriterQos wq = w.native().get_qos();
  EXPECT_EQ(wq.reliability().kind, fdds::BEST_EFFORT_RELIABILITY_QOS);
  EXPECT_EQ(wq.history().kind, fdds::KEEP_LAST_HISTORY_QOS);
  EXPECT_EQ(wq.history().depth, 1);
  EXPECT_EQ(wq.durability().kind, fdds::VOLATILE_DURABILITY_QOS);
  EXPECT_EQ(ns(wq.deadline().period), 2000000);
  EXPECT_EQ(wq.liveliness().kind, fdds::MANUAL_BY_TOPIC_LIVELINESS_QOS);
  const fdds::DataReaderQos rq = r.native().get_qos();
  EXPECT_EQ(rq.reliability().kind, fdds::BEST_EFFORT_RELIABILITY_QOS);
  EXPECT_EQ(rq.history().depth, 1);
  EXPECT_EQ(ns(rq.deadline().period), 2000000);
  EXPECT_LE(ns(wq.liveliness().lease_duration), ns(rq.liveliness().lease_duration));
}

TEST(DdsProfiles, StatusIsReliableAndOperatingStateTransientLocal) {
  Participant p(loopback_options("qos2"));
  const std::string dev = unique_prefix();
  Writer<cdhd::DeviceStatus> status(p, topics::topic_name(dev, topics::kStatus),
                                    topics::kStatus.writer_profile);
  Writer<cdhd::OperatingState> state(p, topics::topic_name(dev, topics::kOperatingState),
                                     topics::kOperatingState.writer_profile);
  Reader<cdhd::OperatingStateCommand> command(p, topics::topic_name(dev, topics::kStateCommand),
                                              topics::kStateCommand.reader_profile);
  EXPECT_EQ(status.native().get_qos().reliability().kind, fdds::RELIABLE_RELIABILITY_QOS);
  EXPECT_EQ(state.native().get_qos().reliability().kind, fdds::RELIABLE_RELIABILITY_QOS);
  EXPECT_EQ(state.native().get_qos().durability().kind, fdds::TRANSIENT_LOCAL_DURABILITY_QOS);
  EXPECT_EQ(command.native().get_qos().reliability().kind, fdds::RELIABLE_RELIABILITY_QOS);
  EXPECT_EQ(command.native().get_qos().durability().kind, fdds::VOLATILE_DURABILITY_QOS);
}

TEST(DdsProfiles, DomainIdComesFromTheOptionOrTheProfile) {
  Participant explicit_domain(loopback_options("domain"));
  EXPECT_EQ(explicit_domain.domain_id(), kTestDomain);
  EXPECT_EQ(explicit_domain.native().get_domain_id(), kTestDomain);
  common::ParticipantOptions o = loopback_options("profile-domain");
  o.domain_id.reset();
  Participant from_profile(o);
  EXPECT_EQ(from_profile.domain_id(), 0u);  // <domainId> of the profile
}

TEST(DdsProfiles, ErrorsNameTheFileTheProfileOrTheTopic) {
  common::ParticipantOptions missing = loopback_options("missing");
  missing.profiles_file = "/nonexistent/cdhd_profiles.xml";
  try {
    Participant p(missing);
    FAIL() << "no error for a missing profiles file";
  } catch (const common::DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/cdhd_profiles.xml"), std::string::npos);
  }
  common::ParticipantOptions unknown = loopback_options("unknown");
  unknown.profile = "cdhd.participant.nonexistent";
  try {
    Participant p(unknown);
    FAIL() << "no error for an unknown participant profile";
  } catch (const common::DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("cdhd.participant.nonexistent"), std::string::npos);
  }
  Participant p(loopback_options("errors"));
  const std::string name = topics::topic_name(unique_prefix(), topics::kMeasuredCp);
  try {
    Writer<cdhd::PoseGrasp> w(p, name, "cdhd.no.such.writer");
    FAIL() << "no error for an unknown writer profile";
  } catch (const common::DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("cdhd.no.such.writer"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find(name), std::string::npos);
  }
  // A topic name is bound to one type.
  Writer<cdhd::PoseGrasp> pose(p, name, topics::kMeasuredCp.writer_profile);
  EXPECT_THROW(Writer<cdhd::ForceCommand>(p, name, topics::kServoCf.writer_profile),
               common::DdsError);
}

TEST(DdsProfiles, LoadingTheSameFileTwiceIsHarmless) {
  EXPECT_NO_THROW(common::load_dds_profiles(common::default_profiles_file()));
  EXPECT_NO_THROW(common::load_dds_profiles(common::default_profiles_file()));
  EXPECT_EQ(topics::topic_name("cdhd", topics::kMeasuredCp), "cdhd/measured_cp");
  EXPECT_EQ(topics::topic_name("psm1", topics::kRobotMeasuredCf), "psm1/measured_cf");
}

}  // namespace
}  // namespace cdhd::test
