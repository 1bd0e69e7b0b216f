# Imports a glTF into Blender as a user would (File > Import > glTF 2.0) and plays one of its
# animations: per scene frame, the largest displacement of the face object's evaluated vertices
# (shape keys and armature applied, world space, metres) from the animation's first frame, and
# the world position of every other mesh object.
#
#   blender -b --factory-startup --python-exit-code 1 --python blender_check.py -- \
#       FILE.glb FACE_OBJECT ANIMATION OUT.json
import json
import sys

import bpy
import numpy

# Blender 3.4's glTF add-on still uses numpy.bool, which numpy 1.24 (Debian 12) removed.
numpy.bool = bool

path, face_name, animation, out = sys.argv[sys.argv.index("--") + 1:]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.context.scene.render.fps = 30  # the write-back's key rate: one key per scene frame
bpy.ops.import_scene.gltf(filepath=path)

# The importer makes one action per animated datablock, "<animation>_<object>", the file's first
# animation active and the others on NLA tracks: make the named one active everywhere (objects,
# armatures, shape keys) and mute the tracks.
chosen = [a for a in bpy.data.actions if a.name.startswith(animation + "_")]
if not chosen:
    raise SystemExit("no action from animation %r among %s" % (animation, [a.name for a in bpy.data.actions]))
first, last = min(a.frame_range[0] for a in chosen), max(a.frame_range[1] for a in chosen)
for owner in list(bpy.data.objects) + list(bpy.data.shape_keys):
    ad = owner.animation_data
    if ad is None:
        continue
    for track in ad.nla_tracks:
        track.mute = True
    names = {animation + "_" + owner.name}
    if isinstance(owner, bpy.types.Key) and owner.user is not None:
        names.add(animation + "_" + owner.user.name)
    ad.action = next((a for a in chosen if a.name in names), None)

face = bpy.data.objects[face_name]
others = [o for o in bpy.data.objects if o.type == "MESH" and o is not face]


def face_points():
    deps = bpy.context.evaluated_depsgraph_get()
    ev = face.evaluated_get(deps)
    mesh = ev.to_mesh()
    pts = [ev.matrix_world @ v.co for v in mesh.vertices]
    ev.to_mesh_clear()
    return pts


frames = []
bpy.context.scene.frame_set(int(first))
base = face_points()
for f in range(int(first), int(last) + 1):
    bpy.context.scene.frame_set(f)
    pts = face_points()
    moved = max((p - q).length for p, q in zip(pts, base))
    frames.append({"frame": f, "face_max_m": moved,
                   "others": {o.name: list(o.matrix_world.translation) for o in others}})
with open(out, "w") as fh:
    json.dump({"actions": [a.name for a in chosen], "vertices": len(base), "frames": frames}, fh)
