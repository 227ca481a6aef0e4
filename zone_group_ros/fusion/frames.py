"""The latest transform of every edge of a TF tree and a lookup along the chain between two frames (ROS-free).

Python's ``tf2_ros`` is not on PyPI (the ROS here comes from wheels), and what the nodes need is small: camera
mountings (static) and, at most, the latest pose of a moving edge. So this keeps the latest transform per child
frame, ``/tf_static`` and ``/tf`` alike, without tf2's time-interpolated history, and looks a chain up through the
tree's common ancestor. A ``/tf`` transform that moves more than ``max_jump_m`` / ``max_jump_deg`` from the
previous one of its edge is a *jump*: it is counted and held back until the next transform of that edge confirms
it (lies within the same bounds of it), so one bad sample does not throw every ground point off.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from zone_group_ros.errors import GeometryError
from zone_group_ros.geometry.transform import RigidTransform


class TransformLookupError(GeometryError):
    """No chain of known transforms between two frames."""


@dataclass
class TransformBuffer:
    """Latest transform per child frame; ``add`` one, ``lookup(target, source)`` gives the pose of ``source`` in ``target``."""

    max_jump_m: float = 0.5
    max_jump_deg: float = 10.0
    #: child frame -> its latest accepted transform (parent <- child)
    edges: dict[str, RigidTransform] = field(default_factory=dict)
    static_children: set[str] = field(default_factory=set)
    #: jumps seen (held back) and the transforms refused for bad values, for /diagnostics
    jumps: int = 0
    refused: int = 0
    _held: dict[str, RigidTransform] = field(default_factory=dict)

    def add(self, transform: RigidTransform, static: bool = False) -> str | None:
        """Add a transform; returns a one-line warning when it was held back as a jump (None when accepted).

        A static transform is always accepted (a new one replaces the old, as tf2 does); so is the first
        dynamic one of an edge, and one that the held-back jump before it confirms.
        """
        child = transform.child
        old = self.edges.get(child)
        if static or old is None or child in self.static_children:  # a /tf edge may replace a static one
            self._accept(transform, static)
            return None
        metres, degrees = old.distance_to(transform)
        if metres <= self.max_jump_m and degrees <= self.max_jump_deg:
            self._accept(transform, static)
            return None
        held = self._held.get(child)
        if held is not None:
            m2, d2 = held.distance_to(transform)
            if m2 <= self.max_jump_m and d2 <= self.max_jump_deg:
                self._accept(transform, static)
                return None
        self._held[child] = transform
        self.jumps += 1
        return (f'transform {transform.parent} <- {child} jumped by {metres:.2f} m / {degrees:.1f} deg (over '
                f'{self.max_jump_m} m / {self.max_jump_deg} deg): held back until the next one confirms it '
                f'({self.jumps} jumps so far)')

    def _accept(self, transform: RigidTransform, static: bool) -> None:
        self.edges[transform.child] = transform
        self._held.pop(transform.child, None)
        if static:
            self.static_children.add(transform.child)
        else:
            self.static_children.discard(transform.child)

    def frames(self) -> set[str]:
        """Every frame named by a known transform."""
        return set(self.edges) | {t.parent for t in self.edges.values()}

    def _to_root(self, frame: str) -> list[RigidTransform]:
        chain: list[RigidTransform] = []
        seen = {frame}
        while frame in self.edges:
            edge = self.edges[frame]
            chain.append(edge)
            frame = edge.parent
            if frame in seen:
                raise TransformLookupError(f'the transforms form a loop through {frame!r}')
            seen.add(frame)
        return chain

    def lookup(self, target: str, source: str) -> RigidTransform:
        """The pose of ``source`` in ``target`` (``p_target = T.apply(p_source)``).

        Raises
        ------
        TransformLookupError
            When the two frames are not connected by known transforms, naming both and the frames known.
        """
        if target == source:
            return RigidTransform.identity(target)
        up_source, up_target = self._to_root(source), self._to_root(target)
        ancestors_source = [source] + [t.parent for t in up_source]
        ancestors_target = [target] + [t.parent for t in up_target]
        common = next((f for f in ancestors_source if f in ancestors_target), None)
        if common is None:
            known = ', '.join(sorted(self.frames())) or 'none'
            raise TransformLookupError(f'no transform from {source!r} to {target!r} (frames known: {known})')
        source_in_common = _compose(up_source[:ancestors_source.index(common)], source)
        target_in_common = _compose(up_target[:ancestors_target.index(common)], target)
        return target_in_common.inverse().then(source_in_common)


def _compose(chain: list[RigidTransform], frame: str) -> RigidTransform:
    """The pose of ``frame`` in the parent of the chain's last edge (``chain[0].child`` is ``frame``)."""
    pose = RigidTransform.identity(frame)
    for edge in chain:
        pose = edge.then(pose)
    return pose
