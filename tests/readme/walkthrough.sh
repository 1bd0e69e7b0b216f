#!/usr/bin/env bash
# Runs the README's walkthrough as a user would type it: every ```sh block of the section
# "## Walkthrough", in order, in a fresh folder, with `facerig` on PATH and ../shared/data where
# the README says. Fails on the first command that fails and checks the files it promises.
#   walkthrough.sh README.md FACERIG_BINARY WORK_FOLDER SHARED_FOLDER
set -euo pipefail
readme="$1" facerig="$2" work="$3" shared="$4"
if [ ! -d "$shared/data/lee-perry-smith" ]; then
  echo "walkthrough: $shared/data/lee-perry-smith is absent; skipped"
  exit 77
fi
rm -rf "$work"
mkdir -p "$work/run" "$work/bin"
ln -s "$(cd "$shared" && pwd)" "$work/shared"
ln -s "$facerig" "$work/bin/facerig"
script="$work/walkthrough_commands.sh"
awk '/^## Walkthrough/{on=1; next} /^## /{on=0} on && /^```sh$/{code=1; next} on && /^```$/{code=0; next} on && code' \
  "$readme" > "$script"
[ -s "$script" ] || { echo "walkthrough: no commands found in $readme"; exit 1; }
cd "$work/run"
PATH="$work/bin:$PATH" bash -euo pipefail "$script"
for f in lee/clean.obj lee/clean.png lee/clean_preview.png lee/landmarks.json lee/landmarks.png \
         actor/actor.rig lee/features.json lee/correspond.png lee/lee.rig lee/lee.glb \
         lee/character.rig lee/lee_animated.glb lee/onto.png; do
  [ -s "$f" ] || { echo "walkthrough: $f was not written"; exit 1; }
done
# The mesh's texture is the scan's colour map, not a preview drawn over it.
if cmp -s lee/clean.png lee/clean_preview.png; then
  echo "walkthrough: lee/clean.obj's texture is the preview image"; exit 1
fi
echo "walkthrough: every command ran"
