# Imports BVH files with Blender's stock importer and checks what it built.
#
#   blender -b --factory-startup --python-exit-code 1 --python check_bvh_blender.py -- manifest.tsv
#   blender -b --factory-startup --python check_bvh_blender.py -- file.bvh   (prints counts only)
#
# A manifest (written by make_synth_bvh) lists each file with its expected numbers of joints
# (ROOT/JOINT) and frames, and probe world positions (file units, Y up) from motiondb's own
# forward kinematics. For each file the armature must have one bone per joint, every F-curve one
# key per frame, and each probed bone head must lie where motiondb put the joint. Exit code 0 when
# all checks pass, 1 otherwise.
#
# Blender 3.4's importer opens the file with mode 'rU', which Python 3.11 rejects; open() is
# wrapped to drop the 'U' for the duration of the import.
import builtins
import os
import sys

import bpy

_real_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    if isinstance(mode, str) and "U" in mode:
        mode = mode.replace("U", "") or "r"
    return _real_open(file, mode, *args, **kwargs)


def import_bvh(path):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    builtins.open = _open_without_u
    try:
        result = bpy.ops.import_anim.bvh(filepath=path, update_scene_duration=True)
    finally:
        builtins.open = _real_open
    if "FINISHED" not in result:
        raise RuntimeError("import_anim.bvh returned %s" % (result,))
    armatures = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
    if len(armatures) != 1:
        raise RuntimeError("expected one armature, found %d" % len(armatures))
    return armatures[0]


def key_counts(armature):
    action = armature.animation_data.action if armature.animation_data else None
    if action is None:
        return set()
    return {len(curve.keyframe_points) for curve in action.fcurves}


def read_manifest(path):
    cases = []
    with _real_open(path) as f:
        for line in f:
            fields = line.rstrip("\n").split("\t")
            if fields[0] == "bvh":
                cases.append({"file": os.path.join(os.path.dirname(path), fields[1]),
                              "joints": int(fields[2]), "frames": int(fields[4]), "probes": []})
            elif fields[0] == "probe":
                cases[-1]["probes"].append(
                    (fields[1], int(fields[2]), tuple(float(v) for v in fields[3:6])))
    return cases


def check_case(case):
    armature = import_bvh(case["file"])
    errors = []
    bones = len(armature.data.bones)
    if bones != case["joints"]:
        errors.append("%d bones, expected %d" % (bones, case["joints"]))
    keys = key_counts(armature)
    if keys != {case["frames"]}:
        errors.append("F-curve key counts %s, expected {%d}" % (sorted(keys), case["frames"]))
    scene = bpy.context.scene
    scale = 1.0
    for _, _, p in case["probes"]:
        scale = max(scale, max(abs(v) for v in p))
    worst = 0.0
    for name, frame, (x, y, z) in case["probes"]:
        pose_bone = armature.pose.bones.get(name)
        if pose_bone is None:
            errors.append("no bone %s" % name)
            continue
        scene.frame_set(scene.frame_start + frame)
        head = armature.matrix_world @ pose_bone.head
        # The importer turns Y-up into Blender's Z-up: (x, y, z) -> (x, -z, y).
        expected = (x, -z, y)
        worst = max(worst, max(abs(head[i] - expected[i]) for i in range(3)))
    if worst > 1e-4 * scale:
        errors.append("probe positions differ by up to %g (scale %g)" % (worst, scale))
    print("%s %s: %d bones, %s keys per curve, %d probes, worst probe error %.3g" %
          ("OK" if not errors else "FAIL", os.path.basename(case["file"]), bones,
           sorted(keys), len(case["probes"]), worst))
    for e in errors:
        print("  " + e)
    return not errors


def main():
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(args) != 1:
        print("usage: blender -b --python check_bvh_blender.py -- manifest.tsv|file.bvh")
        return 2
    if args[0].endswith(".bvh"):
        armature = import_bvh(args[0])
        print("%s: %d bones, %s keys per curve" %
              (args[0], len(armature.data.bones), sorted(key_counts(armature))))
        return 0
    cases = read_manifest(args[0])
    if not cases:
        print("manifest %s lists no files" % args[0])
        return 1
    ok = all([check_case(case) for case in cases])
    print("blender: %d files, %s" % (len(cases), "all passed" if ok else "FAILED"))
    return 0 if ok else 1


sys.exit(main())
