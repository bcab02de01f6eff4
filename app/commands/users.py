"""`emma users`: the station's users and their bearer tokens.

    emma users add ana --role operator        # asks for the password twice
    emma users add scada --role operator --no-password   # tokens only
    emma users list | passwd NAME | role NAME ROLE | remove NAME
    emma users token NAME [--label L]         # prints a new token once
    emma users tokens [NAME] | revoke TOKEN_ID

Works on `<data>/station.sqlite3` (`--data`, default as `emma serve`), also while the
station runs. Passwords are read from the terminal, or from standard input with
`--password-stdin`; never from the command line (`ps` shows it to every local user).
"""

from __future__ import annotations

import argparse
import getpass
import sys
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from app.access.roles import ROLES


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "users",
        help="manage the station's users and bearer tokens",
        description="Users, roles (viewer < operator < engineer < admin) and bearer tokens.",
    )
    parser.add_argument("--data", type=Path, default=None, help="the station's data folder")
    actions = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    add = actions.add_parser("add", help="add a user")
    add.add_argument("name")
    add.add_argument("--role", required=True, choices=ROLES)
    add.add_argument("--no-password", action="store_true", help="tokens only, no sign-in")
    add.add_argument("--password-stdin", action="store_true", help="read the password")
    actions.add_parser("list", help="list the users")
    passwd = actions.add_parser("passwd", help="set a user's password (ends their sessions)")
    passwd.add_argument("name")
    passwd.add_argument("--password-stdin", action="store_true")
    role = actions.add_parser("role", help="change a user's role")
    role.add_argument("name")
    role.add_argument("role", choices=ROLES)
    remove = actions.add_parser("remove", help="remove a user, their tokens and sessions")
    remove.add_argument("name")
    token = actions.add_parser("token", help="make a bearer token (printed once)")
    token.add_argument("name")
    token.add_argument("--label", default="", help="what the token is for")
    tokens = actions.add_parser("tokens", help="list tokens (never the tokens themselves)")
    tokens.add_argument("name", nargs="?")
    revoke = actions.add_parser("revoke", help="revoke a token by its id")
    revoke.add_argument("token_id")
    parser.set_defaults(handler=run)


def _password(args: argparse.Namespace) -> str:
    if args.password_stdin:
        return sys.stdin.readline().rstrip("\n")
    first = getpass.getpass("password: ")
    if getpass.getpass("again: ") != first:
        raise SystemExit("emma users: the passwords differ; nothing changed")
    return first


READ_ONLY = frozenset({"list", "tokens"})
"""Actions that change nothing (and are not recorded)."""


def run(args: argparse.Namespace) -> int:
    from app.access.audit import AuditTrail, AuditUnavailableError
    from app.access.roles import local_admin
    from app.access.store import AccessStore
    from app.data_folder import secure_data_folder
    from app.errors import UserError
    from app.settings import load_settings

    data = args.data if args.data is not None else load_settings().data
    secure_data_folder(Path(data))
    store = AccessStore(Path(data) / "station.sqlite3")
    trail = AuditTrail(Path(data))
    actor = local_admin()
    request: int | None = None
    try:
        if args.action not in READ_ONLY:
            # Written ahead: a change the trail cannot record is not made.
            params = {"action": args.action, "user": getattr(args, "name", None)}
            request = trail.append("users", actor, "cli", params, outcome="requested")
        done = _act(args, store)
        if done is not None:
            trail.record("users", actor, "cli", {**done, "request": request})
        return 0
    except AuditUnavailableError as error:
        print(f"emma users: nothing changed: {error}", file=sys.stderr)
        return 2
    except UserError as error:
        if request is not None:
            trail.record("users", actor, "cli", {"action": args.action, "request": request},
                         outcome="refused", reason=str(error))  # fmt: skip
        print(f"emma users: {error}", file=sys.stderr)
        return 2
    finally:
        trail.flush()
        trail.close()
        store.close()


def _act(args: argparse.Namespace, store: Any) -> dict[str, Any] | None:
    """Do `args.action`; the audit record's parameters when it changed something."""
    action = args.action
    if action == "add":
        password = None if args.no_password else _password(args)
        user = store.add_user(args.name, args.role, password)
        print(f"added {user.name} ({user.role})")
        return {"action": "add", "user": user.name, "role": user.role}
    if action == "list":
        for user in store.users():
            print(f"{user.name}\t{user.role}")
        return None
    if action == "passwd":
        store.set_password(args.name, _password(args))
        print(f"password of {args.name} changed; their sessions ended")
        return {"action": "passwd", "user": args.name}
    if action == "role":
        store.set_role(args.name, args.role)
        print(f"{args.name} is now {args.role}")
        return {"action": "role", "user": args.name, "role": args.role}
    if action == "remove":
        store.remove_user(args.name)
        print(f"removed {args.name}, their tokens and sessions")
        return {"action": "remove", "user": args.name}
    if action == "token":
        token = store.create_token(args.name, label=args.label)
        print(token)
        print("(shown once: keep it; send it as 'Authorization: Bearer <token>')", file=sys.stderr)
        return {"action": "token", "user": args.name, "label": args.label}
    if action == "tokens":
        for info in store.tokens(args.name):
            used = "never" if info.last_used_at is None else _when(info.last_used_at)
            print(f"{info.id}\t{info.user}\t{info.label or '-'}\tmade {_when(info.created_at)}"
                  f"\tused {used}")  # fmt: skip
        return None
    store.revoke_token(args.token_id)
    print(f"token {args.token_id} revoked")
    return {"action": "revoke", "token": args.token_id}


def _when(t: float) -> str:
    return datetime.fromtimestamp(t, UTC).isoformat(timespec="seconds")
