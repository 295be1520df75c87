"""Builds the sample scenes: arm_lift.blend, box_lift.blend, overhead_hold.blend.

    blender --background --factory-startup --python-exit-code 1 \
        --python sample_scenes/make_scenes.py -- [--only NAME] [--out DIR]

Fixed data only, no randomness: running it again gives the same bones, loads, goals and
keys (the tests rebuild the scenes and compare their structure with the committed files).
``SCENES`` maps a name to its builder; tests import this module and call the builders.
"""

import argparse
import math
import os
import sys

from mathutils import Matrix, Vector

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

import scene_lib as sl  # noqa: E402

SKIN = (0.42, 0.52, 0.70)  # blue-grey: never confused with the green-red fatigue arcs
SKIN_DARK = (0.30, 0.36, 0.48)


# --------------------------------------------------------------------------- motions

# Every figure here faces -Y with +X on its left and +Z up. Keys and limits are given as
# physical motions (flexion moves the bone's tip forward, knee flexion backward, abduction
# away from the midline) and turned into a rotation about a local axis by the rest geometry
# (right-hand rule), never by assuming which way +X turns a bone.
FORWARD = (0.0, -1.0, 0.0)
BACKWARD = (0.0, 1.0, 0.0)
LEFT = (1.0, 0.0, 0.0)
RIGHT = (-1.0, 0.0, 0.0)


def motion_sign(arm, bone, axis, towards) -> float:
    """+1 or -1: the sign of a rotation about ``bone``'s local ``axis`` that moves its tail
    towards ``towards`` (armature rest space)."""
    b = arm.data.bones[bone]
    a = b.matrix_local.to_3x3().col["XYZ".index(axis)]
    v = a.cross(b.tail_local - b.head_local)
    along = v.dot(Vector(towards))
    if abs(along) < 0.5 * v.length:  # the axis does not turn the tip that way
        raise ValueError(f"{bone}: local {axis} does not move the tip towards {towards}")
    return 1.0 if along > 0.0 else -1.0


def motion_limits(arm, bone, axis, towards, lo, hi) -> tuple:
    """IK limits (degrees) of a motion towards ``towards`` of lo..hi degrees (lo < 0: the
    opposite motion) as limits of the local axis."""
    sign = motion_sign(arm, bone, axis, towards)
    return (lo, hi) if sign > 0 else (-hi, -lo)


# --------------------------------------------------------------------------- arm_lift


ARM_HOLD = (40.0, 50.0)  # shoulder, elbow flexion (degrees) while holding
# (frame, holding?): rest, lift, hold, lower, rest.
ARM_KEYS = ((1, False), (24, False), (60, True), (204, True), (228, False), (360, False))


def build_arm_lift():
    """The paper's case study (section 5): shoulder + elbow flexion in the sagittal plane."""
    scene = sl.reset_file()
    col = sl.new_collection(scene, "Character")
    props = sl.new_collection(scene, "Props")
    shoulder = (-0.18, 0.0, 1.42)
    lengths = (0.28, 0.27, 0.085)  # de Leva male upper arm, forearm, hand
    rig = sl.RigBuilder("ArmRig")
    rig.bone("DEF-spine.003", None, (0, 0, 1.10), (0, 0, 1.42))
    elbow = (shoulder[0], 0.0, shoulder[2] - lengths[0])
    wrist = (shoulder[0], 0.0, elbow[2] - lengths[1])
    hand_tip = (shoulder[0], 0.0, wrist[2] - lengths[2])
    rig.bone("DEF-upper_arm.R", "DEF-spine.003", shoulder, elbow, x_dir=(-1, 0, 0))
    rig.bone("DEF-forearm.R", "DEF-upper_arm.R", elbow, wrist, (-1, 0, 0), connect=True)
    rig.bone("DEF-hand.R", "DEF-forearm.R", wrist, hand_tip, (-1, 0, 0), connect=True)
    arm = rig.build(scene, col)
    pb = arm.pose.bones
    sl.set_dofs(pb["DEF-spine.003"], free="")  # the trunk is held by the world
    # Shoulder flexion -60..180 and elbow flexion 0..150 degrees (tips forward).
    ua_lim = motion_limits(arm, "DEF-upper_arm.R", "X", FORWARD, -60, 180)
    sl.set_dofs(pb["DEF-upper_arm.R"], free="X", limits={"X": ua_lim})
    fa_lim = motion_limits(arm, "DEF-forearm.R", "X", FORWARD, 0, 150)
    sl.set_dofs(pb["DEF-forearm.R"], free="X", limits={"X": fa_lim})
    sl.set_dofs(pb["DEF-hand.R"], free="")

    # FK, as in the paper: the shoulder and elbow flexion angles are keyed (two dofs, no
    # reach goal; a 3-d position goal would over-determine a 2-dof arm). Rest (arm hanging),
    # lift to a curl hold, hold, lower, rest: fatigue rises while holding and recovers after.
    # Both keys flex: the elbow, then the hand, swing forward and up.
    for bone, hold_deg in (("DEF-upper_arm.R", ARM_HOLD[0]), ("DEF-forearm.R", ARM_HOLD[1])):
        x = motion_sign(arm, bone, "X", FORWARD) * hold_deg
        keys = [(f, (x if held else 0.0, 0.0, 0.0)) for f, held in ARM_KEYS]
        sl.key_rotations(pb[bone], keys)
    skin = sl.material("Skin", SKIN)
    sl.body_shapes(
        arm,
        col,
        {
            "DEF-spine.003": (0.16, 0.11),
            "DEF-upper_arm.R": (0.050, 0.050),
            "DEF-forearm.R": (0.040, 0.040),
            "DEF-hand.R": (0.022, 0.040),
        },
        skin,
    )
    # The load: a 4 kg dumbbell in the hand (an object parented to the hand bone).
    iron = sl.material("Iron", (0.08, 0.08, 0.09), roughness=0.3)
    bell = sl.mesh_object("Dumbbell", sl.cylinder_mesh("Dumbbell", 0.035, 0.22), props, mat=iron)
    world = Matrix.Translation(hand_tip) @ Matrix.Rotation(math.radians(90), 4, "Y")
    sl.parent_to_bone(bell, arm, "DEF-hand.R", world)
    bell[sl.LOAD_PROP] = 4.0

    floor = sl.mesh_object(
        "Floor",
        sl.box_mesh("Floor", (4, 4, 0.02)),
        props,
        (0, 0, -0.01),
        sl.material("Floor", (0.35, 0.35, 0.33)),
    )
    floor.hide_select = True
    sl.camera_and_light(scene, props, (-2.6, -0.9, 1.15), (-0.18, -0.2, 1.1), lens=55)
    sl.render_defaults(scene, frame_end=ARM_KEYS[-1][0])
    sl.set_addon_settings(scene, arm, time_scale=20.0)
    return scene


# --------------------------------------------------------------------------- humanoid

FINGERS = ("f_index", "f_middle", "f_ring", "f_pinky")
FINGER_Y = (-0.03, -0.01, 0.01, 0.03)
FINGER_LEN = (0.045, 0.028, 0.022)


def _humanoid_bones(rig):
    """A 55-bone Rigify-DEF-style humanoid, 1.75 m, arms hanging, facing -Y."""
    spine = [
        ((0, 0.0, 0.95), (0, 0.0, 1.05)),
        ((0, 0.0, 1.05), (0, 0.01, 1.17)),
        ((0, 0.01, 1.17), (0, 0.01, 1.29)),
        ((0, 0.01, 1.29), (0, 0.0, 1.42)),
        ((0, 0.0, 1.42), (0, -0.01, 1.50)),
        ((0, -0.01, 1.50), (0, -0.01, 1.57)),
        ((0, -0.01, 1.57), (0, 0.0, 1.75)),
    ]
    parent = None
    for i, (h, t) in enumerate(spine):
        name = "DEF-spine" if i == 0 else f"DEF-spine.{i:03d}"
        rig.bone(name, parent, h, t, (1, 0, 0), connect=i > 0)
        parent = name
    for side, sx in (("L", 1.0), ("R", -1.0)):

        def p(x, y, z, sx=sx):
            return (sx * x, y, z)

        s = "." + side
        rig.bone("DEF-pelvis" + s, "DEF-spine", p(0, 0, 0.95), p(0.11, -0.04, 0.97))
        rig.bone("DEF-thigh" + s, "DEF-spine", p(0.09, 0, 0.92), p(0.09, -0.01, 0.50), (-1, 0, 0))
        rig.bone(
            "DEF-shin" + s,
            "DEF-thigh" + s,
            p(0.09, -0.01, 0.50),
            p(0.09, 0, 0.08),
            (1, 0, 0),
            connect=True,
        )
        rig.bone(
            "DEF-foot" + s,
            "DEF-shin" + s,
            p(0.09, 0, 0.08),
            p(0.09, -0.14, 0.02),
            (-1, 0, 0),
            connect=True,
        )
        rig.bone(
            "DEF-toe" + s,
            "DEF-foot" + s,
            p(0.09, -0.14, 0.02),
            p(0.09, -0.20, 0.02),
            (-1, 0, 0),
            connect=True,
        )
        rig.bone(
            "DEF-shoulder" + s,
            "DEF-spine.003",
            p(0.02, -0.02, 1.40),
            p(0.17, 0.0, 1.42),
            (0, 0, 1),
        )
        rig.bone(
            "DEF-upper_arm" + s,
            "DEF-shoulder" + s,
            p(0.18, 0.0, 1.41),
            p(0.20, 0.01, 1.13),
            (-1, 0, 0),
        )
        rig.bone(
            "DEF-forearm" + s,
            "DEF-upper_arm" + s,
            p(0.20, 0.01, 1.13),
            p(0.21, -0.01, 0.86),
            (-1, 0, 0),
            connect=True,
        )
        rig.bone(
            "DEF-hand" + s,
            "DEF-forearm" + s,
            p(0.21, -0.01, 0.86),
            p(0.21, -0.01, 0.775),
            (-1, 0, 0),
            connect=True,
        )
        thumb = [(0.20, -0.025, 0.83), (0.205, -0.05, 0.80), (0.21, -0.06, 0.78),
                 (0.21, -0.065, 0.765)]  # fmt: skip
        for k in range(3):
            rig.bone(
                f"DEF-thumb.{k + 1:02d}{s}",
                "DEF-hand" + s if k == 0 else f"DEF-thumb.{k:02d}{s}",
                p(*thumb[k]),
                p(*thumb[k + 1]),
                (0, 1, 0),
                connect=k > 0,
            )
        for finger, fy in zip(FINGERS, FINGER_Y, strict=True):
            z = 0.775
            for k, ln in enumerate(FINGER_LEN):
                rig.bone(
                    f"DEF-{finger}.{k + 1:02d}{s}",
                    "DEF-hand" + s if k == 0 else f"DEF-{finger}.{k:02d}{s}",
                    p(0.21, fy, z),
                    p(0.21, fy, z - ln),
                    (0, 1, 0),
                    connect=k > 0,
                )
                z -= ln


def _humanoid_dofs(arm):
    for pb in arm.pose.bones:
        sl.set_dofs(pb, free="")  # fingers, toes, pelvis and clavicles are rigid here
    pbs = arm.pose.bones

    def dofs(bone, free, motions, symmetric=None):
        """motions: {axis: (towards, lo, hi)} physical ranges; symmetric: {axis: +-deg}."""
        lim = {a: motion_limits(arm, bone, a, t, lo, hi) for a, (t, lo, hi) in motions.items()}
        lim.update({a: (-d, d) for a, d in (symmetric or {}).items()})
        sl.set_dofs(pbs[bone], free, lim)

    sl.set_dofs(pbs["DEF-spine"], free="")  # the root, held by the world
    # Per vertebra group: a few degrees each add up along the spine (lumbar to thoracic):
    # flexion 25, extension 6, a little twist and side bend.
    for name in ("DEF-spine.001", "DEF-spine.002", "DEF-spine.003"):
        dofs(name, "XYZ", {"X": (FORWARD, -6, 25)}, {"Y": 3, "Z": 2})
    # The neck stays rigid: free, the whole-body solver would drop the head for the goals.
    for s, out in (("L", LEFT), ("R", RIGHT)):
        # Shoulder flexion 150 / extension 40, abduction 35 / adduction 10, rotation 25.
        dofs(
            "DEF-upper_arm." + s,
            "XYZ",
            {"X": (FORWARD, -40, 150), "Z": (out, -10, 35)},
            {"Y": 25},
        )
        dofs("DEF-forearm." + s, "X", {"X": (FORWARD, 0, 145)})  # elbow flexion (arm down)
        dofs("DEF-hand." + s, "XZ", {}, {"X": 45, "Z": 20})  # wrist flexion / deviation
        # Standing: the legs keep nearly straight (hip flexion 15 / extension 5, knee
        # flexion 12: the heel goes back); the feet are the supports, flat on the floor
        # (ankles rigid).
        dofs("DEF-thigh." + s, "XZ", {"X": (FORWARD, -5, 15)}, {"Z": 4})
        dofs("DEF-shin." + s, "X", {"X": (BACKWARD, 0, 12)})
        pbs["DEF-foot." + s][sl.SUPPORT_PROP] = 1


def _humanoid_body(arm, col):
    skin = sl.material("Skin", SKIN)
    dark = sl.material("SkinDark", SKIN_DARK)
    radii = {
        "DEF-spine": (0.15, 0.11),
        "DEF-spine.001": (0.14, 0.10),
        "DEF-spine.002": (0.15, 0.10),
        "DEF-spine.003": (0.17, 0.11),
        "DEF-spine.004": (0.05, 0.05),
        "DEF-spine.005": (0.05, 0.05),
        "DEF-spine.006": (0.085, 0.10),
    }
    for s in ("L", "R"):
        radii.update(
            {
                f"DEF-upper_arm.{s}": (0.048, 0.048),
                f"DEF-forearm.{s}": (0.038, 0.038),
                f"DEF-hand.{s}": (0.02, 0.04),
                f"DEF-thigh.{s}": (0.075, 0.075),
                f"DEF-shin.{s}": (0.05, 0.05),
                f"DEF-foot.{s}": (0.04, 0.035),
            }
        )
    sphere = sl.sphere_mesh()
    objs = sl.body_shapes(arm, col, radii, skin, sphere)
    fingers = {}
    for s in ("L", "R"):
        for f in (*FINGERS, "thumb"):
            for k in (1, 2, 3):
                fingers[f"DEF-{f}.{k:02d}.{s}"] = (0.009, 0.009)
        fingers[f"DEF-toe.{s}"] = (0.035, 0.02)
    objs += sl.body_shapes(arm, col, fingers, dark, sphere)
    return objs


def _humanoid(scene, col, name):
    rig = sl.RigBuilder(name)
    _humanoid_bones(rig)
    arm = rig.build(scene, col)
    _humanoid_dofs(arm)
    _humanoid_body(arm, col)
    return arm


def _floor(props):
    floor = sl.mesh_object(
        "Floor",
        sl.box_mesh("Floor", (6, 6, 0.02)),
        props,
        (0, 0, -0.01),
        sl.material("Floor", (0.35, 0.35, 0.33)),
    )
    floor.hide_select = True
    return floor


def _hand_load(arm, props, side, kg, from_frame=None):
    """An invisible load point at the palm of one hand (parent type BONE).

    ``from_frame``: the mass is keyed 0 before that frame and ``kg`` from it (an object
    picked up), else held throughout.
    """
    bone = "DEF-hand." + side
    load = sl.empty(f"Load.{side}", props, (0, 0, 0), display="SPHERE", size=0.03)
    tail = arm.matrix_world @ arm.data.bones[bone].tail_local
    sl.parent_to_bone(load, arm, bone, Matrix.Translation(tail))
    load[sl.LOAD_PROP] = kg
    if from_frame is not None:
        sl.key_property(load, sl.LOAD_PROP, [(1, 0.0), (from_frame, kg)])
    load.hide_render = True
    return load


# --------------------------------------------------------------------------- box_lift


# Box lift timing (frames at 24 fps): reach the box, grasp, lifted to the chest, end of hold.
BOX_KEYS = {"reach": 20, "grasp": 26, "lifted": 56, "end": 240}
BOX_TIME_SCALE = 12.0


def build_box_lift():
    """Standing on both feet, lift a 10 kg box from a table and hold it at chest height."""
    scene = sl.reset_file()
    col = sl.new_collection(scene, "Character")
    props = sl.new_collection(scene, "Props")
    arm = _humanoid(scene, col, "Humanoid")
    pbs = arm.pose.bones

    table_top = 0.70
    box_size = (0.34, 0.26, 0.24)
    box_y = -0.34
    grip_z = table_top + box_size[2] / 2.0
    wood = sl.material("Wood", (0.45, 0.30, 0.17))
    sl.mesh_object(
        "Table",
        sl.box_mesh("Table", (0.9, 0.5, 0.04)),
        props,
        (0, -0.45, table_top - 0.02),
        wood,
    )
    for i, (lx, ly) in enumerate(((-0.4, -0.22), (0.4, -0.22), (-0.4, 0.22), (0.4, 0.22))):
        leg = sl.mesh_object(
            f"TableLeg.{i}",
            sl.box_mesh(f"TableLeg.{i}", (0.04, 0.04, table_top - 0.04)),
            props,
            (lx, -0.45 + ly, (table_top - 0.04) / 2),
            wood,
        )
        leg.hide_select = True

    # Two reach goals, one per hand, animated: from the hanging arms to the box's sides on
    # the table (reach), grasp, lift to chest height, hold to the end.
    grips = {"L": 0.19, "R": -0.19}
    for s, gx in grips.items():
        rest = tuple(arm.matrix_world @ arm.data.bones["DEF-hand." + s].tail_local)
        grip = (gx, box_y, grip_z)
        goal = sl.empty(f"Goal.hand.{s}", props, rest, size=0.04)
        sl.ik(pbs["DEF-hand." + s], goal, chain_count=3, name="Reach")
        lift = (gx, -0.30, 1.18)
        keys = [(1, rest), (BOX_KEYS["reach"], grip), (BOX_KEYS["grasp"], grip)]
        keys += [(BOX_KEYS["lifted"], lift), (BOX_KEYS["end"], lift)]
        sl.key_locations(goal, keys)
        # 5 kg at each palm from the grasp on: the 10 kg box shared by the two hands.
        _hand_load(arm, props, s, 5.0, from_frame=BOX_KEYS["grasp"])

    cardboard = sl.material("Cardboard", (0.62, 0.45, 0.26))
    box = sl.mesh_object("Box", sl.box_mesh("Box", box_size), props, (0, box_y, grip_z), cardboard)
    # Once grasped the box follows the midpoint of the two palms (no parent: its mass is on
    # the loads); before that it stays on the table (constraint influences keyed 0 -> 1).
    for s, infl in (("L", 1.0), ("R", 0.5)):
        con = box.constraints.new("COPY_LOCATION")
        con.name = f"Hand.{s}"
        con.target = arm
        con.subtarget = "DEF-hand." + s
        con.head_tail = 1.0
        for frame, value in ((BOX_KEYS["grasp"] - 4, 0.0), (BOX_KEYS["grasp"], infl)):
            con.influence = value
            box.keyframe_insert(f'constraints["{con.name}"].influence', frame=frame)
    box["halfjoint_note"] = "10 kg, carried by Load.L and Load.R"

    _floor(props)
    sl.camera_and_light(scene, props, (2.4, -2.6, 1.5), (0.0, -0.15, 1.02), lens=36)
    sl.render_defaults(scene, frame_end=BOX_KEYS["end"])
    # Balance: the centre of mass over the feet, solved before the reach goals.
    sl.set_addon_settings(scene, arm, time_scale=BOX_TIME_SCALE, com_task=True, com_priority=0)
    return scene


# --------------------------------------------------------------------------- overhead_hold


def build_overhead_hold():
    """Arms raised overhead, a drill in the right hand: a ceiling job, minutes in seconds."""
    scene = sl.reset_file()
    col = sl.new_collection(scene, "Character")
    props = sl.new_collection(scene, "Props")
    arm = _humanoid(scene, col, "Humanoid")
    pbs = arm.pose.bones

    # Hands up and forward at the ceiling board: upper arms well raised but not vertical, so
    # the shoulder flexors carry the arms and the drill (a vertical arm would rest on bone).
    targets = {"L": (0.16, -0.44, 1.80), "R": (-0.16, -0.46, 1.82)}
    for s, top in targets.items():
        rest = arm.matrix_world @ arm.data.bones["DEF-hand." + s].tail_local
        goal = sl.empty(f"Goal.hand.{s}", props, tuple(rest), size=0.04)
        sl.ik(pbs["DEF-hand." + s], goal, chain_count=3, name="Reach")
        sl.key_locations(goal, [(1, tuple(rest)), (8, tuple(rest)), (40, top), (240, top)])

    steel = sl.material("Tool", (0.85, 0.45, 0.05), roughness=0.35)
    tail_r = arm.matrix_world @ arm.data.bones["DEF-hand.R"].tail_local
    drill = sl.mesh_object("Drill", sl.box_mesh("Drill", (0.07, 0.22, 0.10)), props, mat=steel)
    sl.parent_to_bone(drill, arm, "DEF-hand.R", Matrix.Translation(tail_r))
    drill[sl.LOAD_PROP] = 2.5  # a cordless hammer drill
    board = sl.mesh_object(
        "CeilingBoard",
        sl.box_mesh("CeilingBoard", (1.2, 1.0, 0.02)),
        props,
        (0, -0.45, 1.99),
        sl.material("Plaster", (0.80, 0.80, 0.78)),
    )
    board.hide_select = True

    _floor(props)
    sl.camera_and_light(scene, props, (2.9, -3.3, 1.45), (0.0, -0.2, 1.05), lens=32)
    sl.render_defaults(scene, frame_end=240)
    sl.set_addon_settings(scene, arm, time_scale=60.0, com_task=True, com_priority=0)
    return scene


SCENES = {
    "arm_lift": build_arm_lift,
    "box_lift": build_box_lift,
    "overhead_hold": build_overhead_hold,
}


def main(argv):
    ap = argparse.ArgumentParser(prog="make_scenes.py")
    ap.add_argument("--only", choices=sorted(SCENES), action="append")
    ap.add_argument("--out", default=HERE, help="folder for the .blend files")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    for name in args.only or list(SCENES):
        SCENES[name]()
        path = os.path.join(args.out, name + ".blend")
        sl.save(path)
        print(f"make_scenes: wrote {path}")


if __name__ == "__main__":
    main(sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else [])
