"""Who may do what: the four roles, the station's actions, and one policy for the UI and
the API alike.

    viewer < operator < engineer < admin

A viewer watches and may press E-STOP; an operator also takes control, commands motion and
resets a stop; an engineer also manages tables, training jobs and the world model and
reads the audit trail and the flight recordings; an admin also manages users. The e-stop
is open to anyone who can reach the station, signed in or not: a stop is never refused
for a missing credential.

    identity = Identity("ana", "operator", via="session", client="browser-3")
    require(identity, "motion")        # AccessDeniedError / SignInRequiredError, or None
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import Literal

from app.errors import AccessDeniedError, SignInRequiredError, UserError

Role = Literal["viewer", "operator", "engineer", "admin"]
ROLES: tuple[Role, ...] = ("viewer", "operator", "engineer", "admin")

Action = Literal[
    "watch",
    "estop",
    "control",
    "motion",
    "reset",
    "tables",
    "training",
    "world",
    "audit",
    "recordings",
    "users",
]

POLICY: dict[Action, Role | None] = {
    "watch": "viewer",  # the scene, the state, tables, jobs: reads
    "estop": None,  # anyone, signed in or not
    "control": "operator",  # take, ask for, release, decline control
    "motion": "operator",  # mode, target, joints, speed
    "reset": "operator",
    "tables": "engineer",  # activate a table
    "training": "engineer",  # start and cancel training jobs
    "world": "engineer",
    "audit": "engineer",
    "recordings": "engineer",  # the flight recorder's files
    "users": "admin",
}
"""The least role of each action (None: anyone, even without a sign-in)."""

ACTION_WORDS: dict[Action, str] = {
    "watch": "watching the station",
    "estop": "the e-stop",
    "control": "taking control",
    "motion": "commanding motion",
    "reset": "resetting a stop",
    "tables": "activating tables",
    "training": "training jobs",
    "world": "changing the world model",
    "audit": "reading the audit trail",
    "recordings": "reading the flight recordings",
    "users": "managing users",
}

Via = Literal["session", "token", "anonymous", "cli"]


@dataclass(frozen=True)
class Identity:
    """Who sent a request: user and role (None when not signed in), how they proved it
    (a session cookie, a bearer token, nothing; "cli" for local commands), and the client
    (a browser id, a token's id)."""

    user: str | None
    role: Role | None
    via: Via = "anonymous"
    client: str | None = None
    credential: str | None = field(default=None, repr=False, compare=False)
    """What it proved itself with, to check again on each command (`Gate.recheck`): the
    session's id or the token's id. Kept in memory only, never recorded."""

    @property
    def signed_in(self) -> bool:
        return self.user is not None and self.role is not None

    def describe(self) -> str:
        """For messages and stop reasons: "ana (operator)" or "someone not signed in"."""
        return f"{self.user} ({self.role})" if self.signed_in else "someone not signed in"

    def key(self) -> str:
        """Whose this is, for the station's own bookkeeping (a replay, a jog): how it proved
        itself and its credential (the session's or the token's), hashed; else the user."""
        proof = self.credential or self.user or ""
        return f"{self.via}:{hashlib.sha256(proof.encode()).hexdigest()[:16]}"


ANONYMOUS = Identity(None, None)


def rank(role: Role | None) -> int:
    """0 for no role, then 1 (viewer) to 4 (admin)."""
    return 0 if role is None else ROLES.index(role) + 1


def allowed(identity: Identity, action: Action) -> bool:
    """Whether `identity` may do `action`."""
    least = POLICY[action]
    return least is None or rank(identity.role) >= rank(least)


def refusal(identity: Identity, action: Action) -> str | None:
    """Why `identity` may not do `action` (the same sentence in the UI and the API), or
    None when it may."""
    if allowed(identity, action):
        return None
    least = POLICY[action]
    if not identity.signed_in:
        return f"{ACTION_WORDS[action]} needs a signed-in {least} or higher: sign in first"
    return (
        f"{ACTION_WORDS[action]} needs the role {least} or higher; {identity.user} is "
        f"{identity.role}"
    )


def require(identity: Identity, action: Action, why: str | None = None) -> None:
    """Raise `SignInRequiredError` (401) or `AccessDeniedError` (403) unless allowed
    (`why`: the words to raise with, when the caller has them already)."""
    if allowed(identity, action):
        return
    why = why or refusal(identity, action)
    if not identity.signed_in:
        raise SignInRequiredError(why)
    raise AccessDeniedError(why)


def check_role(role: str) -> Role:
    """`role` if it is one of ROLES, else `UserError` naming them."""
    if role not in ROLES:
        raise UserError(f"role {role!r} is not one of {', '.join(ROLES)}")
    return role


def local_admin() -> Identity:
    """Whoever runs a command on the station's machine (`emma users`, `emma serve`'s
    flags): the admin of its data folder, named by their login."""
    import getpass

    try:
        name = getpass.getuser()
    except (KeyError, OSError):
        name = "local"
    return Identity(name, "admin", "cli", "shell")
