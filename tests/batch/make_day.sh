#!/usr/bin/env bash
# The tiny capture day the batch tests share: 2 actors x 2 synthetic takes (t1: 3 frames, two
# chunks; t2: 2 frames, one chunk; scan-like meshes), 2 targets, tracked in chunks of 2 frames. Usage: make_day.sh DIR FACERIG.
# DAY_FRAMES (of t1; t2 has one less), DAY_RESOLUTION (vertices), DAY_CHUNK and DAY_COUNT
# (features) change the day
# (bench/batch_day.sh makes a larger one).
# Writes DIR/in/ (the synthetic inputs), DIR/day.json (the manifest) and DIR/day_bad.json (the
# same day plus a take whose second frame is truncated). Kept while newer than facerig and this
# script.
set -euo pipefail
frames="${DAY_FRAMES:-3}"
resolution="${DAY_RESOLUTION:-2000}"
chunk="${DAY_CHUNK:-2}"
count="${DAY_COUNT:-40}"
dir="$1"
facerig="$2"
if [ -f "$dir/day.json" ] && [ "$dir/day.json" -nt "$facerig" ] && [ "$dir/day.json" -nt "$0" ]; then
  exit 0
fi
rm -rf "$dir"
tmp="$dir.tmp-$$"
rm -rf "$tmp"
mkdir -p "$tmp/in"
trap 'rm -rf "$tmp"' EXIT
# synth makes at least 6 frames; the take keeps the first `frames` of them.
synth() {  # name take identity seed frames
  "$facerig" synth --out "$tmp/in/$1" --take "$2" --identity "$3" --seed "$4" \
    --frames "$(( $5 < 6 ? 6 : $5 ))" --resolution "$resolution" --texture-size 64 \
    --captures none --quiet
  local f
  for f in "$tmp/in/$1/takes/$2/meshes"/f*.ply; do
    [ "$(basename "$f" .ply | tr -d f)" -lt "$5" ] || rm "$f"
  done
}
pids=()
synth ana t1 reference 1 "$frames" & pids+=($!)
synth ana t2 reference 2 "$((frames - 1))" & pids+=($!)
synth ben t1 petite 3 "$frames" & pids+=($!)
synth ben t2 petite 4 "$((frames - 1))" & pids+=($!)
synth ogre neutral broad_round 1 6 & pids+=($!)
synth elf neutral narrow_long 1 6 & pids+=($!)
for p in "${pids[@]}"; do wait "$p" || { echo "make_day: facerig synth failed" >&2; exit 1; }; done
# A copy of one take with its second frame cut short: that chunk fails, the day goes on.
cp -r "$tmp/in/ana/takes/t1/meshes" "$tmp/in/ana_bad"
head -c 300 "$tmp/in/ana/takes/t1/meshes/f0001.ply" >"$tmp/in/ana_bad/f0001.ply"
manifest() {  # extra take of ana
  cat <<JSON
{
  "format": "facerig.batch", "version": 1,
  "actors": [
    {"name": "ana", "neutral": "in/ana/takes/t1/neutral.ply",
     "takes": [{"name": "t1", "frames": "in/ana/takes/t1/meshes"},
               {"name": "t2", "frames": "in/ana/takes/t2/meshes"}$1]},
    {"name": "ben", "neutral": "in/ben/takes/t1/neutral.ply",
     "takes": [{"name": "t1", "frames": "in/ben/takes/t1/meshes"},
               {"name": "t2", "frames": "in/ben/takes/t2/meshes"}]}
  ],
  "targets": [{"name": "ogre", "mesh": "in/ogre/takes/neutral/neutral.ply"},
              {"name": "elf", "mesh": "in/elf/takes/neutral/neutral.ply"}],
  "options": {
    "landmarks": {"no-dlib": true},
    "sample": {"count": $count},
    "track": {"chunk_frames": $chunk, "iterations": 3}
  },
  "resources": {"track": {"mem_mb": 500, "runtime": 5}}
}
JSON
}
manifest "" >"$tmp/day.json"
manifest ', {"name": "bad", "frames": "in/ana_bad"}' >"$tmp/day_bad.json"
mv "$tmp" "$dir"
trap - EXIT
