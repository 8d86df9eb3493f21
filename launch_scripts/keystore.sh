#!/usr/bin/env bash
# Makes a DDS Security keystore for the sarcoach graph in the SROS2 layout (what `ros2 security
# create_keystore` / `create_enclave` make), with openssl only:
#
#   launch_scripts/keystore.sh KEYSTORE [--domains 0-230] [--days 3650] [--enclave NAME:ROLE …]
#   launch_scripts/keystore.sh --print-topics    (what each role may publish and read, one line each)
#
#   KEYSTORE/public/{identity_ca,permissions_ca}.cert.pem   the two CAs' certificates
#   KEYSTORE/private/{identity_ca,permissions_ca}.key.pem   their keys (mode 0600; keep them off the vehicle)
#   KEYSTORE/enclaves/governance.{xml,p7s}                  domain rules, signed by the permissions CA
#   KEYSTORE/enclaves/sarcoach/<role>/                      one enclave per node: cert.pem, key.pem,
#       identity_ca.cert.pem, permissions_ca.cert.pem, governance.p7s, permissions.{xml,p7s}
#
# Roles and what their permissions allow (topics under any namespace; DENY by default):
#   simulator  publishes scan, odom, battery, target, mission, map, tf, tf_static; reads cmd_vel
#   advisor    reads scan, odom, battery, mission, tf, tf_static; publishes advice, markers
#   learner    reads scan, odom, battery, mission, advice, tf, tf_static; publishes cmd_vel (the only one who may)
#   mission    reads scan, odom, battery, target, cmd_vel, tf, tf_static; publishes mission (a vehicle's run)
#   recorder   reads every topic of the graph
#   observer   reads every topic of the graph (for `ros2 topic echo`, RViz, Foxglove with SROS2)
# Every role may also use ROS 2's own topics (ros_discovery_info, parameter events and services,
# rosout, clock). --enclave NAME:ROLE adds an enclave /NAME with ROLE's permissions (another
# implementation's peer, a second vehicle). Governance: no unauthenticated participants, join
# access control, discovery, liveliness and every RTPS message encrypted (so every sample is
# encrypted and authenticated on the wire), submessages signed, read and write access controlled.
# Payload protection (data_protection_kind SIGN or ENCRYPT) is NONE: with it rustdds 0.15.1
# stalls the graph (docs/design.md §G12).
#
# Use: ROS_SECURITY_ENABLE=true ROS_SECURITY_KEYSTORE=KEYSTORE [ROS_SECURITY_STRATEGY=Enforce]
# launch_scripts/mission.sh … (each node takes its enclave /sarcoach/<role>). An existing
# KEYSTORE is refused; remove it first.
set -euo pipefail

usage() { sed -n '2,/^set -euo/p' "${BASH_SOURCE[0]}" | sed '$d' | sed 's/^# \{0,1\}//'; }
# What each role publishes and reads (graph topics, relative names; the graph's topic table,
# sarcoach_ros::topics, is held to these by a test: --print-topics lists them).
sensors="scan odom battery target mission map tf tf_static"
all="$sensors advice markers cmd_vel"
# What each role publishes and reads (graph topics, relative names).
pubs_of() { case "$1" in simulator) echo "$sensors" ;; advisor) echo "advice markers" ;; learner) echo cmd_vel ;; mission) echo mission ;; *) echo "" ;; esac; }
subs_of() { case "$1" in simulator) echo cmd_vel ;; advisor) echo "scan odom battery mission tf tf_static" ;;
    learner) echo "scan odom battery mission advice tf tf_static" ;; mission) echo "scan odom battery target cmd_vel tf tf_static" ;;
    recorder|observer) echo "$all" ;; esac; }
roles="simulator advisor learner mission recorder observer"
[ $# -ge 1 ] || { usage >&2; exit 2; }
case "$1" in
    -h|--help) usage; exit 0 ;;
    --print-topics) for r in $roles; do echo "$r publishes: $(pubs_of $r); reads: $(subs_of $r)"; done; exit 0 ;;
esac
ks="$1"; shift
domains="0-230" days=3650 extra=()  # Cyclone DDS refuses a governance or permissions document with a domain id above 230
while [ $# -gt 0 ]; do
    case "$1" in
        --domains) domains="$2"; shift 2 ;;
        --days) days="$2"; shift 2 ;;
        --enclave) extra+=("$2"); shift 2 ;;
        -h|--help) usage; exit 0 ;;
        *) echo "keystore.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
    esac
done
[[ "$domains" =~ ^([0-9]+)-([0-9]+)$ ]] || { echo "keystore.sh: --domains must look like 0-230, not '$domains'" >&2; exit 2; }
dmin="${BASH_REMATCH[1]}" dmax="${BASH_REMATCH[2]}"
{ [ "$dmin" -le "$dmax" ] && [ "$dmax" -le 232 ]; } || { echo "keystore.sh: --domains $domains: need min <= max <= 232 (Cyclone DDS reads at most 230)" >&2; exit 2; }
[[ "$days" =~ ^[1-9][0-9]{0,4}$ ]] || { echo "keystore.sh: --days must be a whole number of days (1-99999), not '$days'" >&2; exit 2; }
command -v openssl >/dev/null || { echo "keystore.sh: needs the openssl command (Debian: apt-get install openssl)" >&2; exit 1; }
[ -e "$ks" ] && { echo "keystore.sh: $ks exists; remove it first (or choose another path)" >&2; exit 1; }
for e in "${extra[@]}"; do
    [[ "$e" =~ ^([A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*):(simulator|advisor|learner|mission|recorder|observer)$ ]] ||
        { echo "keystore.sh: --enclave must be NAME:ROLE (NAME like peer/learner, ROLE one of simulator, advisor, learner, mission, recorder, observer), not '$e'" >&2; exit 2; }
done

umask 077
mkdir -p "$ks/public" "$ks/private" "$ks/enclaves"
tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT
openssl ecparam -name prime256v1 -out "$tmp/ec.pem"
# An EC key and a self-signed CA certificate: identity_ca and permissions_ca.
for ca in identity_ca permissions_ca; do
    openssl req -x509 -newkey "param:$tmp/ec.pem" -nodes -keyout "$ks/private/$ca.key.pem" \
        -out "$ks/public/$ca.cert.pem" -days "$days" -subj "/O=sarcoach/CN=sarcoach $ca" 2>/dev/null
done
chmod 0644 "$ks/public/"*.pem
sign() { # in out: S/MIME-sign a document with the permissions CA
    openssl smime -sign -in "$1" -text -out "$2" -signer "$ks/public/permissions_ca.cert.pem" -inkey "$ks/private/permissions_ca.key.pem"
}

cat > "$ks/enclaves/governance.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>$dmin</min><max>$dmax</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>ENCRYPT</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>SIGN</metadata_protection_kind>
          <data_protection_kind>NONE</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
XML
sign "$ks/enclaves/governance.xml" "$ks/enclaves/governance.p7s"

# DDS topic names of graph topics: rt/<topic> at the root, rt/<ns…>/<topic> in a namespace.
topics_xml() {
    for t in "$@"; do printf '          <topic>rt/%s</topic>\n          <topic>rt/*/%s</topic>\n' "$t" "$t"; done
}
# ROS 2's own: node discovery, parameter events and services, rosout, clock.
ros_own_pub='          <topic>ros_discovery_info</topic>
          <topic>rt/parameter_events</topic>
          <topic>rt/rosout</topic>
          <topic>rq/*</topic>
          <topic>rr/*</topic>'
ros_own_sub="$ros_own_pub
          <topic>rt/clock</topic>"

enclave() { # name role
    local name="$1" role="$2" dir="$ks/enclaves/$1"
    mkdir -p "$dir"
    # The subject is the enclave's name, as SROS2 makes it (slashes escaped for -subj).
    openssl req -newkey "param:$tmp/ec.pem" -nodes -keyout "$dir/key.pem" -out "$tmp/req.pem" -subj "/CN=\\/${name//\//\\/}" 2>/dev/null
    openssl x509 -req -in "$tmp/req.pem" -CA "$ks/public/identity_ca.cert.pem" -CAkey "$ks/private/identity_ca.key.pem" \
        -set_serial "0x$(openssl rand -hex 8)" -days "$days" -out "$dir/cert.pem" 2>/dev/null
    cp "$ks/public/identity_ca.cert.pem" "$ks/public/permissions_ca.cert.pem" "$ks/enclaves/governance.p7s" "$dir/"
    local from to
    from="$(date -u -d '-1 hour' +%Y-%m-%dT%H:%M:%S)" # an hour of clock skew between machines
    to="$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)"
    cat > "$dir/permissions.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="/$name">
      <subject_name>CN=/$name</subject_name>
      <validity><not_before>$from</not_before><not_after>$to</not_after></validity>
      <allow_rule>
        <domains><id_range><min>$dmin</min><max>$dmax</max></id_range></domains>
        <publish><topics>
$ros_own_pub
$(topics_xml $(pubs_of "$role"))
        </topics></publish>
        <subscribe><topics>
$ros_own_sub
$(topics_xml $(subs_of "$role"))
        </topics></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
XML
    sign "$dir/permissions.xml" "$dir/permissions.p7s"
    chmod 0644 "$dir/"*.pem "$dir/"*.p7s "$dir/"*.xml
    chmod 0600 "$dir/key.pem"
}

for role in $roles; do enclave "sarcoach/$role" "$role"; done
for e in "${extra[@]}"; do enclave "${e%%:*}" "${e##*:}"; done
chmod 0644 "$ks/enclaves/governance."*
echo "keystore.sh: keystore in $ks (enclaves: $(cd "$ks/enclaves" && find . -name cert.pem -printf '/%h ' | sed 's|/\./|/|g'))" >&2
