"""Posture policies: the named, explicit choice of a redundant arm's posture (docs/guide/paper.md).

A :class:`Policy` holds fixed joints (``fix:arm/wrist=0``), a planar tool angle (``tool:0``),
branch conditions (``branch:arm/elbow>=0``) and, for the impulse-optimal policy
(``impulse_optimal[:NX/NY]``), the direction F_imp is maximised along; :func:`parse_policy`
reads them from a preset name or comma-separated terms. Solving them is :mod:`impulsekit.posture.ik`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from impulsekit.core.errors import InputError


@dataclass(frozen=True)
class Policy:
    """How a posture is chosen for a contact point.

    Parameters
    ----------
    name : str
        Short name used in titles and summaries.
    fixed : tuple of (int, float), optional
        (joint index, value) pairs, rad or m.
    tool_angle : float or None, optional
        Planar arms: absolute angle of the contact link, rad (None: free).
    branch : tuple of (int, int), optional
        (joint index, sign) pairs, each requiring ``sign * q[joint] >= 0``.
    description : str, optional
        One line for summaries (not compared).
    optimize : tuple of float or None, optional
        A contact direction n: the posture maximises F_imp along n over the joints left free
        (the ``impulse_optimal`` policy); None: the conditions above determine it.
    """

    name: str
    fixed: tuple[tuple[int, float], ...] = ()
    tool_angle: float | None = None
    branch: tuple[tuple[int, int], ...] = ()
    description: str = field(default="", compare=False)
    optimize: tuple[float, ...] | None = None

    def free(self, n: int) -> list[int]:
        """The joints the policy leaves free.

        Parameters
        ----------
        n : int
            The number of joints.

        Returns
        -------
        list of int
            Indices of the joints not in ``fixed``, ascending.
        """
        fixed = {i for i, _ in self.fixed}
        return [i for i in range(n) if i not in fixed]


def presets(model) -> dict[str, Policy]:
    """Named policies for planar arms of three or more joints (the paper's kind).

    ``straight_wrist`` and ``horizontal_tool`` for a planar contact chain of three or more
    joints; ``impulse_optimal`` (along +x) for every model.

    Parameters
    ----------
    model : Model
        The loaded model.

    Returns
    -------
    dict of str to Policy
        The presets by name.
    """
    out: dict[str, Policy] = {}
    chain = model.spec.get("contact", {}).get("chain", "")
    on_chain = [i for i, j in enumerate(model.joints) if j.split("/", 1)[0] == chain] or list(range(model.n_joints))
    if model.planar and len(on_chain) >= 3:
        wrist, elbow = on_chain[-1], on_chain[-2]
        jw, je = model.joints[wrist], model.joints[elbow]
        out["straight_wrist"] = Policy(
            "straight_wrist", fixed=((wrist, 0.0),), branch=((elbow, 1),),
            description=f"straight wrist ({jw} = 0), elbow flexing one way ({je} >= 0), within joint limits",
        )
        out["horizontal_tool"] = Policy(
            "horizontal_tool", tool_angle=0.0, branch=((elbow, 1),),
            description=f"tool (contact link) held horizontal, elbow flexing one way ({je} >= 0), within joint limits",
        )
    x = (1.0,) + (0.0,) * (model.task_dim - 1)
    out["impulse_optimal"] = Policy(
        "impulse_optimal", optimize=x,
        description="the posture maximising F_imp along +x with the contact pinned, within joint limits (screened candidates polished by IPOPT)",
    )
    return out


def default_policy(model) -> Policy:
    """The policy used when none is given.

    ``straight_wrist`` where the model has it; ``limits_only`` (any solution within the joint
    limits) for a non-redundant arm.

    Parameters
    ----------
    model : Model
        The loaded model.

    Returns
    -------
    Policy
        The default policy.

    Raises
    ------
    InputError
        A redundant arm without the ``straight_wrist`` preset: a policy must be given.
    """
    p = presets(model)
    if "straight_wrist" in p:
        return p["straight_wrist"]
    if model.n == model.task_dim:
        return Policy("limits_only", description="non-redundant arm: any solution within the joint limits")
    raise InputError(
        f"{model.name}: no default posture policy for a {model.n}-joint {'planar' if model.planar else 'spatial'} arm; "
        "give --policy: impulse_optimal (the IPOPT impulse optimum with the contact pinned, any arm) or terms "
        "fix:JOINT=VALUE,branch:JOINT>=0"
    )


_TERM = re.compile(r"^(fix|tool|branch|impulse_optimal):(.+)$")


def parse_policy(model, text: str | Policy | None) -> Policy:
    """A policy from a preset name or comma-separated terms.

    The terms are ``fix:JOINT=V``, ``tool:ANGLE``, ``branch:JOINT>=0|<=0`` and
    ``impulse_optimal[:NX/NY[/NZ]]``.

    Parameters
    ----------
    model : Model
        The loaded model (its joints, task dimension and presets).
    text : str or Policy or None
        A preset name, terms, a policy (returned as is), or None/``""`` for :func:`default_policy`.

    Returns
    -------
    Policy
        The policy.

    Raises
    ------
    InputError
        An unknown term or joint, a number that is not finite, a zero direction or one of the
        wrong dimension, or ``tool:`` on a spatial model.
    """
    if isinstance(text, Policy):
        return text
    if text is None or text == "":
        return default_policy(model)
    pre = presets(model)
    if text in pre:
        return pre[text]
    fixed, branch, tool, optimize = [], [], None, None
    for term in [t.strip() for t in text.split(",") if t.strip()]:
        if term == "impulse_optimal":
            term = "impulse_optimal:" + "/".join(["1"] + ["0"] * (model.task_dim - 1))
        m = _TERM.match(term)
        if not m:
            names = ", ".join(pre) or "none"
            raise InputError(f"policy: expected a preset ({names}) or terms fix:JOINT=VALUE, tool:ANGLE, branch:JOINT>=0, "
                             f"impulse_optimal[:NX/NY], got {term!r}")
        kind, body = m.groups()
        if kind == "impulse_optimal":
            d = [_float(v, term) for v in body.split("/")]
            if len(d) != model.task_dim or math.sqrt(sum(v * v for v in d)) < 1e-12:
                raise InputError(f"policy: expected a non-zero direction of {model.task_dim} components in {term!r}")
            optimize = tuple(d)
        elif kind == "tool":
            if not model.planar:
                raise InputError("policy: tool:ANGLE is for planar models")
            tool = _float(body, term)
        elif kind == "fix":
            name, _, val = body.partition("=")
            fixed.append((_joint(model, name, term), _float(val, term)))
        else:
            mm = re.match(r"^(.+?)(>=|<=)0$", body)
            if not mm:
                raise InputError(f"policy: expected branch:JOINT>=0 or branch:JOINT<=0, got {term!r}")
            branch.append((_joint(model, mm.group(1), term), 1 if mm.group(2) == ">=" else -1))
    return Policy(text, tuple(fixed), tool, tuple(branch), description=text, optimize=optimize)


def _float(s: str, term: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise InputError(f"policy: expected a number in {term!r}, got {s!r}") from None
    if not math.isfinite(v):
        raise InputError(f"policy: expected a finite number in {term!r}, got {s!r}")
    return v


def _joint(model, name: str, term: str) -> int:
    name = name.strip()
    for i, j in enumerate(model.joints):
        if name in (j, j.split("/", 1)[-1]):
            return i
    raise InputError(f"policy: expected a joint of {model.name} ({', '.join(model.joints)}) in {term!r}, got {name!r}")
