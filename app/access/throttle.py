"""Sign-in back-off: failed sign-ins are limited per user and per client, with windows that
grow (a minute, an hour, a day), so that guessing passwords costs a guesser hours, not the
station its CPU: a throttled attempt is answered at once, before any password is hashed.

Counted with `limits` (moving windows in memory; the station's one process counts them):

- per user name, failed attempts from anywhere: `USER_LIMITS`;
- per client address, failed attempts for any name: `CLIENT_LIMITS`;
- per client address, every attempt (a password hash each): `ATTEMPT_LIMITS`.

A success clears the user's and the client's failures. Locking a user out is a way to
annoy them (anyone may fail their name on purpose): the limits are set so that a person
who mistypes is never throttled, and the printed login URL of `emma serve` always works.

    throttle = SignInThrottle()
    throttle.check("ana", "10.0.0.7")        # SignInThrottledError with retry_after_s
    throttle.failed("ana", "10.0.0.7"); throttle.succeeded("ana", "10.0.0.7")
"""

from __future__ import annotations

import math
import threading
import time

from limits import RateLimitItem, parse_many
from limits.storage import MemoryStorage
from limits.strategies import MovingWindowRateLimiter

from app.errors import SignInThrottledError

USER_LIMITS = "5/minute;20/hour;100/day"
CLIENT_LIMITS = "10/minute;50/hour;300/day"
ATTEMPT_LIMITS = "30/minute;600/hour"
REPORT_EVERY_S = 60.0
"""A throttled (user, client) is recorded in the audit trail at most this often."""


class SignInThrottle:
    """Failed sign-ins by user and by client, and every attempt by client."""

    def __init__(
        self,
        *,
        user_limits: str = USER_LIMITS,
        client_limits: str = CLIENT_LIMITS,
        attempt_limits: str = ATTEMPT_LIMITS,
    ) -> None:
        self._limiter = MovingWindowRateLimiter(MemoryStorage())
        self._rules: tuple[tuple[str, list[RateLimitItem]], ...] = (
            ("user", parse_many(user_limits)),
            ("client", parse_many(client_limits)),
            ("attempt", parse_many(attempt_limits)),
        )
        self._lock = threading.Lock()
        self._reported: dict[tuple[str, str], tuple[float, int]] = {}
        self.throttled = 0
        """Attempts answered without a check (for the benchmark and the log)."""

    def _keys(self, user: str, client: str) -> dict[str, str]:
        return {"user": user.lower()[:64], "client": client, "attempt": client}

    def check(self, user: str, client: str) -> None:
        """Raise `SignInThrottledError` (with the wait) if this attempt must not be tried;
        else count it as an attempt of `client`."""
        keys = self._keys(user, client)
        with self._lock:
            wait = 0.0
            for kind, limits in self._rules:
                for limit in limits:
                    if not self._limiter.test(limit, kind, keys[kind]):
                        stats = self._limiter.get_window_stats(limit, kind, keys[kind])
                        wait = max(wait, stats.reset_time - time.time())
            if wait > 0.0:
                self.throttled += 1
                error = SignInThrottledError(
                    "too many sign-in attempts for this user or from this address: try "
                    f"again in {math.ceil(wait)} s",
                    retry_after_s=max(1.0, wait),
                )
                error.unreported = self._unreported(keys["user"], client)
                raise error
            for limit in self._rules[2][1]:
                self._limiter.hit(limit, "attempt", keys["attempt"])

    def _unreported(self, user: str, client: str) -> int | None:
        """How many throttled attempts of (user, client) went unrecorded since the last
        record, when it is time to record one (the first, then once a minute); else
        None. A guesser's thousands of refusals become a few records, not thousands."""
        now = time.monotonic()
        last, suppressed = self._reported.get((user, client), (-math.inf, 0))
        if now - last >= REPORT_EVERY_S:
            self._reported[(user, client)] = (now, 0)
            if len(self._reported) > 10_000:  # a guesser with many names: forget the oldest
                self._reported.pop(next(iter(self._reported)))
            return suppressed
        self._reported[(user, client)] = (last, suppressed + 1)
        return None

    def failed(self, user: str, client: str) -> None:
        """Count a failed attempt against the user and the client."""
        keys = self._keys(user, client)
        with self._lock:
            for kind, limits in self._rules[:2]:
                for limit in limits:
                    self._limiter.hit(limit, kind, keys[kind])

    def succeeded(self, user: str, client: str) -> None:
        """A good password: the user's and the client's failures are forgotten."""
        keys = self._keys(user, client)
        with self._lock:
            for kind, limits in self._rules[:2]:
                for limit in limits:
                    self._limiter.clear(limit, kind, keys[kind])
