"""The network input of a task sequence: one row per task (thesis eq. 3.2, eq. 3.3 for the unified model).

Row of a task, in this column order (``N_f`` = 56; the unified model inserts the family after the object,
``N_f*`` = 60):

==========  =====  =========================================================================
columns     width  meaning
==========  =====  =========================================================================
type        1      τ: 0 for ``pick``, 1 for ``handover``
r1_0..5     6      R₁: one-hot index of the first robot in the scene's robot list
r2_0..5     6      R₂: one-hot index of the second robot; all zero for a ``pick``
o_0..7      8      o: one-hot index of the object in the scene's object list
fam_*       4      γ (unified only): one-hot family in :data:`schemas.FAMILIES` order
b1_x,y,z    3      b₁: base position of R₁ (m, world frame)
b2_x,y,z    3      b₂: base position of R₂; zero for a ``pick``
q1_0..5     6      θ₁: joint angles of R₁ at the start of the configuration (rad)
q2_0..5     6      θ₂: joint angles of R₂; zero for a ``pick``
ps_*        7      p_o^initial: object start pose, x, y, z, qw, qx, qy, qz
pg_*        7      p_o^goal: object goal pose, same layout
a_x,y,z     3      a_o: box size (m)
==========  =====  =========================================================================

Both are followed by the :data:`~services.learning.derived.DERIVED_COLUMNS` (11, documented there:
per-robot loads and tool travel base → object → goal), unless ``derived=False`` (the thesis' features
alone), with ``joint=True`` by the :data:`~services.learning.joint_replay.JOINT_COLUMNS` (2: the task
planner's own timing of the sequence with straight joint moves), and with ``waits=True`` by the
:data:`~services.learning.joint_replay.WAIT_COLUMNS` (2: the same with the motions checked and waiting for
the way to clear). Each kind extends the one before it, so a
model's width says which it was trained on, and every kind loads and ranks.

Ids are one-hot (an index fed as a number would imply an order between robots that does not exist).
Rows follow the sequence order and are padded with zeros to :data:`MAX_TASKS` rows; ``padding`` is True on
padded rows (PyTorch's ``src_key_padding_mask`` convention).
"""

from __future__ import annotations

from collections.abc import Iterable
from collections.abc import Set as AbstractSet
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from retamp.errors import InvalidInputError
from schemas import FAMILIES, MAX_OBJECTS, MAX_ROBOTS, SceneConfig, Sequence, Task
from services.learning.derived import DERIVED_COLUMNS, derived
from services.learning.joint_replay import JOINT_COLUMNS, WAIT_COLUMNS, joint_columns

MAX_TASKS = 8
"""Rows of the input matrix S (thesis: 8)."""


def _names(prefix: str, n: int) -> list[str]:
    return [f"{prefix}_{i}" for i in range(n)]


_POSE = ("x", "y", "z", "qw", "qx", "qy", "qz")
_HEAD = ["type", *_names("r1", MAX_ROBOTS), *_names("r2", MAX_ROBOTS), *_names("o", MAX_OBJECTS)]
_FAMILY = [f"fam_{f}" for f in FAMILIES]
_BODY = [
    "b1_x", "b1_y", "b1_z", "b2_x", "b2_y", "b2_z",
    *_names("q1", 6), *_names("q2", 6),
    *(f"ps_{c}" for c in _POSE), *(f"pg_{c}" for c in _POSE),
    "a_x", "a_y", "a_z",
]
SCENE_COLUMNS: tuple[str, ...] = (*_HEAD, *_BODY)
"""Columns of eq. 3.2 (a scene-specific model)."""
UNIFIED_COLUMNS: tuple[str, ...] = (*_HEAD, *_FAMILY, *_BODY)
"""Columns of eq. 3.3 (the unified model)."""


def columns(unified: bool, with_derived: bool = True, joint: bool = False, waits: bool = False) -> tuple[str, ...]:
    """The input columns of a model: eq. 3.2 (3.3 when ``unified``), then the derived ones, then the joint
    replay's (``joint``; it needs the derived ones), then the waiting replay's (``waits``; it needs the joint
    ones)."""
    if joint and not with_derived:
        raise ValueError("the joint replay's columns follow the derived ones")
    if waits and not joint:
        raise ValueError("the waiting replay's columns follow the joint replay's")
    base = UNIFIED_COLUMNS if unified else SCENE_COLUMNS
    if not with_derived:
        return base
    return (*base, *DERIVED_COLUMNS, *(JOINT_COLUMNS if joint else ()), *(WAIT_COLUMNS if waits else ()))


FEATURE_SETS: tuple[tuple[bool, bool, bool], ...] = (
    (False, False, False), (True, False, False), (True, True, False), (True, True, True)
)
"""``(with_derived, joint, waits)`` of every feature set, each extending the one before it."""


def kind_of_width(width: int, unified: bool) -> tuple[bool, bool, bool]:
    """``(with_derived, joint, waits)`` of a model whose input is ``width`` columns wide."""
    for kind in FEATURE_SETS:
        if width == len(columns(unified, *kind)):
            return kind
    raise ValueError(f"no feature set of {'the unified' if unified else 'a scene'} model is {width} columns wide")


@dataclass(frozen=True)
class SequenceFeatures:
    """A batch of encoded sequences: ``x`` B×8×N_f (float32), ``padding`` B×8 (True on padded rows)."""

    x: NDArray[np.float32]
    padding: NDArray[np.bool_]

    def __len__(self) -> int:
        return int(self.x.shape[0])


def task_row(scene: SceneConfig, task: Task, unified: bool) -> NDArray[np.float32]:
    """One task's row (eq. 3.2, or eq. 3.3 when ``unified``)."""
    robot_index = {r.id: i for i, r in enumerate(scene.robots)}
    object_index = {o.id: i for i, o in enumerate(scene.objects)}
    head = np.zeros(len(_HEAD), dtype=np.float64)
    head[0] = 1.0 if task.type == "handover" else 0.0
    robots = [scene.robot(r) for r in task.robots]
    head[1 + robot_index[robots[0].id]] = 1.0
    if len(robots) == 2:
        head[1 + MAX_ROBOTS + robot_index[robots[1].id]] = 1.0
    head[1 + 2 * MAX_ROBOTS + object_index[task.object]] = 1.0
    parts: list[Iterable[float]] = [head]
    if unified:
        family = np.zeros(len(FAMILIES))
        family[FAMILIES.index(scene.family)] = 1.0
        parts.append(family)
    second = robots[1] if len(robots) == 2 else None
    obj = scene.object(task.object)
    parts += [
        robots[0].base.pos,
        second.base.pos if second is not None else (0.0, 0.0, 0.0),
        robots[0].start_q,
        second.start_q if second is not None else (0.0,) * 6,
        (*obj.start.pos, *obj.start.quat),
        (*obj.goal.pos, *obj.goal.quat),
        obj.size,
    ]
    return np.concatenate([np.asarray(p, dtype=np.float64) for p in parts]).astype(np.float32)


def encode(
    scene: SceneConfig, sequences: Iterable[Sequence], unified: bool, with_derived: bool = True, checked: bool = False,
    joint: bool = False, waits: bool = False,
) -> SequenceFeatures:
    """Encode sequences of one configuration (vectorised: the scene's blocks are gathered by index);
    a sequence that does not fit the scene is refused (``checked``: the caller has checked them all)."""
    seqs = list(sequences)
    width = len(columns(unified, with_derived, joint, waits))
    x = np.zeros((len(seqs), MAX_TASKS, width), dtype=np.float32)
    padding = np.ones((len(seqs), MAX_TASKS), dtype=bool)
    robot_index = {r.id: i for i, r in enumerate(scene.robots)}
    object_index = {o.id: i for i, o in enumerate(scene.objects)}
    if not checked:
        for seq in seqs:
            check_fits(scene, seq, robot_index.keys(), object_index.keys())
    rows = [
        (b, i, task.type == "handover", robot_index[task.robots[0]],
         robot_index[task.robots[1]] if len(task.robots) == 2 else -1, object_index[task.object])
        for b, seq in enumerate(seqs)
        for i, task in enumerate(seq.tasks)
    ]
    if not rows:
        return SequenceFeatures(x, padding)
    bi, ti, kind, r1, r2, ob = np.asarray(rows, dtype=np.int64).T
    has2 = r2 >= 0
    padding[bi, ti] = False
    x[bi, ti, 0] = kind
    x[bi, ti, 1 + r1] = 1.0
    x[bi[has2], ti[has2], 1 + MAX_ROBOTS + r2[has2]] = 1.0
    x[bi, ti, 1 + 2 * MAX_ROBOTS + ob] = 1.0
    off = len(_HEAD)
    if unified:
        x[bi, ti, off + FAMILIES.index(scene.family)] = 1.0
        off += len(FAMILIES)
    robots = np.asarray([(*r.base.pos, *r.start_q) for r in scene.robots], dtype=np.float32)  # R × 9
    objects = np.asarray(
        [(*o.start.pos, *o.start.quat, *o.goal.pos, *o.goal.quat, *o.size) for o in scene.objects], dtype=np.float32
    )  # O × 17
    x[bi, ti, off : off + 3] = robots[r1, :3]
    x[bi[has2], ti[has2], off + 3 : off + 6] = robots[r2[has2], :3]
    x[bi, ti, off + 6 : off + 12] = robots[r1, 3:]
    x[bi[has2], ti[has2], off + 12 : off + 18] = robots[r2[has2], 3:]
    x[bi, ti, off + 18 : off + len(_BODY)] = objects[ob]
    if with_derived:
        grid = np.zeros((3, len(seqs), MAX_TASKS), dtype=np.int64)
        grid[:, bi, ti] = (r1, r2, ob)
        end = off + len(_BODY) + len(DERIVED_COLUMNS)
        x[:, :, off + len(_BODY) : end] = derived(scene, grid[0], grid[1], grid[2], padding)
        rows_mask = (~padding)[:, :, None]
        if joint:
            x[:, :, end : end + len(JOINT_COLUMNS)] = joint_columns(scene, seqs)[:, None, :] * rows_mask
        if waits:
            x[:, :, end + len(JOINT_COLUMNS) :] = joint_columns(scene, seqs, waits=True)[:, None, :] * rows_mask
    return SequenceFeatures(x, padding)


def check_fits(
    scene: SceneConfig, sequence: Sequence, robots: AbstractSet[str] | None = None,
    objects: AbstractSet[str] | None = None,
) -> None:
    """Raise :class:`InvalidInputError` naming what does not fit: unknown ids or too many tasks. ``robots``
    and ``objects``: the scene's ids, when a caller checking many sequences has gathered them."""
    if len(sequence.tasks) > MAX_TASKS:
        raise InvalidInputError(f"a sequence has {len(sequence.tasks)} tasks; the model takes at most {MAX_TASKS}")
    if len(scene.robots) > MAX_ROBOTS or len(scene.objects) > MAX_OBJECTS:
        raise InvalidInputError(f"the model takes at most {MAX_ROBOTS} robots and {MAX_OBJECTS} objects")
    try:
        if robots is None or objects is None:
            sequence.check_fits(scene)
        else:
            sequence.check_ids(robots, objects)
    except ValueError as exc:
        raise InvalidInputError(str(exc)) from None


def concat(parts: Iterable[SequenceFeatures]) -> SequenceFeatures:
    items = list(parts)
    if not items:
        raise InvalidInputError("no sequences to encode")
    return SequenceFeatures(np.concatenate([p.x for p in items]), np.concatenate([p.padding for p in items]))
