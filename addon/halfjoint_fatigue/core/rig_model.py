"""What the add-on knows about a rig, in model units (bpy-free).

``rig_mapping`` fills it from an armature; ``simulation_builder`` turns it into native
objects; the bake and the reports read its labels. Positions are in the armature's rest
space scaled to metres (Blender units x object scale x scene unit scale).
"""

from dataclasses import dataclass, field


@dataclass
class ModelBone:
    name: str
    parent: int
    head: tuple
    tail: tuple
    rotation_mode: str  # Blender's: "XYZ".."ZYX", "QUATERNION", "AXIS_ANGLE"
    axis_labels: list  # local axis letters of the dofs, outermost first: ["Z", "X"]
    axes: list  # the same axes as unit vectors, armature rest space
    limits: list  # [(min, max)] radians per dof
    mass: float = 0.0
    com: float = 0.5
    com_point: tuple | None = None  # rest point (model units) replacing com when set
    segment: str | None = None
    role: str = "unmapped"
    joint: str | None = None
    actions: list = field(default_factory=list)  # per dof: (action d+, action d-)
    mass_note: str = ""
    part: str | None = None  # body part (core/body_map.py PARTS), None: not the body
    side: str | None = None  # "L", "R", None (from geometry)
    action_notes: list = field(default_factory=list)  # why a dof is passive or uncertain
    # Anatomical ball joint: its joint coordinate system in the bone's rest frame
    # (core/anatomical_rotation.py); None: the dofs are the bone's own rotation channels.
    dof_frame: object | None = None  # core.anatomical_rotation.DofFrame
    # A shoulder's muscle-torque frame (docs/MODEL.md 1.1): (neutral direction, three axes),
    # armature rest space; None: the dofs' torques are about their own axes.
    torque_frame: tuple | None = None


@dataclass
class LoadSpec:
    name: str  # the load object's name
    bone: int
    rest_point: tuple
    mass_kg: float


@dataclass
class TaskSpec:
    name: str
    bone: int
    rest_point: tuple
    priority: int
    weight: float
    target_object: str
    target_bone: str = ""  # subtarget (a bone of target_object) or ""
    source: str = "goal"  # "ik" (the rig's IK constraint) or "goal" (add-on goal empty)
    constraint: str = ""  # the IK constraint's name when source == "ik"
    kind: str = "position"  # "position" or "com" (centre of mass over the supports)
    chain_count: int = 0  # IK constraint's chain length (0: to the root)
    chain: list = field(default_factory=list)  # model bone indices the IK chain moves


@dataclass
class RigModel:
    armature: str
    scale: float  # metres per armature-space unit
    bones: list
    loads: list = field(default_factory=list)
    supports: list = field(default_factory=list)  # [(bone, rest_point)]
    tasks: list = field(default_factory=list)
    unmapped: list = field(default_factory=list)
    missing_segments: list = field(default_factory=list)
    body_mass: float = 0.0
    strength_notes: list = field(default_factory=list)  # assignments left generic, and why
    humanoid: bool = False  # the body map found a pelvis, a chest and limbs by structure
    body_notes: list = field(default_factory=list)  # what the body map was unsure of, and why
    body_up: tuple = (0.0, 0.0, 1.0)  # body frame in armature rest space (unit vectors)
    body_forward: tuple = (0.0, -1.0, 0.0)
    body_left: tuple = (1.0, 0.0, 0.0)

    @property
    def dof_bone(self) -> list:
        return [i for i, b in enumerate(self.bones) for _ in b.axis_labels]

    @property
    def dof_labels(self) -> list:
        """(bone name, axis letter) per dof, model order."""
        return [(b.name, a) for b in self.bones for a in b.axis_labels]

    @property
    def n_dofs(self) -> int:
        return sum(len(b.axis_labels) for b in self.bones)

    def half_joint_labels(self) -> list:
        """(bone, axis, side) per half-joint: h = 2d is d+, 2d+1 is d-."""
        return [(b, a, s) for b, a in self.dof_labels for s in ("+", "-")]

    def chain_dofs(self, task) -> list:
        """Model dofs of the bones in ``task.chain`` (all dofs when the chain is empty)."""
        if not task.chain:
            return list(range(self.n_dofs))
        bones = set(task.chain)
        return [d for d, b in enumerate(self.dof_bone) if b in bones]

    @property
    def total_mass(self) -> float:
        return sum(b.mass for b in self.bones)
