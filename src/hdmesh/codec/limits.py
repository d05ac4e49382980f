"""What a decoder may spend on a stream: the stated limits and the plan of which meshes to build.

Every count a stream states is checked twice before anything is allocated for it: against what
its bytes can hold (:func:`hdmesh.codec.format.parse_stream`: ``NODES_PER_BYTE``) and against a
stated limit (the keyword options of :func:`hdmesh.codec.decode_stream`, here), so a decoder's memory
and time are bounded by the input (docs/stream.md 3.1).
"""

from __future__ import annotations

from dataclasses import dataclass

from hdmesh.codec.syntax import (DEFAULT_MAX_LOOPS, DEFAULT_MAX_NODES, MAX_LEVELS, MESH_WORK_FACTOR,
                                 MESH_WORK_FLOOR, MODE_CHILDREN, MODE_FACES, MODE_HOLES, MODE_TRIANGLES)
from hdmesh.errors import OptionError, StreamLimitError
from hdmesh.io.outputs import same_json

__all__ = ["DecodeLimits", "repeated_levels", "mesh_work", "check_stream"]


@dataclass(frozen=True)
class DecodeLimits:
    """The stated limits (None: the default, which for ``max_nodes`` depends on the dimension and for
    ``max_mesh_nodes`` on the stream)."""

    max_nodes: int | None = None
    max_levels: int = MAX_LEVELS
    max_loops: int = DEFAULT_MAX_LOOPS
    max_mesh_nodes: int | None = None

    def __post_init__(self):
        for name in ("max_nodes", "max_levels", "max_loops", "max_mesh_nodes"):
            v = getattr(self, name)
            if v is None and name in ("max_nodes", "max_mesh_nodes"):
                continue
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise OptionError(f"{name} must be a positive integer, got {v!r}")

    def nodes(self, dim: int) -> int:
        return DEFAULT_MAX_NODES[dim] if self.max_nodes is None else self.max_nodes


def repeated_levels(header, infos, todo: int) -> list:
    """``same[i]``: level i's mesh is level i-1's (its layer adds no node, so its loops are the same,
    and the info keys the rebuild method reads are the coarser level's): the rebuild's inputs are
    identical.  (A method registered without ``info_keys`` may read any key: the whole info.)"""
    from hdmesh.codec.registry import rebuild_info_keys

    keys = rebuild_info_keys(header.rebuild)
    new = header.new_counts

    def read(info):
        return info if keys is None else {k: info[k] for k in keys if k in info}

    return [i > 0 and new[i] == 0 and same_json(read(infos[i]), read(infos[i - 1])) for i in range(todo)]


def mesh_work(header, todo: int, same: list, modes: list) -> int:
    """Nodes the decoder processes for the first ``todo`` levels: each built level's node count, and for
    a repeated level whose layer codes in a mode that walks the coarser level (children: its spacing;
    triangles, faces: its simplices) the coarser level's count; a repeated Morton or kd layer costs
    what its bytes hold."""
    walks = (MODE_CHILDREN, MODE_TRIANGLES, MODE_FACES, MODE_HOLES)
    return sum(int(header.counts[i - 1]) if same[i] and modes[i] in walks else 0 if same[i] else
               int(header.counts[i]) for i in range(todo))


def check_stream(header, todo: int, same: list, modes: list, limits: DecodeLimits) -> None:
    """:class:`StreamLimitError` where decoding the first ``todo`` levels would exceed a limit."""
    if header.n_levels > limits.max_levels:
        raise StreamLimitError(f"stream has {header.n_levels} levels, more than max_levels={limits.max_levels}",
                               "max_levels")
    if not todo:
        return
    n = int(header.counts[todo - 1])
    cap = limits.nodes(header.dim)
    if n > cap:
        raise StreamLimitError(f"stream has {n} nodes, more than max_nodes={cap} (decode fewer levels or "
                               "raise max_nodes)", "max_nodes")
    work = mesh_work(header, todo, same, modes)
    cap = limits.max_mesh_nodes
    if cap is None:
        cap = max(MESH_WORK_FACTOR * n, MESH_WORK_FLOOR)
    if work > cap:
        raise StreamLimitError(f"stream's levels need {work} nodes processed together, more than "
                               f"max_mesh_nodes={cap} ({MESH_WORK_FACTOR}x the finest level's by default)",
                               "max_mesh_nodes")
