#!/usr/bin/env bash
# Does a fresh clone rebuild the committed outputs from the committed records alone?
#
#   scripts/check_fresh_clone.sh [PROFILE]        (make check-fresh PROFILE=...)
#
# Clones HEAD into a temporary folder, runs `make figures PROFILE=<profile>` there (which
# installs the clone's own .venv and trains nothing), and compares what it wrote with what HEAD
# has: RESULTS.md (paper) and every file under data/results/<profile>/, byte for byte. Figures
# (PNG metadata) and HTML reports (nbconvert stamps) are not compared. Exits 1, listing the
# files that differ, when a file was changed, added or deleted by the rebuild.
# KEEP=1 keeps the clone for inspection.
set -euo pipefail
profile=${1:-paper}
repo=$(git rev-parse --show-toplevel)
tmp=$(mktemp -d "${TMPDIR:-/tmp}/rgsc-fresh.XXXXXX")
if [[ "${KEEP:-0}" == 1 ]]; then echo "the clone stays in $tmp/rgsc"; else trap 'rm -rf "$tmp"' EXIT; fi

git clone -q --no-hardlinks "$repo" "$tmp/rgsc"
cd "$tmp/rgsc"
[[ -d "data/runs/$profile" ]] || { echo "HEAD has no committed records for profile '$profile' (data/runs/$profile)"; exit 1; }
echo "rebuilding $profile's outputs in a fresh clone of $(git rev-parse --short HEAD): $tmp/rgsc"
# The clone's store is its own committed records, whatever the caller's environment says.
env -u RGSC_RUNS -u FRESH make figures PROFILE="$profile"

compared=("data/results/$profile")
[[ "$profile" == paper ]] && compared+=(RESULTS.md)
changed=$(git status --porcelain --untracked-files=all -- "${compared[@]}")
n=$(git ls-files -- "${compared[@]}" | wc -l)
if [[ -n "$changed" ]]; then
    echo "the fresh clone's rebuild differs from HEAD in these files (of $n compared):"
    echo "$changed"
    git --no-pager diff --stat -- "${compared[@]}"
    exit 1
fi
echo "ok: the fresh clone's rebuild equals HEAD byte for byte in all $n files (${compared[*]})"
