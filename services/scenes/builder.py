"""Turn a :class:`~schemas.SceneConfig` into a MuJoCo model through ``mujoco.MjSpec``.

The builder is generic: everything comes from the scene, nothing from its family. Names in the
model, which the rest of retamp relies on (``rid`` a robot id, ``oid`` an object id):

Robots (Menagerie UR5e, attached with prefix ``"{rid}/"`` at a frame whose world pose is
``robot.base``; the Menagerie ``base`` body keeps its own quat 0 0 0 -1 inside that frame)
    - joints ``"{rid}/shoulder_pan_joint"`` … ``"{rid}/wrist_3_joint"`` (:func:`arm_joints`), qpos
      starting at ``robot.start_q``;
    - position actuators ``"{rid}/shoulder_pan"`` … ``"{rid}/wrist_3"`` (:func:`arm_actuators`), ctrl
      starting at ``robot.start_q``; every robot body has ``gravcomp=1`` (as the UR controller does),
      so the servos hold a pose exactly;
    - bodies ``"{rid}/base"``, ``"{rid}/shoulder_link"`` … ``"{rid}/wrist_3_link"`` (Menagerie names);
    - sites ``"{rid}/mount"`` (world pose ``robot.base``), ``"{rid}/attachment_site"`` (Menagerie flange)
      and ``"{rid}/ee"``: the flange translated by the tool offset (:data:`TOOL_OFFSET`: vacuum
      0.104 m, gripper 0.169 m) along its own +z, same orientation;
    - body ``"{rid}/tool"`` on ``"{rid}/wrist_3_link"`` in the flange frame, holding the tool:
      ``vacuum``: geoms ``"{rid}/vacuum/shaft"`` and ``"{rid}/vacuum/cup"`` (the cup ends at ``ee``);
      ``gripper``: geom ``"{rid}/coupling"`` (the adapter that puts the 2F-85 ``pinch`` exactly at
      ``ee``) and the Menagerie Robotiq 2F-85 with prefix ``"{rid}/gripper/"`` (site
      ``"{rid}/gripper/pinch"``, pads ``"{rid}/gripper/left_pad1"`` …), its one actuator renamed
      ``"{rid}/fingers"`` (ctrl 0 open … 255 closed, starts open). The fingers close along the x
      axis of the ``ee`` frame (:data:`FINGER_AXIS`).
Objects
    body ``"object/{oid}"`` at ``obj.start`` with free joint ``"object/{oid}/free"`` and one box geom
    ``"object/{oid}"`` (half sizes = ``obj.size / 2``), density :data:`OBJECT_DENSITY`. A held object
    is placed at its start pose as given; welding it to its holder is the simulator's job.
Fixtures
    ``"floor"`` (plane at z = 0, when ``scene.floor``), ``"obstacle/{name}"`` (static boxes, coloured
    by ``kind``), invisible walls ``"wall/x_lo"``, ``"wall/x_hi"``, ``"wall/y_lo"``, ``"wall/y_hi"``,
    ``"wall/ceiling"`` (and ``"wall/bottom"`` without a floor) whose inner faces are the
    ``scene.workspace`` bounds, fully transparent, in geom group :data:`HIDDEN_GROUP`.
Contacts (contype/conaffinity)
    robots, floor, obstacles 1/1; objects 3/3; walls 2/2: walls touch objects only. A robot mounted
    on an obstacle needs no exclusion: its lowest collision geom (the shoulder capsule) is 3 mm above
    the base plane, and the base link has none.
Physics
    timestep :data:`TIMESTEP` (2 ms), implicitfast integrator, elliptic friction cones, impratio 10
    (the 2F-85's own settings, so attaching it raises no conflict), gravity -9.81 m/s² along z.
State
    keyframe ``"start"`` (id 0) holds the start qpos and ctrl; :func:`initial_data` returns it.
    ``build(scene, visual=False)`` leaves out every visual geom, mesh and material (same collision
    geometry, masses and dynamics): use it wherever nothing is rendered.
Rendering
    camera ``"overview"`` framing the workspace, light ``"sun"``.
"""

from __future__ import annotations

import functools
import math

import mujoco
import numpy as np

from retamp.errors import AssetError, InvalidInputError
from schemas import ObjectConfig, Obstacle, RobotConfig, SceneConfig
from services.kinematics import TOOL_OFFSET
from services.scenes import assets

__all__ = [
    "ARM_JOINTS",
    "FINGER_AXIS",
    "START_KEY",
    "TOOL_OFFSET",
    "arm_actuators",
    "arm_joints",
    "build",
    "build_spec",
    "ee_site",
    "finger_actuator",
    "initial_data",
    "object_geom",
    "object_joint",
    "obstacle_geom",
    "pinch_distance",
]

ARM_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
ARM_ACTUATORS = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
FINGER_AXIS = (1.0, 0.0, 0.0)
"""The axis of the ``ee`` frame along which the 2F-85 fingers close (checked by a test)."""
START_KEY = "start"
RESERVED_IDS = frozenset({"object", "obstacle", "wall", "floor"})
"""Robot ids that would clash with the prefixes of other model names."""
TIMESTEP = 0.002
OBJECT_DENSITY = 500.0
"""kg/m³: a filled cardboard box; a 6 cm cube weighs 0.108 kg."""
OBJECT_FRICTION = (0.8, 0.005, 0.0001)
HIDDEN_GROUP = 4
WALL_THICKNESS = 0.1
ROBOT_BITS = (1, 1)
OBJECT_BITS = (3, 3)
WALL_BITS = (2, 2)
OBSTACLE_RGBA: dict[str, tuple[float, float, float, float]] = {
    "table": (0.55, 0.40, 0.26, 1.0),
    "shelf": (0.78, 0.65, 0.47, 1.0),
    "conveyor": (0.20, 0.20, 0.22, 1.0),
    "husky": (0.95, 0.75, 0.10, 1.0),
    "box": (0.60, 0.60, 0.62, 1.0),
}
OBJECT_RGBA: tuple[tuple[float, float, float, float], ...] = (
    (0.85, 0.20, 0.20, 1.0),
    (0.20, 0.45, 0.85, 1.0),
    (0.25, 0.70, 0.30, 1.0),
    (0.95, 0.55, 0.10, 1.0),
    (0.60, 0.30, 0.75, 1.0),
    (0.10, 0.75, 0.75, 1.0),
    (0.90, 0.35, 0.65, 1.0),
    (0.55, 0.55, 0.15, 1.0),
)
_BOX = mujoco.mjtGeom.mjGEOM_BOX
_CYLINDER = mujoco.mjtGeom.mjGEOM_CYLINDER
_VACUUM_SHAFT = (0.025, 0.089)
"""Radius and length (m) of the vacuum tool's shaft; the cup fills the rest up to the offset."""
_VACUUM_CUP_RADIUS = 0.022
_COUPLING_RADIUS = 0.0375


def arm_joints(rid: str) -> tuple[str, ...]:
    return tuple(f"{rid}/{j}" for j in ARM_JOINTS)


def arm_actuators(rid: str) -> tuple[str, ...]:
    return tuple(f"{rid}/{a}" for a in ARM_ACTUATORS)


def ee_site(rid: str) -> str:
    return f"{rid}/ee"


def finger_actuator(rid: str) -> str:
    return f"{rid}/fingers"


def object_geom(oid: str) -> str:
    """Also the name of the object's body."""
    return f"object/{oid}"


def object_joint(oid: str) -> str:
    return f"object/{oid}/free"


def obstacle_geom(name: str) -> str:
    return f"obstacle/{name}"


def build(scene: SceneConfig, *, visual: bool = True) -> mujoco.MjModel:
    """Compile the scene; ``visual=False`` leaves every visual mesh out (collision and dynamics equal)."""
    model = build_spec(scene, visual=visual).compile()
    assert isinstance(model, mujoco.MjModel)
    return model


def build_spec(scene: SceneConfig, visual: bool = True) -> mujoco.MjSpec:
    """The scene as an editable spec (compile it with ``spec.compile()``)."""
    for robot in scene.robots:
        if robot.id in RESERVED_IDS:
            raise InvalidInputError(
                f"robot id {robot.id!r} is reserved for model names; use another (reserved: {sorted(RESERVED_IDS)})"
            )
    spec = mujoco.MjSpec()
    spec.modelname = f"retamp_{scene.family}"
    spec.compiler.degree = False
    _options(spec)
    if visual:
        _visual_assets(spec)
    _fixtures(spec, scene, visual)
    for robot in scene.robots:
        _add_robot(spec, robot, visual)
    for index, obj in enumerate(scene.objects):
        _add_object(spec, obj, index)
        if visual:
            _add_goal_marker(spec, obj, index)
    spec.dedup_assets()
    _start_key(spec, scene)
    return spec


def _add_goal_marker(spec: mujoco.MjSpec, obj: ObjectConfig, index: int) -> None:
    """A translucent copy of the box at its goal, for pictures only: it collides with nothing."""
    rgba = list(OBJECT_RGBA[index % len(OBJECT_RGBA)])
    spec.worldbody.add_geom(
        name=f"goal/{obj.id}",
        type=_BOX,
        size=[s / 2 for s in obj.size],
        pos=list(obj.goal.pos),
        quat=list(obj.goal.quat),
        contype=0,
        conaffinity=0,
        group=2,
        rgba=[*rgba[:3], 0.25],
    )


def initial_data(model: mujoco.MjModel, scene: SceneConfig | None = None) -> mujoco.MjData:
    """Data at the ``start`` keyframe, kinematics computed.

    With ``scene``, its robot start joints and object start poses are written over the keyframe, so a
    model built for one scene serves another with the same robots, tools and objects.
    """
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, START_KEY)
    if key < 0:
        raise InvalidInputError(f"model has no keyframe {START_KEY!r}; build it with services.scenes.builder")
    mujoco.mj_resetDataKeyframe(model, data, key)
    if scene is not None:
        for robot in scene.robots:
            for joint, actuator, q in zip(arm_joints(robot.id), arm_actuators(robot.id), robot.start_q, strict=True):
                data.qpos[model.jnt_qposadr[_id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)]] = q
                data.ctrl[_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, actuator)] = q
        for obj in scene.objects:
            adr = model.jnt_qposadr[_id(model, mujoco.mjtObj.mjOBJ_JOINT, object_joint(obj.id))]
            data.qpos[adr : adr + 7] = (*obj.start.pos, *obj.start.quat)
    mujoco.mj_forward(model, data)
    return data


def _id(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(model, kind, name)
    if i < 0:
        raise InvalidInputError(f"model has no {kind.name.removeprefix('mjOBJ_').lower()} {name!r}")
    return int(i)


def _options(spec: mujoco.MjSpec) -> None:
    # The same integrator, cone and impratio as the Menagerie files, so attaching them raises no conflict.
    spec.option.timestep = TIMESTEP
    spec.option.gravity = [0.0, 0.0, -9.81]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    spec.visual.headlight.ambient = [0.3, 0.3, 0.3]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    spec.visual.map.shadowclip = 3.0  # the default 1.0 gives shadow acne over a workspace of a few metres


def _visual_assets(spec: mujoco.MjSpec) -> None:
    spec.add_texture(
        name="skybox",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.75, 0.85, 0.95],
        rgb2=[0.25, 0.3, 0.4],
        width=256,
        height=256,
    )
    spec.add_texture(
        name="groundplane",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.82, 0.82, 0.80],
        rgb2=[0.72, 0.72, 0.70],
        width=300,
        height=300,
    )
    textures = [""] * int(mujoco.mjtTextureRole.mjNTEXROLE)
    textures[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = "groundplane"
    spec.add_material(name="groundplane", textures=textures, texuniform=True, texrepeat=[4, 4], reflectance=0.1)


def _fixtures(spec: mujoco.MjSpec, scene: SceneConfig, visual: bool) -> None:
    world = spec.worldbody
    if scene.floor:
        world.add_geom(
            name="floor",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[0.0, 0.0, 0.05],
            contype=ROBOT_BITS[0],
            conaffinity=ROBOT_BITS[1],
            material="groundplane" if visual else None,
            rgba=[0.8, 0.8, 0.78, 1.0],
        )
    for obstacle in scene.obstacles:
        _add_obstacle(spec, obstacle)
    _walls(spec, scene)
    lo, hi = np.array(scene.workspace.lo), np.array(scene.workspace.hi)
    center = (lo + hi) / 2
    world.add_light(
        name="sun",
        pos=[center[0], center[1], hi[2] + 2.0],
        dir=[0.2, 0.3, -1.0],
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        castshadow=True,
        diffuse=[0.6, 0.6, 0.6],
        specular=[0.2, 0.2, 0.2],
    )
    _overview_camera(spec, *_view_bounds(scene))


def _view_bounds(scene: SceneConfig) -> tuple[np.ndarray, np.ndarray]:
    """What a picture of the scene must show: the workspace, every arm standing upright, every obstacle."""
    pts = [np.array(scene.workspace.lo), np.array(scene.workspace.hi)]
    below = np.array([ARM_VIEW_RADIUS, ARM_VIEW_RADIUS, 0.0])
    above = np.array([ARM_VIEW_RADIUS, ARM_VIEW_RADIUS, ARM_VIEW_HEIGHT])
    for r in scene.robots:
        base = np.array(r.base.pos)
        pts += [base - below, base + above]
    for o in scene.obstacles:
        c, h = np.array(o.pose.pos), np.array(o.size) / 2
        pts += [c - h, c + h]
    stacked = np.array(pts)
    lo, hi = stacked.min(axis=0), stacked.max(axis=0)
    lo[2] = max(lo[2], 0.0)
    return lo, hi


def _add_obstacle(spec: mujoco.MjSpec, obstacle: Obstacle) -> None:
    spec.worldbody.add_geom(
        name=obstacle_geom(obstacle.name),
        type=_BOX,
        size=[s / 2 for s in obstacle.size],
        pos=list(obstacle.pose.pos),
        quat=list(obstacle.pose.quat),
        contype=ROBOT_BITS[0],
        conaffinity=ROBOT_BITS[1],
        rgba=list(OBSTACLE_RGBA.get(obstacle.kind, OBSTACLE_RGBA["box"])),
    )


def _walls(spec: mujoco.MjSpec, scene: SceneConfig) -> None:
    lo, hi = np.array(scene.workspace.lo), np.array(scene.workspace.hi)
    center, half = (lo + hi) / 2, (hi - lo) / 2
    t = WALL_THICKNESS / 2
    boxes: dict[str, tuple[list[float], list[float]]] = {}
    for axis, label in ((0, "x"), (1, "y")):
        size = [half[0] + 2 * t, half[1] + 2 * t, half[2] + 2 * t]
        size[axis] = t
        for side, bound, sign in (("lo", lo, -1.0), ("hi", hi, 1.0)):
            pos = center.tolist()
            pos[axis] = float(bound[axis]) + sign * t
            boxes[f"{label}_{side}"] = (pos, size)
    lid = [half[0] + 2 * t, half[1] + 2 * t, t]
    boxes["ceiling"] = ([center[0], center[1], hi[2] + t], lid)
    if not scene.floor:
        boxes["bottom"] = ([center[0], center[1], lo[2] - t], lid)
    for name, (pos, size) in boxes.items():
        spec.worldbody.add_geom(
            name=f"wall/{name}",
            type=_BOX,
            size=size,
            pos=pos,
            contype=WALL_BITS[0],
            conaffinity=WALL_BITS[1],
            group=HIDDEN_GROUP,
            rgba=[1.0, 1.0, 1.0, 0.0],
            castshadow=False,
        )


ARM_VIEW_RADIUS = 0.5
"""Half width (m) around an arm's base that a rendering keeps in view."""
ARM_VIEW_HEIGHT = 1.0
"""Height (m) above an arm's base that a rendering keeps in view."""


def _overview_camera(spec: mujoco.MjSpec, lo: np.ndarray, hi: np.ndarray) -> None:
    """A camera looking down at the workspace from the front-right, far enough to see all of it."""
    target = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2] + min(hi[2] - lo[2], 1.4) * 0.35])
    extent = np.array([hi[0] - lo[0], hi[1] - lo[1], min(hi[2] - lo[2], 1.4)])
    radius = 0.5 * float(np.linalg.norm(extent))
    fovy = 45.0
    distance = 0.8 * radius / math.tan(math.radians(fovy) / 2)
    azimuth, elevation = math.radians(-55.0), math.radians(35.0)
    back = np.array(
        [math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth), math.sin(elevation)]
    )
    x_axis = np.cross([0.0, 0.0, 1.0], back)
    x_axis /= np.linalg.norm(x_axis)
    y_axis = np.cross(back, x_axis)
    spec.worldbody.add_camera(
        name="overview", pos=(target + distance * back).tolist(), xyaxes=[*x_axis, *y_axis], fovy=fovy
    )
    spec.stat.center = target.tolist()
    spec.stat.extent = radius


def _add_robot(spec: mujoco.MjSpec, robot: RobotConfig, visual: bool) -> None:
    rid = robot.id
    base = robot.base
    spec.worldbody.add_site(name=f"{rid}/mount", pos=list(base.pos), quat=list(base.quat), group=HIDDEN_GROUP)
    frame = spec.worldbody.add_frame(pos=list(base.pos), quat=list(base.quat))
    spec.attach(assets.ur5e_spec(visual=visual), prefix=f"{rid}/", frame=frame)
    flange = spec.site(f"{rid}/attachment_site")
    tool = spec.body(f"{rid}/wrist_3_link").add_body(
        name=f"{rid}/tool", pos=flange.pos.tolist(), quat=flange.quat.tolist()
    )
    offset = TOOL_OFFSET[robot.end_effector]
    tool.add_site(name=ee_site(rid), pos=[0.0, 0.0, offset], group=HIDDEN_GROUP)
    if robot.end_effector == "vacuum":
        _vacuum(tool, rid, offset)
    else:
        _gripper(spec, tool, rid, offset, visual)
    for body in spec.body(f"{rid}/base").find_all(mujoco.mjtObj.mjOBJ_BODY):
        body.gravcomp = 1.0  # the UR controller compensates gravity: the servos hold start_q exactly


def _vacuum(tool: mujoco.MjsBody, rid: str, offset: float) -> None:
    radius, length = _VACUUM_SHAFT
    common = {"type": _CYLINDER, "contype": ROBOT_BITS[0], "conaffinity": ROBOT_BITS[1]}
    tool.add_geom(
        name=f"{rid}/vacuum/shaft",
        size=[radius, length / 2, 0.0],
        pos=[0.0, 0.0, length / 2],
        mass=0.25,
        rgba=[0.25, 0.25, 0.27, 1.0],
        **common,
    )
    cup = offset - length
    tool.add_geom(
        name=f"{rid}/vacuum/cup",
        size=[_VACUUM_CUP_RADIUS, cup / 2, 0.0],
        pos=[0.0, 0.0, length + cup / 2],
        mass=0.03,
        rgba=[0.08, 0.08, 0.08, 1.0],
        **common,
    )


def _gripper(spec: mujoco.MjSpec, tool: mujoco.MjsBody, rid: str, offset: float, visual: bool) -> None:
    adapter = offset - pinch_distance()
    tool.add_geom(
        name=f"{rid}/coupling",
        type=_CYLINDER,
        size=[_COUPLING_RADIUS, adapter / 2, 0.0],
        pos=[0.0, 0.0, adapter / 2],
        mass=0.05,
        contype=ROBOT_BITS[0],
        conaffinity=ROBOT_BITS[1],
        rgba=[0.15, 0.15, 0.15, 1.0],
    )
    frame = tool.add_frame(pos=[0.0, 0.0, adapter])
    spec.attach(assets.robotiq_2f85_spec(visual=visual), prefix=f"{rid}/gripper/", frame=frame)
    spec.actuator(f"{rid}/gripper/fingers_actuator").name = finger_actuator(rid)


@functools.cache
def pinch_distance() -> float:
    """Distance (m) from the 2F-85 mount to its ``pinch`` site, along the mount's z, from the model."""
    model = assets.robotiq_2f85_spec(visual=False).compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    x, y, z = data.site("pinch").xpos
    if abs(x) > 1e-9 or abs(y) > 1e-9:
        raise AssetError(f"2F-85 pinch site is off the mount axis at {(x, y, z)}; the adapter assumes it is on it")
    return float(z)


def _add_object(spec: mujoco.MjSpec, obj: ObjectConfig, index: int) -> None:
    body = spec.worldbody.add_body(name=object_geom(obj.id), pos=list(obj.start.pos), quat=list(obj.start.quat))
    body.add_freejoint(name=object_joint(obj.id))
    body.add_geom(
        name=object_geom(obj.id),
        type=_BOX,
        size=[s / 2 for s in obj.size],
        density=OBJECT_DENSITY,
        friction=list(OBJECT_FRICTION),
        contype=OBJECT_BITS[0],
        conaffinity=OBJECT_BITS[1],
        rgba=list(OBJECT_RGBA[index % len(OBJECT_RGBA)]),
    )


def _start_key(spec: mujoco.MjSpec, scene: SceneConfig) -> None:
    """Keyframe ``start``: qpos and ctrl laid out in the compiled order (that of ``spec.joints``/``actuators``)."""
    qpos_of: dict[str, list[float]] = {}
    ctrl_of: dict[str, float] = {}
    for robot in scene.robots:
        for joint, actuator, q in zip(arm_joints(robot.id), arm_actuators(robot.id), robot.start_q, strict=True):
            qpos_of[joint] = [q]
            ctrl_of[actuator] = q
    for obj in scene.objects:
        qpos_of[object_joint(obj.id)] = [*obj.start.pos, *obj.start.quat]
    qpos: list[float] = []
    for joint in spec.joints:
        if joint.name in qpos_of:
            qpos.extend(qpos_of[joint.name])
        elif joint.type in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            qpos.append(float(joint.ref))
        else:
            raise InvalidInputError(f"joint {joint.name!r} of type {joint.type} has no start value")
    ctrl = [ctrl_of.get(a.name, 0.0) for a in spec.actuators]
    spec.add_key(name=START_KEY, qpos=qpos, ctrl=ctrl)
