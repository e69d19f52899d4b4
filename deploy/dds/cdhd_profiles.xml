<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS 2.9 profiles of the cdhd stack: participants (transports, discovery) and the QoS of
  every topic class. Loaded once per process by cdhd::common::Participant
  (common/include/cdhd/common/dds.hpp); the topic -> profile mapping is in
  common/include/cdhd/common/topics.hpp.

  Participants (the domain id below is the default; the API and the CLIs can override it):
    cdhd.participant                UDPv4 only, all interfaces (product default)
    cdhd.participant.udp            the same (explicit name)
    cdhd.participant.loopback       UDPv4 on 127.0.0.1 only (tests, benchmarks, one host)
    cdhd.participant.loopback.udp   the same (explicit name)
    cdhd.participant.shm            shared memory + UDPv4: UNSAFE with frozen peers (opt-in)
    cdhd.participant.loopback.shm   shared memory + UDPv4 on 127.0.0.1: UNSAFE likewise
  No default profile uses the shared-memory transport: in Fast DDS 2.9.1 a peer frozen for
  about a second (SIGSTOP, a debugger, swap) made the other process abort with a boost
  interprocess mutex timeout (docs/dds.md, "Transports").
  Data-sharing (Fast DDS's zero-copy delivery on one host) is OFF in every topic profile: it
  is shared memory too, with the same boost interprocess mutexes, and it aborted a process
  with a frozen peer even on the UDP-only participants (docs/dds.md, "Transports").
  Every participant profile has the same discovery timing (docs/dds.md, "Discovery timing"):
  participant lease 10 s, announcements every 100 ms.
  Topic classes (writer and reader pairs; offered deadline/lease <= requested):
    cdhd.stream.*    1 kHz streams: best effort, keep last 1, deadline 2 ms,
                     liveliness MANUAL_BY_TOPIC lease 100 ms (each write asserts it)
    cdhd.stream.light.*  1 kHz streams without DDS deadline / liveliness (the reader
                     enforces the period in software), lower latency
    cdhd.status.*    status: reliable, keep last 4, deadline 100 ms, liveliness AUTOMATIC 1 s
    cdhd.state.*     operating_state: reliable, transient local, keep last 1
    cdhd.command.*   state_command: reliable, volatile (never replayed), keep last 16
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>cdhd.transport.udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>cdhd.transport.udp.loopback</transport_id>
        <type>UDPv4</type>
        <!-- Discovery on loopback goes to the initial peer 127.0.0.1 only (no multicast on
             lo): probe the ports of participant ids 0..63, not just 0..3, so that many
             participants on one host (test binaries, launch scripts) find each other. -->
        <maxInitialPeersRange>64</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>cdhd.transport.shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>

    <!-- Product default: UDPv4 only, all interfaces, multicast discovery. -->
    <participant profile_name="cdhd.participant">
      <domainId>0</domainId>
      <rtps>
        <name>cdhd</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>cdhd.transport.udp</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <!-- See "Discovery timing" in docs/dds.md: a restarted peer is matched within
                 ~100 ms, a killed one is dropped after the lease. The lease outlasts a 5 s
                 freeze (SIGSTOP, debugger, swap): Fast DDS 2.9.1 does not always re-match a
                 peer that was dropped for lease expiry while it kept us (docs/dds.md). -->
            <leaseDuration><sec>10</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>100000000</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>10</count>
              <period><sec>0</sec><nanosec>20000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- The same as cdhd.participant (the name says the transport). -->
    <participant profile_name="cdhd.participant.udp">
      <domainId>0</domainId>
      <rtps>
        <name>cdhd</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>cdhd.transport.udp</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <!-- See "Discovery timing" in docs/dds.md: a restarted peer is matched within
                 ~100 ms, a killed one is dropped after the lease. The lease outlasts a 5 s
                 freeze (SIGSTOP, debugger, swap): Fast DDS 2.9.1 does not always re-match a
                 peer that was dropped for lease expiry while it kept us (docs/dds.md). -->
            <leaseDuration><sec>10</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>100000000</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>10</count>
              <period><sec>0</sec><nanosec>20000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- Tests, benchmarks, one-host sessions: UDPv4 on 127.0.0.1, initial peer 127.0.0.1. -->
    <participant profile_name="cdhd.participant.loopback">
      <domainId>0</domainId>
      <rtps>
        <name>cdhd</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>cdhd.transport.udp.loopback</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <!-- See "Discovery timing" in docs/dds.md: a restarted peer is matched within
                 ~100 ms, a killed one is dropped after the lease. The lease outlasts a 5 s
                 freeze (SIGSTOP, debugger, swap): Fast DDS 2.9.1 does not always re-match a
                 peer that was dropped for lease expiry while it kept us (docs/dds.md). -->
            <leaseDuration><sec>10</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>100000000</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>10</count>
              <period><sec>0</sec><nanosec>20000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <!-- The same as cdhd.participant.loopback. -->
    <participant profile_name="cdhd.participant.loopback.udp">
      <domainId>0</domainId>
      <rtps>
        <name>cdhd</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>cdhd.transport.udp.loopback</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <!-- See "Discovery timing" in docs/dds.md: a restarted peer is matched within
                 ~100 ms, a killed one is dropped after the lease. The lease outlasts a 5 s
                 freeze (SIGSTOP, debugger, swap): Fast DDS 2.9.1 does not always re-match a
                 peer that was dropped for lease expiry while it kept us (docs/dds.md). -->
            <leaseDuration><sec>10</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>100000000</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>10</count>
              <period><sec>0</sec><nanosec>20000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <!-- UNSAFE WITH FROZEN PEERS (docs/dds.md): shared memory + UDPv4. A peer stopped for about a
         second (debugger, swap, SIGSTOP) can make this process abort in Fast DDS 2.9.1's SHM
         transport (boost interprocess mutex timeout). Opt-in only, for measurements. -->
    <participant profile_name="cdhd.participant.shm">
      <domainId>0</domainId>
      <rtps>
        <name>cdhd</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>cdhd.transport.shm</transport_id>
          <transport_id>cdhd.transport.udp</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <!-- See "Discovery timing" in docs/dds.md: a restarted peer is matched within
                 ~100 ms, a killed one is dropped after the lease. The lease outlasts a 5 s
                 freeze (SIGSTOP, debugger, swap): Fast DDS 2.9.1 does not always re-match a
                 peer that was dropped for lease expiry while it kept us (docs/dds.md). -->
            <leaseDuration><sec>10</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>100000000</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>10</count>
              <period><sec>0</sec><nanosec>20000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- UNSAFE WITH FROZEN PEERS, as cdhd.participant.shm: shared memory + UDPv4 on 127.0.0.1. -->
    <participant profile_name="cdhd.participant.loopback.shm">
      <domainId>0</domainId>
      <rtps>
        <name>cdhd</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>cdhd.transport.shm</transport_id>
          <transport_id>cdhd.transport.udp.loopback</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <!-- See "Discovery timing" in docs/dds.md: a restarted peer is matched within
                 ~100 ms, a killed one is dropped after the lease. The lease outlasts a 5 s
                 freeze (SIGSTOP, debugger, swap): Fast DDS 2.9.1 does not always re-match a
                 peer that was dropped for lease expiry while it kept us (docs/dds.md). -->
            <leaseDuration><sec>10</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>100000000</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>10</count>
              <period><sec>0</sec><nanosec>20000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <!-- 1 kHz streams: measured_cp, servo_cf, contacts, robot servo_cp / measured_cp / cf. -->
    <data_writer profile_name="cdhd.stream.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>2000000</nanosec></period></deadline>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration><sec>0</sec><nanosec>100000000</nanosec></lease_duration>
        </liveliness>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="cdhd.stream.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>2000000</nanosec></period></deadline>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration><sec>0</sec><nanosec>100000000</nanosec></lease_duration>
        </liveliness>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- 1 kHz streams, light variant: the same without the DDS deadline and the manual
         liveliness, whose timers Fast DDS 2.9 re-arms on every sample (measured on the 2-core
         VM: about 50-80 us of the pose -> force round trip under load, docs/dds.md). The
         reader side enforces the 2 ms period itself (ReaderOptions::deadline: a monitor
         thread counts misses per slot exactly like the QoS does). Both ends must use the
         light profiles (a reader requesting a deadline does not match a writer offering
         none). -->
    <data_writer profile_name="cdhd.stream.light.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="cdhd.stream.light.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- status: 50-100 Hz. -->
    <data_writer profile_name="cdhd.status.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>20000000</nanosec></period></deadline>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>250000000</nanosec></announcement_period>
        </liveliness>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="cdhd.status.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>0</sec><nanosec>20000000</nanosec></period></deadline>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
        </liveliness>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- operating_state: on change; a late joiner gets the current state. -->
    <data_writer profile_name="cdhd.state.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>250000000</nanosec></announcement_period>
        </liveliness>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="cdhd.state.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
        </liveliness>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- state_command: operator / supervisor commands; never replayed to a late joiner. -->
    <data_writer profile_name="cdhd.command.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="cdhd.command.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <data_sharing><kind>OFF</kind></data_sharing>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
  </profiles>
</dds>
