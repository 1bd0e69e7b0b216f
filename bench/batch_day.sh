#!/usr/bin/env bash
# Frames per hour of `facerig batch` on this machine, locally and on a single-node Slurm
# (tests/batch/single_node_slurm.sh, as root), on a synthetic day of 2 actors x 2 takes, 2
# targets (tests/batch/make_day.sh), and the per-frame and per-actor costs the scaling model of
# docs/method/batch.md uses. Writes bench/batch_day.json and prints it.
#
#   bench/batch_day.sh [FACERIG]     default build/cli/facerig
#
# Environment: DAY_FRAMES (frames of take t1, default 12; t2 has one less), DAY_RESOLUTION (vertices of the faces,
# 20000), DAY_CHUNK (frames per track job, 6), DAY_COUNT (features, 200), BATCH_CORES (2).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
facerig="$(realpath "${1:-$root/build/cli/facerig}")"
export DAY_FRAMES="${DAY_FRAMES:-12}" DAY_RESOLUTION="${DAY_RESOLUTION:-20000}"
export DAY_CHUNK="${DAY_CHUNK:-6}" DAY_COUNT="${DAY_COUNT:-200}"
cores="${BATCH_CORES:-2}"
scratch="$(mktemp -d /tmp/facerig-batch-bench.XXXXXX)"
. "$root/tests/batch/single_node_slurm.sh"
cleanup() { slurm_down; rm -rf "$scratch"; }
trap cleanup EXIT

"$root/tests/batch/make_day.sh" "$scratch/day" "$facerig"
frames=$((2 * (2 * DAY_FRAMES - 1)))
now() { date +%s.%N; }

t0=$(now)
"$facerig" batch --manifest "$scratch/day/day.json" --out "$scratch/local" --cores "$cores" --quiet
t1=$(now)
local_s=$(echo "$t1 - $t0" | bc)

slurm_s=null
if slurm_up; then
  t0=$(now)
  "$facerig" batch --manifest "$scratch/day/day.json" --out "$scratch/slurm" --slurm \
    --jobs "$cores" --quiet >"$scratch/slurm.log" 2>&1
  t1=$(now)
  slurm_s=$(echo "$t1 - $t0" | bc)
else
  echo "batch_day: no Slurm run: $slurm_why" >&2
fi

python3 - "$scratch/local/batch_report.json" "$local_s" "$slurm_s" "$frames" "$cores" \
  "$root/bench/batch_day.json" <<'PY'
import json, sys
report, local_s, slurm_s, frames, cores, out = sys.argv[1:]
r = json.load(open(report))
frames, cores, local_s = int(frames), int(cores), float(local_s)
slurm_s = None if slurm_s == "null" else float(slurm_s)
def jobs(stage):
    out = []
    for a in r["actors"].values():
        for j in a["jobs"]:
            if j["stage"] == stage: out.append(j["seconds"])
        for t in a["takes"].values():
            for j in t["jobs"]:
                if j["stage"] == stage: out.append(j["seconds"])
        for g in a["targets"].values():
            for j in g["jobs"]:
                if j["stage"] == stage: out.append(j["seconds"])
    for g in r["targets"].values():
        for j in g["jobs"]:
            if j["stage"] == "target_" + stage or j["stage"] == stage: out.append(j["seconds"])
    return out
mean = lambda x: sum(x) / len(x) if x else 0.0
actor_chain = sum(mean([j["seconds"] for a in r["actors"].values() for j in a["jobs"] if j["stage"] == s])
                  for s in ["clean", "landmarks", "sample", "segment", "fit"])
track = jobs("track")
chunks = len(track)
res = {
    "frames": frames, "cores": cores,
    "local_seconds": round(local_s, 2), "local_frames_per_hour": round(frames / local_s * 3600),
    "slurm_seconds": None if slurm_s is None else round(slurm_s, 2),
    "slurm_frames_per_hour": None if slurm_s is None else round(frames / slurm_s * 3600),
    "track_seconds_per_frame": round(sum(track) / frames, 3),
    "track_seconds_per_chunk": round(mean(track), 3), "chunks": chunks,
    "actor_chain_seconds": round(actor_chain, 3),
    "correspond_seconds": round(mean(jobs("correspond")), 3),
    "target_fit_seconds": round(mean([j["seconds"] for a in r["actors"].values() for g in a["targets"].values() for j in g["jobs"] if j["stage"] == "target_fit"]), 3),
    "motion_join_seconds": round(mean(jobs("motion_join")), 3),
    "retarget_seconds": round(mean(jobs("retarget")), 3),
    "job_seconds_total": round(sum(j for s in ["clean", "landmarks", "sample", "segment", "fit", "track", "motion_join", "correspond", "retarget"] for j in jobs(s))
                               + sum(j["seconds"] for a in r["actors"].values() for g in a["targets"].values() for j in g["jobs"] if j["stage"] == "target_fit"), 2),
}
json.dump(res, open(out, "w"), indent=2)
print(json.dumps(res, indent=2))
PY
