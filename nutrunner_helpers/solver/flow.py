"""The flow ``z(s) = expm(M s) z0`` of one linear mode, at the cost the engine can afford.

The engine evaluates the flow of a small (4–10 states) matrix some hundred
times per run, mostly inside Newton iterations whose last steps move by a
tiny fraction of the fastest time constant.  Two things make that cheap:

- :func:`expm` is SciPy's own scaling-and-squaring Padé algorithm
  (Al-Mohy and Higham, 2009), the same compiled kernels that
  ``scipy.linalg.expm`` calls, without the checks of its public wrapper
  (batch dimensions, dtypes), which cost three quarters
  of its time on a 6×6 matrix.  For a square float matrix that is not triangular
  (SciPy treats those by a separate branch) the result
  is bit for bit that of ``scipy.linalg.expm`` (a test checks it); any other
  input goes to ``scipy.linalg.expm`` itself.
- :class:`Flow` remembers the points it has computed on one piece, and steps
  from the nearest of them by a Taylor series when the step is short against
  the fastest time scale (``||M|| |s - s_k| <= _TAYLOR_REACH``): a few
  matrix-vector products, truncated where the next term is below round-off.

Nothing here reads the clock: every result is a function of its inputs.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

try:                                        # the compiled kernels behind scipy.linalg.expm
    from scipy.linalg._matfuncs_expm import pade_UV_calc, pick_pade_structure
    _bandwidth = getattr(scipy.linalg.bandwidth, "__wrapped__", scipy.linalg.bandwidth)
except ImportError:                         # another SciPy: its public expm does the same
    pade_UV_calc = pick_pade_structure = None

__all__ = ["expm", "Flow"]

_TAYLOR_REACH = 1e-2     # ||M|| * step below which a Taylor series replaces expm
_TAYLOR_TERMS = 12       # at most; (1e-2)**12 / 12! is far below round-off
_EPS = np.finfo(float).eps


def expm(A):
    """``expm(A)`` of a square float matrix, by SciPy's Padé kernels.

    Parameters
    ----------
    A : (N, N) ndarray of float
        The matrix (a mode matrix times a duration, dimensionless).

    Returns
    -------
    (N, N) ndarray
        The matrix exponential, equal to ``scipy.linalg.expm(A)``.
    """
    A = np.asarray(A)
    if (pick_pade_structure is None or A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] < 2
            or A.dtype != np.float64 or 0 in _bandwidth(A)):
        return scipy.linalg.expm(A)
    n = A.shape[0]
    Am = np.empty((5, n, n))
    Am[0] = A
    m, s = pick_pade_structure(Am)
    if m < 0 or pade_UV_calc(Am, m) != 0:
        return scipy.linalg.expm(A)          # it raises the library's own error
    E = Am[0]
    for _ in range(s):
        E = E @ E
    return E


class Flow:
    """The flow of ``z' = M z`` through known points of one piece.

    ``flow(s)`` returns ``z(s) = expm(M (s - s_k)) z_k`` from the latest known
    point ``(s_k, z_k)`` with ``s_k <= s`` (times [s] on the piece's own axis;
    ``s`` must not precede the first point).  Every
    point computed becomes known.  A time within ``_TAYLOR_REACH / ||M||`` of
    a known point is reached by a truncated Taylor series, any other by
    :func:`expm`.  The points and so the result depend only on the calls made,
    never on a clock or a cache shared between runs.

    Parameters
    ----------
    M : (N, N) ndarray
        The mode's matrix [1/s].
    s0 : float
        Time [s] of the first known point.
    z0 : (N,) ndarray
        The state there.
    """

    __slots__ = ("M", "norm", "s", "z")

    def __init__(self, M, s0: float, z0):
        self.M = M
        self.norm = _norm(M)
        self.s = [float(s0)]
        self.z = [z0]

    def add(self, s: float, z) -> Flow:
        """Make ``(s, z)`` a known point (an exact sample of the same piece).

        Parameters
        ----------
        s : float
            Its time [s] on the piece's own axis.
        z : (N,) ndarray
            The state there.

        Returns
        -------
        Flow
            This flow, so that calls chain.
        """
        self.s.append(float(s))
        self.z.append(z)
        return self

    def __call__(self, s: float):
        s = float(s)
        k = min(range(len(self.s)), key=lambda i: abs(s - self.s[i]))
        d = s - self.s[k]
        if d == 0.0:
            return self.z[k]
        if self.norm * abs(d) <= _TAYLOR_REACH:          # either way: |e^(M d)| <= e^0.01
            z = _taylor(self.M, self.z[k], d)
        else:
            # forward only, from the latest known point before s: backward, a stiff
            # mode (-1.2e6 1/s) would grow by e^(1.2e6 |d|)
            before = [i for i in range(len(self.s)) if self.s[i] <= s]
            if not before:
                raise ValueError(f"Flow: s = {s!r} s lies before the first known point {self.s[0]!r} s "
                                 "(the flow only steps forward)")
            k = max(before, key=lambda i: self.s[i])
            z = expm(self.M * (s - self.s[k])) @ self.z[k]
        self.s.append(s)
        self.z.append(z)
        return z


_NORMS: dict = {}


def _norm(M) -> float:
    """``||M||_inf``, kept per matrix object (a mode's matrix is built once)."""
    hit = _NORMS.get(id(M))
    if hit is not None and hit[0] is M:
        return hit[1]
    if len(_NORMS) > 256:
        _NORMS.clear()
    v = float(np.linalg.norm(M, np.inf))
    _NORMS[id(M)] = (M, v)
    return v


def _taylor(M, z, d: float):
    """``expm(M d) z`` by its Taylor series, for ``||M|| |d|`` small."""
    out = z.copy()
    term = z
    size = float(np.abs(z).max()) + 1e-300
    for k in range(1, _TAYLOR_TERMS + 1):
        term = (d / k) * (M @ term)
        out += term
        if float(np.abs(term).max()) <= _EPS * 1e-2 * size:
            break
    return out
