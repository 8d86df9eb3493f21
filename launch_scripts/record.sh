#!/usr/bin/env bash
# launch_scripts/mission.sh plus the bag recorder: records every topic of the graph to a rosbag2
# MCAP bag and prints where it is. Arguments as mission.sh; --bag DIR chooses the bag directory
# [default: bags/<mission>-<time>].
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
for a in "$@"; do [ "$a" = --bag ] && exec "$here/mission.sh" "$@"; [ "$a" = -- ] && break; done
exec "$here/mission.sh" --bag "$(dirname "$here")/bags/mission-$(date +%Y%m%d-%H%M%S)-$$" "$@"
