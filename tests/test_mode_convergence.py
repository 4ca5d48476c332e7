"""Mode convergence with the closed loop's boundary condition (flexstudy.response.mode_convergence, fe_beam's hub beam)."""

import numpy as np
import pytest

from flexstudy.errors import ConfigError
from flexstudy.models.arms import read_yaml
from flexstudy.models.fe_beam import free_hub_reference, hub_beam_fe
from flexstudy.response.mode_convergence import (closed_loop_mode_convergence, free_hub_frequencies,
                                                 with_mode_count)
from conftest import ARMS_DIR

TR_CHAIN = ARMS_DIR / "tr_manipulator_chain.yaml"


def test_hub_beam_pinned_free_analytic():
    """No hub inertia, pinned root, no payload: the pinned-free beam, tan(bl) = tanh(bl), bl = 3.9266023."""
    K, M, nh = hub_beam_fe(1.0, 1.0, 1.0, elements=200)
    lam = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    w = np.sqrt(np.abs(lam[nh:nh + 2]))
    np.testing.assert_allclose(w, np.array([3.9266023120, 7.0685827547]) ** 2, rtol=1e-6)


def test_hub_beam_large_hub_is_clamped():
    """A hub of huge inertia holds the root: the clamped-free frequency (1.8751041)^2 sqrt(EI/mu l^4)."""
    K, M, nh = hub_beam_fe(1.0, 1.0, 1.0, elements=200, hub_inertia=1e9)
    lam = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    assert np.sqrt(lam[nh]) == pytest.approx(1.8751040687**2, rel=1e-6)


def test_single_link_free_hub_n1_against_fe(single_link_data):
    """The issue's numbers: one clamped-free mode with the hub free gives 674 rad/s, the FE beam 489 (+38 %)."""
    w1 = free_hub_frequencies(single_link_data)[0]
    fe = free_hub_reference(single_link_data, None, elements=200)
    assert w1 == pytest.approx(673.73, rel=1e-4)
    assert fe[0] == pytest.approx(488.71, rel=1e-4)
    assert w1 / fe[0] - 1 == pytest.approx(0.3786, abs=1e-3)


def test_fe_reference_is_converged(single_link_data):
    fe100 = free_hub_reference(single_link_data, None, elements=100)
    fe200 = free_hub_reference(single_link_data, None, elements=200)
    np.testing.assert_allclose(fe100, fe200, rtol=1e-5)  # the eigensolver's round-off: ~1e-6


@pytest.mark.parametrize("n, bound", [(2, 2e-3), (4, 5e-4), (6, 2e-4)])
def test_single_link_free_hub_converges_to_fe(single_link_data, n, bound):
    """Assumed modes are a Rayleigh-Ritz model: from above, towards the FE value as N grows."""
    w = free_hub_frequencies(with_mode_count(single_link_data, n))
    fe = free_hub_reference(single_link_data, None, elements=200)
    assert 0 < w[0] / fe[0] - 1 < bound


def test_tr_chain_free_frequencies_converge_to_fe():
    data = read_yaml(TR_CHAIN)
    fe = free_hub_reference(data, None, elements=200)
    errs = [free_hub_frequencies(with_mode_count(data, n))[0] / fe[0] - 1 for n in (1, 2, 4)]
    assert errs[0] > errs[1] > errs[2] > 0
    assert errs[2] < 1e-3


def test_tr_closed_loop_rows():
    """T-R chain, the paper's 1pi gains: |rho|max (a joint mode) does not move with N, every multiplier is
    resolved; the elastic ones lie far below |rho|max (6.7e-42 at N = 1), so the slowest is identified
    through the averaged system and matched to a periodic Schur multiplier."""
    data = read_yaml(TR_CHAIN)
    gains = {"kp1": 9.0838, "kp2": 0.1057, "kd1": 20.478, "kd2": 0.0026}
    df = closed_loop_mode_convergence(data, "1pi", np.pi, gains, modes=(1, 2))
    assert list(df["n_modes"]) == [1, 2]
    # N = 1 is the hand-written model's |rho|max for these gains (0.39997, test_discrepancies)
    assert df["rho_max"].iloc[0] == pytest.approx(0.39997, abs=1e-5)
    assert abs(df["rel_change_rho_max"].iloc[1]) < 1e-6
    assert (df["schur_unresolved"] == 0).all() and (df["log_moduli_residual"] < 1e-8).all()
    assert (df["rho_elastic_by"] == "averaged").all() and df["rho_elastic_is_floquet"].all()
    assert (df["rho_elastic_participation"] > 0.5).all() and (df["rho_max_elastic_participation"] < 0.5).all()
    assert df["rho_elastic"].iloc[0] == pytest.approx(6.71e-42, rel=1e-2)


def test_rejects_bad_modes(single_link_data):
    with pytest.raises(ConfigError, match="`modes`"):
        closed_loop_mode_convergence(single_link_data, "2pi", 2 * np.pi, {"kp1": 1.0, "kd1": 1.0}, modes=(0,))


def test_config_rejects_a_missing_arm(tmp_path):
    from flexstudy.config import check_config
    from flexstudy.models.arms import read_yaml as ry

    cfg = ry("config/config.yaml")
    cfg["studies"]["single_link"]["closed_loop_modes"] = {"arm": "config/arms/nope.yaml"}
    with pytest.raises(ConfigError, match="closed_loop_modes.arm"):
        check_config(cfg)


