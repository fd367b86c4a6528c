"""The parts of a MoveIt SRDF a planner needs: planning groups and the disabled collision pairs.

Read with ``xml.etree`` (the SRDF is a small XML file; no ROS tooling is needed). A group may be given by a
``<chain base_link= tip_link=>``, by ``<joint name=>`` entries or by subgroups (``<group name=>``); resolving it
into the moving joints of a URDF is :func:`group_joints`.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from curveplan import ConfigError

if TYPE_CHECKING:
    import yourdfpy

__all__ = ["PlanningGroup", "Srdf", "read_srdf", "group_joints"]


@dataclass(frozen=True)
class PlanningGroup:
    """A planning group as written: chains (base, tip), joints and subgroups, in file order."""

    name: str
    chains: tuple[tuple[str, str], ...] = ()
    joints: tuple[str, ...] = ()
    subgroups: tuple[str, ...] = ()


@dataclass(frozen=True)
class Srdf:
    """An SRDF: its groups by name and the link pairs whose collisions are disabled (unordered pairs)."""

    source: str
    groups: dict[str, PlanningGroup]
    disabled_pairs: frozenset[frozenset[str]] = field(default_factory=frozenset)

    def group(self, name: str) -> PlanningGroup:
        """The group *name*.

        :raises ConfigError: no such group (the message lists the groups).
        """
        try:
            return self.groups[name]
        except KeyError:
            known = ", ".join(sorted(self.groups)) or "none"
            raise ConfigError("group", f"no planning group {name!r}; groups: {known}", source=self.source) from None

    def is_disabled(self, link_a: str, link_b: str) -> bool:
        """Whether the SRDF disables collision checking between the two links."""
        return frozenset((link_a, link_b)) in self.disabled_pairs


def _attribute(element: ET.Element, name: str, source: str, where: str) -> str:
    value = element.get(name)
    if not value:
        raise ConfigError(f"{where}.{name}", "missing attribute", source=source)
    return value


def read_srdf(path: str | Path) -> Srdf:
    """Parse the SRDF at *path*.

    :raises ConfigError: the file is missing, is not XML, or an element lacks a required attribute (naming the
        file and the element).
    """
    source = str(path)
    try:
        root = ET.parse(path).getroot()
    except FileNotFoundError:
        raise ConfigError("srdf", "no such file", source=source) from None
    except ET.ParseError as exc:
        raise ConfigError("srdf", f"not valid XML: {exc}", source=source) from None
    groups: dict[str, PlanningGroup] = {}
    for element in root.findall("group"):
        name = _attribute(element, "name", source, "group")
        where = f"group[{name}]"
        chains = tuple((_attribute(c, "base_link", source, f"{where}.chain"),
                        _attribute(c, "tip_link", source, f"{where}.chain")) for c in element.findall("chain"))
        joints = tuple(_attribute(j, "name", source, f"{where}.joint") for j in element.findall("joint"))
        subgroups = tuple(_attribute(g, "name", source, f"{where}.group") for g in element.findall("group"))
        groups[name] = PlanningGroup(name, chains, joints, subgroups)
    pairs = frozenset(frozenset((_attribute(d, "link1", source, "disable_collisions"),
                                 _attribute(d, "link2", source, "disable_collisions")))
                      for d in root.findall("disable_collisions"))
    return Srdf(source, groups, pairs)


def group_joints(srdf: Srdf, name: str, urdf: yourdfpy.URDF) -> list[str]:
    """The moving joints of group *name* in *urdf*, base to tip (chains) then as listed (joints, subgroups).

    :raises ConfigError: the group is unknown, a chain's tip does not descend from its base, or the group has no
        moving joint.
    """
    by_child = {j.child: j for j in urdf.robot.joints}
    moving = {j.name for j in urdf.robot.joints if j.type != "fixed"}
    found: list[str] = []

    def add(group: PlanningGroup, seen: frozenset[str]) -> None:
        for base, tip in group.chains:
            walk, link = [], tip
            while link != base:
                if link not in by_child:
                    raise ConfigError(f"group[{group.name}].chain",
                                      f"link {tip!r} does not descend from {base!r}", source=srdf.source)
                walk.append(by_child[link].name)
                link = by_child[link].parent
            found.extend(j for j in reversed(walk) if j in moving and j not in found)
        found.extend(j for j in group.joints if j in moving and j not in found)
        for sub in group.subgroups:
            if sub in seen:
                raise ConfigError(f"group[{group.name}]", f"subgroup {sub!r} includes itself", source=srdf.source)
            add(srdf.group(sub), seen | {sub})

    add(srdf.group(name), frozenset({name}))
    if not found:
        raise ConfigError(f"group[{name}]", "the group has no moving joint in the URDF", source=srdf.source)
    return found
