"""Shared fixtures: the two arm files of the repository, loaded once per session."""

from pathlib import Path

import pytest

import flexstudy
from flexstudy.models.arms import read_yaml

REPO_ROOT = Path(__file__).parents[1]
ARMS_DIR = REPO_ROOT / "config" / "arms"
SINGLE_LINK_FILE = ARMS_DIR / "single_link.yaml"
TR_FILE = ARMS_DIR / "tr_manipulator.yaml"


@pytest.fixture(scope="session")
def single_link_arm():
    """The single-link arm of the 2023 paper (Table I, beta_1 l = 1.875, N = 1)."""
    return flexstudy.load_arm(SINGLE_LINK_FILE)


@pytest.fixture(scope="session")
def tr_arm():
    """The T-R arm of the 2022 paper (Table 1, beta_1 l = 1.875, no payload)."""
    return flexstudy.load_arm(TR_FILE)


@pytest.fixture
def single_link_data():
    """The raw content of the single-link arm file (a fresh copy per test, to build variants).

    Read with the library's YAML loader: plain ``yaml.safe_load`` reads ``7.11e10`` as a string.
    """
    return read_yaml(SINGLE_LINK_FILE)


@pytest.fixture
def tr_data():
    """The raw content of the T-R arm file (a fresh copy per test)."""
    return read_yaml(TR_FILE)


@pytest.fixture(scope="session")
def tr_table4_trials_7_9_dop853(tr_arm):
    """|rho|max of T-R Table 4 trials 7 and 9 by scipy's DOP853 at rtol 1e-12 (independent of the
    Magnus engine; DOP853 and Radau at rtol 1e-12 agree to 1e-14 here)."""
    import numpy as np
    from reference_monodromy import scipy_rho_max

    from flexstudy.report.papers.discrepancies import _l9_gains

    g = _l9_gains()
    return np.array([scipy_rho_max(tr_arm, np.pi, {f: v[j] for f, v in g.items()}) for j in (6, 8)])
