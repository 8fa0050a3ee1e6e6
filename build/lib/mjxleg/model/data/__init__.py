"""The package data: published tables, the knee-ligament geometry, the fitted parameter sets.

Every file is found through :func:`path`, one locator read with ``importlib.resources``, so a wheel
or a non-editable install finds the same files as a checkout.  ``README.md`` here gives each file's
source.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def root() -> Path:
    """The data folder of the installed package."""
    return Path(str(resources.files(__name__)))


def path(*parts: str) -> Path:
    """The installed data file ``parts`` (e.g. ``path("seed002_table2.csv")``, ``path("paramsets", name)``)."""
    return root().joinpath(*parts)
