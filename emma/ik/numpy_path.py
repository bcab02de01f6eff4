"""The IK's solve in numpy, for when numba is off (a part of `TableIK`): the same steps as
`emma.ik._ik_kernels.solve_kernel`, over a batch.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from emma.ik._ik_kernels import (
    CHECK_OK,
    CONVERGED_FT,
    R_ILLEGAL,
    R_OK,
    R_OUT,
    R_PARTIAL,
    R_REFINE_ILLEGAL,
    R_SEAM,
    R_TOLERANCE,
    STATUS_EXTRAPOLATED,
    STATUS_OUTSIDE,
    STATUS_PARTIAL,
    STATUS_SEAM,
)
from emma.ik._numpy import _beyond_numpy, _check_numpy, _interpolate_numpy, _refine_numpy, _turned
from emma.ik.answers import _Raw
from emma.ik.cells import expand_q10
from emma.ik.region import Region


class NumpyPath(Region):
    """`TableIK`'s solve without numba (`EMMA_NUMBA=0`, or asked for)."""

    # What TableIK gives this part, beyond what it gives `Region`.
    _tolerance_ft: float
    _refine_args: tuple[Any, ...]

    def _place_numpy(
        self, raw10: np.ndarray, p: np.ndarray, mast: np.ndarray, offset: np.ndarray
    ) -> np.ndarray:
        """Numpy version of `_ik_kernels._place` over a batch."""
        if self._plane:
            raw10[:, 0] = _turned(raw10[:, 0], mast if len(mast) else np.arctan2(p[:, 1], p[:, 0]))
        return raw10 + offset if len(offset) else raw10

    def _answer_numpy(
        self,
        p: np.ndarray,
        raw10: np.ndarray,
        inside: np.ndarray,
        refine: bool,
        layer_share: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Numpy version of `_ik_kernels._answer` over a batch: q10, tcp, code, error
        (layer_share: the edge layer's share of each interpolation, `_interpolate_numpy`)."""
        q10 = raw10
        share = layer_share if self._plane else None
        if refine:
            q10 = np.zeros_like(raw10)
            q10[inside] = _refine_numpy(
                self._model,
                p[inside],
                raw10[inside],
                self._refine_args,
                layer_share=None if share is None else share[inside],
            )
        tcp, code = _check_numpy(self._model, expand_q10(q10))
        error = np.linalg.norm(tcp - p, axis=-1)
        extra, retry_ft = self._refine_args[9:11]
        retry = np.flatnonzero(inside & (error > retry_ft) & bool(refine and extra))
        if len(retry):
            q10[retry] = _refine_numpy(
                self._model,
                p[retry],
                raw10[retry],
                self._refine_args,
                q_start=q10[retry],
                iterations=extra,
                stop_ft=CONVERGED_FT,
                layer_share=None if share is None else share[retry],
            )
            tcp[retry], code[retry] = _check_numpy(self._model, expand_q10(q10[retry]))
            error[retry] = np.linalg.norm(tcp[retry] - p[retry], axis=-1)
        return q10, tcp, code, error

    def _run_numpy(self, p: np.ndarray, mast: np.ndarray, offset: np.ndarray, refine: bool) -> _Raw:
        """Numpy version of `_ik_kernels.solve_kernel`."""
        coords = self._coords(p)
        raw10, status, used, share = _interpolate_numpy(self._cells, coords, not self._plane)
        raw10 = self._place_numpy(raw10, p, mast, offset)
        inside = status != STATUS_OUTSIDE
        raw10[~inside] = 0.0
        q10, tcp, code, error = self._answer_numpy(p, raw10, inside, refine, share)
        retry_ft = self._refine_args[10]
        pending = refine & (status == STATUS_SEAM) & ~((code == CHECK_OK) & (error <= retry_ft))
        tried = used
        while pending.any():
            # See solve_kernel: the next branch of a seam cell where one gave no answer.
            index = np.flatnonzero(pending)
            alt10, _, alt_used, alt_share = _interpolate_numpy(
                self._cells, coords[index], not self._plane, tried[index]
            )
            left = alt_used != 0
            index, alt10, alt_used = index[left], alt10[left], alt_used[left]
            alt_share = alt_share[left]
            tried[index] |= alt_used
            alt10 = self._place_numpy(
                alt10,
                p[index],
                mast[index] if len(mast) else mast,
                offset[index] if len(offset) else offset,
            )
            alt = self._answer_numpy(
                p[index], alt10, np.ones(len(index), dtype=bool), refine, alt_share
            )
            good = (alt[2] == CHECK_OK) & (alt[3] <= retry_ft)
            taken = index[good]
            raw10[taken] = alt10[good]
            for whole, part in zip((q10, tcp, code, error), alt, strict=True):
                whole[taken] = part[good]
            pending[:] = False
            pending[index[~good]] = True
        q = expand_q10(q10)
        raw_q = expand_q10(raw10)
        raw_code = np.zeros_like(code)
        illegal = code != CHECK_OK
        if refine and illegal.any():
            raw_code[illegal] = _check_numpy(self._model, raw_q[illegal])[1]
        reason = np.full(len(p), R_OK, dtype=np.int8)
        reason[error > self._tolerance_ft] = R_TOLERANCE
        reason[(error > self._tolerance_ft) & (status == STATUS_PARTIAL)] = R_PARTIAL
        reason[(error > self._tolerance_ft) & (status == STATUS_SEAM)] = R_SEAM
        reason[illegal] = np.where(
            refine & (raw_code[illegal] == CHECK_OK), R_REFINE_ILLEGAL, R_ILLEGAL
        )
        reason[~inside] = R_OUT
        tcp[~inside] = 0.0
        error[~inside] = np.inf
        status[inside & _beyond_numpy(self._cells, coords)] = STATUS_EXTRAPOLATED
        return _Raw(q, raw_q, tcp, error, status, reason)
