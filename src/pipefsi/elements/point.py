"""Point components at nodes and in-line elements without length.

Relations (docs/theory.md#point-components), time factor ``exp(+j omega t)``:

* concentrated mass ``m_c`` with rotary inertia ``I``: ``f = omega^2 m_c u``,
  ``m = omega^2 I theta`` (forces of the node on the mass, reversed);
* spring/damper to ground per global DOF: ``f = -(k + j omega c) u``;
* orifice / damper valve: ``P_out = P_in - Zo j omega zeta``, ``Zo = R + j omega L``;
* gas accumulator on a side branch: ``zeta_out = P / (j omega Za)``,
  ``Za = Rn + j omega Ln + 1/(j omega Ca)``, ``Ca = Vg/(n p_mean)``,
  ``Vg = V0 (p0/p_mean)^(1/n)``, ``Ln = rho_f ln / An``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import schema
from ..materials import Fluid

__all__ = ["Accumulator", "Orifice"]


@dataclass(frozen=True)
class Accumulator:
    """Gas-charged accumulator on a side branch of a node.

    Parameters
    ----------
    precharge_pressure : float
        Gas pre-charge pressure ``p0`` [Pa] (absolute, as the gas law needs).
    precharge_volume : float
        Gas volume at pre-charge ``V0`` [m^3].
    mean_pressure : float
        Mean line pressure ``p_mean >= p0`` [Pa] about which the gas is
        linearised.
    polytropic_index : float, optional
        ``n``, ``1 <= n <= 5/3``; 1.4 (adiabatic nitrogen or air) by default.
    neck_length, neck_diameter : float, optional
        Neck size [m]; give both or neither.  Sets ``Ln = rho_f ln / An``.
    neck_inertance : float, optional
        ``Ln`` [kg/m^4] directly (instead of the neck size).
    neck_resistance : float, optional
        ``Rn`` [Pa s/m^3].  Default: laminar (Poiseuille) from the neck size
        and the liquid's viscosity, ``Rn = 128 mu ln / (pi dn^4)``; 0 without
        a neck size or viscosity.
    mass : float, optional
        Mass of the accumulator body [kg], added to the node.
    owner : str, optional
        Label used in messages (``"node 'ACC' accumulator"``).
    """

    precharge_pressure: float
    precharge_volume: float
    mean_pressure: float
    polytropic_index: float = 1.4
    neck_length: float | None = None
    neck_diameter: float | None = None
    neck_inertance: float | None = None
    neck_resistance: float | None = None
    mass: float = 0.0
    owner: str = field(default="accumulator", compare=False)

    def __post_init__(self) -> None:
        schema.apply(self, "accumulator", self.owner)

    @property
    def gas_volume(self) -> float:
        """``Vg = V0 (p0 / p_mean)^(1/n)`` [m^3]."""
        return self.precharge_volume * (self.precharge_pressure / self.mean_pressure) ** (
            1.0 / self.polytropic_index)

    @property
    def compliance(self) -> float:
        """``Ca = Vg / (n p_mean)`` [m^3/Pa]."""
        return self.gas_volume / (self.polytropic_index * self.mean_pressure)

    def inertance(self, fluid: Fluid) -> float:
        """Neck inertance ``Ln`` [kg/m^4] (0 without a neck).

        Parameters
        ----------
        fluid : Fluid
            The liquid in the neck.

        Returns
        -------
        float
        """
        if self.neck_inertance is not None:
            return self.neck_inertance
        if self.neck_length is None:
            return 0.0
        area = math.pi * self.neck_diameter ** 2 / 4
        return fluid.density * self.neck_length / area

    def resistance(self, fluid: Fluid) -> float:
        """Neck resistance ``Rn`` [Pa s/m^3]: given, or laminar from the neck size.

        Parameters
        ----------
        fluid : Fluid
            The liquid in the neck (its viscosity).

        Returns
        -------
        float
        """
        if self.neck_resistance is not None:
            return self.neck_resistance
        if self.neck_length is None or fluid.viscosity == 0:
            return 0.0
        return 128.0 * fluid.viscosity * self.neck_length / (math.pi * self.neck_diameter ** 4)

    def admittance_factor(self, fluid: Fluid, omega: np.ndarray) -> np.ndarray:
        """``j omega Za = j omega Rn - omega^2 Ln + 1/Ca`` (polynomial in omega) [Pa/m^3].

        Parameters
        ----------
        fluid : Fluid
        omega : array_like, complex
            Angular frequencies [rad/s].

        Returns
        -------
        ndarray, complex, shape of ``omega``
        """
        omega = np.asarray(omega, dtype=complex)
        return (1j * omega * self.resistance(fluid) - omega ** 2 * self.inertance(fluid)
                + 1.0 / self.compliance)


@dataclass(frozen=True)
class Orifice:
    """Orifice or damper valve between two nodes at the same position.

    ``P_to = P_from - (R + j omega L) Q`` with ``Q = j omega zeta`` the volume
    flow from ``start`` to ``end``; displacement, rotation, total force,
    moment and ``zeta`` pass unchanged (a massless rigid body).

    Parameters
    ----------
    name : str
    start, end : str
        Node names (the ``from`` and ``to`` of the model file).
    resistance : float, optional
        Linear resistance ``R`` [Pa s/m^3].  Or give the operating point:
    discharge_coefficient, diameter, mean_flow : float, optional
        ``Cd`` [-], orifice diameter [m] and mean volume flow ``Q_mean``
        [m^3/s]: the turbulent law ``dp = rho Q^2 / (2 Cd^2 A^2)`` linearised
        about ``Q_mean`` gives ``R = rho Q_mean / (Cd^2 A^2)``.
    inertance : float, optional
        ``L`` [kg/m^4].

    Attributes
    ----------
    element_type : str
        ``"orifice"``.
    """

    name: str
    start: str
    end: str
    resistance: float | None = None
    inertance: float = 0.0
    discharge_coefficient: float | None = None
    diameter: float | None = None
    mean_flow: float | None = None
    element_type: str = field(default="orifice", init=False)

    def __post_init__(self) -> None:
        if self.mean_flow is not None:
            try:    # the direction of the mean flow does not matter
                object.__setattr__(self, "mean_flow", abs(float(self.mean_flow)))
            except (TypeError, ValueError):
                pass  # schema.apply names it
        schema.apply(self, "orifice", f"element '{self.name}'")

    @property
    def kind(self) -> str:
        """Deprecated alias of :attr:`element_type`."""
        import warnings
        warnings.warn("Orifice.kind is deprecated; use element_type", DeprecationWarning,
                      stacklevel=2)
        return self.element_type

    def linear_resistance(self, fluid: Fluid) -> float:
        """``R`` [Pa s/m^3]: given, or ``rho Q_mean / (Cd^2 A^2)``.

        Parameters
        ----------
        fluid : Fluid
            The liquid (its density).

        Returns
        -------
        float
        """
        if self.resistance is not None:
            return self.resistance
        area = math.pi * self.diameter ** 2 / 4
        return fluid.density * self.mean_flow / (self.discharge_coefficient ** 2 * area ** 2)

    def impedance_factor(self, fluid: Fluid, omega: np.ndarray) -> np.ndarray:
        """``j omega Zo = j omega R - omega^2 L`` (polynomial in omega) [Pa s/m^3 x rad/s].

        Parameters
        ----------
        fluid : Fluid
        omega : array_like, complex
            Angular frequencies [rad/s].

        Returns
        -------
        ndarray, complex, shape of ``omega``
        """
        omega = np.asarray(omega, dtype=complex)
        return 1j * omega * self.linear_resistance(fluid) - omega ** 2 * self.inertance
