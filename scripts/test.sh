#!/usr/bin/env bash
# Runs every test of sarcoach on a Debian machine as root: installs the system packages the tests
# need (when apt-get is there and they are missing), then runs the whole suite with missing
# prerequisites counted as failures (SARCOACH_TEST_STRICT=1), so nothing is skipped silently.
# Plain `cargo test` instead skips, with a one-line reason each, the tests this machine cannot run.
#
#   scripts/test.sh [extra cargo test arguments]
#   scripts/test.sh --setup      only install what the tests need
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v cargo >/dev/null; then
  echo "error: cargo is not installed: install Rust 1.89 or newer with rustup (https://rustup.rs)" >&2
  exit 1
fi
if [ "$(id -u)" != 0 ]; then
  echo "error: scripts/test.sh needs root: it installs packages, and the DDS tests run each node in a" >&2
  echo "private network namespace (unshare -n). As a non-root developer run plain" >&2
  echo "'cargo test --workspace --release --locked': it skips those tests and says why." >&2
  exit 1
fi

need=()
# Building: a C compiler, pkg-config and OpenSSL's headers (rustdds's DDS Security).
command -v cc >/dev/null || need+=(gcc)
command -v pkg-config >/dev/null || need+=(pkg-config)
[ -f /usr/include/openssl/ssl.h ] || need+=(libssl-dev)
# The DDS tests: a private network namespace with only loopback, process tools, the keystore
# script's openssl, and Python peers (rosbags, cyclonedds) installed into a venv by the tests.
command -v unshare >/dev/null || need+=(util-linux)
command -v ip >/dev/null || need+=(iproute2)
command -v pgrep >/dev/null || need+=(procps)
command -v openssl >/dev/null || need+=(openssl)
python3 -c 'import venv, ensurepip' 2>/dev/null || need+=(python3-venv)
# The Fast DDS interop test builds a C++ peer on Debian's Fast DDS 2.9 with fastddsgen's types.
command -v fastddsgen >/dev/null || need+=(fastddsgen)
[ -f /usr/include/fastdds/dds/domain/DomainParticipant.hpp ] || need+=(libfastrtps-dev)
command -v g++ >/dev/null || need+=(g++)
# The Slurm test starts a one-node cluster (slurmctld, slurmd, munge) and submits the paper script.
command -v slurmctld >/dev/null || need+=(slurm-wlm)
command -v munged >/dev/null || need+=(munge)
# Labels in the pictures of `sarcoach map` (the test passes without them, with no text).
[ -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ] || need+=(fonts-dejavu-core)
if [ ${#need[@]} -gt 0 ]; then
  if ! command -v apt-get >/dev/null; then
    echo "error: missing ${need[*]} (Debian package names) and no apt-get to install them" >&2
    exit 1
  fi
  echo "== installing ${need[*]}"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}"
fi

if [ "${1:-}" = --setup ]; then
  exit 0
fi
echo "== tests"
SARCOACH_TEST_STRICT=1 cargo test --workspace --release --locked "$@"
