#!/bin/bash
# Participant profiles for one machine of a multi-machine installation (docs/deployment.md).
# Fast DDS 2.9 whitelists interfaces by IPv4 address only, so the profile is per machine:
#
#   make_lan_profiles.sh OUT.xml --address A.B.C.D [--peers P1,P2,...] [--server HOST:PORT]
#
# writes OUT.xml with
#   cdhd.participant.lan         UDPv4 on A.B.C.D only (no shared memory, no other NIC);
#                                simple discovery: multicast, or unicast to --peers (the
#                                other machines' addresses) where multicast is not routed
#   cdhd.participant.lan.client  UDPv4 on every interface (see below), discovery through a
#                                Fast DDS discovery server at --server
#                                (`fastdds discovery -i 0 -l HOST -p PORT`)
# With Fast DDS 2.9.1 a discovery-server client whose UDP transport has an interface
# whitelist never discovered anything (measured on loopback and on a veth pair), so the
# client profile has none: give the machine only the interfaces it should use, or use
# cdhd.participant.lan (simple discovery) where the whitelist matters.
# Load it beside deploy/dds/cdhd_profiles.xml (the topic profiles) with
#   FASTRTPS_DEFAULT_PROFILES_FILE=OUT.xml cdhd-master --profile cdhd.participant.lan
# Every cdhd executable combines it with --security DIR (deploy/security/make_security.sh).
set -euo pipefail
usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; }
[ $# -ge 1 ] || { usage >&2; exit 2; }
case $1 in -h | --help) usage; exit 0 ;; esac
out=$1
shift
address= peers= server=
while [ $# -gt 0 ]; do
  case $1 in
    --address) address=$2; shift 2 ;;
    --peers) peers=$2; shift 2 ;;
    --server) server=$2; shift 2 ;;
    -h | --help) usage; exit 0 ;;
    *) echo "make_lan_profiles.sh: unknown option '$1' (--help)" >&2; exit 2 ;;
  esac
done
ip_re='^([0-9]{1,3}\.){3}[0-9]{1,3}$'
[[ $address =~ $ip_re ]] || { echo "make_lan_profiles.sh: --address A.B.C.D is required" >&2; exit 2; }
IFS=, read -r -a peer_list <<<"$peers"
for p in "${peer_list[@]}"; do
  [[ $p =~ $ip_re ]] || { echo "make_lan_profiles.sh: bad peer address '$p'" >&2; exit 2; }
done
server_host= server_port=
if [ -n "$server" ]; then
  server_host=${server%:*}
  server_port=${server##*:}
  [[ $server_host =~ $ip_re ]] && [[ $server_port =~ ^[0-9]+$ ]] ||
    { echo "make_lan_profiles.sh: --server A.B.C.D:PORT" >&2; exit 2; }
fi

timing='            <leaseDuration><sec>10</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>100000000</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>10</count>
              <period><sec>0</sec><nanosec>20000000</nanosec></period>
            </initialAnnouncements>'
initial_peers=
if [ ${#peer_list[@]} -gt 0 ]; then
  initial_peers="          <initialPeersList>"
  for p in "$address" "${peer_list[@]}"; do
    initial_peers+="
            <locator><udpv4><address>$p</address></udpv4></locator>"
  done
  initial_peers+="
          </initialPeersList>"
fi
{
  cat <<XML
<?xml version="1.0" encoding="UTF-8" ?>
<!-- cdhd participant profiles of the machine $address (deploy/dds/make_lan_profiles.sh;
     docs/deployment.md). Topic profiles: deploy/dds/cdhd_profiles.xml. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>cdhd.lan.transport.udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>$address</address></interfaceWhiteList>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>cdhd.lan.transport.udp.client</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="cdhd.participant.lan">
      <domainId>0</domainId>
      <rtps>
        <name>cdhd</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports><transport_id>cdhd.lan.transport.udp</transport_id></userTransports>
        <builtin>
          <discovery_config>
$timing
          </discovery_config>
$initial_peers
        </builtin>
      </rtps>
    </participant>
XML
  if [ -n "$server" ]; then
    cat <<XML
    <participant profile_name="cdhd.participant.lan.client">
      <domainId>0</domainId>
      <rtps>
        <name>cdhd</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports><transport_id>cdhd.lan.transport.udp.client</transport_id></userTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <!-- server id 0 of \`fastdds discovery -i 0\` (GUID prefix 44.53.<id>.5f.45.50.52.4f.53.49.4d.41) -->
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>$server_host</address><port>$server_port</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
            <clientAnnouncementPeriod><sec>0</sec><nanosec>100000000</nanosec></clientAnnouncementPeriod>
$timing
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
XML
  fi
  echo "  </profiles>"
  echo "</dds>"
} >"$out"
echo "make_lan_profiles.sh: $out (cdhd.participant.lan$([ -n "$server" ] && echo ", cdhd.participant.lan.client") on $address)"
