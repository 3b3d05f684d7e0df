"""Local-linear map (LLM) inverse estimate g(psi*) of Sec. III-D.

    g(psi*) = 1/n(psi*) * sum_k b(z_k) * g_k(z_k),   z_k = (psi* - p_k) / d
    b(z) = exp(-||z||^2),  n(psi*) = sum_k b(z_k),   g_k(z) = W_k z + o_k

(the paper's "soft-max" of Gaussian responsibilities with radius d). Note the local functions act on
the *normalised* offset z_k, exactly as written in Sec. III-D; the Jacobian with respect to psi* is
therefore J = dg/dpsi* = (1/d) [sum_k r_k W_k - 2 sum_k r_k g_k(z_k) (z_k - zbar)^T], with
responsibilities r_k = b(z_k)/n and zbar = sum_k r_k z_k.

Insertion (Sec. III-D): when a training input is at least d from every prototype, a prototype
p = psi is added with o = g(psi) and W = d * J(psi) (the Jacobian in the local, normalised input
coordinates), so that neither g(psi) nor its Jacobian at psi change.

Learning (Sec. III-D): one step of online gradient descent with rate eta on
E_w^Q = w * ||q - g(psi)||^2:  o_k += 2 eta w r_k e,  W_k += 2 eta w r_k e z_k^T,  e = q - g(psi).

Responsibilities: b_k = exp(-||z_k||^2) directly; only when their sum is below 1e-290 (far from
every prototype) is the minimum squared distance subtracted before exp, which gives the same
soft-max but never underflows to 0/0.
"""

from __future__ import annotations

import math
import zipfile
from pathlib import Path
from typing import BinaryIO

import numpy as np
from numpy.typing import ArrayLike, NDArray

_FORMAT = "bha-llm-v1"
RADIUS_MIN = 1e-6  # smallest d [psi units]: below it (psi / d)^2 overflows long before d = 1e-300 and every sample is a prototype
VALUE_MAX = 1e6  # largest magnitude of a loaded map's numbers (lengths in m, psi in m and rad): g stays finite, without warnings
_TINY = 1e-290  # below this soft-max normaliser the exponents are shifted (b would lose digits, then underflow)
_EXP_MINUS_ONE = math.exp(-1.0)  # b(z) at ||z|| = 1, i.e. at distance d
_max, _sum = np.maximum.reduce, np.add.reduce  # the ufunc reductions without ndarray.max/sum's Python wrappers
_STATE_FORMAT = "bha-llm-state-v1"


def _vec(v: ArrayLike, name: str, n: int) -> NDArray[np.float64]:
    try:
        arr = np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: cannot be converted to a float array ({exc})") from None
    if arr.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or inf")
    return arr


class LocalLinearMap:
    """The inverse estimate g: psi (n_in,) -> q (n_out,) as a growing local-linear map.

    Storage, laid out for the per-sample hot loop (where numpy's per-call cost, not the arithmetic,
    sets the price at ~100 prototypes, so every step is one call on long contiguous rows):
    prototypes transposed, P^T (n_in, K); the local functions as one matrix A^T (n_out, (n_in + 1) K)
    whose column j K + k holds column j of [W_k, o_k] (component-major: the z_j coefficients of all
    models, then all offsets); then g(psi) = A^T vec(rows) with rows (n_in + 1, K) = [r z^T; r] is one
    matrix-vector product and a gradient step one rank-1 update.

    Args:
        center: (n_in,) first prototype p_1, e.g. psi(f(q_home)) (Sec. III-D).
        offset: (n_out,) its output o_1, e.g. q_home; W_1 = 0, so g = q_home initially (Sec. III-A).
        radius: d, the local learning distance (Table II: 0.1).
    """

    kind = "llm"  # name in bha.learning.regressor.REGRESSORS

    def __init__(self, center: ArrayLike, offset: ArrayLike, radius: float = 0.1) -> None:
        c = np.asarray(center, dtype=np.float64)
        o = np.asarray(offset, dtype=np.float64)
        if c.ndim != 1 or c.size < 1 or not np.all(np.isfinite(c)):
            raise ValueError(f"center: need a finite 1-D vector, got shape {c.shape}")
        if o.ndim != 1 or o.size < 1 or not np.all(np.isfinite(o)):
            raise ValueError(f"offset: need a finite 1-D vector, got shape {o.shape}")
        if not (isinstance(radius, (int, float)) and math.isfinite(radius) and radius >= RADIUS_MIN):
            raise ValueError(f"radius: need a finite d >= {RADIUS_MIN:g}, got {radius}")
        self.n_in = int(c.size)
        self.n_out = int(o.size)
        self.radius = float(radius)
        self._inv_d = 1.0 / self.radius
        self._alloc()
        self._append(c, o, np.zeros((self.n_out, self.n_in)))

    # -- storage -------------------------------------------------------------------------------------
    def _alloc(self) -> None:
        """Empty storage (size 0). The arrays always have exactly the map's size: numpy's strided
        (non-contiguous) loops cost ~4x contiguous ones, and re-allocating at each of the ~100
        insertions of a run costs nothing measurable."""
        self._PT = np.zeros((self.n_in, 0))  # p_k as columns
        self._AT = np.zeros((self.n_out, 0))  # [W_k, o_k], component-major columns
        self._minus_ones = -np.ones(self.n_in)
        self._set_size(0)

    def _set_size(self, k: int) -> None:
        """Set the number of prototypes (the stored arrays must have it) and size the work buffers.

        The buffers hold two inputs (:meth:`update_predict`); one input uses the first row of each."""
        ni, w = self.n_in, self.n_in + 1
        self.size = k
        self._PTd = self._PT * self._inv_d  # p_k / d
        self._zT2 = np.zeros((2, ni, k))  # work: z_k as columns, per input
        self._sq2 = np.zeros((2, ni, k))  # work: z_k^2
        self._s2 = np.zeros((2, k))  # work: ||z_k||^2, then b_k
        self._R2 = np.zeros((2, w, k))  # work: rows [r z^T; r] per input
        self._R2f = self._R2.reshape(2, w * k)
        self._zT, self._sq, self._s = self._zT2[0], self._sq2[0], self._s2[0]
        self._Rz, self._Rr = self._R2[0, :ni], self._R2[0, ni]  # (n_in, K) r_k z_k, (K,) r_k: contiguous
        self._Rf, self._Rrow = self._R2f[0], self._R2f[0:1]  # vec(rows) (w K,) and as a (1, w K) row
        self._psi2 = np.zeros((2, ni, 1))  # work: the two inputs / d as columns
        self._x0, self._x1 = self._psi2[0, :, 0], self._psi2[1, :, 0]  # each input's column
        self._n2 = np.zeros((2, 1))  # work: the two soft-max normalisers, then their inverses
        self._R2r = self._R2[:, ni]  # (2, K) r per input
        self._R2r3 = self._R2r[:, None, :]  # the same as (2, 1, K), to scale z
        self._R2z = self._R2[:, :ni]  # (2, n_in, K) r z per input
        self._T = np.zeros((self.n_out, k * w))  # work: the rank-1 gradient step

    # Work buffers and views into them (made by _set_size). A copy or pickle must not carry them:
    # copy.deepcopy copies every array on its own, so the views would no longer see their buffers.
    _WORK = ("_PTd", "_zT2", "_sq2", "_s2", "_R2", "_R2f", "_zT", "_sq", "_s", "_Rz", "_Rr", "_Rf", "_Rrow",
             "_psi2", "_x0", "_x1", "_n2", "_R2r", "_R2r3", "_R2z", "_T")

    def __getstate__(self) -> dict[str, object]:
        return {k: v for k, v in self.__dict__.items() if k not in self._WORK}

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        self._set_size(self.size)

    def _blocks(self) -> NDArray[np.float64]:
        """(K, n_in + 1, n_out) blocks [W_k^T; o_k^T] (a copy)."""
        return np.ascontiguousarray(self._AT.reshape(self.n_out, self.n_in + 1, self.size).transpose(2, 1, 0))

    def _set_blocks(self, P: NDArray[np.float64], blocks: NDArray[np.float64]) -> None:
        """Replace all prototypes (K, n_in) and blocks (K, n_in + 1, n_out)."""
        k = P.shape[0]
        self._PT = np.ascontiguousarray(P.T, dtype=np.float64)
        self._AT = np.ascontiguousarray(np.asarray(blocks, dtype=np.float64).transpose(2, 1, 0).reshape(self.n_out, (self.n_in + 1) * k))
        self._set_size(k)

    @property
    def parameters(self) -> NDArray[np.float64]:
        """(n_out, n_in + 1, K) all [W_k, o_k] as one array: a view of the map's storage, not to be written."""
        return self._AT.reshape(self.n_out, self.n_in + 1, self.size)

    def with_parameters(self, parameters: NDArray[np.float64]) -> "LocalLinearMap":
        """A plain local-linear map with this map's prototypes and radius and ``parameters`` (as :attr:`parameters`)."""
        A = np.asarray(parameters, dtype=np.float64)
        if A.shape != (self.n_out, self.n_in + 1, self.size) or not np.all(np.isfinite(A)):
            raise ValueError(f"parameters: need a finite {(self.n_out, self.n_in + 1, self.size)} array, got shape {A.shape}")
        g = LocalLinearMap(self._PT[:, 0], np.zeros(self.n_out), radius=self.radius)
        g._set_blocks(self.prototypes, A.transpose(2, 1, 0))
        return g

    @property
    def prototypes(self) -> NDArray[np.float64]:
        """(K, n_in) prototype centres p_k (a copy)."""
        return np.ascontiguousarray(self._PT.T)

    @property
    def weights(self) -> NDArray[np.float64]:
        """(K, n_out, n_in) local weight matrices W_k (a copy)."""
        return np.ascontiguousarray(np.transpose(self._blocks()[:, : self.n_in, :], (0, 2, 1)))

    @property
    def offsets(self) -> NDArray[np.float64]:
        """(K, n_out) local offsets o_k (a copy)."""
        return self._blocks()[:, self.n_in, :].copy()

    # -- evaluation ----------------------------------------------------------------------------------
    def _local(self, psi: NDArray[np.float64], test_far: bool = False):
        """For one input psi (n_in,): z^T (n_in, K), r (K,), rows [r z^T; r] (n_in+1, K), g (n_out,),
        and (if ``test_far``, else False) whether psi is at least d from every prototype. z, r and
        the rows are views of work buffers that the next call overwrites."""
        z = np.subtract(psi[:, None] * self._inv_d, self._PTd, out=self._zT)  # z_k = psi / d - p_k / d
        s = np.dot(self._minus_ones, np.multiply(z, z, out=self._sq), out=self._s)  # -||z_k||^2
        b = np.exp(s, out=s)  # b(z_k)
        far = test_far and bool(_max(b) <= _EXP_MINUS_ONE)  # ||psi - p_k||^2 / d^2 >= 1 for all k
        n = _sum(b)
        if not n > _TINY:  # far from every prototype: shift the exponents so that b never underflows to 0/0
            s = np.dot(self._minus_ones, self._sq, out=self._s)
            b = np.exp(np.subtract(s, _max(s), out=s), out=s)
            n = _sum(b)
        r = np.multiply(b, 1.0 / n, out=self._Rr)  # r_k = b_k / n(psi), the rows' last line
        np.multiply(z, r, out=self._Rz)
        g = self._AT @ self._Rf
        return z, r, self._R2[0], g, far

    def predict(self, psi: ArrayLike) -> NDArray[np.float64]:
        """g(psi) for one (n_in,) or many (N, n_in) inputs -> (n_out,) or (N, n_out)."""
        p = np.asarray(psi, dtype=np.float64)
        if p.ndim == 1:
            if p.shape != (self.n_in,):
                raise ValueError(f"psi: expected shape ({self.n_in},), got {p.shape}")
            if not np.all(np.isfinite(p)):
                raise ValueError("psi: contains NaN or inf")
            return self._local(p)[3].copy()
        if p.ndim != 2 or p.shape[1] != self.n_in:
            raise ValueError(f"psi: expected shape (N, {self.n_in}), got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError("psi: contains NaN or inf")
        # Many inputs: g(x) = sum_k r_k (W_k (x - p_k) / d + o_k) = (sum_k r_k W_k) x / d + sum_k r_k c_k with
        # c_k = o_k - W_k p_k / d, and ||z_k||^2 = (||x||^2 - 2 x.p_k + ||p_k||^2) / d^2: matrix products
        # of (N, K) responsibilities instead of (N, K, n_in) offsets (the same numbers to round-off).
        ni, no = self.n_in, self.n_out
        P, A = self.prototypes, self._blocks()  # (K, n_in), (K, n_in + 1, n_out)
        W = np.ascontiguousarray(A[:, :ni, :]).reshape(self.size, ni * no)  # rows vec(W_k^T)
        C = A[:, ni, :] - np.einsum("ki,kio->ko", P, A[:, :ni, :]) * self._inv_d  # (K, n_out)
        Pd2 = P.T * (2.0 * self._inv_d**2)  # (n_in, K)
        pp = np.einsum("ki,ki->k", P, P) * self._inv_d**2
        out = np.empty((len(p), no))
        for i in range(0, len(p), 4096):  # chunks bound the (chunk, K) temporaries
            c = p[i : i + 4096]
            s = pp - c @ Pd2  # ||z_k||^2 - ||x||^2 / d^2, (N, K)
            b = np.exp(s.min(axis=1, keepdims=True) - s)
            r = b / b.sum(axis=1, keepdims=True)
            out[i : i + len(c)] = np.einsum("nio,ni->no", (r @ W).reshape(len(c), ni, no), c) * self._inv_d + r @ C
        return out

    def predict_unchecked(self, psi: NDArray[np.float64]) -> NDArray[np.float64]:
        """g(psi) for one finite float array psi (n_in,), without checks (hot loop)."""
        return self._local(psi)[3]

    def jacobian(self, psi: ArrayLike) -> NDArray[np.float64]:
        """Analytic J(psi) = dg/dpsi (n_out, n_in) at one input psi (n_in,)."""
        p = _vec(psi, "psi", self.n_in)
        return self._jacobian_bracket(*self._local(p)[:2]) * self._inv_d

    def _jacobian_bracket(self, zT: NDArray[np.float64], r: NDArray[np.float64]) -> NDArray[np.float64]:
        """d * J = sum_k r_k W_k - 2 sum_k r_k g_k(z_k) (z_k - zbar)^T, (n_out, n_in); z^T (n_in, K)."""
        ni = self.n_in
        A = self._blocks()
        z = zT.T
        loc = np.einsum("ki,kio->ko", z, A[:, :ni, :]) + A[:, ni, :]  # g_k(z_k), (K, n_out)
        zbar = r @ z
        W = np.einsum("k,kio->oi", r, A[:, :ni, :])
        return W - 2.0 * np.einsum("k,ko,ki->oi", r, loc, z - zbar)

    def min_distance(self, psi: ArrayLike) -> float:
        """Distance from psi (n_in,) to the nearest prototype."""
        p = _vec(psi, "psi", self.n_in)
        return float(np.sqrt(np.min(np.sum((p[:, None] - self._PT) ** 2, axis=0))))

    # -- learning ------------------------------------------------------------------------------------
    def insert(self, psi: ArrayLike) -> None:
        """Add a prototype at psi (n_in,) with o = g(psi), W = d J(psi) (Sec. III-D), unconditionally."""
        p = _vec(psi, "psi", self.n_in)
        z, r, _, g, _ = self._local(p)
        self._append(p, g.copy(), self._jacobian_bracket(z, r))

    def _append(self, p: NDArray[np.float64], o: NDArray[np.float64], W: NDArray[np.float64]) -> None:
        """Append prototype p (n_in,) with offset o (n_out,) and weights W (n_out, n_in)."""
        k, w = self.size, self.n_in + 1
        self._PT = np.concatenate([self._PT, p[:, None]], axis=1)
        col = np.concatenate([W, o[:, None]], axis=1)[:, :, None]  # (n_out, n_in + 1, 1)
        self._AT = np.concatenate([self._AT.reshape(self.n_out, w, k), col], axis=2).reshape(self.n_out, w * (k + 1))
        self._set_size(k + 1)

    def update(self, psi: ArrayLike, q: ArrayLike, weight: float, rate: float) -> float:
        """Insert if needed, then one gradient step on weight * ||q - g(psi)||^2 (Sec. III-D).

        Args:
            psi: (n_in,) training input psi_t (observed).
            q: (n_out,) training output q_t (the *measured* posture).
            weight: w_t >= 0 (eqs. 5-7).
            rate: learning rate eta > 0 (Table II: 0.05).
        Returns:
            The weighted squared error before the step.
        """
        p = np.asarray(psi, dtype=np.float64)
        t = np.asarray(q, dtype=np.float64)
        if p.shape != (self.n_in,):
            raise ValueError(f"psi: expected shape ({self.n_in},), got {p.shape}")
        if t.shape != (self.n_out,):
            raise ValueError(f"q: expected shape ({self.n_out},), got {t.shape}")
        if not (math.isfinite(weight) and weight >= 0):
            raise ValueError(f"weight: need a finite w >= 0, got {weight}")
        if not (math.isfinite(rate) and rate > 0):
            raise ValueError(f"rate: need a finite eta > 0, got {rate}")
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(t))):
            raise ValueError("psi, q: contain NaN or inf")
        return self.update_unchecked(p, t, float(weight), float(rate))

    def _insert_if_far(self, psi: NDArray[np.float64]):
        """:meth:`_local` at psi, inserting a prototype first if psi is >= d from all (Sec. III-D)."""
        z, r, rz, g, far = self._local(psi, test_far=True)
        if far:  # ||psi - p_k|| >= d for every k: insert; g(psi) and J(psi) are unchanged
            self._append(psi.copy(), g, self._jacobian_bracket(z, r))  # W = d J(psi)
            z, r, rz, g, _ = self._local(psi)
        return z, r, rz, g

    def update_unchecked(self, psi: NDArray[np.float64], q: NDArray[np.float64], weight: float, rate: float) -> float:
        """:meth:`update` without argument checks (hot loop; arguments must be valid float arrays)."""
        _, _, _, g = self._insert_if_far(psi)
        return self._step(self._Rrow, q, g, weight, rate)

    def _step(self, row: NDArray[np.float64], q: NDArray[np.float64], g: NDArray[np.float64], weight: float, rate: float,
              error: bool = True) -> float:
        """The gradient step of :meth:`update` given the rows (1, (n_in+1) K) and g at its input;
        returns the weighted squared error before it (nan without ``error``)."""
        e = q - g
        err = weight * float(e @ e) if error else math.nan
        if weight > 0.0:
            # dE/dA_k = -2 w r_k [z_k, 1]^T e  ->  A_k += 2 eta w r_k [z_k, 1]^T e, one rank-1 step
            # as a (n_out, 1) x (1, (n_in + 1) K) product (the same numbers as an outer product)
            ce = (2.0 * rate * weight) * e
            np.add(self._AT, np.dot(ce[:, None], row, out=self._T), out=self._AT)
        return err

    def update_predict(self, psi: NDArray[np.float64], q: NDArray[np.float64], weight: float, rate: float,
                       psi_next: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`update_unchecked` at ``psi``, then :meth:`predict_unchecked` at ``psi_next`` (hot loop).

        The same numbers (to round-off) as the two calls, in one pass over the prototypes for both
        inputs: the responsibilities of ``psi_next`` depend only on the prototypes, which the update
        leaves unchanged unless it inserts one (then it falls back to the two calls).
        """
        np.multiply(psi, self._inv_d, out=self._x0)  # the two inputs / d, straight into their columns
        np.multiply(psi_next, self._inv_d, out=self._x1)
        z = np.subtract(self._psi2, self._PTd, out=self._zT2)  # (2, n_in, K)
        s = np.matmul(self._minus_ones, np.multiply(z, z, out=self._sq2), out=self._s2)  # (2, K): -||z_k||^2
        b = np.exp(s, out=s)
        n = _sum(b, axis=1, keepdims=True, out=self._n2)
        (n0,), (n1,) = n.tolist()
        if _max(self._s) <= _EXP_MINUS_ONE or not (n0 > _TINY and n1 > _TINY):  # insertion or underflow: one at a time
            self.update_unchecked(psi, q, weight, rate)
            return self.predict_unchecked(psi_next)
        np.multiply(b, np.divide(1.0, n, out=n), out=self._R2r)  # r_k = b_k / n(psi), as in _local
        np.multiply(z, self._R2r3, out=self._R2z)
        self._step(self._Rrow, q, self._AT @ self._Rf, weight, rate, error=False)
        return self._AT @ self._R2f[1]

    # -- state capture (resumable runs) -------------------------------------------------------------
    def state_dict(self) -> dict[str, object]:
        """Everything that determines the map's future, as arrays + JSON scalars (bha.learning.state)."""
        return {
            "format": _STATE_FORMAT,
            "n_in": self.n_in,
            "n_out": self.n_out,
            "radius": self.radius,
            "size": self.size,
            "prototypes": self.prototypes,
            "blocks": self._blocks(),
        }

    def load_state_dict(self, state: dict[str, object]) -> None:
        """Restore a state from :meth:`state_dict` (in place; dimensions must match)."""
        from bha.learning.state import require

        st = require(state, ("format", "n_in", "n_out", "radius", "size", "prototypes", "blocks"), "LocalLinearMap")
        if st["format"] != _STATE_FORMAT:
            raise ValueError(f"state: not a {_STATE_FORMAT} state (format {st['format']!r})")
        if (int(st["n_in"]), int(st["n_out"])) != (self.n_in, self.n_out):
            raise ValueError(f"state: map dimensions {st['n_in']}->{st['n_out']} differ from {self.n_in}->{self.n_out}")
        k = int(st["size"])
        P = np.asarray(st["prototypes"], dtype=np.float64)
        A = np.asarray(st["blocks"], dtype=np.float64)
        if k < 1 or P.shape != (k, self.n_in) or A.shape != (k, self.n_in + 1, self.n_out):
            raise ValueError(f"state: inconsistent map state (size {k}, shapes {P.shape}, {A.shape})")
        radius = float(st["radius"])  # type: ignore[arg-type]
        if not (math.isfinite(radius) and radius > 0):
            raise ValueError(f"state: radius must be > 0, got {radius}")
        self.radius = radius
        self._inv_d = 1.0 / radius
        self._set_blocks(P, A)  # after _inv_d: it scales the stored prototypes

    # -- persistence ---------------------------------------------------------------------------------
    def save(self, path: str | Path | BinaryIO, **meta: ArrayLike) -> None:
        """Write the state as an npz file (no pickle); ``meta`` arrays are stored alongside.

        ``path`` may also be a writable binary file object (e.g. a BytesIO for an atomic write).
        """
        for key in meta:
            if key in _RESERVED:
                raise ValueError(f"meta: key {key!r} is reserved")
        np.savez(
            path if hasattr(path, "write") else Path(path),  # type: ignore[arg-type]
            format=np.array(_FORMAT),
            prototypes=self.prototypes,
            weights=self.weights,
            offsets=self.offsets,
            radius=np.array(self.radius),
            **{k: np.asarray(v) for k, v in meta.items()},
        )

    @classmethod
    def load(cls, path: str | Path) -> "LocalLinearMap":
        """Read a map written by :meth:`save`; ValueError "path: not a learner file (...)" otherwise."""
        data = _read_learner(Path(path))
        P, W, O = (np.asarray(data[k]) for k in ("prototypes", "weights", "offsets"))
        if P.ndim != 2 or P.shape[0] < 1 or O.ndim != 2 or W.shape != (P.shape[0], O.shape[1], P.shape[1]) or O.shape[0] != P.shape[0]:
            raise ValueError(f"path: not a learner file ({path}: inconsistent shapes {P.shape}, {W.shape}, {O.shape})")
        if not all(a.dtype.kind == "f" and np.all(np.isfinite(a)) for a in (P, W, O)):
            raise ValueError(f"path: not a learner file ({path}: non-numeric or non-finite map arrays)")
        big = max(float(np.max(np.abs(a))) for a in (P, W, O))
        if big > VALUE_MAX:
            raise ValueError(f"path: not a learner file ({path}: a map value of magnitude {big:.3g} exceeds {VALUE_MAX:g}; "
                             "lengths are metres, psi metres and radians)")
        try:
            d = float(data["radius"])
        except (TypeError, ValueError):
            raise ValueError(f"path: not a learner file ({path}: radius is not a number)") from None
        if not (math.isfinite(d) and RADIUS_MIN <= d <= VALUE_MAX):
            raise ValueError(f"path: not a learner file ({path}: radius {d!r} is not in [{RADIUS_MIN:g}, {VALUE_MAX:g}])")
        m = cls(P[0], O[0], radius=d)
        m._set_blocks(P, np.concatenate([np.transpose(W, (0, 2, 1)), O[:, None, :]], axis=1))
        return m

    @staticmethod
    def load_meta(path: str | Path) -> dict[str, NDArray]:
        """The extra arrays stored with :meth:`save` (everything except the map itself)."""
        return {k: v for k, v in _read_learner(Path(path)).items() if k not in _RESERVED}


def _read_learner(path: Path) -> dict[str, NDArray]:
    """All arrays of a learner npz, after checking it is one: a zip archive with the format tag.

    Never unpickles; anything else (garbage, text, a .npy, another npz) is "not a learner file".
    """
    from bha.io import load_input_npz, open_input

    if not path.is_file():
        raise ValueError(f"path: no such learner file: {path}")
    try:
        with open_input(path) as fh:  # regular, bounded in size, never blocking
            if not zipfile.is_zipfile(fh):
                raise ValueError(f"path: not a learner file ({path} is not an npz archive)")
        arrays = load_input_npz(path)  # every member's header checked against its size; never a pickle
    except ValueError as exc:
        msg = str(exc)
        if not msg.startswith("path: "):
            msg = f"path: not a learner file ({msg if str(path) in msg else f'{path}: {msg}'})"
        raise ValueError(msg) from None
    tag = arrays.get("format")
    if tag is None or tag.dtype.kind != "U" or str(tag) != _FORMAT:
        raise ValueError(f"path: not a learner file ({path} has no {_FORMAT} format tag)")
    missing = [k for k in _RESERVED if k not in arrays]
    if missing:
        raise ValueError(f"path: not a learner file ({path} lacks {', '.join(missing)})")
    return arrays


_RESERVED = ("format", "prototypes", "weights", "offsets", "radius")
