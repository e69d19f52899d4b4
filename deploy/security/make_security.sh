#!/bin/bash
# DDS Security credentials of the cdhd stack (Fast DDS 2.9 builtin plugins: PKI-DH
# authentication, Access-Permissions, AES-GCM-GMAC encryption; docs/security.md).
#
#   make_security.sh OUTDIR [--nodes master,echo,mapper,robot,env,console] [--device NAME]
#                    [--robot NAME] [--environment NAME] [--domains MIN-MAX] [--days N]
#                    [--valid-from YYYYmmddHHMMSSZ --valid-until YYYYmmddHHMMSSZ] [--add]
#
# Creates in OUTDIR:
#   ca/            the certificate authority (ECDSA P-256; ca.key is the secret: keep it
#                  off the machines), used as identity CA and as permissions CA
#   governance.xml the domain rules, and governance.p7s (S/MIME signed by the CA)
#   <node>/        one directory per node, everything that node needs and nothing more:
#                  identity_ca.pem, cert.pem, key.pem (ECDSA P-256, CN=<node>, O=cdhd),
#                  permissions_ca.pem, governance.p7s, permissions.xml, permissions.p7s and
#                  secure_profiles.xml (Fast DDS participant profiles with the dds.sec.*
#                  properties: cdhd.participant.secure, cdhd.participant.loopback.secure)
# A node runs with `--security OUTDIR/<node>` (every cdhd executable), or loads the profile:
#   FASTRTPS_DEFAULT_PROFILES_FILE=OUTDIR/<node>/secure_profiles.xml \
#     cdhd-master --profile cdhd.participant.secure
#
# A node is NAME or NAME:ROLE; the role defaults to the name when that is a role.
# Roles and what they may do on the device NAME (--device, default cdhd):
#   master   writes <dev>/measured_cp, <dev>/status, <dev>/operating_state;
#            reads <dev>/servo_cf, <dev>/state_command, <dev>/status, */status
#   source   (echo, env and other force sources) writes <dev>/servo_cf and <node>/status;
#            reads <dev>/measured_cp, <dev>/status, <dev>/operating_state
#   echo     = source
#   env      = source, and writes <environment>/contacts
#   mapper   = source, and writes <robot>/servo_cp, reads <robot>/measured_cp, measured_cf
#   robot    writes <robot>/measured_cp, <robot>/measured_cf, <node>/status; reads
#            <robot>/servo_cp
#   console  writes <dev>/state_command; reads <dev>/measured_cp, <dev>/status,
#            <dev>/operating_state, */status, <environment>/contacts
#   viewer   reads <dev>/status, <dev>/operating_state
#   none     nothing (a valid identity without any topic permission)
# Everything else is denied (<default>DENY</default>). Which source id a force source
# writes is not in the permissions (no per-key rules): the master binds an id to a node
# with its config's sources[].identity (the node name, CN=<node>; docs/security.md).
#
# --add: reuse OUTDIR's CA and governance, only add (or replace) the listed nodes.
# --valid-from/--valid-until: certificate dates (openssl ca -startdate/-enddate), e.g. to
# make an already expired certificate for a test; default: now for --days days (3650).
set -euo pipefail

usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; }

[ $# -ge 1 ] || { usage >&2; exit 2; }
case $1 in -h | --help) usage; exit 0 ;; esac
OUT=$1
shift
nodes=master,echo,mapper,robot,env,console
device=cdhd
robot=robot
environment=env
domains=0-232
days=3650
valid_from=
valid_until=
add=0
while [ $# -gt 0 ]; do
  case $1 in
    --nodes) nodes=$2; shift 2 ;;
    --device) device=$2; shift 2 ;;
    --robot) robot=$2; shift 2 ;;
    --environment) environment=$2; shift 2 ;;
    --domains) domains=$2; shift 2 ;;
    --days) days=$2; shift 2 ;;
    --valid-from) valid_from=$2; shift 2 ;;
    --valid-until) valid_until=$2; shift 2 ;;
    --add) add=1; shift ;;
    -h | --help) usage; exit 0 ;;
    *) echo "make_security.sh: unknown option '$1' (--help)" >&2; exit 2 ;;
  esac
done
name_re='^[A-Za-z0-9_.-]{1,64}$'
topic_re='^[A-Za-z0-9_/.*-]{1,64}$'
for v in "$device" "$robot" "$environment"; do
  [[ $v =~ $topic_re ]] || { echo "make_security.sh: bad topic prefix '$v'" >&2; exit 2; }
done
[[ $domains =~ ^([0-9]+)-([0-9]+)$ ]] || { echo "make_security.sh: --domains MIN-MAX" >&2; exit 2; }
dmin=${BASH_REMATCH[1]} dmax=${BASH_REMATCH[2]}
[ "$dmin" -le "$dmax" ] && [ "$dmax" -le 232 ] || { echo "make_security.sh: --domains within 0-232" >&2; exit 2; }
[[ $days =~ ^[0-9]+$ ]] && [ "$days" -ge 1 ] || { echo "make_security.sh: --days N >= 1" >&2; exit 2; }
if [ -n "$valid_from$valid_until" ] && { [ -z "$valid_from" ] || [ -z "$valid_until" ]; }; then
  echo "make_security.sh: --valid-from and --valid-until go together" >&2
  exit 2
fi
command -v openssl >/dev/null || { echo "make_security.sh: openssl not found" >&2; exit 1; }

IFS=, read -r -a node_list <<<"$nodes"
[ ${#node_list[@]} -gt 0 ] || { echo "make_security.sh: --nodes is empty" >&2; exit 2; }
known_roles=" master source echo env mapper robot console viewer none "
for spec in "${node_list[@]}"; do
  n=${spec%%:*} r=${spec#*:}
  [ "$r" != "$spec" ] || r=$n
  [[ $n =~ $name_re ]] || { echo "make_security.sh: bad node name '$n'" >&2; exit 2; }
  [[ $known_roles == *" $r "* ]] || {
    echo "make_security.sh: node '$n': unknown role '$r' (master, source, echo, env, mapper, robot, console, viewer, none)" >&2
    exit 2
  }
done

CA=$OUT/ca
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
CA=$OUT/ca

# ---------------------------------------------------------------------------------------
# Certificate authority (identity CA = permissions CA), an `openssl ca` database.
if [ "$add" = 0 ] || [ ! -f "$CA/ca.pem" ]; then
  rm -rf "$CA"
  mkdir -p "$CA/newcerts"
  chmod 700 "$CA"
  : >"$CA/index.txt"
  echo 1000 >"$CA/serial"
  cat >"$CA/ca.cnf" <<CNF
[ ca ]
default_ca = cdhd_ca
[ cdhd_ca ]
dir = $CA
database = \$dir/index.txt
new_certs_dir = \$dir/newcerts
certificate = \$dir/ca.pem
private_key = \$dir/ca.key
serial = \$dir/serial
default_md = sha256
default_days = $days
policy = policy_node
unique_subject = no
copy_extensions = none
x509_extensions = node_ext
[ policy_node ]
organizationName = supplied
commonName = supplied
[ ca_ext ]
basicConstraints = critical, CA:TRUE
keyUsage = critical, keyCertSign, cRLSign, digitalSignature
subjectKeyIdentifier = hash
[ node_ext ]
basicConstraints = critical, CA:FALSE
keyUsage = critical, digitalSignature, keyAgreement
subjectKeyIdentifier = hash
authorityKeyIdentifier = keyid
CNF
  # Self-signed, valid from a week back: a node whose clock lags (or a test that sets a
  # node's clock back to try an expired certificate) still verifies the CA itself.
  openssl req -new -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
    -keyout "$CA/ca.key" -out "$CA/ca.csr" -subj "/O=cdhd/CN=cdhd DDS CA" 2>/dev/null
  chmod 600 "$CA/ca.key"
  openssl ca -batch -notext -selfsign -config "$CA/ca.cnf" -keyfile "$CA/ca.key" \
    -extensions ca_ext -startdate "$(date -u -d '-7 days' +%Y%m%d%H%M%SZ)" \
    -enddate "$(date -u -d "+$days days" +%Y%m%d%H%M%SZ)" -in "$CA/ca.csr" \
    -out "$CA/ca.pem" 2>"$CA/ca.log" || { cat "$CA/ca.log" >&2; exit 1; }
  rm -f "$CA/ca.csr" "$CA/ca.log"
fi

# ---------------------------------------------------------------------------------------
# Governance: no unauthenticated participant, access control on every topic, discovery,
# liveliness, metadata and data encrypted (AES-GCM).
if [ "$add" = 0 ] || [ ! -f "$OUT/governance.p7s" ]; then
  cat >"$OUT/governance.xml" <<XML
<?xml version="1.0" encoding="utf-8"?>
<!-- cdhd DDS Security governance (deploy/security/make_security.sh; docs/security.md). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170801/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range><min>$dmin</min><max>$dmax</max></id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
XML
  openssl smime -sign -in "$OUT/governance.xml" -text -out "$OUT/governance.p7s" \
    -signer "$CA/ca.pem" -inkey "$CA/ca.key"
fi

# ---------------------------------------------------------------------------------------
topics_xml() {  # topics_xml TOPIC...: <topic> lines
  for t in "$@"; do printf '            <topic>%s</topic>\n' "$t"; done
}

# role_topics ROLE NODE: sets PUB and SUB (arrays of topic expressions).
role_topics() {
  local role=$1 node=$2 d=$device
  PUB=() SUB=()
  case $role in
    master)
      PUB=("$d/measured_cp" "$d/status" "$d/operating_state")
      SUB=("$d/servo_cf" "$d/state_command" "$d/status" "*/status") ;;
    source | echo)
      PUB=("$d/servo_cf" "$node/status")
      SUB=("$d/measured_cp" "$d/status" "$d/operating_state") ;;
    env)
      PUB=("$d/servo_cf" "$node/status" "$environment/contacts")
      SUB=("$d/measured_cp" "$d/status" "$d/operating_state") ;;
    mapper)
      PUB=("$d/servo_cf" "$node/status" "$robot/servo_cp")
      SUB=("$d/measured_cp" "$d/status" "$d/operating_state" "$robot/measured_cp"
        "$robot/measured_cf") ;;
    robot)
      PUB=("$robot/measured_cp" "$robot/measured_cf" "$node/status")
      SUB=("$robot/servo_cp") ;;
    console)
      PUB=("$d/state_command")
      SUB=("$d/measured_cp" "$d/status" "$d/operating_state" "*/status"
        "$environment/contacts") ;;
    viewer)
      SUB=("$d/status" "$d/operating_state") ;;
    none) ;;
    *) echo "make_security.sh: unknown role '$role' (master, source, echo, env, mapper, robot, console, viewer, none)" >&2
      exit 2 ;;
  esac
}

# X.509 date (notBefore=Mon DD HH:MM:SS YYYY GMT) [+ date offset] -> permissions validity
# (YYYY-mm-ddTHH:MM:SS, UTC).
xml_date() { date -u -d "$(echo "$1" | cut -d= -f2) ${2:-}" +%Y-%m-%dT%H:%M:%S; }

make_node() {
  local spec=$1 node role dir subject
  node=${spec%%:*}
  role=${spec#*:}
  [ "$role" != "$spec" ] || role=$node
  [[ $node =~ $name_re ]] || { echo "make_security.sh: bad node name '$node'" >&2; exit 2; }
  role_topics "$role" "$node"
  dir=$OUT/$node
  rm -rf "$dir"
  mkdir -p "$dir"
  openssl req -new -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
    -keyout "$dir/key.pem" -out "$dir/req.pem" -subj "/O=cdhd/CN=$node" 2>/dev/null
  chmod 600 "$dir/key.pem"
  local dates=(-days "$days")
  [ -z "$valid_from" ] || dates=(-startdate "$valid_from" -enddate "$valid_until")
  openssl ca -batch -notext -config "$CA/ca.cnf" "${dates[@]}" -in "$dir/req.pem" \
    -out "$dir/cert.pem" 2>"$dir/ca.log" || { cat "$dir/ca.log" >&2; exit 1; }
  rm -f "$dir/req.pem" "$dir/ca.log"
  cp "$CA/ca.pem" "$dir/identity_ca.pem"
  cp "$CA/ca.pem" "$dir/permissions_ca.pem"
  cp "$OUT/governance.p7s" "$dir/governance.p7s"
  # The subject as Fast DDS compares it (RFC 2253: CN=<node>,O=cdhd).
  local info not_before not_after
  info=$(openssl x509 -in "$dir/cert.pem" -noout -subject -startdate -enddate -nameopt RFC2253)
  subject=$(echo "$info" | sed -n 's/^subject=//p')
  # The grant starts a day before the certificate: clocks a little behind still accept it.
  not_before=$(xml_date "$(echo "$info" | grep '^notBefore=')" "-1 day")
  not_after=$(xml_date "$(echo "$info" | grep '^notAfter=')")
  {
    cat <<XML
<?xml version="1.0" encoding="utf-8"?>
<!-- cdhd DDS Security permissions of '$node' (role $role, device '$device'; made by
     deploy/security/make_security.sh). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170801/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$node">
      <subject_name>$subject</subject_name>
      <validity>
        <not_before>$not_before</not_before>
        <not_after>$not_after</not_after>
      </validity>
XML
    if [ ${#PUB[@]} -gt 0 ] || [ ${#SUB[@]} -gt 0 ]; then
      echo "      <allow_rule>"
      echo "        <domains><id_range><min>$dmin</min><max>$dmax</max></id_range></domains>"
      if [ ${#PUB[@]} -gt 0 ]; then
        echo "        <publish>"
        echo "          <topics>"
        topics_xml "${PUB[@]}"
        echo "          </topics>"
        echo "        </publish>"
      fi
      if [ ${#SUB[@]} -gt 0 ]; then
        echo "        <subscribe>"
        echo "          <topics>"
        topics_xml "${SUB[@]}"
        echo "          </topics>"
        echo "        </subscribe>"
      fi
      echo "      </allow_rule>"
    fi
    cat <<XML
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
XML
  } >"$dir/permissions.xml"
  openssl smime -sign -in "$dir/permissions.xml" -text -out "$dir/permissions.p7s" \
    -signer "$CA/ca.pem" -inkey "$CA/ca.key"
  write_profiles "$dir" "$node"
  echo "make_security.sh: $node (role $role): $subject, valid $not_before .. $not_after UTC"
}

# Participant profiles with the dds.sec.* properties, for FASTRTPS_DEFAULT_PROFILES_FILE
# (alongside deploy/dds/cdhd_profiles.xml: the transport ids differ from it).
write_profiles() {
  local dir=$1 node=$2
  local props
  props=$(cat <<XML
        <propertiesPolicy>
          <properties>
            <property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>
            <property><name>dds.sec.auth.builtin.PKI-DH.identity_ca</name><value>file://$dir/identity_ca.pem</value></property>
            <property><name>dds.sec.auth.builtin.PKI-DH.identity_certificate</name><value>file://$dir/cert.pem</value></property>
            <property><name>dds.sec.auth.builtin.PKI-DH.private_key</name><value>file://$dir/key.pem</value></property>
            <property><name>dds.sec.access.plugin</name><value>builtin.Access-Permissions</value></property>
            <property><name>dds.sec.access.builtin.Access-Permissions.permissions_ca</name><value>file://$dir/permissions_ca.pem</value></property>
            <property><name>dds.sec.access.builtin.Access-Permissions.governance</name><value>file://$dir/governance.p7s</value></property>
            <property><name>dds.sec.access.builtin.Access-Permissions.permissions</name><value>file://$dir/permissions.p7s</value></property>
            <property><name>dds.sec.crypto.plugin</name><value>builtin.AES-GCM-GMAC</value></property>
          </properties>
        </propertiesPolicy>
XML
)
  local discovery
  discovery=$(cat <<XML
        <builtin>
          <discovery_config>
            <leaseDuration><sec>10</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>100000000</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>10</count>
              <period><sec>0</sec><nanosec>20000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
XML
)
  local loopback_discovery
  loopback_discovery=$(echo "$discovery" | sed 's|^        </builtin>|          <initialPeersList>\
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>\
          </initialPeersList>\
        </builtin>|')
  cat >"$dir/secure_profiles.xml" <<XML
<?xml version="1.0" encoding="UTF-8" ?>
<!-- DDS Security participant profiles of '$node' (deploy/security/make_security.sh).
     Load with FASTRTPS_DEFAULT_PROFILES_FILE=$dir/secure_profiles.xml and select the
     participant profile cdhd.participant.secure (UDPv4, all interfaces) or
     cdhd.participant.loopback.secure (UDPv4 on 127.0.0.1). The topic profiles stay in
     deploy/dds/cdhd_profiles.xml. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>cdhd.secure.transport.udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>cdhd.secure.transport.udp.loopback</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>64</maxInitialPeersRange>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="cdhd.participant.secure">
      <domainId>0</domainId>
      <rtps>
        <name>$node</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports><transport_id>cdhd.secure.transport.udp</transport_id></userTransports>
$discovery
$props
      </rtps>
    </participant>
    <participant profile_name="cdhd.participant.loopback.secure">
      <domainId>0</domainId>
      <rtps>
        <name>$node</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports><transport_id>cdhd.secure.transport.udp.loopback</transport_id></userTransports>
$loopback_discovery
$props
      </rtps>
    </participant>
  </profiles>
</dds>
XML
}

for spec in "${node_list[@]}"; do make_node "$spec"; done
echo "make_security.sh: credentials in $OUT (run a node with --security $OUT/<node>)"
