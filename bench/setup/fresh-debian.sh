#!/usr/bin/env bash
# README set-up times on a fresh Debian 12 root (a chroot), apt included.
#
#   bench/setup/fresh-debian.sh prepare TARBALL [MIRROR]
#       Makes the pristine root once (not timed): debootstrap --variant=minbase bookworm,
#       the host's apt sources (bookworm, bookworm-updates, bookworm-security), apt-get
#       upgrade, ca-certificates, a policy-rc.d that keeps daemons from starting in the
#       chroot; then apt-get clean, the package lists removed, and the root packed as TARBALL.
#   bench/setup/fresh-debian.sh run [--pristine TARBALL] [--command2] CHROOT REPO [COMMIT]
#       With --pristine, CHROOT is deleted and unpacked afresh from TARBALL (so no package
#       cache or list survives from an earlier run). It refuses a CHROOT that already has
#       build-essential or cached .debs. Clones COMMIT (default HEAD) of REPO through a bare
#       copy into CHROOT/root/spherecal (no work tree, no build dirs) and, as root in the chroot:
#         1. README command 1 exactly as README.md prints it at COMMIT (section "Set-up: two
#            commands", first code block), traced with bash -x so that its three commands'
#            start times split it into apt, build and calibration;
#         2. the apt part of README command 2, `scripts/install-deps` (the full list), on top;
#            with --command2, README command 2 whole, as README.md prints it (its apt part and
#            scripts/test, split by the trace like command 1), under the build lock.
#       Downloads come from MIRROR over the network.
#       Logs and summary.md go to CHROOT.results/ next to CHROOT. Command 1 runs under the
#       build lock, $SPHERECAL_BUILD_LOCK (default /tmp/spherecal-build.lock), taken untimed.
# Needs root, debootstrap (prepare), and the host's /usr/bin/time, git, tar, findmnt.
set -euo pipefail

die() { echo "fresh-debian: $*" >&2; exit 1; }
[ "$(id -u)" -eq 0 ] || die "run as root (debootstrap, chroot, mount)"

mounted_under() { findmnt -rn -o TARGET | awk -v d="$1" 'index($0, d "/") == 1' | sort -r; }

mount_all() {
  local root=$1
  mount -t proc proc "$root/proc"
  mount -t sysfs sys "$root/sys"
  # The host's cgroup hierarchies: without them slurmd cannot initialise its cgroup plugin and
  # the Slurm test of command 2 reports "skipped".
  if mountpoint -q /sys/fs/cgroup; then
    mount --rbind /sys/fs/cgroup "$root/sys/fs/cgroup"
    mount --make-rslave "$root/sys/fs/cgroup"
  fi
  mount --rbind /dev "$root/dev"
  mount --make-rslave "$root/dev"
}

umount_all() {
  local root=$1 m
  for m in $(mounted_under "$root"); do umount -l "$m" 2>/dev/null || true; done
  [ -z "$(mounted_under "$root")" ] || die "mounts left under $root: $(mounted_under "$root")"
}

write_sources() {
  local root=$1 mirror=$2 security=${2%/debian}/debian-security
  rm -f "$root/etc/apt/sources.list"
  mkdir -p "$root/etc/apt/sources.list.d"
  cat >"$root/etc/apt/sources.list.d/debian.sources" <<EOF
Types: deb
URIs: $mirror
Suites: bookworm bookworm-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: $security
Suites: bookworm-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
}

prepare() {
  local tarball=$1 mirror=${2:-http://deb.debian.org/debian} root
  command -v debootstrap >/dev/null || die "apt-get install -y debootstrap first"
  root=$(mktemp -d /tmp/fresh-prepare.XXXXXX)
  chmod 755 "$root"  # mktemp's 0700 would keep apt's _apt user out of the root
  trap 'umount_all "'"$root"'"' EXIT
  debootstrap --variant=minbase bookworm "$root" "$mirror"
  write_sources "$root" "$mirror"
  cp /etc/resolv.conf "$root/etc/resolv.conf"
  # A chroot has no init: keep postinst scripts (munge, slurm) from starting daemons.
  printf '#!/bin/sh\nexit 101\n' >"$root/usr/sbin/policy-rc.d"
  chmod 755 "$root/usr/sbin/policy-rc.d"
  mount_all "$root"
  chroot "$root" /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin DEBIAN_FRONTEND=noninteractive \
    sh -c 'apt-get update -qq && apt-get -y upgrade && apt-get install -y --no-install-recommends ca-certificates && apt-get clean && rm -rf /var/lib/apt/lists/*'
  umount_all "$root"
  trap - EXIT
  printf 'debootstrap --variant=minbase bookworm %s on %s; added: ca-certificates, policy-rc.d (exit 101); upgraded, apt-get clean, lists removed\n' \
    "$mirror" "$(date -u +%FT%TZ)" >"$root/etc/spherecal-fresh-root"
  tar --numeric-owner -cpf "$tarball" -C "$root" .
  rm -rf --one-file-system "$root"
  echo "fresh-debian: pristine root in $tarball ($(du -h "$tarball" | cut -f1))"
}

# Unpacks TARBALL into CHROOT; deletes CHROOT first only if it came from prepare.
unpack() {
  local tarball=$1 root=$2
  [ -f "$tarball" ] || die "no tarball $tarball (make it with: $0 prepare $tarball)"
  [ -z "$(mounted_under "$root")" ] || die "something is mounted under $root; not deleting it"
  if [ -e "$root" ]; then
    [ -f "$root/etc/spherecal-fresh-root" ] || die "$root exists and is not a root made here"
    rm -rf --one-file-system "$root"
  fi
  mkdir -p "$root"
  tar --numeric-owner -xpf "$tarball" -C "$root"
  chmod 755 "$root"
}

check_fresh() {
  local root=$1
  [ -x "$root/usr/bin/apt-get" ] || die "$root is not a Debian root"
  if chroot "$root" dpkg-query -W -f='${Status}' build-essential 2>/dev/null | grep -q 'ok installed'; then
    die "$root already has build-essential: not fresh (use --pristine TARBALL)"
  fi
  if compgen -G "$root/var/cache/apt/archives/*.deb" >/dev/null; then
    die "$root has cached .debs: not fresh (use --pristine TARBALL)"
  fi
}

clone_into() {
  local repo=$1 sha=$2 root=$3 bare
  bare=$(mktemp -d /tmp/fresh-bare.XXXXXX)
  git clone --quiet --bare --no-local "$repo" "$bare/spherecal.git"
  git clone --quiet --no-checkout "$bare/spherecal.git" "$root/root/spherecal"
  git -C "$root/root/spherecal" checkout --quiet --detach "$sha"
  rm -rf "$bare"
}

# The code blocks of README.md's "Set-up: two commands": block N (1 or 2), one line.
readme_command() {
  awk -v want="$2" '
    /^## / { in_sec = ($0 == "## Set-up: two commands") }
    in_sec && /^```/ { if (inblk) { inblk = 0; n++ } else inblk = 1; next }
    in_sec && inblk && n + 1 == want { print }' "$1"
}

loadavg() { cut -d' ' -f1-3 /proc/loadavg; }

# Runs CMD as root in the chroot, in the clone, traced; wall + CPU from the host's /usr/bin/time.
in_chroot() {
  local root=$1 log=$2 cmd=$3
  /usr/bin/time -o "$log.time" -f '%e s wall %U+%S s CPU' \
    chroot "$root" /usr/bin/env -i HOME=/root TERM=dumb PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    bash -c 'cd /root/spherecal && PS4="+ T=\$(date +%s.%N) " && set -x && '"$cmd" >"$log" 2>&1
}

# "scripts/build --cli" in the trace: start time of the first traced line whose command starts with $2.
# Empty when there is no such line (|| true: so that the callers' checks report it, not pipefail).
trace_time() { grep -m1 -E "^\+ T=[0-9.]+ $2" "$1" | sed -E 's/^\+ T=([0-9.]+) .*/\1/' || true; }
secs() { awk -v a="$1" -v b="$2" 'BEGIN { printf (b - a < 10 ? "%.2f" : "%.1f"), b - a }'; }
mmss() { awk -v s="$1" 'BEGIN { printf "%d min %02d s", int(s / 60), int(s % 60 + 0.5) }'; }
apt_line() { grep -m1 -E "$2" "$1" | sed 's/^ *//' || echo "(none)"; }

step() {  # name root log cmd -> prints nothing; writes $log, $log.time, $log.load
  local load0 t0 t1 rc=0
  load0=$(loadavg); t0=$(date +%s.%N)
  in_chroot "$2" "$3" "$4" || rc=$?
  t1=$(date +%s.%N)
  printf '%s\n%s\n%s\n%s\n' "$load0" "$(loadavg)" "$t0" "$t1" >"$3.load"
  [ "$rc" -eq 0 ] || die "$1 failed (exit $rc); see $3"
}

# 1-minute load average from the 5-s samples: at time $2 (last sample before), mean over [$2, $3].
load_at() { awk -v t="$2" '$1 <= t { v = $2 } END { print v }' "$1"; }
load_mean() { awk -v a="$2" -v b="$3" '$1 >= a && $1 <= b { s += $2; n++ } END { if (n) printf "%.2f", s / n; else printf "-" }' "$1"; }

row() {  # label start end loadlog extra
  echo "| $1 | $(secs "$2" "$3") s$5 | $(load_at "$4" "$2") -> $(load_at "$4" "$3") | $(load_mean "$4" "$2" "$3") |"
}

report() {  # root results sha cmd1 cmd2
  local out=$2 l1 l2 s1 b1 c1 e1 t1 s2 e2 ll=$2/load.log
  local log2=$out/install-deps.log whole2=0 a2
  if [ -f "$out/command2.log" ]; then log2=$out/command2.log; whole2=1; fi
  mapfile -t l1 <"$out/command1.log.load"; mapfile -t l2 <"$log2.load"
  s1=${l1[2]}; e1=${l1[3]}; s2=${l2[2]}; e2=${l2[3]}
  b1=$(trace_time "$out/command1.log" 'scripts/build --cli')
  c1=$(trace_time "$out/command1.log" 'build/bin/spherecal calibrate')
  [ -n "$b1" ] && [ -n "$c1" ] || die "could not split command 1 from its trace ($out/command1.log)"
  t1=$(secs "$s1" "$e1")
  {
    echo "commit: $3; measured $(date -u +%F) on $(nproc) cores; root: $(cat "$1/etc/spherecal-fresh-root")"
    echo "command 1: \`$4\`"
    if [ "$whole2" = 1 ]; then echo "command 2 (run whole): \`$5\`"; else echo "command 2 (apt part run): \`$5\`"; fi
    echo
    echo "| step | wall | 1-min load at start -> end | mean 1-min load |"
    echo "|---|---|---|---|"
    row "command 1, apt (\`scripts/install-deps --build\`)" "$s1" "$b1" "$ll" ""
    row "command 1, build (\`scripts/build --cli\`)" "$b1" "$c1" "$ll" ""
    row "command 1, calibrate" "$c1" "$e1" "$ll" ""
    row "command 1, total" "$s1" "$e1" "$ll" " ($(mmss "$t1")); /usr/bin/time: $(cat "$out/command1.log.time")"
    if [ "$whole2" = 1 ]; then
      a2=$(trace_time "$log2" 'scripts/test')
      [ -n "$a2" ] || die "could not split command 2 from its trace ($log2)"
      row "command 2, apt (\`scripts/install-deps\`, on top)" "$s2" "$a2" "$ll" ""
      row "command 2, \`scripts/test\`" "$a2" "$e2" "$ll" " ($(mmss "$(secs "$a2" "$e2")"))"
      row "command 2, total" "$s2" "$e2" "$ll" " ($(mmss "$(secs "$s2" "$e2")")); /usr/bin/time: $(cat "$log2.time")"
    else
      row "command 2, apt (\`scripts/install-deps\`, on top)" "$s2" "$e2" "$ll" " ($(mmss "$(secs "$s2" "$e2")")); /usr/bin/time: $(cat "$log2.time")"
    fi
    echo
    echo "uptime load averages (1, 5, 15 min): command 1 ${l1[0]} before, ${l1[1]} after; command 2 ${l2[0]} before, ${l2[1]} after"
    echo "command 1 apt: $(apt_line "$out/command1.log" '^Need to get'); $(apt_line "$out/command1.log" '^Fetched'); $(apt_line "$out/command1.log" 'newly installed')"
    echo "command 2 apt: $(apt_line "$log2" '^Need to get'); $(apt_line "$log2" '^Fetched'); $(apt_line "$log2" 'newly installed')"
    if [ "$whole2" = 1 ]; then echo "command 2 tests: $(grep -E 'tests passed|done in' "$log2" | tr '\n' ';' | sed 's/;$//')"; fi
  } | tee "$out/summary.md"
}

run() {
  local tarball="" whole2=0 root repo commit sha out cmd1 cmd2 sampler
  while :; do
    case "${1:-}" in
      --pristine) tarball=$2; shift 2 ;;
      --command2) whole2=1; shift ;;
      *) break ;;
    esac
  done
  [ $# -ge 2 ] || die "usage: $0 run [--pristine TARBALL] [--command2] CHROOT REPO [COMMIT]"
  root=$(realpath -m "$1"); repo=$2; commit=${3:-HEAD}
  sha=$(git -C "$repo" rev-parse --verify "$commit^{commit}")
  [ -z "$tarball" ] || unpack "$tarball" "$root"
  check_fresh "$root"
  out=$root.results; rm -rf "$out"; mkdir -p "$out"
  clone_into "$repo" "$sha" "$root"
  cmd1=$(readme_command "$root/root/spherecal/README.md" 1)
  cmd2=$(readme_command "$root/root/spherecal/README.md" 2)
  [ "$(wc -l <<<"$cmd1")" -eq 1 ] && [[ $cmd1 == "scripts/install-deps --build &&"* ]] ||
    die "README command 1 is not one line starting with scripts/install-deps --build: $cmd1"
  [[ $cmd2 == "scripts/install-deps &&"* ]] || die "README command 2 does not start with scripts/install-deps: $cmd2"
  cp /etc/resolv.conf "$root/etc/resolv.conf"
  (while :; do echo "$(date +%s.%N) $(loadavg)"; sleep 5; done) >"$out/load.log" &
  sampler=$!
  trap 'kill "'"$sampler"'"; umount_all "'"$root"'"' EXIT
  mount_all "$root"
  # The house build lock (shared 2-core machine), taken before the clock starts.
  exec 9>"${SPHERECAL_BUILD_LOCK:-/tmp/spherecal-build.lock}"
  echo "fresh-debian: waiting for the build lock ..." >&2
  flock 9
  echo "fresh-debian: $sha in $root; command 1 ..." >&2
  step "command 1" "$root" "$out/command1.log" "$cmd1"
  if [ "$whole2" = 1 ]; then
    echo "fresh-debian: command 2 ..." >&2
    step "command 2" "$root" "$out/command2.log" "$cmd2"
  else
    flock -u 9
    echo "fresh-debian: command 2's scripts/install-deps ..." >&2
    step "scripts/install-deps" "$root" "$out/install-deps.log" "scripts/install-deps"
  fi
  kill "$sampler"
  umount_all "$root"
  trap - EXIT
  report "$root" "$out" "$(git -C "$repo" rev-parse --short "$sha")" "$cmd1" "$cmd2"
}

case "${1:-}" in
  prepare) shift; [ $# -ge 1 ] || die "usage: $0 prepare TARBALL [MIRROR]"; prepare "$@" ;;
  run) shift; run "$@" ;;
  *) die "usage: $0 prepare TARBALL [MIRROR] | $0 run [--pristine TARBALL] [--command2] CHROOT REPO [COMMIT]" ;;
esac
