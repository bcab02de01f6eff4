"""Calls into a drive simulator's `EmmaArm.Simulation` methods, for tests, the bench and an
engineer at a shell: `call(url, "Jam", "stage2_pitch")`.
"""

from __future__ import annotations

import logging
from typing import Any

from app.drive.nodes import METHODS, NAMESPACE, ROOT

logging.getLogger("asyncua").setLevel(logging.ERROR)  # a short client's goodbyes are noise

_NAMES = tuple(name for name, _, _ in METHODS)


def call(url: str, method: str, *arguments: Any, timeout_s: float = 5.0) -> str:
    """Call `method` of the simulator at `url` (plain, loopback); returns what it says."""
    from asyncua import ua
    from asyncua.sync import Client

    if method not in _NAMES:
        raise ValueError(f"no simulator method {method!r}; there are {', '.join(_NAMES)}")
    kinds = dict((name, args) for name, _, args in METHODS)[method]
    values = [
        ua.Variant(value, getattr(ua.VariantType, kind))
        for value, (_, kind) in zip(arguments, kinds, strict=False)
    ]
    with Client(url, timeout=timeout_s) as client:
        idx = client.get_namespace_index(NAMESPACE)
        parent = client.get_node(ua.NodeId(f"{ROOT}.Simulation", idx))  # type: ignore[arg-type]
        method_id = ua.NodeId(f"{ROOT}.Simulation.{method}", idx)  # type: ignore[arg-type]
        return str(parent.call_method(method_id, *values))


def read(url: str, *node_ids: str, timeout_s: float = 5.0) -> list[Any]:
    """The values of nodes (ids of `app.drive.nodes`) of the drive controller at `url`."""
    from asyncua import ua
    from asyncua.sync import Client

    with Client(url, timeout=timeout_s) as client:
        idx = client.get_namespace_index(NAMESPACE)
        nodes = [client.get_node(ua.NodeId(i, idx)) for i in node_ids]  # type: ignore[arg-type]
        return list(client.read_values(nodes))
