"""The limiter's kernel sees one array type whatever brought the model: a model pickled to
the controller process (a new world) must not compile another signature there, with the
GIL held, while the tick waits."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from emma import default_model
from emma.arm.spec import N_INDEPENDENT
from emma.motion import limiter as limiter_module
from emma.motion.limiter import Limiter


def _step(limiter: Limiter) -> None:
    q = np.zeros(N_INDEPENDENT)
    q[1:4] = 0.3
    limiter._candidates(q, np.zeros(N_INDEPENDENT), np.full((2, N_INDEPENDENT), 0.01))


def test_fresh_and_pickled_models_give_the_kernel_one_signature() -> None:
    kernel = limiter_module._candidates_kernel
    if not hasattr(kernel, "signatures"):
        pytest.skip("numba is off: no signatures to compare")
    fresh = default_model()
    _step(Limiter(fresh, 0.02))
    before = set(kernel.signatures)
    warmed = default_model()
    _ = warmed.independent_lower, warmed.independent_velocity_limits  # cached, then pickled
    for model in (pickle.loads(pickle.dumps(fresh)), pickle.loads(pickle.dumps(warmed))):
        limiter = Limiter(model, 0.02)
        assert all(
            not a.flags.writeable for a in (limiter.lower, limiter.upper, limiter.velocity_limits)
        )
        _step(limiter)
    assert set(kernel.signatures) == before
