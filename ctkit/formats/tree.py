"""The kinematic tree of a robot: its main chain, its gripper joints and its end effector.

The rules, in order (each choice carries its reason, shown by ``ctkit inspect``):

1. **Gripper joints by name and by mimicry**: a moving joint named like ``finger``, ``gripper``,
   ``jaw``, ``claw``, ``knuckle`` or ``thumb`` (or with the word ``carriage``, ``prop`` or
   ``pad``), every joint that mimics another, and a joint that moves a body named like a
   finger, knuckle, jaw, claw, thumb, pad or carriage and hangs from the same body as another
   gripper joint (xArm's ``right_driver_joint`` moving ``right_outer_knuckle``; a wrist whose
   body is a gripper's static finger is not one: no gripper joint hangs beside it).
2. **The main chain** is the path from the root to the joint with the most actuated joints on
   it, gripper joints not counted (so a 7-joint arm beats a 2-joint head or a sensor mast); a tie
   goes to the branch that comes first in the file.
3. **Prismatic fingers**: prismatic joints at the end of the main chain after at least two
   revolute joints, and prismatic leaf joints on the main chain's last body, are fingers too.
4. **The end effector** is a frame on the main chain's last body (the body its last joint moves,
   with every link fixed to it): the one named like ``tcp``, then a grasp point (``pinch``,
   ``grasp``, ``grasptarget``, ``attachment``, ``grip``), then ``tool``, ``ee``/``eef``/
   ``end_effector``, ``flange``, ``gripper``, ``hand``, the deepest of those in the fixed-link
   tree; without such a name, the deepest body there. Frames named like sensors (camera, sonar,
   range, imu, laser, force-torque, ...) and frames fixed to a finger (a link named like a
   finger, jaw, knuckle, pad, prop, carriage, driver or gripper motor, or fixed through a joint
   with a ``<mimic>``) are never chosen while another frame is there.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import pinocchio as pin

from ctkit.formats.base import MimicRelation

__all__ = ["Chain", "GripperJoint", "TreeAnalysis", "analyse_tree", "joint_kind"]

_GRIPPER_WORDS = ("finger", "gripper", "jaw", "claw", "knuckle", "thumb")
_GRIPPER_TOKENS = frozenset({"carriage", "prop", "pad"})
"""Whole words (not parts of words) that also make a joint name a gripper's."""
_GRIPPER_BODY_WORDS = frozenset(
    {"finger", "fingertip", "knuckle", "jaw", "claw", "thumb", "pad", "carriage"}
)
"""Body words that make a joint a gripper's when it hangs beside another gripper joint."""
_SENSOR_WORDS = (
    "camera",
    "sensor",
    "sonar",
    "range",
    "imu",
    "accelerometer",
    "gyro",
    "laser",
    "lidar",
    "optical",
    "depth",
    "rgb",
    "kinect",
    "ft",
    "force",
    "torque",
    "screen",
    "display",
    "led",
)
_FINGER_WORDS = (
    "finger",
    "fingertip",
    "jaw",
    "claw",
    "knuckle",
    "thumb",
    "pad",
    "mover",
    "motor",
    "prop",
    "carriage",
    "driver",
    "follower",
)
_EE_WORDS: tuple[tuple[str, frozenset[str]], ...] = (
    ("TCP", frozenset({"tcp"})),
    (
        "grasp point",
        frozenset({"pinch", "grasp", "grasptarget", "attachment", "grip", "grasping"}),
    ),
    ("tool", frozenset({"tool"})),
    ("end effector", frozenset({"ee", "eef", "endeffector", "effector"})),
    ("flange", frozenset({"flange"})),
    ("gripper", frozenset({"gripper"})),
    ("hand", frozenset({"hand"})),
)


def _tokens(name: str) -> list[str]:
    """Lower-case words of a name: ``"gripperStator_link2"`` → gripper, stator, link."""
    spaced = re.sub(r"([a-z])([A-Z])", r"\1 \2", name)
    return re.findall(r"[a-z]+", spaced.lower())


def joint_kind(joint: pin.JointModel) -> str:
    """``"revolute"``, ``"continuous"``, ``"prismatic"``, ``"fixed"`` or Pinocchio's short name."""
    short = str(joint.shortname())
    if "Mimic" in short:
        return "mimic"
    if "Unbounded" in short or short.startswith("JointModelRUB"):
        return "continuous"
    if short.startswith(("JointModelR", "JointModelRevolute")):
        return "revolute"
    if short.startswith(("JointModelP", "JointModelPrismatic")) and "Planar" not in short:
        return "prismatic"
    return short.removeprefix("JointModel").lower()


@dataclass(frozen=True)
class GripperJoint:
    """A joint ctkit takes for part of a gripper.

    Attributes:
        name: the joint's name.
        reason: why (its name, a mimic relation, a prismatic finger after the main chain).
    """

    name: str
    reason: str


@dataclass(frozen=True)
class Chain:
    """One arm of the robot: the actuated joints from the root to one tip of the moving tree.

    Attributes:
        name: the chain's name, its own first joint (the first joint on it that is on no other
            chain: where it branches off; for a single arm, the root joint). ``load_robot(...,
            chain=name)`` picks it.
        joints: its actuated joints, root to tip (a shared trunk included, grippers excluded).
        tip: the end-effector frame proposed for it.
        tip_reason: why that frame.
    """

    name: str
    joints: tuple[str, ...]
    tip: str
    tip_reason: str


@dataclass(frozen=True)
class TreeAnalysis:
    """What :func:`analyse_tree` found.

    Attributes:
        main_chain: the actuated joints of the main chain, root to tip (grippers excluded).
        branches: the other chains' tip joints with their actuated-joint counts.
        grippers: the gripper joints, with the reason for each.
        ee_frame: the proposed end-effector frame.
        ee_reason: why that frame.
        note: why no joint is proposed for locking, where a rule decided it (else empty).
        chains: every chain (root to each tip of the moving tree), in file order of their tips;
            the main chain is among them.
    """

    main_chain: tuple[str, ...]
    branches: tuple[tuple[str, int], ...]
    grippers: tuple[GripperJoint, ...]
    ee_frame: str
    ee_reason: str
    note: str = ""
    chains: tuple[Chain, ...] = ()

    def chain(self, name: str) -> Chain | None:
        """The chain called ``name`` (see :attr:`Chain.name`), or ``None``."""
        return next((chain for chain in self.chains if chain.name == name), None)

    def chain_of_frame(self, model: pin.Model, frame: str) -> Chain | None:
        """The chain whose joints move ``frame`` with the most of them (``None``: no chain)."""
        if not model.existFrame(frame):
            return None
        moved = {
            str(model.names[j])
            for j in _chain(model, model.frames[model.getFrameId(frame)].parentJoint)
        }
        scored = [(len(moved & set(c.joints)), c) for c in self.chains]
        best = max(scored, key=lambda pair: pair[0], default=(0, None))
        if best[0] == 0:
            return None
        # the chain that ends nearest the frame: all its joints move the frame
        exact = [c for count, c in scored if count == best[0] and set(c.joints) <= moved]
        return exact[0] if exact else best[1]


def _chain(model: pin.Model, joint: int) -> list[int]:
    path = []
    while joint > 0:
        path.append(joint)
        joint = model.parents[joint]
    return path[::-1]


def _body_names(model: pin.Model) -> dict[int, str]:
    """The first body frame of each joint (the link or body the joint moves)."""
    bodies: dict[int, str] = {}
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint not in bodies:
            bodies[frame.parentJoint] = str(frame.name)
    return bodies


def _frame_depth(model: pin.Model, index: int, joint: int) -> int:
    depth = 0
    frame = model.frames[index]
    while frame.parentJoint == joint and frame.parentFrame != index and index > 0:
        index = frame.parentFrame
        frame = model.frames[index]
        depth += 1
    return depth


def _on_a_finger(model: pin.Model, index: int, joint: int, mimic: dict[str, MimicRelation]) -> bool:
    """Whether a frame hangs (through fixed links) from a mimic joint or a finger-named link."""
    while index > 0 and model.frames[index].parentJoint == joint:
        name = str(model.frames[index].name)
        if name in mimic or set(_tokens(name)) & set(_FINGER_WORDS):
            return True
        parent = model.frames[index].parentFrame
        if parent == index:
            break
        index = parent
    return False


def _choose_frame(
    model: pin.Model, joint: int, chain_text: str, mimic: dict[str, MimicRelation]
) -> tuple[str, str]:
    body_types = (pin.FrameType.BODY, pin.FrameType.OP_FRAME)
    on_body = [
        index
        for index, frame in enumerate(model.frames)
        if frame.parentJoint == joint and frame.type in body_types
    ]
    clear = [i for i in on_body if not _on_a_finger(model, i, joint, mimic)]
    frames = clear or on_body
    if not frames:
        name = str(model.names[joint])
        return name, f"the joint frame of {name}, the tip of the main chain ({chain_text})"
    only_fingers = (
        "; every frame on that body is named like a finger or gripper part (the body the "
        "chain's last joint moves)"
        if not clear
        else ""
    )
    plain = [i for i in frames if not set(_tokens(model.frames[i].name)) & set(_SENSOR_WORDS)]
    for label, words in _EE_WORDS:
        named = [i for i in plain if set(_tokens(model.frames[i].name)) & words]
        if named:
            best = max(named, key=lambda i: (_frame_depth(model, i, joint), i))
            name = str(model.frames[best].name)
            return name, (
                f"named like a {label}, on the last body of the main chain ({chain_text})"
                f"{only_fingers}"
            )
    pool = plain or frames
    bodies = [i for i in pool if model.frames[i].type == pin.FrameType.BODY] or pool
    best = max(bodies, key=lambda i: (_frame_depth(model, i, joint), i))
    return str(model.frames[best].name), (
        f"the last body of the main chain ({chain_text}); no frame there is named like "
        f"tcp, pinch/grasp/attachment, tool, ee, flange, gripper or hand{only_fingers}"
    )


def analyse_tree(model: pin.Model, mimic: dict[str, MimicRelation]) -> TreeAnalysis:
    """Find the main chain, the gripper joints and the end-effector frame of ``model``.

    Args:
        model: the full Pinocchio model (before any joint is locked).
        mimic: the file's mimic relations, by following joint.

    Returns:
        The analysis; for a model without moving joints, an empty chain and the last frame.
    """
    names = [str(model.names[j]) for j in range(model.njoints)]
    moving = [j for j in range(1, model.njoints) if model.joints[j].nv > 0]
    grippers: dict[int, str] = {}
    for j in moving:
        if names[j] in mimic:
            grippers[j] = f"mimics {mimic[names[j]].leader}"
        elif any(word in names[j].lower() for word in _GRIPPER_WORDS) or (
            set(_tokens(names[j])) & _GRIPPER_TOKENS
        ):
            grippers[j] = "named like a gripper joint"
    bodies = _body_names(model)
    for j in moving:
        body = bodies.get(j, "")
        beside = [k for k in grippers if model.parents[k] == model.parents[j] and k != j]
        if j not in grippers and beside and set(_tokens(body)) & _GRIPPER_BODY_WORDS:
            grippers[j] = (
                f"moves {body!r} (named like a finger or knuckle) beside the gripper joint "
                f"{names[beside[0]]}"
            )
    note = ""
    if len(grippers) == len(moving):  # nothing but a gripper: drive it all
        grippers = {}
        note = (
            "every moving joint is named like a gripper's: nothing but a gripper (or a finger), "
            "so none is locked"
        )
    arm = [j for j in moving if j not in grippers]
    if not arm:
        last = model.frames[len(model.frames) - 1].name
        return TreeAnalysis((), (), (), str(last), "the model has no moving joint")

    def score(j: int) -> int:
        return sum(1 for k in _chain(model, j) if k in arm)

    end = max(arm, key=lambda j: (score(j), -j))
    chain = [k for k in _chain(model, end) if k in arm]
    while (
        len(chain) > 2
        and joint_kind(model.joints[chain[-1]]) == "prismatic"
        and sum(joint_kind(model.joints[k]) in ("revolute", "continuous") for k in chain) >= 2
    ):
        grippers[chain[-1]] = "a prismatic joint after the main chain's revolute joints: a finger"
        chain.pop()
    end = chain[-1]
    descendants = {j: [k for k in moving if model.parents[k] == j] for j in moving}
    for k in descendants.get(end, []):
        if joint_kind(model.joints[k]) == "prismatic" and not descendants.get(k):
            grippers.setdefault(k, "a prismatic leaf joint on the main chain's last body: a finger")
    arm = [j for j in moving if j not in grippers]
    leaves = [j for j in arm if not any(k in arm for k in descendants.get(j, []))]
    branches = tuple(
        (names[j], sum(1 for k in _chain(model, j) if k in arm)) for j in leaves if j != end
    )
    ties = [name for name, count in branches if count == len(chain)]
    chain_text = (
        f"{names[chain[0]]} → {names[chain[-1]]}, {len(chain)} actuated joint"
        f"{'s' if len(chain) > 1 else ''}"
    )
    if ties:
        chain_text += f"; tied with the chain ending at {ties[0]}, the first in the file wins"
    elif branches:
        chain_text += f"; other branches have at most {max(c for _, c in branches)}"
    frame, reason = _choose_frame(model, end, chain_text, mimic)
    gripper_list = tuple(GripperJoint(names[j], grippers[j]) for j in sorted(grippers))
    tips = sorted(set(leaves) | {end})
    paths = {j: [k for k in _chain(model, j) if k in arm] for j in tips}
    chains = []
    for leaf in tips:
        path = paths[leaf]
        if leaf == end:
            tip, tip_reason = frame, reason
        else:
            plural = "s" if len(path) > 1 else ""
            text = f"{names[path[0]]} → {names[path[-1]]}, {len(path)} actuated joint{plural}"
            tip, tip_reason = _choose_frame(model, leaf, text, mimic)
            tip_reason = tip_reason.replace("the main chain", "the chain")
        name = _own_first(leaf, paths, names)
        chains.append(Chain(name, tuple(names[k] for k in path), tip, tip_reason))
    return TreeAnalysis(
        tuple(names[k] for k in chain), branches, gripper_list, frame, reason, note, tuple(chains)
    )


def _own_first(leaf: int, paths: dict[int, list[int]], names: list[str]) -> str:
    """The first joint of ``leaf``'s path that is on no other path (the chain's name)."""
    others = {k for other, path in paths.items() if other != leaf for k in path}
    own = [k for k in paths[leaf] if k not in others]
    return names[own[0] if own else paths[leaf][-1]]
