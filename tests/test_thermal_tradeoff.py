"""The thermal trade-off model (olaf.eval.thermal_tradeoff): how PPO's discount charges neck
torque through the thermal CBF reward, and where that charge puts the neck's level.

The charge is what the reward code itself produces, discounted step by step over the Euler
thermal model; it runs from the myopic w_T beta to the steady state's w_T beta gamma_T / alpha;
without the reward the model's policy holds the head where the reference puts it; with it, a
longer horizon never runs hotter, and a long enough one sits at T_max.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from olaf.eval import thermal_fit as tf
from olaf.eval import thermal_tradeoff as tt
from olaf.terms.rewards import thermal_cbf_penalty

ALPHA, BETA, T_AMB, GAMMA_T, T_MAX, W = 0.038, 0.377, 43.94, 0.312, 80.0, 2.0  # Table I
PLANT = tf.ThermalParams(ALPHA, BETA, T_AMB)
DT = 0.02


def discounted_penalty(tau_sq: float, T0: float, discount: float, steps: int = 40_000) -> float:
    """sum_k discount^k dt w |CBF violation_k|, tau^2 held from T0: the reward code's penalty."""
    T = tf.euler_simulate(PLANT, np.full(steps, tau_sq), T0, DT)
    rate = PLANT.rate(T, tau_sq)
    pen = -thermal_cbf_penalty(
        torch.tensor(T)[:, None], torch.tensor(rate)[:, None], T_MAX, GAMMA_T
    ).numpy()
    return float(np.sum(discount ** np.arange(steps) * DT * W * pen))


@pytest.mark.parametrize("discount", [0.99, 0.995])
def test_the_charge_is_the_discounted_cbf_penalty_of_a_sustained_torque_change(discount):
    tau_sq = (83.0 - T_AMB) * ALPHA / BETA  # steady at 83 degC, inside T_max < T < the clip
    delta = 0.05  # lowers the steady state by 0.5 degC: the trajectory stays in the band
    saved = discounted_penalty(tau_sq, 83.0, discount) - discounted_penalty(
        tau_sq - delta, 83.0, discount
    )
    sustained_second = DT / (1.0 - discount)  # the discounted weight of a held unit, in s
    kappa = tt.discount_rate(discount, DT)
    charge = tt.torque_charge(W, PLANT, GAMMA_T, kappa)
    assert saved / (delta * sustained_second) == pytest.approx(charge, rel=0.02)


def test_the_charge_runs_from_myopic_to_the_steady_state():
    myopic = tt.torque_charge(W, PLANT, GAMMA_T, math.inf)
    steady = tt.torque_charge(W, PLANT, GAMMA_T, 0.0)
    assert myopic == pytest.approx(W * BETA)
    assert steady == pytest.approx(W * BETA * GAMMA_T / ALPHA)
    charges = [
        tt.torque_charge(W, PLANT, GAMMA_T, tt.discount_rate(g, DT))
        for g in (0.9, 0.98, 0.99, 0.995, 0.999, 1.0)
    ]
    assert myopic < charges[0] and np.all(np.diff(charges) > 0) and charges[-1] == steady
    with pytest.raises(ValueError, match="discount"):
        tt.discount_rate(1.5, DT)


@pytest.fixture(scope="module")
def stand_model(robot):
    from olaf.tasks import load_task

    return tt.build_model(load_task("olaf_stand"), robot, pitch=-0.7)


def test_the_head_needs_less_torque_as_it_drops_from_looking_up(stand_model):
    tau = stand_model["tau"]
    assert tau[0] == pytest.approx(2.87, abs=0.05)  # python -m olaf.robot's look-up torque
    assert np.all(np.diff(tau[: int(0.5 / 1e-3)]) < 0)


def test_without_the_reward_the_head_tracks_and_heats_to_the_poses_steady_state(stand_model):
    model = dict(stand_model, weight=0.0)
    r = tt.predicted_level(model, tt.discount_rate(0.99, DT))
    level = PLANT.steady_state(stand_model["tau"][0] ** 2)
    assert r["offset_rad"] == 0.0 and r["level_C"] == pytest.approx(level) and level > 120.0


def test_a_longer_horizon_never_runs_hotter_and_a_long_one_sits_at_t_max(stand_model):
    rows = tt.tradeoff(stand_model, (0.95, 0.98, 0.99, 0.995, 0.999, 1.0))
    levels = [r["level_C"] for r in rows[:-1]]
    assert np.all(np.diff(levels) <= 1e-9)
    assert rows[-2]["level_C"] == T_MAX and rows[-2]["regime"] == "at T_max"
    assert rows[-1]["discount"] is None and rows[-1]["level_C"] > 85.0  # myopic: above the clip
    # A heavier thermal weight charges torque more: the same discount runs cooler.
    heavy = tt.predicted_level(dict(stand_model, weight=4.0), tt.discount_rate(0.99, DT))
    assert heavy["level_C"] < tt.predicted_level(stand_model, tt.discount_rate(0.99, DT))["level_C"]


def test_thermal_tradeoff_cli_prints_writes_json_and_figure(tmp_path, capsys):
    from olaf.eval.__main__ import main

    r = main(
        [
            "thermal-tradeoff",
            "--discounts",
            "0.99,1.0",
            "--json",
            str(tmp_path / "t.json"),
            "--figure",
            str(tmp_path / "t.png"),
            "rewards.neck_temperature.weight=4.0",
        ]
    )
    out = capsys.readouterr().out
    assert "thermal trade-off, olaf_stand: w_T 4" in out and "at T_max" in out
    saved = json.loads((tmp_path / "t.json").read_text())
    assert [row["discount"] for row in saved["rows"]] == [0.99, 1.0, None]
    assert saved["model"]["weight"] == 4.0 == r["model"]["weight"]
    assert (tmp_path / "t.png").stat().st_size > 10_000
