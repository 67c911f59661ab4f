"""Imports a handrig glb into Blender and checks that an animator can pose it at once.

    blender -b --python-exit-code 1 --python scripts/blender_check.py -- out/hand.glb

Checks (issue 7's acceptance): one armature with the 25 OpenXR bones in the right hierarchy;
each bone's head->tail within 10 degrees of the joint->child direction; one mesh with a vertex
group per deforming bone and every vertex weighted; rotating the index proximal bone 60 degrees
about its X axis moves the index fingertip vertices by more than 30 % of the finger length while
thumb, pinky and wrist vertices move less than 1 mm; playing `fist` moves no vertex farther than
the hand length; `fist` and `spread` actions exist; when the mesh has UVs (TEXCOORD_0), its
material's base colour comes from an image texture of non-zero size (issue 8). Prints one line
per check; exit code 1 when any check fails (Blender 3.4, Debian; default import options).

    blender -b ... --python scripts/blender_check.py -- out/hand.glb render.png

also renders the imported hand (rest pose, Cycles on the CPU, back of the hand) to render.png.
"""
import math
import sys

import bpy
import numpy

if not hasattr(numpy, "bool"):  # Blender 3.4's importer still uses np.bool (numpy >= 1.24)
    numpy.bool = bool
from mathutils import Matrix  # noqa: E402

FINGERS = ["index", "middle", "ring", "pinky"]
NAMES = ["wrist", "thumb-metacarpal", "thumb-phalanx-proximal", "thumb-phalanx-distal", "thumb-tip"]
for f in FINGERS:
    NAMES += [f"{f}-finger-{p}" for p in
              ["metacarpal", "phalanx-proximal", "phalanx-intermediate", "phalanx-distal", "tip"]]


def parent_of(name):
    i = NAMES.index(name)
    if i == 0:
        return None
    if i == 1 or (i >= 5 and (i - 5) % 5 == 0):
        return "wrist"
    return NAMES[i - 1]


def child_of(name):  # the joint that sets the bone's direction (handrig's frame child)
    if name == "wrist":
        return "middle-finger-metacarpal"
    if name.endswith("-tip"):
        return None
    return NAMES[NAMES.index(name) + 1]


failures = []


def check(ok, what):
    print(("ok: " if ok else "FAILED: ") + what, flush=True)
    if not ok:
        failures.append(what)


def main(path):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=path)
    arms = [o for o in bpy.data.objects if o.type == "ARMATURE"]
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    check(len(arms) == 1, f"one armature ({len(arms)})")
    check(len(meshes) == 1, f"one mesh ({len(meshes)})")
    if len(arms) != 1 or len(meshes) != 1:
        return
    arm, mesh = arms[0], meshes[0]
    bones = arm.data.bones
    check(sorted(b.name for b in bones) == sorted(NAMES), f"25 OpenXR bones ({len(bones)} bones)")
    bad_parents = [n for n in NAMES if n in bones and
                   (bones[n].parent.name if bones[n].parent else None) != parent_of(n)]
    check(not bad_parents, f"hierarchy (wrong parents: {bad_parents})")

    worst, worst_bone = 0.0, ""
    for n in NAMES:
        c = child_of(n)
        if c is None or n not in bones or c not in bones:
            continue
        b = bones[n]
        to_child = bones[c].head_local - b.head_local
        angle = math.degrees((b.tail_local - b.head_local).angle(to_child))
        if angle > worst:
            worst, worst_bone = angle, n
    check(worst < 10, f"bones point along the fingers (worst {worst:.2f} deg at {worst_bone})")

    groups = {g.index: g.name for g in mesh.vertex_groups}
    deforming = [n for n in NAMES if not n.endswith("-tip")]
    missing = [n for n in deforming if n not in groups.values()]
    check(not missing, f"a vertex group per deforming bone (missing: {missing})")
    dominant = []
    unweighted = 0
    for v in mesh.data.vertices:
        best = max(((g.weight, groups[g.group]) for g in v.groups if g.weight > 0),
                   default=(0, None))
        dominant.append(best[1])
        unweighted += best[1] is None
    check(unweighted == 0, f"every vertex weighted ({unweighted} of {len(dominant)} are not)")

    # Posing: no action, rest pose, then one bone rotated.
    if arm.animation_data:
        arm.animation_data.action = None
    for pb in arm.pose.bones:
        pb.matrix_basis = Matrix.Identity(4)
    bpy.context.view_layer.update()

    def coords():
        deps = bpy.context.evaluated_depsgraph_get()
        ev = mesh.evaluated_get(deps)
        mw = numpy.array(ev.matrix_world)
        co = numpy.empty(len(ev.data.vertices) * 3)
        ev.data.vertices.foreach_get("co", co)
        co = co.reshape(-1, 3)
        return co @ mw[:3, :3].T + mw[:3, 3]

    rest = coords()

    def chain_length(start, end):
        return (bones[end].head_local - bones[start].head_local).length

    finger_length = sum(chain_length(NAMES[i], NAMES[i + 1]) for i in range(6, 9))
    hand_length = sum(chain_length(a, b) for a, b in [
        ("wrist", "middle-finger-metacarpal"),
        ("middle-finger-metacarpal", "middle-finger-phalanx-proximal"),
        ("middle-finger-phalanx-proximal", "middle-finger-phalanx-intermediate"),
        ("middle-finger-phalanx-intermediate", "middle-finger-phalanx-distal"),
        ("middle-finger-phalanx-distal", "middle-finger-tip")])
    print(f"index finger length {1e3 * finger_length:.1f} mm, hand length {1e3 * hand_length:.1f} mm")

    pb = arm.pose.bones["index-finger-phalanx-proximal"]
    pb.rotation_mode = "XYZ"
    pb.rotation_euler = (math.radians(-60), 0, 0)  # flexion: about -X
    bpy.context.view_layer.update()
    moved = numpy.linalg.norm(coords() - rest, axis=1)

    def group_moves(prefixes):
        idx = [i for i, d in enumerate(dominant) if d and any(d.startswith(p) for p in prefixes)]
        return moved[idx] if idx else numpy.zeros(0)

    tip = group_moves(["index-finger-phalanx-distal"])
    check(tip.size > 0 and tip.min() > 0.3 * finger_length,
          f"index proximal 60 deg: index fingertip vertices move > 30 % of the finger "
          f"({tip.size} vertices, min {1e3 * (tip.min() if tip.size else 0):.1f} mm, "
          f"limit {0.3e3 * finger_length:.1f} mm)")
    for label, prefixes in [("thumb", ["thumb-"]), ("pinky", ["pinky-"]), ("wrist", ["wrist"])]:
        m = group_moves(prefixes)
        check(m.size > 0 and m.max() < 1e-3,
              f"index proximal 60 deg: {label} vertices move < 1 mm ({m.size} vertices, max "
              f"{1e3 * (m.max() if m.size else 0):.3f} mm)")
    pb.rotation_euler = (0, 0, 0)
    bpy.context.view_layer.update()

    actions = {a.name: a for a in bpy.data.actions}
    print("actions:", sorted(actions))
    for want in ["fist", "spread"]:
        check(any(n.split("_")[0] == want or n == want for n in actions), f"action {want}")
    fist = next((a for n, a in actions.items() if n.split("_")[0] == "fist" or n == "fist"), None)
    if fist is None:
        return
    if arm.animation_data is None:
        arm.animation_data_create()
    arm.animation_data.action = fist
    start, end = (int(round(x)) for x in fist.frame_range)
    # The fingertips close by at least a tenth of the hand length, also for a hand captured
    # already curled (the fist then flexes only the rest of the way).
    fingertips = [i for i, d in enumerate(dominant)
                  if d and d.endswith("-finger-phalanx-distal")]
    worst = 0.0
    closed = 0.0
    for frame in range(start, end + 1):
        bpy.context.scene.frame_set(frame)
        d = numpy.linalg.norm(coords() - rest, axis=1)
        worst = max(worst, float(d.max()))
        if fingertips:
            closed = max(closed, float(numpy.median(d[fingertips])))
    check(closed > 0.1 * hand_length,
          f"fist moves the fingertips (median fingertip vertex move up to {1e3 * closed:.1f} mm, "
          f"limit {0.1e3 * hand_length:.1f} mm)")
    check(worst < hand_length,
          f"fist: no vertex moves farther than the hand length (max {1e3 * worst:.1f} mm)")
    arm.animation_data.action = None
    for pb in arm.pose.bones:
        pb.matrix_basis = Matrix.Identity(4)
    bpy.context.view_layer.update()


def check_texture(mesh):
    if not mesh.data.uv_layers:
        print("info: untextured mesh (no TEXCOORD_0): no texture check")
        return
    images = []
    for slot in mesh.material_slots:
        mat = slot.material
        if mat is None or not mat.use_nodes:
            continue
        for node in mat.node_tree.nodes:
            if node.type != "BSDF_PRINCIPLED":
                continue
            for link in node.inputs["Base Color"].links:
                if link.from_node.type == "TEX_IMAGE" and link.from_node.image is not None:
                    images.append(link.from_node.image)
    size = tuple(images[0].size) if images else (0, 0)
    check(bool(images) and size[0] > 0 and size[1] > 0,
          f"the material's base colour is an image texture ({len(images)} image(s), {size[0]}x{size[1]})")


def render(path, mesh):
    """Cycles (CPU) render of the rest pose from the back of the hand (glTF +Z palm -> Blender -Y)."""
    from mathutils import Vector
    deps = bpy.context.evaluated_depsgraph_get()
    ev = mesh.evaluated_get(deps)
    pts = [ev.matrix_world @ v.co for v in ev.data.vertices]
    lo = Vector([min(p[i] for p in pts) for i in range(3)])
    hi = Vector([max(p[i] for p in pts) for i in range(3)])
    centre, size = (lo + hi) / 2, max(hi - lo)
    scene = bpy.context.scene
    cam = bpy.data.objects.new("render_camera", bpy.data.cameras.new("render_camera"))
    scene.collection.objects.link(cam)
    cam.location = centre + Vector((0, 2.2 * size, 0.3 * size))
    cam.rotation_euler = (centre - cam.location).to_track_quat("-Z", "Z").to_euler()
    scene.camera = cam
    sun = bpy.data.objects.new("render_sun", bpy.data.lights.new("render_sun", "SUN"))
    sun.data.energy = 3
    sun.rotation_euler = (cam.location - centre).to_track_quat("Z", "Y").to_euler()
    scene.collection.objects.link(sun)
    if scene.world is None:
        scene.world = bpy.data.worlds.new("world")
    scene.world.color = (0.4, 0.4, 0.4)
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 32
    scene.cycles.use_denoising = False  # Debian's Blender has no OpenImageDenoiser
    scene.render.resolution_x = scene.render.resolution_y = 512
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    import os
    check(os.path.exists(path) and os.path.getsize(path) > 0, f"rendered {path}")


if __name__ == "__main__":
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(args) not in (1, 2):
        print("usage: blender -b --python scripts/blender_check.py -- FILE.glb [RENDER.png]")
        sys.exit(2)
    main(args[0])
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    if len(meshes) == 1:
        check_texture(meshes[0])
        if len(args) == 2:
            render(args[1], meshes[0])
    print(f"blender_check: {len(failures)} failed" if failures else "blender_check: all passed")
    sys.exit(1 if failures else 0)
