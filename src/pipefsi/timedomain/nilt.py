"""Numerical inverse Laplace transform by FFT on a shifted contour.

For a causal ``f(t)`` with transform ``F(s)`` analytic for ``Re s > 0``,
the Bromwich integral on the line ``s = sigma + j omega_r``,
discretised with step ``d_omega = 2 pi / T`` (the Dubner-Abate / Crump
form, conjugate symmetric because ``f`` is real)::

    f~(t) = e^{sigma t} / T [F(sigma) + 2 Re sum_{k>=1} w_k F(sigma + j k d_omega) e^{j k d_omega t}]

is, by the Poisson summation formula, exactly
``f~(t) = sum_n e^{-sigma n T} f(t + n T)`` for the un-windowed, infinite
sum: the only discretisation error is the aliased images ``n >= 1``.
For a response bounded by ``M`` on ``[0, t_max + T]`` the image error is at
most ``M e^{-sigma T} / (1 - e^{-sigma T})``; a response growing linearly
(a flow step into a closed line) adds the factor ``(t + T)/t_max <= 5``.

Automatic parameters from ``t_max``, ``dt`` and the error target ``eps``:

* ``N = 2^k >= 2 t_max / dt`` FFT points, period ``T = N dt >= 2 t_max``
  (the output grid is exactly ``n dt``; the images start after ``t_max``);
* ``sigma = ln(1/eps) / T``, so that ``e^{-sigma T} = eps``;
* ``N/2 + 1`` frequencies ``omega_r = k 2 pi / T``, band ``pi / dt`` (the
  Nyquist frequency of the output grid);
* the truncated sum is multiplied by spectral window weights ``w_k``
  against Gibbs ringing at wave fronts (Lanczos sigma factors by default:
  the partial sum averaged over ``+-dt``, ringing down from 9 % to about
  1 % of a jump next to it, and decaying as 1/distance^2 rather than
  1/distance -- which matters because the image factor ``e^{sigma t}`` up
  to ``eps^{-1/2}`` would amplify a slowly decaying tail).

The price of ``sigma``: rounding and truncation errors of the sum are
amplified by ``e^{sigma t} <= e^{sigma t_max} <= eps^{-1/2}`` (1000 for
the default ``eps = 1e-6``), recorded as ``amplification``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError

__all__ = ["WINDOWS", "NiltParameters", "choose_parameters", "invert", "window_weights"]

WINDOWS = ("lanczos", "hann", "exponential", "none")
_MAX_FFT = 1 << 22


def window_weights(name: str, n_freq: int) -> np.ndarray:
    """Spectral window ``w_k``, ``k = 0 .. n_freq - 1`` (``eta = k / (n_freq - 1)``).

    ``lanczos``: ``sinc(eta)`` (sigma factors); ``hann``: ``(1 + cos(pi eta))/2``;
    ``exponential``: ``exp(-36 eta^8)`` (the spectral filter of order 8,
    ``36 = -ln(eps_machine)`` approximately); ``none``: 1.
    """
    eta = np.arange(n_freq) / max(n_freq - 1, 1)
    if name == "lanczos":
        return np.sinc(eta)
    if name == "hann":
        return 0.5 * (1.0 + np.cos(np.pi * eta))
    if name == "exponential":
        return np.exp(-36.0 * eta ** 8)
    if name == "none":
        return np.ones(n_freq)
    raise ModelError(f"window {name!r}: allowed: {', '.join(WINDOWS)}")


@dataclass(frozen=True)
class NiltParameters:
    """The discretisation of one inverse transform (all SI).

    Attributes
    ----------
    t_max : float
        Last output time [s].
    dt : float
        Output time step [s].
    n_fft : int
        FFT length ``N`` (a power of two).
    sigma : float
        Abscissa of the contour, ``Re s`` [1/s].
    error_target : float
        ``e^{-sigma T}``, the relative image (aliasing) error of a bounded
        response.
    window : str
        Spectral window (see :func:`window_weights`).
    """

    t_max: float
    dt: float
    n_fft: int
    sigma: float
    error_target: float
    window: str

    @property
    def period(self) -> float:
        """``T = N dt`` [s]."""
        return self.n_fft * self.dt

    @property
    def n_freq(self) -> int:
        """Number of contour points ``N/2 + 1``."""
        return self.n_fft // 2 + 1

    @property
    def d_omega(self) -> float:
        """Frequency step ``2 pi / T`` [rad/s]."""
        return 2 * math.pi / self.period

    @property
    def band(self) -> float:
        """Highest frequency used, ``pi / dt`` [rad/s]."""
        return (self.n_freq - 1) * self.d_omega

    @property
    def n_out(self) -> int:
        """Number of output times ``0, dt, ..., <= t_max``."""
        return int(math.floor(self.t_max / self.dt * (1 + 1e-12))) + 1

    @property
    def amplification(self) -> float:
        """``e^{sigma t_max}``, the growth of rounding/truncation errors at ``t_max``."""
        return math.exp(self.sigma * self.t_max)

    def time(self) -> np.ndarray:
        """Output times ``n dt`` [s], shape ``(n_out,)``."""
        return np.arange(self.n_out) * self.dt

    def laplace_points(self) -> np.ndarray:
        """``s_k = sigma + j k d_omega`` [1/s], shape ``(n_freq,)``."""
        return self.sigma + 1j * self.d_omega * np.arange(self.n_freq)

    def attrs(self) -> dict:
        """Result attributes stating the method and its parameters."""
        return {
            "method": "numerical inverse Laplace transform, FFT on the contour Re s = sigma "
                      "(Dubner-Abate/Crump), e^(sigma t) correction, spectral window",
            "sigma_per_s": self.sigma,
            "period_s": self.period,
            "n_fft": self.n_fft,
            "n_freq": self.n_freq,
            "frequency_step_hz": self.d_omega / (2 * math.pi),
            "band_hz": self.band / (2 * math.pi),
            "window": self.window,
            "error_target": self.error_target,
            "amplification": self.amplification,
            "dt_s": self.dt,
            "t_max_s": self.t_max,
        }


def choose_parameters(t_max: float, dt: float, error_target: float = 1e-6,
                      window: str = "lanczos") -> NiltParameters:
    """Parameters of the inverse transform from ``t_max``, ``dt`` and the error target.

    Parameters
    ----------
    t_max : float
        Last output time [s], > 0.
    dt : float
        Output step [s], ``0 < dt <= t_max``.
    error_target : float
        Relative image error ``e^{-sigma T}``, in ``[1e-12, 0.1]``.
    window : str
        One of :data:`WINDOWS`.
    """
    t_max, dt, eps = float(t_max), float(dt), float(error_target)
    if not (math.isfinite(t_max) and t_max > 0):
        raise ModelError(f"transient: t_max must be a time > 0 s, got {t_max!r}")
    if not (math.isfinite(dt) and 0 < dt <= t_max):
        raise ModelError(f"transient: dt must satisfy 0 < dt <= t_max ({t_max:g} s), got {dt!r}")
    if not (1e-12 <= eps <= 0.1):
        raise ModelError(f"transient: error_target must be in [1e-12, 0.1], got {eps!r}")
    window_weights(window, 2)   # validates the name
    n = 1 << max(2, int(math.ceil(math.log2(2 * t_max / dt * (1 - 1e-12)))))
    if n > _MAX_FFT:
        raise ModelError(f"transient: t_max/dt = {t_max / dt:.3g} needs {n} FFT points "
                         f"(more than {_MAX_FFT}); use a larger dt or a shorter t_max")
    T = n * dt
    return NiltParameters(t_max=t_max, dt=dt, n_fft=n, sigma=math.log(1 / eps) / T,
                          error_target=eps, window=window)


def invert(F: np.ndarray, params: NiltParameters) -> np.ndarray:
    """Time samples from transform values on the contour.

    Parameters
    ----------
    F : (n_freq, ...) complex array
        ``F(s_k)`` at :meth:`NiltParameters.laplace_points`.
    params : NiltParameters

    Returns
    -------
    (n_out, ...) float ndarray
        ``f(n dt)``, ``n = 0 .. n_out - 1``.  At a jump the mean of both
        sides is returned (at ``t = 0``: half of ``f(0+)``).
    """
    F = np.asarray(F, dtype=complex)
    if F.shape[0] != params.n_freq:
        raise ValueError(f"expected {params.n_freq} transform values, got {F.shape[0]}")
    w = window_weights(params.window, params.n_freq).reshape((-1,) + (1,) * (F.ndim - 1))
    c = F * w
    # irfft: (1/N) [c0 + 2 Re sum_{1..N/2-1} c_k e^{2 pi j k n / N} + Re c_{N/2} (-1)^n]
    g = np.fft.irfft(c, n=params.n_fft, axis=0) * (params.n_fft / params.period)
    t = params.time()
    return g[:params.n_out] * np.exp(params.sigma * t).reshape((-1,) + (1,) * (F.ndim - 1))
