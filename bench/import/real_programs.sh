#!/bin/sh
# `spherecal import` on 14 real robot program files from public controller backups
# and cell projects (5 Fanuc TP listings, 5 ABB RAPID modules, 4 KUKA KRL data lists). The
# files are extracted from git mirrors into a temporary folder, never into this repository
# (their licences are unclear).
#
#   bench/import/real_programs.sh [--build BUILD_DIR] MIRROR_GIT_DIR...
#
# MIRROR_GIT_DIR: bare clones (git clone --bare https://github.com/OWNER/NAME), or checkouts'
# .git; the repository is told by an OWNER+NAME folder in the path or by OWNER/NAME in the
# remote URL. Files of repositories not given are reported as "not given".
#
# For each file: `spherecal import --list-poses` (the real import's reading and frame
# resolution, nothing written) prints the positions and the frames found, or the refusal;
# the count is checked against a count by hand below. Each file that is accepted is then
# imported for real, with one small synthetic profile per position (--pair index), and the
# manifest's poses.tool / poses.frame are printed.
set -eu
build=build
if [ "${1:-}" = "--build" ]; then build=$2; shift 2; fi
bin=$build/bin/spherecal
[ -x "$bin" ] || { echo "no $bin (build spherecal_cli)" >&2; exit 2; }
tmp=$(mktemp -d "${TMPDIR:-/tmp}/spherecal-import-bench.XXXXXX")
trap 'rm -rf "$tmp"' EXIT

# repository | commit ("-": the mirror's HEAD) | path | hand count | expected outcome
# Hand counts (2026-12-23, by reading the files): Fanuc, /POS entries with X.. or RX.. in GP1
# (f3 also holds 2 joint positions, not counted); ABB, robtarget values that are not
# comments, array elements one each, the all-zero (unset) elements of pWeldPosR1/R2 in
# Head_Data.mod not counted (7 of 40 set in each); KUKA, E6POS/POS/FRAME declarations, in
# $config.dat only the 21 E6POS (TOOL_DATA, BASE_DATA, REF_PT and the FRAME corrections are
# frames). Outcome: "ok" accepted (constant frames, or none stated), "refused" mixed frames
# or an external TCP.
files='JuniorNatalin/VASC|-|BVTU/Descarregar/1340R01/UP024.LS|24|refused
JuniorNatalin/VASC|-|KJLTVX/Descarregar/LTVL/1670R01/UP022.LS|55|ok
RudyKotJeKoc/Fanuc|-|A_1ONTSTPL.LS|20|refused
irbzavalagit/UB10200_RBT01|-|cc_aut01_old.ls|24|refused
GilbertPan97/HandEyeSync|-|data/LeiChi-04.25/camera000/calib_c0.ls|36|ok
Fabio-Coder/Robo_ABB_Injetora-Rotinas_de_ajuste|-|HOME/ladder110118/FOUNDRY.mod|158|refused
taeyangshim-stack/s25016|-|RAPID/PlanB_Moving_WObj_2026-03-05/RAPID/TASK8/PROGMOD/Head_Data.mod|51|ok
kangoananya/gkr_timber|-|machines/real_controller/C11_R11_R12_RW6-13_BACKUP/RAPID/TASK1/PROGMOD/iGPS_SC_Acc_Exp.mod|60|ok
kangoananya/gkr_timber|-|machines/real_controller/C11_R11_R12_RW6-13_BACKUP/RAPID/TASK1/PROGMOD/RFL_Toolchanger_11.mod|14|refused
SDEBEUL/Kraker1|-|RAPID/TASK1/PROGMOD/mDwarsbalk.mod|24|refused
HugoDanielson/ChinaMilling|d446e47|KRC/R1/Program/KukaMiling/Dat/xPoints.dat|124|ok
Aleynikovich/errekaSmartPal|-|KRC/R1/Program/Programas2Tornos/paletizado860.dat|145|refused
Aleynikovich/Zinkerreka|-|KRC/R1/Program/Work/C2_CicloCompleto.dat|23|refused
luciagumbau228/TFG|-|R1/System/$config.dat|21|ok'

# The mirror of OWNER/NAME among the arguments, or nothing.
mirror_of() {
  want=$1; shift
  key=$(echo "$want" | tr '/' '+')
  for m in "$@"; do
    case "$m" in *"/$key/"* | *"/$key") echo "$m"; return ;; esac
    url=$(git --git-dir="$m" config --get remote.origin.url 2>/dev/null || true)
    case "$url" in *"$want" | *"$want.git") echo "$m"; return ;; esac
  done
}

# n synthetic profiles (a 10 mm arc, CSV x,z) in folder $1.
profiles() {
  mkdir -p "$1"
  i=1
  while [ "$i" -le "$2" ]; do
    printf 'x,z\n-8,106\n-4,109.2\n0,110\n4,109.2\n8,106\n' >"$1/p$i.csv"
    i=$((i + 1))
  done
}

pass=0 fail=0 n=0
echo "$files" | {
  while IFS='|' read -r repo commit path count outcome; do
    n=$((n + 1))
    name=$(basename "$path")
    echo "== $n. $repo: $path"
    mirror=$(mirror_of "$repo" "$@")
    if [ -z "$mirror" ]; then
      echo "   not given (fetch github:$repo)"
      fail=$((fail + 1))
      continue
    fi
    rev=$commit
    [ "$rev" = "-" ] && rev=HEAD
    dir="$tmp/$n"
    mkdir -p "$dir"
    if ! git --git-dir="$mirror" show "$rev:$path" >"$dir/$name" 2>"$dir/git.err"; then
      echo "   cannot extract: $(cat "$dir/git.err")"
      fail=$((fail + 1))
      continue
    fi
    echo "   commit $(git --git-dir="$mirror" rev-parse --short=12 "$rev")"
    set +e
    "$bin" import --list-poses --poses "$dir/$name" >"$dir/out" 2>"$dir/err"
    code=$?
    set -e
    got=$(sed -n 's/^\([0-9][0-9]*\) positions in .*/\1/p' "$dir/out")
    sed 's/^/   /' "$dir/out" | sed "s|$dir/||"
    sed 's/^/   /' "$dir/err" | sed "s|$dir/||"
    result=ok
    [ "$code" -eq 0 ] || result=refused
    verdict=PASS
    if [ "${got:-none}" != "$count" ]; then
      verdict="FAIL (count ${got:-none}, by hand $count)"
    elif [ "$result" != "$outcome" ]; then
      verdict="FAIL ($result, expected $outcome)"
    elif [ "$code" -eq 0 ]; then
      # Accepted: import it for real, one synthetic profile per position.
      profiles "$dir/profiles" "$count"
      if "$bin" import -q -o "$dir/ds" --poses "$dir/$name" --setup eye-in-hand --radius 10 \
        "$dir/profiles" >"$dir/import.out" 2>"$dir/import.err"; then
        tool=$(sed -n 's/^  tool: //p' "$dir/ds/dataset.yaml")
        frame=$(sed -n 's/^  frame: //p' "$dir/ds/dataset.yaml")
        echo "   imported: $(head -n 1 "$dir/import.out" | sed "s|$dir/||"); manifest poses.tool ${tool:-(flange)}, poses.frame ${frame:-(base)}"
      else
        verdict="FAIL (import: $(cat "$dir/import.err"))"
      fi
    fi
    echo "   count $got (by hand $count), $result: $verdict"
    case $verdict in PASS) pass=$((pass + 1)) ;; *) fail=$((fail + 1)) ;; esac
  done
  echo
  echo "$pass of $n files as counted by hand and expected; $fail not"
  [ "$fail" -eq 0 ]
}
