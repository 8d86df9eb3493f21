#!/usr/bin/env bash
# Runs CI (.ci/run: the README's test command after the format, lint and pure-core checks) on a
# really fresh Debian 12 root filesystem: debootstrap's minimal base, plus only what a machine
# that cloned a repository has (git, CA certificates) and the host's Rust toolchain, bind-mounted
# read-only. Everything else the build and the tests need, scripts/test.sh must install itself.
# Needs root and debootstrap (apt-get install debootstrap); downloads the base system and the
# packages from the Debian mirror, the crates from their registry.
#
#   scripts/fresh_root.sh [DIR]     DIR: where the root goes (default /var/tmp/sarcoach-fresh-root;
#                                   made once, a fresh clone of this repository's HEAD each run)
#
# FRESH_ROOT_CMD runs another command in the clone instead of CI (e.g. 'scripts/test.sh --setup').
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
root="${1:-/var/tmp/sarcoach-fresh-root}"
mirror="${DEBIAN_MIRROR:-http://deb.debian.org/debian}"
rustup_home="${RUSTUP_HOME:-$HOME/.rustup}"
cargo_bin="${CARGO_HOME:-$HOME/.cargo}/bin"
[ "$(id -u)" = 0 ] || { echo "fresh_root.sh: needs root (debootstrap, chroot, mounts)" >&2; exit 1; }
command -v debootstrap >/dev/null || { echo "fresh_root.sh: needs debootstrap (apt-get install debootstrap)" >&2; exit 1; }
[ -x "$cargo_bin/cargo" ] || { echo "fresh_root.sh: no Rust toolchain at $cargo_bin (rustup)" >&2; exit 1; }
if [ ! -x "$root/usr/bin/apt-get" ]; then
  debootstrap --variant=minbase bookworm "$root" "$mirror"
fi
mounts=()
bind() { # source, target inside the root, [ro]
  mkdir -p "$root$2"
  mountpoint -q "$root$2" && return
  mount --bind "$1" "$root$2"
  mounts=("$root$2" "${mounts[@]}")
  [ "${3:-}" = ro ] && mount -o remount,ro,bind "$root$2"
  return 0
}
rbind() { # the whole tree under source, submounts included (/sys/fs/cgroup for slurmd, /dev/pts)
  mkdir -p "$root$1"
  mountpoint -q "$root$1" && return
  mount --rbind "$1" "$root$1"
  mount --make-rslave "$root$1"
  mounts=("$root$1" "${mounts[@]}")
}
cleanup() { for m in "${mounts[@]}"; do umount -R -l "$m" || true; done; }
trap cleanup EXIT
mkdir -p "$root/proc"
mountpoint -q "$root/proc" || { mount -t proc proc "$root/proc"; mounts=("$root/proc" "${mounts[@]}"); }
rbind /sys
rbind /dev
bind "$rustup_home" /root/.rustup ro
bind "$cargo_bin" /root/.cargo/bin ro
cp /etc/resolv.conf "$root/etc/resolv.conf"
in_root() {
  chroot "$root" /usr/bin/env -i HOME=/root TERM=dumb LANG=C.UTF-8 DEBIAN_FRONTEND=noninteractive \
    PATH=/root/.cargo/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin "$@"
}
in_root bash -c 'command -v git >/dev/null || { apt-get update -qq && apt-get install -y -qq git ca-certificates; }'
# The host's local certificate authorities (a TLS-intercepting proxy between this network and the
# registries), as a machine on that network has them.
if compgen -G "/usr/local/share/ca-certificates/*.crt" >/dev/null; then
  mkdir -p "$root/usr/local/share/ca-certificates"
  cp /usr/local/share/ca-certificates/*.crt "$root/usr/local/share/ca-certificates/"
  in_root update-ca-certificates >/dev/null
fi
rm -rf "$root/work/sarcoach"
mkdir -p "$root/work"
git clone -q "$repo" "$root/work/sarcoach"
echo "== fresh root $root: $(git -C "$root/work/sarcoach" log --oneline -1)"
in_root env CI=true bash -c "cd /work/sarcoach && ${FRESH_ROOT_CMD:-bash .ci/run}"
