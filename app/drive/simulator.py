"""`emma drive-sim`: an OPC UA server (asyncua) that plays the arm's drive controller.

It serves the address space of `app.drive.nodes` over `emma.drive.dynamics.DriveController`
on its own clock: a cycle every 10 ms moves the arm and advances the heartbeat
(`Feedback.Counter`); a setpoint is applied the moment its Write arrives (the block's
`Sequence` makes it one), and a Read is answered with the arm as it is at that moment. So
the round trip is the network's and the server's, not a cycle's. Fault injection methods
live under `EmmaArm.Simulation`. With `state_file`, the arm's angles survive a restart of
the process (the real arm does not move when its controller reboots).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from asyncua import Server, ua
from asyncua.common.callback import CallbackType, ServerItemCallback

from app.drive.nodes import (
    FEEDBACK,
    JOINTS,
    METHODS,
    NAMESPACE,
    ROOT,
    SETPOINTS,
    SIMULATION_STATE,
    UNITS,
    UNITS_NAMESPACE,
    NodeSpec,
)
from emma.arm.model import Model
from emma.arm.spec import JOINT_NAMES, N_JOINTS
from emma.drive.dynamics import DriveController, DriveSettings, joint_index
from emma.drive.link import Setpoint
from emma.errors import ConfigurationError

log = logging.getLogger("emma.drive-sim")

CYCLE_S = 0.010
"""The drive controller's cycle: the heartbeat advances at least this often."""

MIRROR_S = 0.1
"""How often each joint's analog items are refreshed."""

_TYPES = {
    "Double": ua.VariantType.Double,
    "UInt32": ua.VariantType.UInt32,
    "UInt16": ua.VariantType.UInt16,
    "Boolean": ua.VariantType.Boolean,
    "String": ua.VariantType.String,
}
_ZERO: dict[str, Any] = {"Double": 0.0, "UInt32": 0, "UInt16": 0, "Boolean": False, "String": ""}


@dataclass(frozen=True)
class ServerSecurity:
    """The simulator's own certificate and key (PEM or DER), its users (name -> password;
    None: anonymous allowed), and the client certificates it trusts (a file or a folder of
    them; None: any certificate that the encryption works with)."""

    certificate: Path
    private_key: Path
    users: dict[str, str] | None = None
    trust: Path | None = None


class DriveSimulator:
    """The drive controller on `opc.tcp://host:port`, around a `DriveController`."""

    def __init__(
        self,
        model: Model,
        *,
        host: str = "127.0.0.1",
        port: int = 4840,
        settings: DriveSettings | None = None,
        initial_q: np.ndarray | None = None,
        state_file: Path | None = None,
        security: ServerSecurity | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.model = model
        self.url = f"opc.tcp://{host}:{port}"
        self._clock = clock
        self._state_file = state_file
        q = self._restore(initial_q)
        self.drives = DriveController(model, q, clock(), settings)
        self._security = security
        self._stall_until = 0.0
        self._restarting = False
        self._server: Server | None = None
        self._nodes: dict[str, ua.NodeId] = {}
        self._tasks: list[asyncio.Task[None]] = []
        self.setpoints_applied = 0

    # ------------------------------------------------------------------ the arm's angles

    def _restore(self, initial_q: np.ndarray | None) -> np.ndarray:
        from emma.control.state import home_q

        if self._state_file is not None and self._state_file.exists():
            try:
                saved = json.loads(self._state_file.read_text())["q_rad"]
                q = np.asarray(saved, dtype=float)
                if q.shape == (N_JOINTS,) and np.all(np.isfinite(q)):
                    return q
            except (ValueError, KeyError, TypeError, OSError) as error:
                log.warning(
                    "the state file %s is unusable (%s): starting at home", self._state_file, error
                )
        if initial_q is not None:
            return np.asarray(initial_q, dtype=float)
        return home_q(self.model)

    def _save(self) -> None:
        if self._state_file is None:
            return
        temporary = self._state_file.with_suffix(".tmp")
        temporary.write_text(json.dumps({"q_rad": self.drives.q.tolist()}))
        os.replace(temporary, self._state_file)

    # ------------------------------------------------------------------ the server

    async def start(self) -> None:
        """Build the address space and listen."""
        users = None if self._security is None else self._security.users
        server = Server(user_manager=None if users is None else _Users(users))  # type: ignore[arg-type]
        await server.init()
        server.set_endpoint(self.url)
        server.set_server_name("EMMA drive controller (simulator)")
        await server.set_application_uri("urn:emma:drive-sim")
        if self._security is not None:
            server.set_security_policy([ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt])
            await server.load_certificate(str(self._security.certificate))
            await server.load_private_key(str(self._security.private_key))
            if self._security.trust is not None:
                server.set_certificate_validator(await _validator(self._security.trust))
        else:
            server.set_security_policy([ua.SecurityPolicyType.NoSecurity])
        self._idx = await server.register_namespace(NAMESPACE)
        self._aspace = server.iserver.aspace
        await self._build(server)
        server.subscribe_server_callback(CallbackType.PreWrite, self._before)
        server.subscribe_server_callback(CallbackType.PreRead, self._before)
        server.subscribe_server_callback(CallbackType.PostWrite, self._after_write)
        await server.start()
        self._server = server
        self._tasks = [asyncio.create_task(self._cycle(), name="drive-cycle")]
        log.info("drive controller simulator at %s", self.url)

    async def stop(self) -> None:
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError):
                await task
        self._tasks = []
        if self._server is not None:
            await self._server.stop()
            self._server = None
        self._save()

    async def export_nodeset(self, path: Path) -> None:
        """The address space (our namespace) as a NodeSet2 XML file."""
        assert self._server is not None
        await self._server.export_xml_by_ns(str(path), [NAMESPACE])

    def _id(self, spec_id: str) -> ua.NodeId:
        return _node_id(spec_id, self._idx)

    async def _build(self, server: Server) -> None:
        idx = self._idx
        root = await server.nodes.objects.add_object(self._id(ROOT), ua.QualifiedName(ROOT, idx))
        await _describe(
            root, "The EMMA arm's drive controller: its setpoints, its feedback, its joints."
        )
        folders: dict[str, Any] = {ROOT: root}

        async def folder(path: str) -> Any:
            if path not in folders:
                parent = await folder(path.rsplit(".", 1)[0])
                name = path.rsplit(".", 1)[-1]
                folders[path] = await parent.add_object(self._id(path), ua.QualifiedName(name, idx))
            return folders[path]

        every: list[NodeSpec] = [*SETPOINTS, *FEEDBACK, *SIMULATION_STATE]
        for _, nodes in JOINTS:
            every.extend(nodes)
        lower, upper = np.degrees(self.model.lower), np.degrees(self.model.upper)
        speed = np.degrees(self.model.velocity_limits) * self.drives.settings.speed_factor
        for spec in every:
            parent = await folder(spec.id.rsplit(".", 1)[0])
            value = [_ZERO[spec.type]] * N_JOINTS if spec.array else _ZERO[spec.type]
            node = await parent.add_variable(
                self._id(spec.id),
                ua.QualifiedName(spec.name, idx),
                ua.Variant(value, _TYPES[spec.type]),
            )
            await _describe(node, spec.description)
            if spec.writer == "station":
                await node.set_writable()
            if spec.unit:
                joint = spec.id.split(".")[2] if ".Joints." in spec.id else None
                if joint is not None or spec.array:
                    await _analog(node, spec, joint, lower, upper, speed)
                else:
                    await node.add_property(
                        _node_id(f"{spec.id}.EngineeringUnits", idx),
                        ua.QualifiedName("EngineeringUnits", 0),
                        _eu(spec.unit),
                    )
            self._nodes[spec.id] = node.nodeid
        simulation = await folder(f"{ROOT}.Simulation")
        for name, description, arguments in METHODS:
            inputs = [
                ua.Argument(
                    Name=arg,
                    DataType=_node_id(getattr(ua.ObjectIds, kind)),
                    ValueRank=-1,
                    ArrayDimensions=[],
                    Description=ua.LocalizedText(arg),
                )
                for arg, kind in arguments
            ]
            method = await simulation.add_method(
                self._id(f"{ROOT}.Simulation.{name}"),
                ua.QualifiedName(name, idx),
                self._method(name),
                inputs,
                [ua.VariantType.String],
            )
            await _describe(method, description)
        self._write_now(
            f"{ROOT}.Simulation.WatchdogMs", self.drives.settings.watchdog_s * 1000, "Double"
        )
        self._refresh()
        self._mirror()

    # ------------------------------------------------------------------ every request

    async def _before(self, event: ServerItemCallback, _service: Any) -> None:
        """A Read or Write from a client: held while the link is stalled; a Read answers
        with the arm as it is now."""
        wait = self._stall_until - self._clock()
        if wait > 0:
            await asyncio.sleep(wait)
        if isinstance(event.request_params, ua.ReadParameters):
            self.drives.advance(self._clock())
            self._refresh()

    async def _after_write(self, event: ServerItemCallback, _service: Any) -> None:
        """A Write: when it holds the setpoint block's Sequence, the block is applied."""
        sequence = self._nodes[f"{ROOT}.Setpoints.Sequence"]
        written = {w.NodeId for w in event.request_params.NodesToWrite}
        if sequence not in written:
            return
        values = [self._read_now(spec.id) for spec in SETPOINTS]
        angles, velocities, enable, estop, seq = values
        if not (_twenty(angles) and _twenty(velocities)):
            log.warning("a setpoint block with arrays that are not 20 finite numbers: ignored")
            return
        setpoint = Setpoint(
            seq=int(seq),
            q=np.radians(np.asarray(angles, dtype=float)),
            dq=np.radians(np.asarray(velocities, dtype=float)),
            enable=bool(enable),
            estop=bool(estop),
        )
        self.drives.apply(setpoint, self._clock())
        self.setpoints_applied += 1  # the Read that follows refreshes the feedback block

    def _read_now(self, spec_id: str) -> Any:
        value = self._aspace.read_attribute_value(self._nodes[spec_id], ua.AttributeIds.Value)
        return None if value.Value is None else value.Value.Value

    def _write_now(self, spec_id: str, value: Any, kind: str) -> None:
        node = self._nodes[spec_id]
        attribute = self._aspace._nodes[node].attributes[ua.AttributeIds.Value]
        attribute.value = ua.DataValue(
            ua.Variant(value, _TYPES[kind]), SourceTimestamp=None, ServerTimestamp=None
        )

    def _refresh(self) -> None:
        """The feedback block from the drives as they are."""
        fb = self.drives.feedback()
        f = f"{ROOT}.Feedback."
        self._write_now(f + "Angles", np.degrees(fb.q).tolist(), "Double")
        self._write_now(f + "Velocities", np.degrees(fb.dq).tolist(), "Double")
        self._write_now(f + "Status", [int(v) for v in fb.status], "UInt16")
        self._write_now(f + "FaultCode", [int(v) for v in fb.fault], "UInt16")
        self._write_now(f + "Counter", fb.counter % 2**32, "UInt32")
        self._write_now(f + "Clock", fb.clock_s, "Double")
        self._write_now(f + "SequenceEcho", fb.seq_echo, "UInt32")
        self._write_now(f + "SequenceGaps", fb.gaps % 2**32, "UInt32")
        self._write_now(f + "Enabled", fb.enabled, "Boolean")
        self._write_now(f + "Brakes", fb.brakes, "Boolean")
        self._write_now(f + "StoppedWhy", fb.stopped_why, "String")
        seen = self.drives.estop_seen_at
        self._write_now(f"{ROOT}.Simulation.EStopSeenAt", 0.0 if seen is None else seen, "Double")

    def _mirror(self) -> None:
        """Each joint's analog items from the blocks."""
        fb = self.drives.feedback()
        command = np.degrees(self.drives.q_command)
        for j, (joint, _) in enumerate(JOINTS):
            base = f"{ROOT}.Joints.{joint}."
            self._write_now(base + "Setpoint", float(command[j]), "Double")
            self._write_now(base + "Measured", float(np.degrees(fb.q[j])), "Double")
            self._write_now(base + "Status", int(fb.status[j]), "UInt16")
            self._write_now(base + "FaultCode", int(fb.fault[j]), "UInt16")

    async def _cycle(self) -> None:
        next_mirror = next_save = self._clock()
        while True:
            await asyncio.sleep(CYCLE_S)
            now = self._clock()
            self.drives.tick(now)
            self._refresh()
            if now >= next_mirror:
                self._mirror()
                next_mirror = now + MIRROR_S
            if now >= next_save:
                with contextlib.suppress(OSError):
                    self._save()
                next_save = now + 0.5

    # ------------------------------------------------------------------ fault injection

    def _method(self, name: str) -> Callable[..., Any]:
        async def call(_parent: ua.NodeId, *arguments: ua.Variant) -> list[ua.Variant]:
            values = [a.Value for a in arguments]
            try:
                said = await self._inject(name, values)
            except (ConfigurationError, ValueError, TypeError, IndexError) as error:
                return [ua.Variant(f"refused: {error}", ua.VariantType.String)]
            log.warning("injected: %s", said)
            return [ua.Variant(said, ua.VariantType.String)]

        return call

    async def _inject(self, name: str, values: list[Any]) -> str:
        drives = self.drives
        if name == "InjectDriveFault":
            joint = JOINT_NAMES[joint_index(values[0])]
            code = int(values[1]) if len(values) > 1 and values[1] else 1
            drives.drive_fault(joint, code)
            return f"drive fault {code} on {joint}"
        if name == "FreezeEncoder":
            joint = JOINT_NAMES[joint_index(values[0])]
            drives.freeze_encoder(joint)
            return f"{joint}'s encoder frozen"
        if name == "Jam":
            joint = JOINT_NAMES[joint_index(values[0])]
            drives.jam(joint)
            return f"{joint} jammed"
        if name == "Release":
            drives.release()
            return "every injected fault released"
        if name == "StallLink":
            ms = float(values[0])
            if not (math.isfinite(ms) and 0 < ms <= 600_000):
                raise ValueError(f"Milliseconds must be 1 to 600000; got {values[0]}")
            self._stall_until = self._clock() + ms / 1000
            return f"the link stalls for {ms:.0f} ms"
        if name == "Restart":
            asyncio.get_running_loop().call_later(
                0.05, lambda: asyncio.ensure_future(self.restart())
            )
            return "restarting"
        raise ValueError(f"no method {name}")

    async def restart(self) -> None:
        """The drive controller restarts: every connection is dropped, its software starts
        from zero; the arm stays where it is."""
        if self._restarting:
            return
        self._restarting = True
        try:
            await self.stop()
            self.drives.restart(self._clock())
            await self.start()
        finally:
            self._restarting = False


class _Users:
    """asyncua's user manager over a name -> password mapping."""

    def __init__(self, users: dict[str, str]) -> None:
        self._users = users

    def get_user(self, iserver: Any, username: str | None = None, password: str | None = None,
                 certificate: Any = None) -> Any:  # fmt: skip
        import hmac

        from asyncua.crypto.permission_rules import User, UserRole

        if username is None or password is None:
            return None
        expected = self._users.get(username)
        if expected is None or not hmac.compare_digest(expected.encode(), password.encode()):
            return None
        return User(role=UserRole.User, name=username)


async def _validator(trust: Path) -> Any:
    """Only client certificates found in `trust` (a certificate or a folder of them)."""
    from asyncua.crypto.truststore import TrustStore
    from asyncua.crypto.validator import CertificateValidator, CertificateValidatorOptions

    if trust.is_file():  # asyncua's store reads folders: a folder of this one certificate
        import shutil
        import tempfile

        folder = Path(tempfile.mkdtemp(prefix="emma-drive-trust-"))
        shutil.copy(trust, folder / trust.name)
        trust = folder
    store = TrustStore([trust], [])
    try:
        await store.load()
    except ValueError as error:
        raise ValueError(f"--trust {trust}: no certificate there ({error})") from None
    options = (
        CertificateValidatorOptions.TRUSTED_VALIDATION | CertificateValidatorOptions.PEER_CLIENT
    )
    return CertificateValidator(options, store)


def _node_id(identifier: str | int, namespace: int = 0) -> ua.NodeId:
    """A NodeId (asyncua's annotations want its own integer and string classes)."""
    return ua.NodeId(identifier, namespace)  # type: ignore[arg-type]


def _twenty(values: Any) -> bool:
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        return False
    return array.shape == (N_JOINTS,) and bool(np.all(np.isfinite(array)))


def _eu(unit: str) -> ua.EUInformation:
    display, unit_id, description = UNITS[unit]
    return ua.EUInformation(
        NamespaceUri=UNITS_NAMESPACE,
        UnitId=unit_id,
        DisplayName=ua.LocalizedText(display),
        Description=ua.LocalizedText(description),
    )


async def _describe(node: Any, text: str) -> None:
    await node.write_attribute(
        ua.AttributeIds.Description, ua.DataValue(ua.Variant(ua.LocalizedText(text)))
    )


async def _analog(
    node: Any,
    spec: NodeSpec,
    joint: str | None,
    lower: np.ndarray,
    upper: np.ndarray,
    speed: np.ndarray,
) -> None:
    """An analog item: its type, engineering units and range (a joint's own, or the
    widest over the joints for an array)."""
    idx = node.nodeid.NamespaceIndex
    await node.delete_reference(
        _node_id(ua.ObjectIds.BaseDataVariableType), ua.ObjectIds.HasTypeDefinition
    )
    await node.add_reference(_node_id(ua.ObjectIds.AnalogItemType), ua.ObjectIds.HasTypeDefinition)
    if spec.unit == "deg":
        low, high = (
            (lower, upper)
            if joint is None
            else (lower[JOINT_NAMES.index(joint)], upper[JOINT_NAMES.index(joint)])
        )
    else:
        low, high = -speed, speed
    await node.add_property(
        _node_id(f"{spec.id}.EURange", idx),
        ua.QualifiedName("EURange", 0),
        ua.Range(Low=float(np.min(low)), High=float(np.max(high))),
    )
    await node.add_property(
        _node_id(f"{spec.id}.EngineeringUnits", idx),
        ua.QualifiedName("EngineeringUnits", 0),
        _eu(spec.unit),
    )
