"""Shared fixtures: the seed's steel pipe and oil (docs/theory.md#field-equations, 6)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))  # makes tests/oracles importable

import pipefsi as pf  # noqa: E402


@pytest.fixture
def oil() -> pf.Fluid:
    """The seed's oil: 870 kg/m^3, 1400 MPa (Table 1)."""
    return pf.Fluid(870.0, 1.4e9)


@pytest.fixture
def steel() -> pf.Material:
    """Steel, E = 207 GPa (the value that reproduces docs/theory.md#closed-form-limits's wave speeds)."""
    return pf.Material(7850.0, 2.07e11, 0.3, name="steel")


@pytest.fixture
def tube(steel) -> pf.Section:
    """The seed's steel pipe: inner radius 8.25 mm, wall 1.2 mm."""
    return pf.Section(16.5e-3, steel, wall_thickness=1.2e-3, name="tube")
