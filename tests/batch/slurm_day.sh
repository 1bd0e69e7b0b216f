#!/usr/bin/env bash
# The tiny day (make_day.sh) through `facerig batch --slurm` on a single-node Slurm that this
# script brings up on localhost (munged, slurmctld, slurmd, as root, in a temporary folder; see
# ../shared/notes/single-node-slurm.md) and stops by PID on every exit. Checks: the outputs
# equal the local run's byte for byte (reports with timings left out), a job cancelled mid-run
# is retried and the day completes, and a truncated frame shows up in batch_report.json as its
# chunk's error. Exit 77 (skip) where Slurm cannot start, except under CI=true (then 1).
# Usage: slurm_day.sh FACERIG TEST_TMP
set -uo pipefail
facerig="$1"
tmp_root="$2"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
day="$tmp_root/batch/day"
local_out="$tmp_root/batch/local"

skip() {
  if [ "${CI:-}" = "true" ]; then
    echo "slurm_day: error: $* (CI=true: Slurm must run here)" >&2
    exit 1
  fi
  echo "slurm_day: skipped: $*"
  exit 77
}
fail() {
  echo "slurm_day: error: $*" >&2
  if [ -n "${work:-}" ]; then  # keep the logs and outputs to look at
    rm -rf "$tmp_root/batch/slurm_failed"
    cp -r "$work" "$tmp_root/batch/slurm_failed" 2>/dev/null
    echo "slurm_day: kept in $tmp_root/batch/slurm_failed" >&2
  fi
  exit 1
}

. "$here/single_node_slurm.sh"
trap slurm_down EXIT
slurm_up || skip "$slurm_why"
echo "slurm_day: Slurm up ($SLURM_CONF)"

"$here/make_day.sh" "$day" "$facerig" || fail "make_day.sh failed"
# The local run of Batch.LocalTinyDay when it is of this day, else one here.
if [ ! -f "$local_out/actors/ben/takes/t2/retarget/elf.glb" ] || [ "$day/day.json" -nt "$local_out/config.json" ]; then
  rm -rf "$local_out"
  "$facerig" batch --manifest "$day/day.json" --out "$local_out" --cores 2 --quiet >"$work/local.log" 2>&1 ||
    fail "the local run failed: $(tail -3 "$work/local.log")"
fi

# The day on Slurm; the first track job seen in the queue is cancelled and must be retried.
out="$work/slurm"
start=$(date +%s.%N)
"$facerig" batch --manifest "$day/day.json" --out "$out" --slurm --jobs 4 --retries 1 \
  >"$work/slurm.log" 2>&1 &
batch_pid=$!
cancelled=""
while kill -0 $batch_pid 2>/dev/null; do
  if [ -z "$cancelled" ]; then
    cancelled=$(squeue -h -O JobID:12,StdOut:500 2>/dev/null | awk '/rule_track\// {print $1; exit}')
    [ -n "$cancelled" ] && scancel "$cancelled" && echo "slurm_day: cancelled job $cancelled (track)"
  fi
  sleep 0.1
done
wait $batch_pid
rc=$?
end=$(date +%s.%N)
[ $rc = 0 ] || fail "facerig batch --slurm exited $rc: $(grep -m3 -i error "$work/slurm.log")"
[ -n "$cancelled" ] || fail "no track job was seen in the queue to cancel"
grep -q "Trying to restart job" "$work/slurm.log" || fail "the cancelled job was not retried"
grep -q '"failed": 0' "$out/batch_report.json" || fail "batch_report.json lists failures"
echo "slurm_day: day on Slurm in $(echo "$end - $start" | bc) s, job $cancelled cancelled and retried"

# Byte for byte against the local run; the track reports (seconds per frame) and the logs
# are left out.
compared=0
while IFS= read -r f; do
  cmp -s "$out/$f" "$local_out/$f" || fail "$f differs from the local run's"
  compared=$((compared + 1))
done < <(cd "$out" && find actors targets -type f ! -name '*.report.json' | sort)
[ $compared -eq 52 ] || fail "$compared files compared, not the day's 52"
echo "slurm_day: $compared files equal to the local run's"

# A truncated frame fails its chunk, with facerig's error line in the report.
"$facerig" batch --manifest "$day/day_bad.json" --out "$out" --slurm --jobs 4 >"$work/bad.log" 2>&1
[ $? = 1 ] || fail "the day with a truncated frame did not exit 1"
python3 - "$out/batch_report.json" <<'PY' || fail "the truncated frame is not in the report as its chunk's error"
import json, sys
r = json.load(open(sys.argv[1]))
f = r["failures"]
assert len(f) == 1 and f[0]["chunk"] == "ana.bad.c000", f
assert f[0]["error"].startswith("facerig track: error: frame 'f0001'"), f
PY
echo "slurm_day: truncated frame reported: $(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['failures'][0]['error'])" "$out/batch_report.json")"
exit 0
