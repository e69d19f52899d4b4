#pragma once
// DDS layer of the stack (Fast DDS 2.9): participant from the XML profiles in deploy/dds/,
// typed writers and readers over the generated IDL types, with deadline, liveliness and
// matching events exposed as counters and optional callbacks, and a real-time side that
// never waits on DDS.
//
// Usage (master process; see also remote/apps/cdhd_echo.cpp for the force-source side):
//
//   #include <cdhd/common/dds.hpp>
//   #include <cdhd/common/topics.hpp>
//   namespace dds = cdhd::common;
//   namespace topics = cdhd::common::topics;
//   using namespace cdhd::common::msg;   // plain sample types: PoseGrasp, ForceCommand, ...
//
//   // 1. Participant (configure time; Fast DDS threads inherit the creating thread's
//   //    scheduling: create it, and every writer and reader, before the loop thread, inside
//   //    a common::ScopedFifo(realtime.dds_priority) (realtime.hpp) to run the whole DDS
//   //    side SCHED_FIFO below the loop, or from a normal thread for SCHED_OTHER). The
//   //    profiles file is loaded once per process; profile: cdhd.participant (UDPv4 + SHM),
//   //    cdhd.participant.udp, cdhd.participant.loopback, cdhd.participant.loopback.udp.
//   dds::ParticipantOptions popt;
//   popt.profile = "cdhd.participant";           // --profile
//   popt.domain_id = 0;                          // optional, overrides the profile
//   popt.name = "cdhd-master";
//   dds::Participant participant(popt);
//   const std::string dev = "cdhd";              // device name = topic prefix
//
//   // 2. Pose writer, 1 kHz. publisher_thread: the loop calls post() (wait-free, no heap,
//   //    no lock) and a publisher thread calls DataWriter::write; write() from the loop is
//   //    NOT real-time safe (Fast DDS locks internally; see "Allocations" below).
//   dds::WriterOptions wopt;
//   wopt.publisher_thread = true;
//   dds::Writer<cdhd::PoseGrasp> pose_writer(participant, topics::topic_name(dev,
//       topics::kMeasuredCp), topics::kMeasuredCp.writer_profile, wopt);
//   //    loop: PoseGrasp pose; ...fill...; pose_writer.post(pose);  // seq and stamp set
//   //    pose_writer.last_seq() is the seq of the last post()/write().
//
//   // 3. Force reader, keyed per source: one LatestValue per source slot (kMaxForceSources).
//   dds::Reader<cdhd::ForceCommand> force_reader(participant, topics::topic_name(dev,
//       topics::kServoCf), topics::kServoCf.reader_profile);
//   //    loop, every cycle, real-time safe:
//   //    for (std::size_t s = 0; s < force_reader.slot_count(); ++s) {
//   //      const dds::SlotStatus st = force_reader.slot_status(s);   // atomics only
//   //      if (!st.used) continue;        // st.source_id, st.alive, st.deadline_missed,
//   //      ForceCommand cmd;              // st.received, st.lost, st.last_receive_ns
//   //      if (force_reader.read(s, cmd)) { /* new sample from st.source_id */ }
//   //    }
//   //    A deadline miss shows as st.deadline_missed increasing (about once per 2 ms of
//   //    silence); lost liveliness (or the writer gone) as st.alive == false.
//   //    Lower-latency variant (docs/dds.md): topics::kLightStreamWriterProfile /
//   //    kLightStreamReaderProfile on BOTH ends of a stream, and on the reader
//   //    ReaderOptions::deadline = topics::kStreamDeadline (the layer counts the misses;
//   //    st.alive then only follows matching, as there is no manual liveliness).
//
//   // 4. Status writer (reliable, 100 Hz) and operating_state writer (reliable, transient
//   //    local: a late joiner gets the current state), both posted from the loop.
//   dds::Writer<cdhd::DeviceStatus> status_writer(participant, topics::topic_name(dev,
//       topics::kStatus), topics::kStatus.writer_profile, wopt);
//   dds::Writer<cdhd::OperatingState> state_writer(participant, topics::topic_name(dev,
//       topics::kOperatingState), topics::kOperatingState.writer_profile, wopt);
//   //    OperatingState st; st.state = OperatingStateKind::kFault; st.set_reason("bus-off");
//   //    state_writer.post(st);   // only the newest posted sample is guaranteed to be sent,
//    //    unless WriterOptions::handoff_depth queues them (the master queues poses and states)
//
//   // 5. Command reader: every command matters, so queue them (queue_depth > 0).
//   dds::ReaderOptions<cdhd::OperatingStateCommand> copt;
//   copt.queue_depth = 16;
//   dds::Reader<cdhd::OperatingStateCommand> command_reader(participant, topics::topic_name(
//       dev, topics::kStateCommand), topics::kStateCommand.reader_profile, copt);
//   //    loop: OperatingStateCommand c; while (command_reader.pop(c)) { ... }
//
//   // 6. Before measuring: wait for discovery (hundreds of ms), configure time only.
//   pose_writer.wait_for_matched(1, std::chrono::seconds(5));
//
// Destroy writers and readers before their Participant.
//
// Threads: callbacks (ReaderOptions::on_sample etc.) run on Fast DDS threads, never on the
// loop. Destruction: a callback may be running on a Fast DDS thread while its owner shuts
// down, and DataReader::set_listener(nullptr) does not wait for it. Reader::close() ends the
// reader's callbacks (it waits for a running one; none starts afterwards) and the
// destructors do the same before deleting the entity. An owner whose callbacks or threads
// use other members (EchoNode: the answer uses the writer, the watchdog reads both) closes
// the reader first, then joins its threads, then destroys the entities (docs/dds.md). Every Writer
// and Reader attaches its own listener (Fast DDS 2.9.1 crashes on a missed deadline when only a
// parent entity has one); Participant, Publisher and Subscriber get none.
//
// Allocations: Writer::write() calls DataWriter::write, which takes Fast DDS mutexes and
// makes one heap allocation per call on this Fast DDS 2.9.1 build (best effort, keep last 1,
// SHM + UDPv4; measured by DdsLoopSide.DirectWriteAllocationsAreMeasured); so the loop uses
// post(). Reader::read(), slot_status(), stats(), pop() and Writer::post() are wait-free and
// allocation-free (allocation trap tests in tests/dds/test_dds_loop_side.cpp).
// More: docs/dds.md.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <fastdds/dds/core/status/StatusMask.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/ContentFilteredTopic.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

#include "cdhd/common/clock.hpp"
#include "cdhd/common/dds_types.hpp"
#include "cdhd/common/errors.hpp"
#include "cdhd/common/futex.hpp"
#include "cdhd/common/latest_value.hpp"
#include "cdhd/common/spsc_queue.hpp"

namespace cdhd::common {

/// $CDHD_DDS_PROFILES if set, else <deploy dir>/dds/cdhd_profiles.xml (common/deploy_paths.hpp).
std::string default_profiles_file();

/// Loads an XML profiles file into the Fast DDS factory, once per path per process (a
/// second call with the same path is a no-op; Fast DDS 2.9 rejects loading a file twice).
/// Throws DdsError naming the file if it cannot be read or parsed.
void load_dds_profiles(const std::string& path);

/// CLOCK_MONOTONIC in ns as the layer's unsigned receive times. Real-time safe (vDSO).
inline std::uint64_t receive_clock_ns() noexcept {
  return static_cast<std::uint64_t>(monotonic_ns());
}

struct ParticipantOptions {
  std::string profiles_file = default_profiles_file();
  std::string profile = "cdhd.participant";
  std::optional<std::uint32_t> domain_id;  // empty: the profile's <domainId>
  std::string name;                        // empty: the profile's name
  /// DDS Security: a node directory made by deploy/security/make_security.sh (identity_ca.pem,
  /// cert.pem, key.pem, permissions_ca.pem, governance.p7s, permissions.p7s). Non-empty: the
  /// participant gets the dds.sec.* properties of PKI-DH authentication, Access-Permissions
  /// and AES-GCM-GMAC over those files (added to the profile's properties; docs/security.md).
  std::string security_dir;
  /// TEST ONLY (fault tests): > 0 replaces the profile's transports by Fast DDS's test UDPv4
  /// transport dropping this percentage of the outgoing DATA messages (every Nth: it is
  /// deterministic), on the profile's interfaces (loopback for the loopback profiles); the
  /// built-in transports stay off (shared memory would bypass it). [0, 100].
  int test_drop_percent = 0;
};

/// The dds.sec.* participant properties (name, value) of DDS Security over the files of a
/// node directory (see ParticipantOptions::security_dir). Throws DdsError naming the
/// directory and the missing file.
std::vector<std::pair<std::string, std::string>> security_properties(const std::string& dir);

/// Remote participants seen by this participant's DDS Security (counters since creation).
struct AuthenticationStats {
  std::uint64_t authorized = 0;             // handshakes that succeeded
  std::uint64_t unauthorized = 0;           // handshakes or validations that failed (events)
  std::uint64_t rejected_participants = 0;  // distinct remote participants rejected
};

/// The generated PubSubType whose deserialize never throws. fastddsgen's code catches only
/// fastcdr's NotEnoughMemoryException: other malformed bytes from the wire (an unknown
/// encapsulation kind, ...) throw BadParamException out of DataReader::take (or out of the
/// key computation of a keyed topic, on the receive thread), and so std::terminate the
/// process. Found by tests/fuzz (fuzz_*_command, fuzz_pose_grasp); a malformed sample is now
/// dropped like any sample that does not deserialise. Participant::topic registers this.
template <typename PubSub>
class CheckedPubSub final : public PubSub {
 public:
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return PubSub::deserialize(payload, data);
    } catch (const std::exception&) {
      return false;
    }
  }
};

/// One DomainParticipant with one Publisher and one Subscriber (no listeners on them).
/// Configure time only; not copyable. Outlives its writers and readers.
class Participant {
 public:
  explicit Participant(const ParticipantOptions& options = {});
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  /// Finds or creates the topic `name` of type Wire (registering the type once).
  template <typename Wire>
  eprosima::fastdds::dds::Topic& topic(const std::string& name) {
    return topic(name, eprosima::fastdds::dds::TypeSupport(
                           new CheckedPubSub<typename WireTraits<Wire>::PubSub>()));
  }
  eprosima::fastdds::dds::Topic& topic(const std::string& name,
                                       eprosima::fastdds::dds::TypeSupport type);

  [[nodiscard]] eprosima::fastdds::dds::DomainParticipant& native() noexcept {
    return *participant_;
  }
  [[nodiscard]] eprosima::fastdds::dds::Publisher& publisher() noexcept { return *publisher_; }
  [[nodiscard]] eprosima::fastdds::dds::Subscriber& subscriber() noexcept { return *subscriber_; }
  [[nodiscard]] std::uint32_t domain_id() const noexcept { return domain_id_; }
  /// The participant lease (leaseDuration of its discovery QoS, as the profile set it): the
  /// peers drop this participant after that long without hearing from it. max(): infinite.
  [[nodiscard]] std::chrono::nanoseconds lease() const;
  /// DDS Security on (ParticipantOptions::security_dir or dds.sec.* in the profile).
  [[nodiscard]] bool secure() const noexcept { return secure_; }
  /// Authentication events (DDS threads count them; each rejected remote participant is
  /// logged once, as an error naming its GUID; the destructor logs the totals).
  [[nodiscard]] AuthenticationStats authentication() const noexcept;
  /// DDS Security: the certificate subject (PKI-DH's dds.cert.sn, e.g. "CN=echo,O=cdhd")
  /// that the remote participant `prefix` announced in its identity token, for participants
  /// this one discovered after authenticating them; empty when not secure or not known.
  /// The Access-Permissions plugin checked that participant's signed permissions against the
  /// subject of the certificate it authenticated with; Fast DDS 2.9.1 does not expose that
  /// subject itself, so this is the one the participant announces (an unmodified Fast DDS
  /// announces its own certificate's: docs/security.md). Any thread (a mutex).
  [[nodiscard]] std::string subject_of(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) const;
  /// The common name (CN) in a subject as subject_of() gives it ("" if none).
  static std::string common_name(const std::string& subject);

 private:
  class Listener;
  std::unique_ptr<Listener> listener_;
  bool secure_ = false;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::uint32_t domain_id_ = 0;
  std::mutex mutex_;  // topic creation
};

namespace detail {
// SCHED_FIFO `priority` for the calling (publisher) thread; a warning naming `what` if refused.
void raise_publisher_priority(int priority, const std::string& what);
bool wait_until_count(const std::atomic<std::int32_t>& count, std::int32_t at_least,
                      std::chrono::milliseconds timeout);
std::string describe(const char* what, const std::string& topic, std::string_view profile);
void warn_incompatible_qos(const char* side, const std::string& topic, std::uint32_t policy_id);
/// Admission of one entity's listener callbacks, so that its owner can wait for them at
/// destruction: Fast DDS's set_listener(nullptr) only stops callbacks that have not yet
/// fetched the listener, one that has is still running (or about to run) on a Fast DDS
/// thread. Every callback holds a Pass for its body; close() refuses new passes and waits
/// for the ones given out to be returned.
class CallbackGate {
 public:
  class Pass {
   public:
    explicit Pass(CallbackGate& gate) noexcept : gate_(gate), open_(gate.enter()) {}
    ~Pass() {
      if (open_) gate_.in_flight_.fetch_sub(1, std::memory_order_release);
    }
    Pass(const Pass&) = delete;
    Pass& operator=(const Pass&) = delete;
    /// False after close(): the callback must return at once.
    explicit operator bool() const noexcept { return open_; }

   private:
    CallbackGate& gate_;
    bool open_;
  };

  /// Configure time: no callback body starts after it; waits for the running ones. Never
  /// from a callback of the same gate (it would wait for itself). Idempotent.
  void close() noexcept {
    closed_.store(true, std::memory_order_seq_cst);
    while (in_flight_.load(std::memory_order_seq_cst) != 0) {
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
  }
  [[nodiscard]] bool closed() const noexcept { return closed_.load(std::memory_order_acquire); }

 private:
  // Counted in before the check (both seq_cst): close() either sees the count or the
  // callback sees closed_.
  bool enter() noexcept {
    in_flight_.fetch_add(1, std::memory_order_seq_cst);
    if (!closed_.load(std::memory_order_seq_cst)) return true;
    in_flight_.fetch_sub(1, std::memory_order_release);
    return false;
  }
  std::atomic<bool> closed_{false};
  std::atomic<std::int32_t> in_flight_{0};
};

// Keyed topics: any number of instances (Fast DDS: a limit <= 0 is unlimited). Writers only:
// each of our writers writes one key (Fast DDS's default of 10 instances is no limit to them).
inline void unlimited_instances(eprosima::fastdds::dds::ResourceLimitsQosPolicy& limits) noexcept {
  limits.max_instances = 0;
  limits.max_samples = 0;
}

/// Instances a keyed reader without expected keys (tools, monitors) keeps: Fast DDS keeps one
/// instance per key a reader has ever seen unless bounded, so a writer inventing keys would
/// grow every such reader without bound (measured: +11 MB/s in the master). Four times its
/// slots: room for writers that come and go.
inline constexpr std::int32_t kToolReaderInstances =
    4 * static_cast<std::int32_t>(msg::kMaxForceSources);

/// Bounds a keyed reader's history: `instances` instances of at most the history depth
/// (KEEP_LAST; 1 for KEEP_ALL) samples each.
void bound_instances(eprosima::fastdds::dds::DataReaderQos& qos, std::int32_t instances) noexcept;

/// Admission by key of a keyed topic's samples, before Fast DDS stores them: a custom content
/// filter (ContentFilteredTopic of the filter class registered for this filter alone) that
/// reads the key, the first member of the type (a 32-bit source id after the 4-byte CDR
/// encapsulation), from the serialized payload and accepts the expected keys only. A refused
/// sample never reaches the reader's history, so it creates no instance there (the DDS
/// resource limits alone would let unknown keys fill the instance table and lock a configured
/// key out). Writers of other processes do not know the filter class (it is registered in
/// this participant only), so the filter runs here, on the receive threads, and counts.
/// Configure time; destroy after the DataReader that uses topic().
class KeyFilter {
 public:
  KeyFilter(Participant& participant, eprosima::fastdds::dds::Topic& related,
            const std::vector<std::uint32_t>& keys, std::function<void(std::uint32_t)> on_refused);
  ~KeyFilter();
  KeyFilter(const KeyFilter&) = delete;
  KeyFilter& operator=(const KeyFilter&) = delete;

  [[nodiscard]] eprosima::fastdds::dds::TopicDescription& topic() noexcept;
  /// Samples refused (any thread, lock-free), and the key of the newest one.
  [[nodiscard]] std::uint64_t refused() const noexcept;
  [[nodiscard]] std::uint32_t last_refused() const noexcept;
  /// Accepts `payload` (a serialized sample with its encapsulation) if its key is in `keys`.
  static bool admits(const eprosima::fastrtps::rtps::SerializedPayload_t& payload,
                     const std::vector<std::uint32_t>& keys, std::uint32_t& key) noexcept;

  class Factory;

 private:
  Participant& participant_;
  std::string class_name_;
  std::unique_ptr<Factory> factory_;
  eprosima::fastdds::dds::ContentFilteredTopic* topic_ = nullptr;
};

/// The writer of a sample, printable (GUID: prefix|entity id).
std::string guid_string(const eprosima::fastrtps::rtps::InstanceHandle_t& handle);
}  // namespace detail

// ---------------------------------------------------------------------------------------
// Writer

struct WriterStats {
  std::uint64_t sent = 0;              // DataWriter::write succeeded
  std::uint64_t failed = 0;            // DataWriter::write returned an error
  std::uint64_t posted = 0;            // post() calls (loop side)
  std::uint64_t superseded = 0;        // posted, but replaced or dropped before being sent
  std::uint64_t deadline_missed = 0;   // offered deadline missed events (total count)
  std::uint64_t liveliness_lost = 0;   // liveliness lost events (total count)
  std::uint64_t incompatible_qos = 0;  // readers rejected for incompatible QoS
  std::int32_t matched = 0;            // readers currently matched
};

struct WriterOptions {
  /// Start a publisher thread fed by post(): the loop side never calls into Fast DDS.
  bool publisher_thread = false;
  /// SCHED_FIFO priority of the publisher thread alone (0: inherit the creator's scheduling,
  /// which is how the nodes give it their realtime.dds_priority together with every Fast DDS
  /// thread: ScopedFifo). If not permitted: a warning, normal priority. Measured on the
  /// loaded 2-core VM: no clear gain with the light stream profiles, and worse with the
  /// specified ones (the FIFO thread then waits on Fast DDS mutexes held by normal-priority
  /// threads): docs/dds.md. No node uses it.
  int publisher_priority = 0;
  /// Hand-off from post() to the publisher thread: 0 keeps only the newest sample not yet
  /// taken (a latest-value slot: a sample posted while the thread is still writing the
  /// previous one replaces the waiting one); n > 0 queues up to n samples (lock-free SPSC),
  /// so a publisher thread late by less than n periods sends every sample, in order. A full
  /// queue drops the posted sample (counted as superseded).
  std::size_t handoff_depth = 0;
  /// DDS threads: called on matched-count change, missed deadline, lost liveliness.
  std::function<void(std::int32_t matched)> on_matched;
  std::function<void()> on_deadline_missed;
  std::function<void()> on_liveliness_lost;
  /// Tools (cdhd-bench's hand-off stage): called on the thread that publishes (the publisher
  /// thread, or write()'s caller) just before DataWriter::write, with the sample's seq.
  std::function<void(std::uint64_t seq)> on_write;
};

template <typename Wire>
class Writer {
 public:
  using Traits = WireTraits<Wire>;
  using Sample = typename Traits::Plain;

  /// Configure time. Throws DdsError if the profile is unknown or the writer cannot be made.
  Writer(Participant& participant, const std::string& topic_name, std::string_view writer_profile,
         WriterOptions options = {})
      : participant_(participant),
        topic_name_(topic_name),
        options_(std::move(options)),
        listener_(*this),
        queue_(std::max<std::size_t>(options_.handoff_depth, 1)) {
    auto& topic = participant_.template topic<Wire>(topic_name_);
    eprosima::fastdds::dds::DataWriterQos qos;
    if (participant_.publisher().get_datawriter_qos_from_profile(std::string(writer_profile),
                                                                 qos) ==
        eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      // Keyed topics: no instance limit (Fast DDS's default of 10 instances would refuse the
      // 11th key, on the writer and on every reader: a lock-out below the slot layer).
      if constexpr (Traits::kKeyed) detail::unlimited_instances(qos.resource_limits());
      writer_ = participant_.publisher().create_datawriter(
          &topic, qos, &listener_, eprosima::fastdds::dds::StatusMask::all());
    }
    if (writer_ == nullptr) {
      throw DdsError(detail::describe("cannot create DataWriter", topic_name_, writer_profile));
    }
    if (options_.publisher_thread) {
      thread_ = std::thread([this] {
        if (options_.publisher_priority > 0) {
          detail::raise_publisher_priority(options_.publisher_priority, topic_name_);
        }
        publisher_loop();
      });
    }
  }

  ~Writer() {
    if (thread_.joinable()) {
      stop_.store(true, std::memory_order_release);
      wake_.fetch_add(1, std::memory_order_release);
      futex_wake(wake_);
      thread_.join();
    }
    // No listener callback (on_matched, ...) may still be running when the members go.
    writer_->set_listener(nullptr);
    gate_.close();
    participant_.publisher().delete_datawriter(writer_);
  }
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// Publishes from the calling thread (use one thread per writer, and not together with
  /// post()). Sets header.seq to the next number; header.stamp_ns = now if it is 0.
  /// NOT real-time safe: Fast DDS takes internal mutexes (and may allocate).
  [[nodiscard]] bool write(const Sample& sample) { return publish(numbered(sample), wire_); }

  /// A cycle's output (CyclicTask::cycle_runs_here() as `here`): post() on the loop thread;
  /// in a cycle run on a DDS thread (LoopThread::run_cycle_here) published from the calling
  /// thread at once, like write(), on the writer the loop also post()s to (its own wire
  /// sample; the caller and the loop never number samples at once: the loop's gate; a sample
  /// still queued for the publisher thread may go out after it). `here` is NOT real-time
  /// safe in the loop's sense (Fast DDS mutexes). Returns the seq given to the sample.
  std::uint64_t post_or_write_here(const Sample& sample, bool here) {
    if (!here) return post(sample);
    const Sample s = numbered(sample);
    (void)publish(s, wire_here_);
    return s.header.seq;
  }

  /// Loop side: hands the sample to the publisher thread (needs publisher_thread). Sets
  /// seq and stamp like write(). WriterOptions::handoff_depth 0: only the newest sample not
  /// yet taken by the publisher thread is kept; n: up to n are queued. Real-time safe:
  /// wait-free, no heap, no lock (one futex wake syscall). Returns the seq given to the sample.
  std::uint64_t post(const Sample& sample) noexcept {
    const Sample s = numbered(sample);
    if (options_.handoff_depth > 0) {
      if (!queue_.push(s)) superseded_.fetch_add(1, std::memory_order_relaxed);
    } else {
      // Counted when it happens, not from the totals (posted - sent would also count the
      // sample the publisher thread is writing right now).
      if (handoff_.write(s)) superseded_.fetch_add(1, std::memory_order_relaxed);
    }
    posted_.fetch_add(1, std::memory_order_relaxed);
    wake_.fetch_add(1, std::memory_order_release);
    futex_wake(wake_);
    return s.header.seq;
  }

  /// Seq given to the last written or posted sample (0: none yet). Real-time safe.
  [[nodiscard]] std::uint64_t last_seq() const noexcept {
    return next_seq_.load(std::memory_order_relaxed);
  }

  /// Real-time safe snapshot of the counters.
  [[nodiscard]] WriterStats stats() const noexcept {
    WriterStats st;
    st.sent = sent_.load(std::memory_order_relaxed);
    st.failed = failed_.load(std::memory_order_relaxed);
    st.posted = posted_.load(std::memory_order_relaxed);
    st.superseded = superseded_.load(std::memory_order_relaxed);
    st.deadline_missed = deadline_missed_.load(std::memory_order_relaxed);
    st.liveliness_lost = liveliness_lost_.load(std::memory_order_relaxed);
    st.incompatible_qos = incompatible_qos_.load(std::memory_order_relaxed);
    st.matched = matched_.load(std::memory_order_relaxed);
    return st;
  }
  [[nodiscard]] std::int32_t matched() const noexcept {
    return matched_.load(std::memory_order_relaxed);
  }

  /// Configure time: waits until at least `readers` readers are matched.
  bool wait_for_matched(std::int32_t readers, std::chrono::milliseconds timeout) const {
    return detail::wait_until_count(matched_, readers, timeout);
  }

  [[nodiscard]] const std::string& topic_name() const noexcept { return topic_name_; }
  [[nodiscard]] eprosima::fastdds::dds::DataWriter& native() noexcept { return *writer_; }

 private:
  class Listener final : public eprosima::fastdds::dds::DataWriterListener {
   public:
    explicit Listener(Writer& w) : w_(w) {}
    void on_publication_matched(
        eprosima::fastdds::dds::DataWriter*,
        const eprosima::fastdds::dds::PublicationMatchedStatus& s) override {
      const detail::CallbackGate::Pass pass(w_.gate_);
      if (!pass) return;
      w_.matched_.store(s.current_count, std::memory_order_relaxed);
      if (w_.options_.on_matched) w_.options_.on_matched(s.current_count);
    }
    void on_offered_deadline_missed(
        eprosima::fastdds::dds::DataWriter*,
        const eprosima::fastdds::dds::OfferedDeadlineMissedStatus& s) override {
      const detail::CallbackGate::Pass pass(w_.gate_);
      if (!pass) return;
      w_.deadline_missed_.store(s.total_count, std::memory_order_relaxed);
      if (w_.options_.on_deadline_missed) w_.options_.on_deadline_missed();
    }
    void on_liveliness_lost(eprosima::fastdds::dds::DataWriter*,
                            const eprosima::fastdds::dds::LivelinessLostStatus& s) override {
      const detail::CallbackGate::Pass pass(w_.gate_);
      if (!pass) return;
      w_.liveliness_lost_.store(s.total_count, std::memory_order_relaxed);
      if (w_.options_.on_liveliness_lost) w_.options_.on_liveliness_lost();
    }
    void on_offered_incompatible_qos(
        eprosima::fastdds::dds::DataWriter*,
        const eprosima::fastdds::dds::OfferedIncompatibleQosStatus& s) override {
      const detail::CallbackGate::Pass pass(w_.gate_);
      if (!pass) return;
      w_.incompatible_qos_.store(s.total_count, std::memory_order_relaxed);
      detail::warn_incompatible_qos("writer", w_.topic_name_, s.last_policy_id);
    }

   private:
    Writer& w_;
  };

  // Copy of `sample` with the next seq and, if it has none, the current stamp.
  Sample numbered(const Sample& sample) noexcept {
    Sample s = sample;
    s.header.seq = next_seq_.fetch_add(1, std::memory_order_relaxed) + 1;
    if (s.header.stamp_ns == 0) s.header.stamp_ns = wire_clock_ns();
    return s;
  }

  bool publish(const Sample& s, Wire& wire) {
    if (options_.on_write) options_.on_write(s.header.seq);
    Traits::to_wire(s, wire);
    const bool ok = writer_->write(&wire);
    (ok ? sent_ : failed_).fetch_add(1, std::memory_order_relaxed);
    return ok;
  }

  void publisher_loop() {
    Sample s;
    while (true) {
      const std::uint32_t seen = wake_.load(std::memory_order_acquire);
      if (options_.handoff_depth > 0 ? queue_.pop(s) : handoff_.read(s)) {
        (void)publish(s, wire_);
        continue;
      }
      if (stop_.load(std::memory_order_acquire)) break;
      futex_wait(wake_, seen, std::chrono::milliseconds(100));
    }
  }

  Participant& participant_;
  std::string topic_name_;
  WriterOptions options_;
  detail::CallbackGate gate_;  // the listener's callbacks
  Listener listener_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  Wire wire_;       // preallocated wire sample of the publisher thread (or write()'s caller)
  Wire wire_here_;  // post_or_write_here()'s, on a DDS thread
  std::atomic<std::uint64_t> next_seq_{0};
  std::atomic<std::uint64_t> sent_{0}, failed_{0}, posted_{0}, superseded_{0};
  std::atomic<std::uint64_t> deadline_missed_{0}, liveliness_lost_{0}, incompatible_qos_{0};
  std::atomic<std::int32_t> matched_{0};
  LatestValue<Sample> handoff_;  // handoff_depth 0
  SpscQueue<Sample> queue_;      // handoff_depth > 0 (one unused slot otherwise)
  std::atomic<std::uint32_t> wake_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// ---------------------------------------------------------------------------------------
// Reader

/// What the loop knows about one source slot (a key of a keyed topic; slot 0 of an
/// unkeyed one). Snapshot of atomics, real-time safe.
struct SlotStatus {
  bool used = false;                  // a sample has been received into this slot
  std::uint32_t source_id = 0;        // key of the slot (keyed topics)
  bool alive = false;                 // false after liveliness lost or writer unmatched
  std::uint64_t received = 0;         // valid samples received
  std::uint64_t lost = 0;             // samples missing from sequence gaps
  std::uint64_t deadline_missed = 0;  // requested deadline missed events on this slot
  std::uint64_t liveliness_lost = 0;  // liveliness lost events of this slot's writer
  std::uint64_t last_seq = 0;         // header.seq of the newest sample
  std::uint64_t last_receive_ns = 0;  // receive_clock_ns() when the newest sample arrived
  // One writer owns a key at a time (the first; another once the owner is gone: Reader).
  std::uint64_t competing = 0;          // samples of another writer refused while it owned it
  std::uint64_t last_competing_ns = 0;  // receive_clock_ns() of the newest such sample
  std::uint64_t owner_changes = 0;      // another writer took the key over (a restart)
  std::uint64_t unauthorised = 0;       // samples of writers ReaderOptions::admit_owner refused
};

struct ReaderStats {
  std::uint64_t received = 0;          // valid samples, all slots
  std::uint64_t lost = 0;              // from sequence gaps, all slots
  std::uint64_t deadline_missed = 0;   // requested deadline missed events, all slots
  std::uint64_t liveliness_lost = 0;   // writers that lost liveliness (events)
  std::uint64_t slots_full = 0;        // samples of a new key dropped: no free slot
  std::uint64_t unknown_keys = 0;      // samples whose key is not an expected key (dropped)
  std::uint32_t last_unknown_key = 0;  // key of the newest such sample (valid if unknown_keys)
  std::uint64_t slots_reclaimed = 0;   // slots given to a new key after their writer was gone
  std::uint64_t competing = 0;         // samples of a writer that did not own their key
  std::uint64_t queue_full = 0;        // samples not queued: loop-side queue full
  std::uint64_t incompatible_qos = 0;  // writers rejected for incompatible QoS
  std::int32_t matched = 0;            // writers currently matched
  std::int32_t alive_writers = 0;      // writers currently alive (liveliness)
};

template <typename Wire>
struct ReaderOptions {
  using Sample = typename WireTraits<Wire>::Plain;
  /// Also queue every sample for pop() (0: no queue). For command streams.
  std::size_t queue_depth = 0;
  /// Keyed topics: the keys this reader serves (the master's configured source ids), at
  /// most kSlots, distinct. Expected key i owns slot i for the whole run: samples of any
  /// other key are counted (ReaderStats::unknown_keys, last_unknown_key) and dropped, so
  /// no number of unknown writers can lock a configured source out.
  /// Empty (tools, monitors): first come, first served; when every slot is taken, a slot
  /// whose writer is gone (unmatched or not alive) is given to the new key
  /// (ReaderStats::slots_reclaimed; the slot's counters restart, slot_status().source_id
  /// changes, so such callers must not cache a slot index across keys).
  std::vector<std::uint32_t> expected_keys;
  /// Deadline enforced by the layer (0: off), for the cdhd.stream.light profiles that carry
  /// no DDS deadline: a monitor thread counts one miss per slot for every period without a
  /// sample (as the DDS deadline QoS does) into SlotStatus::deadline_missed and calls
  /// on_deadline_missed. Checked every period / 2.
  std::chrono::nanoseconds deadline{0};
  /// DDS threads: every valid sample, with its slot (after it is stored for the loop).
  std::function<void(const Sample&, std::size_t slot)> on_sample;
  std::function<void(std::size_t slot)> on_deadline_missed;
  /// A slot's writer lost (alive = false) or regained (alive = true) liveliness.
  std::function<void(std::size_t slot, bool alive)> on_liveliness;
  std::function<void(std::int32_t matched)> on_matched;
  /// A sample whose key is not in expected_keys (dropped), with that key. With expected keys
  /// it runs on a Fast DDS receive thread, from the key filter (detail::KeyFilter), for every
  /// such sample: keep it short.
  std::function<void(std::uint32_t key)> on_unknown_key;
  /// Keyed topics: a key's owner (the writer whose samples fill its slot) keeps it while it
  /// is alive (matched, and live for the liveliness QoS) and has delivered within
  /// owner_timeout (0: while alive, whatever its silence); samples of any other writer of
  /// that key are refused and counted (SlotStatus::competing, last_competing_ns), and their
  /// sequence numbers count nowhere. Once the owner is gone, the next writer's sample makes
  /// it the owner: SlotStatus::owner_changes counts it, and the slot's sequence restarts
  /// (no loss counted across writers).
  std::chrono::nanoseconds owner_timeout{0};
  /// DDS threads: a competing writer's sample was refused for `slot` (every such sample).
  std::function<void(std::size_t slot, const eprosima::fastrtps::rtps::InstanceHandle_t& writer)>
      on_competing;
  /// DDS threads: may `writer` own `slot` at all (the master: does its identity, under DDS
  /// Security, hold the source id)? Asked before a writer becomes a key's owner, once per
  /// writer in a row; a writer refused never owns the key, its samples are counted
  /// (SlotStatus::unauthorised) and do not touch the owner's (not competing: the source is
  /// not faulted by a writer that may not write it). Empty: every writer may.
  std::function<bool(std::size_t slot, const eprosima::fastrtps::rtps::InstanceHandle_t& writer)>
      admit_owner;
};

template <typename Wire>
class Reader {
 public:
  using Traits = WireTraits<Wire>;
  using Sample = typename Traits::Plain;
  using Options = ReaderOptions<Wire>;
  /// Keyed topics (servo_cf): one slot per source, at most kMaxForceSources.
  static constexpr std::size_t kSlots = Traits::kKeyed ? msg::kMaxForceSources : 1;

  /// Configure time. Throws DdsError if the profile is unknown or the reader cannot be made.
  Reader(Participant& participant, const std::string& topic_name, std::string_view reader_profile,
         Options options = {})
      : participant_(participant),
        topic_name_(topic_name),
        options_(std::move(options)),
        listener_(*this) {
    if (options_.deadline.count() < 0) {
      throw DdsError("DDS topic '" + topic_name_ + "'", "ReaderOptions::deadline is negative");
    }
    if (options_.queue_depth > 0)
      queue_ = std::make_unique<SpscQueue<Sample>>(options_.queue_depth);
    reserve_expected_keys();
    auto& topic = participant_.template topic<Wire>(topic_name_);
    eprosima::fastdds::dds::DataReaderQos qos;
    if (participant_.subscriber().get_datareader_qos_from_profile(std::string(reader_profile),
                                                                  qos) ==
        eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      eprosima::fastdds::dds::TopicDescription* description = &topic;
      if constexpr (Traits::kKeyed) {
        // Bounded by key: with expected keys, only they pass the key filter (so their
        // instances are all the reader can hold, and unknown keys can never take a
        // configured key's place); without, a bounded table (kToolReaderInstances).
        const auto& keys = options_.expected_keys;
        if (!keys.empty()) {
          key_filter_ = std::make_unique<detail::KeyFilter>(participant_, topic, keys,
                                                            options_.on_unknown_key);
          description = &key_filter_->topic();
        }
        detail::bound_instances(qos, keys.empty() ? detail::kToolReaderInstances
                                                  : static_cast<std::int32_t>(keys.size()));
      }
      reader_ = participant_.subscriber().create_datareader(
          description, qos, &listener_, eprosima::fastdds::dds::StatusMask::all());
    }
    if (reader_ == nullptr) {
      throw DdsError(detail::describe("cannot create DataReader", topic_name_, reader_profile));
    }
    if (options_.deadline.count() > 0) monitor_ = std::thread([this] { monitor_loop(); });
  }

  ~Reader() {
    close();
    participant_.subscriber().delete_datareader(reader_);
  }

  /// Configure time: ends this reader's callbacks. When it returns, no listener callback
  /// and no ReaderOptions callback (on_sample, on_deadline_missed, on_liveliness, ...) is
  /// running or will run: the deadline monitor thread is joined, the listener detached, and
  /// a callback already running on a Fast DDS thread has returned (it waits for it). No
  /// sample is taken afterwards; read(), slot_status() and stats() keep the last values.
  /// Call it before destroying or stopping what the callbacks use (the destructor calls it;
  /// EchoNode calls it first, then joins its watchdog, then destroys its entities).
  /// Idempotent; never from one of this reader's callbacks (it would wait for itself).
  void close() noexcept {
    if (monitor_.joinable()) {
      stop_monitor_.store(true, std::memory_order_release);
      monitor_wake_.fetch_add(1, std::memory_order_release);
      futex_wake(monitor_wake_);
      monitor_.join();
    }
    reader_->set_listener(nullptr);
    gate_.close();
  }
  /// close() was called.
  [[nodiscard]] bool closed() const noexcept { return gate_.closed(); }
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  /// Loop side: newest sample of slot 0 (unkeyed topics), if one arrived since the last
  /// read. Real-time safe (one reader thread).
  bool read(Sample& out) noexcept { return slots_[0].value.read(out); }
  /// Loop side: newest sample of `slot` if one arrived since the last read of that slot.
  bool read(std::size_t slot, Sample& out) noexcept {
    return slot < kSlots && slots_[slot].value.read(out);
  }
  /// Loop side: next queued sample (queue_depth > 0). Real-time safe.
  bool pop(Sample& out) noexcept { return queue_ && queue_->pop(out); }

  [[nodiscard]] static constexpr std::size_t slot_count() noexcept { return kSlots; }

  /// Real-time safe snapshot of a slot.
  [[nodiscard]] SlotStatus slot_status(std::size_t slot) const noexcept {
    SlotStatus st;
    if (slot >= kSlots) return st;
    const Slot& s = slots_[slot];
    st.used = s.used.load(std::memory_order_acquire);
    st.source_id = s.source_id.load(std::memory_order_relaxed);
    st.alive = s.alive.load(std::memory_order_relaxed);
    st.received = s.received.load(std::memory_order_relaxed);
    st.lost = s.lost.load(std::memory_order_relaxed);
    st.deadline_missed = s.deadline_missed.load(std::memory_order_relaxed);
    st.liveliness_lost = s.liveliness_lost.load(std::memory_order_relaxed);
    st.last_seq = s.last_seq.load(std::memory_order_relaxed);
    st.last_receive_ns = s.last_receive_ns.load(std::memory_order_relaxed);
    st.competing = s.competing.load(std::memory_order_relaxed);
    st.last_competing_ns = s.last_competing_ns.load(std::memory_order_relaxed);
    st.owner_changes = s.owner_changes.load(std::memory_order_relaxed);
    st.unauthorised = s.unauthorised.load(std::memory_order_relaxed);
    return st;
  }

  /// Slot holding key `source_id`, or -1. Real-time safe.
  [[nodiscard]] int find_slot(std::uint32_t source_id) const noexcept {
    for (std::size_t i = 0; i < kSlots; ++i) {
      if (slots_[i].used.load(std::memory_order_acquire) &&
          slots_[i].source_id.load(std::memory_order_relaxed) == source_id) {
        return static_cast<int>(i);
      }
    }
    return -1;
  }

  /// Real-time safe snapshot of the totals.
  [[nodiscard]] ReaderStats stats() const noexcept {
    ReaderStats st;
    for (const Slot& s : slots_) {
      st.received += s.received.load(std::memory_order_relaxed);
      st.lost += s.lost.load(std::memory_order_relaxed);
      st.deadline_missed += s.deadline_missed.load(std::memory_order_relaxed);
    }
    st.liveliness_lost = liveliness_lost_.load(std::memory_order_relaxed);
    st.slots_full = slots_full_.load(std::memory_order_relaxed);
    st.unknown_keys = unknown_keys_.load(std::memory_order_relaxed);
    st.last_unknown_key = last_unknown_key_.load(std::memory_order_relaxed);
    st.slots_reclaimed = slots_reclaimed_.load(std::memory_order_relaxed);
    for (const Slot& s : slots_) st.competing += s.competing.load(std::memory_order_relaxed);
    if (key_filter_) {
      st.unknown_keys += key_filter_->refused();
      if (key_filter_->refused() > 0) st.last_unknown_key = key_filter_->last_refused();
    }
    st.queue_full = queue_full_.load(std::memory_order_relaxed);
    st.incompatible_qos = incompatible_qos_.load(std::memory_order_relaxed);
    st.matched = matched_.load(std::memory_order_relaxed);
    st.alive_writers = alive_writers_.load(std::memory_order_relaxed);
    return st;
  }
  [[nodiscard]] std::int32_t matched() const noexcept {
    return matched_.load(std::memory_order_relaxed);
  }
  /// Samples dropped because their key is not an expected key. Real-time safe.
  [[nodiscard]] std::uint64_t unknown_keys() const noexcept {
    return unknown_keys_.load(std::memory_order_relaxed) +
           (key_filter_ ? key_filter_->refused() : 0);
  }
  /// The writer that owns `slot` and the last one refused as competing (GUIDs; empty: none).
  /// Not real-time safe (the reader's mutex, strings).
  [[nodiscard]] std::pair<std::string, std::string> writers(std::size_t slot) const {
    if (slot >= kSlots) return {};
    std::lock_guard<std::mutex> lock(mutex_);
    const Slot& s = slots_[slot];
    const InstanceHandle none;
    return {s.writer == none ? std::string() : detail::guid_string(s.writer),
            s.competitor == none ? std::string() : detail::guid_string(s.competitor)};
  }

  /// Configure time: waits until at least `writers` writers are matched.
  bool wait_for_matched(std::int32_t writers, std::chrono::milliseconds timeout) const {
    return detail::wait_until_count(matched_, writers, timeout);
  }

  [[nodiscard]] const std::string& topic_name() const noexcept { return topic_name_; }
  [[nodiscard]] eprosima::fastdds::dds::DataReader& native() noexcept { return *reader_; }

 private:
  using InstanceHandle = eprosima::fastrtps::rtps::InstanceHandle_t;

  struct Slot {
    LatestValue<Sample> value;
    std::atomic<bool> used{false};
    std::atomic<std::uint32_t> source_id{0};
    bool reserved = false;  // owned by an expected key (set at construction)
    std::atomic<bool> alive{false};
    std::atomic<std::uint64_t> received{0}, lost{0}, deadline_missed{0}, liveliness_lost{0};
    std::atomic<std::uint64_t> last_seq{0}, last_receive_ns{0};
    std::atomic<std::uint64_t> competing{0}, last_competing_ns{0}, owner_changes{0};
    std::atomic<std::uint64_t> unauthorised{0};
    // DDS-thread side, under Reader::mutex_.
    InstanceHandle instance;
    InstanceHandle writer;      // the owner
    InstanceHandle competitor;  // the newest writer refused as competing
    InstanceHandle refused;     // the newest writer admit_owner refused
  };

  class Listener final : public eprosima::fastdds::dds::DataReaderListener {
   public:
    explicit Listener(Reader& r) : r_(r) {}
    void on_data_available(eprosima::fastdds::dds::DataReader* reader) override {
      const detail::CallbackGate::Pass pass(r_.gate_);
      if (!pass) return;
      r_.take_all(*reader);
    }
    void on_subscription_matched(
        eprosima::fastdds::dds::DataReader*,
        const eprosima::fastdds::dds::SubscriptionMatchedStatus& s) override {
      const detail::CallbackGate::Pass pass(r_.gate_);
      if (!pass) return;
      std::lock_guard<std::mutex> lock(r_.mutex_);
      r_.matched_.store(s.current_count, std::memory_order_relaxed);
      if (s.current_count_change < 0) r_.mark_writer(s.last_publication_handle, false, false);
      if (r_.options_.on_matched) r_.options_.on_matched(s.current_count);
    }
    void on_requested_deadline_missed(
        eprosima::fastdds::dds::DataReader*,
        const eprosima::fastdds::dds::RequestedDeadlineMissedStatus& s) override {
      const detail::CallbackGate::Pass pass(r_.gate_);
      if (!pass) return;
      std::lock_guard<std::mutex> lock(r_.mutex_);
      for (std::size_t i = 0; i < kSlots; ++i) {
        Slot& slot = r_.slots_[i];
        if (!slot.used.load(std::memory_order_relaxed)) continue;
        if (Traits::kKeyed && slot.instance != s.last_instance_handle) continue;
        slot.deadline_missed.fetch_add(1, std::memory_order_relaxed);
        if (r_.options_.on_deadline_missed) r_.options_.on_deadline_missed(i);
        break;
      }
    }
    void on_liveliness_changed(eprosima::fastdds::dds::DataReader*,
                               const eprosima::fastdds::dds::LivelinessChangedStatus& s) override {
      const detail::CallbackGate::Pass pass(r_.gate_);
      if (!pass) return;
      std::lock_guard<std::mutex> lock(r_.mutex_);
      r_.alive_writers_.store(s.alive_count, std::memory_order_relaxed);
      if (s.not_alive_count_change > 0) {
        r_.liveliness_lost_.fetch_add(static_cast<std::uint64_t>(s.not_alive_count_change),
                                      std::memory_order_relaxed);
        r_.mark_writer(s.last_publication_handle, false, true);
      } else if (s.alive_count_change > 0) {
        r_.mark_writer(s.last_publication_handle, true, false);
      }
    }
    void on_requested_incompatible_qos(
        eprosima::fastdds::dds::DataReader*,
        const eprosima::fastdds::dds::RequestedIncompatibleQosStatus& s) override {
      const detail::CallbackGate::Pass pass(r_.gate_);
      if (!pass) return;
      r_.incompatible_qos_.store(s.total_count, std::memory_order_relaxed);
      detail::warn_incompatible_qos("reader", r_.topic_name_, s.last_policy_id);
    }

   private:
    Reader& r_;
  };

  // DDS thread.
  void take_all(eprosima::fastdds::dds::DataReader& reader) {
    std::lock_guard<std::mutex> lock(mutex_);
    eprosima::fastdds::dds::SampleInfo info;
    while (reader.take_next_sample(&wire_, &info) ==
           eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      Traits::from_wire(wire_, sample_);
      const int index = slot_for(sample_);
      if (index < 0) continue;  // counted by slot_for
      Slot& slot = slots_[static_cast<std::size_t>(index)];
      const std::uint64_t now = receive_clock_ns();
      if constexpr (Traits::kKeyed) {
        if (!admitted(static_cast<std::size_t>(index), info.publication_handle)) {
          slot.unauthorised.fetch_add(1, std::memory_order_relaxed);
          continue;
        }
        if (!owns(slot, info.publication_handle, now)) {
          slot.competitor = info.publication_handle;
          slot.last_competing_ns.store(now, std::memory_order_relaxed);
          slot.competing.fetch_add(1, std::memory_order_relaxed);
          if (options_.on_competing)
            options_.on_competing(static_cast<std::size_t>(index), info.publication_handle);
          continue;
        }
      } else {
        slot.writer = info.publication_handle;  // the newest writer (liveliness, matching)
      }
      slot.instance = info.instance_handle;
      const std::uint64_t seq = sample_.header.seq;
      const std::uint64_t prev = slot.last_seq.load(std::memory_order_relaxed);
      if (prev != 0 && seq > prev + 1) {
        slot.lost.fetch_add(seq - prev - 1, std::memory_order_relaxed);
      }
      slot.last_seq.store(seq, std::memory_order_relaxed);
      slot.last_receive_ns.store(now, std::memory_order_relaxed);
      slot.value.write(sample_);
      if (queue_ && !queue_->push(sample_)) queue_full_.fetch_add(1, std::memory_order_relaxed);
      slot.received.fetch_add(1, std::memory_order_relaxed);
      set_alive(static_cast<std::size_t>(index), true, false);  // a sample proves liveliness
      if (options_.on_sample) options_.on_sample(sample_, static_cast<std::size_t>(index));
    }
  }

  // DDS thread, under mutex_: may `writer` write `slot`'s key at all (admit_owner)? The
  // owner was admitted; a writer refused is remembered (its next samples are not asked).
  bool admitted(std::size_t index, const InstanceHandle& writer) {
    Slot& slot = slots_[index];
    if (!options_.admit_owner || slot.writer == writer) return true;
    if (slot.refused == writer) return false;
    if (options_.admit_owner(index, writer)) return true;
    slot.refused = writer;
    return false;
  }

  // DDS thread, under mutex_: may `writer`'s sample fill `slot`? Its owner's may; the first
  // writer's, and another's once the owner is gone (not alive, or silent beyond
  // owner_timeout), which then becomes the owner (its sequence starts afresh).
  bool owns(Slot& slot, const InstanceHandle& writer, std::uint64_t now) {
    if (slot.writer == writer) return true;
    if (slot.writer != InstanceHandle()) {
      const std::uint64_t rx = slot.last_receive_ns.load(std::memory_order_relaxed);
      const auto timeout = static_cast<std::uint64_t>(options_.owner_timeout.count());
      const bool silent = timeout > 0 && now > rx + timeout;
      if (slot.alive.load(std::memory_order_relaxed) && !silent) return false;
      slot.owner_changes.fetch_add(1, std::memory_order_relaxed);
      slot.last_seq.store(0, std::memory_order_relaxed);
    }
    slot.writer = writer;
    return true;
  }

  // Monitor thread (ReaderOptions::deadline > 0): software deadline per slot.
  void monitor_loop() {
    const auto period = static_cast<std::uint64_t>(options_.deadline.count());
    std::array<std::uint64_t, kSlots> seen{};  // last_receive_ns seen per slot
    std::array<std::uint64_t, kSlots> due{};   // next deadline per slot
    while (!stop_monitor_.load(std::memory_order_acquire)) {
      futex_wait(monitor_wake_, monitor_wake_.load(std::memory_order_acquire),
                 options_.deadline / 2);
      const std::uint64_t now = receive_clock_ns();
      for (std::size_t i = 0; i < kSlots; ++i) {
        Slot& slot = slots_[i];
        if (!slot.used.load(std::memory_order_acquire)) continue;
        const std::uint64_t rx = slot.last_receive_ns.load(std::memory_order_relaxed);
        if (rx != seen[i]) {
          seen[i] = rx;
          due[i] = rx + period;
        }
        if (now <= due[i]) continue;
        due[i] += period;
        std::lock_guard<std::mutex> lock(mutex_);
        slot.deadline_missed.fetch_add(1, std::memory_order_relaxed);
        if (options_.on_deadline_missed) options_.on_deadline_missed(i);
      }
    }
  }

  // Constructor: expected key i owns slot i.
  void reserve_expected_keys() {
    const auto& keys = options_.expected_keys;
    if (keys.empty()) return;
    if (!Traits::kKeyed) {
      throw DdsError("DDS topic '" + topic_name_ + "'",
                     "ReaderOptions::expected_keys given, but the topic is not keyed");
    }
    if (keys.size() > kSlots) {
      throw DdsError("DDS topic '" + topic_name_ + "'",
                     "ReaderOptions::expected_keys: more than " + std::to_string(kSlots) + " keys");
    }
    for (std::size_t i = 0; i < keys.size(); ++i) {
      for (std::size_t j = 0; j < i; ++j) {
        if (keys[j] == keys[i]) {
          throw DdsError("DDS topic '" + topic_name_ + "'",
                         "ReaderOptions::expected_keys: key " + std::to_string(keys[i]) + " twice");
        }
      }
      slots_[i].source_id.store(keys[i], std::memory_order_relaxed);
      slots_[i].reserved = true;
    }
  }

  // DDS thread, under mutex_: slot of the sample's key, or -1 (counted: unknown key or no
  // free slot). Expected keys own their slots; otherwise first come, first served, and a
  // slot whose writer is gone is reclaimed for a new key.
  int slot_for(const Sample& s) {
    if constexpr (!Traits::kKeyed) {
      if (!slots_[0].used.load(std::memory_order_relaxed))
        slots_[0].used.store(true, std::memory_order_release);
      return 0;
    } else {
      const std::uint32_t key = sample_key(s);
      if (!options_.expected_keys.empty()) {
        for (std::size_t i = 0; i < kSlots; ++i) {
          Slot& slot = slots_[i];
          if (!slot.reserved || slot.source_id.load(std::memory_order_relaxed) != key) continue;
          if (!slot.used.load(std::memory_order_relaxed))
            slot.used.store(true, std::memory_order_release);
          return static_cast<int>(i);
        }
        last_unknown_key_.store(key, std::memory_order_relaxed);
        unknown_keys_.fetch_add(1, std::memory_order_relaxed);
        if (options_.on_unknown_key) options_.on_unknown_key(key);
        return -1;
      }
      int free_slot = -1;
      int gone_slot = -1;
      for (std::size_t i = 0; i < kSlots; ++i) {
        Slot& slot = slots_[i];
        if (!slot.used.load(std::memory_order_relaxed)) {
          if (free_slot < 0) free_slot = static_cast<int>(i);
          continue;
        }
        if (slot.source_id.load(std::memory_order_relaxed) == key) return static_cast<int>(i);
        if (gone_slot < 0 && !slot.alive.load(std::memory_order_relaxed))
          gone_slot = static_cast<int>(i);
      }
      if (free_slot >= 0) {
        Slot& slot = slots_[static_cast<std::size_t>(free_slot)];
        slot.source_id.store(key, std::memory_order_relaxed);
        slot.used.store(true, std::memory_order_release);
        return free_slot;
      }
      if (gone_slot >= 0) {
        Slot& slot = slots_[static_cast<std::size_t>(gone_slot)];
        slot.used.store(false, std::memory_order_release);
        slot.source_id.store(key, std::memory_order_relaxed);
        slot.received.store(0, std::memory_order_relaxed);
        slot.lost.store(0, std::memory_order_relaxed);
        slot.deadline_missed.store(0, std::memory_order_relaxed);
        slot.liveliness_lost.store(0, std::memory_order_relaxed);
        slot.last_seq.store(0, std::memory_order_relaxed);
        slot.last_receive_ns.store(0, std::memory_order_relaxed);
        slot.competing.store(0, std::memory_order_relaxed);
        slot.last_competing_ns.store(0, std::memory_order_relaxed);
        slot.owner_changes.store(0, std::memory_order_relaxed);
        slot.unauthorised.store(0, std::memory_order_relaxed);
        slot.refused = InstanceHandle();
        slot.instance = InstanceHandle();
        slot.writer = InstanceHandle();
        slot.competitor = InstanceHandle();
        slot.used.store(true, std::memory_order_release);
        slots_reclaimed_.fetch_add(1, std::memory_order_relaxed);
        return gone_slot;
      }
      slots_full_.fetch_add(1, std::memory_order_relaxed);
      return -1;
    }
  }

  // DDS thread, under mutex_: liveliness / match change of one writer.
  void mark_writer(const InstanceHandle& writer, bool alive, bool lost_liveliness) {
    for (std::size_t i = 0; i < kSlots; ++i) {
      if (slots_[i].used.load(std::memory_order_relaxed) && slots_[i].writer == writer) {
        set_alive(i, alive, lost_liveliness);
      }
    }
  }

  // DDS thread, under mutex_: one slot's liveliness; counts and reports changes only.
  void set_alive(std::size_t i, bool alive, bool lost_liveliness) {
    Slot& slot = slots_[i];
    if (slot.alive.exchange(alive, std::memory_order_relaxed) == alive) return;
    if (lost_liveliness) slot.liveliness_lost.fetch_add(1, std::memory_order_relaxed);
    if (options_.on_liveliness) options_.on_liveliness(i, alive);
  }

  Participant& participant_;
  std::string topic_name_;
  Options options_;
  detail::CallbackGate gate_;  // the listener's callbacks
  Listener listener_;
  std::unique_ptr<detail::KeyFilter> key_filter_;  // expected keys: outlives reader_
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  mutable std::mutex mutex_;  // DDS threads (listener calls may come from several), writers()
  Wire wire_;                 // under mutex_
  Sample sample_{};           // under mutex_
  std::array<Slot, kSlots> slots_{};
  std::unique_ptr<SpscQueue<Sample>> queue_;
  std::atomic<std::uint64_t> liveliness_lost_{0}, slots_full_{0}, queue_full_{0},
      incompatible_qos_{0}, unknown_keys_{0}, slots_reclaimed_{0};
  std::atomic<std::uint32_t> last_unknown_key_{0};
  std::atomic<std::int32_t> matched_{0}, alive_writers_{0};
  std::atomic<bool> stop_monitor_{false};
  std::atomic<std::uint32_t> monitor_wake_{0};
  std::thread monitor_;
};

}  // namespace cdhd::common
