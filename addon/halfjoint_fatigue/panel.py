"""The sidebar (N-panel) tab "Fatigue": rig status, settings, bake/export, a live readout.

Panels only read: the rig model, the last evaluated frame and the status come from the
session (session.py) through the adapters below; settings are ``scene.halfjoint`` (model,
owned by the add-on's properties) and ``scene.halfjoint_overlay`` (drawing, overlay_props).
The tab subscribes to the session, so a result published without a frame change (the
Evaluate button, a setting) shows at once.
"""

import bpy

from . import native, overlay, overlay_props, session

CATEGORY = "Fatigue"
BAR_CELLS = 20  # text bar resolution on Blender < 4.0 (no layout.progress)

# Operators drawn when registered: (idname, label); a missing one is simply left out.
BAKE_OPERATORS = (
    ("halfjoint.evaluate", None),
    ("halfjoint.bake", None),
    ("halfjoint.invalidate", None),
    ("halfjoint.use_original_action", None),
)
EXPORT_OPERATORS = (
    ("halfjoint.export_report", None),
    ("halfjoint.make_render_arcs", None),
    ("halfjoint.remove_render_arcs", None),
)


# --------------------------------------------------------------------------- adapters
def armature_of(context):
    from . import evaluation

    try:
        return evaluation.armature_of(context.scene)
    except Exception:  # noqa: BLE001 - a panel draws whatever happens
        return None


def rig_model_of(obj):
    """The add-on's RigModel of ``obj`` (from its evaluator), or None before evaluation."""
    ev = session.get().evaluator(obj.name) if obj is not None else None
    return ev.rig if ev is not None else None


def result_of(obj):
    """The last evaluated frame of ``obj``, or None."""
    return session.get().result(obj.name) if obj is not None else None


# --------------------------------------------------------------------------- helpers
def operator_registered(idname: str) -> bool:
    module, _, name = idname.partition(".")
    return hasattr(bpy.types, f"{module.upper()}_OT_{name}")


def draw_operators(layout, ops) -> None:
    for idname, label in ops:
        if operator_registered(idname):
            if label:
                layout.operator(idname, text=label)
            else:
                layout.operator(idname)


def fatigue_bar(layout, fatigue: float, text: str) -> None:
    """A bar for a value in [0, 1]: layout.progress on 4.0+, a text bar before."""
    f = min(max(float(fatigue), 0.0), 1.0)
    if hasattr(layout, "progress"):
        layout.progress(factor=f, type="BAR", text=text)
        return
    filled = int(round(f * BAR_CELLS))
    layout.label(text="\u2588" * filled + "\u2591" * (BAR_CELLS - filled) + "  " + text)


def _fmt(value, unit="", digits=2) -> str:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return "-"
    if v != v:  # NaN
        return "-"
    return f"{v:.{digits}f}{unit}"


def _fmt_time(seconds) -> str:
    try:
        s = float(seconds)
    except (TypeError, ValueError):
        return "-"
    if s >= 120.0:
        return f"{s / 60.0:.1f} min"
    return f"{s:.1f} s"


# --------------------------------------------------------------------------- panels
class _FatigueTab:
    """Where every panel of the tab lives: the 3D view's sidebar, tab "Fatigue"."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = CATEGORY


class HALFJOINT_PT_fatigue(_FatigueTab, bpy.types.Panel):
    bl_label = "Rig Status"
    bl_idname = "HALFJOINT_PT_fatigue"

    def draw(self, context):
        layout = self.layout
        hj = native.load()
        row = layout.row()
        if hj is None:
            col = layout.column()
            col.alert = True
            col.label(text="Compiled module missing", icon="ERROR")
            for line in _wrap(native.error, 40):
                col.label(text=line)
        else:
            row.label(text=f"Module {native.version()} loaded", icon="CHECKMARK")
        s = getattr(context.scene, "halfjoint", None)
        if s is not None:
            layout.prop(s, "armature")
            layout.prop(s, "live")
        obj = armature_of(context)
        rig = rig_model_of(obj)
        col = layout.column(align=True)
        if obj is None:
            col.label(text="No armature", icon="INFO")
        elif rig is None:
            col.label(text=f"{obj.name}: not evaluated yet", icon="INFO")
        else:
            n_dofs = sum(len(b.axis_labels) for b in rig.bones)
            col.label(
                text=f"Bones mapped: {len(rig.bones)} ({n_dofs} dofs, {2 * n_dofs} half-joints)"
            )
            if rig.unmapped:
                sub = col.column(align=True)
                sub.alert = True
                sub.label(text=f"Unmapped bones: {len(rig.unmapped)}", icon="ERROR")
                for name in rig.unmapped[:6]:
                    sub.label(text=f"  {name}")
                if len(rig.unmapped) > 6:
                    sub.label(text=f"  ... and {len(rig.unmapped) - 6} more")
            assumed = [
                (b.name, a)
                for b in rig.bones
                for a, acts in zip(b.axis_labels, b.actions, strict=False)
                if "generic" in acts
            ]
            if assumed:
                col.label(
                    text=f"Assumed strengths: {len(assumed)} dofs use the generic profile",
                    icon="QUESTION",
                )
            col.label(text="X+ taken as flexion (bone roll)", icon="INFO")
            for note in rig.strength_notes:
                sub = col.column(align=True)
                for i, line in enumerate(_wrap(note, 40)):
                    sub.label(text=line, icon="ERROR" if i == 0 else "BLANK1")
        res = result_of(obj)
        if res is not None:
            stale = res.frame != context.scene.frame_current
            layout.label(
                text=f"Showing frame {res.frame}" + (" (not the current frame)" if stale else ""),
                icon="TIME",
            )
        status = session.get().status
        if status.error:
            layout.label(text=status.error, icon="ERROR")
        if overlay.last_error():
            layout.label(text=f"Overlay: {overlay.last_error()}", icon="ERROR")


class HALFJOINT_PT_fatigue_settings(_FatigueTab, bpy.types.Panel):
    bl_label = "Model Settings"
    bl_idname = "HALFJOINT_PT_fatigue_settings"
    bl_parent_id = "HALFJOINT_PT_fatigue"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        s = getattr(context.scene, "halfjoint", None)
        if s is None:
            return
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        for name in (
            "body_mass",
            "sex",
            "percentile",
            "strength_multiplier",
            "time_scale",
            "factors",
            "integrator",
            "support_split",
            "shoulder_torques",
            "w_rest",
            "w_load",
            "guards",
            "f_guard",
            "beta",
            "comfort",
            "comfort_k",
            "v_max",
            "com_task",
            "com_priority",
        ):
            if hasattr(s, name):
                layout.prop(s, name)


class HALFJOINT_PT_fatigue_bake(_FatigueTab, bpy.types.Panel):
    bl_label = "Bake and Export"
    bl_idname = "HALFJOINT_PT_fatigue_bake"
    bl_parent_id = "HALFJOINT_PT_fatigue"

    def draw(self, context):
        layout = self.layout
        s = getattr(context.scene, "halfjoint", None)
        col = layout.column(align=True)
        draw_operators(col, BAKE_OPERATORS)
        if s is not None:
            sub = layout.column(align=True)
            for name in ("bake_pose", "bake_torque", "bake_strength", "bake_normalized_torque"):
                if hasattr(s, name):
                    sub.prop(s, name)
        col = layout.column(align=True)
        draw_operators(col, EXPORT_OPERATORS)


class HALFJOINT_PT_fatigue_bone(_FatigueTab, bpy.types.Panel):
    bl_label = "Active Bone"
    bl_idname = "HALFJOINT_PT_fatigue_bone"
    bl_parent_id = "HALFJOINT_PT_fatigue"

    def draw(self, context):
        layout = self.layout
        obj = armature_of(context)
        res = result_of(obj)
        bone = _active_bone_name(context, obj)
        if bone is None:
            layout.label(text="Select a bone")
            return
        if res is None:
            layout.label(text=bone, icon="BONE_DATA")
            _draw_bone_settings(layout, obj, bone)
            layout.label(text="No evaluated frame: Evaluate or turn on Live")
            return
        dofs = [d for d, n in enumerate(res.dof_bone_names) if n == bone]
        layout.label(text=bone, icon="BONE_DATA")
        _draw_bone_settings(layout, obj, bone)
        if not dofs:
            layout.label(text="Not modelled (no unlocked rotation)")
            return
        for d in dofs:
            axis = res.dof_axis_labels[d] if d < len(res.dof_axis_labels) else str(d)
            for h, side in ((2 * d, "+"), (2 * d + 1, "-")):
                _draw_half_joint(layout, res, h, f"{axis}{side}")


def _draw_bone_settings(layout, obj, bone):
    """The bone's own settings (pose_bone.halfjoint) and what the mapping made of it."""
    pb = obj.pose.bones.get(bone)
    if pb is None:
        return
    box = layout.box()
    rig = rig_model_of(obj)
    mb = next((b for b in rig.bones if b.name == bone), None) if rig is not None else None
    if mb is not None:
        col = box.column(align=True)
        col.label(text=f"Segment: {mb.segment or 'unmapped'} ({mb.role})")
        where = "(off the bone's line)" if mb.com_point is not None else "of the bone"
        col.label(text=f"Mass {mb.mass:.2f} kg, CoM at {mb.com:.2f} {where}")
        for axis, (plus, minus) in zip(mb.axis_labels, mb.actions, strict=False):
            col.label(text=f"{axis}+ {plus}   {axis}- {minus}")
    props = pb.halfjoint
    col = box.column(align=True)
    col.prop(props, "enabled")
    col.prop(props, "support")
    row = col.row(align=True)
    row.prop(props, "mass_override")
    sub = row.row(align=True)
    sub.active = props.mass_override
    sub.prop(props, "mass", text="")
    sub = col.column(align=True)
    sub.active = props.mass_override
    sub.prop(props, "com")
    col.prop(props, "strength_actions", text="Strength")


def _active_bone_name(context, obj):
    if obj is None:
        return None
    pb = context.active_pose_bone
    if pb is not None and pb.id_data == obj:
        return pb.name
    active = obj.data.bones.active
    return active.name if active is not None else None


def _value(res, key, h):
    try:
        return getattr(res, key)[h]
    except (AttributeError, IndexError, KeyError, TypeError):
        return None


def _draw_half_joint(layout, res, h, label):
    box = layout.box()
    f = _value(res, "fatigue", h)
    flags = []
    if _value(res, "overloaded", h):
        flags.append("OVERLOADED")
    if _value(res, "exhausted", h):
        flags.append("EXHAUSTED")
    head = box.row()
    head.alert = bool(flags)
    head.label(text=f"{label}  " + " ".join(flags))
    fatigue_bar(box, f if f is not None else 0.0, f"fatigue {_fmt(f, digits=3)}")
    grid = box.grid_flow(row_major=True, columns=2, even_columns=True, align=True)
    grid.label(text=f"torque {_fmt(_value(res, 'torque', h), ' N m', 1)}")
    grid.label(text=f"strength {_fmt(_value(res, 'strength', h), ' N m', 1)}")
    grid.label(text=f"T {_fmt(_value(res, 'normalized_torque', h), digits=3)}")
    grid.label(text=f"mht {_fmt_time(_value(res, 'mht', h))}")


class HALFJOINT_PT_fatigue_object(_FatigueTab, bpy.types.Panel):
    """Load, external force and goal settings of the active (non-armature) object."""

    bl_label = "Active Object"
    bl_idname = "HALFJOINT_PT_fatigue_object"
    bl_parent_id = "HALFJOINT_PT_fatigue"

    @classmethod
    def poll(cls, context):
        ob = context.active_object
        return ob is not None and ob.type != "ARMATURE" and hasattr(ob, "halfjoint")

    def draw(self, context):
        layout = self.layout
        ob = context.active_object
        arm = armature_of(context)
        on_bone = arm is not None and ob.parent is arm and ob.parent_type == "BONE"
        if on_bone:
            layout.label(text=f"{ob.name} on bone {ob.parent_bone}", icon="BONE_DATA")
        else:
            for i, line in enumerate(
                _wrap("A load or force acts once the object is parented to a bone", 40)
            ):
                layout.label(text=line, icon="INFO" if i == 0 else "BLANK1")
        props = ob.halfjoint
        col = layout.column(align=True)
        col.active = on_bone
        col.prop(props, "load_kg")
        col.prop(props, "force_n")
        sub = col.column(align=True)
        sub.active = props.force_n != 0.0
        sub.prop(props, "force_direction", text="")
        for key, unit in (("halfjoint_load_kg", "kg"), ("halfjoint_force_n", "N")):
            if key in ob.keys():
                col.label(text=f"Custom property {key} = {ob[key]} {unit}", icon="PROPERTIES")
        col = layout.column(align=True)
        if arm is not None:
            col.prop_search(props, "goal_bone", arm.data, "bones")
        else:
            col.prop(props, "goal_bone")
        sub = col.column(align=True)
        sub.active = bool(props.goal_bone)
        sub.prop(props, "goal_priority")
        sub.prop(props, "goal_weight")
        sub.prop(props, "goal_chain_count")


class HALFJOINT_PT_fatigue_overlay(_FatigueTab, bpy.types.Panel):
    bl_label = "Viewport Overlay"
    bl_idname = "HALFJOINT_PT_fatigue_overlay"
    bl_parent_id = "HALFJOINT_PT_fatigue"

    def draw_header(self, context):
        settings = overlay_props.settings(context.scene)
        if settings is not None:
            self.layout.prop(settings, "show_overlay", text="")

    def draw(self, context):
        settings = overlay_props.settings(context.scene)
        if settings is None:
            self.layout.label(text="Overlay not registered")
            return
        overlay.draw_settings(self.layout, settings)


def _wrap(text: str, width: int) -> list:
    words, lines, line = text.split(), [], ""
    for w in words:
        if line and len(line) + 1 + len(w) > width:
            lines.append(line)
            line = w
        else:
            line = f"{line} {w}" if line else w
    if line:
        lines.append(line)
    return lines


CLASSES = (
    HALFJOINT_PT_fatigue,
    HALFJOINT_PT_fatigue_settings,
    HALFJOINT_PT_fatigue_bake,
    HALFJOINT_PT_fatigue_bone,
    HALFJOINT_PT_fatigue_object,
    HALFJOINT_PT_fatigue_overlay,
)


def _on_session_event(kind, name) -> None:
    """Redraw the sidebars: a result, the status or the rig model changed."""
    wm = getattr(bpy.context, "window_manager", None)
    for window in wm.windows if wm is not None else ():
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                for region in area.regions:
                    if region.type == "UI":
                        region.tag_redraw()


def subscribe() -> None:
    session.get().subscribe(_on_session_event)


def unsubscribe() -> None:
    session.get().unsubscribe(_on_session_event)
